//! Speed of the fitting stages (targets on a 2-core machine): one single-sample fit,
//! the global pigment fit of the whole synthetic database (<= 30 s), a global recipe (<= 1 s) and
//! a local recipe (<= 10 s), for both profile models (`qd`, `mc`) through the device's 1 mm fibre,
//! one band prediction of each model (pencil beam and fibre), and loading each model. The database is the
//! model-consistent dilution design (the fitting work is the same as for a Monte Carlo one: same
//! samples, radii and model evaluations).
//!
//! `cargo bench -p tintlab-fit --bench fit -- --warm-up-time 1 --measurement-time 3`
//! (`TINTLAB_FIT_DATA=DIR` takes the tables from DIR/tables instead of the workspace's data/).

use std::collections::BTreeMap;

use criterion::{criterion_group, criterion_main, Criterion};
use tintlab_fit::dilution_db::{simulate_database, DilutionSpec};
use tintlab_fit::forward::{model_for, workspace_data_dir, ProfileModel, SlabBand};
use tintlab_fit::local::{local_recipe, LocalContext, LocalOptions};
use tintlab_fit::pigment_fit::{fit_pigments, PigmentFitOptions};
use tintlab_fit::recipe::{optimise_recipe, RecipeOptions};
use tintlab_fit::sample_fit::fit_measurement;
use tintlab_fit::synth::{measure_by_mc, slabs_of, MeasureSpec};
use tintlab_measure::ReflectanceConvention;
use tintlab_model::PigmentSet;

fn data_dir() -> std::path::PathBuf {
    std::env::var_os("TINTLAB_FIT_DATA")
        .map(Into::into)
        .unwrap_or_else(workspace_data_dir)
}

fn bench(c: &mut Criterion) {
    let truth =
        PigmentSet::read(&workspace_data_dir().join("pigments/papas2013-table1.json")).unwrap();
    let f: BTreeMap<String, f64> = [("white", 0.0005), ("black", 0.0001), ("blue", 0.00005)]
        .iter()
        .map(|(k, v)| (k.to_string(), *v))
        .collect();
    let spec = MeasureSpec {
        reflectance_photons: 20_000,
        profile_photons: 20_000,
        ..MeasureSpec::default()
    };
    let target = measure_by_mc(
        "dark-thin",
        &slabs_of(&truth.mix(&f).unwrap(), Some(2.0), 1.41),
        &spec,
    )
    .unwrap();
    let r_mm: Vec<f64> = (0..30).map(|i| 0.875 + 0.25 * i as f64).collect();
    let slab = SlabBand {
        albedo: 0.95,
        sigma_t_per_mm: 2.0,
        thickness_mm: Some(5.0),
        eta: 1.41,
    };

    let mut g = c.benchmark_group("predict_30_radii");
    for pm in [ProfileModel::Qd, ProfileModel::Mc] {
        for fibre in [None, Some(1.0)] {
            let model = model_for(pm, fibre, &data_dir()).unwrap();
            let label = format!("{pm}_{}", fibre.map_or("pencil", |_| "fibre"));
            g.bench_function(label, |b| {
                b.iter(|| {
                    model
                        .predict(&slab, ReflectanceConvention::Device45_0, &r_mm)
                        .unwrap()
                })
            });
        }
    }
    g.finish();

    // Loading the shipped tables for a model: for `mc` this includes preparing the profile
    // table (log-profiles of every cell, smoothed, point-converted).
    let mut g = c.benchmark_group("model_for");
    g.sample_size(10);
    for pm in [ProfileModel::Qd, ProfileModel::Mc] {
        g.bench_function(format!("{pm}_load_and_prepare"), |b| {
            b.iter(|| model_for(pm, Some(1.0), &data_dir()).unwrap())
        });
    }
    g.finish();

    for pm in [ProfileModel::Qd, ProfileModel::Mc] {
        let model = model_for(pm, Some(1.0), &data_dir()).unwrap();
        let db = simulate_database(
            model.as_ref(),
            &truth,
            &DilutionSpec {
                monte_carlo: false,
                ..DilutionSpec::default()
            },
        )
        .unwrap();
        let sample = &db.samples[3].measurement;
        let ctx = LocalContext::new(
            model.as_ref(),
            &db,
            tintlab_fit::distance::ReflectanceWeighting::default(),
        )
        .unwrap();
        let mut g = c.benchmark_group(format!("fit_{pm}"));
        g.sample_size(10);
        g.bench_function("single_sample_fit_5_bands", |b| {
            b.iter(|| {
                fit_measurement(
                    model.as_ref(),
                    sample,
                    tintlab_fit::distance::ReflectanceWeighting::default(),
                )
                .unwrap()
            })
        });
        g.bench_function("global_recipe", |b| {
            b.iter(|| {
                optimise_recipe(model.as_ref(), &truth, &target, &RecipeOptions::default()).unwrap()
            })
        });
        g.bench_function("local_recipe", |b| {
            b.iter(|| {
                local_recipe(
                    model.as_ref(),
                    &truth,
                    &ctx,
                    &target,
                    &LocalOptions::default(),
                )
                .unwrap()
            })
        });
        g.bench_function(
            format!("pigment_fit_database_{}_samples", db.samples.len()),
            |b| {
                b.iter(|| fit_pigments(model.as_ref(), &db, &PigmentFitOptions::default()).unwrap())
            },
        );
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
