//! Headless end to end: the whole Table 2 batch (300 g parts) mixed on the simulated balance,
//! with an over-pour of a pigment dilution (into a final mix) and of base (into a dilution); the
//! final compositions recomputed from the weighings in the database meet the plan within the
//! planner's error bound.

mod bench_common;

use bench_common::*;
use tintlab_dilution::{accuracy, Plan};
use tintlab_store::Store;

#[test]
fn table2_batch_with_over_pours() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lab.db");
    seed(&db);
    let plan_path = plan_file(dir.path());
    let out = bench(
        &db,
        dir.path(),
        &[
            "run",
            plan_path.to_str().unwrap(),
            "--simulate",
            "--headless",
            "--script",
            "s1.1=+1.0,s46.0=+0.5,s2.0=disconnect,s3.1=unit,s4.0=overload",
        ],
    )
    .output()
    .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let plan: Plan = serde_json::from_str(&std::fs::read_to_string(&plan_path).unwrap()).unwrap();
    let store = Store::open(&db).unwrap();
    let id = tintlab::bench::find_plan(&store, "table2.json", &plan)
        .unwrap()
        .unwrap();
    let progress = store.plan_progress(id).unwrap();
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
    let mut k = 0;
    let mut grams = vec![vec![0.0; 0]; plan.steps.len()];
    for (i, s) in plan.steps.iter().enumerate() {
        for _ in &s.inputs {
            assert_eq!(rec[k].step_id, s.id);
            grams[i].push(rec[k].grams);
            k += 1;
        }
    }
    let got = accuracy::simulate(&plan, |i, j| grams[i][j]);
    for part in &plan.parts {
        let i = plan.steps.iter().position(|s| s.id == part.step).unwrap();
        for (p, &want) in &part.fractions {
            let have = got[i][p];
            let bound = part.relative_error[p];
            assert!(
                ((have - want) / want).abs() <= bound,
                "{} {p}: {have:e} vs {want:e}, bound {bound}",
                part.recipe
            );
        }
    }
    // The store's own composition of a final mix agrees with the recomputation.
    let s46 = plan.step("s46").unwrap();
    let c = store.container(&s46.label).unwrap();
    let blue = c.pigment_fractions()["blue"];
    let i46 = plan.steps.iter().position(|s| s.id == "s46").unwrap();
    assert!(((blue - got[i46]["blue"]) / blue).abs() < 1e-6);

    let st = bench(
        &db,
        dir.path(),
        &["status", plan_path.to_str().unwrap(), "--json"],
    )
    .output()
    .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
    assert_eq!(v["done_steps"], plan.steps.len());
    assert_eq!(v["total_steps"], plan.steps.len());
    assert!(v["current_step"].is_null());
    assert_eq!(v["weighings"].as_array().unwrap().len(), plan.weighings);
}

/// A green over-pour into "silicone mixture 1" after blue: no rescaling restores the ratios, so
/// the headless runner re-optimises with the lab's recipe and pigment set (`s46=reoptimise`),
/// prints the preview, takes it, and records the decision with the step's next weighing.
#[test]
fn headless_reoptimisation_is_recorded_with_the_next_weighing() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lab.db");
    seed(&db);
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
    {
        let mut s = Store::open(&db).unwrap();
        let set: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(data.join("pigments/papas2013-table1.json")).unwrap(),
        )
        .unwrap();
        s.save_pigment_set(&set, "test").unwrap();
        for r in
            tintlab_model::Recipe::read_many(&data.join("recipes/papas2013-table2.json")).unwrap()
        {
            s.save_recipe(&serde_json::to_value(&r).unwrap()).unwrap();
        }
    }
    let plan_path = plan_file(dir.path());
    let out = bench(
        &db,
        dir.path(),
        &[
            "run",
            plan_path.to_str().unwrap(),
            "--simulate",
            "--headless",
            "--script",
            "s46.1=+5.0,s46=reoptimise",
        ],
    )
    .output()
    .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("re-optimised silicone mixture 1") && stderr.contains("ΔE00"),
        "{stderr}"
    );

    let plan: Plan = serde_json::from_str(&std::fs::read_to_string(&plan_path).unwrap()).unwrap();
    let store = Store::open(&db).unwrap();
    let id = tintlab::bench::find_plan(&store, "table2.json", &plan)
        .unwrap()
        .unwrap();
    let progress = store.plan_progress(id).unwrap();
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
    let mut k = 0;
    let mut grams = vec![vec![0.0; 0]; plan.steps.len()];
    for (i, s) in plan.steps.iter().enumerate() {
        for _ in &s.inputs {
            grams[i].push(rec[k].grams);
            k += 1;
        }
    }
    let got = accuracy::simulate(&plan, |i, j| grams[i][j]);
    for part in plan.parts.iter().filter(|p| p.step != "s46") {
        let i = plan.steps.iter().position(|s| s.id == part.step).unwrap();
        for (p, &want) in &part.fractions {
            let have = got[i][p];
            assert!(
                ((have - want) / want).abs() <= part.relative_error[p],
                "{} {p}",
                part.recipe
            );
        }
    }
}
