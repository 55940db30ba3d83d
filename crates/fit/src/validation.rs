//! The validation benchmark (paper section 10.1, issue 4): synthetic targets, mixtures of the
//! six pigments of the ground truth (thin and thick, bright and dark), "measured" by Monte Carlo,
//! matched by the recipe optimiser with a pigment set (fitted from a synthetic database), and the
//! recipe's own Monte Carlo simulation (with the *true* pigments) compared with the target:
//! - relative reflectance error |rho_recipe - rho_target| / rho_target (device_45_0), mean over
//!   bands; the two runs share their random numbers (same seed), so MC noise mostly cancels;
//! - relative reduced-mean-free-path error |1/sigma_t,recipe - 1/sigma_t,target| * sigma_t,target,
//!   mean over bands (true coefficients of both mixtures).

use std::collections::BTreeMap;

use serde::Serialize;
use tintlab_model::PigmentSet;

use crate::error::Result;
use crate::forward::ForwardModel;
use crate::local::{local_recipe, LocalContext, LocalOptions};
use crate::recipe::{optimise_recipe, RecipeOptions, RecipeResult};
use crate::synth::{mc_band, measure_by_mc, slabs_of, MeasureSpec};

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValidationTarget {
    pub name: String,
    pub fractions: BTreeMap<String, f64>,
    pub thickness_mm: f64,
    pub thin: bool,
    pub dark: bool,
}

fn target(name: &str, thickness_mm: f64, dark: bool, f: &[(&str, f64)]) -> ValidationTarget {
    ValidationTarget {
        name: name.into(),
        fractions: f.iter().map(|(p, c)| (p.to_string(), *c)).collect(),
        thickness_mm,
        thin: thickness_mm < 5.0,
        dark,
    }
}

