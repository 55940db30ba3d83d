//! Ohaus (Adventurer, Explorer, Scout): `IP` print now, `SP` print when stable, `CP` continuous,
//! `0P` stop, `T` tare, `Z` zero; an invalid command answers `ES`. A line is the weight
//! right-justified in 10 characters, a space, the unit, then `?` when unstable and an optional
//! legend (`NET`, `G`, `T`): `"     12.73 g    ?"`.
//!
//! Overload lines are not in the sources this parser follows (manufacturers' manuals and public
//! drivers): `OL`/`-OL-` and `UL`/`-UL-` are read as overload and underload (unverified);
//! anything else that is not a weight is an error.

use super::{
    ascii_text, fmt_decimal, parse_decimal, strip_eol, Command, Frame, FrameError, WeightFrame,
};

/// Width of the right-justified weight field.
pub const VALUE_WIDTH: usize = 10;
/// Width of the unit field; the stability flag follows it.
pub const UNIT_FIELD: usize = 5;
/// Longest unit symbol: one blank always separates it from the flag.
pub const MAX_UNIT: usize = UNIT_FIELD - 1;

pub fn command_bytes(cmd: Command) -> Option<&'static [u8]> {
    Some(match cmd {
        Command::ReadNow => b"IP\r\n",
        Command::ReadStable => b"SP\r\n",
        Command::Tare => b"T\r\n",
        Command::Zero => b"Z\r\n",
        Command::IdentifyModel | Command::IdentifySerial => return None,
        Command::CancelStream => b"0P\r\n",
    })
}

pub fn parse_line(line: &[u8]) -> Result<Frame, FrameError> {
    let text = ascii_text(strip_eol(line))?;
    match text.trim() {
        "ES" => {
            return Ok(Frame::ErrorReply {
                code: "ES".into(),
                meaning: "invalid command".into(),
            });
        }
        "OL" | "-OL-" => return Ok(Frame::Overload { echo: None }),
        "UL" | "-UL-" => return Ok(Frame::Underload { echo: None }),
        "OK!" => return Ok(Frame::Done { echo: None }),
        _ => {}
    }
    if text.len() < VALUE_WIDTH + 2 || !text.is_char_boundary(VALUE_WIDTH) {
        return Err(FrameError::new("too short for an Ohaus weight line"));
    }
    let (field, rest) = text.split_at(VALUE_WIDTH);
    let value_str = field.trim_start_matches(' ');
    if value_str.is_empty() || value_str.contains(' ') || value_str.starts_with('+') {
        return Err(FrameError::new(format!(
            "{field:?} is not a right-justified weight"
        )));
    }
    let (value, decimals) = parse_decimal(value_str)?;
    let rest = rest
        .strip_prefix(' ')
        .ok_or_else(|| FrameError::new("no space after the weight"))?;
    let mut tokens = rest.split(' ').filter(|t| !t.is_empty());
    let unit = tokens.next().ok_or_else(|| FrameError::new("no unit"))?;
    // Units are short symbols (g, mg, ct, ozt, dwt); a longer run is not a unit.
    if rest.starts_with(' ')
        || unit.len() > MAX_UNIT
        || !unit
            .bytes()
            .all(|b| b.is_ascii_alphabetic() || b == b'/' || b == b'%')
    {
        return Err(FrameError::new(format!("{unit:?} is not a unit")));
    }
    let mut stable = true;
    let mut legend = None;
    for t in tokens {
        match t {
            "?" if stable && legend.is_none() => stable = false,
            "NET" | "N" | "G" | "GROSS" | "T" | "TARE" if legend.is_none() => legend = Some(t),
            other => {
                return Err(FrameError::new(format!(
                    "unexpected {other:?} after the unit"
                )))
            }
        }
    }
    if matches!(legend, Some("T" | "TARE")) {
        // A printed tare value is not the reading on the pan.
        return Ok(Frame::Status {
            text: text.trim().to_string(),
        });
    }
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

/// `"     12.73 g    ?"` (unstable) or `"      0.00 g     "` (stable), with an optional legend.
pub fn format_weight(
    value: f64,
    decimals: u8,
    unit: &str,
    stable: bool,
    legend: Option<&str>,
) -> String {
    let flag = if stable { ' ' } else { '?' };
    let legend = legend.map(|l| format!(" {l}")).unwrap_or_default();
    format!(
        "{:>VALUE_WIDTH$} {unit:<UNIT_FIELD$}{flag}{legend}\r\n",
        fmt_decimal(value, decimals)
    )
}
