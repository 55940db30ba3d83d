//! Fitting the forward model to one band of one material (paper section 6.2) and the residual
//! confidences z of eq. 10.
//!
//! Initial guess: albedo from the reflectance table assuming a semi-infinite sample, sigma_t from
//! the asymptotic slope of log(r R_d) (eq. 8: slope = -sqrt(sigma_a / D)), then the two steps
//! again with the real thickness, a few times; when that loop does not settle (thin slabs, where
//! eq. 8's slope says little about sigma_t), a scan of sigma_t along the curve of matching
//! reflectance picks the start. Then Levenberg-Marquardt (the
//! `levenberg-marquardt` crate) on eq. 7 in the unconstrained coordinates
//! (logit albedo, ln sigma_t): a single material's optimum is interior, so a reparametrisation
//! is harmless here (unlike recipes, see `bounded_lm`).

use std::collections::BTreeMap;

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DVector, Dyn, Owned, U2};
use rayon::prelude::*;
use serde::Serialize;
use tintlab_measure::{fit_range::line_fit, BandMeasurement, Measurement, ReflectanceConvention};
use tintlab_model::{Band, BANDS};

use crate::distance::{band_residuals, BandTarget, Distance, ReflectanceWeighting};
use crate::error::{FitError, Result};
use crate::forward::{ForwardModel, SlabBand};

/// Result of fitting one band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BandFit {
    pub albedo: f64,
    pub sigma_t_per_mm: f64,
    /// The minimum of eq. 7 (the paper's residual d_m).
    pub residual: f64,
    pub distance: Distance,
    pub initial_albedo: f64,
    pub initial_sigma_t_per_mm: f64,
    pub evaluations: usize,
}

impl BandFit {
    pub fn sigma_s_per_mm(&self) -> f64 {
        self.albedo * self.sigma_t_per_mm
    }
    pub fn sigma_a_per_mm(&self) -> f64 {
        (1.0 - self.albedo) * self.sigma_t_per_mm
    }
}

/// sigma_t from the asymptotic slope of log(r R) (eq. 8) and an albedo:
/// sigma_a / D = 3 (1 - a) sigma_t^2 / (2 - a) with Grosjean's D = (2 sigma_a + sigma_s)/(3 sigma_t^2).
pub fn sigma_t_from_slope(slope_per_mm: f64, albedo: f64) -> f64 {
    let k = slope_per_mm.abs();
    let a = albedo.clamp(0.0, 1.0 - 1e-9);
    k * ((2.0 - a) / (3.0 * (1.0 - a))).sqrt()
}

/// The paper's initial-guess loop (section 6.2). Returns (albedo, sigma_t in 1/mm): the best
/// of [`initial_guesses`].
pub fn initial_guess(
    model: &dyn ForwardModel,
    band: &BandMeasurement,
    convention: ReflectanceConvention,
    thickness_mm: Option<f64>,
    eta: f64,
    weighting: ReflectanceWeighting,
) -> Result<(f64, f64)> {
    Ok(initial_guesses(model, band, convention, thickness_mm, eta, weighting)?[0])
}

