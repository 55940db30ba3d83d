//! Recipes as lab records at the command line, and the whole flow with `--json` at every step:
//! `recipe TARGET --save NAME` stores the recipe with what it was computed from; `recipe list`
//! and `recipe show` read it back; the printed JSON is a recipe file `plan` takes as it is; the
//! plan is weighed at the simulated bench; a cured part poured from its final mix is recorded
//! as a replica, measured, and `recipe correct --save-recipe` stores the next recipe with its
//! parent. Bad input (a target not in the lab, a name that exists, a pigment set the lab lacks,
//! planning a recipe with another pigment set, printing a recipe as a plan): clear errors,
//! nothing written.
//!
//! The target and the replica are "measured" with the forward model (fast; the Monte Carlo +
//! device-simulator loop is `tests/replica_loop.rs`).

mod replica_support;
mod support;

use std::path::Path;

use replica_support::*;
use tintlab_store::*;

/// A lab with the true pigment set, the target "mint", master batches of every pigment and a
/// catalyst lot: what a plan of a recipe for "mint" draws.
fn flow_lab(db: &Path) -> tintlab_model::PigmentSet {
    let truth = truth();
    let mut s = new_lab(db, &truth);
    s.save_pigment_set(&serde_json::to_value(&truth).unwrap(), "test")
        .unwrap();
    let target = model_measure(
        "mint",
        &truth,
        &fr(&[("white", 0.002), ("green", 0.0003)]),
        6.0,
        3,
    );
    s.save_target(&serde_json::to_value(&target).unwrap())
        .unwrap();
    for p in truth.pigment_names() {
        if p == tintlab_model::PigmentSet::BASE {
            continue;
        }
        let label = format!("M-{p}");
        s.record_weighings(&[
            NewWeighing::simple(
                Source::lot(p, format!("{p}-1")),
                Target::new_or_existing(&label, ContainerKind::MasterBatch),
                15.0,
                OPERATOR,
            ),
            NewWeighing::simple(
                Source::container(BASE),
                Target::existing(&label),
                285.0,
                OPERATOR,
            ),
        ])
        .unwrap();
    }
    s.add_material(&NewMaterial::new("partB", MaterialKind::CatalystB))
        .unwrap();
    s.add_lot(&NewLot {
        material: "partB".into(),
        lot_number: "B-1".into(),
        received: "2026-01-01".parse().unwrap(),
        expiry: None,
    })
    .unwrap();
    truth
}

fn write(path: &Path, v: &serde_json::Value) {
    std::fs::write(path, serde_json::to_string_pretty(v).unwrap()).unwrap();
}

