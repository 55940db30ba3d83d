//! Bands -> Lab throughput: the editor evaluates P_Lab for every finite-difference and variation
//! step of a recipe (the editor's target: all variations within 50 ms).

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use tintlab_color::{
    ColorPipeline, Illuminant, LedBands, Observer, ReflectanceBasis, SpectralReconstructor,
};

fn bench(c: &mut Criterion) {
    let p = ColorPipeline::with_defaults(Illuminant::D65, Observer::Cie1931TwoDegree).unwrap();
    // Typical pigmented-silicone band reflectances (in range: the fast path).
    let skin = [0.32, 0.38, 0.41, 0.55, 0.60];
    // Saturated: the [0, 1] bounds are active and the active-set solver runs.
    let saturated = [
        [0.03, 0.03, 0.04, 0.45, 0.75],
        [0.02, 0.02, 0.03, 0.3, 0.8],
        [0.01, 0.01, 0.02, 0.2, 0.6],
        [0.0; 5],
    ]
    .into_iter()
    .find(|b| p.reconstruct(b).unwrap().bounded)
    .unwrap();
    eprintln!("bounded case: {saturated:?}");
    assert!(!p.reconstruct(&skin).unwrap().bounded);
    c.bench_function("lab_from_bands (unbounded)", |b| {
        b.iter(|| p.lab_from_bands(black_box(&skin)).unwrap())
    });
    c.bench_function("lab_from_bands (bounded)", |b| {
        b.iter(|| p.lab_from_bands(black_box(&saturated)).unwrap())
    });
    c.bench_function("color_from_bands (Lab + sRGB)", |b| {
        b.iter(|| p.color_from_bands(black_box(&skin)).unwrap())
    });
    // 1000 varied band vectors across the range, a mix of bounded and unbounded cases.
    let many: Vec<[f64; 5]> = (0..1000)
        .map(|i| {
            let t = i as f64 / 1000.0;
            [
                0.05 + 0.9 * t,
                0.3 + 0.4 * (7.0 * t).sin().abs(),
                0.5 * (1.0 - t) + 0.1,
                0.2 + 0.7 * t * t,
                0.9 - 0.8 * t,
            ]
        })
        .collect();
    // Which of these need the bounds, and the slowest single evaluation (informational).
    let n_bounded = many
        .iter()
        .filter(|v| p.reconstruct(v).unwrap().bounded)
        .count();
    let slowest = many
        .iter()
        .map(|v| {
            let t = std::time::Instant::now();
            for _ in 0..10 {
                black_box(p.lab_from_bands(black_box(v)).unwrap());
            }
            t.elapsed().as_secs_f64() / 10.0
        })
        .fold(0.0, f64::max);
    eprintln!(
        "mixed set: {n_bounded} of 1000 need the bounds; slowest single bands -> Lab {:.1} µs",
        slowest * 1e6
    );
    c.bench_function("lab_from_bands x1000 (mixed)", |b| {
        b.iter(|| {
            many.iter()
                .map(|v| p.lab_from_bands(v).unwrap().l)
                .sum::<f64>()
        })
    });
    c.bench_function("ColorPipeline::with_defaults (setup)", |b| {
        b.iter(|| {
            ColorPipeline::with_defaults(Illuminant::D50, Observer::Cie1931TwoDegree).unwrap()
        })
    });
    let basis = ReflectanceBasis::rawtoaces190();
    let bands = LedBands::device_default().unwrap();
    c.bench_function("SpectralReconstructor::new", |b| {
        b.iter(|| SpectralReconstructor::new(basis.clone(), bands.clone()).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
