//! The device's LED band definitions (`data/bands.json`, user-editable) and the integration of a
//! reflectance spectrum against them, so a spectrophotometer's spectrum becomes five band values
//! comparable with the device's.
//!
//! A band's relative spectral power is a Gaussian of the given peak and full width at half
//! maximum, or, when the file lists one, the LED's measured spectrum. The band reflectance is the
//! power-weighted mean R_band = integral R(l) S(l) dl / integral S(l) dl.

use std::path::Path;

use serde::{Deserialize, Serialize};
use tintlab_model::{Band, BANDS};

use crate::error::{MeasureError, Result};

/// The shipped definitions (the same text as `data/bands.json`).
pub const SHIPPED_BANDS_JSON: &str = include_str!("../../../data/bands.json");

/// A measured LED spectrum: wavelengths (nm, increasing) and relative power (any scale).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LedSpectrum {
    pub wavelength_nm: Vec<f64>,
    pub relative_power: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BandDefinition {
    pub name: Band,
    pub peak_nm: f64,
    pub fwhm_nm: f64,
    /// Overrides the Gaussian when present.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spectrum: Option<LedSpectrum>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BandSet {
    pub version: u32,
    #[serde(default)]
    pub description: String,
    pub bands: Vec<BandDefinition>,
}

impl BandSet {
    pub fn shipped() -> BandSet {
        Self::from_json_str(SHIPPED_BANDS_JSON)
            .expect("data/bands.json is valid (checked by a test)")
    }

    pub fn read(path: &Path) -> Result<BandSet> {
        Self::from_json_str(&crate::error::read_to_string(path)?).map_err(|e| e.in_file(path))
    }

    pub fn from_json_str(text: &str) -> Result<BandSet> {
        let set: BandSet = serde_json::from_str(text)
            .map_err(|e| MeasureError::Invalid(format!("not a valid band definition file: {e}")))?;
        set.validate()?;
        Ok(set)
    }

    pub fn validate(&self) -> Result<()> {
        for band in BANDS {
            let n = self.bands.iter().filter(|d| d.name == band).count();
            if n != 1 {
                return Err(MeasureError::Invalid(format!(
                    "band {band} is defined {n} times; define each of the five bands once"
                )));
            }
        }
        for d in &self.bands {
            if !(d.peak_nm.is_finite()
                && d.peak_nm > 200.0
                && d.peak_nm < 2000.0
                && d.fwhm_nm.is_finite()
                && d.fwhm_nm > 0.0)
            {
                return Err(MeasureError::Invalid(format!(
                    "band {}: peak {} nm / FWHM {} nm are not plausible (peak 200-2000 nm, FWHM > 0)",
                    d.name, d.peak_nm, d.fwhm_nm
                )));
            }
            if let Some(s) = &d.spectrum {
                check_curve(&s.wavelength_nm, &s.relative_power, "LED spectrum")
                    .map_err(|e| MeasureError::Invalid(format!("band {}: {e}", d.name)))?;
            }
        }
        Ok(())
    }

    pub fn get(&self, band: Band) -> &BandDefinition {
        self.bands
            .iter()
            .find(|d| d.name == band)
            .expect("validated: every band is defined")
    }

    /// Per-band reflectance (in `BANDS` order) of a spectrum given as (wavelength nm, reflectance).
    pub fn integrate(&self, wavelength_nm: &[f64], reflectance: &[f64]) -> Result<[f64; 5]> {
        check_curve(wavelength_nm, reflectance, "reflectance spectrum")?;
        let (w_lo, w_hi) = (wavelength_nm[0], wavelength_nm[wavelength_nm.len() - 1]);
        let mut out = [0.0; 5];
        for band in BANDS {
            let d = self.get(band);
            // The band's support: the measured LED spectrum's range, or peak +- 3 sigma.
            let (s_lo, s_hi) = match &d.spectrum {
                Some(s) => (
                    s.wavelength_nm[0],
                    s.wavelength_nm[s.wavelength_nm.len() - 1],
                ),
                None => {
                    let sigma = d.fwhm_nm / (8.0 * 2f64.ln()).sqrt();
                    (d.peak_nm - 3.0 * sigma, d.peak_nm + 3.0 * sigma)
                }
            };
            // Demand the spectrum cover the band's core (peak +- one FWHM, ~98 % of its power).
            let (need_lo, need_hi) = (
                s_lo.max(d.peak_nm - d.fwhm_nm),
                s_hi.min(d.peak_nm + d.fwhm_nm),
            );
            if w_lo > need_lo + 1e-9 || w_hi < need_hi - 1e-9 {
                return Err(MeasureError::Invalid(format!(
                    "the spectrum covers {w_lo}-{w_hi} nm but band {band} (peak {} nm, FWHM {} nm) needs at least {need_lo:.0}-{need_hi:.0} nm; measure a wider range",
                    d.peak_nm, d.fwhm_nm
                )));
            }
            let (lo, hi) = (s_lo.max(w_lo), s_hi.min(w_hi));
            let steps = (((hi - lo) / 0.25).ceil() as usize).max(8);
            let h = (hi - lo) / steps as f64;
            let (mut num, mut den) = (0.0, 0.0);
            for k in 0..=steps {
                let l = lo + h * k as f64;
                let wk = if k == 0 || k == steps { 0.5 } else { 1.0 };
                let s = power(d, l);
                num += wk * s * interp(wavelength_nm, reflectance, l);
                den += wk * s;
            }
            if den <= 0.0 {
                return Err(MeasureError::Invalid(format!(
                    "band {band}: the LED spectrum has no power inside the measured range"
                )));
            }
            out[band.index()] = num / den;
        }
        Ok(out)
    }
}

