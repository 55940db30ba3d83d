//! Global pigment parameters (paper section 6.3, eq. 11-13): coefficients of every pigment and of
//! the base that are linear in concentration and best predict every sample of the database.
//!
//! Per band, independently and in parallel (rayon):
//! 1. white stage: the white dilution set, unknown base and white, started from a line fit of
//!    the samples' individually fitted coefficients against the white fraction;
//! 2. one stage per colour pigment: its dilution set, base and white fixed, started from a line
//!    fit through the origin of what the base and white do not explain;
//! 3. joint refinement: every coefficient over every sample.
//!
//! Each stage minimises eq. 13 (the sum of eq. 7 over its samples) with the bounded solver
//! (coefficients >= 0; several of Table 1's are exactly zero). Eq. 15's weighted version reuses
//! the same problem with row weights (see `local`).

use std::collections::BTreeMap;
use std::time::Instant;

use nalgebra::DVector;
use rayon::prelude::*;
use serde::Serialize;
use tintlab_model::{Band, PigmentCoefficients, PigmentSet, BANDS};

use crate::bounded_lm::{solve, Constraints, SolverOptions};
use crate::database::Database;
use crate::distance::BandTarget;
use crate::error::{FitError, Result};
use crate::forward::{ForwardModel, ProfileModel};
use crate::mixture::{Coefficients, PigmentBandProblem, Row};
use crate::sample_fit::{confidences, fit_measurement, BandFit};

