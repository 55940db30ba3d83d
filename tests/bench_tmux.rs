//! `tintlab bench run` opens the Bench screen, for real in tmux: against a simulated
//! MT-SICS balance on a pseudo-terminal given as `--port`, two additions are weighed through the
//! screen (t tares, the test pours on the balance, c confirms), the TUI is SIGKILLed, and a rerun
//! shows the same step and the last confirmed weighing, weighs on, and quitting restores the
//! terminal; then `--simulate` weighs the next addition with the screen's pour key. Every
//! weighing is checked in the database (operator, balance, raw frame, one row per addition).
//! Also the errors that come before the screen opens: no lab, a plan the lab cannot supply, no
//! such port, a busy port, something that is not a balance, no terminal.

mod bench_common;
mod support;

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use bench_common::*;
use support::tmux::{tmux_or_skip, Tmux};
use tintlab::tui::bench::NextAddition;
use tintlab_balance::{Fault, ProtocolKind, SimConfig, SimulatedBalance};
use tintlab_dilution::Plan;
use tintlab_store::{Store, Weighing};

/// The simulated balances are pseudo-terminals: one test at a time.
static PTY: Mutex<()> = Mutex::new(());

fn sim(link: &Path) -> SimulatedBalance {
    let mut c = SimConfig::new(ProtocolKind::MtSics);
    c.capacity_g = 2000.0;
    c.settle = Duration::from_millis(300);
    c.noise_digits = 0.0;
    c.power_up_line = false;
    c.stable_wait = Duration::from_secs(1);
    c.link = Some(link.to_path_buf());
    SimulatedBalance::start(c).unwrap()
}

