//! Crash safety and concurrency with real processes. A child writing weighings is killed with
//! SIGKILL at random moments, many times; afterwards `check` passes and every weighing the child
//! reported as confirmed (printed only after its commit returned) is in the file with its mass.
//! Two children taking from one container never over-draw it or lose an update.

mod common;
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read};
use std::process::{Command, Stdio};
use std::time::Duration;

use common::*;
use tintlab_store::*;

const STRESS: &str = env!("CARGO_BIN_EXE_tintlab-store-stress");

fn parse_confirmed(out: &str) -> BTreeMap<i64, f64> {
    out.lines()
        .filter_map(|l| {
            let mut it = l.strip_prefix("confirmed ")?.split(' ');
            Some((it.next()?.parse().ok()?, it.next()?.parse().ok()?))
        })
        .collect()
}

#[test]
fn sigkill_at_random_moments_loses_no_confirmed_weighing() {
    let mut lab = lab();
    let path = db_path(&lab.dir);
    // The writer draws 0.25-4.25 g per weighing from BASE; on an idle machine 30 rounds can
    // confirm more than the fixture's 1000 g allows, and an empty BASE is a refusal, not a crash.
    lab.store
        .record_weighing(&NewWeighing::simple(
            Source::lot("partA", "A1"),
            Target::existing("BASE"),
            100_000.0,
            "alice",
        ))
        .unwrap();
    drop(lab.store);
    let mut confirmed = BTreeMap::new();
    // A fixed seed keeps failures reproducible; the moments still vary with the machine's timing.
    let mut rng = 0x1234_5678_9abc_def1u64;
    let mut killed_mid_run = 0;
    for round in 0..30u64 {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        let delay_ms = 2 + rng % 40;
        let mut child = Command::new(STRESS)
            .args([
                "crash",
                path.to_str().unwrap(),
                &round.to_string(),
                "100000",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut first = String::new();
        if round % 2 == 1 {
            // Odd rounds: wait until the writer is writing, so that these kills always land
            // among commits (even rounds may also hit start-up and WAL recovery).
            let mut r = BufReader::new(child.stdout.as_mut().unwrap());
            r.read_line(&mut first).unwrap();
            assert!(first.starts_with("confirmed "), "round {round}: {first:?}");
        }
        std::thread::sleep(Duration::from_millis(delay_ms));
        if child.try_wait().unwrap().is_none() {
            killed_mid_run += 1;
        }
        child.kill().unwrap(); // SIGKILL on Unix
        child.wait().unwrap();
        let mut out = String::new();
        child
            .stdout
            .take()
            .unwrap()
            .read_to_string(&mut out)
            .unwrap();
        let mut err = String::new();
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        assert!(
            !err.contains("error:"),
            "round {round}: the writer failed on its own: {err}"
        );
        confirmed.extend(parse_confirmed(&(first + &out)));
    }
    assert!(
        killed_mid_run >= 25,
        "most kills must land while the writer runs ({killed_mid_run}/30)"
    );
    let s = Store::open(&path).unwrap();
    eprintln!(
        "{} weighings confirmed across 30 kills ({killed_mid_run} mid-run)",
        confirmed.len()
    );
    assert_check_ok(&s);
    let stored: BTreeMap<i64, f64> = s
        .weighings()
        .unwrap()
        .into_iter()
        .map(|w| (w.id, w.actual_g))
        .collect();
    assert!(
        confirmed.len() > 30,
        "the writer confirmed only {} weighings; the test exercised too little",
        confirmed.len()
    );
    for (id, g) in &confirmed {
        let got = stored
            .get(id)
            .unwrap_or_else(|| panic!("confirmed weighing {id} is missing after the kills"));
        assert!(
            (got - g).abs() < 1e-9,
            "weighing {id}: {got} g stored, {g} g confirmed"
        );
    }
    // Nothing half-written: base stock lost exactly what the dilutions gained from it.
    let base = s.container("BASE").unwrap().mass_g;
    let from_base: f64 = s
        .containers()
        .unwrap()
        .iter()
        .flat_map(|c| c.parents.iter())
        .filter(|p| p.source.to_string() == "BASE")
        .map(|p| p.taken_g)
        .sum();
    assert!(
        (base + from_base - 101_000.0).abs() < 1e-7,
        "base {base} + taken {from_base} != 101000 g"
    );
}

#[test]
fn two_processes_taking_from_one_container() {
    let mut lab = lab();
    lab.store
        .record_weighing(&NewWeighing::simple(
            Source::container("BASE"),
            Target::new_or_existing("SHARED", ContainerKind::Dilution),
            30.0,
            "x",
        ))
        .unwrap();
    let path = db_path(&lab.dir);
    let start = lab.dir.path().join("start");
    let spawn = || {
        Command::new(STRESS)
            .args(["take", path.to_str().unwrap(), "SHARED", "0.25"])
            .env("STRESS_START_FILE", &start)
            .env("STRESS_PAUSE_MS", "10")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (mut a, mut b) = (spawn(), spawn());
    // Both open the database and wait; then they race for the same container.
    for c in [&mut a, &mut b] {
        let mut line = String::new();
        BufReader::new(c.stdout.as_mut().unwrap())
            .read_line(&mut line)
            .unwrap();
        assert_eq!(line, "ready\n");
    }
    std::fs::write(&start, "go").unwrap();
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    for o in [&a, &b] {
        assert!(
            o.status.success(),
            "taker failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let (sa, sb) = (
        String::from_utf8_lossy(&a.stdout),
        String::from_utf8_lossy(&b.stdout),
    );
    let (ca, cb) = (parse_confirmed(&sa), parse_confirmed(&sb));
    eprintln!(
        "a: {} takes, {}; b: {} takes, {}",
        ca.len(),
        sa.lines().last().unwrap_or(""),
        cb.len(),
        sb.lines().last().unwrap_or("")
    );
    // 30 g in 0.25 g takes: exactly 120 succeed between them, none twice, nothing over-drawn.
    assert_eq!(
        ca.len() + cb.len(),
        120,
        "a took {}, b took {}",
        ca.len(),
        cb.len()
    );
    assert!(ca.keys().all(|k| !cb.contains_key(k)));
    assert!(
        !ca.is_empty() && !cb.is_empty(),
        "both takers must have raced (a {}, b {})",
        ca.len(),
        cb.len()
    );
    let s = &lab.store;
    let shared = s.container("SHARED").unwrap();
    assert_eq!((shared.mass_g, shared.state), (0.0, ContainerState::UsedUp));
    let received: f64 = s
        .containers()
        .unwrap()
        .iter()
        .filter(|c| c.label.starts_with("T-"))
        .map(|c| c.mass_g)
        .sum();
    assert_eq!(received, 30.0);
    assert_eq!(s.weighings_of("SHARED").unwrap().len(), 121);
    assert_check_ok(s);
}
