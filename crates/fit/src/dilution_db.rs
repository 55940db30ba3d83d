//! A synthetic dilution database like the paper's (section 6.1), from a ground-truth pigment set:
//! a white-only dilution set and, for each colour pigment, a set mixed with 0.05 % white.
//!
//! Concentrations follow the paper's rule, evaluated with the forward model on the truth:
//! - the smallest concentration is the first on a sqrt(2) ladder whose appearance differs
//!   from white alone (0.05 %) in both colour (|d rho| >= `min_reflectance_change` in some band)
//!   and profile (E of eq. 9 >= `min_profile_change` in some band);
//! - the largest is the last whose shortest measurable profile (from the fibre edge to where the
//!   profile falls below the camera's dynamic range) is at least 3 mm in every band;
//! - `levels` concentrations are spaced geometrically between the two.
//!
//! Samples are thick: thickness = max(20 mm, 10 / smallest sigma_t), optical thickness >= 10.

use std::collections::BTreeMap;

use rayon::prelude::*;
use serde::Serialize;
use tintlab_measure::ReflectanceConvention;
use tintlab_model::PigmentSet;

use crate::database::{Database, DatabaseSample};
use crate::distance::BandTarget;
use crate::error::{FitError, Result};
use crate::forward::ForwardModel;
use crate::synth::{measure_by_mc, measure_by_model, slabs_of, MeasureSpec};

/// Monte Carlo photon packets per band of a simulated database sample's reflectance.
///
/// Why this many: the database stands in for measured samples whose device noise is modelled
/// separately (0.1 % on rho, [`MeasureSpec::reflectance_noise_rel`]); the paper's synthetic
/// database was path-traced to convergence. At 50 000 photons the Monte Carlo's own noise on a
/// sample's rho is several times the device's (about 0.3-0.4 %, scaled from the 0.03-0.05 % SE
/// at 4M photons of `examples/error_budget.rs`), and the pigment fit cannot weigh the reflectances
/// as much as they deserve ([`crate::distance::RELATIVE_REFLECTANCE_WEIGHT`]); at 1M the
/// database's noise is below the device's, and the validation benchmark's recipes are
/// measurably better (docs/validation.md). About 10 minutes of Monte Carlo for the 56-sample
/// database on 2 cores. Pinned by the full validation benchmark
/// (`cargo test -p tintlab-fit --release --test mc_validation -- --ignored`).
pub const DATABASE_REFLECTANCE_PHOTONS: u64 = 1_000_000;

/// Photon packets per band of a simulated database sample's profile (the figures of
/// [`DATABASE_REFLECTANCE_PHOTONS`] were measured with these).
pub const DATABASE_PROFILE_PHOTONS: u64 = 200_000;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DilutionSpec {
    /// White in every colour dilution set (mass fraction; the paper's 0.05 %).
    pub white_fraction: f64,
    /// Further white fractions at which every colour dilution set is repeated with the same
    /// colour concentrations (not the paper's design; empty by default). A second white level
    /// ties each pigment's coefficients to white's at the white loads targets have.
    pub extra_white_fractions: Vec<f64>,
    /// White-only set: concentrations from `white_fraction` up to this (then the length rule).
    pub white_max: f64,
    pub levels: usize,
    pub min_reflectance_change: f64,
    pub min_profile_change: f64,
    /// Shortest measurable profile, mm (the paper's 3 mm).
    pub min_profile_mm: f64,
    /// Camera dynamic range: the profile is measurable down to this fraction of its value at the
    /// fibre edge.
    pub dynamic_range: f64,
    pub min_optical_thickness: f64,
    pub min_thickness_mm: f64,
    pub measure: MeasureSpec,
    /// Measure by Monte Carlo (true) or with the forward model itself (false, fast).
    pub monte_carlo: bool,
}

impl Default for DilutionSpec {
    fn default() -> Self {
        DilutionSpec {
            white_fraction: 0.0005,
            extra_white_fractions: Vec::new(),
            white_max: 0.01,
            levels: 5,
            min_reflectance_change: 0.02,
            min_profile_change: 1e-3,
            min_profile_mm: 3.0,
            dynamic_range: 1e-4,
            min_optical_thickness: 10.0,
            min_thickness_mm: 20.0,
            measure: MeasureSpec {
                reflectance_photons: DATABASE_REFLECTANCE_PHOTONS,
                profile_photons: DATABASE_PROFILE_PHOTONS,
                ..MeasureSpec::default()
            },
            monte_carlo: true,
        }
    }
}

