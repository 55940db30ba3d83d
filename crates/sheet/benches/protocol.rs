//! Rendering time of a 100-step protocol (issue 9 target: under 1 s).

use criterion::{criterion_group, criterion_main, Criterion};
use tintlab_dilution::{plan, Plan, PlanRequest};
use tintlab_model::Recipe;
use tintlab_sheet::{render_protocol, ProtocolTemplate, SheetInfo};

/// The Table 2 plan (54 steps) with its steps repeated to exactly 100 (a 100-step document;
/// the renderer does not care that ids repeat).
fn hundred_steps() -> Plan {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/recipes/papas2013-table2.json"
    );
    let recipes = Recipe::read_many(std::path::Path::new(path)).unwrap();
    let mut p = plan(&PlanRequest::new(&recipes, 300.0, 1)).unwrap();
    let base = p.steps.clone();
    p.steps = base.iter().cycle().take(100).cloned().collect();
    p.weighings = p.steps.iter().map(|s| s.inputs.len()).sum();
    p
}

fn bench(c: &mut Criterion) {
    let p = hundred_steps();
    let tpl = ProtocolTemplate::builtin();
    let info = SheetInfo {
        batch: "B1".into(),
        plan_date: "2026-12-13".into(),
        printed: "2026-12-13".into(),
        ..Default::default()
    };
    c.bench_function("protocol_100_steps", |b| {
        b.iter(|| render_protocol(&p, &tpl, &info).unwrap())
    });
}

criterion_group! { name = benches; config = Criterion::default().sample_size(10); targets = bench }
criterion_main!(benches);
