//! Worked examples from the paper's Table 2 recipes, 300 g parts. Run with `--nocapture` to see
//! the printed plan.

mod common;

use std::path::Path;

use tintlab_dilution::{accuracy, plan, render, PlanRequest, SourceKind, StepKind};
use tintlab_model::Recipe;

fn table2() -> Vec<Recipe> {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/recipes/papas2013-table2.json");
    Recipe::read_many(&path).unwrap()
}

fn by_name(name: &str) -> Recipe {
    table2().into_iter().find(|r| r.name == name).unwrap()
}

/// Low-fat milk alone, worked by hand: part A = 300 / 1.1 = 272.73 g, catalyst 27.27 g.
/// white 0.13572 % -> 0.40716 g pigment: 8.14 g of the 5 % master batch is below 10 g, so one
/// halving (2.5 %, 16.29 g share); yellow 0.01291 % -> 0.03873 g: 0.7746 g * 2^k >= 10 g at k = 4
/// (0.3125 %, 12.39 g); green 0.00012 % -> 0.36 mg: 0.0072 g * 2^k >= 10 g at k = 11 (14.75 g).
/// Weighings: 2 per halving (1 + 4 + 11 = 16 halvings) + 3 shares + base + catalyst = 37.
#[test]
fn low_fat_milk_by_hand() {
    let p = plan(&PlanRequest::new(&[by_name("low-fat milk")], 300.0, 1)).unwrap();
    common::check_invariants(&p);
    let dilutions: Vec<_> = p
        .steps
        .iter()
        .filter(|s| s.kind == StepKind::Dilution)
        .collect();
    let count = |pig: &str| {
        dilutions
            .iter()
            .filter(|s| s.pigment.as_deref() == Some(pig))
            .count()
    };
    assert_eq!(
        (count("white"), count("yellow"), count("green")),
        (1, 4, 11)
    );
    assert_eq!(p.weighings, 37);
    let fin = p.steps.last().unwrap();
    assert_eq!(fin.kind, StepKind::FinalMix);
    let grams = |from_label_pigment: &str| {
        fin.inputs
            .iter()
            .find(|x| {
                x.source == SourceKind::Step
                    && p.step(&x.from).unwrap().pigment.as_deref() == Some(from_label_pigment)
            })
            .unwrap()
            .grams
    };
    assert!((grams("white") - 0.40716 / 0.025).abs() < 1e-9);
    assert!((grams("yellow") - 0.03873 / 0.003125).abs() < 1e-9);
    assert!((grams("green") - 3.6e-4 / (0.05 / 2048.0)).abs() < 1e-9);
    // Part A (everything but the catalyst) carries the cured fraction times 1.1.
    let part_a: f64 = fin
        .inputs
        .iter()
        .filter(|x| x.from != "catalyst")
        .map(|x| x.grams)
        .sum();
    assert!((part_a - 300.0 / 1.1).abs() < 1e-9);
    assert!((grams("white") * 0.025 / part_a / 0.0013572 - 1.1).abs() < 1e-9);
    let catalyst = fin.inputs.last().unwrap();
    assert_eq!(catalyst.from, "catalyst");
    assert!((catalyst.grams - 300.0 / 1.1 * 0.1).abs() < 1e-9);
    // The error of a halving ladder is 0.05 g / x per rung (accuracy module): at least
    // 11 rungs * 0.05 / 20 for green (x >= 10 g, drawn in halves) plus the final mix terms.
    let green_err = p.parts[0].relative_error["green"];
    assert!(
        green_err > 11.0 * 0.05 / 40.0 && green_err < 0.06,
        "green error {green_err}"
    );
    assert!(p.dropped.is_empty());
}

