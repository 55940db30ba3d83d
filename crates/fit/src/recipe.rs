//! Recipe optimisation (paper section 6.4, eq. 14) and the gamut report.
//!
//! 1. Fit the target band by band (section 6.2) to get its (sigma_s, sigma_t) per band.
//! 2. Linear initial solve c^T Sigma = Sigma_hat in the least-squares sense, each equation scaled
//!    by its right-hand side, with the real constraints (c >= 0, total <= cap): a bounded linear
//!    least-squares problem, solved by the same active-set solver.
//! 3. Eq. 14: minimise sum over bands of F (eq. 7) between the predicted appearance of the
//!    mixture and the measured target, over the fractions, with the same constraints.
//!
//! The result is the best recipe the pigments allow. When even that one misses the target in some
//! band by more than the tolerances of [`GamutTolerance`], the recipe is still returned, with
//! `in_gamut = false` and the bands that fall short and by how much.

use std::collections::BTreeMap;
use std::time::Instant;

use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use tintlab_measure::Measurement;
use tintlab_model::{Band, PigmentSet, BANDS};

use crate::bounded_lm::{solve, Constraints, Problem, SolverOptions, TotalCap};
use crate::distance::{BandTarget, Distance};
use crate::error::{FitError, Result};
use crate::forward::{ForwardModel, ProfileModel};
use crate::mixture::{RecipeBand, RecipeProblem};
use crate::sample_fit::{fit_measurement, BandFit};

/// When a band counts as reproduced.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GamutTolerance {
    /// Allowed |rho - rho'|: `reflectance_abs` + `reflectance_rel` * rho'.
    pub reflectance_abs: f64,
    pub reflectance_rel: f64,
    /// Allowed profile distance E (eq. 9) beyond what the forward model achieves for the target
    /// itself: a band falls short when E > `profile_factor` * E_fit + `profile`, E_fit being the
    /// profile term of the target's own single-material fit (section 6.2), so measurement noise
    /// and model error do not count as a shortfall. 2e-4 is an RMS cube-root deviation of about
    /// 1.4 %, i.e. about 4 % in profile value.
    pub profile: f64,
    pub profile_factor: f64,
}

