//! Least-squares problems over mixtures (paper eq. 13-15), as types separate from the solver.
//!
//! Both problems map linear coefficients to each material's (albedo, sigma_t) per band,
//!   sigma_s,m = sum_p c_mp sigma_s,p,   sigma_a,m = sum_p c_mp sigma_a,p,
//! evaluate the band residuals of eq. 7 (see `distance`), and build the Jacobian by the chain rule
//! from each material's 2-column Jacobian in (albedo, sigma_t):
//!   d albedo / d sigma_s = sigma_a / sigma_t^2,  d albedo / d sigma_a = -sigma_s / sigma_t^2,
//!   d sigma_t / d sigma_s = d sigma_t / d sigma_a = 1,
//! so a Jacobian costs five model evaluations per material, however many coefficients there are.
//!
//! - [`PigmentBandProblem`]: one band, unknown pigment coefficients, known concentrations of the
//!   database samples (eq. 13; with row weights, eq. 15).
//! - [`RecipeProblem`]: all bands, unknown concentrations, known pigment coefficients (eq. 14).

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use crate::bounded_lm::Problem;
use crate::distance::{band_residuals, band_residuals_and_jacobian, BandTarget};
use crate::error::{FitError, Result};
use crate::forward::{ForwardModel, SlabBand};

/// One material in one band: its measured target and geometry.
#[derive(Debug, Clone)]
pub struct Row {
    pub target: BandTarget,
    pub thickness_mm: Option<f64>,
    pub eta: f64,
    /// Mass fraction of every pigment of the problem (base included, as 1 - sum of the others).
    pub concentrations: Vec<f64>,
    /// Row weight (eq. 15: w + k_reg); residuals are scaled by its square root.
    pub weight: f64,
}

/// One material's residuals, their derivatives in albedo and sigma_t, and its slab.
type Evaluated = (Vec<f64>, Vec<f64>, Vec<f64>, SlabBand);

/// (sigma_s, sigma_a) of one pigment in one band, 1/mm per unit mass fraction.
pub type Coefficients = (f64, f64);

fn slab_of(sigma_s: f64, sigma_a: f64, thickness_mm: Option<f64>, eta: f64) -> Result<SlabBand> {
    let t = sigma_s + sigma_a;
    if !(t.is_finite() && t > 0.0 && sigma_s >= 0.0 && sigma_a >= 0.0) {
        return Err(FitError::Model(format!(
            "mixture coefficients sigma_s {sigma_s}, sigma_a {sigma_a} /mm are not a medium"
        )));
    }
    Ok(SlabBand {
        albedo: sigma_s / t,
        sigma_t_per_mm: t,
        thickness_mm,
        eta,
    })
}

/// Eq. 13 / 15 for one band: parameters are (sigma_s, sigma_a) of the pigments in `free`.
pub struct PigmentBandProblem<'a> {
    pub model: &'a dyn ForwardModel,
    pub rows: Vec<Row>,
    /// Current coefficients of every pigment; those in `free` are replaced by x.
    pub coefficients: Vec<Coefficients>,
    pub free: Vec<usize>,
}

impl PigmentBandProblem<'_> {
    pub fn x_from_coefficients(&self) -> DVector<f64> {
        DVector::from_iterator(
            2 * self.free.len(),
            self.free
                .iter()
                .flat_map(|&p| [self.coefficients[p].0, self.coefficients[p].1]),
        )
    }

    pub fn coefficients_with(&self, x: &DVector<f64>) -> Vec<Coefficients> {
        let mut c = self.coefficients.clone();
        for (k, &p) in self.free.iter().enumerate() {
            c[p] = (x[2 * k], x[2 * k + 1]);
        }
        c
    }

    fn mix(&self, row: &Row, coef: &[Coefficients]) -> Result<SlabBand> {
        let (mut s, mut a) = (0.0, 0.0);
        for (c, (cs, ca)) in row.concentrations.iter().zip(coef) {
            s += c * cs;
            a += c * ca;
        }
        slab_of(s, a, row.thickness_mm, row.eta)
    }

    fn offsets(&self) -> Vec<usize> {
        let mut o = Vec::with_capacity(self.rows.len() + 1);
        let mut n = 0;
        for r in &self.rows {
            o.push(n);
            n += r.target.residual_len();
        }
        o.push(n);
        o
    }

    /// F of eq. 7 for every row (unweighted) with coefficients x.
    pub fn row_distances(&self, x: &DVector<f64>) -> Result<Vec<f64>> {
        let coef = self.coefficients_with(x);
        self.rows
            .par_iter()
            .map(|row| {
                let slab = self.mix(row, &coef)?;
                Ok(row.target.distance_of(self.model, &slab)?.total())
            })
            .collect()
    }
}

