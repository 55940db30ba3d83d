//! Eigen-spectra (paper section 8.1, after Park et al. 2007): a mean reflectance and principal
//! components of a set of measured reflectance spectra. Ships a basis computed from a public
//! set (`data/color/basis_rawtoaces190.json`) and trains a lab's own from its spectra.

use crate::grid::{Spectrum, N_SAMPLES};
use crate::tables::check_grid;
use crate::ColorError;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

const DEFAULT_BASIS_JSON: &str = include_str!("../../../data/color/basis_rawtoaces190.json");

/// Mean + principal components of a reflectance set, on the 5 nm grid.
#[derive(Debug, Clone, PartialEq)]
pub struct ReflectanceBasis {
    pub name: String,
    pub source: String,
    pub mean: Spectrum,
    /// Orthonormal principal directions, strongest first.
    pub components: Vec<Spectrum>,
    /// Variance of the training set along each component (reflectance² units).
    pub variances: Vec<f64>,
}

#[derive(Serialize, Deserialize)]
struct BasisFile {
    version: u32,
    start_nm: f64,
    step_nm: f64,
    count: usize,
    name: String,
    source: String,
    mean: Vec<f64>,
    components: Vec<Vec<f64>>,
    variances: Vec<f64>,
}

impl ReflectanceBasis {
    /// The shipped basis: 10 components of the RAW to ACES v1 training reflectances
    /// (185 non-fluorescent patches; see data/color/README.md).
    pub fn rawtoaces190() -> ReflectanceBasis {
        // Compiled in and checked by the tests.
        ReflectanceBasis::from_json_str(DEFAULT_BASIS_JSON, "data/color/basis_rawtoaces190.json")
            .expect("embedded basis data/color/basis_rawtoaces190.json is malformed")
    }

    pub fn from_json_file(path: &std::path::Path) -> Result<ReflectanceBasis, ColorError> {
        let text = std::fs::read_to_string(path).map_err(|source| ColorError::Io {
            path: path.display().to_string(),
            source,
        })?;
        ReflectanceBasis::from_json_str(&text, &path.display().to_string())
    }

    pub fn from_json_str(text: &str, what: &str) -> Result<ReflectanceBasis, ColorError> {
        let f: BasisFile = serde_json::from_str(text).map_err(|source| ColorError::Json {
            what: what.to_string(),
            source,
        })?;
        check_grid(f.start_nm, f.step_nm, f.count, what)?;
        let basis = ReflectanceBasis {
            name: f.name,
            source: f.source,
            mean: Spectrum::from_slice(&f.mean, &format!("{what}: mean"))?,
            components: f
                .components
                .iter()
                .enumerate()
                .map(|(i, c)| Spectrum::from_slice(c, &format!("{what}: component {i}")))
                .collect::<Result<_, _>>()?,
            variances: f.variances,
        };
        basis.validate(what)?;
        Ok(basis)
    }

    /// Serialise in the same format as the shipped basis (so a lab can save a trained one).
    pub fn to_json(&self) -> String {
        serde_json::to_string(&BasisFile {
            version: 1,
            start_nm: crate::grid::START_NM,
            step_nm: crate::grid::STEP_NM,
            count: N_SAMPLES,
            name: self.name.clone(),
            source: self.source.clone(),
            mean: self.mean.0.to_vec(),
            components: self.components.iter().map(|c| c.0.to_vec()).collect(),
            variances: self.variances.clone(),
        })
        .expect("a basis always serialises")
    }

    fn validate(&self, what: &str) -> Result<(), ColorError> {
        if self.components.is_empty() {
            return Err(ColorError::Basis(format!("{what}: no components")));
        }
        if self.variances.len() != self.components.len() {
            return Err(ColorError::Basis(format!(
                "{what}: {} components but {} variances",
                self.components.len(),
                self.variances.len()
            )));
        }
        if self.variances.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(ColorError::Basis(format!(
                "{what}: variances must be positive"
            )));
        }
        for (i, c) in self.components.iter().enumerate() {
            let n: f64 = c.0.iter().map(|v| v * v).sum();
            if (n - 1.0).abs() > 1e-4 {
                return Err(ColorError::Basis(format!(
                    "{what}: component {i} has norm² {n}, expected 1 (orthonormal)"
                )));
            }
        }
        Ok(())
    }

    /// Principal component analysis of `spectra` (at least 3), keeping `n_components`
    /// (1 to spectra - 1). Each component's largest-magnitude sample is made positive, the
    /// convention of data/color/make_data.py.
    pub fn train(
        spectra: &[Spectrum],
        n_components: usize,
        name: &str,
        source: &str,
    ) -> Result<ReflectanceBasis, ColorError> {
        let n = spectra.len();
        if n < 3 {
            return Err(ColorError::Basis(format!(
                "training needs at least 3 spectra, got {n}"
            )));
        }
        if n_components == 0 || n_components >= n || n_components > N_SAMPLES {
            return Err(ColorError::Basis(format!(
                "cannot keep {n_components} components from {n} spectra: choose 1 to {}",
                (n - 1).min(N_SAMPLES)
            )));
        }
        if spectra.iter().any(|s| s.0.iter().any(|v| !v.is_finite())) {
            return Err(ColorError::Basis(
                "training spectra must hold finite numbers".into(),
            ));
        }
        let mean = Spectrum(std::array::from_fn(|i| {
            spectra.iter().map(|s| s.0[i]).sum::<f64>() / n as f64
        }));
        let centred = DMatrix::from_fn(n, N_SAMPLES, |r, c| spectra[r].0[c] - mean.0[c]);
        let svd = centred.svd(false, true);
        let v_t = svd.v_t.expect("requested V^T");
        let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
        order.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
        let mut components = Vec::with_capacity(n_components);
        let mut variances = Vec::with_capacity(n_components);
        for &j in order.iter().take(n_components) {
            let s = svd.singular_values[j];
            let var = s * s / (n - 1) as f64;
            if var <= 1e-14 {
                return Err(ColorError::Basis(format!(
                    "the training spectra span only {} independent directions; keep fewer components",
                    components.len()
                )));
            }
            let mut c: [f64; N_SAMPLES] = std::array::from_fn(|i| v_t[(j, i)]);
            let imax = (0..N_SAMPLES)
                .max_by(|&a, &b| c[a].abs().total_cmp(&c[b].abs()))
                .unwrap();
            if c[imax] < 0.0 {
                c.iter_mut().for_each(|v| *v = -*v);
            }
            components.push(Spectrum(c));
            variances.push(var);
        }
        Ok(ReflectanceBasis {
            name: name.to_string(),
            source: source.to_string(),
            mean,
            components,
            variances,
        })
    }

    /// mean + Σ w_j component_j.
    pub fn spectrum(&self, weights: &[f64]) -> Spectrum {
        let mut s = self.mean;
        for (w, c) in weights.iter().zip(&self.components) {
            s.0.iter_mut().zip(&c.0).for_each(|(v, ci)| *v += w * ci);
        }
        s
    }

    /// Least-squares weights of a spectrum (its projection onto the components).
    pub fn project(&self, spectrum: &Spectrum) -> Vec<f64> {
        self.components
            .iter()
            .map(|c| {
                c.0.iter()
                    .zip(&spectrum.0)
                    .zip(&self.mean.0)
                    .map(|((ci, s), m)| ci * (s - m))
                    .sum()
            })
            .collect()
    }
}
