//! Property tests on random batches.

mod common;

use std::collections::BTreeMap;

use proptest::prelude::*;
use tintlab_dilution::{
    plan, BatchItem, PlanRequest, Rules, ShelfStock, SourceKind, StepKind, PAPER_PIGMENTS,
};
use tintlab_model::Recipe;

/// A recipe of up to six paper pigments, fractions log-uniform over 1e-7 .. 4e-3 (Table 2 spans
/// 1.2e-6 .. 4.1e-3), some absent.
fn recipe(idx: usize) -> impl Strategy<Value = Recipe> {
    proptest::collection::vec(proptest::option::weighted(0.7, -7.0f64..-2.4), 6).prop_map(
        move |exps| Recipe {
            name: format!("r{idx}"),
            thickness_mm: Some(10.0),
            fractions: PAPER_PIGMENTS
                .iter()
                .zip(exps)
                .filter_map(|(p, e)| e.map(|e| (p.to_string(), 10f64.powf(e))))
                .collect(),
        },
    )
}

fn batch() -> impl Strategy<Value = PlanRequest> {
    (1usize..6)
        .prop_flat_map(|n| {
            let items: Vec<_> = (0..n)
                .map(|i| (recipe(i), 150.0f64..450.0, 1u32..4))
                .collect();
            items
        })
        .prop_map(|items| PlanRequest {
            items: items
                .into_iter()
                .map(|(recipe, part_mass_g, count)| BatchItem {
                    recipe,
                    part_mass_g,
                    count,
                })
                .collect(),
            stock: Vec::new(),
            rules: Rules::default(),
            known_pigments: None,
            today: None,
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(160))]

    #[test]
    fn invariants_and_error_bound(req in batch(), signs in proptest::collection::vec(prop_oneof![Just(-1.0), Just(1.0)], 64), scale in 0.0f64..=1.0) {
        let p = plan(&req).unwrap();
        common::check_invariants(&p);
        // Every weighing off by up to the balance accuracy, in a pattern of signs.
        let s = p.rules.balance_accuracy_g;
        common::check_error_bound(&p, |i, j| signs[(i * 7 + j) % signs.len()] * s * scale);
        common::check_error_bound(&p, |_, _| s);
        common::check_error_bound(&p, |_, j| if j == 0 { s } else { -s });
    }

    #[test]
    fn merging_never_costs_weighings(req in batch()) {
        let merged = plan(&req).unwrap();
        let alone: usize = req.items.iter().map(|it| {
            let one = PlanRequest { items: vec![it.clone()], ..req.clone() };
            plan(&one).unwrap().weighings
        }).sum();
        prop_assert!(merged.weighings <= alone, "merged {} > alone {}", merged.weighings, alone);
    }

    #[test]
    fn stock_reuse_within_containers(req in batch(), picks in proptest::collection::vec((0usize..6, 1u32..14, 0.0f64..120.0), 0..8)) {
        let rules = Rules::default();
        let stock: Vec<ShelfStock> = picks.iter().enumerate().map(|(i, &(p, k, mass))| ShelfStock {
            label: format!("L{i}"),
            fractions: BTreeMap::from([(PAPER_PIGMENTS[p].to_string(), rules.master_fraction / 2f64.powi(k as i32))]),
            mass_g: mass,
            expiry: None,
        }).collect();
        let without = plan(&req).unwrap();
        let with = plan(&PlanRequest { stock, ..req.clone() }).unwrap();
        common::check_invariants(&with);
        common::check_error_bound(&with, |_, _| rules.balance_accuracy_g);
        for u in &with.stock_used {
            prop_assert!(u.grams_taken <= u.grams_before + 1e-9);
            prop_assert!(u.grams_left >= -1e-9);
        }
        // Stock only ever saves work.
        prop_assert!(with.weighings <= without.weighings);
        let from_stock = with.steps.iter().flat_map(|s| &s.inputs).filter(|x| x.source == SourceKind::Stock).count();
        prop_assert_eq!(from_stock > 0, !with.stock_used.is_empty());
    }

    /// Small containers force several containers per ladder level; limits and masses still hold.
    #[test]
    fn small_containers(req in batch(), container in 460.0f64..900.0) {
        let mut req = req;
        req.rules.max_container_g = container;
        let p = plan(&req).unwrap();
        common::check_invariants(&p);
        common::check_error_bound(&p, |_, _| p.rules.balance_accuracy_g);
        let labels: std::collections::BTreeSet<_> = p.steps.iter().map(|s| s.label.as_str()).collect();
        prop_assert_eq!(labels.len(), p.steps.len(), "labels are unique");
    }

    /// Small parts with many pigments exercise the exact-ratio fallback.
    #[test]
    fn small_parts_fit(req in batch(), mass in 110.0f64..160.0) {
        let mut req = req;
        for it in &mut req.items { it.part_mass_g = mass; it.count = 1; }
        match plan(&req) {
            Ok(p) => {
                common::check_invariants(&p);
                common::check_error_bound(&p, |_, _| 0.05);
                for s in p.steps.iter().filter(|s| s.kind == StepKind::ExactDilution) {
                    prop_assert!(s.feeds.len() == 1);
                }
            }
            Err(e) => prop_assert!(e.to_string().contains("would work") || e.to_string().contains("too small"), "{}", e),
        }
    }
}
