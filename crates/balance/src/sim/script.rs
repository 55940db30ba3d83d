//! The simulator's script format: one step per line, `#` starts a comment. Durations take `ms`
//! or `s` (`500ms`, `2s`, `1.5s`), masses are grams (`12.5` or `12.5g`).
//!
//! ```text
//! wait 2s              # let time pass
//! add 50g              # place a mass at once (settles over the settle time)
//! remove 10g
//! set 100g             # the load on the pan
//! pour 12.5g 3s        # pour evenly over 3 s, then settle
//! tare                 # press the tare key
//! zero                 # press the zero key
//! drift 0.002          # drift, grams per second
//! noise 1              # noise at the last digit, digits
//! unstable 10s         # a draught: no stable reading for 10 s
//! overload 3s
//! underload 3s
//! unit ct              # switch the display unit (g, mg, kg, ct, oz, ozt, lb, dwt)
//! garbage ~#S S 1x.3 g # replace the next reply by this text
//! line I4 A "123"      # send a line unasked
//! error                # answer the next command with the protocol's error reply
//! silent 2s            # answer nothing for 2 s
//! disconnect 2s        # pull the cable for 2 s (the port comes back under the same name)
//! powerup              # send the power-up identification (MT-SICS)
//! stream on            # start (or `off`: stop) continuous printing
//! ```

use std::time::Duration;

use super::{Fault, SimHandle};

/// One step of a script.
#[derive(Debug, Clone, PartialEq)]
pub enum ScriptStep {
    Wait(Duration),
    Add(f64),
    SetLoad(f64),
    Pour(f64, Duration),
    Tare,
    Zero,
    Drift(f64),
    Noise(f64),
    Fault(Fault),
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("script line {line}: {message}")]
pub struct ScriptError {
    pub line: usize,
    pub message: String,
}

pub fn parse_duration(s: &str) -> Result<Duration, String> {
    let (num, scale) = if let Some(n) = s.strip_suffix("ms") {
        (n, 1e-3)
    } else if let Some(n) = s.strip_suffix('s') {
        (n, 1.0)
    } else {
        return Err(format!("{s:?} is not a duration: write 500ms or 2s"));
    };
    let v: f64 = num
        .parse()
        .map_err(|_| format!("{s:?} is not a duration: write 500ms or 2s"))?;
    if !v.is_finite() || v < 0.0 || v * scale > 86_400.0 {
        return Err(format!("{s:?}: durations run from 0 to one day"));
    }
    Ok(Duration::from_secs_f64(v * scale))
}

fn parse_grams(s: &str) -> Result<f64, String> {
    let n = s.strip_suffix('g').unwrap_or(s);
    let v: f64 = n
        .parse()
        .map_err(|_| format!("{s:?} is not a mass in grams"))?;
    if !v.is_finite() || v.abs() > 1e6 {
        return Err(format!("{s:?}: masses must be finite and below a tonne"));
    }
    Ok(v)
}

fn parse_number(s: &str) -> Result<f64, String> {
    s.parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| format!("{s:?} is not a number"))
}

