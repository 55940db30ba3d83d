//! End to end in a real terminal: `tintlab demo` in tmux (send-keys, capture-pane), through a
//! recipe for a target, the ready plan, and two bench weighings on the simulated balance, then
//! the database is checked. Needs tmux (`.ci/run` installs it); without tmux it is skipped
//! locally and fails under CI.

use std::path::Path;

use std::time::Duration;

mod support;
use support::tmux::{tmux_or_skip, Tmux};

#[test]
fn demo_recipe_plan_and_two_bench_weighings_in_tmux() {
    if !tmux_or_skip() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let demo_db = dir.path().join("demo.sqlite");
    let real_db = dir.path().join("real-lab.sqlite");
    let cmd = format!(
        "TINTLAB_DATA_HOME={home} TINTLAB_DB={real} COLORTERM= {bin} demo --at {demo}; sleep 5",
        home = dir.path().display(),
        real = real_db.display(),
        bin = env!("CARGO_BIN_EXE_tintlab"),
        demo = demo_db.display()
    );
    let t = Tmux::start(format!("tintlab-e2e-{}", std::process::id()), &cmd);
    t.wait_for("Open plans", 30);

    // Targets: a recipe for the strawberry target, computed in the background.
    t.keys(&["5"]);
    t.wait_for("Targets (r: recipe)", 5);
    t.keys(&["j", "r"]);
    t.wait_for_all(&["in a 150 g part", "target: strawberry yogurt drink"], 120);

    // The plan, then the bench from it.
    t.keys(&["7"]);
    t.wait_for("Dilution tree", 5);
    t.keys(&["Enter"]);
    t.wait_for("Reading (", 5);
    for n in 1..=2 {
        // The bench machine asks for a tare before each addition.
        t.wait_for("tare", 15);
        t.keys(&["t"]);
        t.wait_for("g to go", 15);
        t.keys(&["p"]);
        t.wait_for("inside tolerance: c records it", 15);
        // Let the reading settle (the simulated pour takes 1.2 s, then settles).
        t.wait_for("Reading (stable)", 15);
        t.keys(&["c"]);
        t.wait_for("recorded ", 10);
        if n == 2 {
            t.wait_for("1/", 10);
        }
    }
    // The first step is done.
    t.wait_for_all(&["steps done", ": 1/"], 5);
    t.keys(&["q"]);
    std::thread::sleep(Duration::from_millis(500));

    check_db(&demo_db);
    assert!(
        !real_db.exists(),
        "the demo must not create or touch the real lab"
    );
}

fn check_db(db: &Path) {
    let store = tintlab_store::Store::open(db).unwrap();
    let plan = &store.plans().unwrap()[0];
    let progress = store.plan_progress(plan.id).unwrap();
    assert_eq!(
        progress.weighings.len(),
        2,
        "two bench weighings under the plan"
    );
    assert_eq!(progress.done_steps.len(), 1);
    for w in &progress.weighings {
        let target = w.target_g.unwrap();
        assert!(
            (w.actual_g - target).abs() <= 0.05 + 1e-9,
            "{} g against {} g",
            w.actual_g,
            target
        );
        assert!(
            w.stable && !w.raw_frames.is_empty() && w.raw_frames[0].starts_with('S'),
            "{w:?}"
        );
        assert!(w
            .balance_id
            .as_deref()
            .unwrap()
            .contains("simulated MT-SICS"));
    }
}
