//! Shared by the bench crate's tests and benchmarks: the Table 2 plan fixture (300 g parts) and
//! one addition driven through the machine.
#![allow(dead_code)]

use tintlab_bench::{Effect, Event, Key, Machine};
use tintlab_dilution::Plan;

/// The Table 2 plan, 300 g parts (`tests/data/table2-300g-plan.json`).
pub fn plan() -> Plan {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/table2-300g-plan.json"
    ))
    .expect("the plan fixture");
    serde_json::from_str(&text).expect("the plan fixture parses")
}

/// Every input of the plan's first `n` steps at its planned mass, as recorded weighings.
pub fn planned_weighings(plan: &Plan, n: usize) -> Vec<(String, f64)> {
    plan.steps
        .iter()
        .take(n)
        .flat_map(|s| s.inputs.iter().map(move |x| (s.id.clone(), x.grams)))
        .collect()
}

/// Tare, read `grams` stable, confirm (override when asked): the machine must ask to record
/// exactly that mass; returns the effect of the commit.
pub fn pour(m: &mut Machine, grams: f64, overriding: bool) -> Effect {
    assert_eq!(m.handle(Event::Key(Key::Tare)), Effect::Tare);
    m.handle(Event::Reading {
        grams,
        stable: true,
    });
    let key = if overriding {
        Key::Override
    } else {
        Key::Confirm
    };
    match m.handle(Event::Key(key)) {
        Effect::Record(c) => {
            assert_eq!(c.actual_g, grams);
            m.handle(Event::Committed)
        }
        other => panic!("no record at {grams} g: {other:?} {:?}", m.view().notices),
    }
}
