//! A reading as tintlab keeps it: grams, both stability verdicts, the raw frame, a timestamp.

use chrono::{DateTime, Utc};
use serde::Serialize;

use crate::protocol::ProtocolKind;

/// One weight reading in grams.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Reading {
    /// Net mass on the pan, in grams.
    pub grams: f64,
    /// tintlab's judgement: readings within the configured spread for the configured time.
    pub stable: bool,
    /// The balance's own stability flag.
    pub balance_stable: bool,
    pub protocol: ProtocolKind,
    /// The frame as received, without CR LF (kept with confirmed weighings for traceability).
    pub raw: String,
    /// Digits after the decimal point the balance showed (its readability).
    pub decimals: u8,
    /// When the frame arrived.
    pub timestamp: DateTime<Utc>,
}

/// What a balance says about itself.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Identity {
    pub protocol: ProtocolKind,
    /// Model or type name, when the protocol has a command for it.
    pub model: Option<String>,
    pub serial: Option<String>,
    /// The raw replies.
    pub raw: Vec<String>,
}

/// The raw bytes of a frame as text (non-printable bytes escaped), for messages and records.
pub fn raw_text(line: &[u8]) -> String {
    line.iter()
        .flat_map(|&b| {
            let s: Vec<char> = if (0x20..0x7f).contains(&b) {
                vec![b as char]
            } else {
                format!("\\x{b:02x}").chars().collect()
            };
            s
        })
        .collect()
}
