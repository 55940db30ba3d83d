//! The state machine on the Table 2 plan (300 g parts): exact runs reproduce the plan, confirm is
//! gated by the band, over-pours are compensated so compositions match the plan, conflicts are
//! flagged, faults pause and resume, and a replay from recorded masses equals the live run.

use std::collections::BTreeMap;

mod common;

use common::plan;
use tintlab_bench::{Band, Effect, Event, Key, Machine, Phase};
use tintlab_dilution::{accuracy, Plan};

/// Tare, pour `grams`, confirm (override when asked); returns the recorded mass.
fn pour(m: &mut Machine, grams: f64, overriding: bool) -> f64 {
    if let Phase::Reoptimise { .. } = m.phase() {
        panic!("unexpected re-optimise: {:?}", m.view().notices);
    }
    common::pour(m, grams, overriding);
    grams
}

/// Run to the end pouring each target plus `offset(step_id, input)`.
fn run(m: &mut Machine, offset: impl Fn(&str, usize) -> f64) {
    while let Some((_, j)) = m.position() {
        if let Phase::Reoptimise { .. } = m.phase() {
            panic!("re-optimise: {:?}", m.view().notices);
        }
        let id = m.current_step_id().unwrap();
        let d = offset(&id, j);
        let t = m.target_g().unwrap();
        pour(m, t + d, d.abs() > m.tolerance_g());
    }
}

/// Final fractions recomputed from the machine's confirmed masses by the planner's own routine.
fn recomputed(m: &Machine) -> Vec<BTreeMap<String, f64>> {
    let w = m.weighed().to_vec();
    accuracy::simulate(m.plan(), |i, j| w[i][j].unwrap())
}

fn assert_parts_match(plan: &Plan, got: &[BTreeMap<String, f64>], rel: f64) {
    for part in &plan.parts {
        let i = plan.steps.iter().position(|s| s.id == part.step).unwrap();
        for (p, &want) in &part.fractions {
            let have = got[i].get(p).copied().unwrap_or(0.0);
            assert!(
                ((have - want) / want).abs() <= rel,
                "{} {p}: {have} vs {want} (rel {rel})",
                part.recipe
            );
        }
    }
}

#[test]
fn exact_run_reproduces_the_plan() {
    let plan = plan();
    let mut m = Machine::new(plan.clone()).unwrap();
    run(&mut m, |_, _| 0.0);
    assert!(m.is_done());
    assert_eq!(m.done_steps(), plan.steps.len());
    assert_parts_match(&plan, &recomputed(&m), 1e-9);
}

#[test]
fn confirm_only_inside_tolerance_unless_overridden() {
    let mut m = Machine::new(plan()).unwrap();
    m.handle(Event::Key(Key::Tare));
    let t = m.target_g().unwrap();
    m.handle(Event::Reading {
        grams: t + 0.2,
        stable: true,
    });
    assert_eq!(m.view().band, Some(Band::Above));
    assert!(!m.view().can_confirm);
    assert_eq!(m.handle(Event::Key(Key::Confirm)), Effect::None);
    m.handle(Event::Reading {
        grams: t - 0.2,
        stable: true,
    });
    assert_eq!(m.view().band, Some(Band::Below));
    m.handle(Event::Reading {
        grams: t + 0.05,
        stable: false,
    });
    assert_eq!(m.view().band, Some(Band::Inside));
    assert_eq!(
        m.handle(Event::Key(Key::Confirm)),
        Effect::None,
        "unstable must not confirm"
    );
    m.handle(Event::Reading {
        grams: t + 0.2,
        stable: true,
    });
    match m.handle(Event::Key(Key::Override)) {
        Effect::Record(c) => assert!(c.overridden),
        e => panic!("{e:?}"),
    }
}

#[test]
fn pigment_over_pour_in_a_dilution_adds_base() {
    let plan = plan();
    let mut m = Machine::new(plan.clone()).unwrap();
    // s1: master 10 g planned; pour 11 g -> base must become 11 g to keep 2.5 %.
    pour(&mut m, 11.0, true);
    let base = m.target_g().unwrap();
    assert!((base - 11.0).abs() < 1e-9, "base target {base}");
    pour(&mut m, base, false);
    let c = m.step_fractions()[0]["black"];
    assert!((c - 0.025).abs() < 1e-12, "{c}");
}

