//! Typed errors of the optics core: every bad parameter is named with its value.

use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum OpticsError {
    /// A parameter outside its physical range (albedo outside [0, 1], negative thickness, NaN...).
    #[error("{name} = {value} is invalid: {expected}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        expected: &'static str,
    },
    /// Anything else the caller can act on, with a message that says what to do.
    #[error("{0}")]
    Other(String),
}

/// Check that `value` is finite and within `[lo, hi]`.
pub fn check_range(
    name: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    expected: &'static str,
) -> Result<f64, OpticsError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(value)
    } else {
        Err(OpticsError::InvalidParameter {
            name,
            value,
            expected,
        })
    }
}
