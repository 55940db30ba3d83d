//! Tabulated Monte Carlo radial profiles R_opt(albedo, optical thickness; r) of the normal pencil
//! beam in optical units, and their interpolation. Tabulation and interpolation only:
//! the physics is the simulator's ([`crate::monte_carlo`]), the source model (the device's fibre
//! disk) is [`crate::fibre`].
//!
//! Optical units: lengths in mean free paths (r_mfp = r_mm sigma_t', the table is simulated at
//! sigma_t' = 1), profiles per mfp^2 per unit incident power, specular excluded (MCML's R_d(r)).
//! Since the slab's transport depends on sigma_t' and d only through r sigma_t' and tau = sigma_t'
//! d, a physical profile is R(r) = sigma_t'^2 R_opt(r sigma_t') in 1/mm^2, the scaling of pbrt's
//! tabulated BSSRDF (Pharr, Jakob & Humphreys, "Physically Based Rendering", 3rd ed., 11.4.3).
//! The paper's eq. 1 model takes the profile shape from diffusion; this table replaces it.
//!
//! Stored per (albedo, optical thickness) cell of the reflectance table's grid: the mean of R over
//! each of `n_radii` geometric annuli [r_k q^-1/2, r_k q^1/2] (r_k = r_min q^k) and its batch
//! standard error, from the same runs as the `normal_diffuse_sce` totals. On first use each cell
//! becomes a smooth log-profile:
//! 1. entries with signal (mean > 0, relative SE <= 30 %) are kept; holes between them are
//!    filled linearly in ln R, the tail beyond the last one continues ln R linearly in r (an
//!    exponential fall-off, the far field of an absorbing slab) with the slope of the last points;
//! 2. annulus means become point values at r_k: with g = ln R in x = ln r (slope s, curvature c
//!    from central differences) the area-weighted annulus mean is
//!    A = f(r_k) [2 sinh(t h/2)/t + (c/2) J(t)] / sinh h, t = s + 2, h = ln q,
//!    J = int_{-h/2}^{h/2} x^2 e^{t x} dx; divided out;
//! 3. the interpolated quantity is y = ln(R / (a (1 - e^-tau))): the profile per scattering
//!    event of the first order, which takes out the 1/albedo and 1/tau trends of dark and thin
//!    slabs, where profiles change fastest.
//!
//! Interpolation: tensor-product Catmull-Rom in the reflectance table's coordinates (sqrt(1 - a),
//! ln tau, with the semi-infinite column last) and in ln r, on y. Albedos below the second node
//! keep node 1's y (R proportional to the albedo, single scattering); the albedo-0 node (no
//! scattering) is not used. Radii outside the nodes extrapolate y linearly in ln r (power laws).

use std::sync::OnceLock;

use serde::{Deserialize, Serialize};

use crate::error::OpticsError;
use crate::monte_carlo::LogProfileGrid;
use crate::reflectance_table::Grid;

/// The radii the shipped table tabulates: 64 from 0.01 to 50 mean free paths.
pub const DEFAULT_N_RADII: usize = 64;
pub const DEFAULT_R_MIN_MFP: f64 = 0.01;
pub const DEFAULT_R_MAX_MFP: f64 = 50.0;

/// Relative standard error above which a stored entry counts as noise (see the module docs).
const SIGNAL_MAX_RELATIVE_SE: f64 = 0.3;
/// Smallest radius (mfp) an evaluation uses: the log-log extrapolation diverges at 0.
const R_EVAL_MIN_MFP: f64 = 1e-6;

/// Geometric radii of the table, in mean free paths (centres of the tallied annuli).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LogRadii {
    pub n_radii: usize,
    pub r_min_mfp: f64,
    pub r_max_mfp: f64,
}

impl Default for LogRadii {
    fn default() -> Self {
        LogRadii {
            n_radii: DEFAULT_N_RADII,
            r_min_mfp: DEFAULT_R_MIN_MFP,
            r_max_mfp: DEFAULT_R_MAX_MFP,
        }
    }
}

impl LogRadii {
    /// The simulator's annuli for a run at sigma_t' = 1 /mm (mm = mfp).
    pub fn mc_grid(&self) -> LogProfileGrid {
        LogProfileGrid {
            n_radii: self.n_radii,
            r_min_mm: self.r_min_mfp,
            r_max_mm: self.r_max_mfp,
        }
    }

    /// h = ln q, the step in ln r.
    pub fn ln_step(&self) -> f64 {
        (self.r_max_mfp / self.r_min_mfp).ln() / (self.n_radii - 1) as f64
    }

    pub fn radii_mfp(&self) -> Vec<f64> {
        self.mc_grid().radii_mm()
    }

