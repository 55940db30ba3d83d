//! Synthetic measurements of slabs with known parameters: "measured" by the Monte Carlo of the
//! optics crate (the truth the paper's section 10.1 validates against), or predicted by a forward
//! model (a model-consistent world, for tests of the fitting machinery itself).
//!
//! A Monte Carlo measurement of one band: the device reflectance rho (eq. 6, 45-degree source)
//! and the radial profile of the normal-incidence fibre (a disk of `fibre_diameter_mm`, or a
//! pencil beam), binned at `dr_mm`, kept from `r_min_mm` (the fibre hides the centre) and turned
//! into point values ([`annulus_to_point`]), with the Monte Carlo standard errors; measurement
//! noise on top:
//! relative Gaussian noise on rho and on each profile value. The fit range is chosen by the
//! measure crate's automatic search (paper Figure 4), as for a real capture. The measure crate's
//! image-level device simulator is not used here (it renders HDR image stacks, far too slow for
//! a database of hundreds of band captures); the noise model stands in for it.

use std::collections::BTreeMap;

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use tintlab_measure::{
    auto_fit_range, BandMeasurement, FitRangeOptions, Measurement, Profile, Provenance, Quality,
    ReflectanceConvention,
};
use tintlab_model::{MixCoefficients, BANDS};
use tintlab_optics::monte_carlo::{simulate, ProfileGrid, Settings, Slab, Source};

use crate::error::{FitError, Result};
use crate::forward::{ForwardModel, SlabBand};

/// How a synthetic band is measured.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MeasureSpec {
    pub reflectance_photons: u64,
    pub profile_photons: u64,
    pub dr_mm: f64,
    pub r_min_mm: f64,
    pub r_max_mm: f64,
    /// Relative standard deviation of the noise added to rho (device noise, not Monte Carlo).
    pub reflectance_noise_rel: f64,
    /// Relative standard deviation of the noise added to each profile value.
    pub profile_noise_rel: f64,
    pub seed: u64,
    /// Convert the Monte Carlo's annulus means to point values at the annulus centres (what a
    /// camera's pixels sample; see [`annulus_to_point`]); `false` keeps the annulus means.
    pub point_values: bool,
    /// Diameter of the fibre that lights the profile capture, mm (the device's: 1 mm); `None`
    /// for a pencil beam at the fibre's centre.
    pub fibre_diameter_mm: Option<f64>,
}

impl Default for MeasureSpec {
    fn default() -> Self {
        MeasureSpec {
            reflectance_photons: 100_000,
            profile_photons: 100_000,
            dr_mm: 0.25,
            r_min_mm: 0.75,
            r_max_mm: 30.0,
            reflectance_noise_rel: 0.001,
            profile_noise_rel: 0.01,
            seed: 1,
            fibre_diameter_mm: Some(crate::source::DEFAULT_FIBRE_DIAMETER_MM),
            point_values: true,
        }
    }
}

