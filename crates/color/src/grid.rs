//! The one wavelength grid every spectrum in this crate lives on: 380-780 nm every 5 nm, the
//! CIE 015:2018 abridged range, and linear resampling onto it from other grids.

use crate::ColorError;

/// First wavelength of the grid, nm.
pub const START_NM: f64 = 380.0;
/// Sample spacing, nm.
pub const STEP_NM: f64 = 5.0;
/// Number of samples: 380, 385, ..., 780 nm.
pub const N_SAMPLES: usize = 81;

/// Wavelength of sample `i`, nm.
pub fn wavelength_nm(i: usize) -> f64 {
    START_NM + STEP_NM * i as f64
}

/// A spectral quantity (reflectance factor 0-1, or relative power) sampled on the grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spectrum(pub [f64; N_SAMPLES]);

impl Spectrum {
    pub fn constant(value: f64) -> Spectrum {
        Spectrum([value; N_SAMPLES])
    }

    pub fn from_fn(f: impl Fn(f64) -> f64) -> Spectrum {
        Spectrum(std::array::from_fn(|i| f(wavelength_nm(i))))
    }

    /// Take a slice that must hold exactly the grid's 81 samples.
    pub fn from_slice(values: &[f64], what: &str) -> Result<Spectrum, ColorError> {
        let arr: [f64; N_SAMPLES] = values.try_into().map_err(|_| {
            ColorError::Invalid(format!(
                "{what}: expected {N_SAMPLES} samples (380-780 nm every 5 nm), found {}",
                values.len()
            ))
        })?;
        if let Some(i) = arr.iter().position(|v| !v.is_finite()) {
            return Err(ColorError::Invalid(format!(
                "{what}: sample at {} nm is not a finite number",
                wavelength_nm(i)
            )));
        }
        Ok(Spectrum(arr))
    }

    /// Resample samples given at `wavelengths_nm` (strictly increasing) onto the grid by linear
    /// interpolation. Outside the measured range the nearest end value is held constant, as
    /// CIE 015:2018 (section 7.2.2) suggests when no better extrapolation is known.
    pub fn resample(wavelengths_nm: &[f64], values: &[f64]) -> Result<Spectrum, ColorError> {
        if wavelengths_nm.len() != values.len() || wavelengths_nm.len() < 2 {
            return Err(ColorError::Invalid(format!(
                "resampling needs at least two (wavelength, value) pairs of equal count, got {} wavelengths and {} values",
                wavelengths_nm.len(),
                values.len()
            )));
        }
        if wavelengths_nm
            .windows(2)
            .any(|w| w[1] <= w[0] || w[1].is_nan())
            || wavelengths_nm.iter().any(|w| !w.is_finite())
        {
            return Err(ColorError::Invalid(
                "wavelengths must be finite and strictly increasing".into(),
            ));
        }
        if values.iter().any(|v| !v.is_finite()) {
            return Err(ColorError::Invalid(
                "spectral values must be finite numbers".into(),
            ));
        }
        let mut out = [0.0; N_SAMPLES];
        let mut j = 0;
        for (i, o) in out.iter_mut().enumerate() {
            let w = wavelength_nm(i);
            *o = if w <= wavelengths_nm[0] {
                values[0]
            } else if w >= *wavelengths_nm.last().unwrap() {
                *values.last().unwrap()
            } else {
                while wavelengths_nm[j + 1] < w {
                    j += 1;
                }
                let t = (w - wavelengths_nm[j]) / (wavelengths_nm[j + 1] - wavelengths_nm[j]);
                values[j] + t * (values[j + 1] - values[j])
            };
        }
        Ok(Spectrum(out))
    }

    pub fn min(&self) -> f64 {
        self.0.iter().copied().fold(f64::INFINITY, f64::min)
    }

    pub fn max(&self) -> f64 {
        self.0.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resample_reproduces_linear_functions_and_holds_ends() {
        let wl: Vec<f64> = (0..36).map(|i| 380.0 + 10.0 * i as f64).collect(); // 380-730 / 10 nm
        let v: Vec<f64> = wl.iter().map(|w| 0.001 * w - 0.2).collect();
        let s = Spectrum::resample(&wl, &v).unwrap();
        for i in 0..N_SAMPLES {
            let w = wavelength_nm(i);
            let expect = 0.001 * w.min(730.0) - 0.2;
            assert!(
                (s.0[i] - expect).abs() < 1e-12,
                "{w} nm: {} vs {expect}",
                s.0[i]
            );
        }
    }

    #[test]
    fn resample_rejects_unsorted_wavelengths() {
        assert!(Spectrum::resample(&[400.0, 390.0], &[0.1, 0.2]).is_err());
        assert!(Spectrum::resample(&[400.0], &[0.1]).is_err());
    }
}
