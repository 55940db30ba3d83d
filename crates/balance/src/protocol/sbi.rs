//! Sartorius SBI: commands `ESC P` print, `ESC T` tare/zero, `ESC U` tare, `ESC V` zero,
//! `ESC x1_` model, `ESC x2_` serial. Output lines are 16 characters (sign, space, 8-character
//! value, space, 3-character unit, CR LF) or 22 (a 6-character identification such as `N     `
//! in front). A blank unit field means "not stable" on the models that send it. Special lines:
//! `High` (overload), `Low` (underload), `Err ###`, `Stat ...`, `Cal. Ext.`.

use super::{
    ascii_text, fmt_decimal, parse_decimal, strip_eol, Command, Frame, FrameError, WeightFrame,
};

/// Printable characters of a 16-character line (without CR LF).
pub const DATA_LEN: usize = 14;
/// Length of the identification field of a 22-character line.
pub const ID_LEN: usize = 6;

pub fn command_bytes(cmd: Command) -> Option<&'static [u8]> {
    Some(match cmd {
        Command::ReadNow => b"\x1bP\r\n",
        // SBI has no "print when stable" command in every model: tintlab polls ESC P.
        Command::ReadStable => return None,
        Command::Tare => b"\x1bU\r\n",
        Command::Zero => b"\x1bV\r\n",
        Command::IdentifyModel => b"\x1bx1_\r\n",
        Command::IdentifySerial => b"\x1bx2_\r\n",
        Command::CancelStream => return None,
    })
}

pub fn parse_line(line: &[u8]) -> Result<Frame, FrameError> {
    let text = ascii_text(strip_eol(line))?;
    if let Some(frame) = special(text.trim()) {
        return Ok(frame);
    }
    let data = match text.len() {
        DATA_LEN => text,
        n if n == ID_LEN + DATA_LEN => {
            let (id, data) = text.split_at(ID_LEN);
            let id = id.trim_end();
            if let Some(frame) = special(data.trim()) {
                return Ok(frame);
            }
            match id {
                // Net and gross both read what is on the pan over the tare (gross = net untared).
                "N" | "NET" | "Net" | "G" | "G#" => data,
                "" => {
                    return Err(FrameError::new(
                        "22-character line without an identification",
                    ))
                }
                other if other.bytes().all(|b| b.is_ascii_graphic()) && !other.contains(' ') => {
                    // Tare and other identified values are not the reading on the pan.
                    return Ok(Frame::Status {
                        text: text.trim().to_string(),
                    });
                }
                _ => return Err(FrameError::new("malformed identification field")),
            }
        }
        n => {
            return Err(FrameError::new(format!(
                "SBI lines have 14 or 20 characters before CR LF, this one {n}"
            )))
        }
    };
    let b = data.as_bytes();
    let negative = match b[0] {
        b'+' | b' ' => false,
        b'-' => true,
        _ => return Err(FrameError::new("the first character is not a sign")),
    };
    if b[1] != b' ' || b[10] != b' ' {
        return Err(FrameError::new("the value field is not where SBI puts it"));
    }
    let value_field = &data[2..10];
    let value_str = value_field.trim_start_matches(' ');
    if value_str.is_empty() || value_str.starts_with(['+', '-']) || value_str.contains(' ') {
        return Err(FrameError::new(format!(
            "{value_field:?} is not a right-aligned number"
        )));
    }
    let (value, decimals) = parse_decimal(value_str)?;
    let unit_field = &data[11..14];
    let unit = unit_field.trim_end_matches(' ');
    if !unit
        .bytes()
        .all(|b| b.is_ascii_alphabetic() || b == b'/' || b == b'%')
        || unit_field.starts_with(' ') && !unit.is_empty()
    {
        return Err(FrameError::new(format!(
            "{unit_field:?} is not a unit field"
        )));
    }
    let value = if negative { -value } else { value };
    Ok(Frame::Weight {
        echo: None,
        weight: WeightFrame {
            value,
            unit: unit.to_string(),
            stable: !unit.is_empty(),
            decimals,
        },
    })
}

fn special(t: &str) -> Option<Frame> {
    match t {
        "High" => return Some(Frame::Overload { echo: None }),
        "Low" => return Some(Frame::Underload { echo: None }),
        _ => {}
    }
    if let Some(code) = t.strip_prefix("Err ") {
        let code = code.trim();
        if !code.is_empty() && code.len() <= 4 && code.bytes().all(|b| b.is_ascii_digit()) {
            return Some(Frame::ErrorReply {
                code: format!("Err {code}"),
                meaning: err_meaning(code).into(),
            });
        }
    }
    if t == "Stat" || t.starts_with("Stat ") || t == "Cal. Ext." || t.starts_with("Cal.") {
        return Some(Frame::Status {
            text: t.to_string(),
        });
    }
    None
}

fn err_meaning(code: &str) -> &'static str {
    // From Sartorius operating instructions; codes differ between models (unverified).
    match code {
        "101" | "102" | "103" | "104" => "key stuck or pressed at switch-on",
        "320" | "340" => "operating program memory fault: have the balance serviced",
        _ => "see the balance's manual for this error code",
    }
}

/// A 16-character line (`id` = None) or a 22-character line with a 6-character identification.
/// `unit` empty gives the blank-unit (unstable) form.
pub fn format_weight(value: f64, decimals: u8, unit: &str, id: Option<&str>) -> String {
    let sign = if value < 0.0 && fmt_decimal(value, decimals).starts_with('-') {
        '-'
    } else {
        '+'
    };
    let digits = fmt_decimal(value.abs(), decimals);
    let id = id.map(|i| format!("{i:<ID_LEN$}")).unwrap_or_default();
    format!("{id}{sign} {digits:>8} {unit:<3}\r\n")
}

/// A special line (`High`, `Low`, `Err 320`) padded to the line length.
pub fn format_special(text: &str, id: Option<&str>) -> String {
    let id = id.map(|i| format!("{i:<ID_LEN$}")).unwrap_or_default();
    format!("{id}{text:<DATA_LEN$}\r\n")
}
