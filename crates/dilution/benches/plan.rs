//! Planning speed: a batch of 100 recipes with 6 pigments each (target: under 100 ms).

use criterion::{criterion_group, criterion_main, Criterion};
use tintlab_dilution::{plan, PlanRequest, PAPER_PIGMENTS};
use tintlab_model::Recipe;

/// Fractions log-uniform over 1e-6 .. 3e-3 (the span of the paper's Table 2), from a fixed
/// linear congruential sequence so every run plans the same batch.
fn batch(n: usize) -> Vec<Recipe> {
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut next = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|i| Recipe {
            name: format!("recipe {i}"),
            thickness_mm: Some(10.0),
            fractions: PAPER_PIGMENTS
                .iter()
                .map(|p| (p.to_string(), 10f64.powf(-6.0 + 3.477 * next())))
                .collect(),
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let recipes = batch(100);
    let req = PlanRequest::new(&recipes, 300.0, 1);
    let p = plan(&req).unwrap();
    eprintln!(
        "100 recipes x 6 pigments: {} steps, {} weighings, {:.1} g waste",
        p.steps.len(),
        p.weighings,
        p.waste_grams
    );
    c.bench_function("plan_100_recipes_6_pigments", |b| {
        b.iter(|| plan(std::hint::black_box(&req)).unwrap())
    });
    let nine = PlanRequest::new(&recipes[..9], 300.0, 1);
    c.bench_function("plan_9_recipes_6_pigments", |b| {
        b.iter(|| plan(std::hint::black_box(&nine)).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