/// Starting points for the fit, best first: the paper's loop (section 6.2), and when that loop
/// does not settle, the best point of a sigma_t scan too (see the body).
pub fn initial_guesses(
    model: &dyn ForwardModel,
    band: &BandMeasurement,
    convention: ReflectanceConvention,
    thickness_mm: Option<f64>,
    eta: f64,
    weighting: ReflectanceWeighting,
) -> Result<Vec<(f64, f64)>> {
    let (r, v) = band
        .profile
        .points_in(band.fit_range.r0_mm, band.fit_range.r1_mm);
    let ln_rr: Vec<f64> = r
        .iter()
        .zip(&v)
        .map(|(r, v)| (r * v.max(1e-300)).ln())
        .collect();
    let (_, slope) = line_fit(&r, &ln_rr, &vec![1.0; r.len()]);
    let slope = if slope < 0.0 { slope } else { -0.1 };
    let mut albedo = model.invert_albedo(band.reflectance, None, eta, convention)?;
    let mut sigma_t = sigma_t_from_slope(slope, albedo);
    let Some(d_mm) = thickness_mm else {
        return Ok(vec![clamp_guess(albedo, sigma_t)]);
    };
    let mut converged = false;
    // Whether the last step still moved sigma_t or 1 - albedo by more than 1 %: a slowly
    // converging loop (thick slabs) is a good start, a running-away one is not.
    let mut settled = false;
    for _ in 0..5 {
        let a = model.invert_albedo(band.reflectance, Some(d_mm * sigma_t), eta, convention)?;
        let s = sigma_t_from_slope(slope, a);
        converged = (a - albedo).abs() < 1e-6 && (s - sigma_t).abs() < 1e-6 * s;
        settled =
            (a - albedo).abs() <= 0.01 * (1.0 - a).max(1e-6) && (s - sigma_t).abs() <= 0.01 * s;
        albedo = a;
        sigma_t = s;
        if converged {
            break;
        }
    }
    // Eq. 8's slope is diffusion's for a semi-infinite medium; in an optically thin slab the
    // profile's fall-off is set by the thickness instead, and the loop can run away (a thin
    // bright slab's reflectance needs albedo -> 1 at the first tau, which makes the slope's
    // sigma_t huge, which makes the slab thick ...) and end on a bound. Then scan sigma_t along
    // the curve where the reflectance matches (eq. 7's second term zero) for the best profile
    // distance; LM starts from both (the better first) and keeps the better end.
    let at_bound = !(INVERSION_MIN < albedo && albedo < INVERSION_MAX);
    let loop_guess = clamp_guess(albedo, sigma_t);
    if !(converged || settled) || at_bound {
        let target = BandTarget::from_band(band, convention, weighting)?;
        let loop_d = distance_or_inf(model, &target, loop_guess, thickness_mm, eta);
        let mut best: Option<((f64, f64), f64)> = None;
        for k in 0..SCAN_POINTS {
            let s = SCAN_MIN_PER_MM * SCAN_RATIO.powi(k as i32);
            let a = model.invert_albedo(band.reflectance, Some(d_mm * s), eta, convention)?;
            // On the inversion's bounds the reflectance is out of reach at this tau: not a
            // point of the matching curve (and a start at albedo 1 - 1e-6 cannot move).
            if !(INVERSION_MIN < a && a < INVERSION_MAX) {
                continue;
            }
            let guess = clamp_guess(a, s);
            let d = distance_or_inf(model, &target, guess, thickness_mm, eta);
            if best.is_none_or(|(_, bd)| d < bd) {
                best = Some((guess, d));
            }
        }
        return Ok(match best {
            Some((g, d)) if d < loop_d => vec![g, loop_guess],
            Some((g, _)) => vec![loop_guess, g],
            None => vec![loop_guess],
        });
    }
    Ok(vec![loop_guess])
}

/// The albedo range of initial guesses, and (just inside) the bounds of
/// [`ForwardModel::invert_albedo`], 0.01 and 0.999999.
const ALBEDO_GUESS_MIN: f64 = 1e-4;
const ALBEDO_GUESS_MAX: f64 = 1.0 - 1e-6;
const INVERSION_MIN: f64 = 0.01 + 1e-9;
const INVERSION_MAX: f64 = 1.0 - 1e-6 - 1e-12;
/// The sigma_t scan of [`initial_guess`]: 0.01 to 100 /mm in steps of sqrt 2 (27 points).
const SCAN_MIN_PER_MM: f64 = 0.01;
const SCAN_RATIO: f64 = std::f64::consts::SQRT_2;
const SCAN_POINTS: usize = 27;

fn clamp_guess(albedo: f64, sigma_t_per_mm: f64) -> (f64, f64) {
    (
        albedo.clamp(ALBEDO_GUESS_MIN, ALBEDO_GUESS_MAX),
        sigma_t_per_mm.max(1e-4),
    )
}

fn distance_or_inf(
    model: &dyn ForwardModel,
    target: &BandTarget,
    (albedo, sigma_t_per_mm): (f64, f64),
    thickness_mm: Option<f64>,
    eta: f64,
) -> f64 {
    let slab = SlabBand {
        albedo,
        sigma_t_per_mm,
        thickness_mm,
        eta,
    };
    target
        .distance_of(model, &slab)
        .map_or(f64::INFINITY, |d| target.objective(&d))
}

