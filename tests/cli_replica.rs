//! `tintlab replica add` and `tintlab replica list` through the real binary: a
//! weighed cured sample is recorded as a replica of a stored target, listed with
//! its recipe and as-made composition (checked against the grams weighed, by hand), and once
//! measured `recipe correct` works on it. Every refusal (unknown sample, not a cured sample, no
//! weighing, replica of another target, bad thickness, bad recipe file, unknown names) gives a
//! clear error, and the lab's rows are exactly the same afterwards.

mod replica_support;
mod support;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use replica_support::*;
use support::lab::dump;
use tintlab_model::PigmentSet;
use tintlab_store::*;

/// A lab with the true set, targets "rose" and "teal", the stored recipe "rose-1", the weighed
/// samples R1 (as planned) and R2 (30 % red over-pour), an empty cured sample and a plan whose
/// weighings made PL1.
struct Lab {
    dir: tempfile::TempDir,
    db: PathBuf,
    truth: PigmentSet,
    planned: BTreeMap<String, f64>,
    plan: PlanId,
}

fn lab() -> Lab {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lab.sqlite");
    let truth = truth();
    let mut s = new_lab(&db, &truth);
    s.save_pigment_set(&serde_json::to_value(&truth).unwrap(), "true set")
        .unwrap();
    let planned = fr(&[("white", 0.002), ("red", 0.0002)]);
    for (name, f, seed) in [
        ("rose", planned.clone(), 5),
        ("teal", fr(&[("white", 0.002), ("blue", 0.0001)]), 8),
    ] {
        let m = model_measure(name, &truth, &f, 5.0, seed);
        s.save_target(&serde_json::to_value(&m).unwrap()).unwrap();
    }
    s.save_recipe(
        &serde_json::json!({"name": "rose-1", "thickness_mm": 5.0, "fractions": planned}),
    )
    .unwrap();
    weigh_replica(&mut s, "R1", &planned, &BTreeMap::new());
    weigh_replica(&mut s, "R2", &planned, &fr(&[("red", 1.3)]));
    s.add_container(
        "EMPTY",
        &NewContainer::of_kind(ContainerKind::CuredSample),
        None,
    )
    .unwrap();
    let plan = s
        .save_plan(
            "rose plan",
            &serde_json::json!({"recipes": ["rose-1"]}),
            PlanStatus::Active,
        )
        .unwrap();
    s.save_plan("twin", &serde_json::json!({}), PlanStatus::Active)
        .unwrap();
    s.save_plan("twin", &serde_json::json!({}), PlanStatus::Active)
        .unwrap();
    // PL1: 50 g of white-only mix weighed under the plan, poured into the sample.
    for (source, target, g) in [
        (Source::lot("white", "white-1"), "F-PL1", 0.1),
        (Source::container(BASE), "F-PL1", 49.9),
    ] {
        s.record_weighing(&NewWeighing {
            plan_id: Some(plan),
            ..NewWeighing::simple(
                source,
                Target::new_or_existing(target, ContainerKind::FinalMix),
                g,
                OPERATOR,
            )
        })
        .unwrap();
    }
    s.record_weighing(&NewWeighing::simple(
        Source::container("F-PL1"),
        Target::new_or_existing("PL1", ContainerKind::CuredSample),
        40.0,
        OPERATOR,
    ))
    .unwrap();
    Lab {
        dir,
        db,
        truth,
        planned,
        plan,
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1e-12)
}