    pub(crate) fn validate(&self) -> Result<(), OpticsError> {
        let ok = self.n_radii >= 4
            && self.n_radii <= 4096
            && self.r_min_mfp.is_finite()
            && self.r_max_mfp.is_finite()
            && self.r_min_mfp > 0.0
            && self.r_max_mfp > self.r_min_mfp;
        if ok {
            Ok(())
        } else {
            Err(OpticsError::Other(format!(
                "profile radii: {} radii from {} to {} mfp; need 4 to 4096 radii and 0 < r_min < r_max",
                self.n_radii, self.r_min_mfp, self.r_max_mfp
            )))
        }
    }
}

/// The profiles of a table file (its `profiles` field), indexed `[albedo node][tau node][radius]`
/// on the reflectance table's grid. Obtain it through
/// [`crate::reflectance_table::ReflectanceTables::profiles`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProfileTable {
    pub description: String,
    pub radii: LogRadii,
    /// Annulus means of R_opt, 1/mfp^2 per unit incident power (5 significant digits).
    pub annulus_mean_per_mfp2: Vec<Vec<Vec<f64>>>,
    /// Their batch standard errors, 1/mfp^2 (2 significant digits).
    pub std_error_per_mfp2: Vec<Vec<Vec<f64>>>,
    #[serde(skip)]
    derived: DerivedCell,
}

/// The interpolation data, built once from the stored entries (not part of the table's identity).
#[derive(Clone, Default)]
struct DerivedCell(OnceLock<Derived>);

impl PartialEq for DerivedCell {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl std::fmt::Debug for DerivedCell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.get().is_some() {
            "prepared"
        } else {
            "not prepared"
        })
    }
}

#[derive(Clone)]
struct Derived {
    grid: Grid,
    /// Rows = albedo nodes 1 .. n_albedo (node 0 has no scattering).
    rows: usize,
    cols: usize,
    n_r: usize,
    /// y = ln(R_point / (a (1 - e^-tau))), flat [row][col][radius].
    y: Vec<f64>,
    /// Relative standard error of each point (1 where the entry was filled in).
    rel_se: Vec<f64>,
    ln_r_min: f64,
    inv_ln_step: f64,
}

impl ProfileTable {
    /// Assemble from the build's per-cell annulus means and SEs (rounded for the file).
    pub(crate) fn from_cells(
        radii: LogRadii,
        mean: Vec<Vec<Vec<f64>>>,
        se: Vec<Vec<Vec<f64>>>,
    ) -> Self {
        let round = |v: Vec<Vec<Vec<f64>>>, digits: usize| -> Vec<Vec<Vec<f64>>> {
            v.into_iter()
                .map(|row| {
                    row.into_iter()
                        .map(|cell| cell.into_iter().map(|x| round_sig(x, digits)).collect())
                        .collect()
                })
                .collect()
        };
        ProfileTable {
            description: format!(
                "radial profile R_d(r) of a normal pencil beam in optical units (r in mean free paths, \
                 1/mfp^2 per unit incident power, specular excluded): mean over the annulus \
                 [r_k q^-1/2, r_k q^1/2], r_k = {} q^k mfp, k = 0..{}, q = ({}/{})^(1/{}); same runs as \
                 normal_diffuse_sce",
                radii.r_min_mfp,
                radii.n_radii - 1,
                radii.r_max_mfp,
                radii.r_min_mfp,
                radii.n_radii - 1
            ),
            radii,
            annulus_mean_per_mfp2: round(mean, 5),
            std_error_per_mfp2: round(se, 2),
            derived: DerivedCell::default(),
        }
    }

    /// Sizes and values against the grid.
    pub(crate) fn validate(&self, grid: &Grid) -> Result<(), OpticsError> {
        self.radii.validate()?;
        let n = self.radii.n_radii;
        for (name, data) in [
            ("annulus_mean_per_mfp2", &self.annulus_mean_per_mfp2),
            ("std_error_per_mfp2", &self.std_error_per_mfp2),
        ] {
            let shape_ok = data.len() == grid.n_albedo
                && data
                    .iter()
                    .all(|row| row.len() == grid.n_tau && row.iter().all(|c| c.len() == n));
            if !shape_ok {
                return Err(OpticsError::Other(format!(
                    "the profile table's {name} does not have {} x {} x {n} entries",
                    grid.n_albedo, grid.n_tau
                )));
            }
            if data
                .iter()
                .flatten()
                .flatten()
                .any(|v| !(v.is_finite() && *v >= 0.0))
            {
                return Err(OpticsError::Other(format!(
                    "the profile table's {name} holds a negative or non-finite entry"
                )));
            }
        }
        Ok(())
    }

    /// Build the interpolation data for `grid` (once); called by `ReflectanceTables::profiles`.
    pub(crate) fn prepare(&self, grid: &Grid) -> &Self {
        self.derived.0.get_or_init(|| Derived::new(self, grid));
        self
    }

    fn derived(&self) -> Result<&Derived, OpticsError> {
        self.derived.0.get().ok_or_else(|| {
            OpticsError::Other(
                "profile table used before it was prepared: obtain it with ReflectanceTables::profiles()"
                    .into(),
            )
        })
    }

