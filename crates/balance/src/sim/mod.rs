//! A simulated balance on a pseudo-terminal: it speaks one of the four protocols on the master
//! side of a `TTYPort::pair()`, and the application opens the slave by its path exactly as it
//! would a real port. A stable symlink names the slave (like `/dev/serial/by-id`), so a simulated
//! disconnect, which closes the pair and opens a new one after a pause, is reopened by the same
//! name. [`SimHandle`] adds mass and injects faults from tests, the bench workflow or a script.

mod pan;
mod respond;
pub mod script;

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serialport::{SerialPort, TTYPort};

use crate::protocol::ProtocolKind;
pub use pan::Display;
use respond::{Action, CommandSplitter, Shown, SimCommand, Style};
pub use script::{parse_script, parse_script_file, ScriptError, ScriptFileError, ScriptStep};

/// How the simulated balance is built.
#[derive(Debug, Clone)]
pub struct SimConfig {
    pub protocol: ProtocolKind,
    /// Largest gross load before it reports an overload, grams.
    pub capacity_g: f64,
    /// Readability (one digit), grams.
    pub resolution_g: f64,
    /// Time for a step change to settle to the last digit.
    pub settle: Duration,
    /// Noise at the last digit, in digits (peak to peak).
    pub noise_digits: f64,
    pub drift_g_per_s: f64,
    pub seed: u64,
    /// The stable name to create for the slave (default: a fresh name in the temp directory).
    pub link: Option<PathBuf>,
    /// Interval between lines of a continuous-print stream.
    pub stream_interval: Duration,
    /// How long a "read when stable", tare or zero waits for stability before MT-SICS answers `I`.
    pub stable_wait: Duration,
    pub model: String,
    pub serial: String,
    /// SBI: send 22-character lines (with an `N     ` identification) instead of 16.
    pub sbi_id: bool,
    /// SBI: blank unit while unstable.
    pub sbi_blank_unit: bool,
    /// MT-SICS: send the `I4 A "..."` power-up line when starting and after a reconnect.
    pub power_up_line: bool,
}

impl SimConfig {
    pub fn new(protocol: ProtocolKind) -> Self {
        SimConfig {
            protocol,
            capacity_g: 220.0,
            resolution_g: 0.01,
            settle: Duration::from_millis(1500),
            noise_digits: 1.0,
            drift_g_per_s: 0.0,
            seed: 7,
            link: None,
            stream_interval: Duration::from_millis(100),
            stable_wait: Duration::from_secs(3),
            model: match protocol {
                ProtocolKind::MtSics => "XS204 Excellence 220.0090 g".into(),
                ProtocolKind::Sbi => "ENTRIS224-1S".into(),
                ProtocolKind::Ohaus => "Adventurer AX223".into(),
                ProtocolKind::And => "GX-224A".into(),
            },
            serial: "0123456789".into(),
            sbi_id: false,
            sbi_blank_unit: true,
            power_up_line: true,
        }
    }

    /// Readability digits after the point.
    pub fn decimals(&self) -> u8 {
        (-self.resolution_g.log10()).round().clamp(0.0, 6.0) as u8
    }
}

/// A fault the simulated balance can play.
#[derive(Debug, Clone, PartialEq)]
pub enum Fault {
    /// A draught: unstable readings (several digits of wobble, no stable flag) for this long.
    Unstable(Duration),
    Overload(Duration),
    Underload(Duration),
    /// Switch the display unit (`ct`, `oz`, `mg`, `g` back).
    Unit(String),
    /// Replace the next reply by these bytes (a line end is added).
    Garbage(Vec<u8>),
    /// Send this line unasked now.
    Unsolicited(String),
    /// Answer the next command with the protocol's error reply.
    ErrorReply,
    /// Answer nothing for this long.
    Silent(Duration),
    /// Close the port (the cable is pulled); it comes back under the same name after this long.
    Disconnect(Duration),
    /// Send the power-up identification (MT-SICS `I4 A "..."`).
    PowerUp,
    /// Start or stop a continuous-print stream, as if set on the balance's keypad.
    Stream(bool),
}

#[derive(Debug)]
struct Pending {
    action: Action,
    echo: &'static str,
    deadline: Instant,
}

