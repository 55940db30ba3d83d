//! The four serial protocols as pure functions: one module per brand turns one received line
//! into a [`Frame`] and formats frames back (the simulator and the round-trip tests use the
//! formatters). Nothing here does I/O; [`ProtocolKind`] dispatches to the brand modules and knows
//! each brand's command bytes and default serial settings.

pub mod and;
pub mod mt_sics;
pub mod ohaus;
pub mod sbi;

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::settings::SerialSettings;

/// A weight value as the balance sent it.
#[derive(Debug, Clone, PartialEq)]
pub struct WeightFrame {
    /// The value in `unit` (not necessarily grams: the balance layer refuses other units).
    pub value: f64,
    /// The unit symbol as sent, trimmed; empty when the balance left the unit field blank
    /// (SBI does that on some models while the reading is unstable).
    pub unit: String,
    /// The balance's own stability flag.
    pub stable: bool,
    /// Digits after the decimal point as sent (the balance's readability).
    pub decimals: u8,
}

/// One well-formed line from a balance.
#[derive(Debug, Clone, PartialEq)]
pub enum Frame {
    /// A weight. `echo` is the command name the reply names (MT-SICS `S`, `T`), when the protocol
    /// has one.
    Weight {
        echo: Option<String>,
        weight: WeightFrame,
    },
    /// More than the balance's capacity on the pan.
    Overload { echo: Option<String> },
    /// Below the balance's lower limit (pan missing, tare too large).
    Underload { echo: Option<String> },
    /// A command was carried out (MT-SICS `Z A`, an A&D acknowledge).
    Done { echo: Option<String> },
    /// The balance understood the command but could not carry it out now (MT-SICS status `I`
    /// busy or could not settle, `L` logical error).
    Refused {
        echo: Option<String>,
        reason: String,
    },
    /// Identification text (model, serial number). `field` names which one when known.
    Identity {
        echo: Option<String>,
        field: IdentityField,
        text: String,
    },
    /// An error reply: MT-SICS `ES`/`ET`/`EL`, SBI `Err ###`, Ohaus `ES`, A&D `EC,Exx`.
    ErrorReply { code: String, meaning: String },
    /// A status line that is neither a weight nor an error (SBI `Stat`, `Cal. Ext.`).
    Status { text: String },
}

/// Which identification a frame carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum IdentityField {
    Model,
    Serial,
    Other,
}

/// Why a line is not a well-formed frame. Never turned into a weight.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{reason}")]
pub struct FrameError {
    pub reason: String,
}

impl FrameError {
    pub(crate) fn new(reason: impl Into<String>) -> Self {
        FrameError {
            reason: reason.into(),
        }
    }
}

/// What tintlab asks a balance to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// Send the current value, stable or not.
    ReadNow,
    /// Send the next stable value (the balance waits for stability).
    ReadStable,
    Tare,
    Zero,
    /// Model or type name.
    IdentifyModel,
    /// Serial number.
    IdentifySerial,
    /// Stop a continuous-print stream.
    CancelStream,
}

impl fmt::Display for Command {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Command::ReadNow => "read now",
            Command::ReadStable => "read when stable",
            Command::Tare => "tare",
            Command::Zero => "zero",
            Command::IdentifyModel => "identify (model)",
            Command::IdentifySerial => "identify (serial number)",
            Command::CancelStream => "cancel stream",
        })
    }
}

/// The protocols tintlab speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ProtocolKind {
    /// Mettler Toledo MT-SICS (also Kern KCP).
    #[serde(rename = "mt-sics")]
    MtSics,
    /// Sartorius SBI.
    #[serde(rename = "sbi")]
    Sbi,
    /// Ohaus (Adventurer, Explorer, Scout).
    #[serde(rename = "ohaus")]
    Ohaus,
    /// A&D (FX-i, FZ-i, GX, GF).
    #[serde(rename = "and")]
    And,
}

impl ProtocolKind {
    pub const ALL: [ProtocolKind; 4] = [
        ProtocolKind::MtSics,
        ProtocolKind::Sbi,
        ProtocolKind::Ohaus,
        ProtocolKind::And,
    ];

