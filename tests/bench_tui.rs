//! The TUI's Bench screen on the bench workflow machine: insta snapshots of each state (pouring
//! inside tolerance, an over-pour with the recomputed remaining targets, the re-optimisation
//! preview, a balance fault), and a flow through the action layer with the simulated balance:
//! an over-pour in a final mix that only re-optimisation can absorb, accepted, then the rest of
//! the part weighed; the database holds every weighing, none lost or doubled, the decision
//! recorded as its own row at once (a session started right after it goes on with the decided
//! targets) and in the next weighing's note, and a fresh session resumes at the same addition.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use chrono::{NaiveDate, TimeZone, Utc};
use ratatui::backend::TestBackend;
use ratatui::Terminal;
use tintlab::demo::{self, DemoOptions};
use tintlab::tui::action::LiveReading;
use tintlab::tui::worker::{BalanceCommand, BalanceLink};
use tintlab::tui::{view, Action, KeyMap, Screen, Session};
use tintlab_bench::{Decision, Phase, ProposalState};
use tintlab_dilution::StepKind;

fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data")
}

fn open(db: &Path) -> Session {
    let store = tintlab_store::Store::open(db).unwrap();
    let mut s = Session::new(
        store,
        KeyMap::default(),
        false,
        chrono::Local::now().date_naive(),
        data_dir(),
    )
    .unwrap();
    s.app.operator = "tester".into();
    s
}

fn session(dir: &tempfile::TempDir) -> (Session, PathBuf) {
    let db = dir.path().join("demo.sqlite");
    demo::seed(
        &db,
        &data_dir(),
        &DemoOptions {
            photons_per_band: 1000,
            seed: 7,
        },
    )
    .unwrap();
    (open(&db), db)
}

fn render(s: &mut Session) -> String {
    s.app.lab.pin_times(
        NaiveDate::from_ymd_opt(2026, 12, 1).unwrap(),
        Utc.with_ymd_and_hms(2026, 12, 1, 9, 30, 0).unwrap(),
    );
    let mut t = Terminal::new(TestBackend::new(120, 40)).unwrap();
    t.draw(|f| view::render(f, &s.app)).unwrap();
    t.backend().to_string()
}

fn reading(g: f64, stable: bool) -> Action {
    Action::Reading(LiveReading {
        grams: g,
        stable,
        raw: format!("S {} {g:>9.2} g", if stable { "S" } else { "D" }),
    })
}

fn phase(s: &Session) -> Phase {
    s.app.bench.machine.as_ref().unwrap().phase().clone()
}

fn target(s: &Session) -> f64 {
    s.app.bench.machine.as_ref().unwrap().target_g().unwrap()
}

/// Tare, read `grams` (stable) and confirm, overriding when asked.
fn weigh(s: &mut Session, grams: f64, overriding: bool) {
    s.dispatch(Action::Tare);
    s.dispatch(reading(grams, true));
    s.dispatch(if overriding {
        Action::ConfirmOverride
    } else {
        Action::Confirm
    });
}

/// Weigh every addition at its target until the first final mix is next; its step index.
fn weigh_up_to_first_final_mix(s: &mut Session) -> usize {
    loop {
        let m = s
            .app
            .bench
            .machine
            .as_ref()
            .expect("a machine on the demo plan");
        let (i, _) = m.position().unwrap();
        if m.plan().steps[i].kind == StepKind::FinalMix {
            return i;
        }
        let t = m.target_g().unwrap();
        weigh(s, t, false);
    }
}

/// Wait for the re-optimisation job and take its result in.
fn wait_for_proposal(s: &mut Session) {
    let t0 = Instant::now();
    while s.bench_job.is_some() && t0.elapsed() < Duration::from_secs(60) {
        tintlab::tui::bench::poll(s, Some(Duration::from_millis(200)));
    }
    assert!(s.bench_job.is_none(), "the re-optimisation did not finish");
}

/// The sum of the relative deviations |actual/target - 1| of the within-tolerance additions of
/// the part after the decision (the first two: the exact pour and the override), the most the
/// step's scale can have moved since the proposal.
fn relative_drift(part: &[tintlab_store::Weighing]) -> f64 {
    part.iter()
        .skip(2)
        .filter_map(|w| w.target_g.map(|t| (w.actual_g / t - 1.0).abs()))
        .sum()
}

