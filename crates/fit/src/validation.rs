//! The validation benchmark (paper section 10.1): synthetic targets, mixtures of the
//! six pigments of the ground truth (thin and thick, bright and dark), "measured" by Monte Carlo,
//! matched by the recipe optimiser with a pigment set (fitted from a synthetic database), and the
//! recipe's own Monte Carlo simulation (with the *true* pigments) compared with the target:
//! - relative reflectance error |rho_recipe - rho_target| / rho_target (device_45_0), mean over
//!   bands; the two runs share their random numbers (same seed), so the comparison's own noise
//!   mostly cancels (the noise of the *measured* reflectance the optimiser matched does not: see
//!   [`measure_targets_split`]);
//! - relative reduced-mean-free-path error |1/sigma_t,recipe - 1/sigma_t,target| * sigma_t,target,
//!   mean over bands (true coefficients of both mixtures).

use std::collections::BTreeMap;

use serde::Serialize;
use tintlab_measure::Measurement;
use tintlab_model::PigmentSet;

use crate::error::Result;
use crate::forward::{ForwardModel, ProfileModel};
use crate::local::{local_recipe, LocalContext, LocalOptions};
use crate::recipe::{optimise_recipe, RecipeResult};
use crate::synth::{mc_band, measure_by_mc, slabs_of, MeasureSpec};

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValidationTarget {
    pub name: String,
    pub fractions: BTreeMap<String, f64>,
    pub thickness_mm: f64,
    pub thin: bool,
    pub dark: bool,
    /// Which set it belongs to: "standard" (the standard target set of 16) or "dark-thin" (the
    /// dark and thin targets).
    pub group: String,
}

fn target(name: &str, thickness_mm: f64, dark: bool, f: &[(&str, f64)]) -> ValidationTarget {
    ValidationTarget {
        name: name.into(),
        fractions: f.iter().map(|(p, c)| (p.to_string(), *c)).collect(),
        thickness_mm,
        thin: thickness_mm < 5.0,
        dark,
        group: "standard".into(),
    }
}

/// The dark and optically thin targets: reduced albedo 0.6-0.85 in some bands and optical
/// thickness 2-5 in every band (with the ground truth of Table 1), where diffusion is worst (the
/// paper's "silicone mixture 2"). Albedo / optical thickness per band (blue..red), Table 1:
/// - dt-red-glaze     0.85/4.2 0.78/4.5 0.73/4.5 0.95/3.7 1.00/3.0
/// - dt-blue-glaze    0.99/3.7 0.98/3.6 0.96/3.4 0.76/3.7 0.78/3.8
/// - dt-green-glaze   0.95/4.0 0.98/3.7 0.97/3.6 0.75/3.9 0.66/4.6
/// - dt-smoke         0.87/4.1 0.87/4.1 0.86/3.8 0.85/3.4 0.85/3.5
/// - dt-wine          0.84/4.1 0.75/4.4 0.70/4.4 0.82/4.2 0.84/3.4
/// - dt-moss          0.91/4.4 0.94/4.1 0.93/3.9 0.78/3.9 0.72/4.4
/// - dt-slate         0.89/4.5 0.88/4.5 0.87/4.2 0.79/3.9 0.80/4.1
pub fn dark_thin_targets() -> Vec<ValidationTarget> {
    let t = |name: &str, d: f64, f: &[(&str, f64)]| ValidationTarget {
        group: "dark-thin".into(),
        ..target(name, d, true, f)
    };
    vec![
        t("dt-red-glaze", 2.0, &[("white", 0.002), ("red", 0.0006)]),
        t("dt-blue-glaze", 2.0, &[("white", 0.002), ("blue", 0.0004)]),
        t(
            "dt-green-glaze",
            2.0,
            &[("white", 0.002), ("green", 0.003), ("yellow", 0.001)],
        ),
        t("dt-smoke", 2.0, &[("white", 0.002), ("black", 0.0008)]),
        t(
            "dt-wine",
            2.5,
            &[("white", 0.0015), ("red", 0.0005), ("blue", 0.0002)],
        ),
        t(
            "dt-moss",
            2.0,
            &[
                ("white", 0.002),
                ("green", 0.002),
                ("black", 0.0003),
                ("yellow", 0.002),
            ],
        ),
        t(
            "dt-slate",
            1.5,
            &[("white", 0.003), ("black", 0.001), ("blue", 0.0002)],
        ),
    ]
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
    pub group: String,
    pub method: String,
    /// `qd` or `mc`.
    pub profile_model: crate::forward::ProfileModel,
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
    compare_with(truth, t, recipe, spec, None)
}

