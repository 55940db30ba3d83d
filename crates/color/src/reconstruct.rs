//! Five band values -> a smooth reflectance spectrum in the span of a [`ReflectanceBasis`]
//! (paper section 8.1).
//!
//! Model: R(λ) = m(λ) + Σ_j w_j B_j(λ), band values b = G R (see [`LedBands`]). Five numbers
//! cannot pin down ten weights, so the weights are the maximum a posteriori estimate under the
//! basis's own statistics: prior w_j ~ N(0, λ_j) (λ_j = the training variance of component j)
//! and band noise of standard deviation σ (default 0.001 reflectance). That is the regularised
//! least squares
//!
//! ```text
//! minimise  |G(m + Bw) - b|² / σ²  +  Σ_j w_j² / λ_j     subject to 0 <= m + Bw <= 1,
//! ```
//!
//! whose unconstrained solution is an affine map of b (precomputed, 81 x 5). When that spectrum
//! leaves [0, 1] the bounds are enforced exactly by a primal active-set method (Nocedal &
//! Wright, Numerical Optimization, 2nd ed., algorithm 16.3) on the 162 bound constraints,
//! started from w = 0 (the mean spectrum, which lies inside the bounds). The problem is a
//! strictly convex QP in 10 unknowns, so at most 10 bounds are active and it ends in a few
//! iterations.

use crate::bands::LedBands;
use crate::basis::ReflectanceBasis;
use crate::grid::{Spectrum, N_SAMPLES};
use crate::ColorError;
use nalgebra::{DMatrix, DVector};
use tintlab_model::BANDS;

/// Default band noise standard deviation (reflectance units).
pub const DEFAULT_BAND_NOISE_SD: f64 = 1e-3;
const MAX_ITERATIONS: usize = 500;
/// Feasibility slack for the bounds (reflectance units) and the zero-step test.
const TOLERANCE: f64 = 1e-12;
/// A step this small relative to the weights counts as zero.
const ZERO_STEP: f64 = 1e-6;

/// A reconstructed spectrum and how it was obtained.
#[derive(Debug, Clone)]
pub struct Reconstruction {
    pub spectrum: Spectrum,
    /// Basis weights.
    pub weights: Vec<f64>,
    /// True when the [0, 1] bounds had to be enforced (the unconstrained estimate left them).
    pub bounded: bool,
    /// Largest |band value of the spectrum - requested band value|.
    pub band_residual: f64,
    /// False if the bound solver stopped at its iteration limit (the spectrum is then clipped).
    pub converged: bool,
    /// Active-set iterations spent on the bounds (0 on the fast path).
    pub iterations: usize,
}

/// Precomputed reconstruction for one basis and one set of bands.
#[derive(Debug, Clone)]
pub struct SpectralReconstructor {
    basis: ReflectanceBasis,
    bands: LedBands,
    k: usize,
    /// Unconstrained spectrum = offset + map · b.
    offset: [f64; N_SAMPLES],
    map: [[f64; 5]; N_SAMPLES],
    /// Unconstrained weights = w_offset + w_map · b.
    w_offset: Vec<f64>,
    w_map: DMatrix<f64>,
    /// Components as rows per wavelength: basis_rows[i][j] = B_j(λ_i).
    basis_rows: Vec<Vec<f64>>,
    /// Hessian of the objective, (GB)ᵀ(GB)/σ² + diag(1/λ_j).
    h_scaled: DMatrix<f64>,
}

impl SpectralReconstructor {
    pub fn new(
        basis: ReflectanceBasis,
        bands: LedBands,
    ) -> Result<SpectralReconstructor, ColorError> {
        SpectralReconstructor::with_band_noise(basis, bands, DEFAULT_BAND_NOISE_SD)
    }

