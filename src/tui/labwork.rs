//! How the Measurements and Pigments screens take actions and run their work: the app side
//! ([`apply`]: prompt typing, fit-range moves, starting imports, fits and refits, pure state
//! changes returning [`LabEffect`]s) and the session side (carrying the effects out on
//! [`Task`]s, taking the results in each frame, starting the screens' automatic work: the fit
//! of the selected measurement, the quality of the pigment set in use).

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context as _, Result};

use super::action::{Action, Screen};
use super::app::{App, Effect};
use super::measurements::{self as meas, FitView, Imported, Prompt, PromptKind};
use super::pigments::{self as pig, Refit, SetQuality};
use super::session::Session;
use super::task::{Task, CANCELLED};

/// Work for the session from these two screens.
#[derive(Debug, Clone, PartialEq)]
pub enum LabEffect {
    Import(PathBuf),
    /// Fit the listed measurement with this key over its (moved) fit ranges.
    Fit(String),
    /// Store the waiting import as the prompt says.
    StoreImport(String),
    Refit,
    SaveRefit,
    Cancel,
}

/// A running task of these screens.
pub enum Running {
    Import(Task<Result<(Imported, FitView), String>>),
    Fit { key: String, task: Task<FitView> },
    Quality(Task<Result<SetQuality, String>>),
    Refit(Task<Result<Refit, String>>),
}

impl Running {
    fn view(&self) -> super::task::TaskView {
        match self {
            Running::Import(t) => t.view(),
            Running::Fit { task, .. } => task.view(),
            Running::Quality(t) => t.view(),
            Running::Refit(t) => t.view(),
        }
    }
    fn cancel(&self) {
        match self {
            Running::Import(t) => t.progress.cancel(),
            Running::Fit { task, .. } => task.progress.cancel(),
            Running::Quality(t) => t.progress.cancel(),
            Running::Refit(t) => t.progress.cancel(),
        }
    }
}

/// Whether keys type into a prompt (the terminal loop sends characters as `Action::Type`).
pub fn typing(app: &App) -> bool {
    app.screen == Screen::Measurements && app.meas.prompt.is_some()
}

fn lab(e: LabEffect) -> Option<Vec<Effect>> {
    Some(vec![Effect::Lab(e)])
}

fn say(app: &mut App, m: impl Into<String>) -> Option<Vec<Effect>> {
    app.message = Some(m.into());
    Some(vec![])
}

/// The selected entry's key on the Measurements screen.
pub fn selected_key(app: &App) -> Option<String> {
    meas::entries(app)
        .get(app.meas_selected)
        .map(|e| e.key.clone())
}

/// Handle `action` if it belongs to these screens; `None` lets the app handle it.
pub fn apply(app: &mut App, action: &Action) -> Option<Vec<Effect>> {
    if app.help {
        return None;
    }
    if matches!(action, Action::CancelJob) && app.task.is_some() {
        return lab(LabEffect::Cancel);
    }
    if typing(app) {
        return prompt_key(app, action);
    }
    match app.screen {
        Screen::Measurements => measurements_key(app, action),
        Screen::Pigments => pigments_key(app, action),
        _ => None,
    }
}

fn prompt_key(app: &mut App, action: &Action) -> Option<Vec<Effect>> {
    let prompt = app.meas.prompt.as_mut()?;
    match action {
        Action::Type(c) => prompt.text.push(*c),
        Action::Backspace => {
            prompt.text.pop();
        }
        Action::Back => {
            app.meas.prompt = None;
            app.message = Some("cancelled".into());
        }
        Action::Select => {
            let p = app.meas.prompt.take()?;
            return match p.kind {
                PromptKind::ImportPath => match meas::prompt_path(&p.text) {
                    Ok(path) => lab(LabEffect::Import(path)),
                    Err(m) => {
                        app.meas.prompt = Some(p);
                        say(app, m)
                    }
                },
                PromptKind::StoreAs => lab(LabEffect::StoreImport(p.text)),
            };
        }
        // Quitting, resizing and the balance go on while typing.
        Action::Quit | Action::Resize(..) | Action::Reading(_) | Action::BalanceFault(_) => {
            return None
        }
        _ => {}
    }
    Some(vec![])
}

fn move_in(selected: &mut usize, n: usize, d: i64) {
    *selected = if n == 0 {
        0
    } else {
        (*selected as i64 + d).clamp(0, n as i64 - 1) as usize
    };
}

