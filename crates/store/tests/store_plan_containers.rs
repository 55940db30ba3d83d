//! Container identity: a plan run's weighings never add to a container another plan run made
//! (the weighing is refused with the database unchanged), and `db check` reports a container
//! that holds the weighings of two plan runs (written around the API, as older versions did).

mod common;
use common::*;
use serde_json::json;
use tintlab_store::*;

fn into(label: &str, plan: PlanId, step: &str, g: f64) -> NewWeighing {
    let mut w = NewWeighing::simple(
        Source::container("BASE"),
        Target::new_or_existing(label, ContainerKind::Dilution),
        g,
        "alice",
    );
    w.plan_id = Some(plan);
    w.step_id = Some(step.into());
    w
}

#[test]
fn a_plan_run_does_not_add_to_another_runs_container() {
    let mut lab = lab();
    let s = &mut lab.store;
    let a = s
        .save_plan("a", &json!({"steps": []}), PlanStatus::Active)
        .unwrap();
    let b = s
        .save_plan("b", &json!({"steps": []}), PlanStatus::Active)
        .unwrap();
    s.record_weighing(&into("white 2.5 %", a, "s1", 10.0))
        .unwrap();
    // The same run adds to its own container.
    s.record_weighing(&into("white 2.5 %", a, "s1", 5.0))
        .unwrap();
    let before = snapshot(s);
    let e = s
        .record_weighing(&into("white 2.5 %", b, "s1", 10.0))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("'white 2.5 %'") && e.contains(&format!("made by plan #{a}")),
        "{e}"
    );
    assert_eq!(snapshot(s), before, "nothing written");
    // Its own container takes it; each keeps its own history.
    s.record_weighing(&into("white 2.5 % b", b, "s1", 10.0))
        .unwrap();
    let mine = s.weighings_of("white 2.5 %").unwrap();
    let theirs = s.weighings_of("white 2.5 % b").unwrap();
    assert_eq!(mine.len(), 2);
    assert!(mine.iter().all(|w| w.plan_id == Some(a)), "{mine:?}");
    assert_eq!(theirs.len(), 1);
    assert_eq!(theirs[0].plan_id, Some(b));
    assert_eq!(s.container("white 2.5 %").unwrap().mass_g, 15.0);
    assert_eq!(s.container("white 2.5 % b").unwrap().mass_g, 10.0);
    // A weighing outside any plan may still top up a plan's container.
    s.record_weighing(&NewWeighing::simple(
        Source::container("BASE"),
        Target::existing("white 2.5 %"),
        1.0,
        "alice",
    ))
    .unwrap();
    assert_check_ok(s);
}

#[test]
fn db_check_reports_a_container_filled_by_two_plan_runs() {
    let mut lab = lab();
    let s = &mut lab.store;
    let a = s
        .save_plan("a", &json!({"steps": []}), PlanStatus::Active)
        .unwrap();
    let b = s
        .save_plan("b", &json!({"steps": []}), PlanStatus::Active)
        .unwrap();
    let w = s
        .record_weighing(&into("D1", a, "s1", 10.0))
        .unwrap()
        .weighing_id;
    assert_check_ok(s);
    // A second run's weighing into the same container, written around the API (as a version
    // that reused containers by label did); copied from the first so only the plan differs.
    s.connection()
        .execute(
            "INSERT INTO weighings (plan_id, step_id, source_container_id, source_lot_id, \
             target_container_id, target_g, actual_g, actual_ng, stable, raw_frames, balance_id, \
             operator, created, note) \
             SELECT ?1, step_id, source_container_id, source_lot_id, target_container_id, \
             target_g, actual_g, actual_ng, stable, raw_frames, balance_id, operator, created, note \
             FROM weighings WHERE id = ?2",
            rusqlite::params![b, w],
        )
        .unwrap();
    let r = s.check().unwrap();
    let p: Vec<&Problem> = r
        .problems
        .iter()
        .filter(|p| p.subject == "container D1")
        .filter(|p| p.message.contains("different plan runs"))
        .collect();
    assert_eq!(p.len(), 1, "{:#?}", r.problems);
    assert!(
        p[0].message.contains(&format!("plans {a}, {b}")),
        "{}",
        p[0].message
    );
}
