//! Local pigment parameter estimation (paper section 7, eq. 15-17): pigment coefficients that fit
//! best the database samples *similar in composition* to the current recipe, alternated with the
//! recipe optimisation of eq. 14, for at most 5 rounds.
//!
//!   sigma_local(c) = argmin sum_m (w_m(c) + k_reg) F_m                         (eq. 15)
//!   w_m = z_m D_mixture(c, c_m)                                                   (eq. 16)
//!   D_mixture(c1, c2) = normalize(c1) . normalize(c2)   (pigments only, no base)  (eq. 17)
//!
//! The weights are scaled so that the largest is one before k_reg is added ("around 1e-4
//! relative to a unit maximum"). With the Monte Carlo profile model the z of eq. 16 is left out
//! (w_m = D_mixture): its residuals are the samples' noise, not model error ([`LocalWeights`]).
//! Each round starts the weighted fit from the previous round's coefficients (the first from
//! the global set) and the recipe from the previous recipe.

use std::collections::BTreeMap;
use std::time::Instant;

use nalgebra::DVector;
use rayon::prelude::*;
use serde::Serialize;
use tintlab_measure::Measurement;
use tintlab_model::{Band, PigmentCoefficients, PigmentSet, BANDS};

use crate::bounded_lm::SolverOptions;
use crate::database::Database;
use crate::error::{FitError, Result};
use crate::forward::{ForwardModel, ProfileModel};
use crate::mixture::Coefficients;
use crate::pigment_fit::{concentrations, rows_for, run_stage};
use crate::recipe::{check_inputs, optimise_from, optimise_recipe, RecipeOptions, RecipeResult};
use crate::sample_fit::{confidences, fit_measurement, BandFit};

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LocalOptions {
    pub max_rounds: usize,
    pub k_reg: f64,
    /// Pigments (or `base`) whose coefficients the weighted fits keep at the global set's
    /// (e.g. `base`, `white`; empty is the paper's eq. 15, every
    /// pigment free).
    pub fixed: Vec<String>,
    /// Which factors of eq. 16 make the weights; `None`: the forward model's default
    /// ([`LocalWeights::for_model`]).
    pub weights: Option<LocalWeights>,
    pub recipe: RecipeOptions,
}

/// The factors of eq. 16's weight w_m = z_m D_mixture(c, c_m).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LocalWeights {
    /// z_m D_mixture(c, c_m), eq. 16.
    Paper,
    /// D_mixture(c, c_m) alone (z_m = 1).
    Similarity,
}

impl LocalWeights {
    /// The default for a profile model. z of eq. 10 is a confidence in the *model's* fit of a
    /// sample: it down-weights the quarter of the database with the largest residuals. With
    /// `qd` those residuals carry diffusion's model error (on the validation databases of seeds
    /// 1 and 2 the median residual is 1.06-1.23 times what the samples' own noise gives, band by
    /// band), so z keeps the local fits on samples the model can explain. With `mc` they are the
    /// samples' noise (median 0.98-1.05 times it: `budget_residuals_against_noise` in
    /// `examples/error_budget.rs`), z only re-weights noise, and the local method lost to the global
    /// one on the dark or thin targets in two of five validation runs; with D alone it beat the
    /// global method in all five (docs/validation.md).
    pub fn for_model(model: ProfileModel) -> LocalWeights {
        match model {
            ProfileModel::Qd => LocalWeights::Paper,
            ProfileModel::Mc => LocalWeights::Similarity,
        }
    }

    /// `opts.weights`, else [`LocalWeights::for_model`].
    pub fn resolve(opts: &LocalOptions, model: ProfileModel) -> LocalWeights {
        opts.weights
            .unwrap_or_else(|| LocalWeights::for_model(model))
    }

    pub fn as_str(&self) -> &'static str {
        match self {
            LocalWeights::Paper => "paper",
            LocalWeights::Similarity => "similarity",
        }
    }
}

impl std::str::FromStr for LocalWeights {
    type Err = FitError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "paper" => Ok(LocalWeights::Paper),
            "similarity" => Ok(LocalWeights::Similarity),
            other => Err(FitError::Invalid(format!(
                "unknown local weights '{other}': use paper (z D of eq. 16) or similarity (D alone)"
            ))),
        }
    }
}

