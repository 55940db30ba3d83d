//! The simulator's ground truth from the Monte Carlo of `tintlab-optics`: per band, the device
//! reflectance rho (eq. 6) from the 45-degree source and the radial profile from the normal
//! source of the device's fibre in contact.
//!
//! The fibre is simulated as what it is, a disk source: photon packets enter uniformly over a
//! disk of `fibre_diameter_mm` (the Monte Carlo's `source_disk_diameter_mm`) and the profile is
//! tallied about its centre. This costs nothing over the pencil beam and, unlike convolving a
//! binned pencil profile, involves neither the ring-weight quadrature the fitting side uses nor a
//! smoothed table near the source, so a capture fitted through the fitter's fibre model is an
//! independent check of that model. `fibre_diameter_mm = 0` gives the pencil beam.

use std::collections::BTreeMap;

use tintlab_model::BANDS;
use tintlab_optics::monte_carlo::{simulate, ProfileGrid, Settings, Slab, Source};

use crate::fit_range::line_fit;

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
    /// Diameter of the disk the profile run's photons enter through, mm (the device's fibre,
    /// 1 mm; 0 = pencil beam).
    pub fibre_diameter_mm: f64,
}

impl Default for McSettings {
    fn default() -> Self {
        McSettings {
            profile_photons: 400_000,
            device_photons: 200_000,
            dr_mm: 0.05,
            r_max_mm: 25.0,
            seed: 1,
            fibre_diameter_mm: crate::manifest::DEVICE_FIBRE_DIAMETER_MM,
        }
    }
}

/// Reduced optical parameters of one band.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandParams {
    pub albedo: f64,
    pub sigma_t_per_mm: f64,
}