    /// `band_noise_sd`: how closely the spectrum must reproduce the band values, relative to the
    /// prior; smaller follows the bands more tightly.
    pub fn with_band_noise(
        basis: ReflectanceBasis,
        bands: LedBands,
        band_noise_sd: f64,
    ) -> Result<SpectralReconstructor, ColorError> {
        if !(band_noise_sd.is_finite() && band_noise_sd > 0.0) {
            return Err(ColorError::Invalid(format!(
                "band noise {band_noise_sd} must be a positive number"
            )));
        }
        let k = basis.components.len();
        let inv_s2 = 1.0 / (band_noise_sd * band_noise_sd);
        // A = G B (5 x k), g_m = G m.
        let a = DMatrix::from_fn(5, k, |r, c| {
            bands
                .weights(r)
                .iter()
                .zip(&basis.components[c].0)
                .map(|(g, b)| g * b)
                .sum()
        });
        let g_m = DVector::from_iterator(
            5,
            (0..5).map(|r| {
                bands
                    .weights(r)
                    .iter()
                    .zip(&basis.mean.0)
                    .map(|(g, m)| g * m)
                    .sum()
            }),
        );
        let mut h = a.transpose() * &a * inv_s2;
        for j in 0..k {
            h[(j, j)] += 1.0 / basis.variances[j];
        }
        let hinv = h
            .clone()
            .cholesky()
            .ok_or_else(|| {
                ColorError::Basis(
                    "the reconstruction system is not positive definite (degenerate basis)".into(),
                )
            })?
            .inverse();
        let w_map = &hinv * a.transpose() * inv_s2; // k x 5
        let w_offset: Vec<f64> = (-(&w_map * &g_m)).iter().copied().collect();
        let basis_rows: Vec<Vec<f64>> = (0..N_SAMPLES)
            .map(|i| (0..k).map(|j| basis.components[j].0[i]).collect())
            .collect();
        let mut offset = basis.mean.0;
        let mut map = [[0.0; 5]; N_SAMPLES];
        for i in 0..N_SAMPLES {
            let row = &basis_rows[i];
            for j in 0..k {
                offset[i] += row[j] * w_offset[j];
                for (band, m) in map[i].iter_mut().enumerate() {
                    *m += row[j] * w_map[(j, band)];
                }
            }
        }
        let h_scaled = &h / h.amax();
        Ok(SpectralReconstructor {
            basis,
            bands,
            k,
            offset,
            map,
            w_offset,
            w_map,
            basis_rows,
            h_scaled,
        })
    }

    pub fn basis(&self) -> &ReflectanceBasis {
        &self.basis
    }
    pub fn bands(&self) -> &LedBands {
        &self.bands
    }

    fn check(band_values: &[f64; 5]) -> Result<(), ColorError> {
        match band_values.iter().position(|v| !v.is_finite()) {
            Some(index) => Err(ColorError::BandValue {
                index,
                band: BANDS[index].name(),
                value: band_values[index],
            }),
            None => Ok(()),
        }
    }

    /// The spectrum for five band reflectances (in [`BANDS`] order), kept within [0, 1].
    /// The fast path (no bound active) is one 81 x 5 product.
    pub fn spectrum(&self, band_values: &[f64; 5]) -> Result<Spectrum, ColorError> {
        Self::check(band_values)?;
        let s = self.unconstrained(band_values);
        if s.iter().all(|v| (0.0..=1.0).contains(v)) {
            return Ok(Spectrum(s));
        }
        Ok(self.reconstruct_unchecked(band_values).spectrum)
    }

    /// The full reconstruction, with weights and diagnostics.
    pub fn reconstruct(&self, band_values: &[f64; 5]) -> Result<Reconstruction, ColorError> {
        Self::check(band_values)?;
        Ok(self.reconstruct_unchecked(band_values))
    }

    fn unconstrained(&self, b: &[f64; 5]) -> [f64; N_SAMPLES] {
        std::array::from_fn(|i| {
            self.offset[i] + self.map[i].iter().zip(b).map(|(m, b)| m * b).sum::<f64>()
        })
    }

    /// Bound constraint `c` as (row of B, sign, limit): sign · B_i w <= limit.
    fn constraint(&self, c: usize) -> (&[f64], f64, f64) {
        let i = c % N_SAMPLES;
        let m = self.basis.mean.0[i];
        if c < N_SAMPLES {
            (&self.basis_rows[i], 1.0, 1.0 - m)
        } else {
            (&self.basis_rows[i], -1.0, m)
        }
    }