#[test]
fn the_whole_flow_with_json_at_every_step() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lab.sqlite");
    let truth = flow_lab(&db);
    let set_name = truth.name.clone();

    // 1. Compute and store the recipe.
    let r1 = json(
        &db,
        &[
            "recipe",
            "mint",
            "--save",
            "mint 1",
            "--part-mass",
            "150",
            "--json",
        ],
    );
    assert_eq!(r1["saved"], "mint 1");
    assert_eq!(r1["name"], "mint 1");
    assert_eq!(r1["target"], "mint");
    assert_eq!(r1["method"], "global");
    assert_eq!(r1["pigment_set"], set_name.as_str());
    assert_eq!(r1["prediction"]["cielab"].as_array().unwrap().len(), 3);
    assert_eq!(r1["prediction"]["bands"].as_object().unwrap().len(), 5);

    // 2. The records.
    let list = support::cli::json_db(&db, &["recipe", "list", "--json"]);
    assert_eq!(list.as_array().unwrap().len(), 1, "{list}");
    assert_eq!(list[0]["name"], "mint 1");
    let shown = support::cli::json_db(&db, &["recipe", "show", "mint 1", "--json"]);
    for key in [
        "target",
        "pigment_set",
        "method",
        "profile_model",
        "distance",
    ] {
        assert_eq!(shown[key], list[0][key], "{key}");
    }
    assert_eq!(shown["target"], "mint");
    assert_eq!(shown["profile_model"], "qd");
    assert_eq!(shown["thickness_mm"], r1["thickness_mm"]);
    assert_eq!(shown["part_mass_g"], 150.0);
    assert_eq!(shown["distance"], r1["distance"]);
    assert_eq!(shown["prediction"], r1["prediction"]);
    assert_eq!(shown["parent"], serde_json::Value::Null);
    // The stored fractions are the computed ones (zeros left out).
    for (p, f) in fractions(&shown["fractions"]) {
        assert_eq!(r1["fractions"][&p].as_f64().unwrap(), f, "{p}");
    }

    // 3. Both printed documents are recipe files the planner takes as they are.
    let computed = dir.path().join("computed.json");
    write(&computed, &r1);
    let recipe_file = dir.path().join("mint-1.json");
    write(&recipe_file, &shown);
    let from_computed = json(
        &db,
        &[
            "plan",
            computed.to_str().unwrap(),
            "--mass",
            "150",
            "--json",
        ],
    );
    assert_eq!(from_computed["parts"][0]["recipe"], "mint 1");
    let plan_path = dir.path().join("mint.json");
    let plan = json(
        &db,
        &[
            "plan",
            recipe_file.to_str().unwrap(),
            "--mass",
            "150",
            "--out",
            plan_path.to_str().unwrap(),
            "--json",
        ],
    );
    // The same part from either document (the computed one lists its zero fractions too).
    for key in ["recipe", "step", "fractions", "part_mass_g", "thickness_mm"] {
        assert_eq!(
            plan["parts"][0][key], from_computed["parts"][0][key],
            "{key}"
        );
    }
    let plan: tintlab_dilution::Plan = serde_json::from_value(plan).unwrap();

    // 4. Weigh every step at the simulated balance.
    support::cli::succeeded(
        &["bench", "run"],
        support::cli::run_db(
            &db,
            &[
                "bench",
                "run",
                plan_path.to_str().unwrap(),
                "--simulate",
                "--headless",
            ],
        ),
    );
    let status = json(
        &db,
        &["bench", "status", plan_path.to_str().unwrap(), "--json"],
    );
    assert_eq!(status["done_steps"], plan.steps.len());
    assert_eq!(
        status["weighings"].as_array().unwrap().len(),
        plan.weighings
    );
    let mix = plan
        .step(&plan.parts[0].step)
        .unwrap()
        .container_label("mint");

    // 5. Pour the cured part from the final mix and record it as a replica of the target.
    json(
        &db,
        &[
            "stock",
            "add",
            "weighing",
            "--from",
            &mix,
            "--into",
            "mint R1",
            "--grams",
            "40",
            "--kind",
            "cured_sample",
            "--json",
        ],
    );
    let replica = json(
        &db,
        &[
            "replica",
            "add",
            "mint R1",
            "--target",
            "mint",
            "--recipe",
            "mint 1",
            "--pigment-set",
            &set_name,
            "--thickness",
            "6",
            "--plan",
            "1",
            "--json",
        ],
    );
    let as_made = fractions(&replica["as_made"]);
    assert!(as_made["white"] > 0.0, "{replica}");
    // Its measurement (what the Measurements screen imports onto the sample).
    let measured = model_measure("mint R1", &truth, &as_made, 6.0, 11);
    Store::open(&db)
        .unwrap()
        .add_measurement("mint R1", &serde_json::to_value(&measured).unwrap())
        .unwrap();

    // A second part poured from the same mix, its capture imported onto it the way the
    // Measurements screen does: recorded as a replica of the target, of the plan and recipe.
    json(
        &db,
        &[
            "stock",
            "add",
            "weighing",
            "--from",
            &mix,
            "--into",
            "mint R2",
            "--grams",
            "5",
            "--kind",
            "cured_sample",
            "--json",
        ],
    );
    {
        let mut store = Store::open(&db).unwrap();
        let said = tintlab::tui::measurements::store_import(
            &mut store,
            &model_measure("mint R2", &truth, &as_made, 6.0, 12),
            &tintlab::tui::measurements::StoreAs::Sample("mint R2".into()),
        )
        .unwrap();
        assert!(said.contains("replica of the target 'mint'"), "{said}");
        let r2 = store.replica("mint R2").unwrap();
        assert_eq!(r2.target, "mint");
        assert_eq!(r2.recipe_name.as_deref(), Some("mint 1"));
        assert_eq!(r2.plan_id, Some(store.plans().unwrap()[0].id));
        assert_eq!(r2.pigment_set.as_deref(), Some(set_name.as_str()));
        // Poured from the same mix (to the ledger's nanogram rounding).
        assert_eq!(r2.as_made.len(), as_made.len());
        for (p, f) in &as_made {
            assert!(
                (r2.as_made[p] - f).abs() <= 1e-6 * f,
                "{p}: {} vs {f}",
                r2.as_made[p]
            );
        }
        assert!(r2.measurement.is_some());
        // The first replica (recorded by `replica add`) links the same plan.
        assert_eq!(store.replica("mint R1").unwrap().plan_id, r2.plan_id);
    }

    // 6. Correct: the next recipe is stored with its parent.
    let c = json(
        &db,
        &[
            "recipe",
            "correct",
            "mint",
            "--replica",
            "mint R1",
            "--save-recipe",
            "mint 2",
            "--json",
        ],
    );
    assert_eq!(c["saved_recipe"], "mint 2");
    let next = support::cli::json_db(&db, &["recipe", "show", "mint 2", "--json"]);
    assert_eq!(next["parent"], "mint 1");
    assert_eq!(next["method"], "correction");
    assert_eq!(next["target"], "mint");
    assert_eq!(
        fractions(&next["fractions"]).len(),
        fractions(&c["fractions"])
            .values()
            .filter(|f| **f > 0.0)
            .count()
    );
    let list = support::cli::json_db(&db, &["recipe", "list", "--json"]);
    let names: Vec<&str> = list
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["mint 1", "mint 2"]);
    let check = json(&db, &["db", "check", "--json"]);
    assert_eq!(check["problems"], serde_json::json!([]), "{check}");
}

