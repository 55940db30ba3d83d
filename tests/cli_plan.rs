//! `tintlab plan` end to end: the documented JSON keys, the readable output, --out, shelf stock from
//! a file and from a lab database, and clear errors.

use std::collections::BTreeMap;

use support::cli::{fails, root, run};
use tintlab_dilution::Plan;

mod support;

fn table2() -> String {
    root()
        .join("data/recipes/papas2013-table2.json")
        .display()
        .to_string()
}

#[test]
fn json_has_the_documented_keys() {
    let out = run(&["plan", &table2(), "--mass", "300", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in ["steps", "parts", "weighings", "waste_grams", "dropped"] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    let step = &v["steps"][0];
    for k in ["id", "label", "inputs", "fractions", "total_grams", "feeds"] {
        assert!(step.get(k).is_some(), "missing step key {k}");
    }
    assert!(step["inputs"][0].get("from").is_some() && step["inputs"][0].get("grams").is_some());
    assert_eq!(v["parts"].as_array().unwrap().len(), 9);
    for k in ["recipe", "label", "fractions", "relative_error"] {
        assert!(v["parts"][0].get(k).is_some(), "missing part key {k}");
    }
    let plan: Plan = serde_json::from_value(v).unwrap();
    assert!(plan.weighings > 9 * 5);
}

#[test]
fn human_output_and_out_file() {
    let dir = tempfile::tempdir().unwrap();
    let out_path = dir.path().join("plan.json");
    let one = root()
        .join("data/recipes/papas2013-table2/low-fat-milk.json")
        .display()
        .to_string();
    let out = run(&[
        "plan",
        &one,
        "--count",
        "2",
        "--out",
        out_path.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "Dilution tree",
        "Steps in working order",
        "master batch green 5 %",
        "catalyst (part B)",
        " g",
        "+- ",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
    let plan: Plan = serde_json::from_str(&std::fs::read_to_string(&out_path).unwrap()).unwrap();
    assert_eq!(plan.parts.len(), 1);
    assert_eq!(plan.parts[0].count, 2);
    // Two 300 g parts from one 600 g mix: catalyst 600 / 11 g.
    let last = plan.steps.last().unwrap();
    assert!((last.total_grams - 600.0).abs() < 1e-9);
    assert!((last.inputs.last().unwrap().grams - 600.0 / 11.0).abs() < 1e-9);
}

#[test]
fn stock_file_is_reused() {
    let stock = root()
        .join("data/examples/stock-example.json")
        .display()
        .to_string();
    let out = run(&[
        "plan",
        &table2(),
        "--stock",
        &stock,
        "--today",
        "2026-12-13",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let with: Plan = serde_json::from_slice(&out.stdout).unwrap();
    let out = run(&["plan", &table2(), "--json"]);
    let without: Plan = serde_json::from_slice(&out.stdout).unwrap();
    let used: Vec<&str> = with.stock_used.iter().map(|s| s.label.as_str()).collect();
    assert!(
        used.contains(&"G-0042") && used.contains(&"B-0017"),
        "{used:?}"
    );
    let skipped: BTreeMap<&str, &str> = with
        .stock_skipped
        .iter()
        .map(|s| (s.label.as_str(), s.reason.as_str()))
        .collect();
    assert!(skipped["Y-0008"].contains("expired"));
    assert!(skipped["MIX-0003"].contains("2 pigments"));
    assert!(with.weighings < without.weighings);
    for u in &with.stock_used {
        assert!(u.grams_taken <= u.grams_before);
    }
}

#[test]
fn stock_from_lab_database() {
    use tintlab_store::{
        ContainerKind, MaterialKind, NewContainer, NewMaterial, OpeningContents, Store,
    };
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lab.sqlite");
    {
        let mut store = Store::open(&db).unwrap();
        for (name, kind) in [
            ("base", MaterialKind::BaseA),
            ("green", MaterialKind::Pigment),
        ] {
            store
                .add_material(&NewMaterial {
                    name: name.into(),
                    kind,
                    supplier: None,
                    colour_ref: None,
                    mix_ratio_a_per_b: None,
                })
                .unwrap();
        }
        let contents = OpeningContents {
            mass_g: 60.0,
            fractions: BTreeMap::from([("green".to_string(), 0.05 / 2048.0)]),
            remainder: Some("base".into()),
        };
        store
            .add_container(
                "G-DB-1",
                &NewContainer::of_kind(ContainerKind::Dilution),
                Some(&contents),
            )
            .unwrap();
    }
    let one = root()
        .join("data/recipes/papas2013-table2/low-fat-milk.json")
        .display()
        .to_string();
    let out = run(&["--db", db.to_str().unwrap(), "plan", &one, "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let plan: Plan = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(plan.stock_used.len(), 1, "{:?}", plan.stock_skipped);
    assert_eq!(plan.stock_used[0].label, "G-DB-1");
    // The whole green ladder (11 halvings) comes off the shelf: 37 - 22 weighings.
    assert_eq!(plan.weighings, 15);
}

#[test]
fn clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(
        &bad,
        r#"{"name": "too much", "fractions": {"white": 0.04, "yellow": 0.02}}"#,
    )
    .unwrap();
    let stock = root()
        .join("data/examples/stock-example.json")
        .display()
        .to_string();
    let db = dir.path().join("none.sqlite");
    let table2 = table2();
    let cases: [(Vec<&str>, &[&str]); 4] = [
        (
            vec!["plan", bad.to_str().unwrap()],
            &["cure limit", "too much"],
        ),
        (
            vec!["plan", &table2, "--mass", "60"],
            &["too small", "would work"],
        ),
        (
            vec![
                "--db",
                db.to_str().unwrap(),
                "plan",
                &table2,
                "--stock",
                &stock,
            ],
            &["not both"],
        ),
        (
            vec!["--db", db.to_str().unwrap(), "plan", &table2],
            &["no lab database"],
        ),
    ];
    for (args, needles) in cases {
        let err = fails(&args);
        for n in needles {
            assert!(err.contains(n), "{args:?}: {n:?} missing from {err}");
        }
    }
    assert!(!db.exists(), "planning must not create a database");
}
