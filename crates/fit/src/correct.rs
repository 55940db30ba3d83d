//! Closing the loop: a measured replica corrects the next recipe.
//!
//! A replica is a part made to a recipe for a target, with its *as-made* composition (from the
//! weighings) and its measurement. Three comparisons, all with the distance of eq. 7 / 9 summed
//! over bands (eq. 14's objective):
//! - `replica_distance`: the replica's measurement against the target (measured vs measured:
//!   the replica's profile interpolated at the target's fit-range radii);
//! - `predicted_replica_distance`: what the model predicted for the replica as made, against the
//!   target (did the replica miss because the recipe was poured wrong, or because the model is
//!   wrong?);
//! - `model_error_at_replica`: the model's prediction for the as-made composition against the
//!   replica's own measurement (the model's error where it matters, before the refit).
//!
//! Then the local method of section 7 (eqs. 15-17, [`crate::local`]) with the replica in the
//! database: the replica is the sample most similar to the next recipe (eq. 17 near 1), so the
//! re-weighted pigment fit (eq. 15) is pulled to reproduce it, and the recipe optimised with the
//! local coefficients (eq. 14) is the correction ("batch correction" in colour formulation).
//! One change to eq. 16's weights: samples that are not replicas of this target have their
//! confidence z multiplied by [`CorrectionOptions::database_weight`] (see there why).
//!
//! When the replica is farther from the target than predicted, [`diagnose`] says per band
//! whether the model got the reflectance or the profile wrong; the profile is summarised by the
//! reduced mean free path 1/sigma_t' (the replica's from its own single-sample fit, section
//! 6.2, against the mixture's predicted one).

use std::collections::BTreeMap;

use serde::Serialize;
use tintlab_measure::{BandMeasurement, Measurement};
use tintlab_model::{Band, PigmentSet, BANDS};

use crate::database::{Database, DatabaseSample};
use crate::distance::{BandTarget, Distance, ReflectanceWeighting};
use crate::error::{FitError, Result};
use crate::forward::{ForwardModel, SlabBand};
use crate::local::{local_recipe, LocalContext, LocalOptions};
use crate::recipe::{check_inputs, GamutTolerance, RecipeResult};
use crate::sample_fit::fit_measurement;
use crate::synth::slabs_of;

/// A measured replica.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplicaInput {
    /// The sample's name (its label in the lab).
    pub name: String,
    /// As-made pigment mass fractions of the part (from the weighings; base = the rest).
    pub fractions: BTreeMap<String, f64>,
    pub measurement: Measurement,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CorrectionOptions {
    pub local: LocalOptions,
    /// A band's reflectance counts as wrong beyond these (the gamut report's tolerances), and its
    /// profile when E (eq. 9) exceeds `profile_factor` x the replica's own fit + `profile`.
    pub tolerance: GamutTolerance,
    /// A band's profile also counts as wrong when the predicted reduced mean free path is off
    /// by more than this relative amount (0.05 = 5 %).
    pub mfp_tolerance_rel: f64,
    /// "Farther than predicted": replica_distance > (1 + this) x predicted_replica_distance.
    pub farther_margin_rel: f64,
    /// Weight of the database samples that are not replicas of this target, relative to its
    /// replicas, in eq. 16 (multiplies their confidence z). With the paper's weights (1) the
    /// whole dilution database counts as much as the replica wherever its composition is
    /// similar (a white dilution sample is ~0.9 similar to most light recipes by eq. 17), so
    /// a replica barely moves the fit; a small weight keeps the database only as the anchor of
    /// what one replica cannot determine. 1 gives the local method unchanged (`crate::local`,
    /// with its weights).
    pub database_weight: f64,
}

impl Default for CorrectionOptions {
    fn default() -> Self {
        CorrectionOptions {
            local: LocalOptions::default(),
            tolerance: GamutTolerance::default(),
            mfp_tolerance_rel: 0.05,
            farther_margin_rel: 0.1,
            database_weight: 0.02,
        }
    }
}