/// The 16 targets of the benchmark (mass fractions; 0.001 = 0.1 %).
pub fn standard_targets() -> Vec<ValidationTarget> {
    vec![
        target(
            "thick-bright-yellow",
            20.0,
            false,
            &[("white", 0.003), ("yellow", 0.002)],
        ),
        target(
            "thick-pink",
            20.0,
            false,
            &[("white", 0.002), ("red", 0.0002)],
        ),
        target(
            "thick-light-blue",
            20.0,
            false,
            &[("white", 0.001), ("blue", 0.0001)],
        ),
        target(
            "thick-mint",
            20.0,
            false,
            &[("white", 0.001), ("green", 0.0005)],
        ),
        target(
            "thick-grey",
            20.0,
            false,
            &[("white", 0.0005), ("black", 0.00005)],
        ),
        target(
            "thick-skin",
            20.0,
            false,
            &[("white", 0.005), ("yellow", 0.001), ("red", 0.00005)],
        ),
        target("thick-white", 20.0, false, &[("white", 0.01)]),
        target(
            "thick-dark-navy",
            20.0,
            true,
            &[("white", 0.0002), ("black", 0.0001), ("blue", 0.00005)],
        ),
        target(
            "thick-dark-orange",
            20.0,
            true,
            &[("white", 0.0002), ("red", 0.0005), ("yellow", 0.002)],
        ),
        target(
            "thin-yellow",
            3.0,
            false,
            &[("white", 0.003), ("yellow", 0.001)],
        ),
        target(
            "thin-blue",
            3.0,
            false,
            &[("white", 0.002), ("blue", 0.0001)],
        ),
        target(
            "thin-green-yellow",
            4.0,
            false,
            &[("white", 0.004), ("green", 0.0002), ("yellow", 0.0005)],
        ),
        target(
            "thin-peach",
            2.0,
            false,
            &[("white", 0.0015), ("red", 0.0001), ("yellow", 0.0005)],
        ),
        target(
            "thin-dark-grey",
            2.0,
            true,
            &[("white", 0.001), ("black", 0.0001)],
        ),
        target(
            "thin-dark-purple",
            2.0,
            true,
            &[("white", 0.0005), ("red", 0.0003), ("blue", 0.0001)],
        ),
        target(
            "thin-dark-olive",
            3.0,
            true,
            &[("white", 0.0003), ("black", 0.00005), ("yellow", 0.0005)],
        ),
    ]
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValidationRow {
    pub target: String,
    pub method: String,
    pub thin: bool,
    pub dark: bool,
    pub true_fractions: BTreeMap<String, f64>,
    pub recipe: BTreeMap<String, f64>,
    /// Mean over bands of the relative reflectance error, percent.
    pub reflectance_error_percent: f64,
    /// Mean over bands of the relative reduced-mean-free-path error, percent.
    pub mfp_error_percent: f64,
    pub distance: f64,
    pub in_gamut: bool,
    pub seconds: f64,
}

/// Compare a recipe's Monte Carlo with the target's (true pigments, same seeds).
pub fn compare(
    truth: &PigmentSet,
    t: &ValidationTarget,
    recipe: &BTreeMap<String, f64>,
    spec: &MeasureSpec,
) -> Result<(f64, f64)> {
    let ts = slabs_of(&truth.mix(&t.fractions)?, Some(t.thickness_mm), truth.eta);
    let rs = slabs_of(&truth.mix(recipe)?, Some(t.thickness_mm), truth.eta);
    let (mut rho_err, mut mfp_err) = (0.0, 0.0);
    for b in 0..ts.len() {
        let seed = spec.seed.wrapping_mul(7919).wrapping_add(b as u64);
        let mt = mc_band(&ts[b], spec, seed, false)?;
        let mr = mc_band(&rs[b], spec, seed, false)?;
        rho_err += (mr.reflectance - mt.reflectance).abs() / mt.reflectance;
        mfp_err += (ts[b].sigma_t_per_mm / rs[b].sigma_t_per_mm - 1.0).abs();
    }
    let n = ts.len() as f64;
    Ok((100.0 * rho_err / n, 100.0 * mfp_err / n))
}

/// Run the benchmark for `targets` with the global method and, when a database context is
/// given, the local method too.
pub fn run(
    model: &dyn ForwardModel,
    truth: &PigmentSet,
    set: &PigmentSet,
    local: Option<&LocalContext>,
    targets: &[ValidationTarget],
    spec: &MeasureSpec,
) -> Result<Vec<ValidationRow>> {
    let mut rows = Vec::new();
    for (i, t) in targets.iter().enumerate() {
        let slabs = slabs_of(&truth.mix(&t.fractions)?, Some(t.thickness_mm), truth.eta);
        let ms = MeasureSpec {
            seed: spec.seed.wrapping_add(1000 * i as u64),
            ..*spec
        };
        let m = measure_by_mc(&t.name, &slabs, &ms)?;
        let mut results: Vec<(&str, RecipeResult)> = vec![(
            "global",
            optimise_recipe(model, set, &m, &RecipeOptions::default())?,
        )];
        if let Some(ctx) = local {
            results.push((
                "local",
                local_recipe(model, set, ctx, &m, &LocalOptions::default())?,
            ));
        }
        for (method, r) in results {
            let (rho, mfp) = compare(truth, t, &r.fractions, &ms)?;
            rows.push(ValidationRow {
                target: t.name.clone(),
                method: method.into(),
                thin: t.thin,
                dark: t.dark,
                true_fractions: t.fractions.clone(),
                recipe: r.fractions.clone(),
                reflectance_error_percent: rho,
                mfp_error_percent: mfp,
                distance: r.distance,
                in_gamut: r.in_gamut,
                seconds: r.seconds,
            });
        }
    }
    Ok(rows)
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub method: String,
    pub targets: usize,
    pub mean_reflectance_error_percent: f64,
    pub mean_mfp_error_percent: f64,
    pub dark_or_thin_reflectance_error_percent: f64,
    pub dark_or_thin_mfp_error_percent: f64,
}

pub fn summarise(rows: &[ValidationRow]) -> Vec<Summary> {
    let mut out = Vec::new();
    for method in ["global", "local"] {
        let r: Vec<&ValidationRow> = rows.iter().filter(|r| r.method == method).collect();
        if r.is_empty() {
            continue;
        }
        let mean = |v: &[&ValidationRow], f: &dyn Fn(&ValidationRow) -> f64| {
            if v.is_empty() {
                f64::NAN
            } else {
                v.iter().map(|x| f(x)).sum::<f64>() / v.len() as f64
            }
        };
        let dt: Vec<&ValidationRow> = r.iter().copied().filter(|x| x.dark || x.thin).collect();
        out.push(Summary {
            method: method.into(),
            targets: r.len(),
            mean_reflectance_error_percent: mean(&r, &|x| x.reflectance_error_percent),
            mean_mfp_error_percent: mean(&r, &|x| x.mfp_error_percent),
            dark_or_thin_reflectance_error_percent: mean(&dt, &|x| x.reflectance_error_percent),
            dark_or_thin_mfp_error_percent: mean(&dt, &|x| x.mfp_error_percent),
        });
    }
    out
}

/// The table as text.
pub fn table(rows: &[ValidationRow]) -> String {
    let mut s = format!(
        "{:<22} {:<6} {:>5} {:>5} {:>10} {:>9} {:>10} {:>6}\n",
        "target", "method", "thin", "dark", "rho err %", "mfp err %", "distance", "gamut"
    );
    for r in rows {
        s += &format!(
            "{:<22} {:<6} {:>5} {:>5} {:>10.3} {:>9.2} {:>10.2e} {:>6}\n",
            r.target,
            r.method,
            r.thin,
            r.dark,
            r.reflectance_error_percent,
            r.mfp_error_percent,
            r.distance,
            r.in_gamut
        );
    }
    for m in summarise(rows) {
        s += &format!(
            "{}: {} targets, mean rho error {:.3} %, mean mfp error {:.2} % (dark or thin: {:.3} %, {:.2} %)\n",
            m.method, m.targets, m.mean_reflectance_error_percent, m.mean_mfp_error_percent, m.dark_or_thin_reflectance_error_percent, m.dark_or_thin_mfp_error_percent
        );
    }
    s
}