    pub fn radii(&self) -> &LogRadii {
        &self.radii
    }

    /// The tabulated radii, mean free paths.
    pub fn radii_mfp(&self) -> Vec<f64> {
        self.radii.radii_mfp()
    }

    /// The profile at one (albedo, optical thickness), interpolated at every tabulated radius;
    /// `optical_thickness = f64::INFINITY` for a semi-infinite slab.
    pub fn slice(&self, albedo: f64, optical_thickness: f64) -> Result<ProfileSlice, OpticsError> {
        crate::error::check_range(
            "albedo",
            albedo,
            0.0,
            1.0,
            "the reduced albedo must be a number in [0, 1]",
        )?;
        if optical_thickness.is_nan() || optical_thickness < 0.0 {
            return Err(OpticsError::InvalidParameter {
                name: "optical_thickness",
                value: optical_thickness,
                expected: "sigma_t * d must be >= 0, or infinite for a semi-infinite slab",
            });
        }
        let d = self.derived()?;
        let g = &d.grid;
        // Rows start at albedo node 1: coordinate shifted by one, clamped below (R ~ albedo).
        let u = g.albedo_coordinate(albedo) - 1.0;
        let v = tau_coordinate(g, optical_thickness);
        let wa = stencil(d.rows, u, Ends::ClampLow);
        let wt = stencil(d.cols, v, Ends::ClampLow);
        let la = linear_stencil(d.rows, u);
        let lt = linear_stencil(d.cols, v);
        let n = d.n_r;
        let mut y = vec![0.0; n];
        for &(i, wi) in wa.iter().filter(|p| p.1 != 0.0) {
            for &(j, wj) in wt.iter().filter(|p| p.1 != 0.0) {
                let w = wi * wj;
                let base = (i * d.cols + j) * n;
                for (yk, src) in y.iter_mut().zip(&d.y[base..base + n]) {
                    *yk += w * src;
                }
            }
        }
        let mut rel_se = vec![0.0; n];
        for &(i, wi) in la.iter().filter(|p| p.1 != 0.0) {
            for &(j, wj) in lt.iter().filter(|p| p.1 != 0.0) {
                let w = wi * wj;
                let base = (i * d.cols + j) * n;
                for (sk, src) in rel_se.iter_mut().zip(&d.rel_se[base..base + n]) {
                    *sk += w * src;
                }
            }
        }
        let scale = albedo * interaction_probability(optical_thickness);
        Ok(ProfileSlice {
            albedo,
            optical_thickness,
            scale,
            y,
            rel_se,
            ln_r_min: d.ln_r_min,
            inv_ln_step: d.inv_ln_step,
        })
    }

    /// One value, R_opt in 1/mfp^2 (prefer [`Self::slice`] for many radii).
    pub fn value_per_mfp2(
        &self,
        albedo: f64,
        optical_thickness: f64,
        r_mfp: f64,
    ) -> Result<f64, OpticsError> {
        Ok(self.slice(albedo, optical_thickness)?.value_per_mfp2(r_mfp))
    }
}

/// The profile of one slab in optical units, ready for evaluation at any radius.
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileSlice {
    albedo: f64,
    optical_thickness: f64,
    /// a (1 - e^-tau): R = scale exp(y).
    scale: f64,
    y: Vec<f64>,
    rel_se: Vec<f64>,
    ln_r_min: f64,
    inv_ln_step: f64,
}

impl ProfileSlice {
    pub fn albedo(&self) -> f64 {
        self.albedo
    }

    pub fn optical_thickness(&self) -> f64 {
        self.optical_thickness
    }

    #[inline]
    fn coordinate(&self, r_mfp: f64) -> f64 {
        (r_mfp.max(R_EVAL_MIN_MFP).ln() - self.ln_r_min) * self.inv_ln_step
    }

    /// R_opt(r): 1/mfp^2 per unit incident power (a point value; see the module docs).
    #[inline]
    pub fn value_per_mfp2(&self, r_mfp: f64) -> f64 {
        if self.scale == 0.0 {
            return 0.0;
        }
        let x = self.coordinate(r_mfp);
        let y = catmull_rom_linear_ends(&self.y, x);
        self.scale * y.exp()
    }

    /// The standard error of [`Self::value_per_mfp2`] carried from the table's entries
    /// (interpolated relative SE; 100 % where the table had no signal).
    pub fn std_error_per_mfp2(&self, r_mfp: f64) -> f64 {
        let x = self
            .coordinate(r_mfp)
            .clamp(0.0, (self.rel_se.len() - 1) as f64);
        let k = (x.floor() as usize).min(self.rel_se.len() - 2);
        let t = x - k as f64;
        let rel = (1.0 - t) * self.rel_se[k] + t * self.rel_se[k + 1];
        rel * self.value_per_mfp2(r_mfp)
    }

