//! Bench decisions (schema 3): a decision is recorded with what was shown and placed after the
//! plan's newest weighing; bad input is refused with nothing written; the rows are append-only
//! and `db check` finds one placed after another plan's weighing;
//! and a database at schema version 2, full of rows in every table, upgrades to 3 with every row
//! kept (compared table by table with the version-2 file and its backup).

mod common;
use common::*;
use rusqlite::Connection;
use serde_json::json;
use tintlab_store::*;

fn decision(plan_id: PlanId) -> NewDecision {
    NewDecision {
        plan_id,
        step_id: "s2".into(),
        decision: DecisionKind::Accepted,
        reason: "the over-pour of red leaves no room for the base".into(),
        targets_g: vec![2.2, 70.0, 8.0],
        proposal: Some(json!({"recipe": "pink-1", "rows": [{"name": "base", "proposed_g": 70.0}]})),
        delta_e00_proposed: Some(0.4),
        delta_e00_declined: Some(1.7),
        summary: "re-optimised pink-1 at s2: accepted".into(),
        operator: "alice".into(),
    }
}

fn plan_weighing(s: &mut Store, plan: PlanId, step: &str, g: f64) -> WeighingId {
    let mut w = NewWeighing::simple(
        Source::container("BASE"),
        // Each plan run makes its own container.
        Target::new_or_existing(format!("F{plan}"), ContainerKind::FinalMix),
        g,
        "alice",
    );
    w.plan_id = Some(plan);
    w.step_id = Some(step.into());
    s.record_weighing(&w).unwrap().weighing_id
}

#[test]
fn a_decision_is_kept_whole_and_placed_after_the_newest_weighing() {
    let mut lab = lab();
    let s = &mut lab.store;
    let plan = s
        .save_plan("p", &json!({"steps": []}), PlanStatus::Active)
        .unwrap();
    let other = s
        .save_plan("q", &json!({"steps": []}), PlanStatus::Active)
        .unwrap();
    // Before any weighing of the plan (another plan's weighing does not count).
    plan_weighing(s, other, "s1", 5.0);
    let first = s.record_decision(&decision(plan)).unwrap();
    let w1 = plan_weighing(s, plan, "s2", 10.0);
    let w2 = plan_weighing(s, plan, "s2", 3.0);
    let mut declined = decision(plan);
    declined.decision = DecisionKind::Declined;
    declined.proposal = None;
    declined.delta_e00_proposed = None;
    declined.delta_e00_declined = None;
    let second = s.record_decision(&declined).unwrap();
    assert!(second > first);

    let list = s.decisions(plan).unwrap();
    assert_eq!(list.len(), 2);
    assert_eq!(list[0].id, first);
    assert_eq!(list[0].after_weighing_id, None);
    assert_eq!(list[0].decision, DecisionKind::Accepted);
    assert_eq!(list[0].targets_g, vec![2.2, 70.0, 8.0]);
    assert_eq!(list[0].proposal, decision(plan).proposal);
    assert_eq!(list[0].delta_e00_proposed, Some(0.4));
    assert_eq!(list[0].delta_e00_declined, Some(1.7));
    assert_eq!(list[0].operator, "alice");
    assert_eq!(list[0].reason, decision(plan).reason);
    assert_eq!(list[1].after_weighing_id, Some(w2));
    assert!(w2 > w1);
    assert_eq!(list[1].decision, DecisionKind::Declined);
    assert_eq!(list[1].proposal, None);
    assert!(s.decisions(other).unwrap().is_empty());
    assert!(matches!(
        s.decisions(999).unwrap_err(),
        StoreError::UnknownPlan(999)
    ));
    // The JSON key names the status command shows.
    let v = serde_json::to_value(&list[0]).unwrap();
    assert_eq!(v["decision"], "accepted");
    assert_eq!(v["delta_e00_proposed"], 0.4);
    assert_check_ok(s);
}

