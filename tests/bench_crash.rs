//! Crash test: the headless bench run is SIGKILLed at pseudo-random points several times and
//! resumed; no confirmed weighing is lost or duplicated, and the plan completes with the final
//! compositions of the plan (within the planner's error bound).

mod bench_common;

use std::time::Duration;

use bench_common::*;
use tintlab_dilution::{accuracy, Plan};
use tintlab_store::Store;

#[test]
fn killed_runs_resume_without_loss_or_duplicates() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lab.db");
    seed(&db);
    let plan_path = plan_file(dir.path());
    let plan: Plan = serde_json::from_str(&std::fs::read_to_string(&plan_path).unwrap()).unwrap();
    let mut seed_ms: u64 = 0x9e37;
    let mut counts = Vec::new();
    for _ in 0..8 {
        seed_ms = seed_ms
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let wait = 300 + (seed_ms >> 33) % 1200;
        let mut child = bench(
            &db,
            dir.path(),
            &[
                "run",
                plan_path.to_str().unwrap(),
                "--simulate",
                "--headless",
            ],
        )
        .spawn()
        .unwrap();
        std::thread::sleep(Duration::from_millis(wait));
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        let store = Store::open(&db).unwrap();
        let n = match tintlab::bench::find_plan(&store, "table2.json", &plan).unwrap() {
            Some(id) => store.plan_progress(id).unwrap().weighings.len(),
            None => 0,
        };
        counts.push(n);
    }
    assert!(
        counts.windows(2).all(|w| w[0] <= w[1]),
        "weighings never disappear: {counts:?}"
    );
    let out = bench(
        &db,
        dir.path(),
        &[
            "run",
            plan_path.to_str().unwrap(),
            "--simulate",
            "--headless",
        ],
    )
    .output()
    .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let store = Store::open(&db).unwrap();
    let id = tintlab::bench::find_plan(&store, "table2.json", &plan)
        .unwrap()
        .unwrap();
    let progress = store.plan_progress(id).unwrap();
    assert_eq!(
        progress.weighings.len(),
        plan.weighings,
        "one weighing per addition, none lost or twice"
    );
    let rec = tintlab::bench::recorded(&progress);
    let mut k = 0;
    let mut grams = vec![Vec::new(); plan.steps.len()];
    for (i, s) in plan.steps.iter().enumerate() {
        for _ in &s.inputs {
            assert_eq!(rec[k].step_id, s.id, "weighing {k} out of order");
            grams[i].push(rec[k].grams);
            k += 1;
        }
    }
    let got = accuracy::simulate(&plan, |i, j| grams[i][j]);
    for part in &plan.parts {
        let i = plan.steps.iter().position(|s| s.id == part.step).unwrap();
        for (p, &want) in &part.fractions {
            assert!(
                ((got[i][p] - want) / want).abs() <= part.relative_error[p],
                "{} {p}",
                part.recipe
            );
        }
    }
    eprintln!("weighings after each kill: {counts:?}");
}