fn gauss(rng: &mut Xoshiro256PlusPlus) -> f64 {
    use rand::RngExt;
    // Box-Muller.
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Reflectance and profile of one band by Monte Carlo (noise-free apart from MC noise).
pub struct McBand {
    pub reflectance: f64,
    pub reflectance_std_error: f64,
    pub r_mm: Vec<f64>,
    pub value: Vec<f64>,
    pub std_error: Vec<f64>,
}

/// Run the two Monte Carlo simulations of one band. `seed` keys both runs: two slabs simulated
/// with the same seed share random numbers, so their *difference* is much less noisy.
pub fn mc_band(
    slab: &SlabBand,
    spec: &MeasureSpec,
    seed: u64,
    with_profile: bool,
) -> Result<McBand> {
    let mc_slab = Slab::new(
        slab.albedo,
        slab.sigma_t_per_mm,
        slab.thickness_mm.unwrap_or(f64::INFINITY),
    )
    .with_n_slab(slab.eta);
    let dev = simulate(
        &mc_slab,
        Source::Device45,
        &Settings::new(spec.reflectance_photons, seed),
    )?;
    let device = dev
        .device
        .ok_or_else(|| FitError::Model("the Monte Carlo returned no device reflectance".into()))?;
    let (mut r_mm, mut value, mut std_error) = (Vec::new(), Vec::new(), Vec::new());
    if with_profile {
        let mut s = Settings::new(spec.profile_photons, seed ^ 0x5EED_9A0F);
        s.profile = Some(ProfileGrid {
            dr_mm: spec.dr_mm,
            r_max_mm: spec.r_max_mm,
        });
        // The fibre lights a disk: photons enter uniformly over it (the Monte Carlo itself, not
        // the ring-weight convolution the models use, so the comparison is independent).
        s.source_disk_diameter_mm = spec.fibre_diameter_mm;
        let prof = simulate(&mc_slab, Source::NormalPencil, &s)?;
        let p = prof
            .profile
            .ok_or_else(|| FitError::Model("the Monte Carlo returned no profile".into()))?;
        for i in 0..p.r_mm.len() {
            if p.r_mm[i] >= spec.r_min_mm {
                r_mm.push(p.r_mm[i]);
                value.push(p.value_per_mm2[i]);
                std_error.push(p.std_error_per_mm2[i]);
            }
        }
        if spec.point_values {
            let k = annulus_to_point(&r_mm, &value, &std_error, spec.dr_mm);
            for i in 0..value.len() {
                value[i] /= k[i];
                std_error[i] /= k[i];
            }
        }
    }
    Ok(McBand {
        reflectance: device.reflectance.value,
        reflectance_std_error: device.reflectance.std_error,
        r_mm,
        value,
        std_error,
    })
}

/// Factors K_i = (annulus mean) / (point value at the annulus centre) of a radial profile tallied
/// in annuli [r - h, r + h] (h = dr / 2). With g = ln R expanded to second order about r,
///   mean = int (r + t) R(r + t) dt / (2 h r) = R(r) [1 + h^2 (g' / (3 r) + (g'' + g'^2) / 6)],
/// g' and g'' from a weighted quadratic fit of ln R over the two neighbours on each side (one-
/// sided at the ends). A camera samples points, the Monte Carlo tallies annuli: on a dark
/// sample's steep profile (g' ~ -3 /mm) the difference reaches a few per cent at dr = 0.25 mm and
/// changes along the profile, so it would bias the shape the fit sees.
pub fn annulus_to_point(r_mm: &[f64], value: &[f64], std_error: &[f64], dr_mm: f64) -> Vec<f64> {
    let n = r_mm.len();
    let h2 = 0.25 * dr_mm * dr_mm;
    (0..n)
        .map(|i| {
            let lo = i.saturating_sub(2);
            let hi = (i + 2).min(n - 1);
            // Weighted least squares of ln v = c0 + c1 t + c2 t^2 over the window.
            let (mut a, mut b) = (
                nalgebra::Matrix3::<f64>::zeros(),
                nalgebra::Vector3::zeros(),
            );
            let mut used = 0;
            for j in lo..=hi {
                if value[j].is_nan() || value[j] <= 0.0 {
                    continue;
                }
                let rel = (std_error[j] / value[j]).max(1e-4);
                let w = 1.0 / (rel * rel);
                let t = r_mm[j] - r_mm[i];
                let x = nalgebra::Vector3::new(1.0, t, t * t);
                a += w * x * x.transpose();
                b += w * value[j].ln() * x;
                used += 1;
            }
            if used < 3 {
                return 1.0;
            }
            match a.try_inverse() {
                Some(inv) => {
                    let c = inv * b;
                    let (g1, g2) = (c[1], 2.0 * c[2]);
                    let k = 1.0 + h2 * (g1 / (3.0 * r_mm[i]) + (g2 + g1 * g1) / 6.0);
                    // Beyond +-20 % the expansion is not trustworthy: leave the value alone.
                    if (0.8..=1.2).contains(&k) {
                        k
                    } else {
                        1.0
                    }
                }
                None => 1.0,
            }
        })
        .collect()
}

/// Turn noise-free band data into a measured band: add noise, choose the fit range.
fn measured_band(
    reflectance: f64,
    r_mm: Vec<f64>,
    mut value: Vec<f64>,
    mut std_error: Vec<f64>,
    spec: &MeasureSpec,
    rng: &mut Xoshiro256PlusPlus,
) -> Result<BandMeasurement> {
    let rho = (reflectance * (1.0 + spec.reflectance_noise_rel * gauss(rng))).max(0.0);
    for i in 0..value.len() {
        if spec.profile_noise_rel > 0.0 {
            value[i] *= 1.0 + spec.profile_noise_rel * gauss(rng);
        }
        std_error[i] = (std_error[i].powi(2) + (spec.profile_noise_rel * value[i]).powi(2)).sqrt();
    }
    let profile = Profile {
        r_mm,
        value,
        std_error: Some(std_error),
    };
    profile.validate()?;
    let search = auto_fit_range(&profile, &FitRangeOptions::default())?;
    let mut quality = Quality::default();
    if !search.within_tolerance {
        quality.warn("no straight part of log(r R) within tolerance; the shortest range was kept");
    }
    Ok(BandMeasurement {
        reflectance: rho,
        reflectance_std_error: Some(spec.reflectance_noise_rel * rho),
        profile,
        fit_range: search.range,
        quality,
    })
}

/// Per-band slabs of a mixture.
pub fn slabs_of(mix: &MixCoefficients, thickness_mm: Option<f64>, eta: f64) -> Vec<SlabBand> {
    (0..mix.sigma_s.len())
        .map(|b| SlabBand::from_coefficients(mix.sigma_s[b], mix.sigma_a[b], thickness_mm, eta))
        .collect()
}

/// Measure a mixture by Monte Carlo (all five bands).
pub fn measure_by_mc(name: &str, slabs: &[SlabBand], spec: &MeasureSpec) -> Result<Measurement> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(spec.seed ^ 0xA11C_E5ED);
    let mut bands = BTreeMap::new();
    for (b, band) in BANDS.iter().enumerate() {
        let mc = mc_band(
            &slabs[b],
            spec,
            spec.seed.wrapping_mul(7919).wrapping_add(b as u64),
            true,
        )?;
        let mut m = measured_band(
            mc.reflectance,
            mc.r_mm,
            mc.value,
            mc.std_error,
            spec,
            &mut rng,
        )?;
        m.reflectance_std_error = Some(
            (mc.reflectance_std_error.powi(2)
                + (spec.reflectance_noise_rel * m.reflectance).powi(2))
            .sqrt(),
        );
        bands.insert(*band, m);
    }
    finish(
        name,
        slabs,
        bands,
        format!(
            "Monte Carlo (tintlab-optics), {} + {} photons per band, seed {}",
            spec.reflectance_photons, spec.profile_photons, spec.seed
        ),
    )
}