pub fn parse_script(text: &str) -> Result<Vec<ScriptStep>, ScriptError> {
    let mut steps = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        // `garbage` and `line` take the rest verbatim, '#' included.
        let verbatim = raw.trim_start();
        if line.is_empty() {
            continue;
        }
        let (word, rest) = line
            .split_once(char::is_whitespace)
            .map(|(w, r)| (w, r.trim()))
            .unwrap_or((line, ""));
        let args: Vec<&str> = rest.split_whitespace().collect();
        let err = |m: String| ScriptError {
            line: i + 1,
            message: m,
        };
        let one = |what: &str| -> Result<&str, ScriptError> {
            match args.as_slice() {
                [a] => Ok(*a),
                _ => Err(err(format!("`{word}` takes one {what}"))),
            }
        };
        let step = match word {
            "wait" => ScriptStep::Wait(parse_duration(one("duration")?).map_err(err)?),
            "add" => ScriptStep::Add(parse_grams(one("mass")?).map_err(err)?),
            "remove" => ScriptStep::Add(-parse_grams(one("mass")?).map_err(err)?),
            "set" => ScriptStep::SetLoad(parse_grams(one("mass")?).map_err(err)?),
            "pour" => match args.as_slice() {
                [m, d] => ScriptStep::Pour(
                    parse_grams(m).map_err(err)?,
                    parse_duration(d).map_err(err)?,
                ),
                _ => {
                    return Err(err(
                        "`pour` takes a mass and a duration: pour 12.5g 3s".into()
                    ))
                }
            },
            "tare" => ScriptStep::Tare,
            "zero" => ScriptStep::Zero,
            "drift" => ScriptStep::Drift(parse_number(one("rate in g/s")?).map_err(err)?),
            "noise" => ScriptStep::Noise(parse_number(one("number of digits")?).map_err(err)?),
            "unstable" => ScriptStep::Fault(Fault::Unstable(
                parse_duration(one("duration")?).map_err(err)?,
            )),
            "overload" => ScriptStep::Fault(Fault::Overload(
                parse_duration(one("duration")?).map_err(err)?,
            )),
            "underload" => ScriptStep::Fault(Fault::Underload(
                parse_duration(one("duration")?).map_err(err)?,
            )),
            "silent" => ScriptStep::Fault(Fault::Silent(
                parse_duration(one("duration")?).map_err(err)?,
            )),
            "disconnect" => ScriptStep::Fault(Fault::Disconnect(
                parse_duration(one("duration")?).map_err(err)?,
            )),
            "unit" => {
                let u = one("unit")?;
                if !u.bytes().all(|b| b.is_ascii_alphabetic()) || u.len() > 3 {
                    return Err(err(format!("{u:?} is not a unit symbol")));
                }
                ScriptStep::Fault(Fault::Unit(u.to_string()))
            }
            "garbage" => {
                let t = verbatim.strip_prefix("garbage").unwrap_or("").trim();
                let t = if t.is_empty() { "~#%S S 1x.3.4 g" } else { t };
                ScriptStep::Fault(Fault::Garbage(t.as_bytes().to_vec()))
            }
            "line" => {
                let t = verbatim.strip_prefix("line").unwrap_or("").trim();
                ScriptStep::Fault(Fault::Unsolicited(t.to_string()))
            }
            "error" => ScriptStep::Fault(Fault::ErrorReply),
            "powerup" => ScriptStep::Fault(Fault::PowerUp),
            "stream" => match one("on or off")? {
                "on" => ScriptStep::Fault(Fault::Stream(true)),
                "off" => ScriptStep::Fault(Fault::Stream(false)),
                o => return Err(err(format!("`stream` takes on or off, not {o:?}"))),
            },
            other => {
                return Err(err(format!(
                    "unknown step {other:?} (see the script format in docs/guide.md, The balance simulator)"
                )))
            }
        };
        steps.push(step);
    }
    Ok(steps)
}

/// Why a script file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ScriptFileError {
    #[error("cannot read the script: {0}")]
    Io(#[from] std::io::Error),
    #[error(transparent)]
    Parse(#[from] ScriptError),
}

/// Read and parse a script file.
pub fn parse_script_file(path: &std::path::Path) -> Result<Vec<ScriptStep>, ScriptFileError> {
    Ok(parse_script(&std::fs::read_to_string(path)?)?)
}

pub(super) fn apply(h: &SimHandle, step: &ScriptStep) {
    match step {
        ScriptStep::Wait(d) => std::thread::sleep(*d),
        ScriptStep::Add(g) => h.add(*g),
        ScriptStep::SetLoad(g) => h.set_load(*g),
        ScriptStep::Pour(g, d) => h.pour(*g, *d),
        ScriptStep::Tare => h.press_tare(),
        ScriptStep::Zero => h.press_zero(),
        ScriptStep::Drift(r) => h.set_drift(*r),
        ScriptStep::Noise(n) => h.set_noise(*n),
        ScriptStep::Fault(f) => h.inject(f.clone()),
    }
}
