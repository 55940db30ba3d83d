//! `--profile-model qd|mc` on the commands that predict or fit appearance: accepted,
//! passed through, and recorded as "profile_model" in their JSON results; bad values refused.

mod support;

use std::path::Path;

use support::cli::{fails, json, model_only_database};

#[test]
fn every_fitting_command_records_its_profile_model() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).display().to_string();
    for pm in ["qd", "mc"] {
        // Single-sample fit.
        let f = json(&[
            "measure",
            "fit",
            "data/examples/measurement.json",
            "--profile-model",
            pm,
            "--json",
        ]);
        assert_eq!(f["profile_model"], pm, "{f}");
        // The example is an import of a simulator capture from before the simulator modelled
        // the fibre: read as a pencil beam, and fitted as one without --fibre-mm.
        assert_eq!(f["fibre_diameter_mm"], 0.0, "{f}");
        let a = f["bands"]["green"]["albedo"].as_f64().unwrap();
        assert!(a > 0.9 && a < 1.0, "{pm}: albedo {a}");
        // Database, pigment fit, recipe.
        let db = p(&format!("db-{pm}.json"));
        let set = p(&format!("set-{pm}.json"));
        let d = model_only_database(&db, "3", &["--profile-model", pm]);
        let fit = json(&[
            "pigments",
            "fit",
            &db,
            "--out",
            &set,
            "--profile-model",
            pm,
            "--json",
        ]);
        assert_eq!(fit["profile_model"], pm);
        let target = p(&format!("target-{pm}.json"));
        std::fs::write(&target, d["samples"][8]["measurement"].to_string()).unwrap();
        let r = json(&[
            "recipe",
            &target,
            "--pigments",
            &set,
            "--profile-model",
            pm,
            "--json",
        ]);
        assert_eq!(r["profile_model"], pm, "{r}");
        assert!(r["fractions"]["white"].as_f64().unwrap() > 0.0);
        // The editor.
        let e = json(&[
            "edit",
            "variations",
            "data/recipes/papas2013-table2/white-chocolate.json",
            "--pigments",
            "data/pigments/papas2013-table1.json",
            "--profile-model",
            pm,
            "--json",
        ]);
        assert_eq!(e["profile_model"], pm);
        assert!(e["current"]["lab"]["L"].as_f64().unwrap() > 0.0);
    }
    assert!(Path::new(&p("set-mc.json")).exists());
}

#[test]
fn bad_profile_models_and_fibres_are_refused() {
    let e = fails(&[
        "measure",
        "fit",
        "data/examples/measurement.json",
        "--profile-model",
        "diffusion",
    ]);
    assert!(e.contains("qd") && e.contains("mc"), "{e}");
    let e = fails(&[
        "measure",
        "fit",
        "data/examples/measurement.json",
        "--fibre-mm=-1",
    ]);
    assert!(e.contains("fibre diameter"), "{e}");
}
