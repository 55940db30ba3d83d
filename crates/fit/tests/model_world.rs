//! Fitting machinery in a model-consistent world (measurements made by the forward model itself,
//! with small noise), where the right answers are known exactly: single-sample fits, Jacobians,
//! recipes (with pigments at zero), the gamut report, the global pigment fit, the local method,
//! and the bad-input errors.

use std::collections::BTreeMap;
use std::sync::OnceLock;

use levenberg_marquardt::{differentiate_numerically, LeastSquaresProblem};
use nalgebra::DVector;
use tintlab_fit::bounded_lm::{numeric_jacobian, Problem};
use tintlab_fit::database::Database;
use tintlab_fit::dilution_db::{simulate_database, DilutionSpec};
use tintlab_fit::distance::BandTarget;
use tintlab_fit::forward::{workspace_data_dir, ForwardModel, ProfileModel, SlabBand};
use tintlab_fit::local::{local_recipe, mixture_similarity, LocalContext, LocalOptions};
use tintlab_fit::mixture::{PigmentBandProblem, RecipeProblem};
use tintlab_fit::pigment_fit::{
    concentrations, fit_pigments, pigment_order, rows_for, PigmentFitOptions,
};
use tintlab_fit::recipe::{band_targets, optimise_recipe, recipe_bands, RecipeOptions};
use tintlab_fit::sample_fit::{fit_band, SampleBandProblem};
use tintlab_fit::synth::{measure_by_model, slabs_of, MeasureSpec};
use tintlab_measure::{Measurement, ReflectanceConvention};
use tintlab_model::{Band, PigmentSet};

fn model() -> &'static dyn ForwardModel {
    // The QD model through the fibre for the recipe and pigment machinery; the single-sample
    // cases run with both profile models (`both_models`).
    model_of(ProfileModel::Qd)
}

fn model_of(which: ProfileModel) -> &'static dyn ForwardModel {
    static QD: OnceLock<Box<dyn ForwardModel>> = OnceLock::new();
    static MC: OnceLock<Box<dyn ForwardModel>> = OnceLock::new();
    let cell = match which {
        ProfileModel::Qd => &QD,
        ProfileModel::Mc => &MC,
    };
    cell.get_or_init(|| {
        tintlab_fit::forward::model_for(which, Some(1.0), &workspace_data_dir()).unwrap()
    })
    .as_ref()
}

/// Both profile models (the Monte Carlo model once stalled on the semi-infinite case below,
/// a' 0.995, sigma_t 1 /mm, at 1.47 /mm: the table's node-to-node noise, now smoothed on load).
fn both_models() -> [(ProfileModel, &'static dyn ForwardModel); 2] {
    [
        (ProfileModel::Qd, model_of(ProfileModel::Qd)),
        (ProfileModel::Mc, model_of(ProfileModel::Mc)),
    ]
}

fn truth() -> PigmentSet {
    PigmentSet::read(&workspace_data_dir().join("pigments/papas2013-table1.json")).unwrap()
}

fn quiet() -> MeasureSpec {
    MeasureSpec {
        reflectance_noise_rel: 0.0,
        profile_noise_rel: 0.0,
        ..MeasureSpec::default()
    }
}

fn fr(f: &[(&str, f64)]) -> BTreeMap<String, f64> {
    f.iter().map(|(k, v)| (k.to_string(), *v)).collect()
}

fn database() -> &'static Database {
    static DB: OnceLock<Database> = OnceLock::new();
    DB.get_or_init(|| {
        let spec = DilutionSpec {
            monte_carlo: false,
            levels: 4,
            ..DilutionSpec::default()
        };
        simulate_database(model(), &truth(), &spec).unwrap()
    })
}