    fn reconstruct_unchecked(&self, b: &[f64; 5]) -> Reconstruction {
        let k = self.k;
        let mu: Vec<f64> = (0..k)
            .map(|j| self.w_offset[j] + (0..5).map(|c| self.w_map[(j, c)] * b[c]).sum::<f64>())
            .collect();
        let mean = &self.basis.mean.0;
        let value = |w: &[f64], i: usize| {
            mean[i]
                + self.basis_rows[i]
                    .iter()
                    .zip(w)
                    .map(|(r, w)| r * w)
                    .sum::<f64>()
        };
        let bounded = (0..N_SAMPLES).any(|i| !(0.0..=1.0).contains(&value(&mu, i)));
        let mut w = mu.clone();
        let mut converged = true;
        let mut iterations = 0;
        if bounded {
            converged = false;
            w = vec![0.0; k];
            let mut working: Vec<usize> = Vec::new();
            for _ in 0..MAX_ITERATIONS {
                iterations += 1;
                // Equality-constrained step: [H Aᵀ; A 0] [p; λ] = [-H(w - μ); 0].
                let n = k + working.len();
                let mut kkt = DMatrix::zeros(n, n);
                let mut rhs = DVector::zeros(n);
                // Scaled for conditioning (H to unit size, bound rows to unit norm): neither
                // changes p or the multipliers' signs.
                let hs = &self.h_scaled;
                kkt.view_mut((0, 0), (k, k)).copy_from(hs);
                for r in 0..k {
                    rhs[r] = -(0..k).map(|c| hs[(r, c)] * (w[c] - mu[c])).sum::<f64>();
                }
                for (a, &c) in working.iter().enumerate() {
                    let (row, sign, _) = self.constraint(c);
                    let norm = row.iter().map(|v| v * v).sum::<f64>().sqrt();
                    for j in 0..k {
                        kkt[(k + a, j)] = sign * row[j] / norm;
                        kkt[(j, k + a)] = sign * row[j] / norm;
                    }
                }
                let Some(sol) = kkt.lu().solve(&rhs) else {
                    break;
                };

                let p: Vec<f64> = sol.iter().take(k).copied().collect();
                let step_norm = p.iter().map(|v| v.abs()).fold(0.0, f64::max);
                let w_norm = w.iter().map(|v| v.abs()).fold(0.0, f64::max);
                // With k independent bounds active the step is zero by construction; otherwise
                // compare with the weights' scale (the KKT system is only as exact as H's
                // conditioning, about 1e-10 here).
                if working.len() == k || step_norm <= ZERO_STEP * (1.0 + w_norm) {
                    // At the working set's optimum: drop the bound with the most negative multiplier.
                    let worst =
                        (0..working.len()).min_by(|&a, &b| sol[k + a].total_cmp(&sol[k + b]));
                    match worst {
                        Some(a) if sol[k + a] < -TOLERANCE => {
                            working.remove(a);
                        }
                        _ => {
                            converged = true;
                            break;
                        }
                    }
                    continue;
                }
                // Longest step along p that keeps every bound outside the working set.
                let mut alpha = 1.0;
                let mut blocking = None;
                for c in 0..2 * N_SAMPLES {
                    if working.contains(&c) {
                        continue;
                    }
                    let (row, sign, limit) = self.constraint(c);
                    let cp = sign * row.iter().zip(&p).map(|(r, p)| r * p).sum::<f64>();
                    if cp > TOLERANCE {
                        let cw = sign * row.iter().zip(&w).map(|(r, w)| r * w).sum::<f64>();
                        let t = ((limit - cw) / cp).max(0.0);
                        if t < alpha {
                            alpha = t;
                            blocking = Some(c);
                        }
                    }
                }
                w.iter_mut().zip(&p).for_each(|(w, p)| *w += alpha * p);
                if let Some(c) = blocking {
                    working.push(c);
                }
            }
        }
        let spectrum = Spectrum(std::array::from_fn(|i| value(&w, i).clamp(0.0, 1.0)));
        let got = self.bands.band_values(&spectrum);
        let band_residual = got
            .iter()
            .zip(b)
            .map(|(g, b)| (g - b).abs())
            .fold(0.0, f64::max);
        Reconstruction {
            spectrum,
            weights: w,
            bounded,
            band_residual,
            converged,
            iterations,
        }
    }
}