/// Measure a mixture with a forward model (a model-consistent synthetic world).
pub fn measure_by_model(
    name: &str,
    slabs: &[SlabBand],
    model: &dyn ForwardModel,
    spec: &MeasureSpec,
) -> Result<Measurement> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(spec.seed ^ 0xA11C_E5ED);
    let n = ((spec.r_max_mm - spec.r_min_mm) / spec.dr_mm).floor() as usize + 1;
    let r: Vec<f64> = (0..n)
        .map(|i| spec.r_min_mm + spec.dr_mm * i as f64)
        .collect();
    let mut bands = BTreeMap::new();
    for (b, band) in BANDS.iter().enumerate() {
        let p = model.predict(&slabs[b], ReflectanceConvention::Device45_0, &r)?;
        // Keep the profile down to 1e-6 of its start (a camera's usable dynamic range).
        let floor = p.profile[0] * 1e-6;
        let keep = p.profile.iter().take_while(|v| **v > floor).count().max(3);
        let se = vec![0.0; keep];
        let m = measured_band(
            p.reflectance,
            r[..keep].to_vec(),
            p.profile[..keep].to_vec(),
            se,
            spec,
            &mut rng,
        )?;
        bands.insert(*band, m);
    }
    finish(
        name,
        slabs,
        bands,
        format!("forward model {}, seed {}", model.name(), spec.seed),
    )
}

fn finish(
    name: &str,
    slabs: &[SlabBand],
    bands: BTreeMap<tintlab_model::Band, BandMeasurement>,
    how: String,
) -> Result<Measurement> {
    let m = Measurement {
        format_version: tintlab_measure::measurement::FORMAT_VERSION,
        name: name.to_string(),
        thickness_mm: slabs[0].thickness_mm,
        eta: slabs[0].eta,
        reflectance_convention: ReflectanceConvention::Device45_0,
        bands,
        provenance: Provenance {
            importer: Some(format!("tintlab-fit synthetic: {how}")),
            ..Provenance::default()
        },
    };
    m.validate()?;
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn annulus_means_of_a_known_profile_are_turned_back_into_point_values() {
        // R = exp(-k r) / r: annulus means in closed form via fine numerical quadrature.
        let (k, dr) = (3.0f64, 0.25f64);
        let f = |r: f64| (-k * r).exp() / r;
        let r: Vec<f64> = (0..30).map(|i| 0.875 + dr * i as f64).collect();
        let mean: Vec<f64> = r
            .iter()
            .map(|&c| {
                let n = 2000;
                let (mut num, mut den) = (0.0, 0.0);
                for j in 0..n {
                    let x = c - dr / 2.0 + dr * (j as f64 + 0.5) / n as f64;
                    num += x * f(x);
                    den += x;
                }
                num / den
            })
            .collect();
        let se: Vec<f64> = mean.iter().map(|v| 0.01 * v).collect();
        let kf = annulus_to_point(&r, &mean, &se, dr);
        for i in 0..r.len() {
            let raw = mean[i] / f(r[i]) - 1.0;
            let fixed = mean[i] / kf[i] / f(r[i]) - 1.0;
            assert!(raw.abs() > 0.01, "the test needs a visible bias: {raw}");
            // 2.4 % before; after: 0.2 % at the first (one-sided) point, < 0.05 % elsewhere.
            let limit = if i == 0 { 2.5e-3 } else { 5e-4 };
            assert!(fixed.abs() < limit, "r {}: {raw} -> {fixed}", r[i]);
        }
    }
}
