//! The device's LED bands as spectral responses: each band of `data/bands.json` is a Gaussian
//! of its peak and FWHM, and a band value is the band-weighted mean of a reflectance spectrum,
//! b_k = Σ R(λ) G_k(λ) / Σ G_k(λ) on the 5 nm grid.

use crate::grid::{Spectrum, N_SAMPLES};
use crate::ColorError;
use serde::{Deserialize, Serialize};
use tintlab_model::{Band, BANDS};

const DEFAULT_BANDS_JSON: &str = include_str!("../../../data/bands.json");

/// One LED band's emission, modelled as a Gaussian.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LedBand {
    pub band: Band,
    pub peak_nm: f64,
    pub fwhm_nm: f64,
}

/// The five bands in [`BANDS`] order with their normalised spectral weights.
#[derive(Debug, Clone)]
pub struct LedBands {
    bands: [LedBand; 5],
    /// Row k: G_k(λ_i) / Σ_i G_k(λ_i).
    weights: [[f64; N_SAMPLES]; 5],
}

#[derive(Deserialize)]
struct BandsFile {
    bands: Vec<BandEntry>,
}

#[derive(Deserialize)]
struct BandEntry {
    name: String,
    peak_nm: f64,
    fwhm_nm: f64,
}

impl LedBands {
    /// The bands shipped in `data/bands.json` (embedded at compile time).
    pub fn device_default() -> Result<LedBands, ColorError> {
        LedBands::from_json_str(DEFAULT_BANDS_JSON, "data/bands.json")
    }

    pub fn from_json_file(path: &std::path::Path) -> Result<LedBands, ColorError> {
        let text = std::fs::read_to_string(path).map_err(|source| ColorError::Io {
            path: path.display().to_string(),
            source,
        })?;
        LedBands::from_json_str(&text, &path.display().to_string())
    }

    /// Parse the bands file format (`{"bands": [{"name", "peak_nm", "fwhm_nm"}, ...]}`).
    pub fn from_json_str(text: &str, what: &str) -> Result<LedBands, ColorError> {
        let file: BandsFile = serde_json::from_str(text).map_err(|source| ColorError::Json {
            what: what.to_string(),
            source,
        })?;
        let mut found: [Option<LedBand>; 5] = [None; 5];
        for e in &file.bands {
            let band = Band::parse(&e.name).ok_or_else(|| {
                ColorError::Bands(format!(
                    "{what}: unknown band {:?}; the bands are blue, cyan, green, orange, red",
                    e.name
                ))
            })?;
            if found[band.index()].is_some() {
                return Err(ColorError::Bands(format!(
                    "{what}: band {band} is listed twice"
                )));
            }
            found[band.index()] = Some(LedBand {
                band,
                peak_nm: e.peak_nm,
                fwhm_nm: e.fwhm_nm,
            });
        }
        let mut bands = [LedBand {
            band: Band::Blue,
            peak_nm: 0.0,
            fwhm_nm: 0.0,
        }; 5];
        for (i, b) in BANDS.iter().enumerate() {
            bands[i] = found[i]
                .ok_or_else(|| ColorError::Bands(format!("{what}: band {b} is missing")))?;
        }
        LedBands::new(bands)
    }

    /// Bands in [`BANDS`] order; peaks must lie in 380-780 nm and FWHM in 1-200 nm.
    pub fn new(bands: [LedBand; 5]) -> Result<LedBands, ColorError> {
        let mut weights = [[0.0; N_SAMPLES]; 5];
        for (k, b) in bands.iter().enumerate() {
            if b.band != BANDS[k] {
                return Err(ColorError::Bands(format!(
                    "band {k} must be {}, found {}",
                    BANDS[k], b.band
                )));
            }
            if !(380.0..=780.0).contains(&b.peak_nm) {
                return Err(ColorError::Bands(format!(
                    "band {}: peak {} nm is outside 380-780 nm",
                    b.band, b.peak_nm
                )));
            }
            if !(1.0..=200.0).contains(&b.fwhm_nm) {
                return Err(ColorError::Bands(format!(
                    "band {}: FWHM {} nm is outside 1-200 nm",
                    b.band, b.fwhm_nm
                )));
            }
            let sigma = b.fwhm_nm / (2.0 * (2.0 * std::f64::consts::LN_2).sqrt());
            let g = Spectrum::from_fn(|w| (-0.5 * ((w - b.peak_nm) / sigma).powi(2)).exp());
            let sum: f64 = g.0.iter().sum();
            weights[k] = g.0.map(|v| v / sum);
        }
        Ok(LedBands { bands, weights })
    }

    pub fn bands(&self) -> &[LedBand; 5] {
        &self.bands
    }

    /// Normalised spectral weights of band `k` (they sum to 1).
    pub fn weights(&self, k: usize) -> &[f64; N_SAMPLES] {
        &self.weights[k]
    }

    /// The five band values of a reflectance spectrum, in [`BANDS`] order.
    pub fn band_values(&self, spectrum: &Spectrum) -> [f64; 5] {
        std::array::from_fn(|k| {
            self.weights[k]
                .iter()
                .zip(&spectrum.0)
                .map(|(w, r)| w * r)
                .sum()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_bands_parse_and_weights_are_centred_on_the_peaks() {
        let b = LedBands::device_default().unwrap();
        for k in 0..5 {
            let w = b.weights(k);
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            let centroid: f64 = w
                .iter()
                .enumerate()
                .map(|(i, v)| v * crate::grid::wavelength_nm(i))
                .sum();
            assert!(
                (centroid - b.bands()[k].peak_nm).abs() < 0.5,
                "band {k}: centroid {centroid}"
            );
        }
        // A flat spectrum gives its level in every band.
        assert!(b
            .band_values(&Spectrum::constant(0.37))
            .iter()
            .all(|v| (v - 0.37).abs() < 1e-12));
    }

    #[test]
    fn rejects_incomplete_or_bad_band_files() {
        let missing = r#"{"bands":[{"name":"blue","peak_nm":470,"fwhm_nm":25}]}"#;
        assert!(
            matches!(LedBands::from_json_str(missing, "t"), Err(ColorError::Bands(m)) if m.contains("missing"))
        );
        let bad = r#"{"bands":[{"name":"violet","peak_nm":400,"fwhm_nm":25}]}"#;
        assert!(LedBands::from_json_str(bad, "t").is_err());
        let twice = r#"{"bands":[{"name":"blue","peak_nm":470,"fwhm_nm":25},{"name":"blue","peak_nm":470,"fwhm_nm":25}]}"#;
        assert!(LedBands::from_json_str(twice, "t").is_err());
    }
}