/// What the model got right or wrong in one band, at the replica.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BandDiagnosis {
    pub band: Band,
    pub target_reflectance: f64,
    pub replica_reflectance: f64,
    /// The model's reflectance for the as-made composition.
    pub predicted_reflectance: f64,
    /// (predicted - replica) / replica.
    pub reflectance_error_rel: f64,
    /// Reduced mean free path 1/sigma_t', mm: the replica's (single-sample fit) and the model's.
    pub replica_mfp_mm: f64,
    pub predicted_mfp_mm: f64,
    /// (predicted - replica) / replica.
    pub mfp_error_rel: f64,
    /// Eq. 7 of the model's prediction against the replica's measurement, split (eq. 9 profile
    /// term and reflectance term).
    pub model_error: Distance,
    /// The replica's own single-sample fit residual profile term (the model's floor here).
    pub replica_fit_profile: f64,
    /// Eq. 7 of the replica's measurement against the target in this band.
    pub replica_distance: f64,
    pub reflectance_wrong: bool,
    pub profile_wrong: bool,
}

/// The correction: the next recipe and the evidence.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Correction {
    /// The next recipe: mass fractions of the final part.
    pub fractions: BTreeMap<String, f64>,
    /// Eq. 14's distance the refitted model predicts for the next recipe.
    pub predicted_distance: f64,
    /// The replica's measurement against the target (sum over bands of eq. 7).
    pub replica_distance: f64,
    /// The model (before the refit) at the as-made composition against the replica's measurement.
    pub model_error_at_replica: f64,
    /// Local refinement rounds.
    pub iterations: usize,
    /// The model (before the refit) at the as-made composition against the target.
    pub predicted_replica_distance: f64,
    pub farther_than_predicted: bool,
    /// Bands where the model got something wrong at the replica (reflectance and/or profile).
    pub wrong_bands: Vec<Band>,
    pub diagnosis: Vec<BandDiagnosis>,
    /// The diagnosis in words.
    pub diagnosis_text: String,
    pub as_made_fractions: BTreeMap<String, f64>,
    /// Samples in the local method's database (the replica included).
    pub database_samples: usize,
    /// The full recipe report of the next recipe (predictions, gamut, local rounds).
    pub recipe: RecipeResult,
}

/// A band of `measured` as a prediction at the radii `r_mm`: its profile interpolated linearly
/// in log value between its points (profiles fall exponentially), or `None` at a radius it does
/// not cover.
fn profile_at(measured: &BandMeasurement, r_mm: f64) -> Option<f64> {
    let r = &measured.profile.r_mm;
    let v = &measured.profile.value;
    let i = r.partition_point(|x| *x < r_mm);
    if i < r.len() && (r[i] - r_mm).abs() < 1e-9 {
        return (v[i] > 0.0).then_some(v[i]);
    }
    if i == 0 || i >= r.len() || v[i - 1] <= 0.0 || v[i] <= 0.0 {
        return None;
    }
    let t = (r_mm - r[i - 1]) / (r[i] - r[i - 1]);
    Some((v[i - 1].ln() * (1.0 - t) + v[i].ln() * t).exp())
}

