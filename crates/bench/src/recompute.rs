//! New targets for the additions of a step that are still to come, from what was really poured.
//!
//! A step's part A (every input but the catalyst) is planned to hold P_p grams of each pigment p
//! in A grams. Scaling the whole step by k keeps every ratio, so the remaining additions solve
//!
//!   sum_{weighed j} m_j c_jp + sum_{remaining j} x_j c_jp = k P_p     (each pigment)
//!   sum_{weighed j} m_j      + sum_{remaining j} x_j      = k A       (the part A total)
//!
//! with c_jp the *actual* pigment fraction of each source (an upstream over-pour changes it, and
//! the draw from that source changes with it). A pigment whose carriers are all weighed fixes k
//! to already_p / P_p, known only to +- the balance accuracy of its weighings; several such
//! pigments must agree within those intervals. k is further bounded by non-negative additions,
//! the container's capacity, what the source containers still hold, and (for a dilution) what
//! later steps will draw. When no k satisfies all of them the ratios cannot be restored and the
//! recipe has to be re-optimised with the poured amounts fixed. The catalyst follows part A:
//! its target is the planned ratio times the part A actually weighed.

use std::collections::BTreeMap;

use tintlab_dilution::{Plan, SourceKind, StepKind};

/// New targets for one step.
#[derive(Debug, Clone, PartialEq)]
pub struct Retarget {
    /// Scale of the step against the plan (1 = as planned).
    pub scale: f64,
    /// Target of every input, g: the actual mass for weighed ones, the new target for the rest.
    pub targets_g: Vec<f64>,
}

/// Why the ratios of a step cannot be restored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{reason}")]
pub struct Unrestorable {
    pub reason: String,
    /// The best scale within the physical bounds (used if the technician accepts the deviation).
    pub fallback: Retarget,
}

/// Everything the recomputation needs besides the plan.
pub struct Actuals<'a> {
    /// Actual mass of each input of this step, `None` while not weighed.
    pub weighed_g: &'a [Option<f64>],
    /// Actual pigment fractions of every step's result (planned ones for steps not made yet).
    pub step_fractions: &'a [BTreeMap<String, f64>],
    /// Grams each input's source can still give to this step (`None`: not limited).
    pub available_g: &'a [Option<f64>],
    /// Balance accuracy, +- g.
    pub sigma_g: f64,
    /// The pigment fractions the step's own plan assumes for each input's source. `None`: the
    /// plan's (planned upstream fractions); after a re-optimisation or an accepted deviation the
    /// step's new amounts were computed from the actual ones, which are then given here.
    pub planned_source_fractions: Option<&'a [BTreeMap<String, f64>]>,
}

impl Actuals<'_> {
    fn planned_source(&self, plan: &Plan, i: usize, j: usize) -> BTreeMap<String, f64> {
        match self.planned_source_fractions {
            Some(f) => f[j].clone(),
            None => planned_fractions(plan, i, j),
        }
    }
}

pub(crate) fn is_catalyst(plan: &Plan, from: &str, source: SourceKind) -> bool {
    source == SourceKind::Material
        && plan
            .materials
            .iter()
            .any(|m| m.id == from && m.kind == tintlab_dilution::MaterialKind::Catalyst)
}

/// Source fractions of input `j` of step `i`: actual for earlier steps, from the plan otherwise.
fn source_fractions(
    plan: &Plan,
    i: usize,
    j: usize,
    steps: &[BTreeMap<String, f64>],
) -> BTreeMap<String, f64> {
    let input = &plan.steps[i].inputs[j];
    match input.source {
        SourceKind::Step => plan
            .steps
            .iter()
            .position(|s| s.id == input.from)
            .map(|k| steps[k].clone())
            .unwrap_or_default(),
        _ => plan.source_fractions(input).cloned().unwrap_or_default(),
    }
}

