//! Crash test: the headless bench run is SIGKILLed at pseudo-random points several times and
//! resumed; no confirmed weighing is lost or duplicated, and the plan completes with the final
//! compositions of the plan (within the planner's error bound).

mod bench_common;

use std::time::Duration;

use bench_common::*;

#[test]
fn killed_runs_resume_without_loss_or_duplicates() {
    let lab = bench_lab();
    let recorded = || lab.progress().map_or(0, |(_, p)| p.weighings.len());
    let mut seed_ms: u64 = 0x9e37;
    let mut counts = Vec::new();
    for run in 0..8 {
        seed_ms = seed_ms
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let before = recorded();
        let mut child = lab.headless(None).spawn().unwrap();
        // Each kill lands mid-run, however slowly the run starts: once it has recorded a
        // weighing of its own, a random moment later (up to 150 ms).
        let t0 = std::time::Instant::now();
        while recorded() <= before {
            assert!(
                child.try_wait().unwrap().is_none(),
                "run {run} ended before recording a weighing"
            );
            assert!(
                t0.elapsed() < Duration::from_secs(60),
                "run {run} recorded nothing"
            );
            std::thread::sleep(Duration::from_millis(5));
        }
        std::thread::sleep(Duration::from_millis((seed_ms >> 33) % 150));
        assert!(
            child.try_wait().unwrap().is_none(),
            "run {run} finished before its kill"
        );
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        let after = recorded();
        assert!(
            before < after && after < lab.plan.weighings,
            "run {run}: killed mid-run, {before} -> {after} of {} weighings",
            lab.plan.weighings
        );
        counts.push(after);
    }
    lab.run_headless(None);
    let (_, progress) = lab.progress().unwrap();
    assert_eq!(
        progress.weighings.len(),
        lab.plan.weighings,
        "one weighing per addition, none lost or twice"
    );
    let grams = grams_by_step(&lab.plan, &tintlab::bench::recorded(&progress));
    assert_parts_within_bound(&lab.plan, &grams, None);
    eprintln!("weighings after each kill: {counts:?}");
}

/// Killed right after the technician's decision on a re-optimisation, before the step's next
/// weighing: the decision row is already on disk, so the rerun replays it (it does not ask
/// again) and finishes the part to the decided amounts; one decision, no weighing lost or twice.
#[test]
fn a_kill_after_the_decision_loses_nothing() {
    use std::io::{BufRead, BufReader};
    use std::process::Stdio;
    let lab = bench_lab();
    seed_reoptimisation(&lab.db);
    let script = "s46.1=+5.0,s46=reoptimise";
    let mut child = lab
        .headless(Some(script))
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    // The preview line comes just before the runner presses accept.
    loop {
        let l = lines.next().expect("the run reaches s46").unwrap();
        if l.contains("re-optimised silicone mixture 1") {
            break;
        }
    }
    let store = tintlab_store::Store::open(&lab.db).unwrap();
    let (id, _) = lab.progress().unwrap();
    let t0 = std::time::Instant::now();
    while store.decisions(id).unwrap().is_empty() {
        assert!(t0.elapsed() < Duration::from_secs(20), "no decision row");
        std::thread::sleep(Duration::from_millis(1));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let (_, at_kill) = lab.progress().unwrap();
    let s46_at_kill = at_kill
        .weighings
        .iter()
        .filter(|w| w.step_id.as_deref() == Some("s46"))
        .count();
    assert_eq!(
        s46_at_kill, 2,
        "killed between the decision and the next weighing"
    );

    let stderr = lab.run_headless(Some(script));
    assert!(
        !stderr.contains("s46: the ratios cannot be restored"),
        "the rerun asked again: {stderr}"
    );
    let rows = store.decisions(id).unwrap();
    assert_eq!(rows.len(), 1, "{rows:?}");
    let (_, progress) = lab.progress().unwrap();
    assert_eq!(progress.weighings.len(), lab.plan.weighings);
    let s46: Vec<_> = progress
        .weighings
        .iter()
        .filter(|w| w.step_id.as_deref() == Some("s46"))
        .collect();
    for (j, w) in s46.iter().enumerate().skip(2) {
        let t = w.target_g.unwrap();
        assert!(
            (t - rows[0].targets_g[j]).abs() <= lab.plan.rules.balance_accuracy_g + 1e-9,
            "{w:?} against the decided {}",
            rows[0].targets_g[j]
        );
    }
    let grams = grams_by_step(&lab.plan, &tintlab::bench::recorded(&progress));
    assert_parts_within_bound(&lab.plan, &grams, Some("s46"));
}
