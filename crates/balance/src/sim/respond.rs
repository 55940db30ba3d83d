//! How each simulated protocol answers: command recognition and reply formatting, using the same
//! formatters the parsers are round-trip tested against.

use crate::protocol::{and, mt_sics, ohaus, sbi, ProtocolKind};

/// One command as the simulator received it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SimCommand(pub String);

/// Splits incoming bytes into commands: CR/LF-terminated text for MT-SICS, Ohaus and A&D;
/// `ESC` sequences for SBI (`ESC P`, `ESC x1_`), with CR LF ignored.
#[derive(Debug, Default)]
pub struct CommandSplitter {
    buf: Vec<u8>,
}

impl CommandSplitter {
    pub fn push(&mut self, protocol: ProtocolKind, bytes: &[u8], out: &mut Vec<SimCommand>) {
        for &b in bytes {
            if protocol == ProtocolKind::Sbi {
                match (self.buf.first(), b) {
                    (_, 0x1b) => {
                        self.buf.clear();
                        self.buf.push(b);
                    }
                    (None, _) => {} // outside a sequence: ignored, as the balance does
                    (Some(_), _) => {
                        self.buf.push(b);
                        let done = match self.buf.get(1) {
                            Some(b'x') => b == b'_' || self.buf.len() >= 4,
                            _ => true,
                        };
                        if done {
                            let s = String::from_utf8_lossy(&self.buf[1..]).into_owned();
                            out.push(SimCommand(s));
                            self.buf.clear();
                        }
                    }
                }
            } else if b == b'\r' || b == b'\n' {
                if !self.buf.is_empty() {
                    out.push(SimCommand(
                        String::from_utf8_lossy(&self.buf).trim().to_string(),
                    ));
                    self.buf.clear();
                }
            } else if self.buf.len() < 64 {
                self.buf.push(b);
            }
        }
    }
}

/// What a command asks of the simulated balance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    ReadNow,
    /// Answer with the next stable value.
    ReadStable,
    Tare,
    /// Tare without waiting for stability (MT-SICS `TI`).
    TareNow,
    Zero,
    ZeroNow,
    Model,
    Serial,
    StartStream,
    StopStream,
    /// MT-SICS `@`: cancel everything, answer with the serial number.
    Reset,
    Unknown,
}

pub fn action(protocol: ProtocolKind, cmd: &str) -> Action {
    use Action::*;
    match protocol {
        ProtocolKind::MtSics => match cmd {
            "SI" => ReadNow,
            "S" => ReadStable,
            "SIR" => StartStream,
            "T" => Tare,
            "TI" => TareNow,
            "Z" => Zero,
            "ZI" => ZeroNow,
            "I2" => Model,
            "I4" => Serial,
            "@" => Reset,
            _ => Unknown,
        },
        ProtocolKind::Sbi => match cmd {
            "P" => ReadNow,
            "T" | "U" => Tare,
            "V" => Zero,
            "x1_" => Model,
            "x2_" => Serial,
            _ => Unknown,
        },
        ProtocolKind::Ohaus => match cmd {
            "IP" | "P" => ReadNow,
            "SP" => ReadStable,
            "CP" => StartStream,
            "0P" => StopStream,
            "T" => TareNow,
            "Z" => ZeroNow,
            _ => Unknown,
        },
        ProtocolKind::And => match cmd {
            "Q" | "SI" => ReadNow,
            "S" => ReadStable,
            "SIR" => StartStream,
            "C" => StopStream,
            "T" => TareNow,
            "R" | "Z" => ZeroNow,
            "?TN" => Model,
            "?SN" => Serial,
            _ => Unknown,
        },
    }
}

/// The state a weight reply is formatted from.
#[derive(Debug, Clone)]
pub struct Shown {
    pub value: f64,
    pub decimals: u8,
    pub unit: String,
    pub stable: bool,
    pub overload: bool,
    pub underload: bool,
}

pub struct Style {
    /// SBI: 22-character lines with an `N     ` identification.
    pub sbi_id: bool,
    /// SBI: leave the unit blank while unstable (as some models do).
    pub sbi_blank_unit: bool,
}

/// The weight line for a read, with the protocol's overload forms.
pub fn weight_line(protocol: ProtocolKind, echo: &str, s: &Shown, style: &Style) -> String {
    match protocol {
        ProtocolKind::MtSics => {
            if s.overload {
                mt_sics::format_status(echo, '+')
            } else if s.underload {
                mt_sics::format_status(echo, '-')
            } else {
                mt_sics::format_weight(echo, s.value, s.decimals, &s.unit, s.stable)
            }
        }
        ProtocolKind::Sbi => {
            let id = style.sbi_id.then_some("N");
            if s.overload {
                sbi::format_special("High", id)
            } else if s.underload {
                sbi::format_special("Low", id)
            } else {
                let unit = if !s.stable && style.sbi_blank_unit {
                    ""
                } else {
                    s.unit.as_str()
                };
                sbi::format_weight(s.value, s.decimals, unit, id)
            }
        }
        ProtocolKind::Ohaus => {
            if s.overload {
                "-OL-\r\n".into()
            } else if s.underload {
                "-UL-\r\n".into()
            } else {
                ohaus::format_weight(s.value, s.decimals, &s.unit, s.stable, None)
            }
        }
        ProtocolKind::And => {
            if s.overload || s.underload {
                and::format_overload(s.underload)
            } else {
                and::format_weight(s.value, s.decimals, &s.unit, s.stable)
            }
        }
    }
}

/// The protocol's reply to a command it does not know (also used for the scripted error fault).
pub fn error_line(protocol: ProtocolKind) -> Option<String> {
    match protocol {
        ProtocolKind::MtSics | ProtocolKind::Ohaus => Some("ES\r\n".into()),
        ProtocolKind::Sbi => None,
        ProtocolKind::And => Some("EC,E01\r\n".into()),
    }
}

/// The error line the scripted `error` fault sends in place of the next reply.
pub fn fault_error_line(protocol: ProtocolKind) -> String {
    match protocol {
        ProtocolKind::Sbi => sbi::format_special("Err 320", None),
        p => error_line(p).unwrap_or_default(),
    }
}

pub fn identity_line(protocol: ProtocolKind, serial: bool, model: &str, serial_no: &str) -> String {
    match (protocol, serial) {
        (ProtocolKind::MtSics, false) => mt_sics::format_identity("I2", model),
        (ProtocolKind::MtSics, true) => mt_sics::format_identity("I4", serial_no),
        (ProtocolKind::And, false) => format!("TN,{model:>12}\r\n"),
        (ProtocolKind::And, true) => format!("SN,{serial_no}\r\n"),
        (_, false) => format!("{model}\r\n"),
        (_, true) => format!("{serial_no}\r\n"),
    }
}

/// The identification a balance sends unasked at power-up (MT-SICS only).
pub fn power_up_line(protocol: ProtocolKind, serial_no: &str) -> Option<String> {
    (protocol == ProtocolKind::MtSics).then(|| mt_sics::format_identity("I4", serial_no))
}
