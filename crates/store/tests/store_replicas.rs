//! Replicas and the pigment-set listing (`recipe --db`): a replica's as-made
//! composition comes from its weighings through the dilution lineage (checked against fractions
//! worked out by hand from the grams poured), an over-pour shows in it, later additions to the
//! stock it came from do not; bad input is refused with the database unchanged; a database made
//! with schema version 1 only upgrades with its data kept.

mod common;
use common::*;
use rusqlite::Connection;
use serde_json::json;
use tintlab_store::*;

fn pour(s: &mut Store, from: Source, to: Target, g: f64, plan: Option<PlanId>) -> Recorded {
    let mut w = NewWeighing::simple(from, to, g, "alice");
    w.plan_id = plan;
    s.record_weighing(&w).unwrap()
}

/// Master batches of 5 % white and 5 % red, a 1 % white dilution, a plan, and its final mix F1
/// made with `red_master_g` of the red master batch (2.0 g planned), 30 g poured into sample R1.
/// Returns the plan id.
fn make_replica_lab(s: &mut Store, red_master_g: f64) -> PlanId {
    let lot = |m: &str, l: &str| Source::lot(m, l);
    pour(
        s,
        lot("white", "W1"),
        Target::new_or_existing("M-white", ContainerKind::MasterBatch),
        5.0,
        None,
    );
    pour(
        s,
        Source::container("BASE"),
        Target::existing("M-white"),
        95.0,
        None,
    );
    pour(
        s,
        lot("red", "R1"),
        Target::new_or_existing("M-red", ContainerKind::MasterBatch),
        5.0,
        None,
    );
    pour(
        s,
        Source::container("BASE"),
        Target::existing("M-red"),
        95.0,
        None,
    );
    pour(
        s,
        Source::container("M-white"),
        Target::new_or_existing("D-white-1", ContainerKind::Dilution),
        20.0,
        None,
    );
    pour(
        s,
        Source::container("BASE"),
        Target::existing("D-white-1"),
        80.0,
        None,
    );
    let plan = s
        .save_plan("replica batch", &json!({"steps": []}), PlanStatus::Active)
        .unwrap();
    let f1 = || Target::new_or_existing("F1", ContainerKind::FinalMix);
    pour(s, Source::container("D-white-1"), f1(), 10.0, Some(plan));
    pour(
        s,
        Source::container("M-red"),
        f1(),
        red_master_g,
        Some(plan),
    );
    pour(s, Source::container("BASE"), f1(), 78.0, Some(plan));
    pour(s, lot("partB", "B1"), f1(), 10.0, Some(plan));
    pour(
        s,
        Source::container("F1"),
        Target::new_or_existing("R1", ContainerKind::CuredSample),
        30.0,
        None,
    );
    plan
}

fn target_json(name: &str) -> serde_json::Value {
    json!({"name": name, "thickness_mm": 5.0, "bands": {}})
}

fn recipe() -> serde_json::Value {
    json!({"name": "pink-1", "fractions": {"white": 0.001, "red": 0.001}})
}

fn new_replica(plan: Option<PlanId>) -> NewReplica {
    NewReplica {
        sample: "R1".into(),
        target: "pink".into(),
        recipe: recipe(),
        recipe_name: Some("pink-1".into()),
        plan_id: plan,
        pigment_set: Some("set-a".into()),
        thickness_mm: Some(5.0),
    }
}

fn stocked() -> (Lab, PlanId) {
    let mut lab = lab();
    let s = &mut lab.store;
    let plan = make_replica_lab(s, 2.0);
    s.save_target(&target_json("pink")).unwrap();
    s.save_target(&target_json("teal")).unwrap();
    s.save_recipe(&recipe()).unwrap();
    s.save_pigment_set(&json!({"name": "set-a", "pigments": {}}), "test")
        .unwrap();
    (lab, plan)
}

