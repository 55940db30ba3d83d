//! Key flows through the app's action layer on a seeded demo lab: two bench weighings that
//! land in the database, refusal outside tolerance and the flagged override, navigation,
//! configurable keys, and the demo never touching the real lab.

use std::path::PathBuf;

use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use tintlab::tui::{Action, KeyMap, Screen, Session};

mod support;
use support::cli::data_dir;
use support::tui::{demo_session, reading};

/// The demo lab (1000 photons per band, seed 3) with a named balance, opened today.
fn session(dir: &tempfile::TempDir) -> (Session, PathBuf) {
    let (mut s, db) = demo_session(dir, 1000, 3, false, chrono::Local::now().date_naive());
    s.app.balance.name = Some("test balance".into());
    (s, db)
}

#[test]
fn demo_lab_has_what_the_issue_lists() {
    let dir = tempfile::tempdir().unwrap();
    let (s, _) = session(&dir);
    let lab = &s.app.lab;
    let kinds: Vec<&str> = lab.containers.iter().map(|c| c.kind.as_str()).collect();
    assert!(
        kinds.contains(&"master_batch")
            && kinds.contains(&"dilution")
            && kinds.contains(&"base_stock"),
        "{kinds:?}"
    );
    assert_eq!(lab.targets.len(), 3);
    assert!(lab.targets.iter().any(|t| t.name.contains("out of gamut")));
    assert_eq!(lab.recipes.len(), 9, "the paper's Table 2");
    let plan = lab.plans.first().expect("a ready plan");
    assert!(plan.is_open() && plan.total_steps() > 0 && plan.done_steps() == 0);
    // Master batches hold 5 % pigment, computed by the store from the recorded weighings.
    let mb = lab
        .containers
        .iter()
        .find(|c| c.label == "MB-white")
        .unwrap();
    assert!((mb.pigment_fractions()["white"] - 0.05).abs() < 1e-12);
    let dil = lab
        .containers
        .iter()
        .find(|c| c.label == "D-white-1.25")
        .unwrap();
    assert!((dil.pigment_fractions()["white"] - 0.0125).abs() < 1e-12);
}

#[test]
fn two_bench_weighings_are_recorded_and_complete_a_step() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, db) = session(&dir);
    s.dispatch(Action::Goto(Screen::Bench));
    let first = s.app.next_addition().unwrap();
    assert_eq!((first.step_index, first.input_index), (0, 0));
    // The bench machine asks for a tare before each addition.
    s.dispatch(Action::Tare);
    // Unstable: refused. Outside tolerance: refused.
    s.dispatch(reading(first.target_g, false));
    s.dispatch(Action::Confirm);
    assert!(s.app.message.as_deref().unwrap().contains("not stable"));
    s.dispatch(reading(first.target_g + 3.0 * first.tolerance_g, true));
    s.dispatch(Action::Confirm);
    assert!(s.app.message.as_deref().unwrap().contains("outside"));
    assert_eq!(
        s.store.weighings().unwrap().len(),
        14,
        "nothing recorded yet"
    );
    // Inside tolerance: recorded with the plan and step.
    s.dispatch(reading(first.target_g + 0.01, true));
    s.dispatch(Action::Confirm);
    let after_one = s.app.next_addition().unwrap();
    assert_eq!((after_one.step_index, after_one.input_index), (0, 1));
    // The second addition of the step, over-poured and recorded with the override: flagged.
    s.dispatch(Action::Tare);
    s.dispatch(reading(after_one.target_g + 0.2, true));
    s.dispatch(Action::ConfirmOverride);
    let ws = s.store.weighings().unwrap();
    assert_eq!(ws.len(), 16);
    let (a, b) = (&ws[14], &ws[15]);
    assert_eq!(a.step_id.as_deref(), Some(first.step_id.as_str()));
    assert!((a.actual_g - (first.target_g + 0.01)).abs() < 1e-9 && a.note.is_none());
    assert!(b.note.as_deref().unwrap().contains("override"));
    let plan_id = s.app.lab.plans[0].summary.id;
    let progress = s.store.plan_progress(plan_id).unwrap();
    assert!(progress.is_done(&first.step_id));
    assert_eq!(s.app.next_addition().unwrap().step_index, 1);
    // The new container holds both additions.
    let c = s.store.container(&first.container).unwrap();
    assert!((c.mass_g - (a.actual_g + b.actual_g)).abs() < 1e-6);
    // A fresh session on the same file resumes at the same place.
    drop(s);
    let store = tintlab_store::Store::open(&db).unwrap();
    let s2 = Session::new(
        store,
        KeyMap::default(),
        false,
        chrono::Local::now().date_naive(),
        data_dir(),
    )
    .unwrap();
    assert_eq!(s2.app.next_addition().unwrap().step_index, 1);
}