#[test]
fn nine_recipes_merged() {
    let recipes = table2();
    let p = plan(&PlanRequest::new(&recipes, 300.0, 1)).unwrap();
    common::check_invariants(&p);
    println!("{}", render::render_text(&p));
    assert_eq!(p.parts.len(), 9);
    // Planning each recipe alone needs many more weighings than the merged plan.
    let alone: usize = recipes
        .iter()
        .map(|r| {
            plan(&PlanRequest::new(std::slice::from_ref(r), 300.0, 1))
                .unwrap()
                .weighings
        })
        .sum();
    println!(
        "merged: {} weighings, {:.2} g waste; each recipe alone: {alone} weighings",
        p.weighings, p.waste_grams
    );
    assert!(p.weighings < alone);
    // The merged ladder of a pigment is as deep as its most dilute share needs, made once:
    // one dilution step per level unless a container overflows (not at 300 g parts).
    for pig in ["white", "yellow", "red", "green", "blue", "black"] {
        let levels: Vec<f64> = p
            .steps
            .iter()
            .filter(|s| s.kind == StepKind::Dilution && s.pigment.as_deref() == Some(pig))
            .map(|s| s.concentration_percent.unwrap())
            .collect();
        let mut dedup = levels.clone();
        dedup.dedup();
        assert_eq!(levels, dedup, "{pig} levels made once each");
    }
    // Worst-case weighing errors stay within the predicted bound.
    common::check_error_bound(&p, |i, j| if (i + j) % 2 == 0 { 0.05 } else { -0.05 });
    common::check_error_bound(&p, |_, _| 0.05);
    let comp = accuracy::simulate(&p, |i, j| p.steps[i].inputs[j].grams);
    assert_eq!(comp.len(), p.steps.len());
    // The Plan JSON's documented keys.
    let v = serde_json::to_value(&p).unwrap();
    for k in ["steps", "parts", "weighings", "waste_grams", "dropped"] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    for k in ["id", "label", "inputs", "fractions", "total_grams", "feeds"] {
        assert!(v["steps"][0].get(k).is_some(), "missing step key {k}");
    }
    for k in ["from", "grams"] {
        assert!(v["steps"][0]["inputs"][0].get(k).is_some());
    }
    for k in ["recipe", "label", "fractions", "relative_error"] {
        assert!(v["parts"][0].get(k).is_some());
    }
    // Round trip.
    let back: tintlab_dilution::Plan = serde_json::from_value(v).unwrap();
    assert_eq!(back, p);
}

#[test]
fn deterministic() {
    let recipes = table2();
    let a = plan(&PlanRequest::new(&recipes, 300.0, 2)).unwrap();
    let b = plan(&PlanRequest::new(&recipes, 300.0, 2)).unwrap();
    assert_eq!(a, b);
    common::check_invariants(&a);
}

/// Four parts of 300 g exceed a 1000 g container: two mixes of two parts each.
#[test]
fn count_splits_into_containers() {
    let p = plan(&PlanRequest::new(&[by_name("red soap")], 300.0, 4)).unwrap();
    common::check_invariants(&p);
    assert_eq!(p.parts.len(), 2);
    assert_eq!(p.parts.iter().map(|x| x.count).sum::<u32>(), 4);
    assert!(p.parts.iter().all(|x| x.count == 2));
}

/// Six pigments whose shallowest shares (about 19 g each) overfill the 109 g of part A of a
/// 120 g part: the planner makes exact-ratio dilutions so the shares fit, and says nothing is
/// dropped.
#[test]
fn exact_ratio_fallback_for_small_parts() {
    let r = Recipe {
        name: "crowded".into(),
        thickness_mm: Some(10.0),
        fractions: ["black", "blue", "green", "red", "white", "yellow"]
            .iter()
            .map(|p| (p.to_string(), 0.0009875))
            .collect(),
    };
    let p = plan(&PlanRequest::new(&[r], 120.0, 1)).unwrap();
    common::check_invariants(&p);
    common::check_error_bound(&p, |_, _| 0.05);
    common::check_error_bound(&p, |i, j| if (i + j) % 3 == 0 { -0.05 } else { 0.05 });
    let exact: Vec<_> = p
        .steps
        .iter()
        .filter(|s| s.kind == StepKind::ExactDilution)
        .collect();
    assert!(!exact.is_empty());
    let fin = p.steps.last().unwrap();
    let part_a: f64 = fin
        .inputs
        .iter()
        .filter(|x| x.from != "catalyst")
        .map(|x| x.grams)
        .sum();
    assert!((part_a - 120.0 / 1.1).abs() < 1e-9);
    for s in exact {
        // Drawn from a ladder level at most factor^2 richer ("roughly twice" the target).
        let src = &s.inputs[0];
        let parent_c = match src.source {
            SourceKind::Step => p.step(&src.from).unwrap().concentration_percent.unwrap(),
            _ => 5.0,
        };
        let ratio = parent_c / s.concentration_percent.unwrap();
        assert!(ratio > 1.0 && ratio <= 4.0 + 1e-9, "ratio {ratio}");
    }
}