/// Eq. 7 per band between two *measurements*: `other` compared with `target` over the target's
/// fit range (restricted to the radii `other` covers).
pub fn measured_distance(
    target: &Measurement,
    other: &Measurement,
) -> Result<BTreeMap<Band, Distance>> {
    let mut out = BTreeMap::new();
    for band in BANDS {
        let (Some(t), Some(o)) = (target.bands.get(&band), other.bands.get(&band)) else {
            return Err(FitError::Invalid(format!(
                "'{}' or '{}' lacks the {band} band; measure all five bands",
                target.name, other.name
            )));
        };
        let (r, v) = t.profile.points_in(t.fit_range.r0_mm, t.fit_range.r1_mm);
        let (mut rr, mut tv, mut ov) = (Vec::new(), Vec::new(), Vec::new());
        for (ri, vi) in r.iter().zip(&v) {
            if let Some(x) = profile_at(o, *ri) {
                rr.push(*ri);
                tv.push(*vi);
                ov.push(x);
            }
        }
        if rr.len() < 3 {
            return Err(FitError::Invalid(format!(
                "band {band}: the profile of '{}' does not cover the fit range of '{}' ({:.2}-{:.2} mm); measure it over the same radii",
                other.name, target.name, t.fit_range.r0_mm, t.fit_range.r1_mm
            )));
        }
        // Eq. 7's two parts are compared, not a solver's weighted sum: any weighting does.
        let bt = BandTarget::new(
            rr,
            tv,
            t.reflectance,
            target.reflectance_convention,
            ReflectanceWeighting::default(),
        )?;
        out.insert(band, bt.distance_parts(&ov, o.reflectance));
    }
    Ok(out)
}

/// Sum over bands of [`measured_distance`]: the history's "distance to the target".
pub fn replica_distance(target: &Measurement, replica: &Measurement) -> Result<f64> {
    Ok(measured_distance(target, replica)?
        .values()
        .map(|d| d.total())
        .sum())
}

/// The model's per-band slabs for `fractions` at `thickness_mm`.
fn slabs_for(
    set: &PigmentSet,
    fractions: &BTreeMap<String, f64>,
    thickness_mm: Option<f64>,
    eta: f64,
) -> Result<Vec<SlabBand>> {
    let nonzero: BTreeMap<String, f64> = fractions
        .iter()
        .filter(|(_, f)| **f > 0.0)
        .map(|(k, v)| (k.clone(), *v))
        .collect();
    Ok(slabs_of(&set.mix(&nonzero)?, thickness_mm, eta))
}

/// Eq. 7 per band of the model's prediction for `slabs` against the measured `m`.
fn model_vs(
    model: &dyn ForwardModel,
    slabs: &[SlabBand],
    m: &Measurement,
) -> Result<BTreeMap<Band, Distance>> {
    BANDS
        .iter()
        .enumerate()
        .map(|(b, band)| {
            // Eq. 7's two parts (unweighted): any weighting does.
            let t = BandTarget::from_band(
                m.band(*band),
                m.reflectance_convention,
                ReflectanceWeighting::default(),
            )?;
            Ok((*band, t.distance_of(model, &slabs[b])?))
        })
        .collect()
}

/// Check that the replica can be used with this pigment set.
pub fn check_replica(set: &PigmentSet, replica: &ReplicaInput) -> Result<()> {
    replica.measurement.validate()?;
    if let Some(p) = replica
        .fractions
        .iter()
        .find(|(p, f)| **f > 0.0 && !set.pigments.contains_key(*p))
        .map(|(p, _)| p)
    {
        return Err(FitError::Invalid(format!(
            "replica '{}' contains pigment '{p}', which the pigment set '{}' does not have (it was made from another pigment set: {}); correct it with the set its recipe came from",
            replica.name,
            set.name,
            set.pigment_names().join(", ")
        )));
    }
    let total: f64 = replica.fractions.values().sum();
    if replica
        .fractions
        .values()
        .any(|f| !(f.is_finite() && *f >= 0.0))
        || total >= 1.0
    {
        return Err(FitError::Invalid(format!(
            "replica '{}': its as-made fractions are not mass fractions (each >= 0, total < 1): {:?}",
            replica.name, replica.fractions
        )));
    }
    if (replica.measurement.eta - set.eta).abs() > 1e-6 {
        return Err(FitError::Invalid(format!(
            "replica '{}' was measured with eta {}, the pigment set has eta {}; use the same base material",
            replica.name, replica.measurement.eta, set.eta
        )));
    }
    Ok(())
}