impl Default for GamutTolerance {
    fn default() -> Self {
        GamutTolerance {
            reflectance_abs: 0.003,
            reflectance_rel: 0.01,
            profile: 2e-4,
            profile_factor: 2.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct RecipeOptions {
    /// Thickness of the part to make, mm (default: the target's).
    pub thickness_mm: Option<f64>,
    /// Cure limit on the total pigment mass fraction (default: the pigment set's).
    pub max_total_fraction: Option<f64>,
    pub tolerance: GamutTolerance,
    /// How eq. 14 weighs each band's reflectance against its profile.
    #[serde(flatten)]
    pub reflectance: crate::distance::ReflectanceWeighting,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PredictedProfile {
    pub r_mm: Vec<f64>,
    /// Scaled to the target profile's mean over the fit range, so the two overlay.
    pub value: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PredictedBand {
    pub reflectance: f64,
    pub profile: PredictedProfile,
}

/// How one band compares with the target at the optimum.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BandGamut {
    pub target_reflectance: f64,
    pub predicted_reflectance: f64,
    pub distance: Distance,
    pub short: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shortfall: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecipeResult {
    /// Mass fractions of the final part, per pigment (zeros included).
    pub fractions: BTreeMap<String, f64>,
    pub predicted: BTreeMap<Band, PredictedBand>,
    /// Sum over bands of F (eq. 14's objective) at the recipe.
    pub distance: f64,
    pub in_gamut: bool,
    /// Outer iterations: solver iterations for the global method, refinement rounds for local.
    pub iterations: usize,
    pub seconds: f64,
    pub bands: BTreeMap<Band, BandGamut>,
    /// Bands that fall short (empty when in gamut).
    pub short_bands: Vec<Band>,
    pub initial_fractions: BTreeMap<String, f64>,
    pub thickness_mm: Option<f64>,
    pub max_total_fraction: f64,
    pub total_cap_active: bool,
    pub model: String,
    /// The forward model's profile shape (`qd` or `mc`).
    pub profile_model: ProfileModel,
    /// How the optimiser weighed the reflectance against the profile (`reflectance_term`:
    /// `relative` or `absolute`, and `reflectance_weight` w0; `distance` is eq. 7's F either way).
    #[serde(flatten)]
    pub reflectance: crate::distance::ReflectanceWeighting,
    /// Local method only: eq. 14's distance after each refinement round.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub iteration_distances: Vec<f64>,
}

/// Check that the target and the pigment set can be used together.
pub fn check_inputs(target: &Measurement, set: &PigmentSet, opts: &RecipeOptions) -> Result<()> {
    set.validate()?;
    opts.reflectance.check()?;
    if set.bands != BANDS {
        let names: Vec<&str> = set.bands.iter().map(|b| b.name()).collect();
        return Err(FitError::Invalid(format!(
            "the pigment set '{}' has bands [{}] but targets are measured in [blue, cyan, green, orange, red]; use a pigment set fitted on the device's five bands",
            set.name,
            names.join(", ")
        )));
    }
    let missing: Vec<&str> = BANDS
        .iter()
        .filter(|b| !target.bands.contains_key(b))
        .map(|b| b.name())
        .collect();
    if !missing.is_empty() {
        return Err(FitError::Invalid(format!(
            "target '{}' lacks band(s) {}; measure all five bands",
            target.name,
            missing.join(", ")
        )));
    }
    if let Some(d) = opts.thickness_mm {
        tintlab_model::check_thickness_mm(d)
            .map_err(|e| FitError::Invalid(format!("the part's {e}")))?;
    }
    if let Some(m) = opts.max_total_fraction {
        if !(m.is_finite() && m > 0.0 && m <= 1.0) {
            return Err(FitError::Invalid(format!(
                "max total {m}: the cure limit is a mass fraction in (0, 1] (0.05 = 5 %)"
            )));
        }
    }
    if set.pigment_names().is_empty() {
        return Err(FitError::Invalid(format!(
            "the pigment set '{}' has no pigments besides the base",
            set.name
        )));
    }
    if (set.eta - target.eta).abs() > 1e-6 {
        return Err(FitError::Invalid(format!(
            "target eta {} differs from the pigment set's eta {}; measure and fit with the same base material",
            target.eta, set.eta
        )));
    }
    Ok(())
}

/// Constraints of a recipe over `n` pigments.
pub fn recipe_constraints(n: usize, max_total: f64) -> Constraints {
    Constraints {
        lower: vec![0.0; n],
        upper: vec![max_total; n],
        total: Some(TotalCap {
            indices: (0..n).collect(),
            max: max_total,
        }),
    }
}

/// The per-band recipe problem data for a pigment set (pigment order: `set.pigment_names()`).
pub fn recipe_bands(set: &PigmentSet, targets: &[BandTarget]) -> Vec<RecipeBand> {
    let names = set.pigment_names();
    let base = &set.pigments[PigmentSet::BASE];
    targets
        .iter()
        .enumerate()
        .map(|(b, t)| RecipeBand {
            target: t.clone(),
            pigments: names
                .iter()
                .map(|n| (set.pigments[*n].sigma_s[b], set.pigments[*n].sigma_a[b]))
                .collect(),
            base: (base.sigma_s[b], base.sigma_a[b]),
        })
        .collect()
}

/// The linear initial solve: Sigma(c) ~ Sigma_hat with rows scaled by Sigma_hat.
struct LinearInit {
    a: DMatrix<f64>,
    b: DVector<f64>,
}

impl Problem for LinearInit {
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

/// Solve c^T Sigma = Sigma_hat (sigma_s and sigma_t per band) for c >= 0, total <= cap.
pub fn linear_initial(
    set: &PigmentSet,
    fits: &BTreeMap<Band, BandFit>,
    max_total: f64,
) -> Result<DVector<f64>> {
    let names = set.pigment_names();
    let base = &set.pigments[PigmentSet::BASE];
    let nb = set.bands.len();
    let mut a = DMatrix::zeros(2 * nb, names.len());
    let mut b = DVector::zeros(2 * nb);
    for (k, band) in set.bands.iter().enumerate() {
        let f = &fits[band];
        let (hs, ht) = (f.sigma_s_per_mm(), f.sigma_t_per_mm);
        let (bs, bt) = (base.sigma_s[k], base.sigma_s[k] + base.sigma_a[k]);
        let (ws, wt) = (1.0 / hs.max(1e-6), 1.0 / ht.max(1e-6));
        b[2 * k] = (hs - bs) * ws;
        b[2 * k + 1] = (ht - bt) * wt;
        for (p, n) in names.iter().enumerate() {
            let c = &set.pigments[*n];
            a[(2 * k, p)] = (c.sigma_s[k] - bs) * ws;
            a[(2 * k + 1, p)] = (c.sigma_s[k] + c.sigma_a[k] - bt) * wt;
        }
    }
    let problem = LinearInit { a, b };
    let x0 = DVector::from_element(names.len(), 0.0);
    let sol = solve(
        &problem,
        &x0,
        &recipe_constraints(names.len(), max_total),
        &SolverOptions::default(),
    )?;
    Ok(sol.x)
}

/// Global recipe (section 6.4) for a target with a pigment set.
pub fn optimise_recipe(
    model: &dyn ForwardModel,
    set: &PigmentSet,
    target: &Measurement,
    opts: &RecipeOptions,
) -> Result<RecipeResult> {
    let start = Instant::now();
    check_inputs(target, set, opts)?;
    let fits = fit_measurement(model, target, opts.reflectance)?;
    let max_total = opts.max_total_fraction.unwrap_or(set.max_total_fraction);
    let c0 = linear_initial(set, &fits, max_total)?;
    let mut result = with_second_starts(model, set, target, opts, &c0, &fits)?;
    result.seconds = start.elapsed().as_secs_f64();
    Ok(result)
}

/// [`optimise_recipe`] from the start `c0` (fractions in the set's pigment order) instead of the
/// linear solve, second starts included.
pub fn optimise_recipe_from(
    model: &dyn ForwardModel,
    set: &PigmentSet,
    target: &Measurement,
    opts: &RecipeOptions,
    c0: &DVector<f64>,
) -> Result<RecipeResult> {
    let start = Instant::now();
    check_inputs(target, set, opts)?;
    if c0.len() != set.pigment_names().len() {
        return Err(FitError::Invalid(format!(
            "a recipe start needs {} fractions (one per pigment of the set), got {}",
            set.pigment_names().len(),
            c0.len()
        )));
    }
    let fits = fit_measurement(model, target, opts.reflectance)?;
    let mut result = with_second_starts(model, set, target, opts, c0, &fits)?;
    result.seconds = start.elapsed().as_secs_f64();
    Ok(result)
}

/// The solve from `c0`, and when it ends out of gamut the solves from each of its pigments alone.
fn with_second_starts(
    model: &dyn ForwardModel,
    set: &PigmentSet,
    target: &Measurement,
    opts: &RecipeOptions,
    c0: &DVector<f64>,
    fits: &BTreeMap<Band, BandFit>,
) -> Result<RecipeResult> {
    let mut result = optimise_with_own_fit(model, set, target, opts, c0, fits)?;
    if !result.in_gamut {
        // A start can sit where a trace of a strong pigment dominates and the solver walks from
        // there into a poor corner (a thick-white target ended at no pigment at all, 70 % off in
        // reflectance, from white 1.04 % plus 0.01 % each of green and red; white alone from the
        // same amount reaches 0.05 %). An in-gamut result is kept as it is; for one out of
        // gamut, each pigment of the start alone is tried too and the lowest objective wins, so
        // the reported shortfall is the best the optimiser can find.
        let targets = band_targets(target, opts.reflectance)?;
        let mut best = objective_of(&result, &targets);
        for alt in single_pigment_starts(c0) {
            let r = optimise_with_own_fit(model, set, target, opts, &alt, fits)?;
            let o = objective_of(&r, &targets);
            if o < best {
                best = o;
                result = r;
            }
        }
    }
    Ok(result)
}

/// What the solver minimised at a result: the sum over bands of E + weight (rho - rho')^2.
fn objective_of(r: &RecipeResult, targets: &[BandTarget]) -> f64 {
    BANDS
        .iter()
        .zip(targets)
        .map(|(b, t)| {
            r.bands
                .get(b)
                .map_or(f64::INFINITY, |g| t.objective(&g.distance))
        })
        .sum()
}

/// Every pigment of `c0` with a positive fraction, alone at that fraction (largest first).
fn single_pigment_starts(c0: &DVector<f64>) -> Vec<DVector<f64>> {
    let mut order: Vec<usize> = (0..c0.len()).filter(|&p| c0[p] > 0.0).collect();
    order.sort_by(|&a, &b| c0[b].total_cmp(&c0[a]));
    if order.len() < 2 {
        return Vec::new();
    }
    order
        .into_iter()
        .map(|p| {
            let mut v = DVector::zeros(c0.len());
            v[p] = c0[p];
            v
        })
        .collect()
}

/// The band targets of a measurement, in `BANDS` order.
pub fn band_targets(
    target: &Measurement,
    weighting: crate::distance::ReflectanceWeighting,
) -> Result<Vec<BandTarget>> {
    BANDS
        .iter()
        .map(|b| BandTarget::from_band(target.band(*b), target.reflectance_convention, weighting))
        .collect()
}

/// Eq. 14 from a given start, and the report.
pub fn optimise_from(
    model: &dyn ForwardModel,
    set: &PigmentSet,
    target: &Measurement,
    opts: &RecipeOptions,
    c0: &DVector<f64>,
) -> Result<RecipeResult> {
    let own = fit_measurement(model, target, opts.reflectance)?;
    optimise_with_own_fit(model, set, target, opts, c0, &own)
}

/// [`optimise_from`] with the target's own single-sample fits (the gamut report's reference)
/// already at hand, so every start of [`optimise_recipe`] shares one.
fn optimise_with_own_fit(
    model: &dyn ForwardModel,
    set: &PigmentSet,
    target: &Measurement,
    opts: &RecipeOptions,
    c0: &DVector<f64>,
    own: &BTreeMap<Band, BandFit>,
) -> Result<RecipeResult> {
    let max_total = opts.max_total_fraction.unwrap_or(set.max_total_fraction);
    let thickness = opts.thickness_mm.or(target.thickness_mm);
    let targets = band_targets(target, opts.reflectance)?;
    let problem = RecipeProblem {
        model,
        bands: recipe_bands(set, &targets),
        thickness_mm: thickness,
        eta: target.eta,
    };
    let constraints = recipe_constraints(problem.n_params(), max_total);
    let sol = solve(
        &problem,
        c0,
        &constraints,
        &SolverOptions {
            max_iterations: 100,
            ftol: 1e-9,
            ..SolverOptions::default()
        },
    )?;
    // The start itself may be better when the solver stalls at once (never worse than the start).
    let mut result = report(
        model,
        set,
        target,
        &problem,
        &sol.x,
        opts,
        max_total,
        Some(own),
    )?;
    result.iterations = sol.iterations;
    result.total_cap_active = sol.total_cap_active;
    let names = set.pigment_names();
    result.initial_fractions = names
        .iter()
        .enumerate()
        .map(|(p, n)| (n.to_string(), c0[p]))
        .collect();
    Ok(result)
}

/// Predictions and gamut of fractions `c` for `target`.
#[allow(clippy::too_many_arguments)]
pub fn report(
    model: &dyn ForwardModel,
    set: &PigmentSet,
    target: &Measurement,
    problem: &RecipeProblem,
    c: &DVector<f64>,
    opts: &RecipeOptions,
    max_total: f64,
    own_fit: Option<&BTreeMap<Band, BandFit>>,
) -> Result<RecipeResult> {
    let names = set.pigment_names();
    let mut predicted = BTreeMap::new();
    let mut bands = BTreeMap::new();
    let mut short_bands = Vec::new();
    let mut distance = 0.0;
    for (b, band) in BANDS.iter().enumerate() {
        let m = target.band(*band);
        let slab = problem.slab(b, c)?;
        let (r, v) = m.profile.points_in(m.fit_range.r0_mm, m.fit_range.r1_mm);
        let p = model.predict(&slab, target.reflectance_convention, &r)?;
        let t = &problem.bands[b].target;
        let d = t.distance_parts(&p.profile, p.reflectance);
        distance += d.total();
        let w = crate::distance::trapezoid_weights(&r);
        let mu_t: f64 = v.iter().zip(&w).map(|(a, b)| a * b).sum();
        let mu_p: f64 = p.profile.iter().zip(&w).map(|(a, b)| a * b).sum();
        let scale = if mu_p > 0.0 { mu_t / mu_p } else { 0.0 };
        let tol = &opts.tolerance;
        let drho = p.reflectance - m.reflectance;
        let rho_short = drho.abs() > tol.reflectance_abs + tol.reflectance_rel * m.reflectance;
        let e_fit = own_fit.map_or(0.0, |f| f[band].distance.profile);
        let prof_limit = tol.profile_factor * e_fit + tol.profile;
        let prof_short = d.profile > prof_limit;
        let shortfall = match (rho_short, prof_short) {
            (false, false) => None,
            _ => {
                let mut parts = Vec::new();
                if rho_short {
                    parts.push(format!(
                        "reflectance {:.4} vs target {:.4} ({}{:.2} %)",
                        p.reflectance,
                        m.reflectance,
                        if drho > 0.0 { "+" } else { "" },
                        100.0 * drho / m.reflectance.max(1e-9)
                    ));
                }
                if prof_short {
                    parts.push(format!("profile distance E = {:.2e} (limit {:.1e}: {} x the target's own fit {:.1e} + {:.1e})", d.profile, prof_limit, tol.profile_factor, e_fit, tol.profile));
                }
                Some(parts.join("; "))
            }
        };
        if shortfall.is_some() {
            short_bands.push(*band);
        }
        bands.insert(
            *band,
            BandGamut {
                target_reflectance: m.reflectance,
                predicted_reflectance: p.reflectance,
                distance: d,
                short: shortfall.is_some(),
                shortfall,
            },
        );
        predicted.insert(
            *band,
            PredictedBand {
                reflectance: p.reflectance,
                profile: PredictedProfile {
                    r_mm: r,
                    value: p.profile.iter().map(|x| x * scale).collect(),
                },
            },
        );
    }
    let fractions = names
        .iter()
        .enumerate()
        .map(|(p, n)| (n.to_string(), c[p].max(0.0)))
        .collect();
    Ok(RecipeResult {
        fractions,
        predicted,
        distance,
        in_gamut: short_bands.is_empty(),
        iterations: 0,
        seconds: 0.0,
        bands,
        short_bands,
        initial_fractions: BTreeMap::new(),
        thickness_mm: problem.thickness_mm,
        max_total_fraction: max_total,
        total_cap_active: false,
        model: model.name(),
        profile_model: model.profile_model(),
        reflectance: opts.reflectance,
        iteration_distances: Vec::new(),
    })
}
