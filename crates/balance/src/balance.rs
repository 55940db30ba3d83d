//! The [`Balance`] interface and its serial implementation: send a command, match the reply
//! (skipping unsolicited lines), turn the frame into a [`Reading`] or a specific error, judge
//! stability, and reopen the port after a disconnect without losing the caller's state.

use std::collections::VecDeque;
use std::io::{ErrorKind, Read, Write};
use std::time::{Duration, Instant};

use serialport::SerialPort;

use crate::error::BalanceError;
use crate::line::{Line, LineReader};
use crate::port;
use crate::protocol::{Command, Frame, IdentityField, ProtocolKind};
use crate::reading::{raw_text, Identity, Reading};
use crate::settings::{SerialSettings, Timeouts};
use crate::stability::{StabilityConfig, StabilityJudge};

/// What a balance can do for tintlab.
pub trait Balance {
    fn protocol(&self) -> ProtocolKind;
    /// The current value, stable or not.
    fn read_now(&mut self) -> Result<Reading, BalanceError>;
    /// Poll until a reading satisfies the configured [`StableRule`], at most `timeout`.
    fn read_stable(&mut self, timeout: Duration) -> Result<Reading, BalanceError>;
    fn tare(&mut self) -> Result<(), BalanceError>;
    fn zero(&mut self) -> Result<(), BalanceError>;
    fn identify(&mut self) -> Result<Identity, BalanceError>;
}

/// Which verdict `read_stable` waits for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StableRule {
    /// Both the balance's flag and tintlab's window.
    #[default]
    Both,
    /// The balance's flag alone.
    Balance,
    /// tintlab's window alone (for balances that rarely flag "stable").
    Tintlab,
    /// Either one.
    Either,
}

impl StableRule {
    pub fn accepts(self, r: &Reading) -> bool {
        match self {
            StableRule::Both => r.stable && r.balance_stable,
            StableRule::Balance => r.balance_stable,
            StableRule::Tintlab => r.stable,
            StableRule::Either => r.stable || r.balance_stable,
        }
    }
}

/// Everything needed to talk to one balance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BalanceConfig {
    pub protocol: ProtocolKind,
    pub settings: SerialSettings,
    pub timeouts: Timeouts,
    pub stability: StabilityConfig,
    pub stable_rule: StableRule,
    /// How long MT-SICS may take to settle before answering `T` or `Z` (it waits for stability).
    pub settle_timeout: Duration,
}

impl BalanceConfig {
    /// The brand's default settings and tintlab's default timeouts and stability window.
    pub fn new(protocol: ProtocolKind) -> Self {
        BalanceConfig {
            protocol,
            settings: protocol.default_settings(),
            timeouts: Timeouts::default(),
            stability: StabilityConfig::default(),
            stable_rule: StableRule::default(),
            settle_timeout: Duration::from_secs(5),
        }
    }
}

/// Unsolicited lines skipped while waiting for one reply before giving up on the reply.
const MAX_SKIPPED: usize = 200;

/// A balance on a serial port.
pub struct SerialBalance {
    path: String,
    reopen_candidates: Vec<String>,
    config: BalanceConfig,
    port: Option<Box<dyn SerialPort>>,
    lines: LineReader,
    pending: VecDeque<Line>,
    judge: StabilityJudge,
    /// A gram reading was seen since the last unit change: blank-unit (unstable) SBI values are
    /// grams too.
    seen_grams: bool,
    reconnects: u32,
    skipped: u64,
}

impl std::fmt::Debug for SerialBalance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SerialBalance")
            .field("path", &self.path)
            .field("config", &self.config)
            .finish()
    }
}

impl SerialBalance {
    /// Open `path` and prepare the line: flush, cancel a continuous stream, drop a partial line.
    pub fn open(path: &str, config: BalanceConfig) -> Result<Self, BalanceError> {
        let mut b = SerialBalance {
            path: path.to_string(),
            reopen_candidates: port::reopen_candidates(path),
            config,
            port: None,
            lines: LineReader::new(false),
            pending: VecDeque::new(),
            judge: StabilityJudge::new(config.stability),
            seen_grams: false,
            reconnects: 0,
            skipped: 0,
        };
        let p = port::open(path, &config.settings).map_err(|reason| BalanceError::Open {
            port: path.into(),
            settings: config.settings,
            reason,
        })?;
        b.attach(p)?;
        Ok(b)
    }

