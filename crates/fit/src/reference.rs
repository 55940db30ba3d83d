//! Reference problems with known optima, shared by the tests and the benches: they check the
//! bounded solver against answers computed independently (closed forms, exhaustive enumeration).

use nalgebra::{DMatrix, DVector};

use crate::bounded_lm::Problem;
use crate::error::Result;

/// Linear least squares |A x - b|^2.
pub struct LinearLsq {
    pub a: DMatrix<f64>,
    pub b: DVector<f64>,
}

impl Problem for LinearLsq {
    fn n_params(&self) -> usize {
        self.a.ncols()
    }
    fn residuals(&self, x: &DVector<f64>) -> Result<DVector<f64>> {
        Ok(&self.a * x - &self.b)
    }
    fn residuals_and_jacobian(&self, x: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>)> {
        Ok((&self.a * x - &self.b, self.a.clone()))
    }
}

/// The exact minimiser of |A x - b|^2 over {x >= 0, sum x <= cap} by enumerating every face of
/// the feasible set (which coordinates are zero; whether the cap is tight): the optimum of a
/// convex quadratic lies in the relative interior of one face, where it is the face's
/// unconstrained (or sum-constrained) least-squares solution. Exponential in n: n <= 8.
pub fn brute_force_capped_nnls(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    cap: f64,
) -> (DVector<f64>, f64) {
    let n = a.ncols();
    let mut best = (
        DVector::zeros(n),
        (a * DVector::zeros(n) - b).norm_squared(),
    );
    for mask in 1u32..(1 << n) {
        let idx: Vec<usize> = (0..n).filter(|i| mask & (1 << i) != 0).collect();
        let sub = DMatrix::from_fn(a.nrows(), idx.len(), |r, c| a[(r, idx[c])]);
        let ata = sub.transpose() * &sub;
        let atb = sub.transpose() * b;
        for with_cap in [false, true] {
            let m = idx.len();
            let sol = if with_cap {
                let mut k = DMatrix::zeros(m + 1, m + 1);
                k.view_mut((0, 0), (m, m)).copy_from(&ata);
                let mut rhs = DVector::zeros(m + 1);
                rhs.rows_mut(0, m).copy_from(&atb);
                for i in 0..m {
                    k[(i, m)] = 1.0;
                    k[(m, i)] = 1.0;
                }
                rhs[m] = cap;
                k.lu().solve(&rhs).map(|s| s.rows(0, m).into_owned())
            } else {
                ata.clone().lu().solve(&atb)
            };
            let Some(s) = sol else { continue };
            if s.iter().any(|v| *v < -1e-12) || s.sum() > cap * (1.0 + 1e-12) {
                continue;
            }
            let mut x = DVector::zeros(n);
            for (k, &i) in idx.iter().enumerate() {
                x[i] = s[k].max(0.0);
            }
            let c = (a * &x - b).norm_squared();
            if c < best.1 {
                best = (x, c);
            }
        }
    }
    best
}

/// Rosenbrock's residuals r = (10 (x1 - x0^2), 1 - x0). With x0 <= 0.5 the optimum is
/// (0.5, 0.25), cost 1/2 * 0.25 = 0.125, with the bound active.
pub struct Rosenbrock;

impl Problem for Rosenbrock {
    fn n_params(&self) -> usize {
        2
    }
    fn residuals(&self, x: &DVector<f64>) -> Result<DVector<f64>> {
        Ok(DVector::from_vec(vec![
            10.0 * (x[1] - x[0] * x[0]),
            1.0 - x[0],
        ]))
    }
    fn residuals_and_jacobian(&self, x: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>)> {
        let j = DMatrix::from_row_slice(2, 2, &[-20.0 * x[0], 10.0, -1.0, 0.0]);
        Ok((self.residuals(x)?, j))
    }
}
