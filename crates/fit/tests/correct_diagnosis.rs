//! The replica diagnosis in a model-consistent world, where the cause of a miss is
//! known: replicas "measured" with the forward model and the true pigments, made to the recipe of
//! a set whose red absorption is 25 % too high and diagnosed with that set. Red absorbs in blue, cyan and green (Table 1: 515, 840,
//! 1000 /mm) and hardly in red (9 /mm), so the model must say the replica is farther than
//! predicted, that it predicted it too dark in cyan and green, and leave the red band alone.
//! With the true set nothing is flagged (the negative control).

use std::collections::BTreeMap;

use tintlab_fit::correct::{correct_recipe, diagnose, CorrectionOptions, ReplicaInput};
use tintlab_fit::forward::{model_for, workspace_data_dir, ProfileModel};
use tintlab_fit::synth::{measure_by_model, slabs_of, MeasureSpec};
use tintlab_model::{Band, PigmentSet};

fn table1() -> PigmentSet {
    PigmentSet::read(&workspace_data_dir().join("pigments/papas2013-table1.json")).unwrap()
}

#[test]
fn a_wrong_red_absorption_is_found_in_the_bands_red_absorbs() {
    let truth = table1();
    let mut wrong = truth.clone();
    wrong.name = "red sigma_a +25 %".into();
    wrong
        .pigments
        .get_mut("red")
        .unwrap()
        .sigma_a
        .iter_mut()
        .for_each(|x| *x *= 1.25);
    let model = model_for(ProfileModel::Qd, None, &workspace_data_dir()).unwrap();
    let measure = |name: &str, f: &BTreeMap<String, f64>, seed: u64| {
        let slabs = slabs_of(&truth.mix(f).unwrap(), Some(6.0), truth.eta);
        measure_by_model(
            name,
            &slabs,
            model.as_ref(),
            &MeasureSpec {
                seed,
                ..Default::default()
            },
        )
        .unwrap()
    };
    let f: BTreeMap<String, f64> =
        [("white".to_string(), 0.002), ("red".to_string(), 0.0003)].into();
    let target = measure("target", &f, 1);
    // The replica is made to the wrong set's recipe (less red, to make up for the absorption
    // it overestimates) and comes out lighter than the wrong model predicts.
    let recipe = tintlab_fit::recipe::optimise_recipe(
        model.as_ref(),
        &wrong,
        &target,
        &tintlab_fit::recipe::RecipeOptions::default(),
    )
    .unwrap()
    .fractions;
    assert!(recipe["red"] < 0.95 * 0.0003, "{recipe:?}");
    let replica = ReplicaInput {
        name: "R1".into(),
        fractions: recipe.clone(),
        measurement: measure("R1", &recipe, 2),
    };
    let opts = CorrectionOptions::default();

    let d = diagnose(model.as_ref(), &wrong, &target, &replica, &opts).unwrap();
    let by: BTreeMap<Band, _> = d.iter().map(|x| (x.band, x)).collect();
    for b in [Band::Cyan, Band::Green] {
        assert!(by[&b].reflectance_wrong, "{b}: {:?}", by[&b]);
        assert!(
            by[&b].reflectance_error_rel < -0.02,
            "{b}: predicted too dark: {:?}",
            by[&b]
        );
    }
    assert!(
        !by[&Band::Red].reflectance_wrong && !by[&Band::Red].profile_wrong,
        "{:?}",
        by[&Band::Red]
    );
    let c = correct_recipe(model.as_ref(), &wrong, &[], &[], &target, &replica, &opts).unwrap();
    assert!(c.farther_than_predicted, "{}", c.diagnosis_text);
    assert!(c.wrong_bands.contains(&Band::Cyan) && !c.wrong_bands.contains(&Band::Red));
    assert!(
        c.diagnosis_text.contains("cyan: reflectance"),
        "{}",
        c.diagnosis_text
    );
    // The local refit with the replica predicts the next recipe much closer than the replica.
    assert!(
        c.predicted_distance < 0.2 * c.replica_distance,
        "{} vs {}",
        c.predicted_distance,
        c.replica_distance
    );

    let exact = ReplicaInput {
        name: "R0".into(),
        fractions: f.clone(),
        measurement: measure("R0", &f, 3),
    };
    let ok = correct_recipe(model.as_ref(), &truth, &[], &[], &target, &exact, &opts).unwrap();
    assert!(
        !ok.farther_than_predicted || ok.replica_distance < 1e-4,
        "{}",
        ok.diagnosis_text
    );
    assert!(ok.wrong_bands.is_empty(), "{}", ok.diagnosis_text);
    assert!(ok.model_error_at_replica < 0.05 * c.model_error_at_replica);
}
