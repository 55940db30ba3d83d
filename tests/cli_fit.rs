//! The fitting commands end to end: `simulate database` (model-consistent, fast), `pigments fit`,
//! `recipe` (its documented JSON keys), and their bad-input errors.

use std::path::Path;
mod support;
use support::cli::{fails as err, ok};

#[test]
fn database_pigment_fit_and_recipe() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).display().to_string();
    let table1 = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data/pigments/papas2013-table1.json")
        .display()
        .to_string();
    ok(&[
        "simulate",
        "database",
        "--pigments",
        &table1,
        "--out",
        &p("db.json"),
        "--model-only",
        "--levels",
        "3",
        "--json",
    ]);
    let fit: serde_json::Value = serde_json::from_str(&ok(&[
        "pigments",
        "fit",
        &p("db.json"),
        "--out",
        &p("set.json"),
        "--json",
    ]))
    .unwrap();
    assert!(
        fit["set"]["pigments"]["white"]["sigma_s"]
            .as_array()
            .unwrap()
            .len()
            == 5
    );
    assert!(
        fit["samples"].as_array().unwrap().len() == 4 + 5 * 3,
        "white set of levels + 1, five colour sets of 3"
    );
    assert!(Path::new(&p("set.json")).exists());

    // A target: one of the database's measurements.
    let db: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p("db.json")).unwrap()).unwrap();
    let target = &db["samples"][8]["measurement"];
    std::fs::write(p("target.json"), target.to_string()).unwrap();
    let out: serde_json::Value = serde_json::from_str(&ok(&[
        "recipe",
        &p("target.json"),
        "--pigments",
        &p("set.json"),
        "--json",
    ]))
    .unwrap();
    for key in [
        "fractions",
        "predicted",
        "distance",
        "in_gamut",
        "iterations",
        "seconds",
    ] {
        assert!(out.get(key).is_some(), "missing key {key}: {out}");
    }
    assert!(out["fractions"]["white"].as_f64().unwrap() > 0.0);
    assert!(out["predicted"]["blue"]["reflectance"].as_f64().is_some());
    assert!(
        out["predicted"]["red"]["profile"]["r_mm"]
            .as_array()
            .unwrap()
            .len()
            >= 3
    );
    let human = ok(&[
        "recipe",
        &p("target.json"),
        "--pigments",
        &p("set.json"),
        "--max-total",
        "0.05",
    ]);
    assert!(human.contains("white") && human.contains('%'), "{human}");

    // Bad input.
    assert!(err(&[
        "recipe",
        &p("target.json"),
        "--pigments",
        &p("set.json"),
        "--thickness",
        "0"
    ])
    .contains("must be > 0 mm"));
    assert!(err(&[
        "recipe",
        &p("target.json"),
        "--pigments",
        &p("set.json"),
        "--method",
        "local"
    ])
    .contains("--database"));
    // The local method's weights: a known name or a clear error; and only with --method local.
    let (target, set, db) = (p("target.json"), p("set.json"), p("db.json"));
    let local = |w: &'static str| -> Vec<&str> {
        vec![
            "recipe",
            &target,
            "--pigments",
            &set,
            "--method",
            "local",
            "--database",
            &db,
            "--local-weights",
            w,
        ]
    };
    assert!(err(&local("z")).contains("unknown local weights 'z'"));
    assert!(err(&[
        "recipe",
        &target,
        "--pigments",
        &set,
        "--local-weights",
        "paper"
    ])
    .contains("add --method local"));
    let out: serde_json::Value =
        serde_json::from_str(&ok(&[local("similarity"), vec!["--json"]].concat())).unwrap();
    assert!(
        out["model"]
            .as_str()
            .unwrap()
            .contains("similarity weights"),
        "{out}"
    );
    assert!(err(&["recipe", &p("target.json")]).contains("--pigments"));
    assert!(
        err(&["--db", &p("lab.sqlite"), "recipe", &p("target.json")]).contains("no lab database")
    );
    assert!(
        err(&["pigments", "fit", &p("missing.json"), "--out", &p("x.json")])
            .contains("missing.json")
    );
}