/// One planned sample.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlannedSample {
    pub name: String,
    pub set: String,
    pub fractions: BTreeMap<String, f64>,
    pub thickness_mm: f64,
}

fn thickness_for(
    set: &PigmentSet,
    fractions: &BTreeMap<String, f64>,
    spec: &DilutionSpec,
) -> Result<f64> {
    let mix = set.mix(fractions)?;
    let min_t = (0..mix.sigma_s.len())
        .map(|b| mix.sigma_t(b))
        .fold(f64::INFINITY, f64::min);
    Ok(spec
        .min_thickness_mm
        .max((spec.min_optical_thickness / min_t).ceil()))
}

const R_GRID_STEP_MM: f64 = 0.05;

/// Radii where the model profile is measurable, in every band: (shortest length over bands, mm).
fn shortest_profile_mm(
    model: &dyn ForwardModel,
    set: &PigmentSet,
    fractions: &BTreeMap<String, f64>,
    spec: &DilutionSpec,
) -> Result<f64> {
    let d = thickness_for(set, fractions, spec)?;
    let slabs = slabs_of(&set.mix(fractions)?, Some(d), set.eta);
    let r0 = spec.measure.r_min_mm;
    let n = ((spec.measure.r_max_mm - r0) / R_GRID_STEP_MM) as usize;
    let r: Vec<f64> = (0..=n).map(|i| r0 + R_GRID_STEP_MM * i as f64).collect();
    let mut shortest = f64::INFINITY;
    for s in &slabs {
        let p = model
            .predict(s, ReflectanceConvention::Device45_0, &r)?
            .profile;
        let floor = p[0] * spec.dynamic_range;
        let last = p.iter().rposition(|v| *v >= floor).unwrap_or(0);
        shortest = shortest.min(r[last] - r0);
    }
    Ok(shortest)
}

/// Does the mixture differ from `reference` in both colour and profile (see module docs)?
fn distinguishable(
    model: &dyn ForwardModel,
    set: &PigmentSet,
    a: &BTreeMap<String, f64>,
    reference: &BTreeMap<String, f64>,
    spec: &DilutionSpec,
) -> Result<bool> {
    let d = thickness_for(set, reference, spec)?;
    let sa = slabs_of(&set.mix(a)?, Some(d), set.eta);
    let sr = slabs_of(&set.mix(reference)?, Some(d), set.eta);
    let r: Vec<f64> = (0..60).map(|i| 1.0 + 0.25 * i as f64).collect();
    let (mut colour, mut profile) = (false, false);
    for (x, y) in sa.iter().zip(&sr) {
        let px = model.predict(x, ReflectanceConvention::Device45_0, &r)?;
        let py = model.predict(y, ReflectanceConvention::Device45_0, &r)?;
        colour |= (px.reflectance - py.reflectance).abs() >= spec.min_reflectance_change;
        let t = BandTarget::new(
            r.clone(),
            py.profile.clone(),
            py.reflectance,
            ReflectanceConvention::Device45_0,
            // Only the profile term is compared here.
            crate::distance::ReflectanceWeighting::default(),
        )?;
        profile |= t.distance_parts(&px.profile, px.reflectance).profile >= spec.min_profile_change;
    }
    Ok(colour && profile)
}

fn geometric(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if n <= 1 || hi <= lo {
        return vec![lo];
    }
    (0..n)
        .map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64))
        .map(|c| (c * 1e7).round() / 1e7)
        .collect()
}

