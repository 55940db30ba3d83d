//! Quantized-diffusion speed: model set-up plus 100 radii (what a profile fit does per
//! parameter change), one radius on a prepared model, and set-up alone, for materials that span
//! the cost range (the slab's image/mode sums are the expensive part of set-up).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;
use tintlab_optics::fresnel::{BoundaryConstants, MomentMethod};
use tintlab_optics::{QdParams, QuantizedDiffusion};

fn materials() -> Vec<(&'static str, QdParams)> {
    vec![
        ("semi_inf_a0.9", QdParams::semi_infinite(0.9, 1.0)),
        ("slab_a0.99_s2_d20", QdParams::slab(0.99, 2.0, 20.0)),
        ("thin_a0.999_tau0.5", QdParams::slab(0.999, 1.0, 0.5)),
        ("dark_a0.3_tau2", QdParams::slab(0.3, 1.0, 2.0)),
    ]
}

fn bench(c: &mut Criterion) {
    let radii: Vec<f64> = (1..=100).map(|i| 0.1 * i as f64).collect();

    let mut g = c.benchmark_group("qd_setup_plus_100_radii");
    g.throughput(Throughput::Elements(radii.len() as u64));
    for (name, p) in materials() {
        g.bench_with_input(BenchmarkId::from_parameter(name), &p, |b, p| {
            b.iter(|| {
                let m = QuantizedDiffusion::new(black_box(*p)).unwrap();
                black_box(m.profile_many(&radii))
            })
        });
    }
    g.finish();

    let mut g = c.benchmark_group("qd_setup");
    for (name, p) in materials() {
        g.bench_with_input(BenchmarkId::from_parameter(name), &p, |b, p| {
            b.iter(|| black_box(QuantizedDiffusion::new(black_box(*p)).unwrap()))
        });
    }
    g.finish();

    c.bench_function("boundary_constants_exact_eta_1.41", |b| {
        b.iter(|| black_box(BoundaryConstants::new(black_box(1.41), MomentMethod::Exact)))
    });

    let mut g = c.benchmark_group("qd_profile_one_radius");
    g.throughput(Throughput::Elements(1));
    for (name, p) in materials() {
        let m = QuantizedDiffusion::new(p).unwrap();
        g.bench_function(BenchmarkId::from_parameter(name), |b| {
            b.iter(|| black_box(m.profile(black_box(2.0))))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