impl Default for LocalOptions {
    fn default() -> Self {
        LocalOptions {
            max_rounds: 5,
            k_reg: 1e-4,
            fixed: Vec::new(),
            weights: None,
            recipe: RecipeOptions::default(),
        }
    }
}

/// Eq. 17 over the pigments of `order` (the base excluded). Zero vectors give 0.
pub fn mixture_similarity(
    a: &BTreeMap<String, f64>,
    b: &BTreeMap<String, f64>,
    order: &[&str],
) -> f64 {
    let va: Vec<f64> = order
        .iter()
        .map(|p| a.get(*p).copied().unwrap_or(0.0))
        .collect();
    let vb: Vec<f64> = order
        .iter()
        .map(|p| b.get(*p).copied().unwrap_or(0.0))
        .collect();
    let (na, nb) = (
        va.iter().map(|x| x * x).sum::<f64>().sqrt(),
        vb.iter().map(|x| x * x).sum::<f64>().sqrt(),
    );
    if na == 0.0 || nb == 0.0 {
        return 0.0;
    }
    va.iter().zip(&vb).map(|(x, y)| x * y).sum::<f64>() / (na * nb)
}

/// Everything the local method needs about the database, computed once.
pub struct LocalContext<'a> {
    pub db: &'a Database,
    pub sample_fits: Vec<BTreeMap<Band, BandFit>>,
    /// z of eq. 10, [band][sample].
    pub confidences: Vec<Vec<f64>>,
}

impl<'a> LocalContext<'a> {
    /// The database's sample fits (section 6.2) with `weighting`, and their confidences.
    pub fn new(
        model: &dyn ForwardModel,
        db: &'a Database,
        weighting: crate::distance::ReflectanceWeighting,
    ) -> Result<Self> {
        db.validate()?;
        let sample_fits: Vec<BTreeMap<Band, BandFit>> = db
            .samples
            .par_iter()
            .map(|s| {
                fit_measurement(model, &s.measurement, weighting)
                    .map_err(|e| FitError::Solver(format!("sample '{}': {e}", s.name)))
            })
            .collect::<Result<_>>()?;
        Ok(Self::with_fits(db, sample_fits))
    }

    pub fn with_fits(db: &'a Database, sample_fits: Vec<BTreeMap<Band, BandFit>>) -> Self {
        let confidences = BANDS
            .iter()
            .map(|b| {
                confidences(
                    &sample_fits
                        .iter()
                        .map(|f| f[b].residual)
                        .collect::<Vec<_>>(),
                )
            })
            .collect();
        LocalContext {
            db,
            sample_fits,
            confidences,
        }
    }
}

