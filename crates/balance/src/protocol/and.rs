//! A&D (FX-i, FZ-i, GX, GF): `Q`/`SI` read now, `S` read when stable, `SIR` continuous, `C`
//! cancel, `R`/`Z` re-zero, `T` tare. A line has 15 characters: a 2-character header, a comma, a
//! 9-character zero-padded signed value and a 3-character unit: `ST,+00123.45  g`. Headers: ST
//! stable, US unstable, QT counting, OL overload (value all 9s; negative sign: underload).
//! Errors `EC,Exx`; identification `?TN` (model) and `?SN` (serial) answer `TN,...`/`SN,...`
//! (from A&D manuals, unverified on every model).

use super::{
    ascii_text, fmt_decimal, parse_decimal, strip_eol, Command, Frame, FrameError, IdentityField,
    WeightFrame,
};

pub const LINE_LEN: usize = 15;

pub fn command_bytes(cmd: Command) -> Option<&'static [u8]> {
    Some(match cmd {
        Command::ReadNow => b"Q\r\n",
        Command::ReadStable => b"S\r\n",
        Command::Tare => b"T\r\n",
        Command::Zero => b"R\r\n",
        Command::IdentifyModel => b"?TN\r\n",
        Command::IdentifySerial => b"?SN\r\n",
        Command::CancelStream => b"C\r\n",
    })
}

pub fn parse_line(line: &[u8]) -> Result<Frame, FrameError> {
    let stripped = strip_eol(line);
    // The acknowledge byte (with the AK setting on) answers T, R, Z and C.
    if stripped == b"\x06" {
        return Ok(Frame::Done { echo: None });
    }
    let text = ascii_text(stripped)?;
    if let Some((head, rest)) = text.split_once(',') {
        match head {
            "EC" => {
                let code = rest.trim();
                if code.len() == 3
                    && code.starts_with('E')
                    && code[1..].bytes().all(|b| b.is_ascii_digit())
                {
                    return Ok(Frame::ErrorReply {
                        code: format!("EC,{code}"),
                        meaning: err_meaning(code).into(),
                    });
                }
                return Err(FrameError::new("malformed error reply"));
            }
            "TN" | "SN" | "ID" => {
                let field = match head {
                    "TN" => IdentityField::Model,
                    "SN" => IdentityField::Serial,
                    _ => IdentityField::Other,
                };
                let t = rest.trim();
                if t.is_empty() {
                    return Err(FrameError::new("empty identification"));
                }
                return Ok(Frame::Identity {
                    echo: None,
                    field,
                    text: t.to_string(),
                });
            }
            _ => {}
        }
    }
    if text.len() != LINE_LEN {
        return Err(FrameError::new(format!(
            "A&D weight lines have 15 characters, this one {}",
            text.len()
        )));
    }
    let (head, comma, value_field, unit_field) =
        (&text[0..2], &text[2..3], &text[3..12], &text[12..15]);
    if comma != "," {
        return Err(FrameError::new("no comma after the header"));
    }
    let sign = value_field.as_bytes()[0];
    if sign != b'+' && sign != b'-' {
        return Err(FrameError::new("the value has no sign"));
    }
    if head == "OL" {
        // The value is all 9s (some models print an exponent form): only its sign matters.
        let nines = format!("{}{}", &value_field[1..], unit_field);
        if !nines
            .trim()
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'.' || b == b'+' || b == b' ')
        {
            return Err(FrameError::new("malformed overload line"));
        }
        return Ok(if sign == b'-' {
            Frame::Underload { echo: None }
        } else {
            Frame::Overload { echo: None }
        });
    }
    let unit = unit_field.trim_start_matches(' ');
    if unit.is_empty()
        || unit.contains(' ')
        || !unit
            .bytes()
            .all(|b| b.is_ascii_alphabetic() || b == b'%' || b == b'/')
    {
        return Err(FrameError::new(format!(
            "{unit_field:?} is not a unit field"
        )));
    }
    let stable = match head {
        "ST" => true,
        "US" => false,
        "QT" => true,
        other => return Err(FrameError::new(format!("unknown header {other:?}"))),
    };
    if value_field[1..].contains(' ') {
        return Err(FrameError::new("the value is not zero-padded"));
    }
    let (value, decimals) = parse_decimal(value_field)?;
    // QT is a piece count, whatever the unit field says.
    let unit = if head == "QT" { "PC" } else { unit };
    Ok(Frame::Weight {
        echo: None,
        weight: WeightFrame {
            value,
            unit: unit.to_string(),
            stable,
            decimals,
        },
    })
}

fn err_meaning(code: &str) -> &'static str {
    match code {
        "E00" => "communication error (check the serial settings)",
        "E01" => "undefined command",
        "E02" => "not ready",
        "E03" => "timeout",
        "E04" => "excess characters",
        "E06" => "format error",
        "E07" => "parameter setting error",
        _ => "see the balance's manual for this error code",
    }
}

/// `ST,+00123.45  g`: sign then the value zero-padded to 8 characters.
pub fn format_weight(value: f64, decimals: u8, unit: &str, stable: bool) -> String {
    let head = if stable { "ST" } else { "US" };
    let sign = if value < 0.0 && fmt_decimal(value, decimals).starts_with('-') {
        '-'
    } else {
        '+'
    };
    let digits = fmt_decimal(value.abs(), decimals);
    format!("{head},{sign}{digits:0>8}{unit:>3}\r\n")
}

pub fn format_overload(under: bool) -> String {
    format!("OL,{}9999999E+19\r\n", if under { '-' } else { '+' })
}
