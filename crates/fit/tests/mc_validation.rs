//! The validation benchmark against Monte Carlo (paper section 10.1). The normal test runs a
//! small version (two targets, the ground-truth pigment set, few photons); the full benchmark
//! (16 targets, a pigment set fitted from a simulated Monte Carlo database, global and local) is
//! `cargo test -p tintlab-fit --release --test mc_validation -- --ignored` or
//! `tintlab bench validate`, and asserts the issue's targets.

use tintlab_fit::dilution_db::{simulate_database, DilutionSpec};
use tintlab_fit::forward::{default_model, workspace_data_dir};
use tintlab_fit::local::LocalContext;
use tintlab_fit::pigment_fit::{fit_pigments, PigmentFitOptions};
use tintlab_fit::synth::MeasureSpec;
use tintlab_fit::validation::{run, standard_targets, summarise, table};
use tintlab_model::PigmentSet;

fn truth() -> PigmentSet {
    PigmentSet::read(&workspace_data_dir().join("pigments/papas2013-table1.json")).unwrap()
}

#[test]
fn small_validation_with_the_true_pigments() {
    let model = default_model(&workspace_data_dir()).unwrap();
    let t = truth();
    let targets: Vec<_> = standard_targets()
        .into_iter()
        .filter(|t| t.name == "thick-pink" || t.name == "thin-dark-grey")
        .collect();
    let spec = MeasureSpec {
        reflectance_photons: 30_000,
        profile_photons: 30_000,
        ..MeasureSpec::default()
    };
    let rows = run(model.as_ref(), &t, &t, None, &targets, &spec).unwrap();
    println!("{}", table(&rows));
    for r in &rows {
        // Loose bounds for 30k photons (MC noise about 0.5 %); the full benchmark is stricter.
        assert!(
            r.reflectance_error_percent < 2.0,
            "{}: rho error {} %",
            r.target,
            r.reflectance_error_percent
        );
        assert!(
            r.mfp_error_percent < 6.0,
            "{}: mfp error {} %",
            r.target,
            r.mfp_error_percent
        );
    }
}

#[test]
#[ignore = "full benchmark: minutes of Monte Carlo; run with --ignored (see module docs)"]
fn full_validation_meets_the_issue_targets() {
    let model = default_model(&workspace_data_dir()).unwrap();
    let t = truth();
    let db = simulate_database(model.as_ref(), &t, &DilutionSpec::default()).unwrap();
    let fit = fit_pigments(model.as_ref(), &db, &PigmentFitOptions::default()).unwrap();
    let ctx = LocalContext::with_fits(&db, fit.sample_fits.clone());
    let spec = MeasureSpec {
        reflectance_photons: 200_000,
        profile_photons: 200_000,
        ..MeasureSpec::default()
    };
    let rows = run(
        model.as_ref(),
        &t,
        &fit.set,
        Some(&ctx),
        &standard_targets(),
        &spec,
    )
    .unwrap();
    println!("{}", table(&rows));
    let s = summarise(&rows);
    let global = s.iter().find(|x| x.method == "global").unwrap();
    let local = s.iter().find(|x| x.method == "local").unwrap();
    assert!(
        global.mean_reflectance_error_percent <= 0.10,
        "global mean rho error {} %",
        global.mean_reflectance_error_percent
    );
    assert!(
        global.mean_mfp_error_percent <= 4.0,
        "global mean mfp error {} %",
        global.mean_mfp_error_percent
    );
    assert!(
        local.dark_or_thin_reflectance_error_percent
            < global.dark_or_thin_reflectance_error_percent
    );
}
