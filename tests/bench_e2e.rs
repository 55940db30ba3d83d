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
    assert!((rec[1].1 - 11.0).abs() < 0.011, "s1 base {}", rec[1].1);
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
            assert_eq!(rec[k].0, s.id);
            grams[i].push(rec[k].1);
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
