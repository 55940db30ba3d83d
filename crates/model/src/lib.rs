//! Plain data shared by every tintlab stage (docs/architecture.md, "File formats"): the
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

/// The thinnest sample tintlab models, mm. Thinner slabs are outside the reflectance tables
/// and the diffusion model, and a "thickness" of 0.001 is almost always 1 mm typed in metres.
pub const MIN_THICKNESS_MM: f64 = 0.05;

/// Check a sample thickness in mm (finite, at least [`MIN_THICKNESS_MM`]); the error says what
/// to do and is prefixed by the caller with where the value came from.
pub fn check_thickness_mm(d: f64) -> Result<(), String> {
    if !d.is_finite() || d <= 0.0 {
        return Err(format!(
            "thickness {d} mm: the thickness must be > 0 mm (or semi-infinite for a very thick sample)"
        ));
    }
    if d < MIN_THICKNESS_MM {
        return Err(format!(
            "thickness {d} mm is below the thinnest sample tintlab models ({MIN_THICKNESS_MM} mm); give the thickness in mm (1 mm is 1, not 0.001)"
        ));
    }
    Ok(())
}

/// The largest JSON input read (pigment sets, recipes, rules, plans), bytes.
pub const MAX_JSON_FILE_BYTES: u64 = 64 * 1024 * 1024;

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
    // A FIFO or device would block or never end: refused before it is opened.
    tintlab_files::check_size(path, MAX_JSON_FILE_BYTES, "a JSON file")
        .map_err(|e| ModelError::Invalid(e.to_string()))?;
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
