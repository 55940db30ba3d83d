//! tintlab-fit: from measurements to pigments and recipes (paper sections 6 and 7).
//!
//! - [`distance`]: the appearance distance F of eq. 7 with the profile metric E of eq. 9;
//! - [`forward`]: the forward model behind a trait ([`forward::QdWithTable`] is the paper's);
//!   [`mc_profile`]: the Monte Carlo profile table model; [`source`]: the fibre source;
//! - [`bounded_lm`]: Levenberg-Marquardt with real bounds (active set + projection);
//! - [`sample_fit`]: one band of one material (section 6.2) and the confidences z of eq. 10;
//! - [`mixture`]: the least-squares problems of eq. 13-15 (pigments) and eq. 14 (recipes);
//! - [`pigment_fit`]: global pigment parameters (section 6.3);
//! - [`recipe`]: recipe optimisation with real bounds and the gamut report (section 6.4);
//! - [`local`]: local refinement (section 7);
//! - [`fixed`]: eq. 14 with some amounts already poured (re-optimisation at the bench);
//! - [`database`], [`dilution_db`], [`synth`]: measurement databases, the synthetic dilution
//!   design of section 6.1, synthetic measurements (Monte Carlo or model);
//! - [`validation`]: the benchmark of section 10.1; [`reference`]: solver reference problems.
//!
//! Lengths in mm, coefficients in 1/mm (reduced), concentrations are mass fractions.

pub mod bounded_lm;
pub mod correct;
pub mod database;
pub mod dilution_db;
pub mod distance;
pub mod error;
pub mod fixed;
pub mod forward;
pub mod local;
pub mod mc_profile;
pub mod mixture;
pub mod pigment_fit;
pub mod recipe;
pub mod reference;
pub mod sample_fit;
pub mod source;
pub mod synth;
pub mod validation;

pub use error::{FitError, Result};