/// The target's Monte Carlo reflectance per band, with the seeds [`compare`] uses.
pub fn target_reflectances(
    truth: &PigmentSet,
    t: &ValidationTarget,
    spec: &MeasureSpec,
) -> Result<Vec<f64>> {
    let ts = slabs_of(&truth.mix(&t.fractions)?, Some(t.thickness_mm), truth.eta);
    (0..ts.len())
        .map(|b| {
            let seed = spec.seed.wrapping_mul(7919).wrapping_add(b as u64);
            Ok(mc_band(&ts[b], spec, seed, false)?.reflectance)
        })
        .collect()
}

/// [`compare`] with the target's reflectances computed beforehand ([`target_reflectances`]).
pub fn compare_with(
    truth: &PigmentSet,
    t: &ValidationTarget,
    recipe: &BTreeMap<String, f64>,
    spec: &MeasureSpec,
    target_reflectance: Option<&[f64]>,
) -> Result<(f64, f64)> {
    let ts = slabs_of(&truth.mix(&t.fractions)?, Some(t.thickness_mm), truth.eta);
    let rs = slabs_of(&truth.mix(recipe)?, Some(t.thickness_mm), truth.eta);
    let (mut rho_err, mut mfp_err) = (0.0, 0.0);
    for b in 0..ts.len() {
        let seed = spec.seed.wrapping_mul(7919).wrapping_add(b as u64);
        let mt = match target_reflectance {
            Some(v) => v[b],
            None => mc_band(&ts[b], spec, seed, false)?.reflectance,
        };
        let mr = mc_band(&rs[b], spec, seed, false)?;
        rho_err += (mr.reflectance - mt).abs() / mt;
        mfp_err += (ts[b].sigma_t_per_mm / rs[b].sigma_t_per_mm - 1.0).abs();
    }
    let n = ts.len() as f64;
    Ok((100.0 * rho_err / n, 100.0 * mfp_err / n))
}

/// A target "measured" once by Monte Carlo, shared by every model and method compared on it.
#[derive(Debug, Clone)]
pub struct MeasuredTarget {
    pub target: ValidationTarget,
    pub measurement: Measurement,
    /// The spec (and seed) it was measured with, with the comparison's photons
    /// ([`measure_targets_split`]); the comparison runs reuse its seeds.
    pub spec: MeasureSpec,
    /// Its Monte Carlo reflectance per band (no device noise) at the comparison's photons and
    /// seeds, the comparison's reference.
    pub reflectance: Vec<f64>,
}

/// Measure every target (target i gets seed `spec.seed + 1000 i`); the comparison runs use the
/// same photons as the measurement.
pub fn measure_targets(
    truth: &PigmentSet,
    targets: &[ValidationTarget],
    spec: &MeasureSpec,
) -> Result<Vec<MeasuredTarget>> {
    measure_targets_split(truth, targets, spec, spec.reflectance_photons)
}