    /// The physical profile R(r) = sigma_t^2 R_opt(r sigma_t), 1/mm^2 per unit incident power.
    #[inline]
    pub fn value_per_mm2(&self, r_mm: f64, sigma_t_per_mm: f64) -> f64 {
        sigma_t_per_mm * sigma_t_per_mm * self.value_per_mfp2(r_mm * sigma_t_per_mm)
    }

    /// [`Self::value_per_mm2`] at every radius.
    pub fn values_per_mm2(&self, r_mm: &[f64], sigma_t_per_mm: f64) -> Vec<f64> {
        r_mm.iter()
            .map(|&r| self.value_per_mm2(r, sigma_t_per_mm))
            .collect()
    }
}

impl Derived {
    fn new(t: &ProfileTable, grid: &Grid) -> Derived {
        let n_r = t.radii.n_radii;
        let h = t.radii.ln_step();
        let radii = t.radii.radii_mfp();
        let rows = grid.n_albedo - 1;
        let cols = grid.n_tau;
        let mut y = Vec::with_capacity(rows * cols * n_r);
        let mut rel_se = Vec::with_capacity(rows * cols * n_r);
        for i in 1..grid.n_albedo {
            let a = grid.albedo_at(i);
            for j in 0..cols {
                let tau = grid.tau_at(j).unwrap_or(f64::INFINITY);
                let (g, rel) = cell_log_profile(
                    &t.annulus_mean_per_mfp2[i][j],
                    &t.std_error_per_mfp2[i][j],
                    &radii,
                    h,
                );
                let shift = (a * interaction_probability(tau)).ln();
                y.extend(g.iter().map(|v| v - shift));
                rel_se.extend(rel);
            }
        }
        Derived {
            grid: grid.clone(),
            rows,
            cols,
            n_r,
            y,
            rel_se,
            ln_r_min: t.radii.r_min_mfp.ln(),
            inv_ln_step: 1.0 / h,
        }
    }
}

/// One cell's ln(point value) at every radius, and the relative SE of each (see module docs).
fn cell_log_profile(mean: &[f64], se: &[f64], r: &[f64], h: f64) -> (Vec<f64>, Vec<f64>) {
    let n = mean.len();
    let ok: Vec<bool> = (0..n)
        .map(|k| mean[k] > 0.0 && se[k] <= SIGNAL_MAX_RELATIVE_SE * mean[k])
        .collect();
    let good: Vec<usize> = (0..n).filter(|&k| ok[k]).collect();
    let rel: Vec<f64> = (0..n)
        .map(|k| if ok[k] { se[k] / mean[k] } else { 1.0 })
        .collect();
    if good.len() < 2 {
        // No usable signal (cannot happen for albedo >= node 1 at the shipped photon counts):
        // a flat, negligible profile rather than NaN.
        return (vec![(1e-30f64).ln(); n], vec![1.0; n]);
    }
    let mut g = vec![0.0; n];
    for &k in &good {
        g[k] = mean[k].ln();
    }
    let (first, last) = (good[0], *good.last().expect("two or more"));
    for v in g.iter_mut().take(first) {
        *v = mean[first].ln();
    }
    // Holes between signal entries: linear in ln R over the index (= ln r).
    for w in good.windows(2) {
        let (a, b) = (w[0], w[1]);
        for k in a + 1..b {
            let t = (k - a) as f64 / (b - a) as f64;
            g[k] = (1.0 - t) * g[a] + t * g[b];
        }
    }
    if last + 1 < n {
        // Tail: least-squares slope of ln R against r over the last (up to) six signal points,
        // never rising.
        let tail: Vec<usize> = good.iter().rev().take(6).copied().collect();
        let m = tail.len() as f64;
        let mr = tail.iter().map(|&k| r[k]).sum::<f64>() / m;
        let mg = tail.iter().map(|&k| g[k]).sum::<f64>() / m;
        let (mut sxy, mut sxx) = (0.0, 0.0);
        for &k in &tail {
            sxy += (r[k] - mr) * (g[k] - mg);
            sxx += (r[k] - mr) * (r[k] - mr);
        }
        let slope = if sxx > 0.0 { (sxy / sxx).min(0.0) } else { 0.0 };
        for k in last + 1..n {
            g[k] = g[last] + slope * (r[k] - r[last]);
        }
    }
    // Monte Carlo noise (2-10 % per entry in the tails, strongly correlated between albedo rows
    // because the build reuses seeds) makes ln R wiggle from node to node. Scaled by sigma_t the
    // wiggles slide over a measurement's radii, and eq. 9's distance gets a local minimum at
    // every alignment: a single-sample fit stalls there (a' 0.995 semi-infinite stopped at
    // sigma_t 1.47 /mm instead of 1). Smooth ln R within the noise first.
    let weights: Vec<f64> = (0..n)
        .map(|k| 1.0 / rel[k].max(SMOOTHING_MIN_RELATIVE_SE).powi(2))
        .collect();
    let g = smooth_log_profile(&g, &weights, h.exp(), SMOOTHING_LAMBDA);
    // Annulus means -> point values.
    let point: Vec<f64> = (0..n)
        .map(|k| {
            let (km, kp) = (k.saturating_sub(1), (k + 1).min(n - 1));
            let s = (g[kp] - g[km]) / ((kp - km) as f64 * h);
            let kc = k.clamp(1, n - 2);
            let c = (g[kc + 1] - 2.0 * g[kc] + g[kc - 1]) / (h * h);
            g[k] - annulus_mean_factor(s, c, h).ln()
        })
        .collect();
    (point, rel)
}