/// The least-squares problem of eq. 7 for one band, in (logit albedo, ln sigma_t).
pub struct SampleBandProblem<'a> {
    pub model: &'a dyn ForwardModel,
    pub target: &'a BandTarget,
    pub thickness_mm: Option<f64>,
    pub eta: f64,
    y: nalgebra::Vector2<f64>,
}

fn logistic(y: f64) -> f64 {
    1.0 / (1.0 + (-y).exp())
}

impl<'a> SampleBandProblem<'a> {
    pub fn new(
        model: &'a dyn ForwardModel,
        target: &'a BandTarget,
        thickness_mm: Option<f64>,
        eta: f64,
        albedo: f64,
        sigma_t_per_mm: f64,
    ) -> Self {
        let a = albedo.clamp(1e-9, 1.0 - 1e-12);
        SampleBandProblem {
            model,
            target,
            thickness_mm,
            eta,
            y: nalgebra::Vector2::new((a / (1.0 - a)).ln(), sigma_t_per_mm.ln()),
        }
    }
    pub fn slab(&self) -> SlabBand {
        SlabBand {
            albedo: logistic(self.y[0]),
            sigma_t_per_mm: self.y[1].exp(),
            thickness_mm: self.thickness_mm,
            eta: self.eta,
        }
    }
}

impl LeastSquaresProblem<f64, Dyn, U2> for SampleBandProblem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U2>;
    type ParameterStorage = Owned<f64, U2>;

    fn set_params(&mut self, x: &nalgebra::Vector2<f64>) {
        self.y = *x;
    }
    fn params(&self) -> nalgebra::Vector2<f64> {
        self.y
    }
    fn residuals(&self) -> Option<DVector<f64>> {
        band_residuals(self.model, self.target, &self.slab())
            .ok()
            .map(DVector::from_vec)
    }
    fn jacobian(&self) -> Option<nalgebra::OMatrix<f64, Dyn, U2>> {
        let s = self.slab();
        let (d_a, d_s) = central_differences(self.model, self.target, &s).ok()?;
        let n = d_a.len();
        // Chain rule: d albedo / d y0 = a (1 - a), d sigma_t / d y1 = sigma_t.
        let ja = s.albedo * (1.0 - s.albedo);
        Some(nalgebra::OMatrix::<f64, Dyn, U2>::from_fn(n, |i, j| {
            if j == 0 {
                d_a[i] * ja
            } else {
                d_s[i] * s.sigma_t_per_mm
            }
        }))
    }
}

/// d residuals / d albedo and d residuals / d sigma_t by central differences, with the steps of
/// [`crate::distance::band_residuals_and_jacobian`] (relative to 1 - albedo, so a bright
/// sample's steep rho(albedo) is resolved), without its residuals at the point itself: LM has
/// just computed those, and a prediction is most of a fit's time.
fn central_differences(
    model: &dyn ForwardModel,
    target: &BandTarget,
    slab: &SlabBand,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let one_minus = (1.0 - slab.albedo).max(1e-9);
    let ha = (1e-3 * one_minus).min(1e-4 * slab.albedo.max(1e-3));
    let (up, dn) = (
        SlabBand {
            albedo: (slab.albedo + ha).min(1.0),
            ..*slab
        },
        SlabBand {
            albedo: (slab.albedo - ha).max(0.0),
            ..*slab
        },
    );
    let h = up.albedo - dn.albedo;
    let d_a = band_residuals(model, target, &up)?
        .iter()
        .zip(&band_residuals(model, target, &dn)?)
        .map(|(u, d)| (u - d) / h)
        .collect();
    let hs = 1e-4 * slab.sigma_t_per_mm;
    let (up, dn) = (
        SlabBand {
            sigma_t_per_mm: slab.sigma_t_per_mm + hs,
            ..*slab
        },
        SlabBand {
            sigma_t_per_mm: slab.sigma_t_per_mm - hs,
            ..*slab
        },
    );
    let d_s = band_residuals(model, target, &up)?
        .iter()
        .zip(&band_residuals(model, target, &dn)?)
        .map(|(u, d)| (u - d) / (2.0 * hs))
        .collect();
    Ok((d_a, d_s))
}

