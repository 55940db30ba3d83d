//! Lab tasks off the UI thread with live progress and real cancellation: a measurement import
//! and its single-sample fit, a pigment set's fit quality over the database, a refit of the
//! pigment set. The work reports progress through [`Progress`]; the forward model it uses is
//! wrapped in [`Watched`], which counts model evaluations (the unit of work of every fit) and,
//! once cancelled, fails the next evaluation so the running fit stops within one evaluation.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{channel, Receiver};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tintlab_fit::forward::{BandPrediction, ForwardModel, ProfileModel, SlabBand};
use tintlab_fit::FitError;
use tintlab_measure::ReflectanceConvention;

/// The message a cancelled task's model evaluations fail with.
pub const CANCELLED: &str = "cancelled by the user";

/// Shared between a task and the UI.
#[derive(Debug, Default)]
pub struct Progress {
    done: AtomicUsize,
    total: AtomicUsize,
    evaluations: AtomicUsize,
    cancelled: AtomicBool,
    phase: Mutex<String>,
}

impl Progress {
    /// Start a phase of `total` steps (0: no step count, the UI shows evaluations instead).
    pub fn phase(&self, name: impl Into<String>, total: usize) {
        if let Ok(mut p) = self.phase.lock() {
            *p = name.into();
        }
        self.done.store(0, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
    }
    pub fn step(&self) {
        self.done.fetch_add(1, Ordering::Relaxed);
    }
    pub fn cancel(&self) {
        self.cancelled.store(true, Ordering::Relaxed);
    }
    pub fn is_cancelled(&self) -> bool {
        self.cancelled.load(Ordering::Relaxed)
    }
    /// Fails with [`CANCELLED`] once cancelled (for checks between steps).
    pub fn check(&self) -> Result<(), String> {
        if self.is_cancelled() {
            Err(CANCELLED.into())
        } else {
            Ok(())
        }
    }
    pub fn snapshot(&self) -> (String, usize, usize, usize) {
        (
            self.phase.lock().map(|p| p.clone()).unwrap_or_default(),
            self.done.load(Ordering::Relaxed),
            self.total.load(Ordering::Relaxed),
            self.evaluations.load(Ordering::Relaxed),
        )
    }
}

/// What the status line and the screens show of a running task.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskView {
    pub name: String,
    pub phase: String,
    pub done: usize,
    pub total: usize,
    /// Forward-model evaluations so far.
    pub evaluations: usize,
    pub elapsed_s: f64,
}

impl TaskView {
    /// Just the count: "12/31" or "5400 model evaluations".
    pub fn count_text(&self) -> String {
        if self.total > 0 {
            format!("{}/{}", self.done.min(self.total), self.total)
        } else {
            format!("{} model evaluations", self.evaluations)
        }
    }
    /// "phase 12/31" or "phase, 5400 model evaluations".
    pub fn progress_text(&self) -> String {
        if self.total > 0 {
            format!(
                "{} {}/{}",
                self.phase,
                self.done.min(self.total),
                self.total
            )
        } else {
            format!("{}, {} model evaluations", self.phase, self.evaluations)
        }
    }
    /// Fraction done when the phase counts steps.
    pub fn fraction(&self) -> Option<f64> {
        (self.total > 0).then(|| (self.done as f64 / self.total as f64).min(1.0))
    }
}

/// The environment variable of the test-only fault hook ([`injected_fault`]).
pub const FAULT_ENV: &str = "TINTLAB_FAULT_PANIC_TASK";

/// Test-only fault hook, compiled into debug builds only (the test profile), never into a
/// release build: a task whose name starts with the non-empty value of [`FAULT_ENV`] panics on
/// its worker thread before its work starts, so the tests can show that a worker's panic comes
/// back as that task's error and leaves the terminal usable.
#[cfg(debug_assertions)]
fn injected_fault(task_name: &str) {
    if let Ok(prefix) = std::env::var(FAULT_ENV) {
        if !prefix.is_empty() && task_name.starts_with(&prefix) {
            panic!("injected fault in the task '{task_name}' ({FAULT_ENV})");
        }
    }
}

#[cfg(not(debug_assertions))]
fn injected_fault(_task_name: &str) {}

/// The environment variable of the test-only fault hook on the UI thread
/// ([`injected_ui_fault`]).
pub const UI_FAULT_ENV: &str = "TINTLAB_FAULT_PANIC_KEY";

