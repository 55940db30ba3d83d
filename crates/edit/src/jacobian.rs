//! J_{c -> Lab} by finite differences and its SVD (paper section 8.2): the pseudo-inverse
//! V_Lab = V Sigma^-1 U^T and the split [V_c V_t] of V into colour and colour-neutral directions.
//!
//! The SVD is taken in scaled fractions y_i = c_i / w_i, w_i = max(c_i, floor): the paper's
//! minimum-norm step in absolute fractions moves every pigment by similar absolute amounts and so
//! drives the recipe's minor pigments (often a few 1e-6) negative at once; in relative terms each
//! pigment changes in proportion to how much of it there is, which keeps far more steps inside
//! the gamut. Pigments absent from the recipe enter with the floor weight.

use nalgebra::{DMatrix, DVector};

use crate::appearance::Appearance;
use crate::{EditError, Result};

/// Relative finite-difference step: small against the recipe, large against the table
/// interpolation's round-off.
const REL_STEP: f64 = 0.01;
/// Floor of the step, relative to the total pigment fraction, for pigments the recipe lacks.
const FLOOR_STEP: f64 = 1e-3;
/// Scale of a pigment the recipe lacks (or has very little of), relative to the total.
const WEIGHT_FLOOR: f64 = 1e-3;

/// The colour Jacobian at one recipe and everything derived from its SVD.
#[derive(Debug, Clone)]
pub struct ColorJacobian {
    /// 3 x n: d(L, a, b)/dc.
    pub j: DMatrix<f64>,
    /// n x 3: V_Lab = W V Sigma^-1 U^T (SVD of J W), the Delta c per unit Delta Lab that is
    /// minimum-norm in relative fractions.
    pub pinv: DMatrix<f64>,
    /// n x (n - 3): an orthonormal basis of the colour-neutral directions V_t, in scaled
    /// fractions y (Delta c = W Delta y).
    pub v_t: DMatrix<f64>,
    /// The scale w_i of each fraction.
    pub weights: Vec<f64>,
    /// Singular values, largest first.
    pub singular_values: Vec<f64>,
}

/// d(L, a, b)/dc at `c`: central differences where the fraction allows, forward otherwise (a
/// pigment the recipe lacks cannot go negative).
pub fn lab_jacobian(app: &Appearance, c: &[f64]) -> Result<DMatrix<f64>> {
    let n = c.len();
    let total: f64 = c.iter().sum::<f64>().max(1e-6);
    let mut j = DMatrix::zeros(3, n);
    let lab0 = app.lab(c)?.to_array();
    for i in 0..n {
        let h = (REL_STEP * c[i]).max(FLOOR_STEP * total);
        let mut plus = c.to_vec();
        plus[i] += h;
        let lp = app.lab(&plus)?.to_array();
        let (lm, span) = if c[i] - h >= 0.0 {
            let mut minus = c.to_vec();
            minus[i] -= h;
            (app.lab(&minus)?.to_array(), 2.0 * h)
        } else {
            (lab0, h)
        };
        for k in 0..3 {
            j[(k, i)] = (lp[k] - lm[k]) / span;
        }
    }
    Ok(j)
}

impl ColorJacobian {
    pub fn at(app: &Appearance, c: &[f64]) -> Result<ColorJacobian> {
        let total: f64 = c.iter().sum::<f64>().max(1e-6);
        let w: Vec<f64> = c.iter().map(|&x| x.max(WEIGHT_FLOOR * total)).collect();
        ColorJacobian::from_matrix(lab_jacobian(app, c)?, w)
    }

