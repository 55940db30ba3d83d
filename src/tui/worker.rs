//! Work off the UI thread: the balance reader (a thread that owns the serial balance, reads it
//! continuously and takes tare / pour commands) and long jobs (recipe computation) whose
//! results come back over channels. The UI polls both each frame and never blocks on them.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, Sender, TryRecvError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};
use tintlab_balance::{
    Balance, BalanceConfig, ProtocolKind, SerialBalance, SimConfig, SimHandle, SimulatedBalance,
};

use super::action::{Action, LiveReading};

pub enum BalanceCommand {
    Tare,
    Pour(f64, Duration),
    Stop,
}

/// The balance thread and its channels.
pub struct BalanceLink {
    pub name: String,
    pub simulated: bool,
    pub commands: Sender<BalanceCommand>,
    pub events: Receiver<Action>,
    thread: Option<JoinHandle<()>>,
    _sim: Option<SimulatedBalance>,
    /// A real port's lock, held while the link owns it.
    _lock: Option<crate::bench::port::PortLock>,
}

impl BalanceLink {
    /// A simulated MT-SICS balance on a pseudo-terminal, read through the real serial driver.
    pub fn simulated() -> Result<BalanceLink> {
        let mut cfg = SimConfig::new(ProtocolKind::MtSics);
        cfg.capacity_g = 620.0;
        cfg.model = "XS603S simulated 620 g".into();
        cfg.settle = Duration::from_millis(800);
        cfg.power_up_line = false;
        let sim = SimulatedBalance::start(cfg)
            .context("cannot start the simulated balance (pseudo-terminal)")?;
        let path = sim.path().display().to_string();
        let handle = sim.handle();
        let balance = SerialBalance::open(&path, BalanceConfig::new(ProtocolKind::MtSics))
            .with_context(|| format!("cannot open the simulated balance on {path}"))?;
        let name = format!("simulated MT-SICS balance on {path}");
        let mut link = Self::spawn(name, balance, Some(handle))?;
        link._sim = Some(sim);
        link.simulated = true;
        Ok(link)
    }

    /// A real balance on a serial port, opened by the bench runner's driver
    /// ([`crate::bench::port::connect`]: exists, not busy, protocol given or detected, answers).
    pub fn port(spec: &crate::bench::port::PortSpec) -> Result<BalanceLink> {
        let (balance, lock) = crate::bench::port::connect(spec)?;
        let brand = match balance.protocol() {
            ProtocolKind::MtSics => "MT-SICS",
            ProtocolKind::Sbi => "Sartorius SBI",
            ProtocolKind::Ohaus => "Ohaus",
            ProtocolKind::And => "A&D",
        };
        let name = format!("{brand} balance on {}", spec.path);
        let mut link = Self::spawn(name, balance, None)?;
        link._lock = Some(lock);
        Ok(link)
    }

    fn spawn(
        name: String,
        mut balance: SerialBalance,
        sim: Option<SimHandle>,
    ) -> Result<BalanceLink> {
        let (ctx, crx) = channel::<BalanceCommand>();
        let (etx, erx) = channel::<Action>();
        let thread = std::thread::Builder::new()
            .name("balance".into())
            .spawn(move || loop {
                match crx.try_recv() {
                    Ok(BalanceCommand::Stop) | Err(TryRecvError::Disconnected) => return,
                    Ok(BalanceCommand::Tare) => {
                        if let Err(e) = balance.tare() {
                            let _ = etx.send(Action::BalanceFault(format!("tare failed: {e}")));
                        }
                    }
                    Ok(BalanceCommand::Pour(g, d)) => {
                        if let Some(h) = &sim {
                            h.pour(g, d);
                        }
                    }
                    Err(TryRecvError::Empty) => {}
                }
                let event = match balance.read_now() {
                    Ok(r) => Action::Reading(LiveReading {
                        grams: r.grams,
                        stable: r.stable,
                        raw: r.raw,
                    }),
                    // A garbled line is skipped (the next poll reads again), as the headless runner does.
                    Err(e) if e.is_transient() => {
                        std::thread::sleep(Duration::from_millis(120));
                        continue;
                    }
                    Err(e) => Action::BalanceFault(e.to_string()),
                };
                if etx.send(event).is_err() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(120));
            })?;
        Ok(BalanceLink {
            name,
            simulated: false,
            commands: ctx,
            events: erx,
            thread: Some(thread),
            _sim: None,
            _lock: None,
        })
    }
}

impl Drop for BalanceLink {
    fn drop(&mut self) {
        let _ = self.commands.send(BalanceCommand::Stop);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A long job: runs on its own thread; cancelling abandons it (the UI stops waiting and drops
/// the result; the computation itself has no cancellation point and finishes in the background).
pub struct Job<T> {
    pub name: String,
    pub started: Instant,
    rx: Receiver<T>,
    cancelled: Arc<AtomicBool>,
}

impl<T: Send + 'static> Job<T> {
    pub fn spawn(name: impl Into<String>, f: impl FnOnce() -> T + Send + 'static) -> Job<T> {
        let (tx, rx) = channel();
        let cancelled = Arc::new(AtomicBool::new(false));
        let c = cancelled.clone();
        std::thread::spawn(move || {
            let out = f();
            if !c.load(Ordering::Relaxed) {
                let _ = tx.send(out);
            }
        });
        Job {
            name: name.into(),
            started: Instant::now(),
            rx,
            cancelled,
        }
    }

    pub fn cancel(&self) {
        self.cancelled.store(true, Ordering::Relaxed);
    }

    /// The result when the job is finished.
    pub fn poll(&self) -> Option<T> {
        self.rx.try_recv().ok()
    }

    /// Wait for the result (tests and headless runs).
    pub fn wait(&self, timeout: Duration) -> Option<T> {
        self.rx.recv_timeout(timeout).ok()
    }
}
