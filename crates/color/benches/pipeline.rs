//! Bands -> Lab throughput: the editor evaluates P_Lab for every finite-difference and variation
//! step of a recipe (issue 10 asks all variations within 50 ms).

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use tintlab_color::{ColorPipeline, Illuminant, LedBands, Observer, ReflectanceBasis, SpectralReconstructor};

fn bench(c: &mut Criterion) {
    let p = ColorPipeline::with_defaults(Illuminant::D65, Observer::Cie1931TwoDegree).unwrap();
    // Typical pigmented-silicone band reflectances (in range: the fast path).
    let skin = [0.32, 0.38, 0.41, 0.55, 0.60];
    // Saturated: the [0, 1] bounds are active and the dual solver runs.
    let saturated = [0.02, 0.03, 0.05, 0.55, 0.85];
    assert!(!p.reconstruct(&skin).unwrap().bounded);
    assert!(p.reconstruct(&saturated).unwrap().bounded);
    c.bench_function("lab_from_bands (unbounded)", |b| b.iter(|| p.lab_from_bands(black_box(&skin)).unwrap()));
    c.bench_function("lab_from_bands (bounded)", |b| b.iter(|| p.lab_from_bands(black_box(&saturated)).unwrap()));
    c.bench_function("color_from_bands (Lab + sRGB)", |b| b.iter(|| p.color_from_bands(black_box(&skin)).unwrap()));
    // 1000 varied band vectors across the range, a mix of bounded and unbounded cases.
    let many: Vec<[f64; 5]> = (0..1000)
        .map(|i| {
            let t = i as f64 / 1000.0;
            [0.05 + 0.9 * t, 0.3 + 0.4 * (7.0 * t).sin().abs(), 0.5 * (1.0 - t) + 0.1, 0.2 + 0.7 * t * t, 0.9 - 0.8 * t]
        })
        .collect();
    c.bench_function("lab_from_bands x1000 (mixed)", |b| {
        b.iter(|| many.iter().map(|v| p.lab_from_bands(v).unwrap().l).sum::<f64>())
    });
    c.bench_function("ColorPipeline::with_defaults (setup)", |b| {
        b.iter(|| ColorPipeline::with_defaults(Illuminant::D50, Observer::Cie1931TwoDegree).unwrap())
    });
    let basis = ReflectanceBasis::rawtoaces190();
    let bands = LedBands::device_default().unwrap();
    c.bench_function("SpectralReconstructor::new", |b| {
        b.iter(|| SpectralReconstructor::new(basis.clone(), bands.clone()).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