/// One sample's fit quality in one band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SampleBandQuality {
    /// Minimum of eq. 7 when the sample is fitted alone (section 6.2).
    pub sample_residual: f64,
    /// Eq. 10.
    pub confidence: f64,
    /// Eq. 7 with the fitted pigment set (how well the global set predicts this sample).
    pub distance: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SampleQuality {
    pub name: String,
    pub set: String,
    pub bands: BTreeMap<Band, SampleBandQuality>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StageReport {
    pub band: Band,
    pub stage: String,
    pub samples: usize,
    /// Eq. 13 at the start and end of the stage.
    pub start: f64,
    pub end: f64,
    pub iterations: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PigmentFit {
    pub set: PigmentSet,
    pub samples: Vec<SampleQuality>,
    pub stages: Vec<StageReport>,
    pub seconds: f64,
    pub model: String,
    /// The forward model's profile shape (`qd` or `mc`).
    pub profile_model: ProfileModel,
    /// How eq. 13 weighed each sample's reflectance against its profile (`reflectance_term`:
    /// `relative` or `absolute`, and `reflectance_weight` w0; see `distance`).
    #[serde(flatten)]
    pub reflectance: crate::distance::ReflectanceWeighting,
    /// Per-sample individual fits (section 6.2), in database order.
    #[serde(skip)]
    pub sample_fits: Vec<BTreeMap<Band, BandFit>>,
}

/// Options of the global fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PigmentFitOptions {
    pub joint_refinement: bool,
    pub max_iterations: usize,
    /// eta and cure limit written into the set.
    pub eta: f64,
    pub max_total_fraction: f64,
    /// The reflectance term of the sample fits and of eq. 13.
    pub reflectance: crate::distance::ReflectanceWeighting,
}

impl Default for PigmentFitOptions {
    fn default() -> Self {
        PigmentFitOptions {
            joint_refinement: true,
            max_iterations: 60,
            eta: 1.41,
            max_total_fraction: 0.05,
            reflectance: crate::distance::ReflectanceWeighting::default(),
        }
    }
}

/// Pigment order of a fit: the database's pigments (sorted), then the base.
pub fn pigment_order(db: &Database) -> Vec<String> {
    let mut v = db.pigment_names();
    v.push(PigmentSet::BASE.to_string());
    v
}

/// Concentration vector of a sample over `order` (base = 1 - sum).
pub fn concentrations(fractions: &BTreeMap<String, f64>, order: &[String]) -> Vec<f64> {
    let total: f64 = fractions.values().sum();
    order
        .iter()
        .map(|p| {
            if p == PigmentSet::BASE {
                1.0 - total
            } else {
                fractions.get(p).copied().unwrap_or(0.0)
            }
        })
        .collect()
}

/// What the stages need to know about the database's structure.
pub struct Plan {
    pub order: Vec<String>,
    pub white: usize,
    pub base: usize,
    pub white_rows: Vec<usize>,
    /// Per colour pigment index: its dilution-set samples.
    pub colour_rows: Vec<(usize, Vec<usize>)>,
}

/// Check the database can determine the parameters, and group its samples.
pub fn plan(db: &Database) -> Result<Plan> {
    db.validate()?;
    let order = pigment_order(db);
    let white = order.iter().position(|p| p == "white").ok_or_else(|| {
        FitError::Invalid("the database has no white pigment; a white dilution set is needed to separate the base from white (section 6.1)".into())
    })?;
    let base = order.len() - 1;
    let n_params = 2 * order.len();
    if db.samples.len() < order.len() {
        return Err(FitError::Invalid(format!(
            "the database has {} samples for {} unknown (sigma_s, sigma_a) pairs per band ({} parameters: {} and the base); add samples, at least one dilution set per pigment",
            db.samples.len(),
            order.len(),
            n_params,
            order[..base].join(", ")
        )));
    }
    let white_rows: Vec<usize> = db
        .samples
        .iter()
        .enumerate()
        .filter(|(_, s)| s.fractions.iter().all(|(p, f)| p == "white" || *f == 0.0))
        .map(|(i, _)| i)
        .collect();
    let distinct: std::collections::BTreeSet<u64> = white_rows
        .iter()
        .map(|&i| {
            db.samples[i]
                .fractions
                .get("white")
                .copied()
                .unwrap_or(0.0)
                .to_bits()
        })
        .collect();
    if distinct.len() < 2 {
        return Err(FitError::Invalid(format!(
            "the white dilution set has {} distinct concentration(s); at least 2 are needed to separate the base from white (4 parameters per band)",
            distinct.len()
        )));
    }
    let mut colour_rows = Vec::new();
    for (p, name) in order.iter().enumerate() {
        if p == white || p == base {
            continue;
        }
        let rows: Vec<usize> = db
            .samples
            .iter()
            .enumerate()
            .filter(|(_, s)| {
                s.fractions.get(name).copied().unwrap_or(0.0) > 0.0
                    && s.fractions
                        .iter()
                        .all(|(q, f)| q == name || q == "white" || *f == 0.0)
            })
            .map(|(i, _)| i)
            .collect();
        if rows.is_empty() {
            return Err(FitError::Invalid(format!("pigment '{name}' has no dilution set (samples of {name} with only white besides); add at least one")));
        }
        colour_rows.push((p, rows));
    }
    Ok(Plan {
        order,
        white,
        base,
        white_rows,
        colour_rows,
    })
}

/// Fit the global pigment set of a database (eq. 13).
pub fn fit_pigments(
    model: &dyn ForwardModel,
    db: &Database,
    opts: &PigmentFitOptions,
) -> Result<PigmentFit> {
    let start = Instant::now();
    let plan = plan(db)?;
    let sample_fits: Vec<BTreeMap<Band, BandFit>> = db
        .samples
        .par_iter()
        .map(|s| {
            fit_measurement(model, &s.measurement, opts.reflectance)
                .map_err(|e| FitError::Solver(format!("sample '{}': {e}", s.name)))
        })
        .collect::<Result<_>>()?;
    let conc: Vec<Vec<f64>> = db
        .samples
        .iter()
        .map(|s| concentrations(&s.fractions, &plan.order))
        .collect();
    let per_band: Vec<(Vec<Coefficients>, Vec<StageReport>, Vec<f64>)> = BANDS
        .par_iter()
        .map(|&band| fit_band(model, db, &plan, &conc, &sample_fits, band, opts))
        .collect::<Result<_>>()?;

    let mut pigments = BTreeMap::new();
    for (p, name) in plan.order.iter().enumerate() {
        pigments.insert(
            name.clone(),
            PigmentCoefficients {
                sigma_s: per_band.iter().map(|b| b.0[p].0).collect(),
                sigma_a: per_band.iter().map(|b| b.0[p].1).collect(),
            },
        );
    }
    let set = PigmentSet {
        name: format!("fit of {}", db.name),
        eta: opts.eta,
        bands: BANDS.to_vec(),
        units: "1/mm per unit mass fraction".into(),
        max_total_fraction: opts.max_total_fraction,
        pigments,
        source: Some(format!("tintlab-fit global pigment fit (paper section 6.3, eq. 13) of database '{}' ({} samples), model {}, reflectance term {} with w0 {}", db.name, db.samples.len(), model.name(), opts.reflectance.term, opts.reflectance.w0)),
    };
    let z: Vec<Vec<f64>> = BANDS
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
    let samples = db
        .samples
        .iter()
        .enumerate()
        .map(|(m, s)| SampleQuality {
            name: s.name.clone(),
            set: s.set.clone(),
            bands: BANDS
                .iter()
                .enumerate()
                .map(|(b, band)| {
                    (
                        *band,
                        SampleBandQuality {
                            sample_residual: sample_fits[m][band].residual,
                            confidence: z[b][m],
                            distance: per_band[b].2[m],
                        },
                    )
                })
                .collect(),
        })
        .collect();
    let stages = per_band.into_iter().flat_map(|b| b.1).collect();
    Ok(PigmentFit {
        set,
        samples,
        stages,
        seconds: start.elapsed().as_secs_f64(),
        model: model.name(),
        profile_model: model.profile_model(),
        reflectance: opts.reflectance,
        sample_fits,
    })
}

/// The rows of `band` for samples `idx`, weights given per sample.
pub fn rows_for(
    db: &Database,
    conc: &[Vec<f64>],
    idx: &[usize],
    band: Band,
    weights: Option<&[f64]>,
    weighting: crate::distance::ReflectanceWeighting,
) -> Result<Vec<Row>> {
    idx.iter()
        .map(|&i| {
            let m = &db.samples[i].measurement;
            Ok(Row {
                target: BandTarget::from_band(m.band(band), m.reflectance_convention, weighting)?,
                thickness_mm: m.thickness_mm,
                eta: m.eta,
                concentrations: conc[i].clone(),
                weight: weights.map_or(1.0, |w| w[i]),
            })
        })
        .collect()
}

/// Least-squares line y = a + b x (unweighted).
fn line(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let b = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    (my - b * mx, b)
}

fn fit_band(
    model: &dyn ForwardModel,
    db: &Database,
    plan: &Plan,
    conc: &[Vec<f64>],
    fits: &[BTreeMap<Band, BandFit>],
    band: Band,
    opts: &PigmentFitOptions,
) -> Result<(Vec<Coefficients>, Vec<StageReport>, Vec<f64>)> {
    let np = plan.order.len();
    let mut coef: Vec<Coefficients> = vec![(0.0, 0.0); np];
    let mut stages = Vec::new();
    let solver = SolverOptions {
        max_iterations: opts.max_iterations,
        ftol: 1e-8,
        ..SolverOptions::default()
    };

    // 1. White stage, started from lines through the individual fits: sigma = base + c_w (white - base).
    let cw: Vec<f64> = plan
        .white_rows
        .iter()
        .map(|&i| conc[i][plan.white])
        .collect();
    let ss: Vec<f64> = plan
        .white_rows
        .iter()
        .map(|&i| fits[i][&band].sigma_s_per_mm())
        .collect();
    let sa: Vec<f64> = plan
        .white_rows
        .iter()
        .map(|&i| fits[i][&band].sigma_a_per_mm())
        .collect();
    let (is, ks) = line(&cw, &ss);
    let (ia, ka) = line(&cw, &sa);
    let base0 = (is.max(1e-4), ia.max(1e-5));
    coef[plan.base] = base0;
    coef[plan.white] = ((is + ks).max(1.0), (ia + ka).max(0.0));
    let rows = rows_for(db, conc, &plan.white_rows, band, None, opts.reflectance)?;
    coef = run_stage(
        model,
        rows,
        coef,
        vec![plan.white, plan.base],
        &solver,
        band,
        "white+base",
        &mut stages,
    )?;

    // 2. Colour stages: sigma - (1 - c_w - c_p) base - c_w white = c_p (p) ; slope through origin.
    for (p, idx) in &plan.colour_rows {
        let (mut num_s, mut num_a, mut den) = (0.0, 0.0, 0.0);
        for &i in idx {
            let c = &conc[i];
            let rest_s: f64 = (0..np).filter(|q| q != p).map(|q| c[q] * coef[q].0).sum();
            let rest_a: f64 = (0..np).filter(|q| q != p).map(|q| c[q] * coef[q].1).sum();
            let f = &fits[i][&band];
            num_s += c[*p] * (f.sigma_s_per_mm() - rest_s);
            num_a += c[*p] * (f.sigma_a_per_mm() - rest_a);
            den += c[*p] * c[*p];
        }
        coef[*p] = ((num_s / den).max(0.0), (num_a / den).max(0.0));
        let rows = rows_for(db, conc, idx, band, None, opts.reflectance)?;
        coef = run_stage(
            model,
            rows,
            coef,
            vec![*p],
            &solver,
            band,
            &plan.order[*p],
            &mut stages,
        )?;
    }

    // 3. Joint refinement over everything.
    let all: Vec<usize> = (0..db.samples.len()).collect();
    let rows = rows_for(db, conc, &all, band, None, opts.reflectance)?;
    if opts.joint_refinement {
        coef = run_stage(
            model,
            rows.clone(),
            coef,
            (0..np).collect(),
            &solver,
            band,
            "joint",
            &mut stages,
        )?;
    }
    let problem = PigmentBandProblem {
        model,
        rows,
        coefficients: coef.clone(),
        free: Vec::new(),
    };
    let distances = problem.row_distances(&DVector::zeros(0))?;
    Ok((coef, stages, distances))
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn run_stage(
    model: &dyn ForwardModel,
    rows: Vec<Row>,
    coef: Vec<Coefficients>,
    free: Vec<usize>,
    solver: &SolverOptions,
    band: Band,
    stage: &str,
    stages: &mut Vec<StageReport>,
) -> Result<Vec<Coefficients>> {
    let samples = rows.len();
    let problem = PigmentBandProblem {
        model,
        rows,
        coefficients: coef,
        free,
    };
    let x0 = problem.x_from_coefficients();
    let start = 0.5 * crate::bounded_lm::Problem::residuals(&problem, &x0)?.norm_squared();
    let sol = solve(&problem, &x0, &Constraints::non_negative(x0.len()), solver)
        .map_err(|e| FitError::Solver(format!("band {band}, stage {stage}: {e}")))?;
    stages.push(StageReport {
        band,
        stage: stage.to_string(),
        samples,
        start: 2.0 * start,
        end: 2.0 * sol.cost,
        iterations: sol.iterations,
    });
    Ok(problem.coefficients_with(&sol.x))
}
