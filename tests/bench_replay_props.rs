//! Property test of where a resumed bench replays its decisions (`tintlab::bench::replay`): for
//! any interleaving of weighings, corrections and decision rows, each weighing gets the first
//! decision recorded after the weighing before it (a row wins over its note; without a row, the
//! note's decision stays), corrections change the grams of the weighing they correct, and the
//! first decision after the last weighing is the trailing one. The reference is a plain replay
//! of the event sequence in time order, independent of the id arithmetic `replay` uses.

use proptest::prelude::*;
use tintlab_bench::Decision;
use tintlab_store::{BenchDecision, DecisionKind, PlanProgress, SourceRef, Weighing, WeighingId};

#[derive(Debug, Clone)]
enum Ev {
    /// A confirmed weighing, with (or without) a decision in its note.
    Weigh { grams: f64, note: bool },
    /// A correction of the k-th confirmed weighing so far (modulo their number).
    Correct { k: usize, grams: f64 },
    /// A decision row, accepted or declined.
    Decide { accepted: bool },
}

fn ev() -> impl Strategy<Value = Ev> {
    prop_oneof![
        4 => (0.01f64..500.0, any::<bool>()).prop_map(|(grams, note)| Ev::Weigh { grams, note }),
        1 => (0usize..50, 0.01f64..500.0).prop_map(|(k, grams)| Ev::Correct { k, grams }),
        2 => any::<bool>().prop_map(|accepted| Ev::Decide { accepted }),
    ]
}

fn weighing(
    id: WeighingId,
    grams: f64,
    corrects: Option<WeighingId>,
    note: Option<String>,
) -> Weighing {
    Weighing {
        id,
        plan_id: Some(1),
        step_id: Some("s1".into()),
        source: SourceRef::Container {
            label: "BASE".into(),
        },
        target: "F1".into(),
        target_g: Some(grams),
        actual_g: grams,
        stable: true,
        raw_frames: vec![],
        balance_id: None,
        operator: "t".into(),
        created: chrono::Utc::now(),
        corrects,
        note,
    }
}

proptest! {
    #[test]
    fn decisions_replay_before_the_next_weighing(events in prop::collection::vec(ev(), 0..40)) {
        let mut weighings: Vec<Weighing> = Vec::new();
        let mut decisions: Vec<BenchDecision> = Vec::new();
        let mut confirmed: Vec<WeighingId> = Vec::new();
        // The reference, built in time order.
        let mut want: Vec<(f64, Option<Decision>)> = Vec::new();
        let mut waiting: Option<Decision> = None;
        let mut next_id: WeighingId = 1;
        for (n, e) in events.iter().enumerate() {
            match e {
                Ev::Weigh { grams, note } => {
                    let note_decision = note.then(|| Decision::Declined {
                        summary: format!("re-optimisation declined at s1 (note {n})"),
                    });
                    let text = note_decision.as_ref().map(|d| d.to_note());
                    weighings.push(weighing(next_id, *grams, None, text));
                    confirmed.push(next_id);
                    want.push((*grams, waiting.take().or(note_decision)));
                    next_id += 1;
                }
                Ev::Correct { k, grams } if !confirmed.is_empty() => {
                    let k = k % confirmed.len();
                    weighings.push(weighing(next_id, *grams, Some(confirmed[k]), None));
                    want[k].0 = *grams;
                    next_id += 1;
                }
                Ev::Correct { .. } => {}
                Ev::Decide { accepted } => {
                    let summary = format!("decision {n}");
                    let (kind, d) = if *accepted {
                        (
                            DecisionKind::Accepted,
                            Decision::Reoptimised { targets_g: vec![n as f64], summary: summary.clone() },
                        )
                    } else {
                        (DecisionKind::Declined, Decision::Declined { summary: summary.clone() })
                    };
                    decisions.push(BenchDecision {
                        id: decisions.len() as i64 + 1,
                        plan_id: 1,
                        step_id: "s1".into(),
                        after_weighing_id: (next_id > 1).then_some(next_id - 1),
                        decision: kind,
                        reason: "r".into(),
                        targets_g: vec![n as f64],
                        proposal: None,
                        delta_e00_proposed: None,
                        delta_e00_declined: None,
                        summary,
                        operator: "t".into(),
                        created: chrono::Utc::now(),
                    });
                    // The first decision since the last weighing is the one replayed.
                    if waiting.is_none() {
                        waiting = Some(d);
                    }
                }
            }
        }
        let progress = PlanProgress { plan_id: 1, done_steps: vec![], weighings };
        let (got, trailing) = tintlab::bench::replay(&progress, &decisions);
        prop_assert_eq!(got.len(), want.len());
        for (g, (grams, d)) in got.iter().zip(&want) {
            prop_assert_eq!(g.grams, *grams);
            prop_assert_eq!(&g.decision, d);
        }
        prop_assert_eq!(trailing, waiting);
        // Without rows, only the notes' decisions.
        let (notes_only, none) = tintlab::bench::replay(&progress, &[]);
        prop_assert_eq!(none, None);
        prop_assert_eq!(notes_only, tintlab::bench::recorded(&progress));
    }
}