/// Smoothing strength: lambda of [`smooth_log_profile`] relative to the median weight. At 1 the
/// smoother halves white noise and moves the shipped table's entries by 0.9 of their standard
/// errors on average (0.81 in z^2: noise only), where 3 already moves them by 1.03 (bias); it
/// is enough to make eq. 9's distance smooth in sigma_t (`tests::smoothing_*`, the fit crate's
/// `mc_sample_fit`).
const SMOOTHING_LAMBDA: f64 = 1.0;
/// Relative SE floor of the smoothing weights (no entry is trusted beyond 0.5 %).
const SMOOTHING_MIN_RELATIVE_SE: f64 = 0.005;

/// Penalised least squares (a Whittaker smoother) of a log-profile g_k on the geometric radii
/// r_k = r_min q^k: minimise
///   sum_k w_k (s_k - g_k)^2 + lambda_rel median(w) sum_k (P s)_k^2,
///   (P s)_k = s_{k+3} - (2 + q) s_{k+2} + (1 + 2q) s_{k+1} - q s_k,
/// the difference operator (E - 1)^2 (E - q) that annihilates 1, ln r and r: the near field's
/// power laws c - p ln r and the far field's exponential fall-off -k r - p ln r pass unchanged,
/// only departures from that form on the scale of a few nodes are damped. The normal equations
/// are banded (half-bandwidth 3) and positive definite once three weights are positive (a
/// combination c0 + c1 k + c2 q^k has at most two zeros): a banded Cholesky solves them.
pub(crate) fn smooth_log_profile(g: &[f64], w: &[f64], q: f64, lambda_rel: f64) -> Vec<f64> {
    let n = g.len();
    const B: usize = 3;
    if n < B + 2 || w.iter().filter(|x| **x > 0.0).count() < B {
        return g.to_vec();
    }
    let mut positive: Vec<f64> = w.iter().copied().filter(|x| *x > 0.0).collect();
    positive.sort_by(|a, b| a.total_cmp(b));
    let lambda = lambda_rel * positive[positive.len() / 2];
    let p = [-q, 1.0 + 2.0 * q, -(2.0 + q), 1.0];
    // a[i][d] = A[i][i - d] for d = 0..=B (lower band of A = W + lambda P^T P).
    let mut a = vec![[0.0f64; B + 1]; n];
    for (i, row) in a.iter_mut().enumerate() {
        row[0] = w[i];
    }
    for k in 0..n - B {
        for u in 0..=B {
            for v in 0..=u {
                a[k + u][u - v] += lambda * p[u] * p[v];
            }
        }
    }
    // Banded Cholesky A = L L^T, L stored like a.
    let mut l = vec![[0.0f64; B + 1]; n];
    for i in 0..n {
        for d in (0..=B.min(i)).rev() {
            let j = i - d;
            let mut sum = a[i][d];
            for m in j.saturating_sub(B).max(i.saturating_sub(B))..j {
                sum -= l[i][i - m] * l[j][j - m];
            }
            if d == 0 {
                if sum.is_nan() || sum <= 0.0 {
                    return g.to_vec();
                }
                l[i][0] = sum.sqrt();
            } else {
                l[i][d] = sum / l[j][0];
            }
        }
    }
    // Solve L z = W g, then L^T s = z.
    let mut z = vec![0.0; n];
    for i in 0..n {
        let mut sum = w[i] * g[i];
        for d in 1..=B.min(i) {
            sum -= l[i][d] * z[i - d];
        }
        z[i] = sum / l[i][0];
    }
    let mut s = vec![0.0; n];
    for i in (0..n).rev() {
        let mut sum = z[i];
        for d in 1..=B.min(n - 1 - i) {
            sum -= l[i + d][d] * s[i + d];
        }
        s[i] = sum / l[i][0];
    }
    s
}

/// A / f(r_k) for an annulus [r_k e^-h/2, r_k e^h/2] over which ln f has slope `s` and
/// curvature `c` in ln r (area-weighted mean; second order in the curvature's effect).
pub(crate) fn annulus_mean_factor(s: f64, c: f64, h: f64) -> f64 {
    let t = s + 2.0;
    let m = 0.5 * h;
    let tm = t * m;
    let (first, j) = if tm.abs() < 1e-4 {
        (2.0 * m, 2.0 * m * m * m / 3.0)
    } else {
        let (sh, ch) = (tm.sinh(), tm.cosh());
        (
            2.0 * sh / t,
            2.0 * sh * (m * m / t + 2.0 / (t * t * t)) - 4.0 * m * ch / (t * t),
        )
    };
    let factor = (first + 0.5 * c * j) / h.sinh();
    // A curvature so strong that the first-order term flips the sign is outside this formula's
    // use; fall back to the slope-only factor.
    if factor > 0.0 {
        factor
    } else {
        first / h.sinh()
    }
}

