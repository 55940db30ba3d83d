//! tintlab's colour pipeline (paper section 8.1): five per-band reflectances -> a reflectance
//! spectrum (eigen-spectra basis) -> CIE XYZ -> CIELab and sRGB, plus the CIEDE2000 difference.
//!
//! The editor plugs the optical forward model in at one point: whatever produces the
//! five band reflectances (in [`tintlab_model::BANDS`] order) hands them to
//! [`ColorPipeline::lab_from_bands`] or [`ColorPipeline::color_from_bands`].
//!
//! All spectral data live on one grid, 380-780 nm every 5 nm ([`grid`]); the CIE tables and the
//! default reflectance basis are embedded from `data/color/` at compile time.

pub mod bands;
pub mod basis;
pub mod colorimetry;
pub mod csv_spectra;
pub mod difference;
pub mod grid;
pub mod pipeline;
pub mod reconstruct;
pub mod srgb;
pub mod tables;

pub use bands::LedBands;
pub use basis::ReflectanceBasis;
pub use colorimetry::{lab_to_xyz, xyz_to_lab, Colorimeter, Lab, Xyz};
pub use csv_spectra::{read_spectra_csv, NamedSpectrum, ReflectanceScale};
pub use difference::{delta_e2000, delta_e76};
pub use grid::{Spectrum, N_SAMPLES, START_NM, STEP_NM};
pub use pipeline::{ColorPipeline, ColorResult};
pub use reconstruct::{Reconstruction, SpectralReconstructor};
pub use srgb::Srgb;
pub use tables::{Illuminant, Observer};

use thiserror::Error;

/// Everything that can go wrong in the colour crate; each message says what to fix.
#[derive(Debug, Error)]
pub enum ColorError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{what} is not valid JSON: {source}")]
    Json {
        what: String,
        source: serde_json::Error,
    },
    #[error("unknown illuminant {0:?}: use D65, D50, A or a blackbody temperature such as 4700K (or blackbody:4700)")]
    UnknownIlluminant(String),
    #[error("blackbody temperature {0} K is outside 500-25000 K")]
    BlackbodyTemperature(f64),
    #[error("unknown observer {0:?}: use 2 (CIE 1931 2-degree) or 10 (CIE 1964 10-degree)")]
    UnknownObserver(String),
    #[error("band file: {0}")]
    Bands(String),
    #[error("reflectance basis: {0}")]
    Basis(String),
    #[error("spectra CSV {source_name}, line {line}: {message}")]
    Csv {
        source_name: String,
        line: u64,
        message: String,
    },
    #[error("band value {index} ({band}) is {value}: band reflectances must be finite numbers (fractions, typically 0-1)")]
    BandValue {
        index: usize,
        band: &'static str,
        value: f64,
    },
    #[error("{0}")]
    Invalid(String),
}