#[derive(Debug)]
struct State {
    config: SimConfig,
    pan: pan::Pan,
    unit: String,
    overload_until: Option<Instant>,
    underload_until: Option<Instant>,
    silent_until: Option<Instant>,
    garbage_next: Option<Vec<u8>>,
    error_next: bool,
    outbox: Vec<u8>,
    disconnect: Option<Duration>,
    stream: bool,
    pending: Option<Pending>,
    commands: Vec<String>,
    connections: u32,
}

/// Controls a running simulated balance; clone it freely.
#[derive(Debug, Clone)]
pub struct SimHandle {
    state: Arc<Mutex<State>>,
    link: PathBuf,
}

impl SimHandle {
    fn lock(&self) -> MutexGuard<'_, State> {
        // A panic in the simulator thread must not hide the state from the test that drives it.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The path to open (stable across simulated disconnects).
    pub fn path(&self) -> &Path {
        &self.link
    }

    /// Place `grams` on the pan at once (it settles over the settle time).
    pub fn add(&self, grams: f64) {
        self.lock().pan.add(Instant::now(), grams);
    }

    /// Take `grams` off the pan.
    pub fn remove(&self, grams: f64) {
        self.add(-grams);
    }

    /// Set the load on the pan.
    pub fn set_load(&self, grams: f64) {
        self.lock().pan.set_load(Instant::now(), grams);
    }

    /// Pour `grams` evenly over `duration`; the reading settles after the pour ends.
    pub fn pour(&self, grams: f64, duration: Duration) {
        self.lock().pan.pour(Instant::now(), grams, duration);
    }

    /// The true mass on the pan, grams (what a perfect balance would show before tare).
    pub fn load_g(&self) -> f64 {
        self.lock().pan.load_g()
    }

    /// Grams still to come from pours in progress.
    pub fn pouring_g(&self) -> f64 {
        self.lock().pan.pouring_g()
    }

    /// The tare held, grams.
    pub fn tare_g(&self) -> f64 {
        self.lock().pan.tare_g()
    }

    /// What the display would show now (net grams with noise, stability flag).
    pub fn display(&self) -> Display {
        self.lock().pan.display(Instant::now())
    }

    pub fn set_drift(&self, g_per_s: f64) {
        self.lock().pan.drift_g_per_s = g_per_s;
    }

    pub fn set_noise(&self, digits: f64) {
        self.lock().pan.noise_digits = digits.max(0.0);
    }

    /// Press the balance's tare key.
    pub fn press_tare(&self) {
        self.lock().pan.tare(Instant::now());
    }

    /// Press the balance's zero key.
    pub fn press_zero(&self) {
        self.lock().pan.zero(Instant::now());
    }

    pub fn inject(&self, fault: Fault) {
        let now = Instant::now();
        let mut s = self.lock();
        match fault {
            Fault::Unstable(d) => s.pan.unstable_for(now, d),
            Fault::Overload(d) => s.overload_until = Some(now + d),
            Fault::Underload(d) => s.underload_until = Some(now + d),
            Fault::Unit(u) => s.unit = u,
            Fault::Garbage(g) => s.garbage_next = Some(g),
            Fault::Unsolicited(line) => {
                s.outbox.extend_from_slice(line.as_bytes());
                s.outbox.extend_from_slice(b"\r\n");
            }
            Fault::ErrorReply => s.error_next = true,
            Fault::Silent(d) => s.silent_until = Some(now + d),
            Fault::Disconnect(d) => s.disconnect = Some(d),
            Fault::PowerUp => {
                if let Some(l) = respond::power_up_line(s.config.protocol, &s.config.serial.clone())
                {
                    s.outbox.extend_from_slice(l.as_bytes());
                }
            }
            Fault::Stream(on) => s.stream = on,
        }
    }

    /// Every command received so far, as text (SBI without the ESC).
    pub fn commands(&self) -> Vec<String> {
        self.lock().commands.clone()
    }

    /// How many pseudo-terminals the simulator has opened (1 + reconnects).
    pub fn connections(&self) -> u32 {
        self.lock().connections
    }

    /// Whether the simulated cable is pulled right now.
    pub fn is_disconnected(&self) -> bool {
        self.lock().disconnect.is_some()
    }

    /// Play a script (blocking; `wait` steps sleep).
    pub fn run_script(&self, steps: &[ScriptStep]) {
        for step in steps {
            script::apply(self, step);
        }
    }
}

