//! Compositions recomputed from a Plan's weighings, and the first-order error bound propagated
//! from the balance accuracy through the dilution tree.
//!
//! A step mixes inputs of masses m_i (g) and pigment fractions c_ip into M = sum_i m_i, so
//!
//!   c_p = sum_i m_i c_ip / M.
//!
//! Its logarithmic sensitivities are d ln c_p / d m_k = (c_kp / c_p - 1) / M to each weighed mass
//! and d ln c_p / d ln c_kp = m_k c_kp / (M c_p) (the share of pigment p coming from input k) to
//! each input's concentration. With every weighing off by at most sigma (the balance accuracy)
//! and each input's fraction off by at most eps_kp (relative), the first-order worst case is
//!
//!   eps_p = (sigma / M) * sum_i |c_ip / c_p - 1|  +  sum_i (m_i c_ip / (M c_p)) * eps_ip.
//!
//! Materials (base, catalyst, master batches) count as exact. For a halving step (x g of the
//! parent, x g of base) this is eps_parent + sigma / x: 0.5 % per 10 g step at +-0.05 g, so the
//! relative error grows along the ladder and the deepest dilutions are the least certain. Summing
//! absolute values over paths keeps it a bound in a DAG where one weighing reaches a part by two
//! routes. It is first order: the true worst case exceeds it by O(eps^2).

use std::collections::BTreeMap;

use crate::plan::{Plan, SourceKind};

/// Fractions of every step (in plan order) when input `j` of step `i` weighs `grams(i, j)`.
/// With `|i, j| plan.steps[i].inputs[j].grams` it gives the planned compositions.
pub fn simulate(plan: &Plan, grams: impl Fn(usize, usize) -> f64) -> Vec<BTreeMap<String, f64>> {
    let mut out: Vec<BTreeMap<String, f64>> = Vec::with_capacity(plan.steps.len());
    let index: BTreeMap<&str, usize> = plan
        .steps
        .iter()
        .enumerate()
        .map(|(i, s)| (s.id.as_str(), i))
        .collect();
    for (i, step) in plan.steps.iter().enumerate() {
        let mut pigment_g: BTreeMap<String, f64> = BTreeMap::new();
        let mut total = 0.0;
        for (j, input) in step.inputs.iter().enumerate() {
            let m = grams(i, j);
            total += m;
            let source = match input.source {
                SourceKind::Step => index.get(input.from.as_str()).and_then(|&k| out.get(k)),
                _ => plan.source_fractions(input),
            };
            for (p, &c) in source.into_iter().flatten() {
                *pigment_g.entry(p.clone()).or_default() += m * c;
            }
        }
        out.push(
            pigment_g
                .into_iter()
                .map(|(p, g)| (p, if total > 0.0 { g / total } else { 0.0 }))
                .collect(),
        );
    }
    out
}

/// First-order worst-case relative error of every pigment in every step (module docs).
pub fn propagate(plan: &Plan, sigma_g: f64) -> Vec<BTreeMap<String, f64>> {
    let fractions = simulate(plan, |i, j| plan.steps[i].inputs[j].grams);
    let index: BTreeMap<&str, usize> = plan
        .steps
        .iter()
        .enumerate()
        .map(|(i, s)| (s.id.as_str(), i))
        .collect();
    let empty = BTreeMap::new();
    let mut errors: Vec<BTreeMap<String, f64>> = Vec::with_capacity(plan.steps.len());
    for (i, step) in plan.steps.iter().enumerate() {
        let total: f64 = step.inputs.iter().map(|x| x.grams).sum();
        let mut eps = BTreeMap::new();
        for (p, &c) in &fractions[i] {
            if c <= 0.0 || total <= 0.0 {
                continue;
            }
            let mut e = 0.0;
            for input in &step.inputs {
                let (ci, ei) = match input.source {
                    SourceKind::Step => {
                        let k = index[input.from.as_str()];
                        (
                            fractions[k].get(p).copied().unwrap_or(0.0),
                            errors[k].get(p).copied().unwrap_or(0.0),
                        )
                    }
                    _ => (
                        plan.source_fractions(input)
                            .unwrap_or(&empty)
                            .get(p)
                            .copied()
                            .unwrap_or(0.0),
                        0.0,
                    ),
                };
                e += sigma_g / total * (ci / c - 1.0).abs() + input.grams * ci / (total * c) * ei;
            }
            eps.insert(p.clone(), e);
        }
        errors.push(eps);
    }
    errors
}