#[test]
fn add_list_then_correct_the_registered_replica() {
    let lab = lab();
    let db = &lab.db;
    // Nothing recorded yet.
    let l = json(db, &["replica", "list", "--json"]);
    assert_eq!(l["replicas"].as_array().unwrap().len(), 0, "{l}");
    let text = String::from_utf8(tintlab(db, &["replica", "list"]).stdout).unwrap();
    assert!(text.contains("no replicas recorded yet"), "{text}");

    // R1 by the stored recipe's name; the thickness comes from the recipe (5 mm).
    let r1 = json(
        db,
        &[
            "replica",
            "add",
            "R1",
            "--target",
            "rose",
            "--recipe",
            "rose-1",
            "--pigment-set",
            "papas2013-table1",
            "--json",
        ],
    );
    assert_eq!(r1["sample"], "R1");
    assert_eq!(r1["target"], "rose");
    assert_eq!(r1["recipe_name"], "rose-1");
    assert_eq!(r1["pigment_set"], "papas2013-table1");
    assert_eq!(r1["thickness_mm"], 5.0);
    assert_eq!(r1["measurements"], 0);
    assert!(r1["measurement"].is_null());
    // As made, by hand: 0.2 g white and 0.02 g red in 100 g.
    let as_made = fractions(&r1["as_made"]);
    assert!(
        close(as_made["white"], 0.002) && close(as_made["red"], 0.0002),
        "{as_made:?}"
    );
    let pct = fractions(&r1["as_made_percent"]);
    assert!(
        close(pct["white"], 0.2) && close(pct["red"], 0.02),
        "{pct:?}"
    );
    assert!(close(r1["made_mass_g"].as_f64().unwrap(), 90.0), "{r1}");

    // R2 from a recipe file: the real output of `tintlab recipe rose --json`, with the 30 %
    // red over-pour recorded as made; --thickness overrides the recipe's.
    let proposed = json(db, &["recipe", "rose", "--json"]);
    let file = lab.dir.path().join("proposed.json");
    std::fs::write(&file, proposed.to_string()).unwrap();
    let o = tintlab(
        db,
        &[
            "replica",
            "add",
            "R2",
            "--target",
            "rose",
            "--recipe-file",
            file.to_str().unwrap(),
            "--thickness",
            "4.5",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    for needle in [
        "recorded 'R2' as a replica of target 'rose'",
        "red 0.0260 %",
        "white 0.2000 %",
        "thickness: 4.5 mm",
        "from a file, not stored by name",
        "measured: no",
        "recipe correct 'rose' --replica 'R2' --db '",
    ] {
        assert!(text.contains(needle), "{needle:?} missing from:\n{text}");
    }
    // The proposed recipe gives some pigments 0: they are not listed as used.
    assert!(
        proposed["fractions"]
            .as_object()
            .unwrap()
            .values()
            .any(|f| f == 0.0),
        "{proposed}"
    );
    assert!(!text.contains(" 0.0000 %"), "{text}");
    let r2 = Store::open(db).unwrap().replica("R2").unwrap();
    assert_eq!(
        r2.recipe, proposed,
        "the file's recipe is recorded as given"
    );
    assert_eq!(r2.recipe_name, None);
    assert_eq!(r2.thickness_mm, Some(4.5));
    assert!(close(r2.as_made["red"], 0.00026), "{:?}", r2.as_made);

    // PL1 with its plan, by name and by id.
    let by_name = json(
        db,
        &[
            "replica",
            "add",
            "PL1",
            "--target",
            "teal",
            "--recipe",
            "rose-1",
            "--plan",
            "rose plan",
            "--json",
        ],
    );
    assert_eq!(by_name["plan_id"], lab.plan);
    let by_id = json(
        db,
        &[
            "replica",
            "add",
            "PL1",
            "--target",
            "teal",
            "--recipe",
            "rose-1",
            "--plan",
            &lab.plan.to_string(),
            "--json",
        ],
    );
    assert_eq!(by_id["plan_id"], lab.plan);

    // Measure R1 (the forward model with the true set at its as-made composition).
    let m = model_measure("R1", &lab.truth, &as_made, 5.0, 6);
    Store::open(db)
        .unwrap()
        .add_measurement("R1", &serde_json::to_value(&m).unwrap())
        .unwrap();

    let all = json(db, &["replica", "list", "--json"]);
    let rows = all["replicas"].as_array().unwrap();
    let samples: Vec<&str> = rows.iter().map(|r| r["sample"].as_str().unwrap()).collect();
    assert_eq!(samples, ["R1", "R2", "PL1"], "{all}");
    assert_eq!(rows[0]["measured"], true);
    assert_eq!(rows[0]["measurements"], 1);
    assert_eq!(rows[1]["measured"], false);
    assert_eq!(fractions(&rows[0]["recipe_fractions"]), lab.planned);
    assert_eq!(rows[0]["as_made"], r1["as_made"]);
    assert_eq!(rows[2]["target"], "teal");
    assert!(
        rows[0].get("measurement").is_none(),
        "the list leaves the measurement out"
    );
    let rose = json(db, &["replica", "list", "rose", "--json"]);
    assert_eq!(rose["target"], "rose");
    assert_eq!(rose["replicas"].as_array().unwrap().len(), 2);
    let text = String::from_utf8(tintlab(db, &["replica", "list", "rose"]).stdout).unwrap();
    for needle in [
        "R1 (replica of 'rose')",
        "recipe: rose-1 (red 0.0200 %, white 0.2000 %)",
        "as made: red 0.0200 %, white 0.2000 % of 90.000 g",
        "measured: yes (1 measurement(s))",
        "R2 (replica of 'rose')",
        "measured: no",
    ] {
        assert!(text.contains(needle), "{needle:?} missing from:\n{text}");
    }
    assert!(!text.contains("PL1"), "{text}");

    // The loop's next step works on the registered replica.
    let c = json(
        db,
        &["recipe", "correct", "rose", "--replica", "R1", "--json"],
    );
    assert_eq!(fractions(&c["as_made_fractions"]), as_made);
    assert_eq!(c["pigment_set"], "papas2013-table1");
    assert!(c["fractions"]["white"].as_f64().unwrap() > 0.0, "{c}");
    let e = fails(
        db,
        &["recipe", "correct", "rose", "--replica", "R2", "--json"],
    );
    assert!(e.contains("replica 'R2' has no measurement yet"), "{e}");
}

#[test]
fn every_refusal_is_clear_and_leaves_the_lab_unchanged() {
    let lab = lab();
    let db = &lab.db;
    let dir = lab.dir.path();
    json(
        db,
        &[
            "replica", "add", "R1", "--target", "rose", "--recipe", "rose-1", "--json",
        ],
    );
    let write = |name: &str, text: &str| -> String {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let missing = dir.join("missing.json").to_str().unwrap().to_string();
    let not_json = write("not.json", "fractions: white 0.002");
    let no_fractions = write("nofr.json", r#"{"name": "x", "thickness_mm": 5}"#);
    let negative = write("neg.json", r#"{"fractions": {"white": -0.002}}"#);
    let text_fraction = write("text.json", r#"{"fractions": {"white": "0.2 %"}}"#);
    let percent = write("pct.json", r#"{"fractions": {"white": 20, "red": 2}}"#);
    let bad_thickness = write(
        "thick.json",
        r#"{"fractions": {"white": 0.002}, "thickness_mm": -5}"#,
    );
    let magenta = write(
        "mag.json",
        r#"{"fractions": {"white": 0.002, "magenta": 0.0001}}"#,
    );
    let (r, f) = (
        ["--target", "rose", "--recipe", "rose-1"],
        ["--target", "rose", "--recipe-file"],
    );
    let with = |base: &[&'static str], more: &[&str]| -> Vec<String> {
        base.iter().chain(more).map(|a| a.to_string()).collect()
    };
    // (sample, what follows it on the `replica add` line, what the error must say)
    #[rustfmt::skip]
    let cases: Vec<(&str, Vec<String>, &[&str])> = vec![
        // The sample.
        ("NOPE", with(&r, &[]), &["no container labelled 'NOPE'", "tintlab stock list"]),
        ("F-R2", with(&r, &[]), &["'F-R2' is a final_mix, not a cured_sample", "new cured_sample container"]),
        ("EMPTY", with(&r, &[]), &["no weighing put anything into 'EMPTY'", "record them first"]),
        ("R1", with(&["--target", "teal", "--recipe", "rose-1"], &[]), &["already recorded as a replica of target 'rose', not 'teal'", "Pour a new cured sample"]),
        // The target, recipe, set and plan named.
        ("R2", with(&["--target", "ghost", "--recipe", "rose-1"], &[]), &["no target named 'ghost'", "stored targets: rose, teal"]),
        ("R2", with(&["--target", "rose", "--recipe", "nope"], &[]), &["no recipe named 'nope'", "--recipe-file"]),
        ("R2", with(&r, &["--pigment-set", "nope"]), &["no pigment set named 'nope'", "'papas2013-table1'"]),
        ("R2", with(&r, &["--plan", "999"]), &["no plan '999'", "stored plans: "]),
        ("R2", with(&r, &["--plan", "twin"]), &["2 plans are named 'twin'", "give the id"]),
        ("R2", with(&r, &["--plan", "rose plan"]), &["none of the weighings that made 'R2' belongs to plan", "the plan the bench followed"]),
        // Thickness.
        ("R2", with(&r, &["--thickness", "0"]), &["thickness 0 mm is not valid", "> 0"]),
        ("R2", with(&r, &["--thickness", "-2"]), &["thickness -2 mm is not valid"]),
        ("R2", with(&r, &["--thickness", "NaN"]), &["thickness NaN mm is not valid"]),
        ("R2", with(&r, &["--thickness", "thick"]), &["invalid value 'thick' for '--thickness <MM>'"]),
        // The recipe file.
        ("R2", with(&f, &[&missing]), &["cannot read the recipe file", "missing.json"]),
        ("R2", with(&f, &[&not_json]), &["not.json is not JSON", "tintlab recipe TARGET --json"]),
        ("R2", with(&f, &[&no_fractions]), &["nofr.json", "no \"fractions\""]),
        ("R2", with(&f, &[&negative]), &["the fraction of 'white' is -0.002", ">= 0"]),
        ("R2", with(&f, &[&text_fraction]), &["the fraction of 'white' is \"0.2 %\""]),
        ("R2", with(&f, &[&percent]), &["add up to 22", "not percent"]),
        ("R2", with(&f, &[&bad_thickness]), &["\"thickness_mm\" is -5", "--thickness MM"]),
        ("R2", with(&f, &[&magenta, "--pigment-set", "papas2013-table1"]), &["'magenta' not in pigment set 'papas2013-table1'"]),
        // The command line itself.
        ("R2", with(&["--target", "rose"], &[]), &["--recipe <NAME>|--recipe-file <FILE.json>"]),
        ("R2", with(&r, &["--recipe-file", "x.json"]), &["cannot be used with"]),
    ];
    let before = dump(db);
    assert!(before["replicas"].len() == 1, "{:?}", before["replicas"]);
    let list_ghost = ["replica", "list", "ghost"].map(String::from).to_vec();
    let lines = cases
        .iter()
        .map(|(sample, rest, needles)| {
            let line: Vec<String> = ["replica", "add", sample]
                .iter()
                .map(|a| a.to_string())
                .chain(rest.iter().cloned())
                .collect();
            (line, *needles)
        })
        .chain([(list_ghost, &["no target named 'ghost'"][..])]);
    for (args, needles) in lines {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let e = fails(db, &args);
        for n in needles {
            assert!(e.contains(n), "tintlab {args:?}: {n:?} missing from {e:?}");
        }
        assert_eq!(dump(db), before, "tintlab {args:?} changed the lab");
    }
    // The dump does see a recorded change (the comparisons above can fail).
    json(
        db,
        &[
            "replica",
            "add",
            "R1",
            "--target",
            "rose",
            "--recipe",
            "rose-1",
            "--thickness",
            "6",
            "--json",
        ],
    );
    assert_ne!(dump(db), before);
    // A lab that does not exist is not created.
    let nowhere = dir.join("nowhere.sqlite");
    let e = fails(&nowhere, &["replica", "list"]);
    assert!(
        e.contains("no lab database at") && e.contains("tintlab db init"),
        "{e}"
    );
    assert!(!Path::new(&nowhere).exists());
}
