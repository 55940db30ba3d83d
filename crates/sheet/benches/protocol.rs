//! Rendering time of a 100-step protocol (target: under 1 s): plain, and with the
//! predicted swatches and an image logo; and the prediction of the nine Table 2 parts.

use criterion::{criterion_group, criterion_main, Criterion};
use tintlab_dilution::{plan, Plan, PlanRequest};
use tintlab_model::Recipe;
use tintlab_sheet::{predict_parts, render_protocol, ProtocolTemplate, SheetInfo};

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

    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data");
    let set =
        tintlab_model::PigmentSet::read(&data.join("pigments/papas2013-table1.json")).unwrap();
    let model = tintlab_fit::forward::default_model(&data).unwrap();
    use tintlab_edit::tintlab_color::{ColorPipeline, Illuminant, Observer};
    let pipeline =
        ColorPipeline::with_defaults(Illuminant::D65, Observer::Cie1931TwoDegree).unwrap();
    c.bench_function("predict_9_parts", |b| {
        b.iter(|| predict_parts(&p, &set, model.as_ref(), &pipeline, "D65, 2°").unwrap())
    });
    // A 400 x 150 px RGBA logo (a gradient), next to the template like a lab's own.
    let dir = std::env::temp_dir().join(format!("tintlab-sheet-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (w, h) = (400u32, 150u32);
    let px: Vec<u8> = (0..w * h)
        .flat_map(|i| [(i % w) as u8, (i / w) as u8, 128, 255])
        .collect();
    let mut enc = png::Encoder::new(std::fs::File::create(dir.join("logo.png")).unwrap(), w, h);
    enc.set_color(png::ColorType::Rgba);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header().unwrap().write_image_data(&px).unwrap();
    let src =
        tintlab_sheet::DEFAULT_PROTOCOL.replacen("[lab]\n", "[lab]\nlogo = \"logo.png\"\n", 1);
    std::fs::write(dir.join("protocol.toml"), src).unwrap();
    let logo_tpl = ProtocolTemplate::load(&dir.join("protocol.toml")).unwrap();
    let mut full = info.clone();
    full.predictions = Some(predict_parts(&p, &set, model.as_ref(), &pipeline, "D65, 2°").unwrap());
    c.bench_function("protocol_100_steps_swatches_logo", |b| {
        b.iter(|| render_protocol(&p, &logo_tpl, &full).unwrap())
    });
}

criterion_group! { name = benches; config = Criterion::default().sample_size(10); targets = bench }
criterion_main!(benches);