/// A simulated balance running on its own thread until dropped.
#[derive(Debug)]
pub struct SimulatedBalance {
    handle: SimHandle,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    owns_link: bool,
}

static NEXT_LINK: AtomicU64 = AtomicU64::new(0);

impl SimulatedBalance {
    /// Open the pseudo-terminal, create the link and start answering.
    pub fn start(config: SimConfig) -> std::io::Result<Self> {
        let owns_link = config.link.is_none();
        let link = config.link.clone().unwrap_or_else(|| {
            std::env::temp_dir().join(format!(
                "tintlab-balance-{}-{}-{}",
                config.protocol,
                std::process::id(),
                NEXT_LINK.fetch_add(1, Ordering::Relaxed)
            ))
        });
        if !owns_link {
            check_link_path(&link)?;
        }
        let (master, slave) = TTYPort::pair().map_err(std::io::Error::from)?;
        point_link(&link, &slave)?;
        let now = Instant::now();
        let mut pan = pan::Pan::new(config.resolution_g, config.settle, config.seed, now);
        pan.drift_g_per_s = config.drift_g_per_s;
        pan.noise_digits = config.noise_digits;
        let mut outbox = Vec::new();
        if config.power_up_line {
            if let Some(l) = respond::power_up_line(config.protocol, &config.serial) {
                outbox.extend_from_slice(l.as_bytes());
            }
        }
        let state = State {
            config,
            pan,
            unit: "g".into(),
            overload_until: None,
            underload_until: None,
            silent_until: None,
            garbage_next: None,
            error_next: false,
            outbox,
            disconnect: None,
            stream: false,
            pending: None,
            commands: Vec::new(),
            connections: 1,
        };
        let handle = SimHandle {
            state: Arc::new(Mutex::new(state)),
            link: link.clone(),
        };
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let handle = handle.clone();
            let stop = stop.clone();
            std::thread::Builder::new()
                .name("balance-sim".into())
                .spawn(move || run(handle, stop, master, slave))?
        };
        Ok(SimulatedBalance {
            handle,
            stop,
            thread: Some(thread),
            owns_link,
        })
    }

    pub fn handle(&self) -> SimHandle {
        self.handle.clone()
    }

    /// The path to open.
    pub fn path(&self) -> &Path {
        self.handle.path()
    }
}

impl Drop for SimulatedBalance {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        if self.owns_link {
            let _ = std::fs::remove_file(self.handle.path());
        }
    }
}

/// A given link path may be free, or hold a symlink to a pseudo-terminal (an earlier
/// simulator's link, dangling or not); anything else there (a file, a device, a link to
/// something else) is not the simulator's to replace.
pub fn check_link_path(link: &Path) -> std::io::Result<()> {
    let meta = match std::fs::symlink_metadata(link) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(e),
        Ok(m) => m,
    };
    let earlier_link = meta.file_type().is_symlink()
        && std::fs::read_link(link)
            .is_ok_and(|t| t.starts_with("/dev/pts") || t.starts_with("/dev/ttys"));
    if earlier_link {
        return Ok(());
    }
    Err(std::io::Error::new(
        std::io::ErrorKind::AlreadyExists,
        format!(
            "{} already exists and is not a simulator's link to a pseudo-terminal; the simulator replaces only its own links: choose a path that does not exist",
            link.display()
        ),
    ))
}