#[test]
fn single_sample_fit_recovers_the_parameters() {
    for (which, model) in both_models() {
        for (a, s, d) in [
            (0.999, 1.8, Some(25.0)),
            (0.9, 0.6, Some(20.0)),
            (0.97, 2.0, Some(3.0)),
            (0.995, 1.0, None),
        ] {
            let slab = SlabBand {
                albedo: a,
                sigma_t_per_mm: s,
                thickness_mm: d,
                eta: 1.41,
            };
            let m = measure_by_model("t", &[slab; 5], model, &quiet()).unwrap();
            let band = m.band(Band::Green);
            let f = fit_band(
                model,
                band,
                m.reflectance_convention,
                m.thickness_mm,
                m.eta,
                tintlab_fit::distance::ReflectanceWeighting::default(),
            )
            .unwrap();
            assert!(
                ((1.0 - f.albedo) / (1.0 - a) - 1.0).abs() < 1e-3
                    && (f.sigma_t_per_mm / s - 1.0).abs() < 1e-3,
                "{which} ({a}, {s}, {d:?}): fit {f:?}"
            );
            // Noise-free captures: the minimum is the truth, eq. 7 vanishes there (the Monte
            // Carlo model's minimum is as flat as QD's to ~1e-10).
            assert!(f.residual < 1e-10, "{which}: {f:?}");
        }
    }
}

#[test]
fn sample_problem_jacobian_matches_numerical_differentiation() {
    for (which, model) in both_models() {
        for (thickness, a0, s0) in [(Some(10.0), 0.97, 1.5), (None, 0.99, 0.8)] {
            let slab = SlabBand {
                albedo: 0.98,
                sigma_t_per_mm: 1.2,
                thickness_mm: thickness,
                eta: 1.41,
            };
            let m = measure_by_model("t", &[slab; 5], model, &MeasureSpec::default()).unwrap();
            let target = BandTarget::from_band(
                m.band(Band::Blue),
                ReflectanceConvention::Device45_0,
                tintlab_fit::distance::ReflectanceWeighting::default(),
            )
            .unwrap();
            let mut p = SampleBandProblem::new(model, &target, thickness, 1.41, a0, s0);
            let analytic = p.jacobian().unwrap();
            let numeric = differentiate_numerically(&mut p).unwrap();
            let err = (&analytic - &numeric).amax() / numeric.amax();
            assert!(
                err < 1e-4,
                "{which}, {thickness:?}: relative Jacobian error {err}"
            );
        }
    }
}

#[test]
fn mixture_jacobians_match_finite_differences() {
    let set = truth();
    let f = fr(&[("white", 0.002), ("yellow", 0.001), ("blue", 0.0001)]);
    let m = measure_by_model(
        "t",
        &slabs_of(&set.mix(&f).unwrap(), Some(5.0), 1.41),
        model(),
        &MeasureSpec::default(),
    )
    .unwrap();
    let rp = RecipeProblem {
        model: model(),
        bands: recipe_bands(
            &set,
            &band_targets(&m, tintlab_fit::distance::ReflectanceWeighting::default()).unwrap(),
        ),
        thickness_mm: Some(5.0),
        eta: 1.41,
    };
    let c = DVector::from_vec(vec![0.00002, 0.0002, 0.00001, 0.00003, 0.0018, 0.0008]);
    let (_, j) = rp.residuals_and_jacobian(&c).unwrap();
    let jn = numeric_jacobian(&rp, &c, 1e-4).unwrap();
    assert!(
        (&j - &jn).amax() / jn.amax() < 1e-3,
        "recipe Jacobian error {}",
        (&j - &jn).amax() / jn.amax()
    );

    let db = database();
    let order = pigment_order(db);
    let conc: Vec<Vec<f64>> = db
        .samples
        .iter()
        .map(|s| concentrations(&s.fractions, &order))
        .collect();
    let idx: Vec<usize> = (0..db.samples.len()).step_by(3).collect();
    let rows = rows_for(
        db,
        &conc,
        &idx,
        Band::Cyan,
        None,
        tintlab_fit::distance::ReflectanceWeighting::default(),
    )
    .unwrap();
    let coef: Vec<(f64, f64)> = order
        .iter()
        .map(|p| {
            (
                set.pigments[p].sigma_s[1] * 1.05 + 0.01,
                set.pigments[p].sigma_a[1] * 0.95 + 0.01,
            )
        })
        .collect();
    let pp = PigmentBandProblem {
        model: model(),
        rows,
        coefficients: coef,
        free: (0..order.len()).collect(),
    };
    let x = pp.x_from_coefficients();
    let (_, j) = pp.residuals_and_jacobian(&x).unwrap();
    let jn = numeric_jacobian(&pp, &x, 1e-4).unwrap();
    assert!(
        (&j - &jn).amax() / jn.amax() < 1e-3,
        "pigment Jacobian error {}",
        (&j - &jn).amax() / jn.amax()
    );
}