#[test]
fn bad_input_is_refused_with_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lab.sqlite");
    let truth = flow_lab(&db);
    json(&db, &["recipe", "mint", "--save", "mint 1", "--json"]);
    let before = support::lab::dump(&db);

    // A target that is not in the lab (given as a file).
    let other = model_measure("teal", &truth, &fr(&[("green", 0.001)]), 6.0, 4);
    let other_file = dir.path().join("teal.json");
    write(&other_file, &serde_json::to_value(&other).unwrap());
    let perturbed_file = dir.path().join("perturbed.json");
    let perturbed = perturbed(&truth);
    write(&perturbed_file, &serde_json::to_value(&perturbed).unwrap());
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["recipe", other_file.to_str().unwrap(), "--save", "teal 1"],
            "no target named 'teal'",
        ),
        (
            vec!["recipe", "mint", "--save", "mint 1"],
            "already has a recipe named 'mint 1'",
        ),
        (
            vec![
                "recipe",
                "mint",
                "--pigments",
                perturbed_file.to_str().unwrap(),
                "--save",
                "mint p",
            ],
            "no pigment set named",
        ),
    ];
    for (args, want) in cases {
        let e = fails(&db, &args);
        assert!(e.contains(want), "{args:?}: {want:?} missing from {e}");
        assert!(e.contains("NOT stored") || !args.contains(&"--save"), "{e}");
        assert_eq!(support::lab::dump(&db), before, "{args:?} wrote nothing");
    }

    let e = support::cli::fails_db(&db, &["recipe", "show", "ghost"]);
    assert!(
        e.contains("no recipe record named 'ghost'") && e.contains("mint 1"),
        "{e}"
    );

    // Planning a recipe of another pigment set: refused, no plan file written.
    let shown = support::cli::json_db(&db, &["recipe", "show", "mint 1", "--json"]);
    let recipe_file = dir.path().join("mint-1.json");
    write(&recipe_file, &shown);
    let out = dir.path().join("plan.json");
    let e = support::cli::failed(
        &["plan"],
        support::cli::run(&[
            "plan",
            recipe_file.to_str().unwrap(),
            "--pigments",
            perturbed_file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]),
    );
    assert!(
        e.contains(&format!("computed with pigment set '{}'", truth.name))
            && e.contains(&format!("not '{}'", perturbed.name)),
        "{e}"
    );
    assert!(!out.exists());
    // ... or for a lab that does not have the recipe's set.
    let empty = dir.path().join("empty.sqlite");
    Store::open(&empty).unwrap();
    let e = support::cli::failed(
        &["plan"],
        support::cli::run_db(
            &empty,
            &[
                "plan",
                recipe_file.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
        ),
    );
    assert!(
        e.contains("which the lab") && e.contains("does not have"),
        "{e}"
    );
    assert!(!out.exists());
    // A recipe is not a plan to print: the error says to plan it.
    let pdf = dir.path().join("p.pdf");
    let e = support::cli::failed(
        &["sheet"],
        support::cli::run(&[
            "sheet",
            "labels",
            recipe_file.to_str().unwrap(),
            "--out",
            pdf.to_str().unwrap(),
        ]),
    );
    assert!(
        e.contains("is a recipe, not a plan") && e.contains("tintlab plan"),
        "{e}"
    );
    assert!(!pdf.exists());
    assert_eq!(support::lab::dump(&db), before);
}