/// [`measure_targets`] with the comparison's Monte Carlo runs (the recipe's and the target's
/// reference, sharing seeds) at `compare_photons` instead of the measurement's
/// `spec.reflectance_photons`. The optimiser matches the *measured* reflectance, so that run's
/// noise enters the recipe in full and the recipe's own run (same seeds) repeats it rather than
/// cancelling it: it has to be small (millions of photons for a 0.05 % SE, see
/// `examples/error_budget.rs`). The comparison only needs the *difference* of two runs with common
/// random numbers, which is far less noisy, so it can run with fewer photons. Targets are
/// measured in parallel (deterministic: every run has its own seed).
pub fn measure_targets_split(
    truth: &PigmentSet,
    targets: &[ValidationTarget],
    spec: &MeasureSpec,
    compare_photons: u64,
) -> Result<Vec<MeasuredTarget>> {
    use rayon::prelude::*;
    targets
        .par_iter()
        .with_max_len(1)
        .enumerate()
        .map(|(i, t)| {
            let slabs = slabs_of(&truth.mix(&t.fractions)?, Some(t.thickness_mm), truth.eta);
            let ms = MeasureSpec {
                seed: spec.seed.wrapping_add(1000 * i as u64),
                ..*spec
            };
            let compare_spec = MeasureSpec {
                reflectance_photons: compare_photons,
                ..ms
            };
            let reflectance = if compare_photons == ms.reflectance_photons {
                // The measurement's own runs (same seeds): computed once.
                target_reflectances(truth, t, &ms)?
            } else {
                target_reflectances(truth, t, &compare_spec)?
            };
            Ok(MeasuredTarget {
                target: t.clone(),
                measurement: measure_by_mc(&t.name, &slabs, &ms)?,
                reflectance,
                spec: compare_spec,
            })
        })
        .collect()
}

/// Run the benchmark for `targets` with the global method and, when a database context is
/// given, the local method too, with the options `opts` (the global method uses `opts.recipe`).
pub fn run(
    model: &dyn ForwardModel,
    truth: &PigmentSet,
    set: &PigmentSet,
    local: Option<&LocalContext>,
    targets: &[ValidationTarget],
    spec: &MeasureSpec,
    opts: &LocalOptions,
) -> Result<Vec<ValidationRow>> {
    run_measured(
        model,
        truth,
        set,
        local,
        &measure_targets(truth, targets, spec)?,
        opts,
    )
}

