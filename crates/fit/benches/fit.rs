//! Speed of the fitting stages (issue 4 targets on this 2-core machine): one single-sample fit,
//! the global pigment fit of the whole synthetic database (<= 30 s), a global recipe (<= 1 s) and
//! a local recipe (<= 10 s). The database is the model-consistent dilution design (the fitting
//! work is the same as for a Monte Carlo one: same samples, radii and model evaluations).

use std::collections::BTreeMap;

use criterion::{criterion_group, criterion_main, Criterion};
use tintlab_fit::dilution_db::{simulate_database, DilutionSpec};
use tintlab_fit::forward::{default_model, workspace_data_dir};
use tintlab_fit::local::{local_recipe, LocalContext, LocalOptions};
use tintlab_fit::pigment_fit::{fit_pigments, PigmentFitOptions};
use tintlab_fit::recipe::{optimise_recipe, RecipeOptions};
use tintlab_fit::sample_fit::fit_measurement;
use tintlab_fit::synth::{measure_by_mc, slabs_of, MeasureSpec};
use tintlab_model::PigmentSet;

fn bench(c: &mut Criterion) {
    let model = default_model(&workspace_data_dir()).unwrap();
    let truth =
        PigmentSet::read(&workspace_data_dir().join("pigments/papas2013-table1.json")).unwrap();
    let db = simulate_database(
        model.as_ref(),
        &truth,
        &DilutionSpec {
            monte_carlo: false,
            ..DilutionSpec::default()
        },
    )
    .unwrap();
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
    let sample = &db.samples[3].measurement;
    let ctx = LocalContext::new(model.as_ref(), &db).unwrap();

    let mut g = c.benchmark_group("fit");
    g.sample_size(10);
    g.bench_function("single_sample_fit_5_bands", |b| {
        b.iter(|| fit_measurement(model.as_ref(), sample).unwrap())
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
        |b| b.iter(|| fit_pigments(model.as_ref(), &db, &PigmentFitOptions::default()).unwrap()),
    );
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
