//! tintlab's measurements (paper sections 5 and 6.2): the [`Measurement`] model and its JSON
//! file, the import of device captures (HDR OpenEXR or exposure stacks, eq. 6 reflectance with
//! reference-patch drift correction, scanline profiles), the fit range of a profile, plain-file
//! imports (CSV profiles, spectrophotometer reflectance), and a device simulator that renders
//! the capture folder a real device would give.
//!
//! Part of the numerical core: no UI, database or serial dependencies.

// `!(x > 0.0)` is how this crate refuses NaN along with the out-of-range values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod bands;
pub mod capture;
pub mod error;
pub mod fit_range;
pub mod hdr;
pub mod image;
pub mod import;
pub mod limits;
pub mod manifest;
pub mod measurement;
pub mod plain;
pub mod simulate;
pub mod simulate_mc;
pub mod simulate_qd;

pub use error::{MeasureError, Result};
pub use fit_range::{auto_fit_range, FitRange, FitRangeOptions, FitRangeSource};
pub use import::{import_path, ImportReport, ImportRequest};
pub use measurement::{
    BandMeasurement, Measurement, Profile, Provenance, Quality, QualityFlag, ReflectanceConvention,
    SourceFile,
};