/// Per-band diagnosis of the model at the replica (see the module docs).
pub fn diagnose(
    model: &dyn ForwardModel,
    set: &PigmentSet,
    target: &Measurement,
    replica: &ReplicaInput,
    opts: &CorrectionOptions,
) -> Result<Vec<BandDiagnosis>> {
    check_replica(set, replica)?;
    let m = &replica.measurement;
    let slabs = slabs_for(set, &replica.fractions, m.thickness_mm, m.eta)?;
    let err = model_vs(model, &slabs, m)?;
    let vs_target = measured_distance(target, m)?;
    let own = fit_measurement(model, m, opts.local.recipe.reflectance)?;
    let tol = &opts.tolerance;
    BANDS
        .iter()
        .enumerate()
        .map(|(b, band)| {
            let bm = m.band(*band);
            let predicted_reflectance = model.reflectance(&slabs[b], m.reflectance_convention)?;
            let replica_mfp_mm = 1.0 / own[band].sigma_t_per_mm;
            let predicted_mfp_mm = 1.0 / slabs[b].sigma_t_per_mm;
            let mfp_error_rel = predicted_mfp_mm / replica_mfp_mm - 1.0;
            let drho = predicted_reflectance - bm.reflectance;
            let e = err[band];
            let floor = own[band].distance.profile;
            Ok(BandDiagnosis {
                band: *band,
                target_reflectance: target.band(*band).reflectance,
                replica_reflectance: bm.reflectance,
                predicted_reflectance,
                reflectance_error_rel: drho / bm.reflectance.max(1e-9),
                replica_mfp_mm,
                predicted_mfp_mm,
                mfp_error_rel,
                model_error: e,
                replica_fit_profile: floor,
                replica_distance: vs_target[band].total(),
                reflectance_wrong: drho.abs()
                    > tol.reflectance_abs + tol.reflectance_rel * bm.reflectance,
                profile_wrong: mfp_error_rel.abs() > opts.mfp_tolerance_rel
                    || e.profile > tol.profile_factor * floor + tol.profile,
            })
        })
        .collect()
}

/// The diagnosis in words, worst band first.
pub fn diagnosis_text(
    diagnosis: &[BandDiagnosis],
    replica_distance: f64,
    predicted_replica_distance: f64,
    farther: bool,
) -> String {
    let mut s = if farther {
        format!(
            "The replica is farther from the target than the model predicted (distance {replica_distance:.3e} measured vs {predicted_replica_distance:.3e} predicted for it as made)."
        )
    } else {
        format!(
            "The replica is as close to the target as the model predicted for it as made, or closer (distance {replica_distance:.3e} measured vs {predicted_replica_distance:.3e} predicted)."
        )
    };
    let mut wrong: Vec<&BandDiagnosis> = diagnosis
        .iter()
        .filter(|d| d.reflectance_wrong || d.profile_wrong)
        .collect();
    wrong.sort_by(|a, b| b.model_error.total().total_cmp(&a.model_error.total()));
    if wrong.is_empty() {
        s += " The model reproduces the replica in every band within tolerance.";
        return s;
    }
    s += " Where the model got it wrong:";
    for d in wrong {
        let mut parts = Vec::new();
        if d.reflectance_wrong {
            parts.push(format!(
                "reflectance (predicted {:.4}, measured {:.4}, {:+.1} %)",
                d.predicted_reflectance,
                d.replica_reflectance,
                100.0 * d.reflectance_error_rel
            ));
        }
        if d.profile_wrong {
            parts.push(format!(
                "profile: mean free path predicted {:.3} mm, measured {:.3} mm ({:+.1} %), profile distance E {:.2e}",
                d.predicted_mfp_mm,
                d.replica_mfp_mm,
                100.0 * d.mfp_error_rel,
                d.model_error.profile
            ));
        }
        s += &format!("\n  {}: {}", d.band.name(), parts.join("; "));
    }
    s
}

