//! Plain data shared by every tintlab stage (architecture.md, "Shared file formats"): the
//! wavelength bands, pigment sets (per-band reduced scattering and absorption per unit mass
//! fraction) and recipes (mass fractions of the final cured part). Validation lives with the
//! types so that every reader of these files refuses the same bad input.

pub mod band;
pub mod pigments;
pub mod recipe;

pub use band::{Band, BANDS};
pub use pigments::{MixCoefficients, PigmentCoefficients, PigmentSet};
pub use recipe::Recipe;

use thiserror::Error;

#[derive(Debug, Error)]
pub enum ModelError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path} is not valid JSON for a {what}: {source}")]
    Json {
        path: String,
        what: &'static str,
        source: serde_json::Error,
    },
    #[error("{0}")]
    Invalid(String),
}

/// Read and parse a JSON file, naming the file in every error.
pub fn read_json<T: serde::de::DeserializeOwned>(
    path: &std::path::Path,
    what: &'static str,
) -> Result<T, ModelError> {
    let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse_json(&text, &path.display().to_string(), what)
}

/// Parse JSON text that came from `origin` (a path, or "embedded"), naming it in every error.
pub fn parse_json<T: serde::de::DeserializeOwned>(
    text: &str,
    origin: &str,
    what: &'static str,
) -> Result<T, ModelError> {
    serde_json::from_str(text).map_err(|source| ModelError::Json {
        path: origin.to_string(),
        what,
        source,
    })
}
