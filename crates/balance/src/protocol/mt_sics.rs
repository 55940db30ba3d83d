//! Mettler Toledo MT-SICS (and Kern KCP): `<cmd> <status> [<value> <unit>]` lines ending CR LF.
//! Status S stable, D dynamic, A done, I busy / could not settle, L logical error, + overload,
//! - underload; `ES`, `ET`, `EL` are error replies without a status.

use super::{
    ascii_text, fmt_decimal, parse_decimal, strip_eol, Command, Frame, FrameError, IdentityField,
    WeightFrame,
};

/// Command names whose replies tintlab understands.
const KNOWN: [&str; 11] = [
    "S", "SI", "SIR", "T", "TI", "Z", "ZI", "I1", "I2", "I3", "I4",
];

pub fn command_bytes(cmd: Command) -> Option<&'static [u8]> {
    Some(match cmd {
        Command::ReadNow => b"SI\r\n",
        Command::ReadStable => b"S\r\n",
        Command::Tare => b"T\r\n",
        Command::Zero => b"Z\r\n",
        Command::IdentifyModel => b"I2\r\n",
        Command::IdentifySerial => b"I4\r\n",
        // Any command ends an SIR stream; SI is the harmless one (its reply is matched and dropped).
        Command::CancelStream => b"SI\r\n",
    })
}

pub fn parse_line(line: &[u8]) -> Result<Frame, FrameError> {
    let text = ascii_text(strip_eol(line))?;
    let text = text.trim_end_matches(' ');
    match text {
        "ES" => {
            return Ok(err(
                "ES",
                "syntax error: the balance did not recognise the command",
            ))
        }
        "ET" => {
            return Ok(err(
                "ET",
                "transmission error: parity or overrun; check the serial settings",
            ))
        }
        "EL" => return Ok(err("EL", "logical error: the command cannot be executed")),
        _ => {}
    }
    let mut fields = text.splitn(3, ' ');
    let cmd = fields.next().unwrap_or_default();
    if !KNOWN.contains(&cmd) {
        return Err(FrameError::new(format!("unknown MT-SICS reply {cmd:?}")));
    }
    let status = fields
        .next()
        .ok_or_else(|| FrameError::new("no status field"))?;
    let rest = fields.next().unwrap_or("");
    let echo = Some(cmd.to_string());
    // I-commands carry a quoted text.
    if cmd.starts_with('I') {
        if status != "A" {
            return status_only(echo, status, rest);
        }
        let t = rest.trim_start_matches(' ');
        let inner = t
            .strip_prefix('"')
            .and_then(|t| t.strip_suffix('"'))
            .filter(|t| !t.contains('"'))
            .ok_or_else(|| FrameError::new("identification text is not quoted"))?;
        let field = match cmd {
            "I2" => IdentityField::Model,
            "I4" => IdentityField::Serial,
            _ => IdentityField::Other,
        };
        return Ok(Frame::Identity {
            echo,
            field,
            text: inner.to_string(),
        });
    }
    let reply_cmd = match cmd {
        "SI" | "SIR" => "S",
        "TI" => "T",
        "ZI" => "Z",
        c => c,
    };
    let echo = Some(reply_cmd.to_string());
    match status {
        "S" | "D" if reply_cmd != "Z" => {
            let mut parts = rest.split(' ').filter(|p| !p.is_empty());
            let value = parts
                .next()
                .ok_or_else(|| FrameError::new("no weight value"))?;
            let unit = parts.next().ok_or_else(|| FrameError::new("no unit"))?;
            if parts.next().is_some() {
                return Err(FrameError::new("unexpected text after the unit"));
            }
            if unit.len() > 5
                || !unit
                    .bytes()
                    .all(|b| b.is_ascii_alphabetic() || b == b'/' || b == b'%')
            {
                return Err(FrameError::new(format!("{unit:?} is not a unit")));
            }
            let (value, decimals) = parse_decimal(value)?;
            Ok(Frame::Weight {
                echo,
                weight: WeightFrame {
                    value,
                    unit: unit.into(),
                    stable: status == "S",
                    decimals,
                },
            })
        }
        "A" | "D" | "S" if reply_cmd == "Z" => no_rest(rest, Frame::Done { echo }),
        _ => status_only(echo, status, rest),
    }
}

fn status_only(echo: Option<String>, status: &str, rest: &str) -> Result<Frame, FrameError> {
    let frame = match status {
        "+" => Frame::Overload { echo },
        "-" => Frame::Underload { echo },
        "I" => Frame::Refused {
            echo,
            reason: "balance busy or could not settle".into(),
        },
        "L" => Frame::Refused {
            echo,
            reason: "logical error (command not executable now)".into(),
        },
        other => return Err(FrameError::new(format!("unexpected status {other:?}"))),
    };
    no_rest(rest, frame)
}

fn no_rest(rest: &str, frame: Frame) -> Result<Frame, FrameError> {
    if rest.trim().is_empty() {
        Ok(frame)
    } else {
        Err(FrameError::new("unexpected text after the status"))
    }
}

fn err(code: &str, meaning: &str) -> Frame {
    Frame::ErrorReply {
        code: code.into(),
        meaning: meaning.into(),
    }
}

pub fn reply_matches(cmd: Command, frame: &Frame) -> bool {
    let want = match cmd {
        Command::ReadNow | Command::ReadStable | Command::CancelStream => "S",
        Command::Tare => "T",
        Command::Zero => "Z",
        Command::IdentifyModel => "I2",
        Command::IdentifySerial => "I4",
    };
    let echo = match frame {
        Frame::ErrorReply { .. } => return true,
        Frame::Weight { echo, .. }
        | Frame::Overload { echo }
        | Frame::Underload { echo }
        | Frame::Done { echo }
        | Frame::Refused { echo, .. }
        | Frame::Identity { echo, .. } => echo,
        Frame::Status { .. } => return false,
    };
    echo.as_deref() == Some(want)
}

/// `S S     100.00 g`: the value right-aligned in 10 characters, sign inside the field.
pub fn format_weight(echo: &str, value: f64, decimals: u8, unit: &str, stable: bool) -> String {
    let status = if stable { 'S' } else { 'D' };
    format!(
        "{echo} {status} {:>10} {unit}\r\n",
        fmt_decimal(value, decimals)
    )
}

/// `S +`, `T I`, `Z A`: a status-only reply.
pub fn format_status(echo: &str, status: char) -> String {
    format!("{echo} {status}\r\n")
}

/// `I2 A "text"`.
pub fn format_identity(echo: &str, text: &str) -> String {
    format!("{echo} A \"{text}\"\r\n")
}
