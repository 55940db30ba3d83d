//! Profile evaluation speed: the Monte Carlo profile table against quantized
//! diffusion, per radius and per parameter change (prepare + 100 radii), bare and through the
//! 1 mm fibre disk, for the same materials as benches/qd.rs.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;
use tintlab_optics::fibre::FibreSource;
use tintlab_optics::reflectance_table::ReflectanceTables;
use tintlab_optics::{QdParams, QuantizedDiffusion};

/// (name, albedo, sigma_t /mm, thickness mm or inf)
fn materials() -> Vec<(&'static str, f64, f64, f64)> {
    vec![
        ("semi_inf_a0.9", 0.9, 1.0, f64::INFINITY),
        ("slab_a0.99_s2_d20", 0.99, 2.0, 20.0),
        ("thin_a0.999_tau0.5", 0.999, 1.0, 0.5),
        ("dark_a0.3_tau2", 0.3, 1.0, 2.0),
    ]
}

fn qd_params(a: f64, s: f64, d: f64) -> QdParams {
    if d.is_finite() {
        QdParams::slab(a, s, d)
    } else {
        QdParams::semi_infinite(a, s)
    }
}

fn bench(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/tables/reflectance_tables.json");
    let tables = ReflectanceTables::load(&path).expect("shipped tables");
    let profiles = tables.profiles().expect("shipped tables with profiles");
    let radii: Vec<f64> = (1..=100).map(|i| 0.1 * i as f64).collect();
    // The device's view: 40 radii outside the 1 mm fibre.
    let device_radii: Vec<f64> = (0..40).map(|i| 0.6 + 0.2 * i as f64).collect();
    let fibre = FibreSource::new(1.0, &device_radii).unwrap();
    eprintln!("fibre nodes for 40 radii: {}", fibre.node_count());

    let mut g = c.benchmark_group("profile_one_radius");
    g.throughput(Throughput::Elements(1));
    for (name, a, s, d) in materials() {
        let slice = profiles.slice(a, s * d).unwrap();
        g.bench_function(BenchmarkId::new("table", name), |b| {
            b.iter(|| black_box(slice.value_per_mm2(black_box(2.0), s)))
        });
        let qd = QuantizedDiffusion::new(qd_params(a, s, d)).unwrap();
        g.bench_function(BenchmarkId::new("qd", name), |b| {
            b.iter(|| black_box(qd.profile(black_box(2.0))))
        });
    }
    g.finish();

    let mut g = c.benchmark_group("profile_prepare_plus_100_radii");
    g.throughput(Throughput::Elements(radii.len() as u64));
    for (name, a, s, d) in materials() {
        g.bench_function(BenchmarkId::new("table", name), |b| {
            b.iter(|| {
                let slice = profiles.slice(black_box(a), black_box(s * d)).unwrap();
                black_box(slice.values_per_mm2(&radii, s))
            })
        });
        g.bench_function(BenchmarkId::new("qd", name), |b| {
            b.iter(|| {
                let qd = QuantizedDiffusion::new(black_box(qd_params(a, s, d))).unwrap();
                black_box(qd.profile_many(&radii))
            })
        });
    }
    g.finish();

    let mut g = c.benchmark_group("profile_prepare_plus_fibre_40_radii");
    g.throughput(Throughput::Elements(device_radii.len() as u64));
    for (name, a, s, d) in materials() {
        g.bench_function(BenchmarkId::new("table", name), |b| {
            b.iter(|| {
                let slice = profiles.slice(black_box(a), black_box(s * d)).unwrap();
                black_box(fibre.convolve(|r| slice.value_per_mm2(r, s)))
            })
        });
        g.bench_function(BenchmarkId::new("qd", name), |b| {
            b.iter(|| {
                let qd = QuantizedDiffusion::new(black_box(qd_params(a, s, d))).unwrap();
                black_box(fibre.convolve(|r| qd.profile(r)))
            })
        });
    }
    g.finish();

    c.bench_function("fibre_precompute_40_radii", |b| {
        b.iter(|| black_box(FibreSource::new(1.0, black_box(&device_radii)).unwrap()))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
