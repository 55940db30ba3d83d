//! The simulated replica loop: a target, a pigment set perturbed 10-30 % from the
//! truth standing for an imperfect database, replicas "made" by recorded weighings and
//! "measured" by the Monte Carlo with the TRUE pigments through the device simulator. Each
//! replica goes through the real CLI as a technician runs the loop: `recipe TARGET --db LAB`
//! for the first recipe, `replica add R --target TARGET --recipe NAME` to register the weighed
//! sample, then `recipe correct TARGET --replica R --db LAB` for the next. Within three replicas the distance
//! to the target must fall to at most half the first replica's, and the first replica must be
//! clearly off (above 3x the measurement noise floor: two captures of the target's own
//! composition), so the check cannot pass on noise alone.
//!
//! `cargo test -p tintlab --test replica_loop -- --nocapture` prints the sequence.

mod replica_support;
mod support;

use std::collections::BTreeMap;

use replica_support::*;
use tintlab_fit::correct::replica_distance;
use tintlab_store::Replica;

fn fmt(f: &BTreeMap<String, f64>) -> String {
    f.iter()
        .filter(|(_, x)| **x > 1e-9)
        .map(|(k, x)| format!("{k} {:.4} %", x * 100.0))
        .collect::<Vec<_>>()
        .join(", ")
}

#[test]
fn three_replicas_halve_the_distance_to_the_target() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lab.sqlite");
    let truth = truth();
    let imperfect = perturbed(&truth);
    let mut s = new_lab(&db, &truth);
    s.save_pigment_set(
        &serde_json::to_value(&imperfect).unwrap(),
        "Table 1 perturbed 12-25 % (the loop test's imperfect database)",
    )
    .unwrap();
    let n_db = if std::env::var("LOOP_NO_DB").is_ok() {
        0
    } else {
        store_imperfect_database(&mut s, &imperfect)
    };
    let thickness_mm = 8.0;
    let target_fr: BTreeMap<String, f64> = [("white", 0.002), ("yellow", 0.001), ("red", 0.0001)]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
    let target = measure(
        "peach",
        &truth,
        &target_fr,
        thickness_mm,
        11,
        &MODEST,
        dir.path(),
    );
    s.save_target(&serde_json::to_value(&target).unwrap())
        .unwrap();
    // The noise floor: a second capture of exactly the target's composition.
    let again = measure(
        "peach-again",
        &truth,
        &target_fr,
        thickness_mm,
        12,
        &MODEST,
        dir.path(),
    );
    let floor = replica_distance(&target, &again).unwrap();

    // Recipe 1: the global method with the lab's newest (imperfect) set and the stored target.
    let first = json(&db, &["recipe", "peach", "--json"]);
    let first_file = dir.path().join("peach-1.json");
    std::fs::write(&first_file, first.to_string()).unwrap();
    let mut recipe = fractions(&first["fractions"]);
    println!(
        "target 'peach' (true composition {}), {thickness_mm} mm",
        fmt(&target_fr)
    );
    println!("noise floor (two captures of the target's composition): {floor:.3e}");
    println!(
        "{:<4} {:>11} {:>11} {:>11} {:>11} {:>6}  recipe made",
        "rep", "distance", "predicted", "model err", "next pred", "rounds"
    );
    let mut distances = Vec::new();
    for k in 1..=3u64 {
        let label = format!("R{k}");
        // Weighed at the bench, then registered as a technician does: the first recipe from
        // its file, the later ones by the name `recipe correct --save-recipe` stored them as.
        weigh_replica(&mut s, &label, &recipe, &BTreeMap::new());
        let thickness = thickness_mm.to_string();
        let recipe_name = format!("peach-{k}");
        let source = if k == 1 {
            ["--recipe-file", first_file.to_str().unwrap()]
        } else {
            ["--recipe", recipe_name.as_str()]
        };
        let add = [
            "replica",
            "add",
            &label,
            "--target",
            "peach",
            "--pigment-set",
            &imperfect.name,
            "--thickness",
            &thickness,
            "--json",
        ];
        let rep: Replica =
            serde_json::from_value(json(&db, &[&add[..], &source[..]].concat())).unwrap();
        assert_eq!(
            fractions(&rep.recipe["fractions"]),
            recipe,
            "registered with the recipe it was made to"
        );
        assert_eq!(rep.thickness_mm, Some(thickness_mm));
        let m = measure(
            &label,
            &truth,
            &rep.as_made,
            thickness_mm,
            100 + k,
            &MODEST,
            dir.path(),
        );
        s.add_measurement(&label, &serde_json::to_value(&m).unwrap())
            .unwrap();
        let next_name = format!("peach-{}", k + 1);
        let c = json(
            &db,
            &[
                "recipe",
                "correct",
                "peach",
                "--replica",
                &label,
                "--save-recipe",
                &next_name,
                "--json",
            ],
        );
        for key in [
            "fractions",
            "predicted_distance",
            "replica_distance",
            "model_error_at_replica",
            "iterations",
        ] {
            assert!(c.get(key).is_some(), "key {key} missing: {c}");
        }
        let d = c["replica_distance"].as_f64().unwrap();
        // The CLI's distance is the library's measured-vs-measured distance.
        let own = replica_distance(&target, &m).unwrap();
        assert!((d - own).abs() <= 1e-12 * own.max(1e-300), "{d} vs {own}");
        assert_eq!(
            c["database_samples"].as_u64().unwrap(),
            n_db as u64 + k,
            "every measured replica joins the database"
        );
        println!(
            "{label:<4} {d:>11.3e} {:>11.3e} {:>11.3e} {:>11.3e} {:>6}  {}",
            c["predicted_replica_distance"].as_f64().unwrap(),
            c["model_error_at_replica"].as_f64().unwrap(),
            c["predicted_distance"].as_f64().unwrap(),
            c["iterations"],
            fmt(&rep.as_made)
        );
        if k == 1 {
            println!(
                "diagnosis after R1:\n{}",
                c["diagnosis_text"].as_str().unwrap()
            );
        }
        distances.push(d);
        recipe = fractions(&c["fractions"]);
    }
    println!("next recipe after R3: {}", fmt(&recipe));
    assert!(
        distances[0] > 3.0 * floor,
        "the first replica must be clearly off the target: {:.3e} vs noise floor {floor:.3e}",
        distances[0]
    );
    let best = distances[1].min(distances[2]);
    assert!(
        best <= 0.5 * distances[0],
        "within three replicas the distance must halve: {distances:?}"
    );
}