    /// The name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            ProtocolKind::MtSics => "mt-sics",
            ProtocolKind::Sbi => "sbi",
            ProtocolKind::Ohaus => "ohaus",
            ProtocolKind::And => "and",
        }
    }

    /// Parse one received line (without or with its CR LF).
    pub fn parse_line(self, line: &[u8]) -> Result<Frame, FrameError> {
        match self {
            ProtocolKind::MtSics => mt_sics::parse_line(line),
            ProtocolKind::Sbi => sbi::parse_line(line),
            ProtocolKind::Ohaus => ohaus::parse_line(line),
            ProtocolKind::And => and::parse_line(line),
        }
    }

    /// The bytes to send for `cmd`, or `None` when the protocol has no such command.
    pub fn command_bytes(self, cmd: Command) -> Option<&'static [u8]> {
        match self {
            ProtocolKind::MtSics => mt_sics::command_bytes(cmd),
            ProtocolKind::Sbi => sbi::command_bytes(cmd),
            ProtocolKind::Ohaus => ohaus::command_bytes(cmd),
            ProtocolKind::And => and::command_bytes(cmd),
        }
    }

    /// Whether the protocol answers `cmd` with a line (SBI, Ohaus and A&D carry out tare and
    /// zero silently in their default configuration).
    pub fn replies_to(self, cmd: Command) -> bool {
        match (self, cmd) {
            (_, Command::CancelStream) => matches!(self, ProtocolKind::MtSics),
            (ProtocolKind::MtSics, _) => true,
            (_, Command::Tare | Command::Zero) => false,
            _ => true,
        }
    }

    /// Whether `frame` answers `cmd` (anything else is an unsolicited line and is skipped).
    pub fn reply_matches(self, cmd: Command, frame: &Frame) -> bool {
        match self {
            ProtocolKind::MtSics => mt_sics::reply_matches(cmd, frame),
            _ => generic_reply_matches(cmd, frame),
        }
    }

    /// The brand's usual serial settings.
    pub fn default_settings(self) -> SerialSettings {
        self.probe_settings()[0]
    }

    /// Settings worth trying when probing, most common first.
    pub fn probe_settings(self) -> Vec<SerialSettings> {
        use crate::settings::SerialSettings as S;
        match self {
            ProtocolKind::MtSics => {
                vec![
                    S::parse("9600 8N1 xon").unwrap(),
                    S::parse("9600 8N1").unwrap(),
                    S::parse("9600 7E1 xon").unwrap(),
                ]
            }
            ProtocolKind::Sbi => vec![
                S::parse("9600 8O1").unwrap(),
                S::parse("1200 7O1 rts").unwrap(),
                S::parse("19200 8N1").unwrap(),
            ],
            ProtocolKind::Ohaus => {
                vec![S::parse("9600 8N1").unwrap(), S::parse("2400 7N2").unwrap()]
            }
            ProtocolKind::And => {
                vec![
                    S::parse("2400 7E1").unwrap(),
                    S::parse("9600 7E1").unwrap(),
                    S::parse("19200 8N1").unwrap(),
                ]
            }
        }
    }

    /// The command auto-detection sends: harmless (reads or identifies, never tares).
    pub fn probe_command(self) -> Command {
        match self {
            ProtocolKind::MtSics => Command::IdentifyModel,
            _ => Command::ReadNow,
        }
    }
}

impl fmt::Display for ProtocolKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ProtocolKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "mt-sics" | "mtsics" | "sics" | "mettler" | "kern" | "kcp" => Ok(ProtocolKind::MtSics),
            "sbi" | "sartorius" => Ok(ProtocolKind::Sbi),
            "ohaus" => Ok(ProtocolKind::Ohaus),
            "and" | "a&d" | "a-and-d" => Ok(ProtocolKind::And),
            other => Err(format!(
                "unknown balance protocol {other:?}: use mt-sics, sbi, ohaus or and"
            )),
        }
    }
}

/// Replies of protocols without a command echo: match by kind only.
fn generic_reply_matches(cmd: Command, frame: &Frame) -> bool {
    match cmd {
        Command::ReadNow | Command::ReadStable => matches!(
            frame,
            Frame::Weight { .. }
                | Frame::Overload { .. }
                | Frame::Underload { .. }
                | Frame::ErrorReply { .. }
        ),
        Command::Tare | Command::Zero | Command::CancelStream => {
            matches!(
                frame,
                Frame::Done { .. } | Frame::Refused { .. } | Frame::ErrorReply { .. }
            )
        }
        Command::IdentifyModel | Command::IdentifySerial => {
            matches!(frame, Frame::Identity { .. } | Frame::ErrorReply { .. })
        }
    }
}

/// Strip one trailing line terminator (CR LF, LF or CR).
pub(crate) fn strip_eol(line: &[u8]) -> &[u8] {
    let line = line.strip_suffix(b"\n").unwrap_or(line);
    line.strip_suffix(b"\r").unwrap_or(line)
}

/// The line as text when it is printable ASCII (space to tilde) only.
pub(crate) fn ascii_text(line: &[u8]) -> Result<&str, FrameError> {
    if let Some(b) = line.iter().find(|b| !(0x20..=0x7e).contains(*b)) {
        return Err(FrameError::new(format!(
            "byte 0x{b:02x} is not printable ASCII"
        )));
    }
    // Printable ASCII is valid UTF-8.
    std::str::from_utf8(line).map_err(|_| FrameError::new("not ASCII"))
}

/// A decimal number as balances print it: optional sign, digits, optional point and digits.
/// Returns the value and the number of decimals. Rejects exponents, `inf`, `nan`, empty digits.
pub(crate) fn parse_decimal(s: &str) -> Result<(f64, u8), FrameError> {
    let (neg, body) = match s.as_bytes().first() {
        Some(b'-') => (true, &s[1..]),
        Some(b'+') => (false, &s[1..]),
        _ => (false, s),
    };
    let (int, frac) = match body.split_once('.') {
        Some((i, f)) => (i, Some(f)),
        None => (body, None),
    };
    let digits_ok = |t: &str| t.bytes().all(|b| b.is_ascii_digit());
    if int.is_empty() || !digits_ok(int) || !frac.is_none_or(digits_ok) {
        return Err(FrameError::new(format!("{s:?} is not a number")));
    }
    let decimals = frac.map_or(0, str::len);
    if int.len() + decimals > 12 {
        return Err(FrameError::new(format!(
            "{s:?} has more digits than any balance shows"
        )));
    }
    let v: f64 = body
        .parse()
        .map_err(|_| FrameError::new(format!("{s:?} is not a number")))?;
    Ok((if neg { -v } else { v }, decimals as u8))
}

/// Format `value` with `decimals` places, as the formatters need it.
pub(crate) fn fmt_decimal(value: f64, decimals: u8) -> String {
    let s = format!("{:.*}", decimals as usize, value);
    // "-0.00" would read back as a negative zero: print it unsigned.
    if s.starts_with('-') && s[1..].bytes().all(|b| b == b'0' || b == b'.') {
        s[1..].to_string()
    } else {
        s
    }
}
