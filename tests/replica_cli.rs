//! `recipe --db LAB` and `recipe correct` at the command line, on a real lab
//! file: the lab's pigment sets and targets stand in for files and give the same recipe; a
//! replica poured with a 30 % over-pour records its as-made composition and the correction uses
//! it; bad input (a replica of another target, one without a measurement, a sample with a
//! pigment of another set, a set other than the replica's) gives a clear error.
//!
//! Targets and replicas here are "measured" with the forward model itself (fast, and the
//! over-pour check is then exact: with the true pigments, only the composition can make the
//! model miss). The Monte Carlo + device-simulator loop is `tests/replica_loop.rs`.

mod replica_support;
mod support;

use std::collections::BTreeMap;

use replica_support::*;
use tintlab_fit::correct::{correct_recipe, CorrectionOptions, ReplicaInput};
use tintlab_measure::Measurement;
use tintlab_model::PigmentSet;

#[test]
fn recipe_reads_sets_and_targets_from_the_lab() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lab.sqlite");
    let truth = truth();
    let older = perturbed(&truth);
    let mut s = new_lab(&db, &truth);
    let target = model_measure(
        "mint",
        &truth,
        &fr(&[("white", 0.002), ("green", 0.0003)]),
        6.0,
        3,
    );
    let target_file = dir.path().join("mint.json");
    std::fs::write(&target_file, serde_json::to_string(&target).unwrap()).unwrap();
    let e = fails(&db, &["recipe", target_file.to_str().unwrap(), "--json"]);
    assert!(e.contains("has no pigment sets yet"), "{e}");

    s.save_pigment_set(&serde_json::to_value(&older).unwrap(), "older")
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(5));
    s.save_pigment_set(&serde_json::to_value(&truth).unwrap(), "newer")
        .unwrap();
    s.save_target(&serde_json::to_value(&target).unwrap())
        .unwrap();
    let set_file = dir.path().join("truth.json");
    std::fs::write(&set_file, serde_json::to_string(&truth).unwrap()).unwrap();
    let older_file = dir.path().join("older.json");
    std::fs::write(&older_file, serde_json::to_string(&older).unwrap()).unwrap();

    // The stored target by name (newest set, or the set named) == the files.
    let target_path = target_file.to_str().unwrap();
    let pairs: [(&[&str], &std::path::Path); 3] = [
        (&[], &set_file),
        (&["--pigment-set", "papas2013-table1"], &set_file),
        (&["--pigment-set", "table1-perturbed"], &older_file),
    ];
    let mut from_lab = Vec::new();
    for (options, file) in pairs {
        let lab = json(
            &db,
            &[&["recipe", "mint"][..], options, &["--json"]].concat(),
        );
        let files = json(
            &db,
            &[
                "recipe",
                target_path,
                "--pigments",
                file.to_str().unwrap(),
                "--json",
            ],
        );
        assert_eq!(lab["fractions"], files["fractions"], "{options:?}");
        assert_eq!(lab["distance"], files["distance"], "{options:?}");
        from_lab.push(lab);
    }
    for key in [
        "fractions",
        "predicted",
        "distance",
        "in_gamut",
        "iterations",
        "seconds",
    ] {
        assert!(from_lab[0].get(key).is_some(), "{key}");
    }
    assert_ne!(from_lab[2]["fractions"], from_lab[0]["fractions"]);

    let cases: [(&[&str], &[&str]); 3] = [
        (
            &["recipe", "ghost", "--json"],
            &["no target named 'ghost'", "stored targets: mint"],
        ),
        (
            &["recipe", "mint", "--pigment-set", "nope", "--json"],
            &["no pigment set named 'nope'", "'papas2013-table1'"],
        ),
        // Local method from the lab: no measured samples yet.
        (
            &["recipe", "mint", "--method", "local", "--json"],
            &["no measured samples"],
        ),
    ];
    for (args, needles) in cases {
        let e = fails(&db, args);
        for n in needles {
            assert!(e.contains(n), "{args:?}: {n:?} missing from {e}");
        }
    }
}

