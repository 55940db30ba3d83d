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
    /// Stop when the projected gradient's infinity norm (scaled) is below this (box constraints
    /// only; with a total cap the QP step's length is the test).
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
        // Converged when no coordinate can move: each one at a bound that its gradient pushes
        // against (the QP step below covers the cap's coupling).
        let stuck = (0..n).all(|i| {
            let at_lo = x[i] <= constraints.lower[i];
            let at_hi = x[i] >= constraints.upper[i];
            (at_lo && g[i] >= 0.0) || (at_hi && g[i] <= 0.0) || (at_lo && at_hi) || g[i] == 0.0
        });
        // Box constraints only: the scaled projected gradient is the KKT residual.
        let pg = (0..n)
            .filter(|&i| {
                !((x[i] <= constraints.lower[i] && g[i] > 0.0)
                    || (x[i] >= constraints.upper[i] && g[i] < 0.0))
            })
            .map(|i| (g[i] / h[(i, i)].max(1e-300 * max_diag).sqrt()).abs())
            .fold(0.0, f64::max);
        if stuck || (constraints.total.is_none() && pg <= opts.gtol * (1.0 + (2.0 * cost).sqrt())) {
            converged = true;
            break;
        }
        let mut lambda_now = lam;
        for _attempt in 0..30 {
            let Some((step, cap_now)) =
                constrained_step(&h, &g, &x, constraints, lambda_now, max_diag)
            else {
                lambda_now *= 10.0;
                continue;
            };
            cap_active = cap_now;
            // The QP keeps x + step feasible up to rounding; the projection removes the rounding.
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

/// The damped step as an exact convex QP over the feasible set:
/// minimise g.s + 1/2 s^T (H + lambda D) s subject to lower <= x + s <= upper and the total cap,
/// D = diag(H) floored (More's scaling). Solved by a primal active-set method (Nocedal & Wright,
/// *Numerical Optimization*, 2nd ed., algorithm 16.3) started from s = 0, which is feasible.
///
/// Why exact rather than "solve unconstrained, then project": the projection of a scaled
/// Newton step onto the capped simplex need not be a descent direction, and a heuristic active
/// set that fixes coordinates by the sign of the step can stop on a face of the cap where a
/// zero pigment should enter (property test `capped_nnls_matches_face_enumeration`). The QP's
/// step is zero exactly when x satisfies the KKT conditions, so "no step" means "optimal".
/// Returns the step and whether the cap is in the final working set.
fn constrained_step(
    h: &DMatrix<f64>,
    g: &DVector<f64>,
    x: &DVector<f64>,
    constraints: &Constraints,
    lambda: f64,
    max_diag: f64,
) -> Option<(DVector<f64>, bool)> {
    let n = x.len();
    let mut b = h.clone();
    for i in 0..n {
        b[(i, i)] += lambda * h[(i, i)].max(1e-10 * max_diag);
    }
    let in_cap: Vec<bool> = (0..n)
        .map(|i| {
            constraints
                .total
                .as_ref()
                .is_some_and(|c| c.indices.contains(&i))
        })
        .collect();
    let cap_max = constraints.total.as_ref().map(|c| c.max);
    // Working set: Bound::Lower / Bound::Upper per coordinate, and whether the cap is in it.
    #[derive(Clone, Copy, PartialEq)]
    enum Fix {
        Free,
        Lower,
        Upper,
    }
    let mut y = x.clone();
    let mut fix: Vec<Fix> = (0..n)
        .map(|i| {
            if y[i] <= constraints.lower[i] {
                Fix::Lower
            } else if y[i] >= constraints.upper[i] {
                Fix::Upper
            } else {
                Fix::Free
            }
        })
        .collect();
    let cap_sum = |y: &DVector<f64>| -> f64 { (0..n).filter(|&i| in_cap[i]).map(|i| y[i]).sum() };
    let cap_tight = |y: &DVector<f64>| cap_max.is_some_and(|m| cap_sum(y) >= m * (1.0 - 1e-12));
    let mut cap_on = cap_tight(&y);
    for _ in 0..(10 * n + 20) {
        let free: Vec<usize> = (0..n).filter(|&i| fix[i] == Fix::Free).collect();
        let capped_free = free.iter().any(|&i| in_cap[i]);
        // With every capped coordinate fixed, the cap is implied by the bounds: drop it.
        if cap_on && !capped_free {
            cap_on = false;
        }
        // Gradient of the QP at y: g + B (y - x).
        let grad = g + &b * (&y - x);
        let (p, mu) = solve_eqp(&b, &grad, &free, cap_on.then_some(&in_cap))?;
        let p_norm = p.amax();
        let y_norm = y.amax().max(1.0);
        if p_norm <= 1e-14 * y_norm {
            // Stationary on the working set: check the multipliers (KKT sign conditions).
            let mut worst: Option<(f64, Option<usize>)> = None;
            for i in 0..n {
                let gi = grad[i] + if cap_on && in_cap[i] { mu } else { 0.0 };
                let nu = match fix[i] {
                    Fix::Lower => gi,
                    Fix::Upper => -gi,
                    Fix::Free => continue,
                };
                if nu < worst.map_or(0.0, |w| w.0) {
                    worst = Some((nu, Some(i)));
                }
            }
            if cap_on && mu < worst.map_or(0.0, |w| w.0) {
                worst = Some((mu, None));
            }
            match worst {
                None => return Some((&y - x, cap_on)),
                Some((nu, _)) if nu > -1e-14 * (1.0 + grad.amax()) => {
                    return Some((&y - x, cap_on))
                }
                Some((_, Some(i))) => fix[i] = Fix::Free,
                Some((_, None)) => cap_on = false,
            }
            continue;
        }
        // Longest feasible fraction of p, and the constraint that blocks it.
        let mut alpha = 1.0;
        let mut block: Option<(usize, Fix)> = None;
        let mut block_cap = false;
        for &i in &free {
            if p[i] < 0.0 && constraints.lower[i].is_finite() {
                let a = (constraints.lower[i] - y[i]) / p[i];
                if a < alpha {
                    alpha = a.max(0.0);
                    block = Some((i, Fix::Lower));
                }
            } else if p[i] > 0.0 && constraints.upper[i].is_finite() {
                let a = (constraints.upper[i] - y[i]) / p[i];
                if a < alpha {
                    alpha = a.max(0.0);
                    block = Some((i, Fix::Upper));
                }
            }
        }
        if let (Some(m), false) = (cap_max, cap_on) {
            let dp: f64 = (0..n).filter(|&i| in_cap[i]).map(|i| p[i]).sum();
            if dp > 0.0 {
                let a = ((m - cap_sum(&y)) / dp).max(0.0);
                if a < alpha {
                    alpha = a;
                    block = None;
                    block_cap = true;
                }
            }
        }
        y += alpha * &p;
        if let Some((i, side)) = block {
            y[i] = if side == Fix::Lower {
                constraints.lower[i]
            } else {
                constraints.upper[i]
            };
            fix[i] = side;
        } else if block_cap {
            cap_on = true;
        }
    }
    // The iteration limit guards against cycling on degenerate vertices; the point reached is
    // feasible and no worse than s = 0, so it is still a usable step.
    Some((&y - x, cap_on))
}

/// Equality-constrained QP on the free coordinates: minimise grad.p + 1/2 p^T B p with p = 0
/// off `free` and, when `cap` is given, sum of p over the capped free coordinates = 0. Returns
/// p and the cap's multiplier (0 without the cap).
fn solve_eqp(
    b: &DMatrix<f64>,
    grad: &DVector<f64>,
    free: &[usize],
    cap: Option<&Vec<bool>>,
) -> Option<(DVector<f64>, f64)> {
    let n = grad.len();
    let m = free.len();
    if m == 0 {
        return Some((DVector::zeros(n), 0.0));
    }
    let extra = usize::from(cap.is_some());
    let mut k = DMatrix::<f64>::zeros(m + extra, m + extra);
    let mut rhs = DVector::<f64>::zeros(m + extra);
    for (p, &i) in free.iter().enumerate() {
        for (q, &j) in free.iter().enumerate() {
            k[(p, q)] = b[(i, j)];
        }
        rhs[p] = -grad[i];
        if let Some(c) = cap {
            if c[i] {
                k[(p, m)] = 1.0;
                k[(m, p)] = 1.0;
            }
        }
    }
    let sol = k.lu().solve(&rhs)?;
    if sol.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let mut step = DVector::<f64>::zeros(n);
    for (p, &i) in free.iter().enumerate() {
        step[i] = sol[p];
    }
    Some((step, if extra == 1 { sol[m] } else { 0.0 }))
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