/// Test-only fault hook, debug builds only like [`injected_fault`]: pressing the key whose
/// character is the value of [`UI_FAULT_ENV`] panics on the UI thread, so the tests can show that
/// the terminal (raw mode, the alternate screen, mouse capture) is restored by the panic hook.
#[cfg(debug_assertions)]
pub fn injected_ui_fault(key: char) {
    if let Ok(v) = std::env::var(UI_FAULT_ENV) {
        if v.chars().count() == 1 && v.starts_with(key) {
            panic!("injected fault on the UI thread (key '{key}', {UI_FAULT_ENV})");
        }
    }
}

#[cfg(not(debug_assertions))]
pub fn injected_ui_fault(_key: char) {}

/// A task on its own thread.
pub struct Task<T> {
    pub name: String,
    pub started: Instant,
    pub progress: Arc<Progress>,
    rx: Receiver<Result<T, String>>,
}

impl<T: Send + 'static> Task<T> {
    pub fn spawn(
        name: impl Into<String>,
        f: impl FnOnce(&Progress) -> T + Send + 'static,
    ) -> Task<T> {
        let (tx, rx) = channel();
        let progress = Arc::new(Progress::default());
        let p = progress.clone();
        let name = name.into();
        let task_name = name.clone();
        std::thread::Builder::new()
            .name("tintlab-task".into())
            .spawn(move || {
                // A bug in the work must not take the app down: it comes back as an error.
                let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    injected_fault(&task_name);
                    f(&p)
                }))
                .map_err(|e| {
                    let what = e
                        .downcast_ref::<String>()
                        .cloned()
                        .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                        .unwrap_or_default();
                    format!("the task failed unexpectedly (a bug; see the log): {what}")
                });
                let _ = tx.send(out);
            })
            .expect("cannot start a worker thread");
        Task {
            name,
            started: Instant::now(),
            progress,
            rx,
        }
    }

    /// The result when finished (`Err`: the work panicked).
    pub fn poll(&self) -> Option<Result<T, String>> {
        match self.rx.try_recv() {
            Ok(r) => Some(r),
            Err(std::sync::mpsc::TryRecvError::Empty) => None,
            Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                Some(Err("the task stopped without a result".into()))
            }
        }
    }

    pub fn wait(&self, timeout: Duration) -> Option<Result<T, String>> {
        match self.rx.recv_timeout(timeout) {
            Ok(r) => Some(r),
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => None,
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                Some(Err("the task stopped without a result".into()))
            }
        }
    }

    pub fn view(&self) -> TaskView {
        let (phase, done, total, evaluations) = self.progress.snapshot();
        TaskView {
            name: self.name.clone(),
            phase,
            done,
            total,
            evaluations,
            elapsed_s: self.started.elapsed().as_secs_f64(),
        }
    }
}

/// A forward model that counts its evaluations into a [`Progress`] and fails them once the
/// task is cancelled.
pub struct Watched<'a> {
    pub inner: &'a dyn ForwardModel,
    pub progress: &'a Progress,
}

impl Watched<'_> {
    fn tick(&self) -> tintlab_fit::Result<()> {
        if self.progress.is_cancelled() {
            return Err(FitError::Invalid(CANCELLED.into()));
        }
        self.progress.evaluations.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }
}

impl ForwardModel for Watched<'_> {
    fn name(&self) -> String {
        self.inner.name()
    }
    fn profile_model(&self) -> ProfileModel {
        self.inner.profile_model()
    }
    fn reflectance(
        &self,
        slab: &SlabBand,
        convention: ReflectanceConvention,
    ) -> tintlab_fit::Result<f64> {
        self.tick()?;
        self.inner.reflectance(slab, convention)
    }
    fn predict(
        &self,
        slab: &SlabBand,
        convention: ReflectanceConvention,
        r_mm: &[f64],
    ) -> tintlab_fit::Result<BandPrediction> {
        self.tick()?;
        self.inner.predict(slab, convention, r_mm)
    }
    fn invert_albedo(
        &self,
        rho: f64,
        tau: Option<f64>,
        eta: f64,
        convention: ReflectanceConvention,
    ) -> tintlab_fit::Result<f64> {
        self.tick()?;
        self.inner.invert_albedo(rho, tau, eta, convention)
    }
}
