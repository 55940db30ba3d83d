//! The decision a weighing's note carries is read back by a resumed run: property tests of the
//! note's writer and reader (exact round trip of the targets, also behind the override text the
//! runner puts first; arbitrary text never panics and yields a re-optimisation only when it
//! carries the tag with readable masses).

use proptest::prelude::*;
use tintlab_bench::Decision;

fn grams() -> impl Strategy<Value = f64> {
    prop_oneof![
        0.0..1000.0f64,
        (0u32..100_000).prop_map(|k| k as f64 / 1000.0),
        Just(0.0),
        1e-9..1e-3f64,
    ]
}

proptest! {
    #[test]
    fn reoptimised_targets_round_trip_exactly(
        targets in prop::collection::vec(grams(), 1..9),
        summary in "[a-zA-Z0-9 .,:()%+-]{0,80}",
        overridden in any::<bool>(),
    ) {
        let d = Decision::Reoptimised {
            targets_g: targets.clone(),
            summary: format!("re-optimised {summary}"),
        };
        let mut note = d.to_note();
        if overridden {
            note = format!("confirmed outside tolerance by override; {note}");
        }
        match Decision::from_note(&note) {
            Some(Decision::Reoptimised { targets_g, .. }) => prop_assert_eq!(targets_g, targets),
            other => prop_assert!(false, "{note:?} read as {other:?}"),
        }
        if !overridden {
            prop_assert_eq!(Decision::from_note(&note), Some(d));
        }
    }

    #[test]
    fn any_note_reads_without_panic(note in "\\PC{0,120}", tagged in any::<bool>(), tail in "[0-9.,e+\\- \\]]{0,30}") {
        let note = if tagged { format!("{note}targets_g=[{tail}") } else { note };
        match Decision::from_note(&note) {
            Some(Decision::Reoptimised { targets_g, .. }) => {
                prop_assert!(note.contains("targets_g=["));
                prop_assert!(targets_g.iter().all(|g| g.is_finite() && *g >= 0.0));
            }
            Some(Decision::Declined { summary }) => prop_assert_eq!(summary, note),
            None => {}
        }
    }
}
