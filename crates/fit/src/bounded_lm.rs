//! A Levenberg-Marquardt solver with real bounds: lower and upper bounds per parameter and an
//! optional cap on the sum of a subset (a recipe's total pigment load, eq. 14's constraint).
//!
//! Why not a reparametrisation: at a recipe's optimum some pigments are exactly zero, and the
//! gradient there points out of the feasible set. A squashing map (x = exp(y), sigmoid) can only
//! approach such a point. Here each iteration identifies the *active set* (parameters at a bound
//! whose gradient pushes them out, and the total cap when the free step would exceed it), solves
//! the damped normal equations on the remaining free subspace (with the cap as an equality
//! through a Lagrange multiplier), and projects the trial point onto the feasible set, so bounds
//! are reached exactly and left again when the gradient turns.
//!
//! Problems are types implementing [`Problem`] (residuals and Jacobian), separate from this
//! solver, so tests and benches can run the same problem with different solvers.

use nalgebra::{DMatrix, DVector};

use crate::error::{FitError, Result};

/// A nonlinear least-squares problem: minimise 1/2 |r(x)|^2.
pub trait Problem: Sync {
    fn n_params(&self) -> usize;
    /// Residuals at x. An `Err` means "x is outside the model's domain": the solver rejects it.
    fn residuals(&self, x: &DVector<f64>) -> Result<DVector<f64>>;
    /// Residuals and Jacobian (rows: residuals, columns: parameters) at x.
    fn residuals_and_jacobian(&self, x: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>)>;
}

/// The feasible set: lower <= x <= upper and, optionally, sum of x[i] for i in `indices` <= max.
#[derive(Debug, Clone, PartialEq)]
pub struct Constraints {
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub total: Option<TotalCap>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct TotalCap {
    pub indices: Vec<usize>,
    pub max: f64,
}

impl Constraints {
    pub fn unbounded(n: usize) -> Self {
        Constraints {
            lower: vec![f64::NEG_INFINITY; n],
            upper: vec![f64::INFINITY; n],
            total: None,
        }
    }
    pub fn non_negative(n: usize) -> Self {
        Constraints {
            lower: vec![0.0; n],
            upper: vec![f64::INFINITY; n],
            total: None,
        }
    }

