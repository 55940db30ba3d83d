//! The shadow-edge preview of a recipe: the per-band edge responses from the forward model's
//! profiles, then the rows of the picture (the TUI's 64 rows and the CLI's 480). Target: with
//! the variations (target: all of them under 50 ms, so the editor feels instant), the
//! current recipe and its 12 variations previewed well under that.

use criterion::{criterion_group, criterion_main, Criterion};
use tintlab_color::{ColorPipeline, Illuminant, Observer};
use tintlab_edit::preview::{EdgePreview, RecipeEdges};
use tintlab_edit::Appearance;
use tintlab_fit::forward::{model_for, workspace_data_dir, DEFAULT_PROFILE_MODEL};
use tintlab_model::{PigmentSet, Recipe};

fn bench(c: &mut Criterion) {
    let data = workspace_data_dir();
    let set = PigmentSet::read(&data.join("pigments/papas2013-table1.json")).unwrap();
    let recipe: Recipe = tintlab_model::read_json(
        &data.join("recipes/papas2013-table2/low-fat-milk.json"),
        "recipe",
    )
    .unwrap();
    let model = model_for(DEFAULT_PROFILE_MODEL, None, &data).unwrap();
    let pipeline =
        ColorPipeline::with_defaults(Illuminant::D65, Observer::Cie1931TwoDegree).unwrap();
    let app = Appearance::new(&set, model.as_ref(), &pipeline, recipe.thickness_mm).unwrap();
    let x = app.fraction_vector(&recipe).unwrap();
    let edges = RecipeEdges::compute(&app, &x).unwrap();
    let field = edges.auto_field_mm().unwrap();
    c.bench_function(
        "preview edges low-fat milk (5 band profiles -> edge tables)",
        |b| b.iter(|| RecipeEdges::compute(&app, &x).unwrap()),
    );
    c.bench_function("preview auto field of view", |b| {
        b.iter(|| edges.auto_field_mm().unwrap())
    });
    for rows in [64, 480] {
        c.bench_function(&format!("preview render {rows} rows"), |b| {
            b.iter(|| EdgePreview::render(&app, &edges, field, rows).unwrap())
        });
    }
    c.bench_function(
        "preview whole (edges + field + 64 rows), as the TUI does",
        |b| b.iter(|| tintlab_edit::preview(&app, &x, None, 64).unwrap()),
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
