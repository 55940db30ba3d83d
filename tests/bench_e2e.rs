//! Headless end to end: the whole Table 2 batch (300 g parts) mixed on the simulated balance,
//! with an over-pour of a pigment dilution (into a final mix) and of base (into a dilution); the
//! final compositions recomputed from the weighings in the database meet the plan within the
//! planner's error bound.

mod bench_common;

use bench_common::*;
use tintlab_store::{DecisionKind, Store};

#[test]
fn table2_batch_with_over_pours() {
    let lab = bench_lab();
    lab.run_headless(Some(
        "s1.1=+1.0,s46.0=+0.5,s2.0=disconnect,s3.1=unit,s4.0=overload",
    ));
    let plan = &lab.plan;
    let (_, progress) = lab.progress().unwrap();
    assert_eq!(progress.done_steps.len(), plan.steps.len());
    assert_eq!(progress.weighings.len(), plan.weighings);
    let rec = tintlab::bench::recorded(&progress);
    // The over-pours were recorded as poured.
    assert!(
        (rec[1].grams - 11.0).abs() < 0.011,
        "s1 base {}",
        rec[1].grams
    );
    // The additions interrupted by a fault were completed to their targets after it.
    for k in [2, 5, 6] {
        let w = &progress.weighings[k];
        assert!(
            (w.actual_g - w.target_g.unwrap()).abs() <= plan.rules.balance_accuracy_g,
            "{w:?}"
        );
    }
    // Recompute every step's composition from the database's weighings, in plan order.
    let got = assert_parts_within_bound(plan, &grams_by_step(plan, &rec), None);
    // The store's own composition of a final mix agrees with the recomputation.
    let store = Store::open(&lab.db).unwrap();
    let s46 = plan.step("s46").unwrap();
    let c = store.container(&s46.container_label("table2")).unwrap();
    let blue = c.pigment_fractions()["blue"];
    let i46 = plan.steps.iter().position(|s| s.id == "s46").unwrap();
    assert!(((blue - got[i46]["blue"]) / blue).abs() < 1e-6);

    let v = lab.status_json();
    assert_eq!(v["done_steps"], plan.steps.len());
    assert_eq!(v["total_steps"], plan.steps.len());
    assert!(v["current_step"].is_null());
    assert_eq!(v["weighings"].as_array().unwrap().len(), plan.weighings);
    assert_eq!(v["decisions"], serde_json::json!([]), "nothing to decide");
}

/// A green over-pour into "silicone mixture 1" after blue: no rescaling restores the ratios, so
/// the headless runner re-optimises with the lab's recipe and pigment set (`s46=reoptimise`),
/// prints the preview, takes it, and records the decision as its own row (placed after the
/// over-pour, shown by `bench status --json`) and in the note of the step's next weighing.
#[test]
fn headless_reoptimisation_is_recorded_as_a_decision_and_with_the_next_weighing() {
    let lab = bench_lab();
    seed_reoptimisation(&lab.db);
    let stderr = lab.run_headless(Some("s46.1=+5.0,s46=reoptimise"));
    assert!(
        stderr.contains("re-optimised silicone mixture 1") && stderr.contains("ΔE00"),
        "{stderr}"
    );
    let plan = &lab.plan;
    let (_, progress) = lab.progress().unwrap();
    assert_eq!(
        progress.weighings.len(),
        plan.weighings,
        "none lost or doubled"
    );
    assert_eq!(progress.done_steps.len(), plan.steps.len());
    let s46: Vec<_> = progress
        .weighings
        .iter()
        .filter(|w| w.step_id.as_deref() == Some("s46"))
        .collect();
    let rec = tintlab::bench::recorded(&progress);
    let decisions: Vec<_> = rec.iter().filter(|r| r.decision.is_some()).collect();
    assert_eq!(decisions.len(), 1, "one decision");
    let Some(tintlab_bench::Decision::Reoptimised { targets_g, .. }) = s46[2]
        .note
        .as_deref()
        .and_then(tintlab_bench::Decision::from_note)
    else {
        panic!(
            "the third s46 weighing carries no re-optimisation: {:?}",
            s46[2].note
        )
    };
    assert!((s46[1].actual_g - (plan.steps[45].inputs[1].grams + 5.0)).abs() < 0.011);
    // The decision row: accepted right after the over-pour, with the amounts the note carries.
    let (id, _) = lab.progress().unwrap();
    let rows = Store::open(&lab.db).unwrap().decisions(id).unwrap();
    assert_eq!(rows.len(), 1, "{rows:?}");
    assert_eq!(rows[0].decision, DecisionKind::Accepted);
    assert_eq!(rows[0].step_id, "s46");
    assert_eq!(rows[0].after_weighing_id, Some(s46[1].id));
    assert_eq!(&rows[0].targets_g, &targets_g);
    assert!(rows[0].delta_e00_proposed.unwrap() < rows[0].delta_e00_declined.unwrap());
    let (replayed, trailing) = tintlab::bench::replay(&progress, &rows);
    assert_eq!(trailing, None);
    assert_eq!(replayed, rec, "the row and the note agree");
    let v = lab.status_json();
    let shown = v["decisions"].as_array().expect("a decisions key");
    assert_eq!(shown.len(), 1);
    assert_eq!(shown[0]["decision"], "accepted");
    assert_eq!(shown[0]["step_id"], "s46");
    for key in ["done_steps", "total_steps", "current_step", "weighings"] {
        assert!(v.get(key).is_some(), "the status JSON key {key}");
    }
    for (j, w) in s46.iter().enumerate().skip(2) {
        let t = w.target_g.unwrap();
        assert!(
            (w.actual_g - t).abs() <= plan.rules.balance_accuracy_g + 1e-9,
            "{w:?}"
        );
        assert!(
            (t - targets_g[j]).abs() <= plan.rules.balance_accuracy_g + 1e-9,
            "{w:?}"
        );
    }
    // The re-optimised part is not the planned one, yet every other part still meets its plan.
    assert_parts_within_bound(plan, &grams_by_step(plan, &rec), Some("s46"));
}