fn planned_fractions(plan: &Plan, i: usize, j: usize) -> BTreeMap<String, f64> {
    let input = &plan.steps[i].inputs[j];
    match input.source {
        SourceKind::Step => plan
            .step(&input.from)
            .map(|s| s.fractions.clone())
            .unwrap_or_default(),
        _ => plan.source_fractions(input).cloned().unwrap_or_default(),
    }
}

/// Recompute the targets of step `i` (module docs).
pub fn retarget(plan: &Plan, i: usize, a: &Actuals<'_>) -> Result<Retarget, Unrestorable> {
    let step = &plan.steps[i];
    let n = step.inputs.len();
    let cat: Vec<bool> = step
        .inputs
        .iter()
        .map(|x| is_catalyst(plan, &x.from, x.source))
        .collect();
    let planned_a: f64 = (0..n)
        .filter(|&j| !cat[j])
        .map(|j| step.inputs[j].grams)
        .sum();
    let planned_cat: f64 = (0..n)
        .filter(|&j| cat[j])
        .map(|j| step.inputs[j].grams)
        .sum();
    let ratio = if planned_a > 0.0 {
        planned_cat / planned_a
    } else {
        0.0
    };

    // Planned pigment masses of part A, and what the weighed inputs already brought.
    let mut planned_p: BTreeMap<String, f64> = BTreeMap::new();
    let mut already_p: BTreeMap<String, f64> = BTreeMap::new();
    let mut sigma_p: BTreeMap<String, f64> = BTreeMap::new();
    let mut weighed_a = 0.0;
    let actual_src: Vec<BTreeMap<String, f64>> = (0..n)
        .map(|j| source_fractions(plan, i, j, a.step_fractions))
        .collect();
    for j in (0..n).filter(|&j| !cat[j]) {
        for (p, c) in a.planned_source(plan, i, j) {
            *planned_p.entry(p).or_default() += step.inputs[j].grams * c;
        }
        if let Some(m) = a.weighed_g[j] {
            weighed_a += m;
            for (p, &c) in &actual_src[j] {
                *already_p.entry(p.clone()).or_default() += m * c;
                *sigma_p.entry(p.clone()).or_default() += a.sigma_g * c;
            }
        }
    }

    // Remaining part A inputs: carriers of their main pigment, or base. x_j = a_j k - b_j.
    let remaining: Vec<usize> = (0..n)
        .filter(|&j| !cat[j] && a.weighed_g[j].is_none())
        .collect();
    let mut coef = vec![(0.0f64, 0.0f64); n];
    let mut carried: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    let mut base: Vec<usize> = Vec::new();
    for &j in &remaining {
        match actual_src[j]
            .iter()
            .filter(|(_, &c)| c > 0.0)
            .max_by(|x, y| x.1.total_cmp(y.1))
        {
            Some((p, _)) => carried.entry(p.clone()).or_default().push(j),
            None => base.push(j),
        }
    }
    let mut lo = 0.0f64;
    let mut hi = f64::INFINITY;
    let mut why_lo = String::new();
    let mut why_hi = String::new();
    let mut fixed: Vec<(String, f64, f64, f64)> = Vec::new(); // pigment, k centre, k lo, k hi
    for (p, &pp) in &planned_p {
        if pp <= 0.0 {
            continue;
        }
        let have = already_p.get(p).copied().unwrap_or(0.0);
        match carried.get(p) {
            Some(js) => {
                // Split the pigment still needed over its carriers as planned.
                let w_total: f64 = js.iter().map(|&j| step.inputs[j].grams).sum();
                for &j in js {
                    let w = if w_total > 0.0 {
                        step.inputs[j].grams / w_total
                    } else {
                        1.0 / js.len() as f64
                    };
                    let c = actual_src[j][p];
                    coef[j] = (w * pp / c, w * have / c);
                }
            }
            None => {
                let s = sigma_p.get(p).copied().unwrap_or(0.0);
                fixed.push((p.clone(), have / pp, (have - s) / pp, (have + s) / pp));
            }
        }
    }
    for (p, &have) in &already_p {
        if have > 0.0 && planned_p.get(p).copied().unwrap_or(0.0) <= 0.0 {
            return Err(unrestorable(
                plan,
                i,
                a,
                ratio,
                1.0,
                format!("{p} went into {} but is not in its plan", step.label),
            ));
        }
    }
    let sum_a: f64 = coef.iter().map(|c| c.0).sum();
    let sum_b: f64 = coef.iter().map(|c| c.1).sum();
    for &j in remaining.iter().filter(|j| !base.contains(j)) {
        let (aj, bj) = coef[j];
        if aj > 0.0 && bj / aj > lo {
            lo = bj / aj;
            why_lo = format!(
                "{} already holds more of its pigment than planned",
                step.label
            );
        }
        if let Some(av) = a.available_g[j] {
            let k = (av + bj) / aj;
            if aj > 0.0 && k < hi {
                hi = k;
                why_hi = format!(
                    "{} holds only {av:.3} g for this step",
                    plan.source_name(&step.inputs[j])
                );
            }
        }
    }
    let base_coef = planned_a - sum_a;
    if !base.is_empty() && base_coef > 1e-12 {
        let k = (weighed_a - sum_b) / base_coef;
        if k > lo {
            lo = k;
            why_lo = format!(
                "more was poured into {} than its planned total allows",
                step.label
            );
        }
        for &j in &base {
            if let Some(av) = a.available_g[j] {
                let share =
                    step.inputs[j].grams / base.iter().map(|&b| step.inputs[b].grams).sum::<f64>();
                let k = (av / share + weighed_a - sum_b) / base_coef;
                if k < hi {
                    hi = k;
                    why_hi = format!("{} holds only {av:.3} g", plan.source_name(&step.inputs[j]));
                }
            }
        }
    } else if base.is_empty() && remaining.is_empty() && planned_a > 0.0 {
        // Part A is complete: its mass is what it is.
        fixed.push((
            "the part A total".into(),
            weighed_a / planned_a,
            weighed_a / planned_a,
            weighed_a / planned_a,
        ));
    }
    let total_planned = planned_a * (1.0 + ratio);
    if total_planned > 0.0 {
        let cap = plan.rules.max_container_g / total_planned;
        if cap < hi {
            hi = cap;
            why_hi = format!(
                "the container holds at most {:.1} g",
                plan.rules.max_container_g
            );
        }
        let need = match step.kind {
            StepKind::FinalMix => 1.0 - 1e-9,
            _ => step.drawn_grams / step.total_grams,
        };
        if need > lo {
            lo = need;
            why_lo = match step.kind {
                StepKind::FinalMix => "the final mix must give its full parts".into(),
                _ => format!(
                    "later steps draw {:.3} g from {}",
                    step.drawn_grams, step.label
                ),
            };
        }
    }
    // Pigments whose carriers are all weighed: their intervals must overlap within the bounds.
    let (mut flo, mut fhi) = (lo, hi);
    let mut centre_sum = 0.0;
    for (p, c, l, h) in &fixed {
        centre_sum += c;
        if *l > flo {
            flo = *l;
        }
        if *h < fhi {
            fhi = *h;
        }
        if flo > fhi + 1e-12 {
            let reason = if fixed.len() > 1 {
                format!(
                    "{} in {} ({:+.2} % against plan) cannot be matched by the other additions without changing the recipe's ratios",
                    p,
                    step.label,
                    (c - 1.0) * 100.0
                )
            } else if *c > hi {
                format!(
                    "{p} in {} is {:+.2} % against plan and {why_hi}",
                    step.label,
                    (c - 1.0) * 100.0
                )
            } else {
                format!(
                    "{p} in {} is {:+.2} % against plan and {why_lo}",
                    step.label,
                    (c - 1.0) * 100.0
                )
            };
            let k = c.clamp(lo, hi.max(lo));
            return Err(unrestorable(plan, i, a, ratio, k, reason));
        }
    }
    if lo > hi + 1e-12 {
        let reason = format!("{why_lo}, but {why_hi}");
        return Err(unrestorable(plan, i, a, ratio, lo, reason));
    }
    let preferred = if fixed.is_empty() {
        1.0
    } else {
        centre_sum / fixed.len() as f64
    };
    let k = preferred.clamp(flo, fhi);
    Ok(targets_for(plan, i, a, ratio, k))
}

