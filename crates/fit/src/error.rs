//! Typed errors of the fitting crate: every message says what was wrong and what to do.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum FitError {
    /// The input (target, pigment set, database, option) cannot be used as it is.
    #[error("{0}")]
    Invalid(String),
    /// A forward-model evaluation failed (parameters outside the model's domain).
    #[error("forward model: {0}")]
    Model(String),
    /// An optimisation could not produce a usable result.
    #[error("optimisation failed: {0}")]
    Solver(String),
    #[error("cannot read or write {path}: {message}")]
    File { path: String, message: String },
}

impl From<tintlab_optics::OpticsError> for FitError {
    fn from(e: tintlab_optics::OpticsError) -> Self {
        FitError::Model(e.to_string())
    }
}

impl From<tintlab_measure::MeasureError> for FitError {
    fn from(e: tintlab_measure::MeasureError) -> Self {
        FitError::Invalid(e.to_string())
    }
}

impl From<tintlab_model::ModelError> for FitError {
    fn from(e: tintlab_model::ModelError) -> Self {
        FitError::Invalid(e.to_string())
    }
}

pub type Result<T> = std::result::Result<T, FitError>;
