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

/// `db backup` run as its own process while this test process keeps committing weighings to the
/// same file: every copy opens, passes `db check`, and holds a prefix of the weighings (no torn
/// or half-written transaction), and the writer did commit while each backup ran.
#[test]
fn backup_taken_while_another_process_writes_opens_and_passes_check() {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    use std::sync::Arc;
    use tintlab_store::{
        ContainerKind, MaterialKind, NewLot, NewMaterial, NewWeighing, Source, Store, Target,
    };

    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lab.sqlite");
    {
        let mut s = Store::open(&db).unwrap();
        s.add_material(&NewMaterial::new("partA", MaterialKind::BaseA))
            .unwrap();
        s.add_lot(&NewLot {
            material: "partA".into(),
            lot_number: "A1".into(),
            received: "2026-01-01".parse().unwrap(),
            expiry: None,
        })
        .unwrap();
        s.record_weighing(&NewWeighing::simple(
            Source::lot("partA", "A1"),
            Target::new_or_existing("BASE", ContainerKind::BaseStock),
            100_000.0,
            "alice",
        ))
        .unwrap();
    }
    let stop = Arc::new(AtomicBool::new(false));
    let written = Arc::new(AtomicUsize::new(1));
    let writer = {
        let (stop, written, db) = (stop.clone(), written.clone(), db.clone());
        std::thread::spawn(move || {
            let mut s = Store::open(&db).unwrap();
            let mut i = 0usize;
            while !stop.load(Ordering::SeqCst) {
                // A new container every 10 weighings: inserts into several tables per commit.
                s.record_weighing(&NewWeighing::simple(
                    Source::container("BASE"),
                    Target::new_or_existing(format!("D{}", i / 10), ContainerKind::Dilution),
                    0.5,
                    "writer",
                ))
                .unwrap();
                i += 1;
                written.fetch_add(1, Ordering::SeqCst);
            }
        })
    };
    while written.load(Ordering::SeqCst) < 50 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let mut last = 0;
    for k in 0..5 {
        let copy = dir.path().join(format!("backup-{k}.sqlite"));
        let before = written.load(Ordering::SeqCst);
        ok(&db, &["db", "backup", copy.to_str().unwrap()]);
        let after = written.load(Ordering::SeqCst);
        assert!(
            after > before,
            "backup {k}: the writer committed nothing while the backup ran ({before} weighings)"
        );
        let check = json(&copy, &["db", "check", "--json"]);
        assert_eq!(check["problems"].as_array().unwrap().len(), 0, "{check}");
        let n = check["weighings_checked"].as_u64().unwrap() as usize;
        assert!(
            (before..=after).contains(&n) && n >= last,
            "backup {k}: {n} weighings, the writer had committed {before} before and {after} after"
        );
        last = n;
        // The copy's weighings are the source's first n, unchanged.
        let (src, cp) = (Store::open(&db).unwrap(), Store::open(&copy).unwrap());
        let (all, copied) = (src.weighings().unwrap(), cp.weighings().unwrap());
        assert_eq!(copied[..], all[..n], "backup {k}");
    }
    stop.store(true, Ordering::SeqCst);
    writer.join().unwrap();
}