impl Problem for PigmentBandProblem<'_> {
    fn n_params(&self) -> usize {
        2 * self.free.len()
    }

    fn residuals(&self, x: &DVector<f64>) -> Result<DVector<f64>> {
        let coef = self.coefficients_with(x);
        let parts: Vec<Vec<f64>> = self
            .rows
            .par_iter()
            .map(|row| {
                let slab = self.mix(row, &coef)?;
                let w = row.weight.sqrt();
                Ok(band_residuals(self.model, &row.target, &slab)?
                    .into_iter()
                    .map(|v| v * w)
                    .collect())
            })
            .collect::<Result<_>>()?;
        Ok(DVector::from_vec(parts.concat()))
    }

    fn residuals_and_jacobian(&self, x: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>)> {
        let coef = self.coefficients_with(x);
        let offsets = self.offsets();
        let n = offsets[self.rows.len()];
        let parts: Vec<Evaluated> = self
            .rows
            .par_iter()
            .map(|row| {
                let slab = self.mix(row, &coef)?;
                let (r, da, ds) = band_residuals_and_jacobian(self.model, &row.target, &slab)?;
                Ok((r, da, ds, slab))
            })
            .collect::<Result<_>>()?;
        let mut res = DVector::zeros(n);
        let mut jac = DMatrix::zeros(n, self.n_params());
        for (m, (row, (r, da, ds, slab))) in self.rows.iter().zip(&parts).enumerate() {
            let w = row.weight.sqrt();
            let t = slab.sigma_t_per_mm;
            let (s, a) = (slab.albedo * t, (1.0 - slab.albedo) * t);
            let (dads, dada) = (a / (t * t), -s / (t * t));
            for i in 0..r.len() {
                let k = offsets[m] + i;
                res[k] = w * r[i];
                let g_s = da[i] * dads + ds[i];
                let g_a = da[i] * dada + ds[i];
                for (f, &p) in self.free.iter().enumerate() {
                    let c = row.concentrations[p] * w;
                    jac[(k, 2 * f)] = c * g_s;
                    jac[(k, 2 * f + 1)] = c * g_a;
                }
            }
        }
        Ok((res, jac))
    }
}

/// One band of a recipe problem: the target and every pigment's coefficients in that band.
#[derive(Debug, Clone)]
pub struct RecipeBand {
    pub target: BandTarget,
    /// Coefficients of the pigments, in the problem's pigment order.
    pub pigments: Vec<Coefficients>,
    pub base: Coefficients,
}

/// Eq. 14: parameters are the pigments' mass fractions; the base fills the rest.
pub struct RecipeProblem<'a> {
    pub model: &'a dyn ForwardModel,
    pub bands: Vec<RecipeBand>,
    /// Thickness of the part to make (the replica), mm; None = semi-infinite.
    pub thickness_mm: Option<f64>,
    pub eta: f64,
}

impl RecipeProblem<'_> {
    /// (sigma_s, sigma_a) of the mixture in band b.
    pub fn mixture(&self, b: usize, c: &DVector<f64>) -> (f64, f64) {
        let band = &self.bands[b];
        let (mut s, mut a) = band.base;
        for (p, (ps, pa)) in band.pigments.iter().enumerate() {
            s += c[p] * (ps - band.base.0);
            a += c[p] * (pa - band.base.1);
        }
        (s, a)
    }

    pub fn slab(&self, b: usize, c: &DVector<f64>) -> Result<SlabBand> {
        let (s, a) = self.mixture(b, c);
        slab_of(s, a, self.thickness_mm, self.eta)
    }
}

impl Problem for RecipeProblem<'_> {
    fn n_params(&self) -> usize {
        self.bands.first().map_or(0, |b| b.pigments.len())
    }

    fn residuals(&self, x: &DVector<f64>) -> Result<DVector<f64>> {
        let parts: Vec<Vec<f64>> = (0..self.bands.len())
            .into_par_iter()
            .map(|b| band_residuals(self.model, &self.bands[b].target, &self.slab(b, x)?))
            .collect::<Result<_>>()?;
        Ok(DVector::from_vec(parts.concat()))
    }

    fn residuals_and_jacobian(&self, x: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>)> {
        let parts: Vec<Evaluated> = (0..self.bands.len())
            .into_par_iter()
            .map(|b| {
                let slab = self.slab(b, x)?;
                let (r, da, ds) =
                    band_residuals_and_jacobian(self.model, &self.bands[b].target, &slab)?;
                Ok((r, da, ds, slab))
            })
            .collect::<Result<_>>()?;
        let n: usize = parts.iter().map(|p| p.0.len()).sum();
        let np = self.n_params();
        let mut res = DVector::zeros(n);
        let mut jac = DMatrix::zeros(n, np);
        let mut k = 0;
        for (band, (r, da, ds, slab)) in self.bands.iter().zip(&parts) {
            let t = slab.sigma_t_per_mm;
            let (s, a) = (slab.albedo * t, (1.0 - slab.albedo) * t);
            let (dads, dada) = (a / (t * t), -s / (t * t));
            for i in 0..r.len() {
                res[k] = r[i];
                for (p, (ps, pa)) in band.pigments.iter().enumerate() {
                    let (dsp, dap) = (ps - band.base.0, pa - band.base.1);
                    jac[(k, p)] = da[i] * (dads * dsp + dada * dap) + ds[i] * (dsp + dap);
                }
                k += 1;
            }
        }
        Ok((res, jac))
    }
}