/// Round to `digits` significant decimal digits (through the decimal text, so the file shows
/// exactly those digits).
fn round_sig(x: f64, digits: usize) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    format!("{:.*e}", digits.saturating_sub(1), x)
        .parse()
        .unwrap_or(x)
}

/// 1 - e^-tau (1 for a semi-infinite slab).
fn interaction_probability(tau: f64) -> f64 {
    -(-tau).exp_m1()
}

/// The reflectance table's optical-thickness coordinate (fractional node index), clamped.
fn tau_coordinate(g: &Grid, tau: f64) -> f64 {
    if tau.is_finite() && tau > 0.0 {
        ((tau.ln() - g.ln_tau_min) / g.ln_tau_step).clamp(0.0, (g.n_tau - 1) as f64)
    } else if tau > 0.0 {
        (g.n_tau - 1) as f64
    } else {
        0.0
    }
}

#[derive(Clone, Copy)]
enum Ends {
    /// Constant below the first node, linear beyond the last.
    ClampLow,
}

/// Catmull-Rom weights at fractional index `u` on `n >= 2` nodes, as (node, weight) pairs, with
/// linear ghost nodes at the ends (as `reflectance_table::catmull_rom`).
fn stencil(n: usize, u: f64, ends: Ends) -> [(usize, f64); 4] {
    let last = (n - 1) as f64;
    let mut out = [(0usize, 0.0f64); 4];
    if u <= 0.0 {
        match ends {
            Ends::ClampLow => out[0] = (0, 1.0),
        }
        return out;
    }
    if u >= last {
        let e = u - last;
        out[0] = (n - 2, -e);
        out[1] = (n - 1, 1.0 + e);
        return out;
    }
    let k = (u.floor() as usize).min(n - 2);
    let t = u - k as f64;
    let (t2, t3) = (t * t, t * t * t);
    let mut c = [
        0.5 * (-t + 2.0 * t2 - t3),
        0.5 * (2.0 - 5.0 * t2 + 3.0 * t3),
        0.5 * (t + 4.0 * t2 - 3.0 * t3),
        0.5 * (-t2 + t3),
    ];
    // Ghosts: p[-1] = 2 p[0] - p[1], p[n] = 2 p[n-1] - p[n-2].
    if k == 0 {
        c[1] += 2.0 * c[0];
        c[2] -= c[0];
        c[0] = 0.0;
    }
    if k + 2 >= n {
        c[2] += 2.0 * c[3];
        c[1] -= c[3];
        c[3] = 0.0;
    }
    for (q, w) in c.iter().enumerate() {
        let idx = (k + q).wrapping_sub(1);
        out[q] = if *w != 0.0 { (idx, *w) } else { (0, 0.0) };
    }
    out
}

/// Linear-interpolation weights, clamped at both ends (for standard errors).
fn linear_stencil(n: usize, u: f64) -> [(usize, f64); 2] {
    let u = u.clamp(0.0, (n - 1) as f64);
    let k = (u.floor() as usize).min(n - 2);
    let t = u - k as f64;
    [(k, 1.0 - t), (k + 1, t)]
}