#[test]
fn as_made_composition_follows_the_dilution_lineage() {
    let (mut lab, plan) = stocked();
    let s = &mut lab.store;
    let r = s.record_replica(&new_replica(Some(plan))).unwrap();
    // Masses are whole nanograms and every take splits them proportionally, so fractions agree
    // with the hand calculation to ~1e-11 (1e-9 allowed).
    // By hand: F1 got 10 g of a 1 % white dilution (20 g of 5 % in 100 g) = 0.1 g white, and
    // 2 g of a 5 % red master batch = 0.1 g red, in 10 + 2 + 78 + 10 = 100 g.
    assert!(
        (r.as_made["white"] - 0.1 / 100.0).abs() < 1e-9,
        "{:?}",
        r.as_made
    );
    assert!(
        (r.as_made["red"] - 0.1 / 100.0).abs() < 1e-9,
        "{:?}",
        r.as_made
    );
    assert!((r.as_made_all["partB"] - 0.1).abs() < 1e-12);
    assert!((r.as_made_all.values().sum::<f64>() - 1.0).abs() < 1e-12);
    assert!((r.made_mass_g - 30.0).abs() < 1e-12);
    assert_eq!(r.target, "pink");
    assert_eq!(r.recipe, recipe());
    assert_eq!(r.recipe_name.as_deref(), Some("pink-1"));
    assert_eq!(r.pigment_set.as_deref(), Some("set-a"));
    assert_eq!(r.plan_id, Some(plan));
    // The weighings that made it: all 12 (the base stock, masters, dilution, final mix, the
    // pour), oldest first.
    let all: Vec<WeighingId> = s.weighings().unwrap().iter().map(|w| w.id).collect();
    assert_eq!(r.weighings, all);
    assert!(r.weighings.windows(2).all(|w| w[0] < w[1]));
    // Adding to the dilution afterwards did not make R1: its record does not change.
    pour(
        s,
        Source::container("M-white"),
        Target::existing("D-white-1"),
        5.0,
        None,
    );
    let again = s.replica("R1").unwrap();
    assert_eq!(again.as_made, r.as_made);
    assert_eq!(again.weighings, r.weighings);
    assert_eq!(s.replicas_of("pink").unwrap(), vec![again]);
    assert!(s.replicas_of("teal").unwrap().is_empty());
    assert_check_ok(s);
}

#[test]
fn an_over_pour_is_what_the_replica_records() {
    let mut lab = lab();
    let s = &mut lab.store;
    // 2.6 g of red master instead of the planned 2.0 g: 0.13 g red in 100.6 g.
    let plan = make_replica_lab(s, 2.6);
    s.save_target(&target_json("pink")).unwrap();
    s.save_recipe(&recipe()).unwrap();
    s.save_pigment_set(&json!({"name": "set-a", "pigments": {}}), "test")
        .unwrap();
    let r = s.record_replica(&new_replica(Some(plan))).unwrap();
    assert!(
        (r.as_made["red"] - 0.13 / 100.6).abs() < 1e-9,
        "{:?}",
        r.as_made
    );
    assert!((r.as_made["white"] - 0.1 / 100.6).abs() < 1e-9);
    assert_eq!(
        r.recipe["fractions"]["red"], 0.001,
        "the planned recipe is kept as it was"
    );
    assert_check_ok(s);
}

