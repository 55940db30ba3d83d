//! Opening a real balance for the bench (the headless runner and the TUI bench screen): the port
//! must exist, must not be in use by another tintlab, must speak the given protocol (or one that
//! auto-detection finds), and must send something parsable within a few seconds. Each failure
//! is its own clear error saying what to check.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use tintlab_balance::{
    detect, Balance, BalanceConfig, BalanceError, ProtocolKind, SerialBalance, SettingsOverride,
};

/// Which port, which protocol, how long to wait for a first reading.
#[derive(Debug, Clone)]
pub struct PortSpec {
    pub path: String,
    /// `None`: detect it (each protocol's harmless command at its usual settings).
    pub protocol: Option<ProtocolKind>,
    /// How long the balance has to send a parsable reading before it is "not a balance".
    pub wait: Duration,
}

/// The advisory lock that keeps a second tintlab off a port in use; released when dropped.
#[derive(Debug)]
pub struct PortLock {
    _file: File,
    pub path: PathBuf,
}

/// Where the lock of a port lives: one file per device (symlinks resolved, so two names of one
/// port share it) in the temp directory, shared by every tintlab on the machine.
fn lock_path(port: &str) -> PathBuf {
    let real = std::fs::canonicalize(port).unwrap_or_else(|_| PathBuf::from(port));
    let name: String = real
        .to_string_lossy()
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    std::env::temp_dir().join(format!("tintlab-port{name}.lock"))
}

/// Take the port's lock. Serial drivers' own exclusivity (TIOCEXCL) does not stop root, so
/// tintlab keeps its own: a busy port is an error naming the process that holds it.
pub fn lock(port: &str) -> Result<PortLock> {
    let path = lock_path(port);
    let mut file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .or_else(|_| File::open(&path))
        .map_err(|e| anyhow::anyhow!("cannot create the port lock {}: {e}", path.display()))?;
    match file.try_lock() {
        Ok(()) => {
            // Name the holder for whoever finds the port busy.
            let _ = file.set_len(0);
            let _ = file.rewind();
            let _ = write!(file, "{}", std::process::id());
            let _ = file.flush();
            Ok(PortLock { _file: file, path })
        }
        Err(std::fs::TryLockError::WouldBlock) => {
            let mut holder = String::new();
            let _ = File::open(&path).and_then(|mut f| f.read_to_string(&mut holder));
            let who = match holder.trim() {
                "" => "another tintlab".to_string(),
                pid => format!("another tintlab (process {pid})"),
            };
            bail!("the balance port {port} is busy: {who} has it open. Close that bench (q) first, or give another --port")
        }
        Err(std::fs::TryLockError::Error(e)) => {
            bail!(
                "cannot lock the balance port {port} ({}): {e}",
                path.display()
            )
        }
    }
}

/// The processes that have `port` open, as "name (process N)", from /proc (Linux; empty
/// elsewhere or when their descriptors cannot be read).
pub fn holders(port: &str) -> Vec<String> {
    let Ok(real) = std::fs::canonicalize(port) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let Ok(procs) = std::fs::read_dir("/proc") else {
        return out;
    };
    for p in procs.flatten() {
        let Some(pid) = p.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else {
            continue;
        };
        if pid == std::process::id() {
            continue;
        }
        let Ok(fds) = std::fs::read_dir(p.path().join("fd")) else {
            continue;
        };
        if fds
            .flatten()
            .any(|fd| std::fs::read_link(fd.path()).is_ok_and(|t| t == real))
        {
            let name = std::fs::read_to_string(p.path().join("comm")).unwrap_or_default();
            out.push(format!("{} (process {pid})", name.trim()));
        }
    }
    out
}

/// The error of a failed open, in bench terms.
fn open_error(port: &str, e: BalanceError) -> anyhow::Error {
    let text = e.to_string();
    if text.contains("busy") || text.contains("EBUSY") {
        let who = holders(port);
        let who = if who.is_empty() {
            "another program has it open (a terminal, another tintlab)".to_string()
        } else {
            format!("{} has it open", who.join(", "))
        };
        anyhow::anyhow!("the balance port {port} is busy: {who}; close it first. ({text})")
    } else if matches!(e, BalanceError::NoAnswer { .. }) {
        anyhow::anyhow!("{port} does not answer as a balance: {text}")
    } else {
        anyhow::anyhow!("cannot open the balance on {port}: {text}")
    }
}

/// An error that only a balance sends: it answered, though not with a weight in grams now.
fn answered(e: &BalanceError) -> bool {
    matches!(
        e,
        BalanceError::Overload { .. }
            | BalanceError::Underload { .. }
            | BalanceError::NotGrams { .. }
            | BalanceError::UnitUnknown { .. }
            | BalanceError::ErrorReply { .. }
            | BalanceError::Refused { .. }
            | BalanceError::NotStable { .. }
    )
}

/// Open the balance on the port: exists, not busy, protocol given or detected, a parsable
/// answer within `spec.wait`.
pub fn connect(spec: &PortSpec) -> Result<(SerialBalance, PortLock)> {
    let port = spec.path.as_str();
    if !Path::new(port).exists() {
        bail!("no serial port at {port}: check the name and that the balance's cable is plugged in (`tintlab balance list` shows the ports)");
    }
    let lock = lock(port)?;
    let (protocol, settings) = match spec.protocol {
        Some(p) => (p, p.default_settings()),
        None => {
            let d = detect(
                port,
                &ProtocolKind::ALL,
                &SettingsOverride::default(),
                spec.wait
                    .clamp(Duration::from_millis(200), Duration::from_secs(1)),
            )
            .map_err(|e| open_error(port, e))?;
            tracing::info!(protocol = %d.protocol, settings = %d.settings, "bench balance detected");
            (d.protocol, d.settings)
        }
    };
    let mut config = BalanceConfig::new(protocol);
    config.settings = settings;
    config.timeouts.reply = spec
        .wait
        .clamp(Duration::from_millis(100), Duration::from_secs(1));
    let mut balance = SerialBalance::open(port, config).map_err(|e| open_error(port, e))?;
    let t0 = Instant::now();
    loop {
        match balance.read_now() {
            Ok(_) => break,
            Err(e) if answered(&e) => break,
            Err(e) if t0.elapsed() >= spec.wait => bail!(
                "{port} is not a balance, or not in host (computer) mode: nothing parsable as {protocol} at {settings} came back within {:.1} s (last: {e}). Check the balance is on and set to {settings}, or give its --protocol",
                spec.wait.as_secs_f64()
            ),
            Err(_) => std::thread::sleep(Duration::from_millis(100)),
        }
    }
    Ok((balance, lock))
}