fn measurements_key(app: &mut App, action: &Action) -> Option<Vec<Effect>> {
    match action {
        Action::Up | Action::Down => {
            let n = meas::entries(app).len();
            let d = if *action == Action::Up { -1 } else { 1 };
            move_in(&mut app.meas_selected, n, d);
            Some(vec![])
        }
        // A running fit gives way to an import or another fit (see Session::preempt_fit).
        Action::ImportFile => {
            app.meas.prompt = Some(Prompt {
                kind: PromptKind::ImportPath,
                text: String::new(),
            });
            Some(vec![])
        }
        Action::Fit => match selected_key(app) {
            Some(k) => lab(LabEffect::Fit(k)),
            None => say(app, "no measurement to fit: import one with i"),
        },
        Action::SaveResult => {
            let Some(i) = &app.meas.imported else {
                return say(
                    app,
                    "nothing to store: s stores a new import (import one with i)",
                );
            };
            let _ = i;
            app.meas_selected = 0;
            app.meas.prompt = Some(Prompt {
                kind: PromptKind::StoreAs,
                text: String::new(),
            });
            Some(vec![])
        }
        Action::FitStartLeft | Action::FitStartRight | Action::FitEndLeft | Action::FitEndRight => {
            let key = selected_key(app)?;
            let e = app.meas.shift.entry((key, app.meas_band)).or_insert((0, 0));
            match action {
                Action::FitStartLeft => e.0 -= 1,
                Action::FitStartRight => e.0 += 1,
                Action::FitEndLeft => e.1 -= 1,
                _ => e.1 += 1,
            }
            Some(vec![])
        }
        _ => None,
    }
}

fn pigments_key(app: &mut App, action: &Action) -> Option<Vec<Effect>> {
    match action {
        Action::Up | Action::Down => {
            let n = app.pig.quality.as_ref().map_or(0, |q| q.rows.len());
            let d = if *action == Action::Up { -1 } else { 1 };
            move_in(&mut app.pig.selected, n, d);
            Some(vec![])
        }
        Action::Fit => {
            if app.task.is_some() {
                return say(app, "wait for the running task to finish (x cancels it)");
            }
            if app.lab.pigment_set_in_use().is_none() {
                return say(app, "the lab has no pigment set to start from");
            }
            lab(LabEffect::Refit)
        }
        Action::SaveResult => {
            if app.pig.refit.is_none() {
                return say(
                    app,
                    "nothing to store: f refits the set from the database first",
                );
            }
            lab(LabEffect::SaveRefit)
        }
        Action::Back if app.pig.refit.is_some() => {
            app.pig.refit = None;
            say(app, "refit discarded; the set in use is unchanged")
        }
        _ => None,
    }
}