#[test]
fn measured_replicas_join_the_fitting_samples() {
    let (mut lab, plan) = stocked();
    let s = &mut lab.store;
    s.record_replica(&new_replica(Some(plan))).unwrap();
    assert!(
        s.fitting_samples().unwrap().samples.is_empty(),
        "not measured yet: not in the fitting database"
    );
    let m1 = json!({"name": "R1 capture 1", "thickness_mm": 5.0, "bands": {}});
    let m2 = json!({"name": "R1 capture 2", "thickness_mm": 5.0, "bands": {}});
    s.add_measurement("R1", &m1).unwrap();
    s.add_measurement("R1", &m2).unwrap();
    // A dilution sample registered with its typed composition, and one known only by its recipe.
    let mut opening = OpeningContents {
        mass_g: 50.0,
        fractions: [("white".to_string(), 0.002)].into(),
        remainder: None,
    };
    s.add_container(
        "DS1",
        &NewContainer::of_kind(ContainerKind::CuredSample),
        Some(&opening),
    )
    .unwrap();
    s.set_sample("DS1", Some(20.0), None, Some("dil-2026"))
        .unwrap();
    s.add_measurement("DS1", &json!({"name": "DS1"})).unwrap();
    s.add_container(
        "DS2",
        &NewContainer::of_kind(ContainerKind::CuredSample),
        None,
    )
    .unwrap();
    s.set_sample(
        "DS2",
        Some(20.0),
        Some(&json!({"fractions": {"red": 0.0001, "white": 0.0005}})),
        Some("dil-2026"),
    )
    .unwrap();
    s.add_measurement("DS2", &json!({"name": "DS2"})).unwrap();
    s.add_container(
        "DS3",
        &NewContainer::of_kind(ContainerKind::CuredSample),
        None,
    )
    .unwrap();
    s.set_sample("DS3", Some(20.0), None, Some("dil-2026"))
        .unwrap();
    s.add_measurement("DS3", &json!({"name": "DS3"})).unwrap();
    opening.fractions.clear();

    let f = s.fitting_samples().unwrap();
    let by: std::collections::BTreeMap<&str, &FittingSample> =
        f.samples.iter().map(|x| (x.label.as_str(), x)).collect();
    assert_eq!(by.len(), 3, "{:?}", f);
    let r1 = by["R1"];
    assert_eq!(r1.set, "replica");
    assert_eq!(r1.replica_of.as_deref(), Some("pink"));
    assert_eq!(r1.pigment_set.as_deref(), Some("set-a"));
    assert_eq!(r1.fractions_from, "weighings");
    assert_eq!(r1.measurement, m2, "the newest measurement");
    assert!((r1.fractions["red"] - 0.001).abs() < 1e-9);
    assert_eq!(by["DS1"].set, "dil-2026");
    assert!((by["DS1"].fractions["white"] - 0.002).abs() < 1e-9);
    assert_eq!(by["DS2"].fractions_from, "recipe");
    assert_eq!(by["DS2"].fractions["red"], 0.0001);
    assert_eq!(f.skipped.len(), 1);
    assert_eq!(f.skipped[0].0, "DS3");
    assert!(f.skipped[0].1.contains("composition is unknown"));
}

#[test]
fn bad_replicas_are_refused_and_change_nothing() {
    let (mut lab, plan) = stocked();
    let s = &mut lab.store;
    let other_plan = s
        .save_plan("other", &json!({}), PlanStatus::Active)
        .unwrap();
    s.add_container(
        "EMPTY",
        &NewContainer::of_kind(ContainerKind::CuredSample),
        None,
    )
    .unwrap();
    let before = (snapshot(s), s.fitting_samples().unwrap());
    let cases: Vec<(NewReplica, &str)> = vec![
        (
            NewReplica {
                sample: "F1".into(),
                ..new_replica(None)
            },
            "cured_sample",
        ),
        (
            NewReplica {
                sample: "NOPE".into(),
                ..new_replica(None)
            },
            "no container labelled 'NOPE'",
        ),
        (
            NewReplica {
                sample: "EMPTY".into(),
                ..new_replica(None)
            },
            "record them first",
        ),
        (
            NewReplica {
                target: "ghost".into(),
                ..new_replica(None)
            },
            "no target named 'ghost'",
        ),
        (
            NewReplica {
                recipe_name: Some("r?".into()),
                ..new_replica(None)
            },
            "no recipe named 'r?'",
        ),
        (
            NewReplica {
                pigment_set: Some("set-z".into()),
                ..new_replica(None)
            },
            "no pigment set named 'set-z'",
        ),
        (
            NewReplica {
                plan_id: Some(other_plan),
                ..new_replica(None)
            },
            "belongs to plan",
        ),
        (
            NewReplica {
                plan_id: Some(999),
                ..new_replica(None)
            },
            "no plan with id 999",
        ),
        (
            NewReplica {
                recipe: json!({"name": "x"}),
                ..new_replica(None)
            },
            "\"fractions\"",
        ),
        (
            NewReplica {
                recipe: json!({"fractions": {"red": -1}}),
                ..new_replica(None)
            },
            "\"fractions\"",
        ),
        (
            NewReplica {
                thickness_mm: Some(0.0),
                ..new_replica(None)
            },
            "thickness",
        ),
    ];
    for (r, msg) in cases {
        let e = s.record_replica(&r).unwrap_err().to_string();
        assert!(e.contains(msg), "expected '{msg}' in: {e}");
        assert_eq!((snapshot(s), s.fitting_samples().unwrap()), before);
    }
    s.record_replica(&new_replica(Some(plan))).unwrap();
    let e = s
        .record_replica(&NewReplica {
            target: "teal".into(),
            ..new_replica(Some(plan))
        })
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("already recorded as a replica of target 'pink'"),
        "{e}"
    );
    let e = s.replica("F1").unwrap_err().to_string();
    assert!(e.contains("not recorded as a replica"), "{e}");
    let e = s.replicas_of("ghost").unwrap_err().to_string();
    assert!(e.contains("no target named 'ghost'"), "{e}");
    // Re-recording for the same target updates the link (here: the plan).
    let r = s.record_replica(&new_replica(None)).unwrap();
    assert_eq!(r.plan_id, None);
}

