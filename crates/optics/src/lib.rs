//! tintlab's optics core (paper sections 4 and 6.2).
//!
//! All parameters are *reduced* (isotropic phase function): lengths in mm, coefficients in 1/mm,
//! albedo a' = sigma_s' / sigma_t'. Nothing here does I/O beyond (de)serialising tables, and
//! nothing depends on UI, database or serial crates.

pub mod error;
pub mod fibre;
pub mod fresnel;
pub mod monte_carlo;
pub mod profile_table;
pub mod quantized_diffusion;
pub mod reflectance_table;
pub mod special;

pub use error::OpticsError;
pub use quantized_diffusion::{QdOptions, QdParams, QuantizedDiffusion};
