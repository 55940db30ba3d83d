//! tintlab-fit: from measurements to pigments and recipes (paper sections 6 and 7).
//!
//! - [`distance`]: the appearance distance F of eq. 7 with the profile metric E of eq. 9;
//! - [`forward`]: the forward model behind a trait ([`forward::QdWithTable`] is the paper's);
//! - [`bounded_lm`]: Levenberg-Marquardt with real bounds (active set + projection);
//! - [`sample_fit`]: one band of one material (section 6.2) and the confidences z of eq. 10;
//!
//! Lengths in mm, coefficients in 1/mm (reduced), concentrations are mass fractions.

pub mod bounded_lm;
pub mod distance;
pub mod error;
pub mod forward;
pub mod mixture;
pub mod recipe;
pub mod sample_fit;
pub mod synth;

pub use error::{FitError, Result};