impl Session {
    pub fn run_lab_effect(&mut self, e: LabEffect) -> Result<()> {
        match e {
            LabEffect::Cancel => {
                if let Some(r) = &self.lab_task {
                    r.cancel();
                    self.app.message = Some("cancelling…".into());
                }
            }
            LabEffect::Import(path) => {
                self.preempt_fit()?;
                let data_dir = self.data_dir.clone();
                self.app.meas.import_error = None;
                let task = Task::spawn(format!("import {}", path.display()), move |p| {
                    let model_for = |m: &tintlab_measure::Measurement| {
                        tintlab_fit::forward::default_model_with_fibre(
                            &data_dir,
                            measured_fibre_mm(m),
                        )
                        .map_err(|e| e.to_string())
                    };
                    meas::import_and_fit(&model_for, path, p)
                });
                self.start(Running::Import(task));
            }
            LabEffect::Fit(key) => {
                self.preempt_fit()?;
                let entries = meas::entries(&self.app);
                let e = entries
                    .iter()
                    .find(|e| e.key == key)
                    .context("that measurement is no longer listed")?;
                let m = meas::with_moved_ranges(e.measurement, &key, &self.app.meas.shift);
                let data_dir = self.data_dir.clone();
                let task = Task::spawn(format!("fit of {}", m.name), move |p| {
                    match tintlab_fit::forward::default_model_with_fibre(
                        &data_dir,
                        measured_fibre_mm(&m),
                    ) {
                        Ok(model) => {
                            let w = super::task::Watched {
                                inner: model.as_ref(),
                                progress: p,
                            };
                            meas::fit(&w, &m, p)
                        }
                        Err(e) => FitView {
                            bands: tintlab_model::BANDS
                                .iter()
                                .map(|b| (*b, Err(e.to_string())))
                                .collect(),
                            seconds: 0.0,
                        },
                    }
                });
                self.start(Running::Fit { key, task });
            }
            LabEffect::StoreImport(text) => {
                let Some(i) = self.app.meas.imported.clone() else {
                    return Ok(());
                };
                let to = meas::parse_store_as(&text, &i.measurement.name);
                match meas::store_import(&mut self.store, &i.measurement, &to) {
                    Ok(msg) => {
                        // The fit moves with it to the stored entry's key.
                        let fit = self.app.meas.fits.remove("import");
                        self.app.meas.imported = None;
                        self.reload()?;
                        let key = match &to {
                            meas::StoreAs::Target(n) => format!("target:{n}"),
                            meas::StoreAs::Sample(l) => {
                                let n = self
                                    .app
                                    .lab
                                    .sample_measurements
                                    .iter()
                                    .filter(|s| s.label == *l)
                                    .count();
                                format!("sample:{l}#{n}")
                            }
                        };
                        if let Some(f) = fit {
                            self.app.meas.fits.insert(key.clone(), f);
                        }
                        if let Some(ix) = meas::entries(&self.app).iter().position(|e| e.key == key)
                        {
                            self.app.meas_selected = ix;
                        }
                        self.app.message = Some(msg);
                    }
                    Err(e) => {
                        // Keep the import and let the user try another answer.
                        self.app.meas.prompt = Some(Prompt {
                            kind: PromptKind::StoreAs,
                            text,
                        });
                        return Err(e.context("the measurement was NOT stored"));
                    }
                }
            }
            LabEffect::Refit => {
                let set = self
                    .app
                    .lab
                    .pigment_set_in_use()
                    .cloned()
                    .context("the lab has no pigment set")?;
                let db = pig::load_database(&self.store)?;
                let data_dir = self.data_dir.clone();
                let stamp = chrono::Utc::now()
                    .format("%Y-%m-%d %H:%M:%S UTC")
                    .to_string();
                let task = Task::spawn(format!("refit of {}", set.name), move |p| {
                    let model = tintlab_fit::forward::default_model(&data_dir)
                        .map_err(|e| e.to_string())?;
                    let w = super::task::Watched {
                        inner: model.as_ref(),
                        progress: p,
                    };
                    pig::refit(&w, &set, &db, &stamp, p)
                });
                self.start(Running::Refit(task));
            }
            LabEffect::SaveRefit => {
                let Some(r) = self.app.pig.refit.take() else {
                    return Ok(());
                };
                if let Err(e) = self
                    .store
                    .save_pigment_set(&serde_json::to_value(&r.set)?, &r.provenance)
                {
                    let m = format!("the refitted set was NOT stored: {e}");
                    self.app.pig.refit = Some(r);
                    anyhow::bail!(m);
                }
                self.reload()?;
                let in_use = self.app.lab.pigment_set_in_use().map(|s| s.name.clone());
                anyhow::ensure!(
                    in_use.as_deref() == Some(r.set.name.as_str()),
                    "stored '{}', but the set in use is {:?}",
                    r.set.name,
                    in_use
                );
                self.app.pig.quality = Some(r.quality.clone());
                self.app.pig.selected = 0;
                self.app.message = Some(format!(
                    "stored '{}' and made it the pigment set in use",
                    r.set.name
                ));
            }
        }
        Ok(())
    }

    /// A measurement fit in progress is cancelled for new work (its result is dropped);
    /// anything else must finish or be cancelled by the user first.
    fn preempt_fit(&mut self) -> Result<()> {
        match &self.lab_task {
            None => Ok(()),
            Some(Running::Fit { task, .. }) => {
                task.progress.cancel();
                self.lab_task = None;
                self.app.task = None;
                Ok(())
            }
            Some(r) => {
                anyhow::bail!("wait for the {} to finish (x cancels it)", r.view().name)
            }
        }
    }

    fn start(&mut self, r: Running) {
        self.app.task = Some(r.view());
        self.lab_task = Some(r);
    }

    /// Take in a finished task (with `wait`, block up to that long for it: tests), update the
    /// progress view, and start the screens' automatic work when nothing runs.
    pub fn poll_lab(&mut self, wait: Option<Duration>) {
        if let Some(r) = self.lab_task.take() {
            match self.finish(r, wait) {
                Some(r) => {
                    self.app.task = Some(r.view());
                    self.lab_task = Some(r);
                    return;
                }
                None => self.app.task = None,
            }
        }
        self.auto_start();
    }

    /// Wait until no task of these screens runs (tests, headless runs).
    pub fn wait_lab(&mut self, timeout: Duration) -> bool {
        let end = std::time::Instant::now() + timeout;
        loop {
            let now = std::time::Instant::now();
            if now >= end {
                return self.lab_task.is_none();
            }
            self.poll_lab(Some(end - now));
            if self.lab_task.is_none() {
                return true;
            }
        }
    }

