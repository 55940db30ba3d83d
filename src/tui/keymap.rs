//! Key bindings: a default map, overridable from a TOML file (`keys.toml` in the data
//! directory, or `TINTLAB_KEYS`), e.g.
//!
//! ```toml
//! [keys]
//! "q" = "quit"
//! "ctrl-q" = "quit"
//! "F8" = "goto:bench"
//! "x" = "confirm"
//! ```
//!
//! Key names: a character, or `enter`, `esc`, `tab`, `backtab`, `up`, `down`, `left`, `right`,
//! `backspace`, `F1`..`F12`, each optionally prefixed with `ctrl-`. Actions are the snake_case
//! names of [`Action`]'s simple variants, or `goto:<screen>`.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{bail, Context as _, Result};
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use serde::Deserialize;

use super::action::{Action, Screen};

#[derive(Debug, Clone)]
pub struct KeyMap {
    map: BTreeMap<String, Action>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct KeyFile {
    #[serde(default)]
    keys: BTreeMap<String, String>,
}

impl Default for KeyMap {
    fn default() -> Self {
        let mut map = BTreeMap::new();
        let mut bind = |k: &str, a: Action| {
            map.insert(k.to_string(), a);
        };
        bind("q", Action::Quit);
        bind("ctrl-c", Action::Quit);
        bind("?", Action::ToggleHelp);
        bind("F1", Action::ToggleHelp);
        for (i, s) in Screen::ALL.iter().enumerate() {
            bind(&(i + 1).to_string(), Action::Goto(*s));
        }
        bind("tab", Action::NextScreen);
        bind("backtab", Action::PrevScreen);
        bind("up", Action::Up);
        bind("k", Action::Up);
        bind("down", Action::Down);
        bind("j", Action::Down);
        bind("left", Action::Left);
        bind("h", Action::Left);
        bind("right", Action::Right);
        bind("l", Action::Right);
        bind("enter", Action::Select);
        bind("esc", Action::Back);
        bind("/", Action::Search);
        bind("t", Action::Tare);
        bind("p", Action::SimPour);
        bind("c", Action::Confirm);
        bind("O", Action::ConfirmOverride);
        bind("[", Action::FitStartLeft);
        bind("]", Action::FitStartRight);
        bind("{", Action::FitEndLeft);
        bind("}", Action::FitEndRight);
        bind("r", Action::ComputeRecipe);
        bind("i", Action::ImportFile);
        bind("f", Action::Fit);
        bind("s", Action::SaveResult);
        bind("x", Action::CancelJob);
        bind("u", Action::Undo);
        bind("n", Action::NewBatch);
        bind("+", Action::MoreMass);
        bind("-", Action::LessMass);
        bind("g", Action::PlanBatch);
        bind("P", Action::Print);
        bind("A", Action::AcceptProposal);
        bind("D", Action::DeclineProposal);
        bind("ctrl-r", Action::Reload);
        KeyMap { map }
    }
}

impl KeyMap {
    /// The defaults with the file's bindings on top.
    pub fn load(path: &Path) -> Result<KeyMap> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read the key file {}", path.display()))?;
        Self::default()
            .with_toml(&text)
            .with_context(|| format!("in the key file {}", path.display()))
    }

    pub fn with_toml(mut self, text: &str) -> Result<KeyMap> {
        let file: KeyFile = toml::from_str(text)
            .context("not a key file: expected a [keys] table of \"key\" = \"action\"")?;
        for (key, action) in file.keys {
            let key = normalise(&key).with_context(|| format!("key '{key}'"))?;
            let action = parse_action(&action)?;
            self.map.insert(key, action);
        }
        Ok(self)
    }

    pub fn action(&self, key: &KeyEvent) -> Option<Action> {
        self.map.get(&key_name(key)?).cloned()
    }

    /// The keys bound to `action`, for the help overlay.
    pub fn keys_for(&self, action: &Action) -> Vec<String> {
        self.map
            .iter()
            .filter(|(_, a)| *a == action)
            .map(|(k, _)| k.clone())
            .collect()
    }
}

fn parse_action(name: &str) -> Result<Action> {
    if let Some(screen) = name.strip_prefix("goto:") {
        let s: Screen =
            serde_json::from_value(serde_json::Value::String(screen.into())).map_err(|_| {
                anyhow::anyhow!(
                    "unknown screen '{screen}' in '{name}'; screens: {}",
                    Screen::ALL.map(|s| s.title().to_lowercase()).join(", ")
                )
            })?;
        return Ok(Action::Goto(s));
    }
    match serde_json::from_value::<Action>(serde_json::Value::String(name.into())) {
        Ok(a) => Ok(a),
        Err(_) => bail!(
            "unknown action '{name}'; use one of quit, toggle_help, next_screen, prev_screen, up, down, left, right, \
             select, back, search, tare, sim_pour, confirm, confirm_override, fit_start_left, fit_start_right, \
             fit_end_left, fit_end_right, compute_recipe, import_file, fit, save_result, undo, new_batch, more_mass, \
             less_mass, plan_batch, print, accept_proposal, decline_proposal, cancel_job, reload, goto:<screen>"
        ),
    }
}

fn normalise(key: &str) -> Result<String> {
    let (ctrl, base) = match key.strip_prefix("ctrl-") {
        Some(b) => (true, b),
        None => (false, key),
    };
    let named = [
        "enter",
        "esc",
        "tab",
        "backtab",
        "up",
        "down",
        "left",
        "right",
        "backspace",
    ];
    let ok = base.chars().count() == 1
        || named.contains(&base)
        || (base.starts_with('F') && base[1..].parse::<u8>().is_ok_and(|n| (1..=12).contains(&n)));
    if !ok {
        bail!("not a key name; use a character, enter, esc, tab, backtab, up, down, left, right, backspace or F1..F12, optionally with ctrl-");
    }
    Ok(if ctrl {
        format!("ctrl-{base}")
    } else {
        base.to_string()
    })
}

/// The name of a key press in the map's terms.
pub fn key_name(key: &KeyEvent) -> Option<String> {
    let base = match key.code {
        KeyCode::Char(c) => c.to_string(),
        KeyCode::Enter => "enter".into(),
        KeyCode::Esc => "esc".into(),
        KeyCode::Tab => "tab".into(),
        KeyCode::BackTab => "backtab".into(),
        KeyCode::Up => "up".into(),
        KeyCode::Down => "down".into(),
        KeyCode::Left => "left".into(),
        KeyCode::Right => "right".into(),
        KeyCode::Backspace => "backspace".into(),
        KeyCode::F(n) => format!("F{n}"),
        _ => return None,
    };
    Some(if key.modifiers.contains(KeyModifiers::CONTROL) {
        format!("ctrl-{base}")
    } else {
        base
    })
}