fn weighings_under_plan(db: &Path) -> Vec<tintlab_store::Weighing> {
    let store = tintlab_store::Store::open(db).unwrap();
    let plan = &store.plans().unwrap()[0];
    store.plan_progress(plan.id).unwrap().weighings
}

#[test]
fn bench_screen_states() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, _) = session(&dir);
    s.app.balance.name = Some("test balance".into());
    s.dispatch(Action::Goto(Screen::Bench));
    insta::assert_snapshot!("bench_tare", render(&mut s));

    // Pouring, inside the band and stable: c records it.
    s.dispatch(Action::Tare);
    let t = target(&s);
    s.dispatch(reading(t - 2.0, false));
    assert!(render(&mut s).contains("2.00 g to go"));
    s.dispatch(reading(t + 0.02, true));
    assert_eq!(phase(&s), Phase::Pour);
    insta::assert_snapshot!("bench_pour_inside_tolerance", render(&mut s));

    // A balance fault mid-pour pauses the addition; the next reading resumes it, tare kept.
    s.dispatch(Action::BalanceFault(
        "the balance is disconnected (no answer for 2 s); reconnect the cable".into(),
    ));
    assert!(matches!(phase(&s), Phase::Paused { .. }));
    s.dispatch(Action::Confirm);
    assert!(
        s.store.weighings().unwrap().len() == 14,
        "nothing recorded while paused"
    );
    insta::assert_snapshot!("bench_fault_paused", render(&mut s));
    s.dispatch(reading(t + 0.02, true));
    assert_eq!(
        phase(&s),
        Phase::Pour,
        "resumed at the same addition, tare kept"
    );

    // Over-pour of the first addition, recorded by override: the base that follows is
    // recomputed to keep the dilution's concentration, and the screen shows it.
    let base_before = s.app.bench.machine.as_ref().unwrap().view().additions[1].target_g;
    s.dispatch(reading(t + 2.0, true));
    s.dispatch(Action::Confirm);
    assert!(s.app.message.as_deref().unwrap().contains("outside"));
    s.dispatch(Action::ConfirmOverride);
    assert_eq!(phase(&s), Phase::Tare);
    let v = s.app.bench.machine.as_ref().unwrap().view();
    let base_now = v.additions[1].target_g;
    assert!(
        (base_now / base_before - (t + 2.0) / t).abs() < 1e-9,
        "{base_now} vs {base_before}: base follows the over-pour"
    );
    s.dispatch(Action::Tare);
    s.dispatch(reading(0.0, true));
    let text = render(&mut s);
    assert!(text.contains(&format!("{base_now:.2} g")), "{text}");
    insta::assert_snapshot!("bench_over_pour_recomputed", text);
}

#[test]
fn reoptimisation_preview_snapshot() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, _) = session(&dir);
    s.app.balance.name = Some("test balance".into());
    s.dispatch(Action::Goto(Screen::Bench));
    weigh_up_to_first_final_mix(&mut s);
    let t0 = target(&s);
    weigh(&mut s, t0, false);
    let t1 = target(&s);
    weigh(&mut s, t1 + 3.0, true);
    assert!(
        matches!(phase(&s), Phase::Reoptimise { .. }),
        "{:?}",
        phase(&s)
    );
    assert!(render(&mut s).contains("Re-optimising the recipe"));
    wait_for_proposal(&mut s);
    let text = render(&mut s);
    assert!(
        text.contains("re-optimised") && text.contains("ΔE00"),
        "{text}"
    );
    insta::assert_snapshot!("bench_reoptimise_preview", text);
}