/// The benchmark on targets measured beforehand.
pub fn run_measured(
    model: &dyn ForwardModel,
    truth: &PigmentSet,
    set: &PigmentSet,
    local: Option<&LocalContext>,
    measured: &[MeasuredTarget],
    opts: &LocalOptions,
) -> Result<Vec<ValidationRow>> {
    let mut rows = Vec::new();
    for mt in measured {
        let (t, m, ms) = (&mt.target, &mt.measurement, &mt.spec);
        let mut results: Vec<(&str, RecipeResult)> =
            vec![("global", optimise_recipe(model, set, m, &opts.recipe)?)];
        if let Some(ctx) = local {
            results.push(("local", local_recipe(model, set, ctx, m, opts)?));
        }
        for (method, r) in results {
            let (rho, mfp) = compare_with(truth, t, &r.fractions, ms, Some(&mt.reflectance))?;
            rows.push(ValidationRow {
                target: t.name.clone(),
                group: t.group.clone(),
                method: method.into(),
                profile_model: model.profile_model(),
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
    pub profile_model: ProfileModel,
    /// "standard", "dark-thin" or "all".
    pub group: String,
    pub method: String,
    pub targets: usize,
    pub mean_reflectance_error_percent: f64,
    pub mean_mfp_error_percent: f64,
    pub dark_or_thin_reflectance_error_percent: f64,
    pub dark_or_thin_mfp_error_percent: f64,
}

fn mean(v: &[&ValidationRow], f: impl Fn(&ValidationRow) -> f64) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().map(|x| f(x)).sum::<f64>() / v.len() as f64
    }
}

/// Means per profile model, target group and method (groups with no rows are left out; "all"
/// only when there are several groups).
pub fn summarise(rows: &[ValidationRow]) -> Vec<Summary> {
    let mut out = Vec::new();
    let mut models: Vec<ProfileModel> = rows.iter().map(|r| r.profile_model).collect();
    models.dedup();
    models.sort_by_key(|m| m.as_str());
    models.dedup();
    let mut groups: Vec<String> = Vec::new();
    for r in rows {
        if !groups.contains(&r.group) {
            groups.push(r.group.clone());
        }
    }
    if groups.len() > 1 {
        groups.push("all".into());
    }
    for model in models {
        for group in &groups {
            for method in ["global", "local"] {
                let r: Vec<&ValidationRow> = rows
                    .iter()
                    .filter(|r| {
                        r.profile_model == model
                            && r.method == method
                            && (group == "all" || &r.group == group)
                    })
                    .collect();
                if r.is_empty() {
                    continue;
                }
                let dt: Vec<&ValidationRow> =
                    r.iter().copied().filter(|x| x.dark || x.thin).collect();
                out.push(Summary {
                    profile_model: model,
                    group: group.clone(),
                    method: method.into(),
                    targets: r.len(),
                    mean_reflectance_error_percent: mean(&r, |x| x.reflectance_error_percent),
                    mean_mfp_error_percent: mean(&r, |x| x.mfp_error_percent),
                    dark_or_thin_reflectance_error_percent: mean(&dt, |x| {
                        x.reflectance_error_percent
                    }),
                    dark_or_thin_mfp_error_percent: mean(&dt, |x| x.mfp_error_percent),
                });
            }
        }
    }
    out
}

/// The summaries as text lines.
pub fn summary_text(rows: &[ValidationRow]) -> String {
    let mut s = String::new();
    for m in summarise(rows) {
        // A group without dark or thin targets has no means for them (NaN, JSON null).
        let dark_or_thin = if m.dark_or_thin_reflectance_error_percent.is_nan() {
            "no dark or thin targets".to_string()
        } else {
            format!(
                "dark or thin: {:.3} %, {:.2} %",
                m.dark_or_thin_reflectance_error_percent, m.dark_or_thin_mfp_error_percent
            )
        };
        s += &format!(
            "{} {} {}: {} targets, mean rho error {:.3} %, mean mfp error {:.2} % ({dark_or_thin})\n",
            m.profile_model,
            m.group,
            m.method,
            m.targets,
            m.mean_reflectance_error_percent,
            m.mean_mfp_error_percent,
        );
    }
    s
}

/// The table as text, one row per target, method and model.
pub fn table(rows: &[ValidationRow]) -> String {
    let mut s = format!(
        "{:<22} {:<5} {:<6} {:>5} {:>5} {:>10} {:>9} {:>10} {:>6}\n",
        "target", "model", "method", "thin", "dark", "rho err %", "mfp err %", "distance", "gamut"
    );
    for r in rows {
        s += &format!(
            "{:<22} {:<5} {:<6} {:>5} {:>5} {:>10.3} {:>9.2} {:>10.2e} {:>6}\n",
            r.target,
            r.profile_model.as_str(),
            r.method,
            r.thin,
            r.dark,
            r.reflectance_error_percent,
            r.mfp_error_percent,
            r.distance,
            r.in_gamut
        );
    }
    s + &summary_text(rows)
}

/// Two models side by side: one line per target and method, the QD and MC errors next to each
/// other (rows of other models are ignored).
pub fn side_by_side(rows: &[ValidationRow]) -> String {
    let find = |t: &str, method: &str, m: ProfileModel| {
        rows.iter()
            .find(|r| r.target == t && r.method == method && r.profile_model == m)
    };
    let mut s = format!(
        "{:<22} {:<6} {:>5} {:>5} | {:>9} {:>9} | {:>9} {:>9}\n{:<40} | {:^19} | {:^19}\n",
        "target",
        "method",
        "thin",
        "dark",
        "rho err %",
        "rho err %",
        "mfp err %",
        "mfp err %",
        "",
        "qd        mc",
        "qd        mc"
    );
    let mut seen: Vec<(&str, &str)> = Vec::new();
    for r in rows {
        let key = (r.target.as_str(), r.method.as_str());
        if seen.contains(&key) {
            continue;
        }
        seen.push(key);
        let (q, m) = (
            find(key.0, key.1, ProfileModel::Qd),
            find(key.0, key.1, ProfileModel::Mc),
        );
        let f = |x: Option<&ValidationRow>, g: &dyn Fn(&ValidationRow) -> f64, p: usize| {
            x.map_or("-".to_string(), |x| format!("{:.*}", p, g(x)))
        };
        s += &format!(
            "{:<22} {:<6} {:>5} {:>5} | {:>9} {:>9} | {:>9} {:>9}\n",
            key.0,
            key.1,
            r.thin,
            r.dark,
            f(q, &|x| x.reflectance_error_percent, 3),
            f(m, &|x| x.reflectance_error_percent, 3),
            f(q, &|x| x.mfp_error_percent, 2),
            f(m, &|x| x.mfp_error_percent, 2),
        );
    }
    s + &summary_text(rows)
}

/// One fitted coefficient against the ground truth (the benchmark's parameter recovery).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecoveryRow {
    pub pigment: String,
    pub band: tintlab_model::Band,
    pub sigma_s_true: f64,
    pub sigma_s_fit: f64,
    pub sigma_a_true: f64,
    pub sigma_a_fit: f64,
}

/// Every pigment's coefficients in every band, fitted vs true.
pub fn recovery(fitted: &PigmentSet, truth: &PigmentSet) -> Vec<RecoveryRow> {
    let mut out = Vec::new();
    for (name, t) in &truth.pigments {
        let Some(f) = fitted.pigments.get(name) else {
            continue;
        };
        for (b, band) in truth.bands.iter().enumerate() {
            out.push(RecoveryRow {
                pigment: name.clone(),
                band: *band,
                sigma_s_true: t.sigma_s[b],
                sigma_s_fit: f.sigma_s[b],
                sigma_a_true: t.sigma_a[b],
                sigma_a_fit: f.sigma_a[b],
            });
        }
    }
    out
}

/// Relative errors per pigment (rows) and band (columns); "-" where the true value is below
/// 1 /mm per unit fraction (the fit cannot see coefficients that small next to the others).
pub fn recovery_table(fitted: &PigmentSet, truth: &PigmentSet) -> String {
    let rows = recovery(fitted, truth);
    let bands: Vec<&str> = truth.bands.iter().map(|b| b.name()).collect();
    let mut s = format!(
        "{:<8} {:<8} {}\n",
        "pigment",
        "coef",
        bands
            .iter()
            .map(|b| format!("{b:>9}"))
            .collect::<Vec<_>>()
            .join("")
    );
    let rel = |f: f64, t: f64| {
        if t > 1.0 {
            format!("{:>+8.1}%", 100.0 * (f - t) / t)
        } else {
            format!("{:>9}", "-")
        }
    };
    for name in truth.pigments.keys() {
        let r: Vec<&RecoveryRow> = rows.iter().filter(|r| &r.pigment == name).collect();
        if r.is_empty() || name == PigmentSet::BASE {
            continue;
        }
        s += &format!(
            "{name:<8} {:<8} {}\n",
            "sigma_s",
            r.iter()
                .map(|x| rel(x.sigma_s_fit, x.sigma_s_true))
                .collect::<String>()
        );
        s += &format!(
            "{:<8} {:<8} {}\n",
            "",
            "sigma_a",
            r.iter()
                .map(|x| rel(x.sigma_a_fit, x.sigma_a_true))
                .collect::<String>()
        );
    }
    s
}