/// Plan the dilution sets (no measurement yet).
pub fn plan_dilutions(
    model: &dyn ForwardModel,
    set: &PigmentSet,
    spec: &DilutionSpec,
) -> Result<Vec<PlannedSample>> {
    if !set.pigments.contains_key("white") {
        return Err(FitError::Invalid(format!(
            "the pigment set '{}' has no white pigment; the dilution design needs one",
            set.name
        )));
    }
    let mut out = Vec::new();
    let white_only = |c: f64| -> BTreeMap<String, f64> { [("white".to_string(), c)].into() };
    // White set: from the colour sets' white up to white_max, shortened by the length rule.
    let ladder: Vec<f64> = (0..40)
        .map(|k| spec.white_fraction * 2f64.powf(k as f64 / 2.0))
        .take_while(|c| *c <= spec.white_max * 1.0001)
        .collect();
    let mut hi = spec.white_fraction;
    for &c in &ladder {
        if shortest_profile_mm(model, set, &white_only(c), spec)? >= spec.min_profile_mm {
            hi = c;
        }
    }
    for c in geometric(spec.white_fraction, hi, spec.levels + 1) {
        let f = white_only(c);
        out.push(PlannedSample {
            name: format!("white-{:.4}%", c * 100.0),
            set: "white".into(),
            thickness_mm: thickness_for(set, &f, spec)?,
            fractions: f,
        });
    }
    let reference = white_only(spec.white_fraction);
    for p in set.pigment_names() {
        if p == "white" {
            continue;
        }
        let mix = |c: f64| -> BTreeMap<String, f64> {
            [
                ("white".to_string(), spec.white_fraction),
                (p.to_string(), c),
            ]
            .into()
        };
        let cap = set.max_total_fraction - spec.white_fraction;
        let ladder: Vec<f64> = (0..60)
            .map(|k| 1e-6 * 2f64.powf(k as f64 / 2.0))
            .take_while(|c| *c <= cap)
            .collect();
        let mut lo = None;
        let mut hi = None;
        for &c in &ladder {
            if lo.is_none() && distinguishable(model, set, &mix(c), &reference, spec)? {
                lo = Some(c);
            }
            if lo.is_some() {
                if shortest_profile_mm(model, set, &mix(c), spec)? >= spec.min_profile_mm {
                    hi = Some(c);
                } else {
                    break;
                }
            }
        }
        let (Some(lo), Some(hi)) = (lo, hi) else {
            return Err(FitError::Invalid(format!(
                "no concentration of '{p}' is both distinguishable from white alone and leaves a {} mm profile; check the pigment set",
                spec.min_profile_mm
            )));
        };
        for c in geometric(lo, hi, spec.levels) {
            let f = mix(c);
            out.push(PlannedSample {
                name: format!("{p}-{:.5}%", c * 100.0),
                set: p.to_string(),
                thickness_mm: thickness_for(set, &f, spec)?,
                fractions: f,
            });
            for &w in &spec.extra_white_fractions {
                if !(w > 0.0 && w + c <= set.max_total_fraction) {
                    return Err(FitError::Invalid(format!(
                        "extra white fraction {w}: give a mass fraction > 0 that leaves room for {p} at {c} under the cure limit {}",
                        set.max_total_fraction
                    )));
                }
                let f: BTreeMap<String, f64> =
                    [("white".to_string(), w), (p.to_string(), c)].into();
                out.push(PlannedSample {
                    name: format!("{p}-{:.5}%-white-{:.3}%", c * 100.0, w * 100.0),
                    set: p.to_string(),
                    thickness_mm: thickness_for(set, &f, spec)?,
                    fractions: f,
                });
            }
        }
    }
    Ok(out)
}

/// Plan and "measure" the database.
pub fn simulate_database(
    model: &dyn ForwardModel,
    truth: &PigmentSet,
    spec: &DilutionSpec,
) -> Result<Database> {
    truth.validate()?;
    let planned = plan_dilutions(model, truth, spec)?;
    let samples: Vec<DatabaseSample> = planned
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let slabs = slabs_of(&truth.mix(&p.fractions)?, Some(p.thickness_mm), truth.eta);
            let ms = MeasureSpec {
                seed: spec
                    .measure
                    .seed
                    .wrapping_mul(1_000_003)
                    .wrapping_add(i as u64),
                ..spec.measure
            };
            let m = if spec.monte_carlo {
                measure_by_mc(&p.name, &slabs, &ms)?
            } else {
                measure_by_model(&p.name, &slabs, model, &ms)?
            };
            Ok(DatabaseSample {
                name: p.name.clone(),
                set: p.set.clone(),
                fractions: p.fractions.clone(),
                measurement: m,
            })
        })
        .collect::<Result<_>>()?;
    let mut db = Database::new(&format!("synthetic dilutions of {}", truth.name), samples);
    db.truth = Some(truth.clone());
    db.notes.push(format!(
        "made by tintlab-fit (section 6.1 rule): white set + one set per colour pigment with {} % white; measured by {}; {} levels; model for the design: {}",
        spec.white_fraction * 100.0,
        if spec.monte_carlo { "Monte Carlo with added device noise (not the image-level device simulator)" } else { "the forward model (model-consistent)" },
        spec.levels,
        model.name()
    ));
    Ok(db)
}
