//! The inventory at the command line: `db init|check|backup` and `stock ...`, run as the real
//! binary on a real file, with `--db` before and after the subcommand.

use std::path::Path;

mod support;
use support::cli::{fails_db as fails, json_db as json, ok_db as ok, run_db as tintlab};

#[test]
fn inventory_workflow() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lab.sqlite");
    assert!(fails(&db, &["stock", "list"]).contains("tintlab db init"));
    let init = json(&db, &["db", "init", "--json"]);
    assert_eq!(init["created"], true);
    assert!(ok(&db, &["db", "init"]).contains("up to date"));

    ok(
        &db,
        &[
            "stock",
            "add",
            "material",
            "white",
            "--kind",
            "pigment",
            "--colour-ref",
            "Pantone White C",
        ],
    );
    ok(
        &db,
        &["stock", "add", "material", "partA", "--kind", "base_a"],
    );
    let cat = json(
        &db,
        &[
            "stock",
            "add",
            "material",
            "partB",
            "--kind",
            "catalyst_b",
            "--json",
        ],
    );
    assert_eq!(cat["mix_ratio_a_per_b"], 10.0);
    ok(
        &db,
        &[
            "stock",
            "add",
            "lot",
            "--material",
            "white",
            "--lot",
            "W1",
            "--received",
            "2026-11-01",
        ],
    );
    let lot = tintlab(
        &db,
        &[
            "stock",
            "add",
            "lot",
            "--material",
            "partA",
            "--lot",
            "A-OLD",
            "--received",
            "2019-01-01",
            "--expiry",
            "2020-01-01",
            "--into",
            "BASE",
            "--grams",
            "1000",
        ],
    );
    assert!(lot.status.success());
    assert!(String::from_utf8_lossy(&lot.stderr)
        .contains("warning: lot A-OLD of partA expired on 2020-01-01"));

    let mb = json(
        &db,
        &[
            "stock",
            "add",
            "master-batch",
            "MB-W",
            "--pigment",
            "white:W1",
            "--pigment-g",
            "10",
            "--base",
            "BASE",
            "--base-g",
            "190",
            "--json",
        ],
    );
    assert_eq!(mb["container"]["mass_g"], 200.0);
    assert_eq!(mb["container"]["pigment_fractions"]["white"], 0.05);
    let w = json(
        &db,
        &[
            "stock", "add", "weighing", "--from", "MB-W", "--into", "D1", "--grams", "20",
            "--kind", "dilution", "--json",
        ],
    );
    assert_eq!(w["container"]["mass_g"], 20.0);
    ok(
        &db,
        &[
            "stock", "add", "weighing", "--from", "BASE", "--into", "D1", "--grams", "20",
        ],
    );

    let list = json(&db, &["stock", "list", "--json"]);
    let d1 = list["containers"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["label"] == "D1")
        .unwrap()
        .clone();
    assert!((d1["pigment_fractions"]["white"].as_f64().unwrap() - 0.025).abs() < 1e-12);
    assert_eq!(d1["parents"].as_array().unwrap().len(), 2);
    let text = ok(&db, &["stock", "list"]);
    assert!(
        text.contains("MB-W") && text.contains("180.0000 g") && text.contains("white 5.000 %"),
        "{text}"
    );
    let show = json(&db, &["stock", "show", "D1", "--json"]);
    assert_eq!(show["ancestry"].as_array().unwrap().len(), 6, "{show}");
    let show_text = ok(&db, &["stock", "show", "D1"]);
    assert!(
        show_text.contains("lineage:") && show_text.contains("white lot W1"),
        "{show_text}"
    );

    // Bad input: clear errors, nothing changed.
    let before = ok(&db, &["stock", "list", "--json"]);
    assert!(fails(&db, &["stock", "show", "NOPE"]).contains("no container labelled 'NOPE'"));
    assert!(fails(
        &db,
        &["stock", "add", "weighing", "--from", "BASE", "--into", "D1", "--grams", "-5"]
    )
    .contains("must be a finite number of grams"));
    assert!(fails(
        &db,
        &["stock", "add", "weighing", "--from", "BASE", "--into", "D1", "--grams", "NaN"]
    )
    .contains("must be a finite number of grams"));
    assert!(fails(
        &db,
        &["stock", "add", "weighing", "--from", "D1", "--into", "BASE", "--grams", "41"]
    )
    .contains("holds 40.0000 g"));
    assert!(fails(
        &db,
        &[
            "stock",
            "add",
            "container",
            "OLD",
            "--kind",
            "dilution",
            "--mass-g",
            "5",
            "--composition",
            "white=0.7;partA=0.6"
        ]
    )
    .contains("exceeds 100 %"));
    assert_eq!(ok(&db, &["stock", "list", "--json"]), before);

    let corr = json(&db, &["stock", "correct", "5", "--grams", "19.5", "--json"]);
    assert_eq!(corr["container"]["mass_g"], 39.5);
    let disc = json(&db, &["stock", "discard", "D1", "--json"]);
    assert_eq!(disc["state"], "discarded");
    let check = json(&db, &["db", "check", "--json"]);
    assert_eq!(check["problems"].as_array().unwrap().len(), 0, "{check}");

    // Export, import into a fresh database, and the same listing comes back.
    let (lots, containers) = (
        dir.path().join("lots.csv"),
        dir.path().join("containers.csv"),
    );
    ok(
        &db,
        &[
            "stock",
            "export",
            "--lots",
            lots.to_str().unwrap(),
            "--containers",
            containers.to_str().unwrap(),
        ],
    );
    let db2 = dir.path().join("copy.sqlite");
    ok(&db2, &["db", "init"]);
    let imp = json(
        &db2,
        &[
            "stock",
            "import",
            "--lots",
            lots.to_str().unwrap(),
            "--containers",
            containers.to_str().unwrap(),
            "--json",
        ],
    );
    assert_eq!(imp["containers_added"], 3);
    let masses = |db: &Path| -> Vec<(String, f64)> {
        json(db, &["stock", "list", "--json"])["containers"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| {
                (
                    c["label"].as_str().unwrap().to_string(),
                    c["mass_g"].as_f64().unwrap(),
                )
            })
            .collect()
    };
    assert_eq!(masses(&db), masses(&db2));

    // Backup, then a tampered file fails the check with a non-zero exit.
    let copy = dir.path().join("backup.sqlite");
    ok(&db, &["db", "backup", copy.to_str().unwrap()]);
    assert!(fails(&db, &["db", "backup", copy.to_str().unwrap()]).contains("already exists"));
    {
        let s = tintlab_store::Store::open(&copy).unwrap();
        s.connection()
            .execute(
                "UPDATE containers SET mass_ng = mass_ng + 1 WHERE label = 'BASE'",
                [],
            )
            .unwrap();
    }
    let o = tintlab(&copy, &["db", "check"]);
    assert!(!o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("PROBLEM container BASE"), "{out}");
    assert!(String::from_utf8_lossy(&o.stderr).contains("problem(s) found"));
    // --db before the subcommand works too.
    let o = support::cli::tintlab()
        .arg("--db")
        .arg(&db)
        .args(["db", "check"])
        .env("TINTLAB_LOG_FILE", dir.path().join("x.log"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn info_reports_the_log_file_in_use() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lab.db");
    // TINTLAB_LOG_FILE (set by the helper) is what `--log-file` reads from the environment.
    let v = json(&db, &["info", "--json"]);
    assert_eq!(
        v["log_file"].as_str().unwrap(),
        db.with_extension("log").display().to_string()
    );
    assert_eq!(v["db"].as_str().unwrap(), db.display().to_string());
    let other = dir.path().join("other.log");
    // (--log-file wins over the TINTLAB_LOG_FILE the shared command sets.)
    let o = support::cli::tintlab()
        .args(["--log-file"])
        .arg(&other)
        .args(["info", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["log_file"].as_str().unwrap(), other.display().to_string());
    assert!(other.exists(), "the log file given is the one written");
}
