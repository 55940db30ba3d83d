//! Serial port settings (baud, data bits, parity, stop bits, flow control) with a compact text
//! form such as `9600 8N1 xon`, so defaults per brand read like the manuals and every field can be
//! overridden from the command line.

use std::fmt;
use std::time::Duration;

pub use serialport::{DataBits, FlowControl, Parity, StopBits};

/// How to open the port.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SerialSettings {
    pub baud: u32,
    pub data_bits: DataBits,
    pub parity: Parity,
    pub stop_bits: StopBits,
    pub flow_control: FlowControl,
}

impl SerialSettings {
    /// Parse `BAUD FRAME [FLOW]`: `9600 8N1`, `1200 7O1 rts`, `9600 8N1 xon`. FRAME is data bits
    /// (5-8), parity (N, E, O) and stop bits (1, 2); FLOW is `none`, `xon` (software) or `rts`
    /// (hardware).
    pub fn parse(s: &str) -> Result<Self, String> {
        let mut parts = s.split_whitespace();
        let baud: u32 = parts
            .next()
            .and_then(|b| b.parse().ok())
            .filter(|b| *b > 0)
            .ok_or_else(|| format!("{s:?}: the baud rate must come first, e.g. \"9600 8N1\""))?;
        let frame = parts
            .next()
            .ok_or_else(|| format!("{s:?}: no frame such as 8N1"))?;
        let fb = frame.as_bytes();
        if fb.len() != 3 {
            return Err(format!("{frame:?} is not a frame such as 8N1"));
        }
        let data_bits = parse_data_bits(fb[0] as char)?;
        let parity = parse_parity(fb[1] as char)?;
        let stop_bits = parse_stop_bits(fb[2] as char)?;
        let flow_control = match parts.next() {
            None => FlowControl::None,
            Some(f) => parse_flow(f)?,
        };
        if parts.next().is_some() {
            return Err(format!("{s:?}: unexpected text after the flow control"));
        }
        Ok(SerialSettings {
            baud,
            data_bits,
            parity,
            stop_bits,
            flow_control,
        })
    }
}

pub fn parse_data_bits(c: char) -> Result<DataBits, String> {
    Ok(match c {
        '5' => DataBits::Five,
        '6' => DataBits::Six,
        '7' => DataBits::Seven,
        '8' => DataBits::Eight,
        _ => return Err(format!("data bits {c:?}: use 5, 6, 7 or 8")),
    })
}

pub fn parse_parity(c: char) -> Result<Parity, String> {
    Ok(match c.to_ascii_uppercase() {
        'N' => Parity::None,
        'E' => Parity::Even,
        'O' => Parity::Odd,
        _ => return Err(format!("parity {c:?}: use N (none), E (even) or O (odd)")),
    })
}

pub fn parse_stop_bits(c: char) -> Result<StopBits, String> {
    Ok(match c {
        '1' => StopBits::One,
        '2' => StopBits::Two,
        _ => return Err(format!("stop bits {c:?}: use 1 or 2")),
    })
}

pub fn parse_flow(f: &str) -> Result<FlowControl, String> {
    Ok(match f.to_ascii_lowercase().as_str() {
        "none" | "no" => FlowControl::None,
        "xon" | "xonxoff" | "xon/xoff" | "software" | "sw" => FlowControl::Software,
        "rts" | "rtscts" | "rts/cts" | "hardware" | "hw" => FlowControl::Hardware,
        _ => return Err(format!("flow control {f:?}: use none, xon or rts")),
    })
}

impl fmt::Display for SerialSettings {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let d = match self.data_bits {
            DataBits::Five => 5,
            DataBits::Six => 6,
            DataBits::Seven => 7,
            DataBits::Eight => 8,
        };
        let p = match self.parity {
            Parity::None => 'N',
            Parity::Even => 'E',
            Parity::Odd => 'O',
        };
        let s = match self.stop_bits {
            StopBits::One => 1,
            StopBits::Two => 2,
        };
        write!(f, "{} {d}{p}{s}", self.baud)?;
        match self.flow_control {
            FlowControl::None => Ok(()),
            FlowControl::Software => f.write_str(" xon/xoff"),
            FlowControl::Hardware => f.write_str(" rts/cts"),
        }
    }
}

/// Time limits; every wait tintlab does on a balance is bounded by one of these.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timeouts {
    /// How long to wait for the reply to one command.
    pub reply: Duration,
    /// How long silent commands (SBI/Ohaus/A&D tare and zero) wait for a possible error reply.
    pub ack_window: Duration,
    /// Pause between polls while waiting for a stable reading.
    pub poll_interval: Duration,
    /// How long one reopen attempt after a disconnect may take.
    pub reopen: Duration,
}

impl Default for Timeouts {
    fn default() -> Self {
        Timeouts {
            reply: Duration::from_millis(1000),
            ack_window: Duration::from_millis(150),
            poll_interval: Duration::from_millis(100),
            reopen: Duration::from_millis(2000),
        }
    }
}
