//! Everything that can go wrong talking to a balance, one kind per cause, each message saying what
//! to do. A line that does not parse is [`BalanceError::Unparseable`], never a weight.

use std::time::Duration;

use crate::protocol::ProtocolKind;
use crate::reading::Reading;
use crate::settings::SerialSettings;

#[derive(Debug, thiserror::Error)]
pub enum BalanceError {
    #[error("the balance reports an overload (more than its capacity on the pan): remove mass (raw {raw:?})")]
    Overload { raw: String },
    #[error("the balance reports an underload (pan missing or tare too large): check the pan and re-zero (raw {raw:?})")]
    Underload { raw: String },
    #[error("the balance shows {unit:?}, not grams: weighing stopped; switch the balance's display unit back to g (raw {raw:?})")]
    NotGrams { unit: String, raw: String },
    #[error("the balance sent a value without a unit before any gram reading: wait for it to settle, or check its print settings (raw {raw:?})")]
    UnitUnknown { raw: String },
    #[error("the balance answered {command} with the error {code}: {meaning} (raw {raw:?})")]
    ErrorReply {
        command: String,
        code: String,
        meaning: String,
        raw: String,
    },
    #[error("the balance could not carry out {command}: {reason} (raw {raw:?})")]
    Refused {
        command: String,
        reason: String,
        raw: String,
    },
    #[error("unreadable line from the balance, not used as a weight ({reason}): {raw:?}")]
    Unparseable { raw: String, reason: String },
    #[error("no reply to {command} within {} ms on {port} ({protocol}, {settings}): check that the balance is on, in host/computer mode, set to {settings}, and that the cable is connected", waited.as_millis())]
    Timeout {
        command: String,
        waited: Duration,
        port: String,
        protocol: ProtocolKind,
        settings: SerialSettings,
    },
    #[error("no stable reading within {} s{}: the load keeps moving (draught, vibration, a pour in progress); {}", waited.as_secs_f64(), last_text(last), "wait and try again, or widen the stability spread")]
    NotStable {
        waited: Duration,
        last: Option<Box<Reading>>,
    },
    #[error("the balance on {port} is disconnected ({reason}): check the cable; tintlab reopens the port on the next request")]
    Disconnected { port: String, reason: String },
    #[error("cannot open {port} ({settings}): {reason}")]
    Open {
        port: String,
        settings: SerialSettings,
        reason: String,
    },
    #[error("{protocol} has no {command} command")]
    Unsupported {
        protocol: ProtocolKind,
        command: String,
    },
    #[error("no balance answered on {port}. Tried: {}. Check that the balance is on and in host (computer) mode, that its baud rate and frame match one of these (or pass --baud and --protocol), and that the cable is a straight (not null-modem) cable for this balance", tried.iter().map(|a| a.to_string()).collect::<Vec<_>>().join("; "))]
    NoAnswer {
        port: String,
        tried: Vec<ProbeAttempt>,
    },
}

fn last_text(last: &Option<Box<Reading>>) -> String {
    match last {
        Some(r) => format!(" (last reading {:.4} g)", r.grams),
        None => String::new(),
    }
}

impl BalanceError {
    /// Errors after which a poll for a stable reading may simply try again.
    pub fn is_transient(&self) -> bool {
        matches!(
            self,
            BalanceError::Unparseable { .. }
                | BalanceError::UnitUnknown { .. }
                | BalanceError::Refused { .. }
        )
    }
}

/// One protocol-and-settings combination auto-detection tried, and what came back.
#[derive(Debug, Clone)]
pub struct ProbeAttempt {
    pub protocol: ProtocolKind,
    pub settings: SerialSettings,
    pub outcome: String,
}

impl std::fmt::Display for ProbeAttempt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} at {}: {}",
            self.protocol, self.settings, self.outcome
        )
    }
}