    /// `Some(r)` when still running.
    fn finish(&mut self, r: Running, wait: Option<Duration>) -> Option<Running> {
        fn get<T: Send + 'static>(
            t: &Task<Result<T, String>>,
            wait: Option<Duration>,
        ) -> Option<Result<T, String>> {
            match wait {
                Some(d) => t.wait(d),
                None => t.poll(),
            }
            .map(|r| r.and_then(|x| x))
        }
        let cancelled = |e: &str| e.contains(CANCELLED);
        match r {
            Running::Import(t) => {
                let out = match get(&t, wait) {
                    Some(out) => out,
                    None => return Some(Running::Import(t)),
                };
                match out {
                    Ok((imported, fit)) => {
                        self.app.message = Some(format!(
                            "imported {}: s stores it",
                            imported.measurement.name
                        ));
                        self.app.meas.imported = Some(imported);
                        self.app.meas.fits.insert("import".into(), fit);
                        self.app.meas.shift.retain(|(k, _), _| k != "import");
                        self.app.meas_selected = 0;
                    }
                    Err(e) if cancelled(&e) => self.app.message = Some("import cancelled".into()),
                    Err(e) => {
                        self.app.message =
                            Some("the import failed: see the Import failed panel".into());
                        self.app.meas.import_error = Some(e);
                    }
                }
            }
            Running::Fit { key, task } => {
                let fit = match match wait {
                    Some(d) => task.wait(d),
                    None => task.poll(),
                } {
                    Some(Ok(f)) => f,
                    Some(Err(e)) => FitView {
                        bands: tintlab_model::BANDS
                            .iter()
                            .map(|b| (*b, Err(e.clone())))
                            .collect(),
                        seconds: 0.0,
                    },
                    None => return Some(Running::Fit { key, task }),
                };
                if fit
                    .bands
                    .values()
                    .all(|b| matches!(b, Err(e) if cancelled(e)))
                {
                    self.app.message = Some("fit cancelled; f fits again".into());
                }
                // Kept even when cancelled, so the screen does not start it again by itself.
                self.app.meas.fits.insert(key, fit);
            }
            Running::Quality(t) => match get(&t, wait) {
                None => return Some(Running::Quality(t)),
                Some(Ok(q)) => self.app.pig.quality = Some(q),
                Some(Err(e)) if cancelled(&e) => {
                    self.app.pig.error = Some("quality check cancelled; f refits".into())
                }
                Some(Err(e)) => self.app.pig.error = Some(e),
            },
            Running::Refit(t) => match get(&t, wait) {
                None => return Some(Running::Refit(t)),
                Some(Ok(r)) => {
                    self.app.message = Some(format!(
                        "refit done in {:.1} s: s stores it and makes it the set in use, Esc discards it",
                        r.quality.seconds
                    ));
                    self.app.pig.error = None;
                    self.app.pig.refit = Some(r);
                }
                Some(Err(e)) if cancelled(&e) => self.app.message = Some("refit cancelled".into()),
                Some(Err(e)) => {
                    self.app.message = Some("the refit failed: see the Refit panel".into());
                    self.app.pig.error = Some(e);
                }
            },
        }
        None
    }

    fn auto_start(&mut self) {
        if self.lab_task.is_some() || self.app.help {
            return;
        }
        match self.app.screen {
            Screen::Pigments => {
                let Some(set) = self.app.lab.pigment_set_in_use().cloned() else {
                    return;
                };
                if self.app.pig.quality_of(&set.name).is_some() || self.app.pig.error.is_some() {
                    return;
                }
                let db = match pig::load_database(&self.store) {
                    Ok(db) => db,
                    Err(e) => {
                        self.app.pig.error = Some(crate::errors::chain_text(&e));
                        return;
                    }
                };
                let data_dir = self.data_dir.clone();
                let task = Task::spawn(format!("fit quality of {}", set.name), move |p| {
                    let model = tintlab_fit::forward::default_model(&data_dir)
                        .map_err(|e| e.to_string())?;
                    let w = super::task::Watched {
                        inner: model.as_ref(),
                        progress: p,
                    };
                    pig::quality(&w, &set, &db, p)
                });
                self.start(Running::Quality(task));
            }
            Screen::Measurements => {
                if self.app.meas.prompt.is_some() {
                    return;
                }
                if let Some(key) = selected_key(&self.app) {
                    if !self.app.meas.fits.contains_key(&key) {
                        if let Err(e) = self.run_lab_effect(LabEffect::Fit(key)) {
                            self.app.message = Some(crate::errors::chain_text(&e));
                        }
                    }
                }
            }
            _ => {}
        }
    }
}

/// The fibre a measurement's profile was seen through (0 = pencil beam), the device's 1 mm when
/// it does not say: the forward model must use the same source.
fn measured_fibre_mm(m: &tintlab_measure::Measurement) -> f64 {
    m.provenance
        .fibre_diameter_mm
        .unwrap_or(tintlab_fit::source::DEFAULT_FIBRE_DIAMETER_MM)
}
