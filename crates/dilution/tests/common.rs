//! Checks shared by the test files: invariants every Plan must satisfy.
#![allow(dead_code)]

use tintlab_dilution::{accuracy, Plan, SourceKind, StepKind};

/// Mass conservation, minimum additions, container limits, no over-drawn container, and the
/// nominal composition of every part equal to its recipe (dropped pigments aside).
pub fn check_invariants(plan: &Plan) {
    let r = &plan.rules;
    let mut drawn = std::collections::BTreeMap::<String, f64>::new();
    for s in &plan.steps {
        let sum: f64 = s.inputs.iter().map(|x| x.grams).sum();
        assert!(
            (sum - s.total_grams).abs() <= 1e-9 * s.total_grams.max(1.0),
            "{}: inputs {sum} g vs total {} g",
            s.id,
            s.total_grams
        );
        assert!(
            s.total_grams <= r.max_container_g * (1.0 + 1e-12),
            "{} holds {} g",
            s.id,
            s.total_grams
        );
        for x in &s.inputs {
            assert!(
                x.grams >= r.min_addition_g * (1.0 - 1e-9),
                "{}: addition of {} g from {} is below the minimum",
                s.id,
                x.grams,
                x.from
            );
            if x.source == SourceKind::Step {
                let src = plan.step(&x.from).expect("input names an existing step");
                assert!(
                    plan.steps.iter().position(|t| t.id == src.id)
                        < plan.steps.iter().position(|t| t.id == s.id),
                    "inputs come from earlier steps"
                );
                assert!(src.feeds.contains(&s.id));
                *drawn.entry(x.from.clone()).or_default() += x.grams;
            }
        }
        // Catalyst last in a final mix.
        if s.kind == StepKind::FinalMix && r.catalyst_ratio > 0.0 {
            assert_eq!(s.inputs.last().unwrap().from, "catalyst");
        }
    }
    for s in &plan.steps {
        let d = drawn.get(&s.id).copied().unwrap_or(0.0);
        assert!((d - s.drawn_grams).abs() <= 1e-9 * d.max(1.0));
        if s.kind != StepKind::FinalMix {
            // Enough for all consumers plus the loss allowance.
            assert!(
                s.total_grams + 1e-9 >= r.with_allowance_g(d),
                "{}: {} g made for {d} g drawn",
                s.id,
                s.total_grams
            );
        }
    }
    for u in &plan.stock_used {
        let taken: f64 = plan
            .steps
            .iter()
            .flat_map(|s| &s.inputs)
            .filter(|x| x.source == SourceKind::Stock && x.from == u.label)
            .map(|x| x.grams)
            .sum();
        assert!((taken - u.grams_taken).abs() <= 1e-9 * taken.max(1.0));
        assert!(
            u.grams_taken <= u.grams_before + 1e-9,
            "{} over-drawn: {} g of {} g",
            u.label,
            u.grams_taken,
            u.grams_before
        );
    }
    let weighings: usize = plan.steps.iter().map(|s| s.inputs.len()).sum();
    assert_eq!(weighings, plan.weighings);
    // Nominal composition reproduces the recipe.
    let comp = accuracy::simulate(plan, |i, j| plan.steps[i].inputs[j].grams);
    for part in &plan.parts {
        let i = plan.steps.iter().position(|s| s.id == part.step).unwrap();
        for (p, &target) in &part.target_fractions {
            let dropped = plan
                .dropped
                .iter()
                .any(|d| d.recipe == part.recipe && &d.pigment == p);
            let got = comp[i].get(p).copied().unwrap_or(0.0);
            if dropped || target == 0.0 {
                assert_eq!(got, 0.0);
            } else {
                assert!(
                    (got / target - 1.0).abs() < 1e-9,
                    "{} {p}: {got} vs {target}",
                    part.label
                );
            }
        }
        assert!(
            (plan.steps[i].total_grams - part.part_mass_g * part.count as f64).abs()
                < 1e-9 * plan.steps[i].total_grams
        );
    }
}

/// Recompute every part with each weighing off by `delta(step, input)` (|delta| <= accuracy) and
/// check the stated bound: first order, so allow the second-order term.
pub fn check_error_bound(plan: &Plan, delta: impl Fn(usize, usize) -> f64) {
    let comp = accuracy::simulate(plan, |i, j| plan.steps[i].inputs[j].grams + delta(i, j));
    for part in &plan.parts {
        let i = plan.steps.iter().position(|s| s.id == part.step).unwrap();
        for (p, &nominal) in &part.fractions {
            let eps = part.relative_error[p];
            let dev = (comp[i][p] / nominal - 1.0).abs();
            assert!(
                dev <= eps + 2.0 * eps * eps + 1e-12,
                "{} {p}: deviation {dev} above bound {eps}",
                part.label
            );
        }
    }
}