#[test]
fn over_pour_reoptimised_on_the_simulated_balance_is_recorded() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, db) = session(&dir);
    s.app.balance.name = Some("test balance".into());
    s.dispatch(Action::Goto(Screen::Bench));
    let mix = weigh_up_to_first_final_mix(&mut s);
    let before = weighings_under_plan(&db).len();
    let mix_id = s.app.bench.machine.as_ref().unwrap().plan().steps[mix]
        .id
        .clone();
    let n_inputs = s.app.bench.machine.as_ref().unwrap().plan().steps[mix]
        .inputs
        .len();

    // From here the simulated balance reads: pour with `p`, or add grams on its pan directly.
    s.attach_balance(BalanceLink::simulated().unwrap());
    let pump_until = |s: &mut Session, what: &str, ok: &dyn Fn(&Session) -> bool| {
        let t0 = Instant::now();
        while !ok(s) {
            assert!(
                t0.elapsed() < Duration::from_secs(30),
                "timed out waiting for {what}"
            );
            std::thread::sleep(Duration::from_millis(40));
            s.pump();
        }
    };
    let settled = |s: &Session| {
        let v = s.app.bench.machine.as_ref().unwrap().view();
        v.phase == Phase::Pour && v.live_stable && v.live_g.is_some()
    };
    let sim_weigh = |s: &mut Session, extra_g: f64| {
        s.dispatch(Action::Tare);
        pump_until(s, "the tare", &|s| {
            let v = s.app.bench.machine.as_ref().unwrap().view();
            v.phase == Phase::Pour && v.live_g.is_some_and(|g| g.abs() < 0.01) && v.live_stable
        });
        s.dispatch(Action::SimPour);
        if extra_g != 0.0 {
            let b = s.balance.as_ref().unwrap();
            b.commands
                .send(BalanceCommand::Pour(extra_g, Duration::from_millis(200)))
                .unwrap();
        }
        let t = target(s);
        pump_until(s, "the pour to settle", &|s| {
            settled(s)
                && s.app
                    .bench
                    .machine
                    .as_ref()
                    .unwrap()
                    .view()
                    .live_g
                    .is_some_and(|g| g > t + extra_g - 0.05)
        });
        s.dispatch(if extra_g != 0.0 {
            Action::ConfirmOverride
        } else {
            Action::Confirm
        });
    };

    sim_weigh(&mut s, 0.0);
    sim_weigh(&mut s, 3.0);
    assert!(
        matches!(phase(&s), Phase::Reoptimise { .. }),
        "{:?}",
        phase(&s)
    );
    // Not before a decision: taring and confirming do nothing.
    s.dispatch(Action::Tare);
    assert!(matches!(phase(&s), Phase::Reoptimise { .. }));
    wait_for_proposal(&mut s);
    let proposal = match s.app.bench.machine.as_ref().unwrap().proposal() {
        ProposalState::Ready { proposal } => proposal.clone(),
        other => panic!("no proposal: {other:?} ({:?})", s.app.message),
    };
    // Whether re-optimising helps is `crates/bench/tests/reoptimise.rs`'s claim (a re-optimiser
    // that only rescales fails there); here the preview must not offer a choice that is none:
    // re-optimising is at least as good, and when it is no better the screen says so.
    assert!(
        proposal.delta_e00_vs_plan.proposed <= proposal.delta_e00_vs_plan.declined + 1e-9,
        "{:?}",
        proposal.delta_e00_vs_plan
    );
    let text = render(&mut s);
    assert_eq!(
        text.contains("no better than rescaling"),
        proposal.no_better_than_rescaling(),
        "gain {:.4} ΔE00 over rescaling:\n{text}",
        proposal.gain_over_rescaling()
    );
    s.dispatch(Action::AcceptProposal);
    assert_eq!(phase(&s), Phase::Tare);
    assert_eq!(target(&s), proposal.targets_g[2]);
    // The decision is its own row at once, with what was shown; a session started now (as after
    // a crash before the next weighing) goes on with the decided targets without asking again.
    {
        let store = tintlab_store::Store::open(&db).unwrap();
        let plan_id = s.app.bench.plan_id.unwrap();
        let rows = store.decisions(plan_id).unwrap();
        assert_eq!(rows.len(), 1, "{rows:?}");
        let d = &rows[0];
        assert_eq!(d.decision, tintlab_store::DecisionKind::Accepted);
        assert_eq!(d.step_id, mix_id);
        assert_eq!(d.targets_g, proposal.targets_g);
        assert_eq!(d.operator, "tester");
        assert_eq!(
            d.delta_e00_proposed,
            Some(proposal.delta_e00_vs_plan.proposed)
        );
        assert_eq!(
            d.delta_e00_declined,
            Some(proposal.delta_e00_vs_plan.declined)
        );
        assert_eq!(
            d.proposal.as_ref().unwrap()["targets_g"],
            serde_json::to_value(&proposal.targets_g).unwrap()
        );
        assert_eq!(
            d.after_weighing_id,
            weighings_under_plan(&db).last().map(|w| w.id)
        );
        let mut crashed = open(&db);
        crashed.dispatch(Action::Goto(Screen::Bench));
        let m = crashed.app.bench.machine.as_ref().unwrap();
        assert_eq!(m.phase(), &Phase::Tare, "not stuck again");
        assert_eq!(m.target_g(), Some(proposal.targets_g[2]));
        assert_eq!(
            m.position(),
            s.app.bench.machine.as_ref().unwrap().position()
        );
    }

    // The rest of the part on the simulated balance, to the re-optimised targets.
    while s
        .app
        .bench
        .machine
        .as_ref()
        .unwrap()
        .current_step_id()
        .as_deref()
        == Some(mix_id.as_str())
    {
        let (_, j) = s.app.bench.machine.as_ref().unwrap().position().unwrap();
        let t = target(&s);
        // The machine rescales the rest of the part for the in-tolerance deviations of the
        // additions weighed after the decision (a pigment carrier fixes the scale k to its
        // actual/target ratio), so the proposal's target moves by at most that relative
        // deviation, plus the balance's 0.05 g.
        let drift = relative_drift(&weighings_under_plan(&db)[before..]);
        assert!(
            (t - proposal.targets_g[j]).abs() <= 0.05 + drift * proposal.targets_g[j] + 1e-9,
            "addition {j}: {t} vs the proposal's {} (relative drift {drift})",
            proposal.targets_g[j]
        );
        sim_weigh(&mut s, 0.0);
        assert!(
            !matches!(phase(&s), Phase::Reoptimise { .. }),
            "asked again"
        );
    }

    // The database: every weighing of the part there once, in order, with the decision.
    let all = weighings_under_plan(&db);
    assert_eq!(all.len(), before + n_inputs, "none lost, none doubled");
    let part: Vec<_> = all[before..].iter().collect();
    assert!(part
        .iter()
        .all(|w| w.step_id.as_deref() == Some(mix_id.as_str())));
    let notes: Vec<Option<Decision>> = part
        .iter()
        .map(|w| w.note.as_deref().and_then(Decision::from_note))
        .collect();
    assert_eq!(notes.iter().filter(|d| d.is_some()).count(), 1);
    match &notes[2] {
        Some(Decision::Reoptimised { targets_g, .. }) => assert_eq!(targets_g, &proposal.targets_g),
        other => panic!("the decision is not with the next weighing: {other:?}"),
    }
    assert!(part[1].note.as_deref().unwrap().contains("override"));
    for (j, w) in part.iter().enumerate().skip(2) {
        // Within tolerance of its target, which follows the proposal (rescaled for the small
        // in-tolerance deviations of the additions before it).
        let t = w.target_g.unwrap();
        assert!((w.actual_g - t).abs() <= 0.05 + 1e-9, "{w:?}");
        let drift = relative_drift(&all[before..before + j]);
        assert!(
            (t - proposal.targets_g[j]).abs() <= 0.05 + drift * proposal.targets_g[j] + 1e-9,
            "{w:?} (relative drift {drift})"
        );
        assert!(w.stable && w.raw_frames[0].starts_with('S'), "{w:?}");
    }
    let store = tintlab_store::Store::open(&db).unwrap();
    let label = &s.app.bench.machine.as_ref().unwrap().plan().steps[mix].label;
    let c = store.container(label).unwrap();
    let sum: f64 = part.iter().map(|w| w.actual_g).sum();
    assert!((c.mass_g - sum).abs() < 1e-6, "{} vs {sum}", c.mass_g);
    let progress = store.plan_progress(store.plans().unwrap()[0].id).unwrap();
    assert!(progress.is_done(&mix_id));

    // A fresh session resumes after the part, with the same targets as the live machine.
    let live = s.app.bench.machine.as_ref().unwrap().clone();
    drop(s);
    let mut again = open(&db);
    again.dispatch(Action::Goto(Screen::Bench));
    let resumed = again.app.bench.machine.as_ref().unwrap();
    assert_eq!(resumed.position(), live.position());
    assert_eq!(resumed.target_g(), live.target_g());
    assert_eq!(resumed.weighed(), live.weighed());
}
