//! From one balance reading to the state machine's updated view (issue 8 target: < 5 ms).

use criterion::{criterion_group, criterion_main, Criterion};
use tintlab_bench::{Event, Key, Machine};
use tintlab_dilution::Plan;

fn bench(c: &mut Criterion) {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/table2-300g-plan.json"
    ))
    .expect("plan fixture");
    let plan: Plan = serde_json::from_str(&text).expect("plan");
    // Deep into the plan: a final mix with upstream dilutions made.
    let steps: Vec<(String, f64)> = plan
        .steps
        .iter()
        .take(46)
        .flat_map(|s| s.inputs.iter().map(move |x| (s.id.clone(), x.grams)))
        .collect();
    let mut m = Machine::resume(plan, &steps).expect("resume");
    m.handle(Event::Key(Key::Tare));
    let mut g = 0.0;
    c.bench_function("reading_to_view", |b| {
        b.iter(|| {
            g += 0.01;
            m.handle(Event::Reading {
                grams: g % 20.0,
                stable: true,
            });
            std::hint::black_box(m.view())
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