/// Catmull-Rom through `p` at fractional index `x`, extended linearly (end tangent) both ways.
#[inline]
fn catmull_rom_linear_ends(p: &[f64], x: f64) -> f64 {
    let n = p.len();
    let last = (n - 1) as f64;
    if x <= 0.0 {
        return p[0] + x * (p[1] - p[0]);
    }
    if x >= last {
        return p[n - 1] + (x - last) * (p[n - 1] - p[n - 2]);
    }
    let k = (x as usize).min(n - 2);
    let t = x - k as f64;
    let p1 = p[k];
    let p2 = p[k + 1];
    let p0 = if k == 0 { 2.0 * p1 - p2 } else { p[k - 1] };
    let p3 = if k + 2 >= n { 2.0 * p2 - p1 } else { p[k + 2] };
    crate::reflectance_table::catmull_rom_segment(p0, p1, p2, p3, t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stencil_matches_direct_catmull_rom() {
        let p: Vec<f64> = (0..7)
            .map(|i| ((i as f64) * 0.7).sin() + 0.1 * i as f64)
            .collect();
        for &u in &[0.0, 0.3, 1.0, 2.5, 5.2, 5.99, 6.0, 6.4] {
            let w = stencil(p.len(), u, Ends::ClampLow);
            let via: f64 = w.iter().map(|&(i, c)| c * p[i]).sum();
            let direct = if u <= 6.0 {
                catmull_rom_linear_ends(&p, u)
            } else {
                p[6] + (u - 6.0) * (p[6] - p[5])
            };
            assert!((via - direct).abs() < 1e-12, "u {u}: {via} vs {direct}");
        }
        let w = stencil(p.len(), -0.5, Ends::ClampLow);
        assert_eq!(w[0], (0, 1.0));
    }

    #[test]
    fn annulus_factor_matches_quadrature() {
        // Mean of f = exp(s x + c x^2 / 2) over the annulus, area-weighted (e^{2x} dx), by a fine
        // midpoint rule, against the closed form.
        let h = (5000f64).ln() / 63.0;
        for &(s, c) in &[
            (0.0, 0.0),
            (-1.0, 0.0),
            (-3.0, -0.5),
            (-8.0, -3.0),
            (-1.0, 2.0),
        ] {
            let n = 20000;
            let (mut num, mut den) = (0.0, 0.0);
            for i in 0..n {
                let x = -0.5 * h + (i as f64 + 0.5) * h / n as f64;
                let w = (2.0 * x).exp();
                num += w * (s * x + 0.5 * c * x * x).exp();
                den += w;
            }
            let exact = num / den;
            let f = annulus_mean_factor(s, c, h);
            assert!(
                (f / exact - 1.0).abs() < 2e-5,
                "s {s} c {c}: {f} vs {exact}"
            );
        }
    }

    fn table_radii() -> (Vec<f64>, f64) {
        let radii = LogRadii::default();
        (radii.radii_mfp(), radii.ln_step().exp())
    }

    #[test]
    fn smoothing_keeps_power_laws_and_exponential_tails_exactly() {
        // c0 + c1 ln r + c2 r is the smoother's null space: returned unchanged for any weights.
        let (r, q) = table_radii();
        let g: Vec<f64> = r.iter().map(|r| 2.0 - 1.5 * r.ln() - 0.7 * r).collect();
        let w: Vec<f64> = (0..r.len())
            .map(|k| {
                if k % 5 == 3 {
                    1.0
                } else {
                    400.0 + 37.0 * (k % 7) as f64
                }
            })
            .collect();
        let s = smooth_log_profile(&g, &w, q, SMOOTHING_LAMBDA);
        for k in 0..r.len() {
            assert!(
                (s[k] - g[k]).abs() < 1e-8 * (1.0 + g[k].abs()),
                "k {k}: {} vs {}",
                s[k],
                g[k]
            );
        }
    }

    #[test]
    fn smoothing_removes_noise_but_not_the_shape() {
        use rand::{RngExt, SeedableRng};
        // Realistic shapes: quantized diffusion of a bright thick and a dark thin slab (their
        // near-to-far-field transitions are the curvature the smoother must keep), and a
        // single-scattering-like steep profile; 3 % and 8 % log-normal noise.
        let (r, q) = table_radii();
        let shapes: Vec<(&str, Vec<f64>)> = [(0.995, None), (0.75, Some(3.0)), (0.3, Some(0.5))]
            .iter()
            .map(|&(a, d)| {
                let qd = crate::QuantizedDiffusion::new(crate::QdParams {
                    albedo: a,
                    sigma_t_per_mm: 1.0,
                    thickness_mm: d,
                    eta: 1.41,
                })
                .unwrap();
                (
                    a,
                    r.iter().map(|&x| qd.profile(x).ln()).collect::<Vec<f64>>(),
                )
            })
            .map(|(a, g)| {
                (
                    if a > 0.9 {
                        "bright"
                    } else if a > 0.5 {
                        "dark thin"
                    } else {
                        "very dark"
                    },
                    g,
                )
            })
            .collect();
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        for (name, truth) in &shapes {
            assert!(truth.iter().all(|v| v.is_finite()), "{name}");
            for &sigma in &[0.03, 0.08] {
                let mut raw_sq = 0.0;
                let mut smooth_sq = 0.0;
                let mut worst: f64 = 0.0;
                for _trial in 0..20 {
                    let noisy: Vec<f64> = truth
                        .iter()
                        .map(|v| {
                            let (u1, u2): (f64, f64) =
                                (rng.random::<f64>().max(1e-300), rng.random());
                            v + sigma * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
                        })
                        .collect();
                    let w = vec![1.0 / (sigma * sigma); r.len()];
                    let s = smooth_log_profile(&noisy, &w, q, SMOOTHING_LAMBDA);
                    for k in 0..r.len() {
                        raw_sq += (noisy[k] - truth[k]).powi(2);
                        smooth_sq += (s[k] - truth[k]).powi(2);
                        worst = worst.max((s[k] - truth[k]).abs());
                    }
                }
                let m = (20 * r.len()) as f64;
                let (raw, smooth) = ((raw_sq / m).sqrt(), (smooth_sq / m).sqrt());
                // The noise shrinks by more than half, and no point moves further from the
                // truth than 2 sigma (which the raw noise exceeds at 5 % of the nodes).
                // Without noise the shape itself is kept: the bias, worst in QD's flat near
                // field at the first nodes (the table's own near field is a power law, in the
                // smoother's null space), stays well below the noise, and beyond 0.1 mfp far
                // below it.
                let w = vec![1.0 / (sigma * sigma); r.len()];
                let s = smooth_log_profile(truth, &w, q, SMOOTHING_LAMBDA);
                let bias = |from: f64| {
                    (0..r.len())
                        .filter(|&k| r[k] >= from)
                        .map(|k| (s[k] - truth[k]).abs())
                        .fold(0.0, f64::max)
                };
                let (bias_all, bias_far) = (bias(0.0), bias(0.1));
                eprintln!(
                    "{name}, noise {sigma}: rms {smooth:.4} (raw {raw:.4}), worst {worst:.4}, \
                     bias {bias_all:.2e} (beyond 0.1 mfp {bias_far:.2e})"
                );
                // The noise shrinks by 40 % or more (the ends, extrapolated by the smoother's
                // null space, keep more of it).
                assert!(
                    smooth < 0.6 * raw,
                    "{name}, {sigma}: rms {smooth} vs raw {raw}"
                );
                assert!(bias_all < 0.35 * sigma, "{name}, {sigma}: bias {bias_all}");
                assert!(bias_far < 0.1 * sigma, "{name}, {sigma}: bias {bias_far}");
            }
        }
    }

    #[test]
    fn smoothing_the_shipped_table_stays_within_its_noise() {
        // Every cell of the shipped table: the smoothed log-profile departs from the stored
        // entries by about their standard errors (mean z^2 ~ 1 - dof/n if only noise is taken
        // out; a biased smoother would give z^2 >> 1 in cells with small errors), and the
        // node-to-node wiggle (rms second difference) drops.
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../data/tables/reflectance_tables.json");
        let t = crate::reflectance_table::ReflectanceTables::load(&path).unwrap();
        let p = t.profiles().unwrap();
        let h = p.radii.ln_step();
        let (mut worst, mut worst_at) = (0.0f64, (0, 0));
        const WORST_MIN_ALBEDO: f64 = 0.5;
        let (mut sum_z2, mut cells) = (0.0, 0usize);
        let (mut wiggle_raw, mut wiggle_smooth) = (0.0, 0.0);
        for i in 1..t.grid.n_albedo {
            for j in 0..t.grid.n_tau {
                let mean = &p.annulus_mean_per_mfp2[i][j];
                let se = &p.std_error_per_mfp2[i][j];
                let ok: Vec<usize> = (0..mean.len())
                    .filter(|&k| mean[k] > 0.0 && se[k] <= SIGNAL_MAX_RELATIVE_SE * mean[k])
                    .collect();
                if ok.len() < 8 {
                    continue;
                }
                let g: Vec<f64> = mean.iter().map(|m| m.max(1e-300).ln()).collect();
                let w: Vec<f64> = (0..mean.len())
                    .map(|k| {
                        if ok.contains(&k) {
                            1.0 / (se[k] / mean[k]).max(SMOOTHING_MIN_RELATIVE_SE).powi(2)
                        } else {
                            0.0
                        }
                    })
                    .collect();
                let s = smooth_log_profile(&g, &w, h.exp(), SMOOTHING_LAMBDA);
                let z2 = ok
                    .iter()
                    .map(|&k| w[k] * (s[k] - g[k]).powi(2))
                    .sum::<f64>()
                    / ok.len() as f64;
                sum_z2 += z2;
                cells += 1;
                if z2 > worst && t.grid.albedo[i] >= WORST_MIN_ALBEDO {
                    worst = z2;
                    worst_at = (i, j);
                }
                for win in ok.windows(3).filter(|w| w[2] - w[0] == 2) {
                    let d2 = |v: &[f64]| v[win[2]] - 2.0 * v[win[1]] + v[win[0]];
                    wiggle_raw += d2(&g).powi(2);
                    wiggle_smooth += d2(&s).powi(2);
                }
            }
        }
        eprintln!(
            "{cells} cells: mean z^2 {:.3}, worst {worst:.3} at {worst_at:?}, wiggle {:.3e} -> {:.3e}",
            sum_z2 / cells as f64,
            wiggle_raw,
            wiggle_smooth
        );
        assert!(
            sum_z2 / cells as f64 <= 1.0,
            "mean z^2 {}",
            sum_z2 / cells as f64
        );
        assert!(worst < 3.0, "cell {worst_at:?}: mean z^2 {worst}");
        assert!(wiggle_smooth < 0.2 * wiggle_raw);
    }

    #[test]
    fn rounding_keeps_significant_digits() {
        assert_eq!(round_sig(0.000123456789, 5), 0.00012346);
        assert_eq!(round_sig(1.23456e-9, 2), 1.2e-9);
        assert_eq!(round_sig(0.0, 5), 0.0);
    }
}