    /// The nearest feasible point (Euclidean): clamp to the box; if the capped subset still sums
    /// above `max`, shift it down by the tau >= 0 that makes the clamped sum equal `max`.
    pub fn project(&self, x: &DVector<f64>) -> DVector<f64> {
        let mut y = x.clone();
        for i in 0..y.len() {
            y[i] = y[i].clamp(self.lower[i], self.upper[i]);
        }
        if let Some(cap) = &self.total {
            let sum = |tau: f64| -> f64 {
                cap.indices
                    .iter()
                    .map(|&i| (x[i] - tau).clamp(self.lower[i], self.upper[i]))
                    .sum()
            };
            if sum(0.0) > cap.max {
                let mut lo = 0.0;
                let mut hi = cap
                    .indices
                    .iter()
                    .map(|&i| x[i] - self.lower[i])
                    .fold(0.0, f64::max);
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if sum(mid) > cap.max {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                for &i in &cap.indices {
                    y[i] = (x[i] - hi).clamp(self.lower[i], self.upper[i]);
                }
            }
        }
        y
    }

    fn check(&self, n: usize) -> Result<()> {
        if self.lower.len() != n || self.upper.len() != n {
            return Err(FitError::Solver(format!(
                "constraints for {} parameters, problem has {n}",
                self.lower.len()
            )));
        }
        if self.lower.iter().zip(&self.upper).any(|(l, u)| {
            l.partial_cmp(u)
                .is_none_or(|o| o == std::cmp::Ordering::Greater)
        }) {
            return Err(FitError::Solver(
                "a lower bound exceeds its upper bound".into(),
            ));
        }
        if let Some(cap) = &self.total {
            let min_sum: f64 = cap.indices.iter().map(|&i| self.lower[i]).sum();
            if cap.indices.iter().any(|&i| i >= n) || min_sum > cap.max {
                return Err(FitError::Solver(
                    "the total cap is infeasible with the lower bounds".into(),
                ));
            }
        }
        Ok(())
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverOptions {
    pub max_iterations: usize,
    /// Stop when a successful step lowers the cost by less than this fraction.
    pub ftol: f64,
    /// Stop when a step moves x by less than this fraction of |x| (+ xtol).
    pub xtol: f64,
    /// Stop when the projected gradient's infinity norm (scaled) is below this.
    pub gtol: f64,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            max_iterations: 200,
            ftol: 1e-10,
            xtol: 1e-10,
            gtol: 1e-12,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    pub x: DVector<f64>,
    /// 1/2 |r|^2 at x.
    pub cost: f64,
    /// Jacobian evaluations (outer iterations).
    pub iterations: usize,
    pub evaluations: usize,
    /// Indices at a bound at the end (lower or upper).
    pub at_bound: Vec<usize>,
    pub total_cap_active: bool,
    pub converged: bool,
}

fn half_sq(r: &DVector<f64>) -> f64 {
    0.5 * r.norm_squared()
}

/// Minimise 1/2 |r(x)|^2 subject to `constraints`, from `x0` (projected first).
pub fn solve(
    problem: &dyn Problem,
    x0: &DVector<f64>,
    constraints: &Constraints,
    opts: &SolverOptions,
) -> Result<Solution> {
    let n = problem.n_params();
    constraints.check(n)?;
    if x0.len() != n {
        return Err(FitError::Solver(format!(
            "start point has {} values for {n} parameters",
            x0.len()
        )));
    }
    let mut x = constraints.project(x0);
    let (mut r, mut jac) = problem.residuals_and_jacobian(&x)?;
    let mut cost = half_sq(&r);
    if !cost.is_finite() {
        return Err(FitError::Solver(
            "the cost at the start point is not finite".into(),
        ));
    }
    let mut evaluations = 1;
    let mut lambda: Option<f64> = None;
    let mut converged = false;
    let mut iterations = 0;
    let mut cap_active = false;
    let tol_of = |i: usize, x: &DVector<f64>| 1e-12 * (1.0 + x[i].abs());
    'outer: while iterations < opts.max_iterations {
        iterations += 1;
        let g = jac.transpose() * &r;
        let h = jac.transpose() * &jac;
        let max_diag = (0..n).map(|i| h[(i, i)]).fold(0.0, f64::max);
        if max_diag == 0.0 {
            converged = true;
            break;
        }
        let lam = *lambda.get_or_insert(1e-3);
        // Active set: at a bound with the descent direction (-g) pointing outward.
        let free: Vec<usize> = (0..n)
            .filter(|&i| {
                let at_lo = x[i] <= constraints.lower[i] + tol_of(i, &x);
                let at_hi = x[i] >= constraints.upper[i] - tol_of(i, &x);
                !((at_lo && g[i] > 0.0) || (at_hi && g[i] < 0.0) || (at_lo && at_hi))
            })
            .collect();
        // Projected-gradient convergence test (scaled by sqrt(diag H)).
        let pg = free
            .iter()
            .map(|&i| (g[i] / h[(i, i)].max(1e-300 * max_diag).sqrt()).abs())
            .fold(0.0, f64::max);
        if free.is_empty() || pg <= opts.gtol * (1.0 + (2.0 * cost).sqrt()) {
            converged = true;
            break;
        }
        let mut lambda_now = lam;
        for _attempt in 0..30 {
            let Some((step, cap_now)) =
                constrained_step(&h, &g, &x, constraints, &free, lambda_now, max_diag)
            else {
                lambda_now *= 10.0;
                continue;
            };
            cap_active = cap_now;
            let trial = constraints.project(&(&x + &step));
            let actual_step = &trial - &x;
            if actual_step.norm() <= opts.xtol * (x.norm() + opts.xtol) {
                converged = true;
                break 'outer;
            }
            evaluations += 1;
            match problem.residuals(&trial) {
                Ok(rt) if half_sq(&rt).is_finite() && half_sq(&rt) < cost => {
                    let new_cost = half_sq(&rt);
                    let predicted =
                        -(g.dot(&actual_step)) - 0.5 * actual_step.dot(&(&h * &actual_step));
                    let rho = if predicted > 0.0 {
                        (cost - new_cost) / predicted
                    } else {
                        0.5
                    };
                    lambda = Some(
                        (lambda_now * (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3)))
                            .max(1e-12),
                    );
                    let rel = (cost - new_cost) / cost.max(1e-300);
                    x = trial;
                    let (r2, j2) = problem.residuals_and_jacobian(&x)?;
                    evaluations += 1;
                    r = r2;
                    jac = j2;
                    cost = half_sq(&r);
                    if rel <= opts.ftol || cost == 0.0 {
                        converged = true;
                        break 'outer;
                    }
                    continue 'outer;
                }
                _ => {
                    lambda_now *= 4.0;
                }
            }
        }
        // No acceptable step in 30 damping increases: a (constrained) minimum to precision.
        converged = true;
        break;
    }
    let at_bound = (0..n)
        .filter(|&i| {
            x[i] <= constraints.lower[i] + tol_of(i, &x)
                || x[i] >= constraints.upper[i] - tol_of(i, &x)
        })
        .collect();
    if let Some(cap) = &constraints.total {
        let s: f64 = cap.indices.iter().map(|&i| x[i]).sum();
        cap_active = s >= cap.max * (1.0 - 1e-9);
    }
    Ok(Solution {
        x,
        cost,
        iterations,
        evaluations,
        at_bound,
        total_cap_active: cap_active,
        converged,
    })
}

/// The damped step with the active set refined inside it: parameters at a bound that the step
/// would push outward are fixed and the step solved again (a primal active-set iteration), and
/// the total cap is taken as an equality when it is tight and the step would exceed it.
fn constrained_step(
    h: &DMatrix<f64>,
    g: &DVector<f64>,
    x: &DVector<f64>,
    constraints: &Constraints,
    free0: &[usize],
    lambda: f64,
    max_diag: f64,
) -> Option<(DVector<f64>, bool)> {
    let mut free = free0.to_vec();
    let tol = |i: usize| 1e-12 * (1.0 + x[i].abs());
    for _ in 0..=x.len() {
        if free.is_empty() {
            return Some((DVector::zeros(x.len()), false));
        }
        let mut step = solve_free(h, g, &free, lambda, max_diag, None)?;
        let mut cap_eq = false;
        if let Some(cap) = &constraints.total {
            let sum_now: f64 = cap.indices.iter().map(|&i| x[i]).sum();
            let sum_step: f64 = cap.indices.iter().map(|&i| step[i]).sum();
            if sum_now >= cap.max * (1.0 - 1e-9) && sum_step > 0.0 {
                let capped_free: Vec<usize> = free
                    .iter()
                    .copied()
                    .filter(|i| cap.indices.contains(i))
                    .collect();
                if !capped_free.is_empty() {
                    step = solve_free(h, g, &free, lambda, max_diag, Some(&capped_free))?;
                    cap_eq = true;
                }
            }
        }
        let outward: Vec<usize> = free
            .iter()
            .copied()
            .filter(|&i| {
                (x[i] <= constraints.lower[i] + tol(i) && step[i] < 0.0)
                    || (x[i] >= constraints.upper[i] - tol(i) && step[i] > 0.0)
            })
            .collect();
        if outward.is_empty() {
            return Some((step, cap_eq));
        }
        free.retain(|i| !outward.contains(i));
    }
    None
}

/// Damped Gauss-Newton step on the free parameters (others zero):
/// (H_ff + lambda D_ff) s_f = -g_f, D = diag(H) floored (More's scaling); with `equal_sum`, also
/// sum of s over those indices = 0 (KKT system with one multiplier).
fn solve_free(
    h: &DMatrix<f64>,
    g: &DVector<f64>,
    free: &[usize],
    lambda: f64,
    max_diag: f64,
    equal_sum: Option<&[usize]>,
) -> Option<DVector<f64>> {
    let m = free.len();
    let extra = usize::from(equal_sum.is_some());
    let mut a = DMatrix::<f64>::zeros(m + extra, m + extra);
    let mut b = DVector::<f64>::zeros(m + extra);
    for (p, &i) in free.iter().enumerate() {
        for (q, &j) in free.iter().enumerate() {
            a[(p, q)] = h[(i, j)];
        }
        let d = h[(i, i)].max(1e-10 * max_diag);
        a[(p, p)] += lambda * d;
        b[p] = -g[i];
    }
    if let Some(sub) = equal_sum {
        for (p, i) in free.iter().enumerate() {
            if sub.contains(i) {
                a[(p, m)] = 1.0;
                a[(m, p)] = 1.0;
            }
        }
    }
    let sol = a.lu().solve(&b)?;
    if sol.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let mut step = DVector::<f64>::zeros(g.len());
    for (p, &i) in free.iter().enumerate() {
        step[i] = sol[p];
    }
    Some(step)
}

/// Finite-difference Jacobian of `residuals` (forward differences with relative steps), for
/// problems without an analytic one and for checking those that have one.
pub fn numeric_jacobian(
    problem: &dyn Problem,
    x: &DVector<f64>,
    rel_step: f64,
) -> Result<DMatrix<f64>> {
    let r0 = problem.residuals(x)?;
    let mut jac = DMatrix::zeros(r0.len(), x.len());
    for j in 0..x.len() {
        let h = rel_step * x[j].abs().max(1e-8);
        let mut xp = x.clone();
        xp[j] += h;
        let mut xm = x.clone();
        xm[j] -= h;
        let rp = problem.residuals(&xp)?;
        let rm = problem.residuals(&xm)?;
        jac.set_column(j, &((rp - rm) / (2.0 * h)));
    }
    Ok(jac)
}