/// A lab with the true set, a stored target and a replica "R1" of it poured with `red_factor`
/// times the recipe's red, measured with the true pigments at its as-made composition.
struct OverPour {
    dir: tempfile::TempDir,
    db: std::path::PathBuf,
    planned: BTreeMap<String, f64>,
    as_made: BTreeMap<String, f64>,
    target: Measurement,
    replica: Measurement,
}

fn over_pour_lab(red_factor: f64) -> OverPour {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lab.sqlite");
    let truth = truth();
    let mut s = new_lab(&db, &truth);
    s.save_pigment_set(&serde_json::to_value(&truth).unwrap(), "true set")
        .unwrap();
    let target = model_measure(
        "rose",
        &truth,
        &fr(&[("white", 0.002), ("red", 0.0002)]),
        5.0,
        5,
    );
    s.save_target(&serde_json::to_value(&target).unwrap())
        .unwrap();
    let planned = fr(&[("white", 0.002), ("red", 0.0002)]);
    let rep = make_replica(
        &mut s,
        "R1",
        "rose",
        "rose-1",
        &planned,
        &fr(&[("red", red_factor)]),
        &truth.name,
        5.0,
    );
    let replica = model_measure("R1", &truth, &rep.as_made, 5.0, 6);
    s.add_measurement("R1", &serde_json::to_value(&replica).unwrap())
        .unwrap();
    OverPour {
        dir,
        db,
        planned,
        as_made: rep.as_made,
        target,
        replica,
    }
}

#[test]
fn an_over_poured_replica_is_corrected_from_its_as_made_composition() {
    let lab = over_pour_lab(1.3);
    // By hand: 0.2 g white and 1.3 x 0.02 g red, base to 100 g in total.
    assert!(
        (lab.as_made["white"] - 0.002).abs() < 1e-9,
        "{:?}",
        lab.as_made
    );
    assert!(
        (lab.as_made["red"] - 0.00026).abs() < 1e-9,
        "{:?}",
        lab.as_made
    );
    let c = json(
        &lab.db,
        &["recipe", "correct", "rose", "--replica", "R1", "--json"],
    );
    let used = fractions(&c["as_made_fractions"]);
    assert_eq!(
        used, lab.as_made,
        "the correction starts from the weighings, not the plan"
    );
    assert_ne!(used, lab.planned);

    // The same correction in the library, from the as-made and from the planned composition:
    // the CLI's is the as-made one, and with the true pigments only the as-made composition
    // explains the replica (the planned one leaves a 30 % red error the model must show).
    let truth = truth();
    let m = model();
    let run = |f: &BTreeMap<String, f64>| {
        correct_recipe(
            m.as_ref(),
            &truth,
            &[],
            &[],
            &lab.target,
            &ReplicaInput {
                name: "R1".into(),
                fractions: f.clone(),
                measurement: lab.replica.clone(),
            },
            &CorrectionOptions::default(),
        )
        .unwrap()
    };
    let as_made = run(&lab.as_made);
    let planned = run(&lab.planned);
    let cli_err = c["model_error_at_replica"].as_f64().unwrap();
    assert!(
        (cli_err - as_made.model_error_at_replica).abs() <= 1e-9 * cli_err.max(1e-12),
        "{cli_err} vs {}",
        as_made.model_error_at_replica
    );
    assert!(
        planned.model_error_at_replica > 20.0 * as_made.model_error_at_replica,
        "planned {:.3e} vs as made {:.3e}",
        planned.model_error_at_replica,
        as_made.model_error_at_replica
    );
    // The model knew the over-pour, so it is not surprised by the replica...
    assert_eq!(
        c["farther_than_predicted"], false,
        "{}",
        c["diagnosis_text"]
    );
    // ...and the next recipe brings the red back to the target's.
    let next = fractions(&c["fractions"]);
    assert!((next["red"] / 0.0002 - 1.0).abs() < 0.1, "{next:?}");
    assert!(c["replica_distance"].as_f64().unwrap() > c["predicted_distance"].as_f64().unwrap());
    drop(lab.dir);
}