#[test]
fn pigment_sets_by_name_or_newest() {
    let mut lab = lab();
    let s = &mut lab.store;
    let e = s.choose_pigment_set(None).unwrap_err().to_string();
    assert!(
        e.contains("has no pigment sets yet") && e.contains("--pigments"),
        "{e}"
    );
    let e = s.choose_pigment_set(Some("a")).unwrap_err().to_string();
    assert!(e.contains("has no pigment sets yet"), "{e}");
    s.save_pigment_set(&json!({"name": "a", "v": 1}), "first")
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(5));
    s.save_pigment_set(&json!({"name": "b", "v": 2}), "second")
        .unwrap();
    let list = s.pigment_sets().unwrap();
    assert_eq!(
        list.iter().map(|i| i.name.as_str()).collect::<Vec<_>>(),
        ["b", "a"]
    );
    assert_eq!(list[1].provenance.as_deref(), Some("first"));
    let newest = s.choose_pigment_set(None).unwrap();
    assert_eq!(newest.info.name, "b");
    assert_eq!(newest.set["v"], 2);
    assert_eq!(s.choose_pigment_set(Some("a")).unwrap().set["v"], 1);
    let e = s.choose_pigment_set(Some("c")).unwrap_err().to_string();
    assert!(
        e.contains("no pigment set named 'c'") && e.contains("'b', 'a'"),
        "{e}"
    );
    assert_eq!(s.pigment_set_id("a").unwrap(), Some(list[1].id));
    assert_eq!(s.pigment_set_id("zz").unwrap(), None);
    s.save_target(&target_json("t2")).unwrap();
    s.save_target(&target_json("t1")).unwrap();
    assert_eq!(s.target_names().unwrap(), ["t1", "t2"]);
}