/// The local method for `target`, starting from the global recipe of `global_set`.
pub fn local_recipe(
    model: &dyn ForwardModel,
    global_set: &PigmentSet,
    ctx: &LocalContext,
    target: &Measurement,
    opts: &LocalOptions,
) -> Result<RecipeResult> {
    let start = Instant::now();
    check_inputs(target, global_set, &opts.recipe)?;
    let names = global_set.pigment_names();
    if let Some(p) = ctx
        .db
        .pigment_names()
        .iter()
        .find(|p| !global_set.pigments.contains_key(*p))
    {
        return Err(FitError::Invalid(format!(
            "the database uses pigment '{p}' which the pigment set '{}' does not have",
            global_set.name
        )));
    }
    if !(opts.k_reg.is_finite() && opts.k_reg > 0.0) {
        return Err(FitError::Invalid(format!(
            "k_reg = {} must be > 0 (around 1e-4)",
            opts.k_reg
        )));
    }
    let weighting = LocalWeights::resolve(opts, model.profile_model());
    let mut order: Vec<String> = names.iter().map(|s| s.to_string()).collect();
    order.push(PigmentSet::BASE.to_string());
    if let Some(p) = opts.fixed.iter().find(|p| !order.contains(p)) {
        return Err(FitError::Invalid(format!(
            "cannot keep '{p}' fixed: the pigment set '{}' has {}",
            global_set.name,
            order.join(", ")
        )));
    }
    let free: Vec<usize> = (0..order.len())
        .filter(|&i| !opts.fixed.contains(&order[i]))
        .collect();
    if free.is_empty() {
        return Err(FitError::Invalid(
            "every pigment is kept fixed: the local fits would have nothing to refine".into(),
        ));
    }
    let conc: Vec<Vec<f64>> = ctx
        .db
        .samples
        .iter()
        .map(|s| concentrations(&s.fractions, &order))
        .collect();

    let mut result = optimise_recipe(model, global_set, target, &opts.recipe)?;
    let mut distances = vec![result.distance];
    let mut coef: Vec<Vec<Coefficients>> = (0..BANDS.len())
        .map(|b| {
            order
                .iter()
                .map(|p| {
                    (
                        global_set.pigments[p].sigma_s[b],
                        global_set.pigments[p].sigma_a[b],
                    )
                })
                .collect()
        })
        .collect();
    let all: Vec<usize> = (0..ctx.db.samples.len()).collect();
    let solver = SolverOptions {
        max_iterations: 30,
        ftol: 1e-7,
        ..SolverOptions::default()
    };
    let mut rounds = 0;
    for _ in 0..opts.max_rounds {
        rounds += 1;
        let similarity: Vec<f64> = ctx
            .db
            .samples
            .iter()
            .map(|s| mixture_similarity(&result.fractions, &s.fractions, &names))
            .collect();
        let new_coef: Vec<Vec<Coefficients>> = BANDS
            .par_iter()
            .enumerate()
            .map(|(b, band)| {
                let w: Vec<f64> = (0..all.len())
                    .map(|m| match weighting {
                        LocalWeights::Paper => ctx.confidences[b][m] * similarity[m],
                        LocalWeights::Similarity => similarity[m],
                    })
                    .collect();
                let wmax = w.iter().copied().fold(0.0, f64::max);
                let weights: Vec<f64> = w
                    .iter()
                    .map(|x| if wmax > 0.0 { x / wmax } else { 0.0 } + opts.k_reg)
                    .collect();
                let rows = rows_for(
                    ctx.db,
                    &conc,
                    &all,
                    *band,
                    Some(&weights),
                    opts.recipe.reflectance,
                )?;
                let mut stages = Vec::new();
                run_stage(
                    model,
                    rows,
                    coef[b].clone(),
                    free.clone(),
                    &solver,
                    *band,
                    "local",
                    &mut stages,
                )
            })
            .collect::<Result<_>>()?;
        coef = new_coef;
        let local_set = set_from(global_set, &order, &coef);
        let c0 = DVector::from_iterator(names.len(), names.iter().map(|n| result.fractions[*n]));
        let next = optimise_from(model, &local_set, target, &opts.recipe, &c0)?;
        let change = names
            .iter()
            .map(|n| (next.fractions[*n] - result.fractions[*n]).abs())
            .fold(0.0, f64::max);
        distances.push(next.distance);
        result = RecipeResult {
            initial_fractions: result.initial_fractions.clone(),
            ..next
        };
        if change < 1e-7 {
            break;
        }
    }
    result.iterations = rounds;
    result.iteration_distances = distances;
    result.seconds = start.elapsed().as_secs_f64();
    result.model = format!(
        "{} (local, {} weights, k_reg {}{})",
        model.name(),
        weighting.as_str(),
        opts.k_reg,
        if opts.fixed.is_empty() {
            String::new()
        } else {
            format!(", {} fixed", opts.fixed.join(", "))
        }
    );
    Ok(result)
}

fn set_from(global: &PigmentSet, order: &[String], coef: &[Vec<Coefficients>]) -> PigmentSet {
    let mut set = global.clone();
    for (p, name) in order.iter().enumerate() {
        set.pigments.insert(
            name.clone(),
            PigmentCoefficients {
                sigma_s: coef.iter().map(|c| c[p].0).collect(),
                sigma_a: coef.iter().map(|c| c[p].1).collect(),
            },
        );
    }
    set.name = format!("{} (local)", global.name);
    set
}