#[test]
fn no_balance_no_recording() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, _) = session(&dir);
    s.app.balance.name = None;
    s.dispatch(Action::Goto(Screen::Bench));
    s.dispatch(reading(10.0, true));
    s.dispatch(Action::Confirm);
    assert!(s.app.message.as_deref().unwrap().contains("no balance"));
    assert_eq!(s.store.weighings().unwrap().len(), 14);
}

#[test]
fn navigation_and_help_through_actions() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, _) = session(&dir);
    assert_eq!(s.app.screen, Screen::Today);
    s.dispatch(Action::NextScreen);
    assert_eq!(s.app.screen, Screen::Inventory);
    s.dispatch(Action::PrevScreen);
    s.dispatch(Action::PrevScreen);
    assert_eq!(s.app.screen, Screen::Bench);
    s.dispatch(Action::ToggleHelp);
    s.dispatch(Action::Goto(Screen::Plan)); // swallowed while help is open
    assert_eq!(s.app.screen, Screen::Bench);
    s.dispatch(Action::Back);
    assert!(!s.app.help);
    s.dispatch(Action::Goto(Screen::Plan));
    s.dispatch(Action::Select);
    assert_eq!(
        s.app.screen,
        Screen::Bench,
        "Enter on an open plan goes to the bench"
    );
    // Actions are data: a flow written as JSON replays the same.
    let flow: Vec<Action> = serde_json::from_str(r#"["quit"]"#).unwrap();
    for a in flow {
        s.dispatch(a);
    }
    assert!(s.app.quit);
    let json = serde_json::to_string(&Action::Goto(Screen::Bench)).unwrap();
    assert_eq!(
        serde_json::from_str::<Action>(&json).unwrap(),
        Action::Goto(Screen::Bench)
    );
}

#[test]
fn key_bindings_from_toml() {
    let map = KeyMap::default()
        .with_toml("[keys]\n\"x\" = \"confirm\"\n\"F8\" = \"goto:bench\"\n\"ctrl-q\" = \"quit\"\n")
        .unwrap();
    let key = |c| KeyEvent::new(c, KeyModifiers::NONE);
    assert_eq!(map.action(&key(KeyCode::Char('x'))), Some(Action::Confirm));
    assert_eq!(
        map.action(&key(KeyCode::F(8))),
        Some(Action::Goto(Screen::Bench))
    );
    assert_eq!(
        map.action(&KeyEvent::new(KeyCode::Char('q'), KeyModifiers::CONTROL)),
        Some(Action::Quit)
    );
    assert_eq!(
        map.action(&key(KeyCode::Char('?'))),
        Some(Action::ToggleHelp),
        "defaults stay"
    );
    let e = KeyMap::default()
        .with_toml("[keys]\n\"x\" = \"explode\"\n")
        .unwrap_err();
    assert!(
        format!("{e:#}").contains("unknown action 'explode'"),
        "{e:#}"
    );
    let e = KeyMap::default()
        .with_toml("[keys]\n\"shift-banana\" = \"quit\"\n")
        .unwrap_err();
    assert!(format!("{e:#}").contains("not a key name"), "{e:#}");
    let e = KeyMap::default()
        .with_toml("[keys]\n\"x\" = \"goto:kitchen\"\n")
        .unwrap_err();
    assert!(format!("{e:#}").contains("unknown screen"), "{e:#}");
}

#[test]
fn seed_only_cli_never_touches_the_real_lab() {
    let dir = tempfile::tempdir().unwrap();
    let real = dir.path().join("lab.sqlite");
    let demo_db = dir.path().join("demo.sqlite");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tintlab"))
        .args(["demo", "--seed-only"])
        .arg(&demo_db)
        .args(["--photons", "500", "--json"])
        .env("TINTLAB_DB", &real)
        .env("TINTLAB_DATA_HOME", dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["targets"].as_array().unwrap().len(), 3);
    assert!(v["plan_steps"].as_u64().unwrap() > 0);
    assert!(!real.exists(), "the real lab must not be created");
    // Seeding onto the lab database itself is refused.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tintlab"))
        .args(["demo", "--seed-only"])
        .arg(&real)
        .env("TINTLAB_DB", &real)
        .env("TINTLAB_DATA_HOME", dir.path())
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("is a lab database"));
}