#[test]
fn bad_decisions_are_refused_and_write_nothing() {
    let mut lab = lab();
    let s = &mut lab.store;
    let plan = s
        .save_plan("p", &json!({"steps": []}), PlanStatus::Active)
        .unwrap();
    let cases: Vec<(NewDecision, &str)> = vec![
        (
            NewDecision {
                plan_id: 42,
                ..decision(plan)
            },
            "no plan with id 42",
        ),
        (
            NewDecision {
                step_id: "  ".into(),
                ..decision(plan)
            },
            "a step id must not be empty",
        ),
        (
            NewDecision {
                operator: "".into(),
                ..decision(plan)
            },
            "an operator name must not be empty",
        ),
        (
            NewDecision {
                targets_g: vec![],
                ..decision(plan)
            },
            "one per input",
        ),
        (
            NewDecision {
                targets_g: vec![1.0, f64::NAN],
                ..decision(plan)
            },
            "finite number of grams",
        ),
        (
            NewDecision {
                targets_g: vec![-1.0],
                ..decision(plan)
            },
            "finite number of grams",
        ),
        (
            NewDecision {
                delta_e00_declined: Some(f64::INFINITY),
                ..decision(plan)
            },
            "declined part",
        ),
        (
            NewDecision {
                summary: " ".into(),
                ..decision(plan)
            },
            "summary",
        ),
    ];
    for (d, want) in cases {
        let e = s.record_decision(&d).unwrap_err().to_string();
        assert!(e.contains(want), "{d:?}: {e}");
    }
    assert!(s.decisions(plan).unwrap().is_empty());
}

#[test]
fn decisions_are_append_only() {
    let mut lab = lab();
    let s = &mut lab.store;
    let plan = s
        .save_plan("p", &json!({"steps": []}), PlanStatus::Active)
        .unwrap();
    s.record_decision(&decision(plan)).unwrap();
    for sql in [
        "UPDATE bench_decisions SET decision = 'declined'",
        "DELETE FROM bench_decisions",
    ] {
        let e = s.connection().execute(sql, []).unwrap_err().to_string();
        assert!(e.contains("append-only"), "{sql}: {e}");
    }
    assert_eq!(s.decisions(plan).unwrap().len(), 1);
    assert_check_ok(s);
    // A row written around the API, placed after another plan's weighing: `db check` says so.
    let other = s
        .save_plan("q", &json!({"steps": []}), PlanStatus::Active)
        .unwrap();
    let w = plan_weighing(s, other, "s1", 5.0);
    s.connection()
        .execute(
            "INSERT INTO bench_decisions (plan_id, step_id, after_weighing_id, decision, reason, \
             targets_g_json, summary, operator, created) \
             VALUES (?1, 's2', ?2, 'declined', 'r', '[1.0]', 'x', 'bob', '2026-01-01T00:00:00Z')",
            rusqlite::params![plan, w],
        )
        .unwrap();
    let r = s.check().unwrap();
    assert_eq!(r.problems.len(), 1, "{:?}", r.problems);
    assert!(
        r.problems[0].message.contains(&format!("weighing {w}")),
        "{:?}",
        r.problems
    );
}

/// Every row of every table, as text, in a stable order.
fn dump(conn: &Connection) -> Vec<(String, Vec<String>)> {
    let tables: Vec<String> = conn
        .prepare("SELECT name FROM sqlite_master WHERE type = 'table' AND name NOT LIKE 'sqlite_%' ORDER BY name")
        .unwrap()
        .query_map([], |r| r.get(0))
        .unwrap()
        .collect::<rusqlite::Result<_>>()
        .unwrap();
    tables
        .into_iter()
        .map(|t| {
            let mut st = conn.prepare(&format!("SELECT * FROM \"{t}\"")).unwrap();
            let n = st.column_count();
            let mut rows: Vec<String> = st
                .query_map([], |r| {
                    let cells: Vec<String> = (0..n)
                        .map(|i| format!("{:?}", r.get_ref(i).unwrap()))
                        .collect();
                    Ok(cells.join("|"))
                })
                .unwrap()
                .collect::<rusqlite::Result<_>>()
                .unwrap();
            rows.sort();
            (t, rows)
        })
        .collect()
}

