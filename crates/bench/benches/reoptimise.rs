//! The re-optimisation of a stuck final mix (Table 2 "silicone mixture 1", green 5 g over after
//! blue): eq. 14 with the poured amounts fixed plus the three CIEDE2000 colours of the preview.
//! The model, pigment set and colour tables are loaded once, as the runner keeps them.

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{criterion_group, criterion_main, Criterion};
use tintlab_bench::{propose, Context, Effect, Event, Key, Machine};
use tintlab_color::{ColorPipeline, Illuminant, Observer};
use tintlab_fit::forward::{default_model, workspace_data_dir};
use tintlab_model::{PigmentSet, Recipe};

fn bench(c: &mut Criterion) {
    let plan = common::plan();
    let s46 = plan.steps.iter().position(|s| s.id == "s46").unwrap();
    let before = common::planned_weighings(&plan, s46);
    let mut m = Machine::resume(plan, &before).expect("resume");
    let mut req = None;
    for extra in [0.0, 5.0] {
        m.handle(Event::Key(Key::Tare));
        let t = m.target_g().unwrap() + extra;
        m.handle(Event::Reading {
            grams: t,
            stable: true,
        });
        m.handle(Event::Key(Key::Override));
        if let Effect::Reoptimise(r) = m.handle(Event::Committed) {
            req = Some(r);
        }
    }
    let req = req.expect("s46 is stuck");
    let data = workspace_data_dir();
    let model = default_model(&data).unwrap();
    let set = PigmentSet::read(&data.join("pigments/papas2013-table1.json")).unwrap();
    let pipeline =
        ColorPipeline::with_defaults(Illuminant::D65, Observer::Cie1931TwoDegree).unwrap();
    let recipes = Recipe::read_many(&data.join("recipes/papas2013-table2.json")).unwrap();
    let thickness_mm = recipes
        .iter()
        .find(|r| r.name == "silicone mixture 1")
        .unwrap()
        .thickness_mm;
    let ctx = Context {
        model: model.as_ref(),
        set: &set,
        pipeline: &pipeline,
        thickness_mm,
        target: None,
    };
    let mut g = c.benchmark_group("reoptimise");
    g.sample_size(10);
    g.bench_function("propose_s46", |b| {
        b.iter(|| std::hint::black_box(propose(&req, &ctx).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
