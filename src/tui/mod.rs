//! The terminal app: one keyboard-driven TUI over the lab.
//!
//! - [`action`]: the serialisable [`Action`] everything goes through;
//! - [`keymap`]: default keys and the TOML override;
//! - [`snapshot`]: the read-only copy of the lab the screens show;
//! - [`app`]: state and how actions change it (pure), returning effects;
//! - [`session`]: carries out the effects (database, balance, jobs);
//! - [`worker`]: the balance thread and long jobs, off the UI thread;
//! - [`bench`]: the next addition of a plan and the tolerance verdict;
//! - [`measurements`], [`pigments`]: the Measurements and Pigments screens' work, driven by
//!   [`labwork`] on [`task`]s (progress, cancel);
//! - [`view`]: drawing, from the state only.

pub mod action;
pub mod app;
pub mod bench;
pub mod editor;
pub mod history;
pub mod keymap;
pub mod labwork;
pub mod measurements;
pub mod pigments;
pub mod plan;
pub mod session;
pub mod snapshot;
pub mod task;
pub mod view;
pub mod worker;

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context as _, Result};
use ratatui::crossterm::event::{self, Event, KeyEventKind};

pub use action::{Action, Screen};
pub use keymap::KeyMap;
pub use session::Session;

/// The key file: `TINTLAB_KEYS`, else `keys.toml` in the data directory when it exists.
pub fn load_keymap() -> Result<KeyMap> {
    let path = std::env::var_os("TINTLAB_KEYS")
        .map(PathBuf::from)
        .unwrap_or_else(|| crate::paths::data_dir().join("keys.toml"));
    if path.exists() {
        KeyMap::load(&path)
    } else {
        Ok(KeyMap::default())
    }
}

/// The app draws on a terminal and reads its keys: refuse, before any file is opened or
/// created, when standard input or output is not one (a pipe, a file, a cron job).
pub fn require_terminal() -> Result<()> {
    use std::io::IsTerminal;
    if std::io::stdin().is_terminal() && std::io::stdout().is_terminal() {
        return Ok(());
    }
    anyhow::bail!(
        "the tintlab app needs a terminal (standard input and output are not one); run it in a terminal, or use a command such as `tintlab stock list` (see `tintlab --help`)"
    )
}

/// Open a session on `db` (the caller decides whether a simulated balance is attached).
pub fn open_session(db: &Path) -> Result<Session> {
    let store = tintlab_store::Store::open(db)
        .with_context(|| format!("cannot open the lab database {}", db.display()))?;
    Session::new(
        store,
        load_keymap()?,
        view::truecolor_from_env(),
        crate::clock::today(),
        crate::paths::lab_data_dir(),
    )
}

/// Run the app in the terminal until the user quits. `ratatui::init` installs a panic hook
/// that restores the terminal; `restore` runs on every other way out.
pub fn run(mut session: Session) -> Result<()> {
    let mut terminal = ratatui::init();
    // ratatui's hook restores the terminal on a panic; a worker thread's panic is caught and
    // shown as a task error, so it must not tear the screen down (nor print over it).
    let restore_hook = std::panic::take_hook();
    let ui_thread = std::thread::current().id();
    std::panic::set_hook(Box::new(move |info| {
        if std::thread::current().id() == ui_thread {
            // Mouse capture is ours, not ratatui's: undo it before its hook restores the rest.
            let _ = ratatui::crossterm::execute!(
                std::io::stdout(),
                ratatui::crossterm::event::DisableMouseCapture
            );
            restore_hook(info);
        } else {
            tracing::error!("worker thread panicked: {info}");
        }
    }));
    let _ = ratatui::crossterm::execute!(
        std::io::stdout(),
        ratatui::crossterm::event::EnableMouseCapture
    );
    let out = event_loop(&mut terminal, &mut session);
    let _ = ratatui::crossterm::execute!(
        std::io::stdout(),
        ratatui::crossterm::event::DisableMouseCapture
    );
    ratatui::restore();
    out
}

fn event_loop(terminal: &mut ratatui::DefaultTerminal, session: &mut Session) -> Result<()> {
    let size = terminal.size()?;
    session.dispatch(Action::Resize(size.width, size.height));
    loop {
        session.pump();
        terminal.draw(|f| view::render(f, &session.app))?;
        if session.app.quit {
            return Ok(());
        }
        if event::poll(Duration::from_millis(100))? {
            match event::read()? {
                Event::Key(k) if k.kind == KeyEventKind::Press => {
                    if let event::KeyCode::Char(c) = k.code {
                        task::injected_ui_fault(c);
                    }
                    let typing = (session.app.inv_searching
                        && session.app.screen == Screen::Inventory)
                        || labwork::typing(&session.app)
                        || editor::typing(&session.app);
                    let action = match k.code {
                        event::KeyCode::Char(c)
                            if typing && !k.modifiers.contains(event::KeyModifiers::CONTROL) =>
                        {
                            Some(Action::Type(c))
                        }
                        event::KeyCode::Backspace if typing => Some(Action::Backspace),
                        _ => session.app.keymap.action(&k),
                    };
                    if let Some(a) = action {
                        session.dispatch(a);
                    }
                }
                Event::Mouse(m) => {
                    use event::MouseEventKind::*;
                    match m.kind {
                        ScrollUp => session.dispatch(Action::Up),
                        ScrollDown => session.dispatch(Action::Down),
                        Down(_) if m.row == 0 => {
                            // A click on the tab bar: tabs are "N Title" separated by "|".
                            if let Some(s) = tab_at(m.column, session.app.size.0) {
                                session.dispatch(Action::Goto(s));
                            }
                        }
                        _ => {}
                    }
                }
                Event::Resize(w, h) => session.dispatch(Action::Resize(w, h)),
                _ => {}
            }
        }
    }
}

/// Which tab a click at `column` of the tab bar hits.
pub fn tab_at(column: u16, width: u16) -> Option<Screen> {
    let mut x = 0u16;
    for (i, s) in Screen::ALL.iter().enumerate() {
        // " N Title " plus the divider.
        let w = format!("{} {}", i + 1, s.tab_title(width)).chars().count() as u16 + 2;
        if column >= x && column < x + w {
            return Some(*s);
        }
        x += w + 1;
    }
    None
}