/// Compare the replica with the target and the model, refit locally with the replica in the
/// database (section 7, eqs. 15-17) and propose the next recipe.
///
/// `others` is the rest of the lab's fitting database (dilution samples, earlier replicas); the
/// replica joins it under its own name (a sample of that name in `others` is replaced).
/// `earlier_replicas` names the samples of `others` that are replicas of the same target: they
/// keep their full weight in eq. 16, the rest is weighted by `opts.database_weight`.
pub fn correct_recipe(
    model: &dyn ForwardModel,
    set: &PigmentSet,
    others: &[DatabaseSample],
    earlier_replicas: &[String],
    target: &Measurement,
    replica: &ReplicaInput,
    opts: &CorrectionOptions,
) -> Result<Correction> {
    check_inputs(target, set, &opts.local.recipe)?;
    if !(opts.database_weight.is_finite()
        && opts.database_weight > 0.0
        && opts.database_weight <= 1.0)
    {
        return Err(FitError::Invalid(format!(
            "database weight {} must be in (0, 1] (1: the paper's weights)",
            opts.database_weight
        )));
    }
    check_replica(set, replica)?;
    let m = &replica.measurement;
    let diagnosis = diagnose(model, set, target, replica, opts)?;
    let replica_distance: f64 = diagnosis.iter().map(|d| d.replica_distance).sum();
    let model_error_at_replica: f64 = diagnosis.iter().map(|d| d.model_error.total()).sum();
    let slabs = slabs_for(set, &replica.fractions, m.thickness_mm, m.eta)?;
    // What the model predicted for the replica as made, against the target (the replica's
    // own thickness: it is the part that was made).
    let predicted_replica_distance: f64 = model_vs(model, &slabs, target)?
        .values()
        .map(|d| d.total())
        .sum();
    let farther = replica_distance > (1.0 + opts.farther_margin_rel) * predicted_replica_distance;
    let wrong_bands = diagnosis
        .iter()
        .filter(|d| d.reflectance_wrong || d.profile_wrong)
        .map(|d| d.band)
        .collect();
    let diagnosis_text = diagnosis_text(
        &diagnosis,
        replica_distance,
        predicted_replica_distance,
        farther,
    );

    let mut samples: Vec<DatabaseSample> = others
        .iter()
        .filter(|s| s.name != replica.name)
        .cloned()
        .collect();
    if let Some(s) = samples.iter().find(|s| {
        s.fractions
            .iter()
            .any(|(p, f)| *f > 0.0 && !set.pigments.contains_key(p))
    }) {
        return Err(FitError::Invalid(format!(
            "database sample '{}' uses a pigment the pigment set '{}' does not have; leave samples of other pigment sets out",
            s.name, set.name
        )));
    }
    samples.push(DatabaseSample {
        name: replica.name.clone(),
        set: "replica".into(),
        fractions: replica
            .fractions
            .iter()
            .filter(|(_, f)| **f > 0.0)
            .map(|(k, v)| (k.clone(), *v))
            .collect(),
        measurement: m.clone(),
    });
    let db = Database::new("lab samples and replicas", samples);
    let mut ctx = LocalContext::new(model, &db, opts.local.recipe.reflectance)?;
    for (m, s) in db.samples.iter().enumerate() {
        if s.name != replica.name && !earlier_replicas.contains(&s.name) {
            for z in ctx.confidences.iter_mut() {
                z[m] *= opts.database_weight;
            }
        }
    }
    let recipe = local_recipe(model, set, &ctx, target, &opts.local)?;
    Ok(Correction {
        fractions: recipe.fractions.clone(),
        predicted_distance: recipe.distance,
        replica_distance,
        model_error_at_replica,
        iterations: recipe.iterations,
        predicted_replica_distance,
        farther_than_predicted: farther,
        wrong_bands,
        diagnosis,
        diagnosis_text,
        as_made_fractions: replica.fractions.clone(),
        database_samples: db.samples.len(),
        recipe,
    })
}