#[test]
fn base_over_pour_is_compensated_downstream_and_parts_meet_recipes() {
    let plan = plan();
    let mut m = Machine::new(plan.clone()).unwrap();
    // Base of s1 +1 g (2.381 % instead of 2.5 %), a pigment dilution over-poured into a final
    // mix (the first addition of s46, s16 +0.5 g), and base of s20 +0.8 g.
    run(&mut m, |id, j| match (id, j) {
        ("s1", 1) => 1.0,
        ("s46", 0) => 0.5,
        ("s20", 1) => 0.8,
        _ => 0.0,
    });
    assert!(m.is_done());
    let got = recomputed(&m);
    // Exactly compensated: only floating point remains.
    assert_parts_match(&plan, &got, 1e-9);
    let notices = m.view().notices;
    let _ = notices;
}

#[test]
fn conflicting_over_pour_asks_for_reoptimisation() {
    let plan = plan();
    let s46 = plan.steps.iter().position(|s| s.id == "s46").unwrap();
    let before: Vec<(String, f64)> = plan.steps[..s46]
        .iter()
        .flat_map(|s| s.inputs.iter().map(move |x| (s.id.clone(), x.grams)))
        .collect();
    let mut m = Machine::resume(plan.clone(), &before).unwrap();
    let t0 = m.target_g().unwrap();
    pour(&mut m, t0, false);
    let t1 = m.target_g().unwrap();
    pour(&mut m, t1 + 5.0, true); // green +6 %: blue is already in at its planned amount
    match m.phase() {
        Phase::Reoptimise { step_id, reason } => {
            assert_eq!(step_id, "s46");
            assert!(
                reason.contains("ratios") || reason.contains("against plan"),
                "{reason}"
            );
        }
        p => panic!("{p:?}"),
    }
    assert_eq!(
        m.handle(Event::Key(Key::Tare)),
        Effect::None,
        "no pouring before a decision"
    );
    m.handle(Event::Key(Key::Accept));
    assert_eq!(m.phase(), &Phase::Tare);
}

#[test]
fn a_fault_pauses_and_resumes_the_same_addition() {
    let mut m = Machine::new(plan()).unwrap();
    m.handle(Event::Key(Key::Tare));
    m.handle(Event::Reading {
        grams: 4.0,
        stable: false,
    });
    let t = m.target_g();
    m.handle(Event::Fault("the balance on /dev/x is disconnected".into()));
    assert!(matches!(m.phase(), Phase::Paused { .. }));
    assert!(m.view().instruction.contains("disconnected"));
    assert_eq!(m.handle(Event::Key(Key::Confirm)), Effect::None);
    m.handle(Event::Reading {
        grams: 10.0,
        stable: true,
    });
    assert_eq!(m.phase(), &Phase::Pour, "tare kept: back to pouring");
    assert_eq!(m.target_g(), t);
    assert!(matches!(
        m.handle(Event::Key(Key::Confirm)),
        Effect::Record(_)
    ));
}

#[test]
fn replay_equals_the_live_run() {
    let plan = plan();
    let mut live = Machine::new(plan.clone()).unwrap();
    let mut log = Vec::new();
    for k in 0..40 {
        let id = live.current_step_id().unwrap();
        let t = live.target_g().unwrap();
        let d = if k % 7 == 3 { 0.6 } else { 0.0 };
        pour(&mut live, t + d, d > 0.0);
        log.push((id, t + d));
    }
    let replay = Machine::resume(plan, &log).unwrap();
    assert_eq!(replay.position(), live.position());
    assert_eq!(replay.target_g(), live.target_g());
    assert_eq!(replay.last_confirmed(), live.last_confirmed());
}

#[test]
fn resume_refuses_weighings_out_of_order() {
    let e = Machine::resume(plan(), &[("s2".into(), 10.0)]).unwrap_err();
    assert!(e.to_string().contains("s2"));
}