/// Point `link` at the slave's device name, atomically (rename over the old link). The new
/// link is made under a name of its own beside `link`, so nothing else is removed.
fn point_link(link: &Path, slave: &TTYPort) -> std::io::Result<()> {
    let target = slave
        .name()
        .ok_or_else(|| std::io::Error::other("the pseudo-terminal has no name"))?;
    let mut name = link.file_name().unwrap_or_default().to_os_string();
    name.push(format!(
        ".tintlab-link-{}-{}",
        std::process::id(),
        NEXT_LINK.fetch_add(1, Ordering::Relaxed)
    ));
    let tmp = link.with_file_name(name);
    std::os::unix::fs::symlink(&target, &tmp)?;
    std::fs::rename(&tmp, link).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

fn active(until: &mut Option<Instant>, now: Instant) -> bool {
    match until {
        Some(t) if now < *t => true,
        Some(_) => {
            *until = None;
            false
        }
        None => false,
    }
}

/// The simulator's loop: read commands, answer them, stream, play faults.
fn run(handle: SimHandle, stop: Arc<AtomicBool>, mut master: TTYPort, mut slave: TTYPort) {
    let protocol = handle.lock().config.protocol;
    let mut splitter = CommandSplitter::default();
    let mut cmds: Vec<SimCommand> = Vec::new();
    let mut buf = [0u8; 256];
    let mut last_stream = Instant::now();
    master.set_timeout(Duration::from_millis(2)).ok();
    while !stop.load(Ordering::Relaxed) {
        let pause = handle.lock().disconnect;
        if let Some(d) = pause {
            // Pull the cable: both ends close, the application's reads fail.
            drop(master);
            drop(slave);
            let end = Instant::now() + d;
            while Instant::now() < end && !stop.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(10));
            }
            let (m, s) = match TTYPort::pair() {
                Ok(p) => p,
                Err(e) => {
                    tracing::error!("simulator could not reopen a pseudo-terminal: {e}");
                    return;
                }
            };
            master = m;
            slave = s;
            master.set_timeout(Duration::from_millis(2)).ok();
            if let Err(e) = point_link(handle.path(), &slave) {
                tracing::error!("simulator could not repoint its link: {e}");
            }
            let mut st = handle.lock();
            st.disconnect = None;
            st.connections += 1;
            st.pending = None;
            st.stream = false;
            if st.config.power_up_line {
                if let Some(l) = respond::power_up_line(protocol, &st.config.serial.clone()) {
                    st.outbox.extend_from_slice(l.as_bytes());
                }
            }
            splitter = CommandSplitter::default();
            continue;
        }
        match master.read(&mut buf) {
            Ok(n) if n > 0 => splitter.push(protocol, &buf[..n], &mut cmds),
            _ => {}
        }
        let mut out: Vec<u8> = Vec::new();
        {
            let mut st = handle.lock();
            let now = Instant::now();
            out.append(&mut st.outbox);
            for SimCommand(c) in cmds.drain(..) {
                st.commands.push(c.clone());
                answer(&mut st, &c, now, &mut out);
            }
            pending_step(&mut st, now, &mut out);
            if st.stream && now.duration_since(last_stream) >= st.config.stream_interval {
                last_stream = now;
                let line = reading_line(&mut st, now, "S");
                out.extend_from_slice(line.as_bytes());
            }
        }
        if !out.is_empty() {
            master.set_timeout(Duration::from_millis(20)).ok();
            // Nobody reading fills the buffer: drop what does not fit, as a balance would.
            let _ = master.write_all(&out);
            master.set_timeout(Duration::from_millis(2)).ok();
        }
    }
}

fn shown(st: &mut State, now: Instant) -> (Shown, bool) {
    let d = st.pan.display(now);
    let overload = active(&mut st.overload_until, now) || d.gross_g > st.config.capacity_g;
    let underload = !overload
        && (active(&mut st.underload_until, now) || d.gross_g < -0.05 * st.config.capacity_g);
    let factor = unit_factor(&st.unit);
    let s = Shown {
        value: d.net_g * factor,
        decimals: st.config.decimals(),
        unit: st.unit.clone(),
        stable: d.stable && !overload && !underload,
        overload,
        underload,
    };
    (s, d.stable)
}

/// Grams to the display unit.
pub fn unit_factor(unit: &str) -> f64 {
    match unit {
        "mg" => 1000.0,
        "kg" => 0.001,
        "ct" => 5.0,
        "oz" => 1.0 / 28.349_523_125,
        "ozt" => 1.0 / 31.103_476_8,
        "lb" => 1.0 / 453.592_37,
        "dwt" => 1.0 / 1.555_173_84,
        _ => 1.0,
    }
}

fn style(st: &State) -> Style {
    Style {
        sbi_id: st.config.sbi_id,
        sbi_blank_unit: st.config.sbi_blank_unit,
    }
}

fn reading_line(st: &mut State, now: Instant, echo: &str) -> String {
    let (s, _) = shown(st, now);
    respond::weight_line(st.config.protocol, echo, &s, &style(st))
}

