//! The simulator's ground truth from the Monte Carlo of `tintlab-optics`: per band, the device
//! reflectance rho (eq. 6) from the 45-degree source and the radial profile R_d(r) from a normal
//! pencil beam (the fibre in contact, treated as a point at its centre; the 1 mm fibre disk is
//! not convolved yet).

use std::collections::BTreeMap;

use tintlab_model::BANDS;
use tintlab_optics::monte_carlo::{simulate, ProfileGrid, Settings, Slab, Source};

use crate::error::{MeasureError, Result};
use crate::simulate::{BandTruth, RadialTable, SampleTruth};

/// Monte Carlo effort for one simulated sample.
#[derive(Debug, Clone, Copy)]
pub struct McSettings {
    /// Photon packets for each band's profile run (normal pencil beam).
    pub profile_photons: u64,
    /// Photon packets for each band's device-reflectance run (45-degree source).
    pub device_photons: u64,
    /// Radial bin width and extent of the profile, mm.
    pub dr_mm: f64,
    pub r_max_mm: f64,
    pub seed: u64,
}

impl Default for McSettings {
    fn default() -> Self {
        McSettings { profile_photons: 400_000, device_photons: 200_000, dr_mm: 0.05, r_max_mm: 25.0, seed: 1 }
    }
}

/// Reduced optical parameters of one band.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandParams {
    pub albedo: f64,
    pub sigma_t_per_mm: f64,
}

/// Simulate every band of a slab (thickness `None` = semi-infinite) in silicone of index `eta`.
pub fn sample_from_monte_carlo(name: &str, params: &[BandParams; 5], thickness_mm: Option<f64>, eta: f64, mc: &McSettings) -> Result<SampleTruth> {
    if let Some(d) = thickness_mm {
        if !(d.is_finite() && d > 0.0) {
            return Err(MeasureError::Invalid(format!("thickness {d} mm: give a positive thickness, or inf for semi-infinite")));
        }
    }
    if mc.profile_photons == 0 || mc.device_photons == 0 {
        return Err(MeasureError::Invalid("photons = 0: simulate at least one photon packet per run".into()));
    }
    let mut bands = BTreeMap::new();
    for band in BANDS {
        let p = params[band.index()];
        let slab = Slab::new(p.albedo, p.sigma_t_per_mm, thickness_mm.unwrap_or(f64::INFINITY)).with_n_slab(eta);
        slab.validate().map_err(|e| MeasureError::Invalid(format!("band {band}: {e}")))?;
        let seed = mc.seed.wrapping_mul(31).wrapping_add(band.index() as u64);
        let mut s = Settings::new(mc.profile_photons, seed);
        s.profile = Some(ProfileGrid { dr_mm: mc.dr_mm, r_max_mm: mc.r_max_mm });
        let prof = simulate(&slab, Source::NormalPencil, &s)?;
        let dev = simulate(&slab, Source::Device45, &Settings::new(mc.device_photons, seed ^ 0xD3E1_CE45))?;
        let rp = prof.profile.ok_or_else(|| MeasureError::Invalid("the Monte Carlo returned no profile".into()))?;
        let d = dev.device.ok_or_else(|| MeasureError::Invalid("the Monte Carlo returned no device reflectance".into()))?;
        bands.insert(
            band,
            BandTruth {
                reflectance: d.reflectance.value,
                reflectance_std_error: Some(d.reflectance.std_error),
                profile: RadialTable::new(rp.r_mm, rp.value_per_mm2)?,
                albedo: Some(p.albedo),
                sigma_t_per_mm: Some(p.sigma_t_per_mm),
            },
        );
    }
    Ok(SampleTruth {
        name: name.to_string(),
        thickness_mm,
        eta,
        bands,
        source: format!(
            "tintlab-optics Monte Carlo (simulator version {}): profile {} photons/band (normal pencil beam, dr {} mm), device rho {} photons/band, seed {}",
            tintlab_optics::monte_carlo::SIMULATOR_VERSION,
            mc.profile_photons,
            mc.dr_mm,
            mc.device_photons,
            mc.seed
        ),
    })
}

/// The per-band parameters of a mixture (for `simulate capture --recipe --pigments`).
pub fn params_from_mix(mix: &tintlab_model::MixCoefficients) -> Result<[BandParams; 5]> {
    if mix.sigma_s.len() != 5 {
        return Err(MeasureError::Invalid(format!("the pigment set has {} bands; the device has five", mix.sigma_s.len())));
    }
    let mut out = [BandParams { albedo: 0.0, sigma_t_per_mm: 0.0 }; 5];
    for b in BANDS {
        out[b.index()] = BandParams { albedo: mix.albedo(b.index()), sigma_t_per_mm: mix.sigma_t(b.index()) };
    }
    Ok(out)
}
