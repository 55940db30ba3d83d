//! From one balance reading to the state machine's updated view (target: < 5 ms).

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{criterion_group, criterion_main, Criterion};
use tintlab_bench::{Event, Key, Machine};

fn bench(c: &mut Criterion) {
    let plan = common::plan();
    // Deep into the plan: a final mix with upstream dilutions made.
    let steps = common::planned_weighings(&plan, 46);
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