fn answer(st: &mut State, cmd: &str, now: Instant, out: &mut Vec<u8>) {
    let protocol = st.config.protocol;
    let act = respond::action(protocol, cmd);
    // Any command ends an MT-SICS SIR stream; A&D and Ohaus need their stop command.
    if protocol == ProtocolKind::MtSics || act == Action::StopStream {
        st.stream = false;
    }
    st.pending = None;
    if active(&mut st.silent_until, now) {
        return;
    }
    let silent_cmd = matches!(
        act,
        Action::Tare | Action::TareNow | Action::Zero | Action::ZeroNow | Action::StopStream
    ) && protocol != ProtocolKind::MtSics;
    if !silent_cmd || act == Action::Unknown {
        if let Some(g) = st.garbage_next.take() {
            out.extend_from_slice(&g);
            out.extend_from_slice(b"\r\n");
            return;
        }
        if std::mem::take(&mut st.error_next) {
            out.extend_from_slice(respond::fault_error_line(protocol).as_bytes());
            return;
        }
    }
    let (model, serial) = (st.config.model.clone(), st.config.serial.clone());
    let line = match act {
        Action::ReadNow => reading_line(st, now, "S"),
        Action::ReadStable => return defer(st, act, "S", now, out),
        Action::Tare if protocol == ProtocolKind::MtSics => return defer(st, act, "T", now, out),
        Action::Zero if protocol == ProtocolKind::MtSics => return defer(st, act, "Z", now, out),
        Action::Tare | Action::TareNow | Action::Zero | Action::ZeroNow => {
            return execute(st, act, now, out)
        }
        Action::Model => respond::identity_line(protocol, false, &model, &serial),
        Action::Serial => respond::identity_line(protocol, true, &model, &serial),
        Action::Reset => {
            st.stream = false;
            respond::identity_line(protocol, true, &model, &serial)
        }
        Action::StartStream => {
            st.stream = true;
            return;
        }
        Action::StopStream => return,
        Action::Unknown => match respond::error_line(protocol) {
            Some(l) => l,
            None => return,
        },
    };
    out.extend_from_slice(line.as_bytes());
}

fn defer(st: &mut State, action: Action, echo: &'static str, now: Instant, out: &mut Vec<u8>) {
    st.pending = Some(Pending {
        action,
        echo,
        deadline: now + st.config.stable_wait,
    });
    pending_step(st, now, out);
}

/// Carry out a deferred command once the balance is stable, or give up at its deadline.
fn pending_step(st: &mut State, now: Instant, out: &mut Vec<u8>) {
    let Some(p) = st.pending.take() else { return };
    let (s, stable) = shown(st, now);
    if s.overload || s.underload {
        let line = respond::weight_line(st.config.protocol, p.echo, &s, &style(st));
        out.extend_from_slice(line.as_bytes());
        return;
    }
    if stable {
        match p.action {
            Action::ReadStable => out.extend_from_slice(
                respond::weight_line(st.config.protocol, p.echo, &s, &style(st)).as_bytes(),
            ),
            a => execute(st, a, now, out),
        }
    } else if now >= p.deadline {
        if st.config.protocol == ProtocolKind::MtSics {
            out.extend_from_slice(crate::protocol::mt_sics::format_status(p.echo, 'I').as_bytes());
        }
    } else {
        st.pending = Some(p);
    }
}

fn execute(st: &mut State, action: Action, now: Instant, out: &mut Vec<u8>) {
    let mt = st.config.protocol == ProtocolKind::MtSics;
    match action {
        Action::Tare | Action::TareNow => {
            let tare = st.pan.tare(now);
            if mt {
                let echo = if action == Action::Tare { "T" } else { "TI" };
                let unit = st.unit.clone();
                let l = crate::protocol::mt_sics::format_weight(
                    echo,
                    tare * unit_factor(&unit),
                    st.config.decimals(),
                    &unit,
                    true,
                );
                out.extend_from_slice(l.as_bytes());
            }
        }
        Action::Zero | Action::ZeroNow => {
            st.pan.zero(now);
            if mt {
                let echo = if action == Action::Zero { "Z" } else { "ZI" };
                out.extend_from_slice(
                    crate::protocol::mt_sics::format_status(echo, 'A').as_bytes(),
                );
            }
        }
        _ => {}
    }
}
