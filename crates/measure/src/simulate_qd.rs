//! The simulator's ground truth from quantized diffusion (paper eq. 1, `tintlab-optics`): per
//! band the pencil-beam profile R_d(r) of the QD model, tabulated finely enough for the device
//! simulator to convolve with its fibre, and a device reflectance the caller supplies (the
//! paper's forward model takes it from the Monte Carlo table, which lives in `tintlab-fit`).
//!
//! A capture made from this truth is a model-consistent world for the QD forward model: fitting
//! it with that model, through the same fibre, must give back the parameters.

use std::collections::BTreeMap;

use tintlab_model::BANDS;
use tintlab_optics::{QdOptions, QdParams, QuantizedDiffusion};

use crate::error::{MeasureError, Result};
use crate::simulate::{BandTruth, RadialTable, SampleTruth};
use crate::simulate_mc::BandParams;

/// Relative spacing of the profile table (log-linear interpolation of a 1/r^2 near field at 1 %
/// steps errs by about 2.5e-5 relative).
const TABLE_RATIO: f64 = 1.01;
/// The table starts here, mm (the device sees nothing closer to a pencil than the fibre edge
/// minus its radius; 0.01 mm is far inside).
const TABLE_R_MIN_MM: f64 = 0.01;

/// A sample whose bands are QD slabs (thickness `None` = semi-infinite) in a medium of index
/// `eta`, with device reflectances `reflectance` (eq. 6 convention, BANDS order), tabulated to
/// `r_max_mm` and continued beyond along the profile's own asymptote.
pub fn sample_from_qd(
    name: &str,
    params: &[BandParams; 5],
    thickness_mm: Option<f64>,
    eta: f64,
    reflectance: &[f64; 5],
    r_max_mm: f64,
    options: QdOptions,
) -> Result<SampleTruth> {
    if !(r_max_mm.is_finite() && r_max_mm > 1.0) {
        return Err(MeasureError::Invalid(format!(
            "r_max_mm = {r_max_mm}: tabulate the QD profile to more than 1 mm"
        )));
    }
    let n = ((r_max_mm / TABLE_R_MIN_MM).ln() / TABLE_RATIO.ln()).ceil() as usize + 1;
    let r: Vec<f64> = (0..n)
        .map(|k| TABLE_R_MIN_MM * TABLE_RATIO.powi(k as i32))
        .collect();
    let mut bands = BTreeMap::new();
    for band in BANDS {
        let p = params[band.index()];
        let qd = QuantizedDiffusion::with_options(
            QdParams {
                albedo: p.albedo,
                sigma_t_per_mm: p.sigma_t_per_mm,
                thickness_mm,
                eta,
            },
            options,
        )
        .map_err(|e| MeasureError::Invalid(format!("band {band}: {e}")))?;
        let value = qd.profile_many(&r);
        if value.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(MeasureError::Invalid(format!(
                "band {band}: the QD profile is not finite and >= 0 (albedo {}, sigma_t {} /mm)",
                p.albedo, p.sigma_t_per_mm
            )));
        }
        // The slope of ln(r R) over the last millimetre continues the profile (eq. 8).
        let last = n - 1;
        let k = r.iter().position(|x| *x >= r[last] - 1.0).unwrap_or(0);
        let slope = if value[k] > 0.0 && value[last] > 0.0 && k < last {
            ((r[last] * value[last]).ln() - (r[k] * value[k]).ln()) / (r[last] - r[k])
        } else {
            -1.0
        };
        let mut profile = RadialTable::new(r.clone(), value)?;
        profile.tail_slope_per_mm = Some(slope.min(-0.01));
        let rho = reflectance[band.index()];
        if !(rho.is_finite() && rho >= 0.0) {
            return Err(MeasureError::Invalid(format!(
                "band {band}: reflectance {rho} is not a valid reflectance"
            )));
        }
        bands.insert(
            band,
            BandTruth {
                reflectance: rho,
                reflectance_std_error: None,
                profile,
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
        profile_source_diameter_mm: 0.0,
        source: format!(
            "quantized diffusion (tintlab-optics, bin ratio {}), pencil-beam profile tabulated at {} % steps from {TABLE_R_MIN_MM} to {r_max_mm} mm; device rho given",
            options.bin_ratio,
            (TABLE_RATIO - 1.0) * 100.0
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_follows_the_qd_profile_between_its_nodes() {
        let p = [BandParams {
            albedo: 0.8,
            sigma_t_per_mm: 3.0,
        }; 5];
        let s = sample_from_qd(
            "q",
            &p,
            Some(2.0),
            1.41,
            &[0.3; 5],
            20.0,
            QdOptions::default(),
        )
        .unwrap();
        let qd = QuantizedDiffusion::new(QdParams {
            albedo: 0.8,
            sigma_t_per_mm: 3.0,
            thickness_mm: Some(2.0),
            eta: 1.41,
        })
        .unwrap();
        let t = &s.bands[&tintlab_model::Band::Green].profile;
        for r in [0.037, 0.41, 0.93, 2.345, 7.7, 15.3] {
            let rel = t.eval(r) / qd.profile(r) - 1.0;
            assert!(rel.abs() < 2e-4, "r {r}: {rel:e}");
        }
        assert_eq!(s.profile_source_diameter_mm, 0.0);
        assert!(sample_from_qd(
            "q",
            &p,
            None,
            1.41,
            &[f64::NAN; 5],
            20.0,
            QdOptions::default()
        )
        .is_err());
    }
}