fn read_plan(path: &Path) -> Plan {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The plan's weighings and its next addition, as the database has them.
fn lab_state(db: &Path, plan_path: &Path) -> (Vec<Weighing>, Option<NextAddition>) {
    let store = Store::open(db).unwrap();
    let plan = read_plan(plan_path);
    let Some(id) = tintlab::bench::find_plan(&store, "table2.json", &plan).unwrap() else {
        return (vec![], None);
    };
    let progress = store.plan_progress(id).unwrap();
    let decisions = store.decisions(id).unwrap();
    let next = tintlab::tui::bench::next_addition(&plan, "table2.json", &progress, &decisions);
    (progress.weighings, next)
}

fn wait_for_weighings(db: &Path, plan_path: &Path, n: usize, t: &Tmux) -> Vec<Weighing> {
    let t0 = Instant::now();
    loop {
        let (w, _) = lab_state(db, plan_path);
        if w.len() >= n {
            assert_eq!(w.len(), n, "one weighing per confirmed addition");
            return w;
        }
        if t0.elapsed() > Duration::from_secs(15) {
            panic!(
                "{} weighings recorded, waiting for {n}; the screen was:\n{}",
                w.len(),
                t.screen()
            );
        }
        std::thread::sleep(Duration::from_millis(150));
    }
}

/// Whether the tmux session still exists (its only pane closes when the program in it dies).
fn alive(t: &Tmux) -> bool {
    std::process::Command::new("tmux")
        .args(["has-session", "-t", &t.name])
        .output()
        .is_ok_and(|o| o.status.success())
}

fn session_name(what: &str) -> String {
    format!("tintlab-{what}-{}", std::process::id())
}

struct Paths {
    dir: tempfile::TempDir,
    db: PathBuf,
    plan: PathBuf,
    link: PathBuf,
}

fn paths() -> Paths {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lab.sqlite");
    seed(&db);
    let plan = plan_file(dir.path());
    let link = dir.path().join("balance-port");
    Paths {
        dir,
        db,
        plan,
        link,
    }
}

/// The shell command of a tmux pane running `tintlab bench run` with `args`.
fn bench_cmd(p: &Paths, args: &str) -> String {
    format!(
        "cd {dir} && echo $$ > {dir}/pid && exec env COLORTERM= TINTLAB_DATA_HOME={dir} {bin} --db {db} --log-file {dir}/log bench run {plan} {args}",
        dir = p.dir.path().display(),
        bin = env!("CARGO_BIN_EXE_tintlab"),
        db = p.db.display(),
        plan = p.plan.display(),
    )
}

/// Tare, pour the target on the simulated balance, confirm; the weighing is in the database.
fn weigh_on_port(
    t: &Tmux,
    p: &Paths,
    sim: &SimulatedBalance,
    n_before: usize,
) -> (NextAddition, Weighing) {
    let (_, next) = lab_state(&p.db, &p.plan);
    let next = next.expect("an addition to weigh");
    t.wait_for("on the pan and tare", 15);
    let sent_before = sim.handle().commands().len();
    t.keys(&["t"]);
    t.wait_for("g to go", 15);
    // The screen moves to "pour" on the key; the tare command reaches the balance a moment
    // later. Pouring before it lands would be tared away, so wait for the balance to get it.
    let t0 = std::time::Instant::now();
    while !sim.handle().commands()[sent_before.min(sim.handle().commands().len())..]
        .iter()
        .any(|c| c.trim_start().starts_with('T'))
    {
        assert!(
            t0.elapsed() < std::time::Duration::from_secs(15),
            "the balance never got the tare: {:?}",
            sim.handle().commands()
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    sim.handle().add(next.target_g);
    t.wait_for("inside tolerance: c records it", 15);
    t.keys(&["c"]);
    let w = wait_for_weighings(&p.db, &p.plan, n_before + 1, t);
    (next, w[n_before].clone())
}

#[test]
fn bench_run_opens_the_bench_screen_weighs_resumes_after_a_kill_and_simulates() {
    if !tmux_or_skip() {
        return;
    }
    let _pty = PTY.lock().unwrap_or_else(|e| e.into_inner());
    // Keeps the tmux server up between the sessions: when the killed TUI's session was the
    // last one, the server would be exiting just as the rerun's session starts.
    let _keeper = Tmux::start(session_name("bench-keeper"), "sleep 300");
    let p = paths();
    let sim = sim(&p.link);
    let port_args = format!(
        "--port {} --protocol mt-sics --operator carol",
        p.link.display()
    );

    // First run: the Bench screen opens on the plan; weigh s1 (master batch, then base).
    let t = Tmux::start(session_name("bench"), &bench_cmd(&p, &port_args));
    t.wait_for_all(&["Now — plan #", "table2.json", "MT-SICS balance on"], 20);
    let (first, w1) = weigh_on_port(&t, &p, &sim, 0);
    let (second, w2) = weigh_on_port(&t, &p, &sim, 1);
    assert_eq!((first.step_id.as_str(), first.input_index), ("s1", 0));
    assert_eq!((second.step_id.as_str(), second.input_index), ("s1", 1));
    for (w, n) in [(&w1, &first), (&w2, &second)] {
        assert_eq!(w.operator, "carol");
        assert_eq!(w.step_id.as_deref(), Some(n.step_id.as_str()));
        assert!((w.actual_g - n.target_g).abs() <= n.tolerance_g, "{w:?}");
        assert!(w.stable, "{w:?}");
        assert!(w.raw_frames[0].starts_with('S'), "{w:?}");
        let balance = w.balance_id.as_deref().unwrap();
        assert!(
            balance.contains("MT-SICS balance on") && balance.contains("balance-port"),
            "{balance}"
        );
    }
    t.wait_for("1/", 10);

    // Killed (SIGKILL: no chance to clean up); the pane and its session go.
    let pid = std::fs::read_to_string(p.dir.path().join("pid")).unwrap();
    let st = std::process::Command::new("kill")
        .args(["-9", pid.trim()])
        .status()
        .unwrap();
    assert!(st.success());
    let t0 = Instant::now();
    while alive(&t) && t0.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(!alive(&t), "the killed TUI's pane is gone");
    drop(t);

    // Rerun: same step (s2, its first addition) and the last confirmed weighing on the screen;
    // the port's lock died with the killed process.
    let cmd = format!(
        "{}; echo \"tintlab exit $?\"; stty -a; sleep 60",
        bench_cmd(&p, &port_args).replacen("exec env", "env", 1)
    );
    let t = Tmux::start(session_name("bench-rerun"), &cmd);
    let (_, next) = lab_state(&p.db, &p.plan);
    let next = next.unwrap();
    assert_eq!(next.step_id, "s2");
    // The step to resume, the last confirmed weighing and the progress, on one screen.
    t.wait_for_all(
        &[
            &format!(
                "Step {} ({}), addition {} of",
                next.step_id,
                next.step_index + 1,
                next.input_index + 1
            ),
            &format!("Last confirmed: {:.2} g of base", w2.actual_g),
            "1/",
        ],
        20,
    );
    let (third, w3) = weigh_on_port(&t, &p, &sim, 2);
    assert_eq!((third.step_id.as_str(), third.input_index), ("s2", 0));
    assert_eq!(w3.operator, "carol");
    // Quitting restores the terminal: the shell's echo and canonical mode are back.
    t.keys(&["q"]);
    let s = t.wait_for("tintlab exit 0", 10);
    assert!(
        s.contains(" icanon") && s.contains(" echo "),
        "the terminal is back in cooked mode:\n{s}"
    );
    drop(t);

    // --simulate: the screen's simulated balance and its pour key, at the next addition.
    let t = Tmux::start(
        session_name("bench-sim"),
        &bench_cmd(&p, "--simulate --operator dave"),
    );
    t.wait_for("Last confirmed:", 20);
    let (_, next) = lab_state(&p.db, &p.plan);
    let next = next.unwrap();
    assert_eq!((next.step_id.as_str(), next.input_index), ("s2", 1));
    t.wait_for("on the pan and tare", 15);
    t.keys(&["t"]);
    t.wait_for("g to go", 15);
    t.keys(&["p"]);
    t.wait_for("inside tolerance: c records it", 20);
    t.keys(&["c"]);
    let w = wait_for_weighings(&p.db, &p.plan, 4, &t);
    let w4 = &w[3];
    assert_eq!(w4.operator, "dave");
    assert_eq!(w4.step_id.as_deref(), Some("s2"));
    assert!((w4.actual_g - next.target_g).abs() <= next.tolerance_g);
    assert!(w4
        .balance_id
        .as_deref()
        .unwrap()
        .contains("simulated MT-SICS"));
    t.wait_for("2/", 10);
    t.keys(&["q"]);
    let t0 = Instant::now();
    while alive(&t) && t0.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(!alive(&t), "q quits");
    // Nothing recorded twice across the kill and the reruns: the four weighings are the plan's
    // first four additions in working order, each once (its step and its source).
    let (all, _) = lab_state(&p.db, &p.plan);
    let additions: Vec<(String, String)> = all
        .iter()
        .map(|w| {
            (
                w.step_id.clone().unwrap_or_default(),
                format!("{:?}", w.source),
            )
        })
        .collect();
    let mut once = additions.clone();
    once.sort();
    once.dedup();
    assert_eq!(
        once.len(),
        additions.len(),
        "an addition recorded twice: {additions:?}"
    );
    let planned: Vec<String> = read_plan(&p.plan)
        .steps
        .iter()
        .flat_map(|s| s.inputs.iter().map(move |_| s.id.clone()))
        .take(4)
        .collect();
    let steps: Vec<String> = additions.iter().map(|(s, _)| s.clone()).collect();
    assert_eq!(steps, planned, "{additions:?}");
}

fn run_err(p: &Paths, db: &Path, args: &[&str]) -> String {
    let out = bench(db, p.dir.path(), &["run", p.plan.to_str().unwrap()])
        .args(args)
        .output()
        .unwrap();
    assert!(!out.status.success(), "{args:?} must fail");
    assert!(out.stdout.is_empty());
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn errors_come_before_the_screen_opens() {
    let _pty = PTY.lock().unwrap_or_else(|e| e.into_inner());
    let p = paths();
    let sim = sim(&p.link);
    let link = p.link.to_str().unwrap();
    let port = ["--port", link, "--protocol", "mt-sics"];

    let e = run_err(&p, &p.dir.path().join("nowhere.sqlite"), &port);
    assert!(e.contains("no lab database at"), "{e}");
    assert!(!p.dir.path().join("nowhere.sqlite").exists(), "not created");

    let empty = p.dir.path().join("empty.sqlite");
    Store::open(&empty).unwrap();
    let e = run_err(&p, &empty, &port);
    assert!(
        e.contains("does not have") && e.contains("no open master batch of black"),
        "{e}"
    );

    let e = run_err(
        &p,
        &p.db,
        &["--port", p.dir.path().join("ttyNONE").to_str().unwrap()],
    );
    assert!(e.contains("no serial port at"), "{e}");

    {
        let _held = tintlab::bench::port::lock(link).unwrap();
        let e = run_err(&p, &p.db, &port);
        assert!(
            e.contains("is busy") && e.contains(&format!("process {}", std::process::id())),
            "{e}"
        );
    }

    sim.handle().inject(Fault::Silent(Duration::from_secs(120)));
    let e = run_err(&p, &p.db, &[&port[..], &["--wait-s", "1"]].concat());
    assert!(e.contains("is not a balance"), "{e}");
    let e = run_err(
        &p,
        &p.db,
        &["--port", link, "--protocol", "auto", "--wait-s", "0.2"],
    );
    assert!(e.contains("does not answer as a balance"), "{e}");
    drop(sim);

    // A working balance, but no terminal to draw on.
    let sim = self::sim(&p.link);
    let e = run_err(&p, &p.db, &port);
    assert!(e.contains("needs a terminal"), "{e}");
    let e = run_err(&p, &p.db, &["--simulate"]);
    assert!(e.contains("needs a terminal"), "{e}");
    drop(sim);
    // Nothing was weighed by any of these.
    assert!(lab_state(&p.db, &p.plan).0.is_empty());
}