/// Fit one band: initial guess, then LM on eq. 7.
pub fn fit_band(
    model: &dyn ForwardModel,
    band: &BandMeasurement,
    convention: ReflectanceConvention,
    thickness_mm: Option<f64>,
    eta: f64,
    weighting: ReflectanceWeighting,
) -> Result<BandFit> {
    let target = BandTarget::from_band(band, convention, weighting)?;
    let mut best: Option<BandFit> = None;
    for (a0, s0) in initial_guesses(model, band, convention, thickness_mm, eta, weighting)? {
        let f = fit_band_from(model, &target, thickness_mm, eta, a0, s0)?;
        // Compared by what the solver minimised (the weighted reflectance term).
        if best
            .as_ref()
            .is_none_or(|b| target.objective(&f.distance) < target.objective(&b.distance))
        {
            best = Some(f);
        }
        // A start that reaches the noise floor needs no second opinion.
        if f.residual < 1e-12 {
            break;
        }
    }
    best.ok_or_else(|| FitError::Solver("no starting point for the fit".into()))
}

/// LM on eq. 7 from a given start.
pub fn fit_band_from(
    model: &dyn ForwardModel,
    target: &BandTarget,
    thickness_mm: Option<f64>,
    eta: f64,
    albedo0: f64,
    sigma_t0: f64,
) -> Result<BandFit> {
    let problem = SampleBandProblem::new(model, target, thickness_mm, eta, albedo0, sigma_t0);
    let start = problem.slab();
    let start_d = target.distance_of(model, &start)?;
    let (problem, report) = LevenbergMarquardt::new()
        .with_xtol(1e-10)
        .with_ftol(1e-12)
        .minimize(problem);
    let mut slab = problem.slab();
    let mut d = target.distance_of(model, &slab);
    // LM may stop on an invalid point (the crate reports it): keep the better of start and end.
    if !matches!(&d, Ok(x) if target.objective(x) <= target.objective(&start_d)) {
        slab = start;
        d = Ok(start_d);
    }
    let d = d?;
    Ok(BandFit {
        albedo: slab.albedo,
        sigma_t_per_mm: slab.sigma_t_per_mm,
        residual: d.total(),
        distance: d,
        initial_albedo: albedo0,
        initial_sigma_t_per_mm: sigma_t0,
        evaluations: report.number_of_evaluations,
    })
}

/// Every band of a measurement (in parallel).
pub fn fit_measurement(
    model: &dyn ForwardModel,
    m: &Measurement,
    weighting: ReflectanceWeighting,
) -> Result<BTreeMap<Band, BandFit>> {
    let fits: Vec<Result<(Band, BandFit)>> = BANDS
        .par_iter()
        .map(|&b| {
            let band = m.bands.get(&b).ok_or_else(|| {
                FitError::Invalid(format!("measurement '{}' has no {b} band", m.name))
            })?;
            fit_band(
                model,
                band,
                m.reflectance_convention,
                m.thickness_mm,
                m.eta,
                weighting,
            )
            .map(|f| (b, f))
            .map_err(|e| FitError::Solver(format!("{} band {b}: {e}", m.name)))
        })
        .collect();
    fits.into_iter().collect()
}

/// The confidence of eq. 10 for each residual of one band over a database:
/// z_m = min(mu_d / (d_m - d_75 + mu_d), 1), mu_d the median and d_75 the 75th percentile.
/// Residuals below d_75 - mu_d make the denominator smaller than mu_d (or negative): z = 1.
pub fn confidences(residuals: &[f64]) -> Vec<f64> {
    if residuals.is_empty() {
        return Vec::new();
    }
    let mut sorted = residuals.to_vec();
    sorted.sort_by(|a, b| a.total_cmp(b));
    let median = percentile(&sorted, 0.5);
    let p75 = percentile(&sorted, 0.75);
    residuals
        .iter()
        .map(|&d| {
            let den = d - p75 + median;
            if median <= 0.0 || den <= median {
                1.0
            } else {
                (median / den).min(1.0)
            }
        })
        .collect()
}

