//! Laboratory balances over a serial port.
//!
//! - [`protocol`]: pure frame parsers and formatters for Mettler Toledo MT-SICS (and Kern KCP),
//!   Sartorius SBI, Ohaus and A&D.
//! - [`Balance`] / [`SerialBalance`]: read now, read when stable, tare, zero, identify, with
//!   reply matching, distinct error kinds ([`BalanceError`]) and reconnect after a disconnect.
//! - [`StabilityJudge`]: tintlab's own stability verdict, reported beside the balance's flag.
//! - [`detect`]: `--protocol auto`.
//! - [`sim`]: a simulated balance on a pseudo-terminal, for tests, demos and the bench workflow.

pub mod balance;
pub mod detect;
pub mod error;
pub mod line;
pub mod port;
pub mod protocol;
pub mod reading;
pub mod settings;
pub mod sim;
pub mod stability;

pub use balance::{Balance, BalanceConfig, SerialBalance, StableRule};
pub use detect::{detect, Detection, SettingsOverride};
pub use error::{BalanceError, ProbeAttempt};
pub use protocol::{Command, Frame, FrameError, ProtocolKind, WeightFrame};
pub use reading::{Identity, Reading};
pub use settings::{SerialSettings, Timeouts};
pub use sim::{
    parse_script, parse_script_file, Fault, ScriptStep, SimConfig, SimHandle, SimulatedBalance,
};
pub use stability::{StabilityConfig, StabilityJudge};
