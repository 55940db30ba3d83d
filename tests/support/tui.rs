//! TUI sessions for tests: a demo lab seeded into a temporary directory, a `Session` on it with
//! the default keys and operator "tester", times pinned for deterministic snapshots, frames
//! rendered on ratatui's TestBackend, and the actions tests send most (readings, typed text).

use std::path::PathBuf;

use chrono::{NaiveDate, TimeZone, Utc};
use ratatui::backend::TestBackend;
use ratatui::Terminal;
use tintlab::demo::{self, DemoOptions};
use tintlab::tui::action::LiveReading;
use tintlab::tui::{view, Action, KeyMap, Session};

/// The day snapshots are pinned to.
pub fn day() -> NaiveDate {
    NaiveDate::from_ymd_opt(2026, 12, 1).unwrap()
}

/// Seed the demo lab at `<dir>/demo.sqlite` (Monte Carlo photons per band and seed as given).
pub fn seed_demo(dir: &tempfile::TempDir, photons_per_band: u64, seed: u64) -> PathBuf {
    let db = dir.path().join("demo.sqlite");
    demo::seed(
        &db,
        &super::cli::data_dir(),
        &DemoOptions {
            photons_per_band,
            seed,
        },
    )
    .expect("seeding the demo lab");
    db
}

/// A session on a freshly seeded demo lab (default keys, operator "tester"), opened on `today`;
/// times are not pinned (see [`pin`]).
pub fn demo_session(
    dir: &tempfile::TempDir,
    photons_per_band: u64,
    seed: u64,
    truecolor: bool,
    today: NaiveDate,
) -> (Session, PathBuf) {
    let db = seed_demo(dir, photons_per_band, seed);
    let store = tintlab_store::Store::open(&db).unwrap();
    let mut s = Session::new(
        store,
        KeyMap::default(),
        truecolor,
        today,
        super::cli::data_dir(),
    )
    .unwrap();
    s.app.operator = "tester".into();
    (s, db)
}

/// Pin the lab's dates and times to [`day`] 09:30 UTC, for deterministic renders.
pub fn pin(s: &mut Session) {
    s.app
        .lab
        .pin_times(day(), Utc.with_ymd_and_hms(2026, 12, 1, 9, 30, 0).unwrap());
}

pub fn terminal(s: &Session, w: u16, h: u16) -> Terminal<TestBackend> {
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    t.draw(|f| view::render(f, &s.app)).unwrap();
    t
}

/// The frame as text.
pub fn render(s: &Session, w: u16, h: u16) -> String {
    terminal(s, w, h).backend().to_string()
}

/// A balance reading as the worker delivers it.
pub fn reading(g: f64, stable: bool) -> Action {
    Action::Reading(LiveReading {
        grams: g,
        stable,
        raw: format!("S {} {g:.2} g", if stable { "S" } else { "D" }),
    })
}

/// Type `text` into the focused prompt, one character at a time.
pub fn type_text(s: &mut Session, text: &str) {
    for c in text.chars() {
        s.dispatch(Action::Type(c));
    }
}