/// The profile term E of eq. 9 that a band's own profile noise alone would give at the true
/// parameters, from its standard errors over the fit range: sum_i w_i (c_i / 3)^2 (se_i / R_i)^2,
/// w_i the trapezoid weights and c_i the mean-normalised cube root (first order in the noise; the
/// mean's own noise is left out). 0 when the profile records no standard errors or its fit
/// range is not one eq. 9 can use (fewer than 3 points, a non-positive value).
pub fn profile_noise(band: &BandMeasurement) -> f64 {
    let (r0, r1) = (band.fit_range.r0_mm, band.fit_range.r1_mm);
    let Some(se) = band.profile.std_errors_in(r0, r1) else {
        return 0.0;
    };
    let (r, value) = band.profile.points_in(r0, r1);
    // The convention only concerns the reflectance, which this does not use.
    let Ok(t) = BandTarget::new(
        r,
        value.clone(),
        0.0,
        ReflectanceConvention::Device45_0,
        ReflectanceWeighting::default(),
    ) else {
        return 0.0;
    };
    (0..value.len())
        .map(|i| t.weights[i] * (t.cube_roots[i] / 3.0 * se[i] / value[i]).powi(2))
        .sum()
}

/// The residual d_m (eq. 7's F at the best fit) that a band's own measurement noise alone would
/// give: [`profile_noise`] plus the reflectance's variance. A residual near this is noise, not
/// model error.
pub fn noise_residual(band: &BandMeasurement) -> f64 {
    profile_noise(band) + band.reflectance_std_error.map_or(0.0, |se| se * se)
}

/// Linear-interpolation percentile of sorted data (q in [0, 1]).
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    let n = sorted.len();
    if n == 1 {
        return sorted[0];
    }
    let pos = q * (n - 1) as f64;
    let i = pos.floor() as usize;
    let f = pos - i as f64;
    if i + 1 < n {
        sorted[i] * (1.0 - f) + sorted[i + 1] * f
    } else {
        sorted[n - 1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn confidences_follow_eq10() {
        // residuals 1..=9: median 5, 75th percentile 7.
        let d: Vec<f64> = (1..=9).map(f64::from).collect();
        let z = confidences(&d);
        for (i, zi) in z.iter().enumerate() {
            let dm = d[i];
            let expected = if dm <= 7.0 {
                1.0
            } else {
                5.0 / (dm - 7.0 + 5.0)
            };
            assert!(
                (zi - expected).abs() < 1e-12,
                "d {dm}: z {zi} vs {expected}"
            );
        }
        assert!((z[8] - 5.0 / 7.0).abs() < 1e-12);
    }

    #[test]
    fn jacobian_columns_are_those_of_the_distance_module() {
        // The same steps and arithmetic as distance::band_residuals_and_jacobian (which the
        // mixture fits use), minus the residuals at the point: identical columns.
        use crate::forward::{QdTotalReflectance, QdWithTable};
        let model = QdWithTable::new(QdTotalReflectance::default());
        let r: Vec<f64> = (0..20).map(|i| 1.0 + 0.5 * i as f64).collect();
        let v: Vec<f64> = r.iter().map(|r| (-0.7 * r).exp() / r).collect();
        let target = BandTarget::new(
            r,
            v,
            0.4,
            ReflectanceConvention::Device45_0,
            ReflectanceWeighting::default(),
        )
        .unwrap();
        for thickness_mm in [Some(3.0), None] {
            let slab = SlabBand {
                albedo: 0.97,
                sigma_t_per_mm: 1.3,
                thickness_mm,
                eta: 1.41,
            };
            let (_, a, s) =
                crate::distance::band_residuals_and_jacobian(&model, &target, &slab).unwrap();
            assert_eq!(central_differences(&model, &target, &slab).unwrap(), (a, s));
        }
    }

    #[test]
    fn slope_inversion_matches_grosjean_diffusion() {
        let (a, s) = (0.95f64, 2.0f64);
        let sa = (1.0 - a) * s;
        let d = (2.0 * sa + a * s) / (3.0 * s * s);
        let slope = -(sa / d).sqrt();
        assert!((sigma_t_from_slope(slope, a) - s).abs() < 1e-12);
    }
}
