//! Bad input gets a clear error, never a plan with a wrong mass.

use std::collections::{BTreeMap, BTreeSet};

use tintlab_dilution::{plan, PlanError, PlanRequest, ShelfStock};
use tintlab_model::Recipe;

fn recipe(fr: &[(&str, f64)]) -> Recipe {
    Recipe {
        name: "test".into(),
        thickness_mm: Some(10.0),
        fractions: fr.iter().map(|(p, f)| (p.to_string(), *f)).collect(),
    }
}

fn err(r: Recipe, mass: f64) -> String {
    plan(&PlanRequest::new(&[r], mass, 1))
        .unwrap_err()
        .to_string()
}

#[test]
fn above_cure_limit() {
    let e = err(recipe(&[("white", 0.03), ("yellow", 0.025)]), 300.0);
    assert!(e.contains("cure limit"), "{e}");
    // Below the 5 % cure limit of the cured part, but part A would need more than the 5 % master batches.
    let e = err(recipe(&[("white", 0.03), ("yellow", 0.016)]), 300.0);
    assert!(
        e.contains("master batches") && e.contains("4.5455 %"),
        "{e}"
    );
}

#[test]
fn negative_and_nan() {
    assert!(err(recipe(&[("white", -0.001)]), 300.0).contains("must be finite and >= 0"));
    assert!(err(recipe(&[("white", f64::NAN)]), 300.0).contains("must be finite and >= 0"));
    let e = err(recipe(&[("white", 0.001)]), f64::NAN);
    assert!(e.contains("part mass"), "{e}");
}

#[test]
fn unknown_pigment() {
    let e = err(recipe(&[("purple", 0.001)]), 300.0);
    assert!(
        e.contains("unknown pigment 'purple'") && e.contains("white"),
        "{e}"
    );
    let mut req = PlanRequest::new(&[recipe(&[("white", 0.001)])], 300.0, 1);
    req.known_pigments = Some(BTreeSet::from(["red".to_string()]));
    let e = plan(&req).unwrap_err();
    assert!(
        matches!(e, PlanError::UnknownPigment { ref pigment, .. } if pigment == "white"),
        "{e}"
    );
}

#[test]
fn part_too_small_says_what_works() {
    // Catalyst of a 50 g part is 4.5 g, below the 10 g minimum: 110 g is the smallest part.
    let e = plan(&PlanRequest::new(&[recipe(&[("white", 0.001)])], 50.0, 1)).unwrap_err();
    match e {
        PlanError::PartTooSmall {
            needed_part_mass_g, ..
        } => assert!(
            (110.0..=113.0).contains(&needed_part_mass_g),
            "{needed_part_mass_g}"
        ),
        other => panic!("{other}"),
    }
    // Six pigments need six 10 g shares: part A >= 60 g, and the catalyst needs part A >= 100 g.
    let six = recipe(&[
        ("white", 0.001),
        ("yellow", 0.001),
        ("red", 1e-4),
        ("green", 1e-5),
        ("blue", 1e-5),
        ("black", 1e-6),
    ]);
    let e = err(six.clone(), 100.0);
    assert!(e.contains("too small") && e.contains("would work"), "{e}");
    // The suggested mass does work.
    let PlanError::PartTooSmall {
        needed_part_mass_g, ..
    } = plan(&PlanRequest::new(std::slice::from_ref(&six), 100.0, 1)).unwrap_err()
    else {
        panic!()
    };
    plan(&PlanRequest::new(&[six], needed_part_mass_g, 1)).unwrap();
}

#[test]
fn part_too_large_and_bad_rules() {
    let e = err(recipe(&[("white", 0.001)]), 5000.0);
    assert!(e.contains("largest container"), "{e}");
    let mut req = PlanRequest::new(&[recipe(&[("white", 0.001)])], 300.0, 1);
    req.rules.dilution_factor = 1.0;
    assert!(plan(&req)
        .unwrap_err()
        .to_string()
        .contains("dilution_factor"));
    let req = PlanRequest {
        items: vec![],
        ..PlanRequest::new(&[], 300.0, 1)
    };
    assert_eq!(plan(&req).unwrap_err(), PlanError::EmptyBatch);
}

#[test]
fn bad_stock_and_dates() {
    let mut req = PlanRequest::new(&[recipe(&[("white", 0.001)])], 300.0, 1);
    req.stock = vec![ShelfStock {
        label: "A".into(),
        fractions: BTreeMap::from([("white".into(), 0.025)]),
        mass_g: -1.0,
        expiry: None,
    }];
    assert!(plan(&req)
        .unwrap_err()
        .to_string()
        .contains("shelf stock 'A'"));
    req.stock[0].mass_g = 50.0;
    req.stock[0].expiry = Some("2026-13-01".into());
    assert!(matches!(plan(&req).unwrap_err(), PlanError::InvalidDate(_)));
}

#[test]
fn dropped_pigments_are_reported() {
    // 5e-9 is below 1e-8 of the part; 2e-8 of 100 g... use 120 g: 2.4 micrograms < 3 micrograms.
    let r = recipe(&[("white", 0.001), ("black", 5e-9), ("blue", 2e-8)]);
    let p = plan(&PlanRequest::new(&[r], 120.0, 1)).unwrap();
    let names: Vec<_> = p.dropped.iter().map(|d| d.pigment.as_str()).collect();
    assert_eq!(names, ["black", "blue"]);
    assert!(p.dropped[1].reason.contains("micrograms"));
    assert!(!p.parts[0].fractions.contains_key("black"));
}

#[test]
fn expired_and_unmatched_stock_skipped_and_matching_stock_used() {
    let r = recipe(&[("white", 0.001), ("green", 2e-6)]);
    let mut req = PlanRequest::new(&[r], 300.0, 1);
    let green = |c: f64| BTreeMap::from([("green".to_string(), c)]);
    req.today = Some("2026-12-13".into());
    req.stock = vec![
        ShelfStock {
            label: "old".into(),
            fractions: green(0.05 / 1024.0),
            mass_g: 500.0,
            expiry: Some("2026-12-01".into()),
        },
        ShelfStock {
            label: "odd".into(),
            fractions: green(0.0003),
            mass_g: 500.0,
            expiry: None,
        },
        ShelfStock {
            label: "good".into(),
            fractions: green(0.05 / 1024.0),
            mass_g: 100.0,
            expiry: Some("2027-01-01".into()),
        },
    ];
    let without = plan(&PlanRequest {
        stock: vec![],
        ..req.clone()
    })
    .unwrap();
    let p = plan(&req).unwrap();
    let skipped: Vec<_> = p.stock_skipped.iter().map(|s| s.label.as_str()).collect();
    assert_eq!(skipped, ["old", "odd"]);
    assert_eq!(p.stock_used.len(), 1);
    assert_eq!(p.stock_used[0].label, "good");
    // Ten halvings (20 weighings) of green are no longer made.
    assert_eq!(
        without.weighings - p.weighings,
        20,
        "{} vs {}",
        without.weighings,
        p.weighings
    );
    assert!(p.stock_used[0].grams_taken <= 100.0);
}