#[test]
fn recipe_recovers_known_fractions_with_zeros_exact() {
    let set = truth();
    for (f, d) in [
        (fr(&[("white", 0.002), ("yellow", 0.001)]), 20.0),
        (
            fr(&[("white", 0.001), ("red", 0.0002), ("blue", 0.00005)]),
            3.0,
        ),
    ] {
        let m = measure_by_model(
            "t",
            &slabs_of(&set.mix(&f).unwrap(), Some(d), 1.41),
            model(),
            &quiet(),
        )
        .unwrap();
        let r = optimise_recipe(model(), &set, &m, &RecipeOptions::default()).unwrap();
        assert!(
            r.in_gamut && r.distance < 1e-6,
            "{f:?}: distance {} short {:?}",
            r.distance,
            r.short_bands
        );
        for (p, c) in &r.fractions {
            let want = f.get(p).copied().unwrap_or(0.0);
            assert!(
                (c - want).abs() < 0.02 * want.max(2e-5),
                "{p}: {c} vs {want} (recipe {:?})",
                r.fractions
            );
        }
        // At least one absent pigment sits exactly at its bound (not 1e-9 above it).
        assert!(
            r.fractions
                .iter()
                .any(|(p, c)| !f.contains_key(p) && *c == 0.0),
            "{:?}",
            r.fractions
        );
        assert_eq!(r.predicted.len(), 5);
    }
}

#[test]
fn out_of_gamut_target_gives_the_best_recipe_and_the_short_bands() {
    // A saturated green no mixture of these pigments reaches: bright in green, dark elsewhere.
    let albedo = [0.6, 0.8, 0.999, 0.7, 0.5];
    let slabs: Vec<SlabBand> = albedo
        .iter()
        .map(|&a| SlabBand {
            albedo: a,
            sigma_t_per_mm: 2.0,
            thickness_mm: Some(10.0),
            eta: 1.41,
        })
        .collect();
    let m = measure_by_model("green", &slabs, model(), &quiet()).unwrap();
    let r = optimise_recipe(model(), &truth(), &m, &RecipeOptions::default()).unwrap();
    assert!(!r.in_gamut && !r.short_bands.is_empty(), "{r:?}");
    assert!(r
        .bands
        .values()
        .filter(|b| b.short)
        .all(|b| b.shortfall.is_some()));
    assert!(
        r.fractions.values().all(|c| *c >= 0.0)
            && r.fractions.values().sum::<f64>() <= 0.05 * (1.0 + 1e-12)
    );
}

#[test]
fn cure_limit_and_thickness_override_are_respected() {
    let set = truth();
    let f = fr(&[("white", 0.004), ("yellow", 0.003)]);
    let m = measure_by_model(
        "t",
        &slabs_of(&set.mix(&f).unwrap(), Some(20.0), 1.41),
        model(),
        &quiet(),
    )
    .unwrap();
    let r = optimise_recipe(
        model(),
        &set,
        &m,
        &RecipeOptions {
            max_total_fraction: Some(0.004),
            ..RecipeOptions::default()
        },
    )
    .unwrap();
    let total: f64 = r.fractions.values().sum();
    assert!(
        total <= 0.004 * (1.0 + 1e-12) && r.total_cap_active,
        "total {total}"
    );
    let thin = optimise_recipe(
        model(),
        &set,
        &m,
        &RecipeOptions {
            thickness_mm: Some(2.0),
            ..RecipeOptions::default()
        },
    )
    .unwrap();
    assert_eq!(thin.thickness_mm, Some(2.0));
    // A 2 mm replica of a 20 mm part is a different recipe (the model is evaluated at 2 mm).
    let full = optimise_recipe(model(), &set, &m, &RecipeOptions::default()).unwrap();
    let diff: f64 = full
        .fractions
        .iter()
        .map(|(p, c)| (c - thin.fractions[p]).abs())
        .sum();
    assert!(
        diff > 1e-4,
        "thin {:?} vs full {:?}",
        thin.fractions,
        full.fractions
    );
}

