//! A recipe start that leads the solver into a poor corner, and the second starts that recover
//! it (`recipe::optimise_recipe`, `recipe::optimise_recipe_from`).
//!
//! Fixtures: `thick-white-target.json` is the validation benchmark's thick-white target (white
//! 1 % in 20 mm, seed 1, measured by Monte Carlo: `tests/mc_validation.rs`);
//! `pigments-w0-1.json` the pigment set fitted from that benchmark's Monte Carlo database with
//! reflectance weight w0 1. With the recipe's reflectance weight at 0.1, the start the
//! linear solve gave with tables before their extra top-albedo nodes (white 1.04 % plus 0.01 %
//! each of green and red) ends at no pigment at all, 70 % off in reflectance. With the extra
//! table nodes near albedo 1 the linear solve starts elsewhere (white 1.01 %, red 3e-7 %) and
//! succeeds at once, so the test gives the solver that poor start itself, with the recipe's
//! weight in its options. If the shipped tables change, the
//! first assertion may stop reproducing the failure: look for another start or case.

use tintlab_fit::distance::{ReflectanceTerm, ReflectanceWeighting};
use tintlab_fit::forward::{model_for, workspace_data_dir, ProfileModel};
use tintlab_fit::recipe::{optimise_from, optimise_recipe, optimise_recipe_from, RecipeOptions};
use tintlab_measure::Measurement;
use tintlab_model::PigmentSet;

#[test]
fn an_out_of_gamut_start_is_retried_from_single_pigments() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    let set = PigmentSet::read(&dir.join("pigments-w0-1.json")).unwrap();
    let target = Measurement::from_json_str(
        &std::fs::read_to_string(dir.join("thick-white-target.json")).unwrap(),
    )
    .unwrap();
    let model = model_for(ProfileModel::Mc, Some(1.0), &workspace_data_dir()).unwrap();
    let opts = RecipeOptions {
        reflectance: ReflectanceWeighting::new(ReflectanceTerm::Relative, Some(0.1)).unwrap(),
        ..RecipeOptions::default()
    };

    // The poor linear start: one solve from it fails (this is what the second starts are for).
    let names = set.pigment_names();
    let poor = nalgebra::DVector::from_iterator(
        names.len(),
        names.iter().map(|n| match *n {
            "white" => 0.0104,
            "green" | "red" => 0.0001,
            _ => 0.0,
        }),
    );
    let first = optimise_from(model.as_ref(), &set, &target, &opts, &poor).unwrap();
    assert!(
        !first.in_gamut && first.distance > 1.0,
        "the fixture no longer reproduces the poor start (distance {}, fractions {:?}): see the module docs",
        first.distance,
        first.fractions
    );
    // From it, the second starts recover the recipe checked below.
    let recovered = optimise_recipe_from(model.as_ref(), &set, &target, &opts, &poor).unwrap();
    assert!(
        recovered.in_gamut && recovered.distance < 0.01,
        "{recovered:?}"
    );
    assert!((0.009..0.011).contains(&recovered.fractions["white"]));
    // A start of the wrong length is refused.
    let e = optimise_recipe_from(
        model.as_ref(),
        &set,
        &target,
        &opts,
        &nalgebra::DVector::zeros(2),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("needs 6 fractions"), "{e}");

    // The recipe: white alone, about the target's 1 %, in gamut.
    let r = optimise_recipe(model.as_ref(), &set, &target, &opts).unwrap();
    assert!(r.in_gamut, "{:?}: {:?}", r.fractions, r.short_bands);
    assert!(r.distance < 0.01, "distance {}", r.distance);
    let white = r.fractions["white"];
    assert!((0.009..0.011).contains(&white), "white {white}");
    for (p, f) in &r.fractions {
        if p != "white" {
            assert!(*f < 1e-4, "{p} {f}");
        }
    }
    for (b, g) in &r.bands {
        let rel = (g.predicted_reflectance / g.target_reflectance - 1.0).abs();
        assert!(rel < 0.01, "{b}: reflectance {rel:.4} off");
    }
}