fn unrestorable(
    plan: &Plan,
    i: usize,
    a: &Actuals<'_>,
    ratio: f64,
    k: f64,
    reason: String,
) -> Unrestorable {
    Unrestorable {
        reason,
        fallback: targets_for(plan, i, a, ratio, k),
    }
}

/// Targets at scale k: carriers deliver k P_p, base fills part A to k A, catalyst follows part A.
fn targets_for(plan: &Plan, i: usize, a: &Actuals<'_>, ratio: f64, k: f64) -> Retarget {
    let step = &plan.steps[i];
    let n = step.inputs.len();
    let cat: Vec<bool> = step
        .inputs
        .iter()
        .map(|x| is_catalyst(plan, &x.from, x.source))
        .collect();
    let planned_a: f64 = (0..n)
        .filter(|&j| !cat[j])
        .map(|j| step.inputs[j].grams)
        .sum();
    let mut targets = vec![0.0; n];
    let mut part_a = 0.0;
    let mut planned_p: BTreeMap<String, f64> = BTreeMap::new();
    let mut already_p: BTreeMap<String, f64> = BTreeMap::new();
    let src: Vec<BTreeMap<String, f64>> = (0..n)
        .map(|j| source_fractions(plan, i, j, a.step_fractions))
        .collect();
    for j in (0..n).filter(|&j| !cat[j]) {
        for (p, c) in a.planned_source(plan, i, j) {
            *planned_p.entry(p).or_default() += step.inputs[j].grams * c;
        }
        if let Some(m) = a.weighed_g[j] {
            for (p, &c) in &src[j] {
                *already_p.entry(p.clone()).or_default() += m * c;
            }
        }
    }
    let mut carriers: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    let mut base = Vec::new();
    for j in 0..n {
        if let Some(m) = a.weighed_g[j] {
            targets[j] = m;
            if !cat[j] {
                part_a += m;
            }
            continue;
        }
        if cat[j] {
            continue;
        }
        match src[j]
            .iter()
            .filter(|(_, &c)| c > 0.0)
            .max_by(|x, y| x.1.total_cmp(y.1))
        {
            Some((p, _)) => carriers.entry(p.clone()).or_default().push(j),
            None => base.push(j),
        }
    }
    for (p, js) in &carriers {
        let need = (k * planned_p.get(p).copied().unwrap_or(0.0)
            - already_p.get(p).copied().unwrap_or(0.0))
        .max(0.0);
        let w_total: f64 = js.iter().map(|&j| step.inputs[j].grams).sum();
        for &j in js {
            let w = if w_total > 0.0 {
                step.inputs[j].grams / w_total
            } else {
                1.0 / js.len() as f64
            };
            targets[j] = w * need / src[j][p];
            part_a += targets[j];
        }
    }
    let base_planned: f64 = base.iter().map(|&j| step.inputs[j].grams).sum();
    let base_need = (k * planned_a - part_a).max(0.0);
    for &j in &base {
        targets[j] = if base_planned > 0.0 {
            base_need * step.inputs[j].grams / base_planned
        } else {
            base_need / base.len() as f64
        };
        part_a += targets[j];
    }
    let weighed_cat: f64 = (0..n)
        .filter(|&j| cat[j])
        .filter_map(|j| a.weighed_g[j])
        .sum();
    let cat_left: Vec<usize> = (0..n)
        .filter(|&j| cat[j] && a.weighed_g[j].is_none())
        .collect();
    let cat_need = (ratio * part_a - weighed_cat).max(0.0);
    for &j in &cat_left {
        targets[j] = cat_need / cat_left.len() as f64;
    }
    Retarget {
        scale: k,
        targets_g: targets,
    }
}