#[test]
fn global_pigment_fit_recovers_table1_in_a_model_world() {
    let db = database();
    let fit = fit_pigments(model(), db, &PigmentFitOptions::default()).unwrap();
    let t = truth();
    for (name, c) in &fit.set.pigments {
        let tr = &t.pigments[name];
        for b in 0..5 {
            // sigma_a of strongly absorbing pigments, sigma_s of scattering ones: within 3 %.
            if tr.sigma_a[b] > 5.0 {
                assert!(
                    (c.sigma_a[b] / tr.sigma_a[b] - 1.0).abs() < 0.03,
                    "{name} sigma_a[{b}] {} vs {}",
                    c.sigma_a[b],
                    tr.sigma_a[b]
                );
            }
            if tr.sigma_s[b] > 50.0 {
                assert!(
                    (c.sigma_s[b] / tr.sigma_s[b] - 1.0).abs() < 0.03,
                    "{name} sigma_s[{b}] {} vs {}",
                    c.sigma_s[b],
                    tr.sigma_s[b]
                );
            }
        }
    }
    assert_eq!(fit.samples.len(), db.samples.len());
    assert!(fit.samples.iter().all(|s| s.bands.len() == 5));
}

/// The local method's case: the true set, the database's context, and a thin dark grey-blue
/// target (2 mm) with its fractions, measured by the model.
fn local_case() -> (
    PigmentSet,
    LocalContext<'static>,
    BTreeMap<String, f64>,
    Measurement,
) {
    let set = truth();
    let ctx = LocalContext::new(
        model(),
        database(),
        tintlab_fit::distance::ReflectanceWeighting::default(),
    )
    .unwrap();
    let f = fr(&[("white", 0.0005), ("black", 0.0001), ("blue", 0.00005)]);
    let m = measure_by_model(
        "t",
        &slabs_of(&set.mix(&f).unwrap(), Some(2.0), 1.41),
        model(),
        &quiet(),
    )
    .unwrap();
    (set, ctx, f, m)
}

#[test]
fn local_method_runs_at_most_five_rounds_and_reports_each() {
    let (set, ctx, f, m) = local_case();
    let r = local_recipe(model(), &set, &ctx, &m, &LocalOptions::default()).unwrap();
    assert!(r.iterations >= 1 && r.iterations <= 5);
    assert_eq!(r.iteration_distances.len(), r.iterations + 1);
    assert!(r.distance < 1e-4, "{}", r.distance);
    // eq. 17: identical directions give 1, disjoint pigments 0.
    let names = ["black", "blue", "white"];
    assert!((mixture_similarity(&f, &f, &names) - 1.0).abs() < 1e-12);
    assert_eq!(
        mixture_similarity(&fr(&[("black", 1.0)]), &fr(&[("white", 1.0)]), &names),
        0.0
    );
}