#[test]
fn bad_replicas_give_clear_errors() {
    let lab = over_pour_lab(1.0);
    let db = &lab.db;
    let mut s = tintlab_store::Store::open(db).unwrap();
    let truth = truth();
    // Another target, an unmeasured replica, and a replica with a pigment of another set.
    s.save_target(
        &serde_json::to_value(model_measure(
            "teal",
            &truth,
            &fr(&[("white", 0.002), ("blue", 0.0001)]),
            5.0,
            8,
        ))
        .unwrap(),
    )
    .unwrap();
    make_replica(
        &mut s,
        "R2",
        "rose",
        "rose-2",
        &lab.planned,
        &BTreeMap::new(),
        &truth.name,
        5.0,
    );
    s.add_material(&tintlab_store::NewMaterial::new(
        "magenta",
        tintlab_store::MaterialKind::Pigment,
    ))
    .unwrap();
    s.add_lot(&tintlab_store::NewLot {
        material: "magenta".into(),
        lot_number: "magenta-1".into(),
        received: "2026-01-01".parse().unwrap(),
        expiry: None,
    })
    .unwrap();
    // R3 was made to the set's recipe, but magenta went in at the bench (`replica add` refuses
    // a recipe with a pigment outside its set, so the other pigment comes from the weighings).
    let odd = fr(&[("white", 0.002), ("magenta", 0.0002)]);
    weigh_replica(&mut s, "R3", &odd, &BTreeMap::new());
    register_replica(
        &mut s,
        "R3",
        "rose",
        "rose-3",
        &lab.planned,
        &truth.name,
        5.0,
    );
    s.add_measurement("R3", &serde_json::to_value(&lab.replica).unwrap())
        .unwrap();
    let other_set = PigmentSet {
        name: "other set".into(),
        ..truth.clone()
    };
    s.save_pigment_set(&serde_json::to_value(&other_set).unwrap(), "copy")
        .unwrap();

    // (target, replica, further options, what the error must say)
    let cases: [(&str, &str, &[&str], &[&str]); 8] = [
        (
            "teal",
            "R1",
            &[],
            &[
                "'R1' is a replica of target 'rose', not 'teal'",
                "it has none recorded yet",
            ],
        ),
        ("rose", "R2", &[], &["replica 'R2' has no measurement yet"]),
        (
            "rose",
            "R3",
            &[],
            &["contains pigment 'magenta'", "another pigment set"],
        ),
        (
            "rose",
            "R1",
            &["--pigment-set", "other set"],
            &["made to a recipe from pigment set 'papas2013-table1', not 'other set'"],
        ),
        (
            "rose",
            "F-R1",
            &[],
            &["'F-R1' is not recorded as a replica"],
        ),
        ("rose", "NOPE", &[], &["no container labelled 'NOPE'"]),
        ("ghost", "R1", &[], &["no target named 'ghost'"]),
        (
            "rose",
            "R1",
            &["--database-weight", "0"],
            &["database weight 0 must be in (0, 1]"],
        ),
    ];
    let before = support::lab::dump(db);
    for (target, replica, options, needles) in cases {
        let args = [
            &["recipe", "correct", target, "--replica", replica][..],
            options,
            &["--json"],
        ]
        .concat();
        let e = fails(db, &args);
        for n in needles {
            assert!(e.contains(n), "{args:?}: {n:?} missing from {e}");
        }
    }
    assert_eq!(
        support::lab::dump(db),
        before,
        "a refused correction changed the lab"
    );
    // Nothing above changed the lab; the good replica still corrects.
    let o = tintlab(
        db,
        &[
            "recipe",
            "correct",
            "rose",
            "--replica",
            "R1",
            "--save-recipe",
            "rose-next",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(
        text.contains("next recipe") && text.contains("stored in the lab as recipe 'rose-next'"),
        "{text}"
    );
    let saved = s.recipe("rose-next").unwrap();
    assert!(
        saved["fractions"]["white"].as_f64().unwrap() > 0.0,
        "{saved}"
    );
}
