//! Driving the terminal app in a real terminal: a detached tmux session running a shell command,
//! keys sent with send-keys, the screen read with capture-pane. The session is killed on drop.

use std::process::Command;
use std::time::{Duration, Instant};

/// Whether tmux can be run here.
pub fn have_tmux() -> bool {
    Command::new("tmux")
        .arg("-V")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// False (after saying so) when tmux is missing locally; under CI a missing tmux fails the test
/// (`.ci/run` installs it).
pub fn tmux_or_skip() -> bool {
    if have_tmux() {
        return true;
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "tmux is missing under CI (.ci/run installs it)"
    );
    eprintln!("skipped: tmux is not installed");
    false
}

pub struct Tmux {
    pub name: String,
}

impl Tmux {
    /// A detached 120x40 session `name` running the shell command `cmd`.
    pub fn start(name: String, cmd: &str) -> Tmux {
        let t = Tmux { name };
        let st = Command::new("tmux")
            .args([
                "new-session",
                "-d",
                "-s",
                &t.name,
                "-x",
                "120",
                "-y",
                "40",
                cmd,
            ])
            .status()
            .unwrap();
        assert!(st.success());
        t
    }

    /// Send keys (tmux key names: "Enter", "Escape", "j", ...).
    pub fn keys(&self, keys: &[&str]) {
        let st = Command::new("tmux")
            .args(["send-keys", "-t", &self.name])
            .args(keys)
            .status()
            .unwrap();
        assert!(st.success());
    }

    /// Type `text` literally.
    pub fn type_text(&self, text: &str) {
        let st = Command::new("tmux")
            .args(["send-keys", "-l", "-t", &self.name, text])
            .status()
            .unwrap();
        assert!(st.success());
    }

    /// A format variable of the pane, e.g. `mouse_any_flag` (tmux's `display-message -p`).
    pub fn pane_flag(&self, name: &str) -> String {
        let out = Command::new("tmux")
            .args([
                "display-message",
                "-p",
                "-t",
                &self.name,
                &format!("#{{{name}}}"),
            ])
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout).trim().to_string()
    }

    pub fn screen(&self) -> String {
        let out = Command::new("tmux")
            .args(["capture-pane", "-p", "-t", &self.name])
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    /// Wait until the screen shows `text`; panics with the screen after `secs`.
    pub fn wait_for(&self, text: &str, secs: u64) -> String {
        self.wait_for_all(&[text], secs)
    }

    /// [`Tmux::wait_for`] every one of `texts` on one screen. The app draws a frame in several
    /// writes, so a capture can show one panel and not yet the next (seen on a loaded CI
    /// machine): a test that checks several parts of a screen waits for all of them.
    pub fn wait_for_all(&self, texts: &[&str], secs: u64) -> String {
        let t0 = Instant::now();
        loop {
            let s = self.screen();
            let missing: Vec<&str> = texts.iter().copied().filter(|t| !s.contains(t)).collect();
            if missing.is_empty() {
                return s;
            }
            if t0.elapsed() > Duration::from_secs(secs) {
                panic!("timed out waiting for {missing:?}; the screen was:\n{s}");
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = Command::new("tmux")
            .args(["kill-session", "-t", &self.name])
            .status();
    }
}
