//! All variations of one recipe (target: under 50 ms so the editor feels instant).

use criterion::{criterion_group, criterion_main, Criterion};
use tintlab_color::{ColorPipeline, Illuminant, Observer};
use tintlab_edit::{variations, Appearance, EditOptions};
use tintlab_fit::forward::{default_model, workspace_data_dir};
use tintlab_model::{PigmentSet, Recipe};

fn bench(c: &mut Criterion) {
    let data = workspace_data_dir();
    let set = PigmentSet::read(&data.join("pigments/papas2013-table1.json")).unwrap();
    let recipe: Recipe = tintlab_model::read_json(
        &data.join("recipes/papas2013-table2/white-chocolate.json"),
        "recipe",
    )
    .unwrap();
    let model = default_model(&data).unwrap();
    let pipeline =
        ColorPipeline::with_defaults(Illuminant::D65, Observer::Cie1931TwoDegree).unwrap();
    let app = Appearance::new(&set, model.as_ref(), &pipeline, recipe.thickness_mm).unwrap();
    let opts = EditOptions::default();
    c.bench_function(
        "variations white-chocolate (6 colour + 6 translucency)",
        |b| b.iter(|| variations(&app, &recipe, &opts).unwrap()),
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