    /// From J and the fraction scales `w` (all ones: the paper's unscaled SVD).
    pub fn from_matrix(j: DMatrix<f64>, w: Vec<f64>) -> Result<ColorJacobian> {
        let n = j.ncols();
        let j_unscaled = j.clone();
        let j = &j * DMatrix::from_diagonal(&DVector::from_column_slice(&w));
        if n < 3 {
            return Err(EditError::Invalid(format!(
                "the pigment set has {n} pigments besides base; moving along L, a and b needs at least 3"
            )));
        }
        // Pad J to n x n so the SVD returns the full V, null space included.
        let mut padded = DMatrix::zeros(n, n);
        padded.view_mut((0, 0), (3, n)).copy_from(&j);
        let svd = padded.svd(true, true);
        let (u, v_t) = match (svd.u, svd.v_t) {
            (Some(u), Some(v_t)) => (u, v_t),
            _ => {
                return Err(EditError::Invalid(
                    "SVD of the colour Jacobian failed".into(),
                ))
            }
        };
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
        let sv: Vec<f64> = order.iter().map(|&k| svd.singular_values[k]).collect();
        if sv[2] <= 1e-9 * sv[0].max(1e-300) {
            return Err(EditError::Invalid(
                "the pigments cannot move the colour along all three Lab axes here (the colour Jacobian has rank < 3); add pigments of other hues to the recipe".into(),
            ));
        }
        let v = v_t.transpose();
        // V_Lab = V_c Sigma_c^-1 U_c^T (only the three non-zero singular values).
        let mut pinv = DMatrix::zeros(n, 3);
        for &k in order.iter().take(3) {
            let s = svd.singular_values[k];
            let vk = v.column(k);
            let uk = u.column(k).rows(0, 3).into_owned();
            pinv += (vk * uk.transpose()) / s;
        }
        for (i, wi) in w.iter().enumerate() {
            pinv.row_mut(i).scale_mut(*wi);
        }
        let mut v_t_cols = DMatrix::zeros(n, n - 3);
        for (m, &k) in order.iter().skip(3).enumerate() {
            v_t_cols.set_column(m, &v.column(k));
        }
        Ok(ColorJacobian {
            j: j_unscaled,
            weights: w,
            pinv,
            v_t: v_t_cols,
            singular_values: sv,
        })
    }

    /// The same Jacobian with pigment `i` held at its current fraction (weight 0): the active
    /// set step when moving it would need a negative fraction.
    pub fn frozen(&self, i: usize) -> Result<ColorJacobian> {
        let mut w = self.weights.clone();
        w[i] = 0.0;
        ColorJacobian::from_matrix(self.j.clone(), w)
    }

    /// Delta c = V_Lab Delta Lab.
    pub fn delta_c(&self, delta_lab: [f64; 3]) -> DVector<f64> {
        &self.pinv * DVector::from_column_slice(&delta_lab)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pseudo_inverse_and_null_space() {
        let j = DMatrix::from_row_slice(
            3,
            5,
            &[
                1.0, 2.0, 0.0, 0.5, 0.0, 0.0, 1.0, 3.0, 0.0, 1.0, 2.0, 0.0, 1.0, 1.0, 0.5,
            ],
        );
        let cj = ColorJacobian::from_matrix(j.clone(), vec![1.0; 5]).unwrap();
        let eye = &j * &cj.pinv;
        assert!((eye - DMatrix::<f64>::identity(3, 3)).norm() < 1e-10);
        assert!((&j * &cj.v_t).norm() < 1e-10);
        let gram = cj.v_t.transpose() * &cj.v_t;
        assert!((gram - DMatrix::<f64>::identity(2, 2)).norm() < 1e-10);
        // Scaled: still a right inverse, null directions still null after Delta c = W Delta y.
        let w = vec![0.5, 2.0, 1e-3, 1.0, 3.0];
        let cj = ColorJacobian::from_matrix(j.clone(), w.clone()).unwrap();
        assert!((&j * &cj.pinv - DMatrix::<f64>::identity(3, 3)).norm() < 1e-9);
        let wm = DMatrix::from_diagonal(&DVector::from_vec(w));
        assert!((&j * wm * &cj.v_t).norm() < 1e-9);
    }
}
