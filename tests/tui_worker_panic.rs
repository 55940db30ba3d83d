//! A panic on one of the app's worker threads (a bug in the work of a task) is shown as that
//! task's error, the app goes on, and the terminal comes back usable when the technician quits.
//! The panic is made by the test-only fault hook of `tintlab::tui::task` (debug builds only:
//! the variable it reads does nothing in a release build). The hook is read from the process's
//! environment, so this file holds one test: first the real terminal (tmux, the variable set
//! for the app's shell only, before this process sets it: a tmux server started here keeps the
//! environment it started with, and other tests' apps must not inherit the fault), then the
//! same fault in process, where the task's error can be read from the app's state.

use std::time::Duration;

use tintlab::tui::task::{FAULT_ENV, UI_FAULT_ENV};
use tintlab::tui::{Action, Screen};

mod support;
use support::tmux::{tmux_or_skip, Tmux};
use support::tui::{demo_session, type_text};

const WAIT: Duration = Duration::from_secs(60);

fn example() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/examples/measurement.json")
}

#[test]
fn a_worker_panic_is_shown_as_that_tasks_error_and_the_terminal_is_restored() {
    in_tmux();
    ui_panic_in_tmux();
    in_process();
}

/// A panic on the UI thread itself ends the app, and its panic hook gives the terminal back:
/// canonical mode with echo, and no mouse reporting left on (tmux's `mouse_any_flag` is the
/// pane's "report every mouse event" mode that the app switches on while it runs).
fn ui_panic_in_tmux() {
    if !tmux_or_skip() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let cmd = format!(
        "{UI_FAULT_ENV}=Z TINTLAB_DATA_HOME={home} TINTLAB_DB={home}/real.sqlite {bin} demo --at {home}/demo.sqlite 2>{home}/stderr.txt; \
         echo APP-EXITED-$?; echo \"MODES $(stty -a | tr ' ' '\\n' | grep -x -e '-*icanon' -e '-*echo' | tr '\\n' ' ')\"; sleep 5",
        home = dir.path().display(),
        bin = env!("CARGO_BIN_EXE_tintlab"),
    );
    let t = Tmux::start(format!("tintlab-ui-panic-{}", std::process::id()), &cmd);
    t.wait_for("Open plans", 30);
    assert_eq!(
        t.pane_flag("mouse_any_flag"),
        "1",
        "the app should capture the mouse"
    );
    t.keys(&["Z"]);
    let after = t.wait_for("APP-EXITED-101", 10);
    assert_line_mode(&t, &after);
    assert_eq!(
        t.pane_flag("mouse_any_flag"),
        "0",
        "mouse capture was left on after the panic\n{after}"
    );
    let stderr = std::fs::read_to_string(dir.path().join("stderr.txt")).unwrap();
    assert!(
        stderr.contains("injected fault on the UI thread"),
        "{stderr}"
    );
}

/// The import's worker panics; the app shows the import's error, goes on, and a second import
/// without the fault succeeds.
fn in_process() {
    std::env::set_var(FAULT_ENV, "import ");
    let dir = tempfile::tempdir().unwrap();
    let (mut s, _) = demo_session(&dir, 1000, 3, false, chrono::Local::now().date_naive());
    s.dispatch(Action::Goto(Screen::Measurements));
    assert!(s.wait_lab(WAIT));
    s.dispatch(Action::ImportFile);
    type_text(&mut s, &example().display().to_string());
    s.dispatch(Action::Select);
    assert!(s.wait_lab(WAIT), "the import did not finish");
    let err = s.app.meas.import_error.clone().expect("the import's error");
    assert!(
        err.contains("failed unexpectedly") && err.contains("injected fault in the task 'import "),
        "{err}"
    );
    assert!(!s.app.quit);
    assert!(s.app.meas.imported.is_none(), "nothing imported");
    let text = support::tui::render(&s, 120, 40);
    assert!(text.contains("the import failed"), "{text}");
    assert!(text.contains("failed unexpectedly"), "{text}");
    // The app goes on: the same import without the fault succeeds.
    std::env::remove_var(FAULT_ENV);
    s.dispatch(Action::ImportFile);
    type_text(&mut s, &example().display().to_string());
    s.dispatch(Action::Select);
    assert!(s.wait_lab(WAIT), "the second import did not finish");
    assert!(
        s.app.meas.import_error.is_none(),
        "{:?}",
        s.app.meas.import_error
    );
    assert!(s.app.meas.imported.is_some());
}

/// The same in a real terminal: the app's frame stays up with the error, and after q the shell
/// has its terminal back in canonical mode with echo.
fn in_tmux() {
    if !tmux_or_skip() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // After the app exits the shell reports its status and whether the terminal is back in
    // canonical (line) mode with echo, as it was before the app put it in raw mode.
    let cmd = format!(
        "{FAULT_ENV}='import ' TINTLAB_DATA_HOME={home} TINTLAB_DB={home}/real.sqlite {bin} demo --at {home}/demo.sqlite; \
         echo APP-EXITED-$?; echo \"MODES $(stty -a | tr ' ' '\\n' | grep -x -e '-*icanon' -e '-*echo' | tr '\\n' ' ')\"; sleep 5",
        home = dir.path().display(),
        bin = env!("CARGO_BIN_EXE_tintlab"),
    );
    let t = Tmux::start(format!("tintlab-panic-{}", std::process::id()), &cmd);
    t.wait_for("Open plans", 30);
    t.keys(&["3"]);
    t.wait_for("samples", 10);
    t.keys(&["i"]);
    t.wait_for("Import: path", 10);
    t.type_text(&example().display().to_string());
    t.keys(&["Enter"]);
    let screen = t.wait_for_all(&["the import failed", "failed unexpectedly"], 30);
    // The app's own frame is still up (its tab bar), not torn down by the panic.
    assert!(screen.contains("1 Today"), "{screen}");
    assert!(!screen.contains("panicked at"), "{screen}");
    t.keys(&["q"]);
    let after = t.wait_for("APP-EXITED-0", 10);
    assert_line_mode(&t, &after);
}

/// The shell's report after the app: the terminal is back in canonical (line) mode with echo.
fn assert_line_mode(t: &Tmux, after: &str) {
    let modes = t.wait_for("MODES ", 5);
    let line = modes
        .lines()
        .find(|l| l.starts_with("MODES "))
        .unwrap()
        .to_string();
    assert!(
        line.split_whitespace().any(|w| w == "icanon")
            && line.split_whitespace().any(|w| w == "echo"),
        "the terminal was left in raw mode: {line}\n{after}"
    );
}