    pub fn path(&self) -> &str {
        &self.path
    }
    pub fn config(&self) -> &BalanceConfig {
        &self.config
    }
    pub fn is_connected(&self) -> bool {
        self.port.is_some()
    }
    /// How many times the port was reopened after a disconnect.
    pub fn reconnects(&self) -> u32 {
        self.reconnects
    }
    /// Unsolicited lines skipped so far (power-up lines, stream lines, stale replies).
    pub fn skipped_lines(&self) -> u64 {
        self.skipped
    }

    /// Try to reopen the port now (the next request also does this by itself).
    pub fn reconnect(&mut self) -> Result<(), BalanceError> {
        self.port = None;
        self.ensure_connected()
    }

    fn attach(&mut self, p: Box<dyn SerialPort>) -> Result<(), BalanceError> {
        let _ = p.clear(serialport::ClearBuffer::All);
        self.port = Some(p);
        self.lines.reset(false);
        self.pending.clear();
        self.judge.reset();
        if let Some(cancel) = self.config.protocol.command_bytes(Command::CancelStream) {
            self.write(cancel)?;
        }
        self.settle_input(Duration::from_millis(30), Duration::from_millis(300))
    }

    /// Read and discard until the line has been quiet for `quiet` (at most `max`). A quiet line
    /// means the next byte starts a line; otherwise the partial line is dropped.
    fn settle_input(&mut self, quiet: Duration, max: Duration) -> Result<(), BalanceError> {
        let end = Instant::now() + max;
        let mut last = Instant::now();
        let mut got = Vec::new();
        let mut buf = [0u8; 256];
        loop {
            let now = Instant::now();
            if now.duration_since(last) >= quiet {
                self.lines.reset(true);
                return Ok(());
            }
            if now >= end {
                self.lines.reset(false);
                return Ok(());
            }
            let n = self.read_some(&mut buf, quiet.min(end - now))?;
            if n > 0 {
                last = Instant::now();
                self.lines.push(&buf[..n], &mut got);
                self.skipped += got.len() as u64;
                got.clear();
            }
        }
    }