#[test]
fn upgrading_a_schema_2_lab_keeps_every_row() {
    let dir = tempfile::tempdir().unwrap();
    let path = db_path(&dir);
    {
        // A lab with rows in every table of schema 2, made by this build and then taken back to
        // version 2 (the migration's down.sql drops only the new table).
        let mut s = Store::open(&path).unwrap();
        seed(&mut s);
        let plan = s
            .save_plan(
                "batch",
                &json!({"steps": [{"id": "s1"}]}),
                PlanStatus::Active,
            )
            .unwrap();
        plan_weighing(&mut s, plan, "s1", 20.0);
        let mut w = NewWeighing::simple(
            Source::lot("red", "R1"),
            Target::new_or_existing("M-red", ContainerKind::MasterBatch),
            5.0,
            "bob",
        );
        w.note = Some("first pigment".into());
        s.record_weighing(&w).unwrap();
        s.record_weighing(&NewWeighing::simple(
            Source::container("M-red"),
            Target::new_or_existing("R1", ContainerKind::CuredSample),
            2.0,
            "bob",
        ))
        .unwrap();
        s.save_target(&json!({"name": "pink", "thickness_mm": 5.0, "bands": {}}))
            .unwrap();
        s.save_recipe(&json!({"name": "pink-1", "fractions": {"red": 0.01}}))
            .unwrap();
        s.save_pigment_set(&json!({"name": "set-a", "pigments": {}}), "test")
            .unwrap();
        s.record_replica(&NewReplica {
            sample: "R1".into(),
            target: "pink".into(),
            recipe: json!({"name": "pink-1", "fractions": {"red": 0.01}}),
            recipe_name: Some("pink-1".into()),
            plan_id: None,
            pigment_set: Some("set-a".into()),
            thickness_mm: Some(5.0),
        })
        .unwrap();
    }
    let before = {
        let mut conn = Connection::open(&path).unwrap();
        MIGRATIONS.to_version(&mut conn, 2).unwrap();
        let v: i64 = conn
            .query_row("PRAGMA user_version", [], |r| r.get(0))
            .unwrap();
        assert_eq!(v, 2);
        let d = dump(&conn);
        assert!(d.iter().all(|(t, _)| t != "bench_decisions"));
        for t in [
            "materials",
            "lots",
            "containers",
            "container_components",
            "plans",
            "weighings",
            "movements",
            "movement_components",
            "samples",
            "targets",
            "recipes",
            "pigment_sets",
            "replicas",
        ] {
            let rows = &d.iter().find(|(name, _)| name == t).expect(t).1;
            assert!(!rows.is_empty(), "the version-2 lab has rows in {t}");
        }
        d
    };

    let mut s = Store::open(&path).unwrap();
    assert_eq!(s.open_report().from_version, 2);
    assert_eq!(
        s.schema_version().unwrap(),
        tintlab_store::open::latest_version()
    );
    let backup = s.open_report().backup.clone().expect("a backup first");
    let after = dump(s.connection());
    let (new, kept): (Vec<_>, Vec<_>) = after
        .into_iter()
        .partition(|(t, _)| t == "bench_decisions" || t == "recipe_records");
    assert_eq!(kept, before, "every table of schema 2 with every row");
    assert_eq!(
        new,
        vec![
            ("bench_decisions".to_string(), vec![]),
            ("recipe_records".to_string(), vec![])
        ]
    );
    assert_eq!(
        dump(&Connection::open(&backup).unwrap()),
        before,
        "the backup is the version-2 file"
    );
    assert_check_ok(&s);
    // The upgraded lab takes decisions.
    let plan = s.plans().unwrap()[0].id;
    s.record_decision(&decision(plan)).unwrap();
    assert_eq!(s.decisions(plan).unwrap().len(), 1);
}