/// Simulate every band of a slab (thickness `None` = semi-infinite) in silicone of index `eta`.
pub fn sample_from_monte_carlo(
    name: &str,
    params: &[BandParams; 5],
    thickness_mm: Option<f64>,
    eta: f64,
    mc: &McSettings,
) -> Result<SampleTruth> {
    if let Some(d) = thickness_mm {
        if !(d.is_finite() && d > 0.0) {
            return Err(MeasureError::Invalid(format!(
                "thickness {d} mm: give a positive thickness, or inf for semi-infinite"
            )));
        }
    }
    if !(mc.fibre_diameter_mm.is_finite()
        && (0.0..=crate::manifest::MAX_FIBRE_DIAMETER_MM).contains(&mc.fibre_diameter_mm))
    {
        return Err(MeasureError::Invalid(format!(
            "fibre diameter {} mm: give the fibre's diameter in mm (the device's: {} mm; 0 = pencil beam, at most {} mm)",
            mc.fibre_diameter_mm,
            crate::manifest::DEVICE_FIBRE_DIAMETER_MM,
            crate::manifest::MAX_FIBRE_DIAMETER_MM
        )));
    }
    if mc.profile_photons == 0 || mc.device_photons == 0 {
        return Err(MeasureError::Invalid(
            "photons = 0: simulate at least one photon packet per run".into(),
        ));
    }
    let mut bands = BTreeMap::new();
    for band in BANDS {
        let p = params[band.index()];
        let slab = Slab::new(
            p.albedo,
            p.sigma_t_per_mm,
            thickness_mm.unwrap_or(f64::INFINITY),
        )
        .with_n_slab(eta);
        slab.validate()
            .map_err(|e| MeasureError::Invalid(format!("band {band}: {e}")))?;
        let seed = mc.seed.wrapping_mul(31).wrapping_add(band.index() as u64);
        let mut s = Settings::new(mc.profile_photons, seed);
        s.profile = Some(ProfileGrid {
            dr_mm: mc.dr_mm,
            r_max_mm: mc.r_max_mm,
        });
        s.source_disk_diameter_mm = (mc.fibre_diameter_mm > 0.0).then_some(mc.fibre_diameter_mm);
        let prof = simulate(&slab, Source::NormalPencil, &s)?;
        let dev = simulate(
            &slab,
            Source::Device45,
            &Settings::new(mc.device_photons, seed ^ 0xD3E1_CE45),
        )?;
        let rp = prof
            .profile
            .ok_or_else(|| MeasureError::Invalid("the Monte Carlo returned no profile".into()))?;
        let d = dev.device.ok_or_else(|| {
            MeasureError::Invalid("the Monte Carlo returned no device reflectance".into())
        })?;
        bands.insert(
            band,
            BandTruth {
                reflectance: d.reflectance.value,
                reflectance_std_error: Some(d.reflectance.std_error),
                profile: smooth_profile(
                    &rp.r_mm,
                    &rp.value_per_mm2,
                    &rp.std_error_per_mm2,
                    rp.dr_mm,
                    &SmoothOptions::default(),
                )?,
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
        profile_source_diameter_mm: mc.fibre_diameter_mm,
        source: format!(
            "tintlab-optics Monte Carlo (simulator version {}): profile {} photons/band ({}, dr {} mm, bins merged to 2 % standard error, tail extended along its asymptote), device rho {} photons/band, seed {}",
            tintlab_optics::monte_carlo::SIMULATOR_VERSION,
            mc.profile_photons,
            if mc.fibre_diameter_mm > 0.0 {
                format!("normal incidence through a {} mm fibre disk", mc.fibre_diameter_mm)
            } else {
                "normal pencil beam".to_string()
            },
            mc.dr_mm,
            mc.device_photons,
            mc.seed
        ),
    })
}

/// The per-band parameters of a mixture (for `simulate capture --recipe --pigments`).
pub fn params_from_mix(mix: &tintlab_model::MixCoefficients) -> Result<[BandParams; 5]> {
    if mix.sigma_s.len() != 5 {
        return Err(MeasureError::Invalid(format!(
            "the pigment set has {} bands; the device has five",
            mix.sigma_s.len()
        )));
    }
    let mut out = [BandParams {
        albedo: 0.0,
        sigma_t_per_mm: 0.0,
    }; 5];
    for b in BANDS {
        out[b.index()] = BandParams {
            albedo: mix.albedo(b.index()),
            sigma_t_per_mm: mix.sigma_t(b.index()),
        };
    }
    Ok(out)
}

/// How the Monte Carlo profile is turned into a smooth table.
#[derive(Debug, Clone, Copy)]
pub struct SmoothOptions {
    /// Neighbouring bins are merged until their mean has this relative standard error.
    pub target_rel_se: f64,
    /// Widest merged bin, mm.
    pub max_width_mm: f64,
    /// The table ends at the first merged bin noisier than this (relative), even at its widest.
    pub max_rel_se: f64,
}

impl Default for SmoothOptions {
    fn default() -> Self {
        SmoothOptions {
            target_rel_se: 0.02,
            max_width_mm: 0.5,
            max_rel_se: 0.02,
        }
    }
}

/// A smooth table from a binned Monte Carlo profile. A finely binned profile far from the source
/// is mostly Monte Carlo noise, which a simulated camera would faithfully image as bumps no real
/// sample has. So: merge neighbouring annuli (area-weighted, which keeps each merged mean
/// unbiased) until the mean reaches `target_rel_se`; place a node at each merged bin's centre;
/// adjust the node values so the log-linear interpolant's area-weighted mean over every merged bin
/// equals that bin's Monte Carlo mean (this removes the bias of putting a convex profile's mean at
/// its centre); stop where the profile is too noisy, and continue it beyond along the slope of
/// log(r R) of the last millimetre of nodes (eq. 8's asymptote).
pub fn smooth_profile(
    r_mm: &[f64],
    value: &[f64],
    se: &[f64],
    dr_mm: f64,
    opts: &SmoothOptions,
) -> Result<RadialTable> {
    let n = r_mm.len();
    if n < 2 || value.len() != n || se.len() != n {
        return Err(MeasureError::Invalid(
            "the Monte Carlo profile has fewer than two bins".into(),
        ));
    }
    let area: Vec<f64> = r_mm
        .iter()
        .map(|r| 2.0 * std::f64::consts::PI * r * dr_mm)
        .collect();
    let max_bins = ((opts.max_width_mm / dr_mm).round() as usize).max(1);
    // Merged groups [start, end) with their area-weighted mean.
    let mut groups: Vec<(usize, usize, f64)> = Vec::new();
    let mut i = 0;
    while i < n {
        let (mut w, mut a, mut var) = (0.0, 0.0, 0.0);
        let mut j = i;
        let mut ok = false;
        while j < n && j - i < max_bins {
            w += value[j] * area[j];
            var += (se[j] * area[j]).powi(2);
            a += area[j];
            j += 1;
            if w > 0.0 && var.sqrt() / w <= opts.target_rel_se {
                ok = true;
                break;
            }
        }
        if !(ok || (w > 0.0 && var.sqrt() / w <= opts.max_rel_se)) {
            break;
        }
        groups.push((i, j, w / a));
        i = j;
    }
    if groups.len() < 2 {
        return Err(MeasureError::Invalid(
format!(
                "the Monte Carlo profile is too noisy to tabulate (fewer than two {} mm bins reach {} % standard error); simulate more photons (--photons)",
                opts.max_width_mm,
                opts.max_rel_se * 100.0
            ),
        ));
    }
    let centre = |g: &(usize, usize, f64)| 0.5 * (r_mm[g.0] + r_mm[g.1 - 1]);
    let nodes_r: Vec<f64> = groups.iter().map(centre).collect();
    let mut table = RadialTable::new(nodes_r, groups.iter().map(|g| g.2).collect())?;
    for _ in 0..20 {
        // The last merged bin reaches past its node: extrapolate there as beyond the table.
        table.tail_slope_per_mm = Some(tail_slope(&table));
        let mut worst: f64 = 0.0;
        for (k, g) in groups.iter().enumerate() {
            let (mut p, mut a) = (0.0, 0.0);
            for j in g.0..g.1 {
                p += table.eval(r_mm[j]) * area[j];
                a += area[j];
            }
            let ratio = g.2 / (p / a);
            worst = worst.max((ratio - 1.0).abs());
            table.value[k] *= ratio;
        }
        if worst < 1e-6 {
            break;
        }
    }
    table.tail_slope_per_mm = Some(tail_slope(&table));
    Ok(table)
}

/// Slope of log(r R) over the last two millimetres of nodes (at least three), kept <= -0.01/mm
/// since a profile cannot grow with r far from its source.
fn tail_slope(table: &RadialTable) -> f64 {
    let n = table.r_mm.len();
    let last = table.r_mm[n - 1];
    let tail: Vec<usize> = (0..n).filter(|&k| table.r_mm[k] >= last - 2.0).collect();
    let tail = if tail.len() >= 3 {
        tail
    } else {
        (n.saturating_sub(3)..n).collect()
    };
    let x: Vec<f64> = tail.iter().map(|&k| table.r_mm[k]).collect();
    let y: Vec<f64> = tail
        .iter()
        .map(|&k| (table.r_mm[k] * table.value[k]).ln())
        .collect();
    let (_, slope) = line_fit(&x, &y, &vec![1.0; x.len()]);
    if slope.is_finite() {
        slope.min(-0.01)
    } else {
        -0.01
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn smoothing_recovers_a_noisy_asymptote() {
        // Bins of R = exp(-2 r) / r with noise like a Monte Carlo run's (relative error growing
        // as the counts per annulus fall); the table must follow the truth within ~2 %.
        let dr = 0.05;
        let truth = |r: f64| (-2.0 * r).exp() / r;
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        let (mut r, mut v, mut se) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..300 {
            let c = (i as f64 + 0.5) * dr;
            // Exact bin mean of the truth over the annulus (fine quadrature).
            let m: f64 = (0..50)
                .map(|k| {
                    let x = i as f64 * dr + (k as f64 + 0.5) * dr / 50.0;
                    truth(x) * x
                })
                .sum::<f64>()
                / (0..50)
                    .map(|k| i as f64 * dr + (k as f64 + 0.5) * dr / 50.0)
                    .sum::<f64>();
            let rel = 0.002 * (c * 2.0).exp().sqrt();
            let noise: f64 = (0..12).map(|_| rng.random::<f64>()).sum::<f64>() - 6.0;
            r.push(c);
            v.push((m * (1.0 + rel * noise)).max(0.0));
            se.push(m * rel);
        }
        let t = smooth_profile(&r, &v, &se, dr, &SmoothOptions::default()).unwrap();
        // Inside the table (it ends where 0.5 mm bins no longer reach 2 %, here ~3 mm): 3 %.
        // Beyond, the extrapolated asymptote: 10 %.
        for x in [0.9, 1.5, 2.5, 5.0, 8.0] {
            let e = t.eval(x) / truth(x) - 1.0;
            let tol = if x <= t.r_mm[t.r_mm.len() - 1] {
                0.03
            } else {
                0.10
            };
            assert!(e.abs() < tol, "r = {x}: {:+.2} %", e * 100.0);
        }
        // Beyond the reliable table the asymptote's slope (-2 /mm) carries on.
        assert!(
            (t.tail_slope_per_mm.unwrap() + 2.0).abs() < 0.2,
            "{:?}",
            t.tail_slope_per_mm
        );
    }
}