/// A lab database written by a tintlab that knew only schema version 1 (01-init): every kind of
/// record present. Opening it migrates to the latest version, keeps every row, and the old
/// sample can then be recorded as a replica.
#[test]
fn a_version_1_lab_upgrades_without_losing_anything() {
    let dir = tempfile::tempdir().unwrap();
    let path = db_path(&dir);
    {
        let mut conn = Connection::open(&path).unwrap();
        conn.pragma_update(None, "foreign_keys", "ON").unwrap();
        MIGRATIONS.to_version(&mut conn, 1).unwrap();
        let now = "2026-01-02 03:04:05.000+00:00";
        conn.execute_batch(&format!(
            "INSERT INTO materials (id, name, kind, created) VALUES (1, 'white', 'pigment', '{now}'), (2, 'partA', 'base_a', '{now}');
             INSERT INTO lots (id, material_id, lot_number, received, created) VALUES (1, 1, 'W1', '2026-01-01', '{now}'), (2, 2, 'A1', '2026-01-01', '{now}');
             INSERT INTO containers (id, label, kind, mass_ng, version, created) VALUES (1, 'S-old', 'cured_sample', 50000000000, 2, '{now}');
             INSERT INTO weighings (id, source_lot_id, target_container_id, actual_g, actual_ng, stable, operator, created)
                 VALUES (1, 1, 1, 0.1, 100000000, 1, 'bob', '{now}'), (2, 2, 1, 49.9, 49900000000, 1, 'bob', '{now}');
             INSERT INTO movements (id, container_id, kind, delta_ng, weighing_id, created)
                 VALUES (1, 1, 'transfer', 100000000, 1, '{now}'), (2, 1, 'transfer', 49900000000, 2, '{now}');
             INSERT INTO movement_components VALUES (1, 1, 100000000), (2, 2, 49900000000);
             INSERT INTO container_components VALUES (1, 1, 100000000), (1, 2, 49900000000);
             INSERT INTO samples VALUES (1, 8.0, '{{\"fractions\": {{\"white\": 0.002}}}}', 'dil-old');
             INSERT INTO measurements (sample_id, name, measurement_json, created) VALUES (1, 'S-old', '{{\"name\": \"S-old\"}}', '{now}');
             INSERT INTO targets (name, measurement_json, created) VALUES ('old-target', '{{\"name\": \"old-target\"}}', '{now}');
             INSERT INTO pigment_sets (name, pigment_set_json, provenance, created) VALUES ('old-set', '{{\"name\": \"old-set\"}}', 'fit 2025', '{now}');
             INSERT INTO recipes (name, recipe_json, created) VALUES ('old-recipe', '{{\"name\": \"old-recipe\", \"fractions\": {{\"white\": 0.002}}}}', '{now}');
             INSERT INTO plans (id, name, created, plan_json) VALUES (1, 'old plan', '{now}', '{{}}');"
        ))
        .unwrap();
    }
    let tables = |c: &Connection| -> Vec<(String, i64)> {
        let names: Vec<String> = c
            .prepare("SELECT name FROM sqlite_master WHERE type = 'table' AND name NOT LIKE 'sqlite_%' AND name NOT IN ('replicas', 'bench_decisions', 'recipe_records') ORDER BY name")
            .unwrap()
            .query_map([], |r| r.get(0))
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        names
            .into_iter()
            .map(|n| {
                let k: i64 = c
                    .query_row(&format!("SELECT COUNT(*) FROM {n}"), [], |r| r.get(0))
                    .unwrap();
                (n, k)
            })
            .collect()
    };
    let counts_before = tables(&Connection::open(&path).unwrap());
    let mut s = Store::open(&path).unwrap();
    assert_eq!(s.open_report().from_version, 1);
    assert_eq!(
        s.schema_version().unwrap(),
        tintlab_store::open::latest_version()
    );
    assert!(s.open_report().backup.is_some());
    assert_eq!(
        tables(s.connection()),
        counts_before,
        "every old row is still there"
    );
    assert_check_ok(&s);
    assert_eq!(s.target("old-target").unwrap()["name"], "old-target");
    assert_eq!(
        s.choose_pigment_set(None)
            .unwrap()
            .info
            .provenance
            .as_deref(),
        Some("fit 2025")
    );
    assert_eq!(
        s.measurements_in_set("dil-old").unwrap(),
        vec![json!({"name": "S-old"})]
    );
    assert!((s.as_made_fractions("S-old").unwrap()["white"] - 0.002).abs() < 1e-12);
    let f = s.fitting_samples().unwrap();
    assert_eq!(f.samples.len(), 1);
    assert_eq!(f.samples[0].fractions_from, "weighings");
    let r = s
        .record_replica(&NewReplica {
            sample: "S-old".into(),
            target: "old-target".into(),
            recipe: s.recipe("old-recipe").unwrap(),
            recipe_name: Some("old-recipe".into()),
            plan_id: None,
            pigment_set: Some("old-set".into()),
            thickness_mm: Some(8.0),
        })
        .unwrap();
    assert_eq!(r.weighings, vec![1, 2]);
    assert_eq!(s.replicas_of("old-target").unwrap().len(), 1);
}