    fn ensure_connected(&mut self) -> Result<(), BalanceError> {
        if self.port.is_some() {
            return Ok(());
        }
        let end = Instant::now() + self.config.timeouts.reopen;
        let mut last_err = String::from("not tried");
        loop {
            for cand in self.reopen_candidates.clone() {
                match port::open(&cand, &self.config.settings) {
                    Ok(p) => {
                        tracing::info!(port = %cand, "balance port reopened");
                        self.reconnects += 1;
                        return self.attach(p);
                    }
                    Err(e) => last_err = format!("{cand}: {e}"),
                }
            }
            if Instant::now() >= end {
                return Err(BalanceError::Disconnected {
                    port: self.path.clone(),
                    reason: format!("reopen failed: {last_err}"),
                });
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn disconnected(&mut self, reason: String) -> BalanceError {
        tracing::warn!(port = %self.path, %reason, "balance disconnected");
        self.port = None;
        self.judge.reset();
        self.lines.reset(false);
        self.pending.clear();
        BalanceError::Disconnected {
            port: self.path.clone(),
            reason,
        }
    }

    fn write(&mut self, bytes: &[u8]) -> Result<(), BalanceError> {
        let p = self.port.as_mut().expect("connected");
        p.set_timeout(Duration::from_millis(500)).ok();
        let r = p.write_all(bytes).and_then(|_| p.flush());
        r.map_err(|e| self.disconnected(format!("write failed: {e}")))
    }

    /// Read what arrives within `wait`; 0 bytes on a timeout.
    fn read_some(&mut self, buf: &mut [u8], wait: Duration) -> Result<usize, BalanceError> {
        let p = self.port.as_mut().expect("connected");
        p.set_timeout(wait.max(Duration::from_millis(1))).ok();
        match p.read(buf) {
            Ok(0) => Err(self.disconnected("the port closed (hang-up)".into())),
            Ok(n) => Ok(n),
            Err(e) if e.kind() == ErrorKind::TimedOut || e.kind() == ErrorKind::Interrupted => {
                Ok(0)
            }
            Err(e) => Err(self.disconnected(e.to_string())),
        }
    }

    /// Drop input that arrived since the last reply (stale replies, stream lines), so the next
    /// line read answers the next command.
    fn discard_stale(&mut self) -> Result<(), BalanceError> {
        self.skipped += self.pending.len() as u64;
        self.pending.clear();
        let mut buf = [0u8; 512];
        let mut got = Vec::new();
        loop {
            let avail = self
                .port
                .as_ref()
                .expect("connected")
                .bytes_to_read()
                .unwrap_or(0);
            if avail == 0 {
                break;
            }
            let n = self.read_some(&mut buf, Duration::from_millis(1))?;
            self.lines.push(&buf[..n], &mut got);
            if n == 0 {
                break;
            }
        }
        self.skipped += got.len() as u64;
        if self.lines.has_partial() {
            // The rest of that line is still on its way: drop it when it comes.
            self.lines.reset(false);
        }
        Ok(())
    }

    fn next_line(&mut self, deadline: Instant) -> Result<Option<Line>, BalanceError> {
        let mut buf = [0u8; 256];
        let mut got = Vec::new();
        loop {
            if let Some(l) = self.pending.pop_front() {
                return Ok(Some(l));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            let n = self.read_some(&mut buf, deadline - now)?;
            self.lines.push(&buf[..n], &mut got);
            self.pending.extend(got.drain(..));
        }
    }

    /// Send `cmd` and return the matching reply frame with its raw text (`None` for commands
    /// the protocol carries out silently and that drew no error within the ack window).
    fn transact(
        &mut self,
        cmd: Command,
        wait: Duration,
    ) -> Result<Option<(Frame, String)>, BalanceError> {
        let proto = self.config.protocol;
        let bytes = proto
            .command_bytes(cmd)
            .ok_or_else(|| BalanceError::Unsupported {
                protocol: proto,
                command: cmd.to_string(),
            })?;
        self.ensure_connected()?;
        self.discard_stale()?;
        self.write(bytes)?;
        let silent = !proto.replies_to(cmd);
        let deadline = Instant::now()
            + if silent {
                self.config.timeouts.ack_window
            } else {
                wait
            };
        let mut skipped = 0usize;
        while let Some(line) = self.next_line(deadline)? {
            let raw_bytes = match line {
                Line::Complete(l) => l,
                Line::Overlong(l) => {
                    return Err(BalanceError::Unparseable {
                        raw: raw_text(&l),
                        reason: "line too long".into(),
                    });
                }
            };
            let raw = raw_text(&raw_bytes);
            let frame = match proto.parse_line(&raw_bytes) {
                Ok(f) => f,
                Err(e) => {
                    if let Some(text) = identity_text(proto, cmd, &raw_bytes) {
                        let field = if cmd == Command::IdentifySerial {
                            IdentityField::Serial
                        } else {
                            IdentityField::Model
                        };
                        return Ok(Some((
                            Frame::Identity {
                                echo: None,
                                field,
                                text,
                            },
                            raw,
                        )));
                    }
                    if raw_bytes.is_empty() {
                        continue;
                    }
                    return Err(BalanceError::Unparseable {
                        raw,
                        reason: e.reason,
                    });
                }
            };
            if silent {
                if matches!(
                    frame,
                    Frame::ErrorReply { .. } | Frame::Refused { .. } | Frame::Done { .. }
                ) {
                    return Ok(Some((frame, raw)));
                }
            } else if proto.reply_matches(cmd, &frame) {
                return Ok(Some((frame, raw)));
            }
            tracing::debug!(%raw, "skipping unsolicited line");
            self.skipped += 1;
            skipped += 1;
            if skipped > MAX_SKIPPED {
                break;
            }
        }
        if silent {
            return Ok(None);
        }
        Err(BalanceError::Timeout {
            command: cmd.to_string(),
            waited: wait,
            port: self.path.clone(),
            protocol: proto,
            settings: self.config.settings,
        })
    }

    fn reading_from(
        &mut self,
        cmd: Command,
        frame: Frame,
        raw: String,
    ) -> Result<Reading, BalanceError> {
        let proto = self.config.protocol;
        let w = match frame {
            Frame::Weight { weight, .. } => weight,
            other => {
                self.judge.reset();
                return Err(frame_error(cmd, other, raw));
            }
        };
        match w.unit.as_str() {
            "g" => self.seen_grams = true,
            "" if self.seen_grams => {}
            "" => return Err(BalanceError::UnitUnknown { raw }),
            other => {
                self.judge.reset();
                self.seen_grams = false;
                return Err(BalanceError::NotGrams {
                    unit: other.to_string(),
                    raw,
                });
            }
        }
        let stable = self.judge.push(Instant::now(), w.value);
        Ok(Reading {
            grams: w.value,
            stable,
            balance_stable: w.stable,
            protocol: proto,
            raw,
            decimals: w.decimals,
            timestamp: chrono::Utc::now(),
        })
    }

    fn simple_command(&mut self, cmd: Command) -> Result<(), BalanceError> {
        let wait = if self.config.protocol == ProtocolKind::MtSics {
            self.config.settle_timeout
        } else {
            self.config.timeouts.reply
        };
        let r = self.transact(cmd, wait)?;
        self.judge.reset();
        match r {
            None => Ok(()),
            Some((Frame::Done { .. }, _)) => Ok(()),
            Some((Frame::Weight { weight, .. }, raw)) => match weight.unit.as_str() {
                "g" | "" => Ok(()),
                unit => Err(BalanceError::NotGrams {
                    unit: unit.into(),
                    raw,
                }),
            },
            Some((other, raw)) => Err(frame_error(cmd, other, raw)),
        }
    }
}

/// For protocols whose identification replies are plain text (SBI), a printable line answering
/// an identify command is that text.
fn identity_text(proto: ProtocolKind, cmd: Command, line: &[u8]) -> Option<String> {
    if proto != ProtocolKind::Sbi
        || !matches!(cmd, Command::IdentifyModel | Command::IdentifySerial)
    {
        return None;
    }
    let t = std::str::from_utf8(line).ok()?.trim();
    (!t.is_empty() && t.bytes().all(|b| (0x20..0x7f).contains(&b))).then(|| t.to_string())
}

fn frame_error(cmd: Command, frame: Frame, raw: String) -> BalanceError {
    match frame {
        Frame::Overload { .. } => BalanceError::Overload { raw },
        Frame::Underload { .. } => BalanceError::Underload { raw },
        Frame::ErrorReply { code, meaning } => BalanceError::ErrorReply {
            command: cmd.to_string(),
            code,
            meaning,
            raw,
        },
        Frame::Refused { reason, .. } => BalanceError::Refused {
            command: cmd.to_string(),
            reason,
            raw,
        },
        other => BalanceError::Unparseable {
            raw,
            reason: format!("{other:?} does not answer {cmd}"),
        },
    }
}

impl Balance for SerialBalance {
    fn protocol(&self) -> ProtocolKind {
        self.config.protocol
    }

    fn read_now(&mut self) -> Result<Reading, BalanceError> {
        let (frame, raw) = self
            .transact(Command::ReadNow, self.config.timeouts.reply)?
            .expect("read commands reply");
        self.reading_from(Command::ReadNow, frame, raw)
    }

    fn read_stable(&mut self, timeout: Duration) -> Result<Reading, BalanceError> {
        let start = Instant::now();
        let mut last: Option<Reading> = None;
        loop {
            let poll_start = Instant::now();
            match self.read_now() {
                Ok(r) if self.config.stable_rule.accepts(&r) => return Ok(r),
                Ok(r) => last = Some(r),
                Err(e) if e.is_transient() => tracing::debug!("poll for stable reading: {e}"),
                Err(e) => return Err(e),
            }
            if start.elapsed() >= timeout {
                return Err(BalanceError::NotStable {
                    waited: start.elapsed(),
                    last: last.map(Box::new),
                });
            }
            let spent = poll_start.elapsed();
            if spent < self.config.timeouts.poll_interval {
                std::thread::sleep(self.config.timeouts.poll_interval - spent);
            }
        }
    }

    fn tare(&mut self) -> Result<(), BalanceError> {
        self.simple_command(Command::Tare)
    }

    fn zero(&mut self) -> Result<(), BalanceError> {
        self.simple_command(Command::Zero)
    }

    fn identify(&mut self) -> Result<Identity, BalanceError> {
        let proto = self.config.protocol;
        let mut id = Identity {
            protocol: proto,
            model: None,
            serial: None,
            raw: Vec::new(),
        };
        let reply = self.config.timeouts.reply;
        for cmd in [Command::IdentifyModel, Command::IdentifySerial] {
            if proto.command_bytes(cmd).is_none() {
                continue;
            }
            match self.transact(cmd, reply) {
                Ok(Some((Frame::Identity { text, field, .. }, raw))) => {
                    id.raw.push(raw);
                    match (cmd, field) {
                        (_, IdentityField::Serial) | (Command::IdentifySerial, _) => {
                            id.serial = Some(text)
                        }
                        _ => id.model = Some(text),
                    }
                }
                Ok(Some((_, raw))) => id.raw.push(raw),
                Ok(None) => {}
                // An error reply to the serial-number query still identifies the protocol.
                Err(BalanceError::ErrorReply { raw, .. }) if cmd == Command::IdentifySerial => {
                    id.raw.push(raw)
                }
                Err(BalanceError::Timeout { .. }) if cmd == Command::IdentifySerial => {}
                Err(e) => return Err(e),
            }
        }
        if id.raw.is_empty() {
            // No identification command (Ohaus): a reading proves the balance answers.
            let (_, raw) = self
                .transact(Command::ReadNow, reply)?
                .expect("read commands reply");
            id.raw.push(raw);
        }
        Ok(id)
    }
}
