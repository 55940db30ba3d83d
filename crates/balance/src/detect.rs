//! `--protocol auto`: probe a port with each protocol's harmless command (identify or read, never
//! tare) at its usual settings, first each brand's default, then the alternatives, and report
//! what answered, or every combination tried and what each one got back.

use std::io::{ErrorKind, Read, Write};
use std::time::{Duration, Instant};

use crate::error::{BalanceError, ProbeAttempt};
use crate::line::{Line, LineReader};
use crate::port;
use crate::protocol::{Frame, ProtocolKind};
use crate::reading::raw_text;
use crate::settings::{DataBits, FlowControl, Parity, SerialSettings, StopBits};

/// Settings the user fixed; the others come from each brand's candidates.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SettingsOverride {
    pub baud: Option<u32>,
    pub data_bits: Option<DataBits>,
    pub parity: Option<Parity>,
    pub stop_bits: Option<StopBits>,
    pub flow_control: Option<FlowControl>,
}

impl SettingsOverride {
    pub fn apply(&self, s: SerialSettings) -> SerialSettings {
        SerialSettings {
            baud: self.baud.unwrap_or(s.baud),
            data_bits: self.data_bits.unwrap_or(s.data_bits),
            parity: self.parity.unwrap_or(s.parity),
            stop_bits: self.stop_bits.unwrap_or(s.stop_bits),
            flow_control: self.flow_control.unwrap_or(s.flow_control),
        }
    }
}

/// What answered.
#[derive(Debug, Clone)]
pub struct Detection {
    pub protocol: ProtocolKind,
    pub settings: SerialSettings,
    /// The reply that identified the protocol.
    pub reply: String,
    /// Everything tried before, with what it got.
    pub tried: Vec<ProbeAttempt>,
}

/// The (protocol, settings) pairs to try, in order: every brand's default first.
pub fn plan(
    protocols: &[ProtocolKind],
    overrides: &SettingsOverride,
) -> Vec<(ProtocolKind, SerialSettings)> {
    let lists: Vec<(ProtocolKind, Vec<SerialSettings>)> = protocols
        .iter()
        .map(|p| {
            (
                *p,
                p.probe_settings()
                    .into_iter()
                    .map(|s| overrides.apply(s))
                    .collect(),
            )
        })
        .collect();
    let mut out: Vec<(ProtocolKind, SerialSettings)> = Vec::new();
    let rounds = lists.iter().map(|(_, l)| l.len()).max().unwrap_or(0);
    for round in 0..rounds {
        for (p, l) in &lists {
            if let Some(s) = l.get(round) {
                if !out.contains(&(*p, *s)) {
                    out.push((*p, *s));
                }
            }
        }
    }
    out
}

/// Probe `path`. `wait` bounds each attempt.
pub fn detect(
    path: &str,
    protocols: &[ProtocolKind],
    overrides: &SettingsOverride,
    wait: Duration,
) -> Result<Detection, BalanceError> {
    let mut tried = Vec::new();
    for (protocol, settings) in plan(protocols, overrides) {
        match probe_once(path, protocol, &settings, wait) {
            Ok(reply) => {
                return Ok(Detection {
                    protocol,
                    settings,
                    reply,
                    tried,
                })
            }
            Err(ProbeFail::Open(reason)) if tried.is_empty() => {
                return Err(BalanceError::Open {
                    port: path.into(),
                    settings,
                    reason,
                });
            }
            Err(ProbeFail::Open(reason)) => tried.push(ProbeAttempt {
                protocol,
                settings,
                outcome: format!("could not open: {reason}"),
            }),
            Err(ProbeFail::Answer(outcome)) => tried.push(ProbeAttempt {
                protocol,
                settings,
                outcome,
            }),
        }
    }
    Err(BalanceError::NoAnswer {
        port: path.into(),
        tried,
    })
}

enum ProbeFail {
    Open(String),
    Answer(String),
}

fn probe_once(
    path: &str,
    protocol: ProtocolKind,
    settings: &SerialSettings,
    wait: Duration,
) -> Result<String, ProbeFail> {
    let mut p = port::open(path, settings).map_err(ProbeFail::Open)?;
    let _ = p.clear(serialport::ClearBuffer::All);
    let cmd = protocol.probe_command();
    let bytes = protocol.command_bytes(cmd).expect("probe commands exist");
    p.set_timeout(Duration::from_millis(200)).ok();
    p.write_all(bytes)
        .and_then(|_| p.flush())
        .map_err(|e| ProbeFail::Answer(format!("write failed: {e}")))?;
    let end = Instant::now() + wait;
    let mut lines = LineReader::new(true);
    let mut got = Vec::new();
    let mut notes: Vec<String> = Vec::new();
    let mut buf = [0u8; 256];
    while Instant::now() < end {
        p.set_timeout(
            end.saturating_duration_since(Instant::now())
                .max(Duration::from_millis(1)),
        )
        .ok();
        let n = match p.read(&mut buf) {
            Ok(0) => return Err(ProbeFail::Answer("the port hung up".into())),
            Ok(n) => n,
            Err(e) if e.kind() == ErrorKind::TimedOut => 0,
            Err(e) => return Err(ProbeFail::Answer(format!("read failed: {e}"))),
        };
        lines.push(&buf[..n], &mut got);
        for line in got.drain(..) {
            let Line::Complete(l) = line else {
                notes.push("an overlong line".into());
                continue;
            };
            if l.is_empty() {
                continue;
            }
            let raw = raw_text(&l);
            match protocol.parse_line(&l) {
                Ok(Frame::ErrorReply { .. }) => notes.push(format!(
                    "error reply {raw:?} (something answers, not {protocol})"
                )),
                Ok(f) if protocol.reply_matches(cmd, &f) => return Ok(raw),
                Ok(_) => notes.push(format!("unsolicited {raw:?}")),
                Err(_) => notes.push(format!("{raw:?}, not a {protocol} reply")),
            }
        }
    }
    if notes.is_empty() {
        Err(ProbeFail::Answer(format!(
            "no reply within {} ms",
            wait.as_millis()
        )))
    } else {
        Err(ProbeFail::Answer(notes.join(", ")))
    }
}
