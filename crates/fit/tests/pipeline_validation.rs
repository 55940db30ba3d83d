//! The validation benchmark's headline claims, small enough for the default test run: the whole
//! pipeline from a simulated dilution database to recipes checked by Monte Carlo.
//!
//! 1. The database is the demo lab's shipped one (`data/demo/dilution-database.json.gz`: the
//!    section 6.1 design of the ground-truth set, Monte Carlo through the 1 mm fibre with device
//!    noise; its generator is `tests/demo_dilution.rs`'s `regenerate`).
//! 2. The pigment set is fitted from it (section 6.3) with the default forward model.
//! 3. Global (section 6.4) and local (section 7) recipes are optimised for a handful of targets
//!    of the benchmark, standard ones and dark/thin ones, "measured" by Monte Carlo with the
//!    *true* pigments; each recipe's own Monte Carlo is compared with the target's.
//!
//! Everything is seeded, so the figures are the same on every run; the thresholds are twice the
//! figures measured when this test was written (listed beside each), so a 2x regression of the
//! pigment fit, the recipe optimiser or the local method fails here. The full benchmark (23
//! targets, millions of photons, both profile models) stays `tests/mc_validation.rs`'s ignored
//! `full_validation_meets_the_issue_targets`.

use std::io::Read;

use tintlab_fit::database::Database;
use tintlab_fit::forward::{model_for, workspace_data_dir, ProfileModel, DEFAULT_PROFILE_MODEL};
use tintlab_fit::local::LocalContext;
use tintlab_fit::pigment_fit::{fit_pigments, PigmentFitOptions};
use tintlab_fit::synth::MeasureSpec;
use tintlab_fit::validation::{
    dark_thin_targets, measure_targets_split, recovery, run_measured, standard_targets, table,
    ValidationRow,
};
use tintlab_model::PigmentSet;

/// The targets: bright thick and thin, dark thick and thin (from the standard target set of 16),
/// and two of the dark and optically thin ones where diffusion is worst (from the 7 dark and thin
/// targets).
const TARGETS: [&str; 6] = [
    "thick-pink",
    "thin-peach",
    "thick-dark-navy",
    "thin-dark-purple",
    "dt-wine",
    "dt-smoke",
];

fn demo_database() -> Database {
    let path = workspace_data_dir().join("demo/dilution-database.json.gz");
    let mut text = String::new();
    flate2::read::GzDecoder::new(std::fs::File::open(&path).unwrap())
        .read_to_string(&mut text)
        .unwrap();
    Database::from_json_str(&text).unwrap()
}

fn truth() -> PigmentSet {
    PigmentSet::read(&workspace_data_dir().join("pigments/papas2013-table1.json")).unwrap()
}

fn mean(rows: &[&ValidationRow], f: impl Fn(&ValidationRow) -> f64) -> f64 {
    assert!(!rows.is_empty());
    rows.iter().map(|r| f(r)).sum::<f64>() / rows.len() as f64
}

#[test]
fn fitted_pigments_give_recipes_within_twice_todays_errors() {
    let start = std::time::Instant::now();
    let t = truth();
    let db = demo_database();
    assert_eq!(
        db.truth.as_ref().map(|x| &x.pigments),
        Some(&t.pigments),
        "the demo database was simulated from the shipped ground truth"
    );
    let model = model_for(DEFAULT_PROFILE_MODEL, Some(1.0), &workspace_data_dir()).unwrap();
    assert_eq!(model.profile_model(), ProfileModel::Mc);

    // Pigment fit: every coefficient the fit can see (above 1 /mm per unit fraction, as the
    // benchmark's recovery table) against the truth.
    let fit = fit_pigments(model.as_ref(), &db, &PigmentFitOptions::default()).unwrap();
    let rec = recovery(&fit.set, &t);
    let mut rel = Vec::new();
    for r in &rec {
        if r.pigment == PigmentSet::BASE {
            continue;
        }
        for (f, tr) in [
            (r.sigma_s_fit, r.sigma_s_true),
            (r.sigma_a_fit, r.sigma_a_true),
        ] {
            if tr > 1.0 {
                rel.push((f / tr - 1.0).abs());
            }
        }
    }
    let rel_mean = 100.0 * rel.iter().sum::<f64>() / rel.len() as f64;
    let rel_max = 100.0 * rel.iter().cloned().fold(0.0, f64::max);
    println!(
        "pigment fit {:.1} s: {} coefficients, mean |error| {rel_mean:.2} %, max {rel_max:.2} %",
        fit.seconds,
        rel.len()
    );
    let mut failures = Vec::new();
    let mut check = |what: &str, value: f64, today: f64| {
        let ok = value <= 2.0 * today;
        println!(
            "{} {what}: {value:.3} (today {today}, limit {})",
            if ok { "PASS" } else { "FAIL" },
            2.0 * today
        );
        if !ok {
            failures.push(format!("{what}: {value:.3} > 2 x {today}"));
        }
    };
    check("pigment fit, mean |relative error| %", rel_mean, 2.01);
    check("pigment fit, largest |relative error| %", rel_max, 10.94);

    let targets: Vec<_> = standard_targets()
        .into_iter()
        .chain(dark_thin_targets())
        .filter(|x| TARGETS.contains(&x.name.as_str()))
        .collect();
    assert_eq!(targets.len(), TARGETS.len());
    // The targets' reflectance with 200 000 photons per band and the default device noise
    // (0.1 % on rho, 1 % per profile value); the comparison runs share seeds, so 30 000 do.
    let spec = MeasureSpec {
        reflectance_photons: 200_000,
        profile_photons: 50_000,
        ..MeasureSpec::default()
    };
    let measured = measure_targets_split(&t, &targets, &spec, 30_000).unwrap();
    let ctx = LocalContext::with_fits(&db, fit.sample_fits.clone());
    let rows = run_measured(
        model.as_ref(),
        &t,
        &fit.set,
        Some(&ctx),
        &measured,
        &tintlab_fit::local::LocalOptions::default(),
    )
    .unwrap();
    println!("{}", table(&rows));
    assert_eq!(rows.len(), 2 * TARGETS.len());
    for r in &rows {
        assert!(r.in_gamut, "{} {}: recipe out of gamut", r.target, r.method);
        assert!(
            r.reflectance_error_percent.is_finite() && r.mfp_error_percent.is_finite(),
            "{r:?}"
        );
    }
    let pick = |method: &str, group: &str| -> Vec<&ValidationRow> {
        rows.iter()
            .filter(|r| r.method == method && r.group == group)
            .collect()
    };
    // Today's means per method and group (mean over bands, then over targets), percent.
    for (method, group, rho, mfp) in [
        ("global", "standard", 0.289, 0.30),
        ("global", "dark-thin", 0.375, 0.83),
        ("local", "standard", 0.309, 0.34),
        ("local", "dark-thin", 0.360, 0.91),
    ] {
        let r = pick(method, group);
        assert!(!r.is_empty(), "{method} {group}");
        check(
            &format!("{method} {group}, mean rho error %"),
            mean(&r, |x| x.reflectance_error_percent),
            rho,
        );
        check(
            &format!("{method} {group}, mean mfp error %"),
            mean(&r, |x| x.mfp_error_percent),
            mfp,
        );
    }
    let worst = rows
        .iter()
        .map(|r| r.reflectance_error_percent)
        .fold(0.0, f64::max);
    check("worst target, rho error %", worst, 0.746);
    println!("total {:.1} s", start.elapsed().as_secs_f64());
    assert!(failures.is_empty(), "{failures:#?}");
}