#[test]
fn local_method_can_keep_base_and_white_at_the_global_set() {
    let (set, ctx, _, m) = local_case();
    let with = |fixed: &[&str]| LocalOptions {
        fixed: fixed.iter().map(|p| p.to_string()).collect(),
        ..LocalOptions::default()
    };
    let r = local_recipe(model(), &set, &ctx, &m, &with(&["base", "white"])).unwrap();
    assert!(r.distance < 1e-4, "{}", r.distance);
    assert!(r.model.contains("base, white fixed"), "{}", r.model);
    // A name the set does not have, and nothing left free: clear errors, not a silent default.
    let e = local_recipe(model(), &set, &ctx, &m, &with(&["whyte"]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("cannot keep 'whyte' fixed"), "{e}");
    let mut all: Vec<&str> = set.pigment_names();
    all.push("base");
    let e = local_recipe(model(), &set, &ctx, &m, &with(&all))
        .unwrap_err()
        .to_string();
    assert!(e.contains("nothing to refine"), "{e}");
}

#[test]
fn local_weights_default_by_profile_model_and_both_recover_the_target() {
    use tintlab_fit::local::LocalWeights;
    // z of eq. 10 sees diffusion's model error with qd, only noise with mc (LocalWeights docs).
    assert_eq!(
        LocalWeights::for_model(ProfileModel::Qd),
        LocalWeights::Paper
    );
    assert_eq!(
        LocalWeights::for_model(ProfileModel::Mc),
        LocalWeights::Similarity
    );
    let (set, ctx, _, m) = local_case();
    let run = |w: LocalWeights| {
        local_recipe(
            model(),
            &set,
            &ctx,
            &m,
            &LocalOptions {
                weights: Some(w),
                ..LocalOptions::default()
            },
        )
        .unwrap()
    };
    let (paper, similarity) = (run(LocalWeights::Paper), run(LocalWeights::Similarity));
    for (r, name) in [
        (&paper, "paper weights"),
        (&similarity, "similarity weights"),
    ] {
        assert!(r.distance < 1e-4, "{name}: {}", r.distance);
        assert!(r.model.contains(name), "{}", r.model);
    }
    // The qd model's own default is the paper's.
    let default = local_recipe(model(), &set, &ctx, &m, &LocalOptions::default()).unwrap();
    assert!(default.model.contains("paper weights"), "{}", default.model);
    let e = "z".parse::<LocalWeights>().unwrap_err().to_string();
    assert!(
        e.contains("unknown local weights 'z'") && e.contains("similarity"),
        "{e}"
    );
}

#[test]
fn bad_inputs_give_clear_errors() {
    let set = truth();
    let f = fr(&[("white", 0.002)]);
    let m = measure_by_model(
        "t",
        &slabs_of(&set.mix(&f).unwrap(), Some(20.0), 1.41),
        model(),
        &quiet(),
    )
    .unwrap();
    // Thickness <= 0.
    let e = optimise_recipe(
        model(),
        &set,
        &m,
        &RecipeOptions {
            thickness_mm: Some(0.0),
            ..RecipeOptions::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("must be > 0"), "{e}");
    // A pigment set with another band list.
    let mut three = set.clone();
    three.bands.truncate(3);
    for c in three.pigments.values_mut() {
        c.sigma_s.truncate(3);
        c.sigma_a.truncate(3);
    }
    let e = optimise_recipe(model(), &three, &m, &RecipeOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("bands [blue, cyan, green]"), "{e}");
    // A target missing a band (the file is refused on reading, naming the band).
    let mut v: serde_json::Value = serde_json::from_str(&m.to_json_string()).unwrap();
    v["bands"].as_object_mut().unwrap().remove("red");
    let e = tintlab_measure::Measurement::from_json_str(&v.to_string())
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing band(s) red"), "{e}");
    let mut m2 = m.clone();
    m2.bands.remove(&Band::Red);
    let e = optimise_recipe(model(), &set, &m2, &RecipeOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("lacks band(s) red"), "{e}");
    // A database with fewer samples than parameters.
    let db = database();
    let blue = db.samples.iter().find(|s| s.set == "blue").unwrap().clone();
    let small = Database::new("small", vec![db.samples[0].clone(), blue]);
    let e = fit_pigments(model(), &small, &PigmentFitOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("2 samples for 3 unknown"), "{e}");
    // A white set with a single concentration cannot separate base and white.
    let one_white = Database::new(
        "w",
        db.samples
            .iter()
            .filter(|s| s.set != "white" || s.name == db.samples[0].name)
            .cloned()
            .collect(),
    );
    let e = fit_pigments(model(), &one_white, &PigmentFitOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("1 distinct concentration"), "{e}");
    // Max total outside (0, 1].
    let e = optimise_recipe(
        model(),
        &set,
        &m,
        &RecipeOptions {
            max_total_fraction: Some(0.0),
            ..RecipeOptions::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("cure limit"), "{e}");
}