fn power(d: &BandDefinition, l: f64) -> f64 {
    match &d.spectrum {
        Some(s) => interp(&s.wavelength_nm, &s.relative_power, l).max(0.0),
        None => {
            let sigma = d.fwhm_nm / (8.0 * 2f64.ln()).sqrt();
            (-0.5 * ((l - d.peak_nm) / sigma).powi(2)).exp()
        }
    }
}

/// Linear interpolation on increasing `x`, clamped at the ends.
fn interp(x: &[f64], y: &[f64], at: f64) -> f64 {
    let i = x.partition_point(|v| *v <= at);
    if i == 0 {
        return y[0];
    }
    if i >= x.len() {
        return y[x.len() - 1];
    }
    let t = (at - x[i - 1]) / (x[i] - x[i - 1]);
    y[i - 1] + t * (y[i] - y[i - 1])
}

fn check_curve(x: &[f64], y: &[f64], what: &str) -> Result<()> {
    if x.len() != y.len() || x.len() < 2 {
        return Err(MeasureError::Invalid(format!(
            "{what} needs at least two (wavelength, value) pairs of equal length"
        )));
    }
    for i in 0..x.len() {
        if !x[i].is_finite() || !y[i].is_finite() {
            return Err(MeasureError::Invalid(format!(
                "{what}: entry {i} is not a finite number"
            )));
        }
        if i > 0 && x[i] <= x[i - 1] {
            return Err(MeasureError::Invalid(format!(
                "{what}: wavelengths must increase strictly ({} nm then {} nm at entry {i})",
                x[i - 1],
                x[i]
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_file_is_valid() {
        let set = BandSet::shipped();
        assert_eq!(set.get(Band::Blue).peak_nm, 470.0);
    }

    #[test]
    fn flat_and_linear_spectra_integrate_to_known_values() {
        let set = BandSet::shipped();
        let wl: Vec<f64> = (380..=780).step_by(5).map(f64::from).collect();
        let flat = set.integrate(&wl, &vec![0.4; wl.len()]).unwrap();
        assert!(flat.iter().all(|v| (v - 0.4).abs() < 1e-12), "{flat:?}");
        // A linear spectrum: the symmetric Gaussian's mean is its peak, so R_band = R(peak).
        let lin: Vec<f64> = wl.iter().map(|l| 0.1 + 0.001 * (l - 380.0)).collect();
        let got = set.integrate(&wl, &lin).unwrap();
        for b in BANDS {
            let want = 0.1 + 0.001 * (set.get(b).peak_nm - 380.0);
            assert!(
                (got[b.index()] - want).abs() < 1e-6,
                "{b}: {} vs {want}",
                got[b.index()]
            );
        }
    }

    #[test]
    fn a_step_spectrum_splits_a_band_in_half() {
        // A step at the green peak: a symmetric band sees exactly the mean of both sides.
        let set = BandSet::shipped();
        let wl = vec![400.0, 524.999, 525.001, 700.0];
        let got = set.integrate(&wl, &[0.2, 0.2, 0.6, 0.6]).unwrap();
        assert!((got[Band::Green.index()] - 0.4).abs() < 2e-3, "{got:?}");
    }

    #[test]
    fn too_narrow_spectra_are_refused() {
        let set = BandSet::shipped();
        let err = set
            .integrate(&[480.0, 700.0], &[0.5, 0.5])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("band blue") && err.contains("measure a wider range"),
            "{err}"
        );
    }
}
