//! The planner: splits the batch into final mixes, drops unweighable pigments, makes every final
//! mix fit its part-A mass, then chooses each pigment's dilution levels by a deterministic local
//! search that minimises (number of weighings, silicone wasted), and assembles the Plan.
//!
//! Mass bookkeeping of a final mix of cured mass M: part A = M / (1 + r) with r the catalyst
//! ratio, catalyst = r * part A, and a pigment at cured fraction f needs f * M grams of pigment,
//! i.e. a part-A concentration of f * (1 + r). Drawn from ladder level k (concentration
//! c_k = c_master / factor^k) that is a share of f * M / c_k grams of dilution.

use std::collections::{BTreeMap, BTreeSet};

use crate::accuracy;
use crate::ladder::{Built, Choice, Consumer, Ladder, Place, Slot};
use crate::plan::*;
use crate::{PlanError, PlanRequest, Rules};

/// Levels beyond the shallowest valid one that the search tries for a share.
const SEARCH_SPAN: u32 = 3;
const SEARCH_PASSES: usize = 4;

/// One final mix: `count` parts of one recipe poured from one container.
#[derive(Debug, Clone)]
struct Mix {
    item: usize,
    label: String,
    count: u32,
    part_mass_g: f64,
    mass_g: f64,
    part_a_g: f64,
    catalyst_g: f64,
    /// Kept pigments and their mass in this mix, g, in name order.
    pigments: Vec<(String, f64)>,
}

/// Plan a batch. Deterministic: the same request gives the same plan.
pub fn plan(req: &PlanRequest) -> Result<Plan, PlanError> {
    plan_with(req, true)
}

/// `search = false` keeps every share at its shallowest weighable level (the fixed rule), for
/// comparison with the optimised levels.
fn plan_with(req: &PlanRequest, search: bool) -> Result<Plan, PlanError> {
    req.validate()?;
    let rules = &req.rules;
    let (mixes, dropped) = split_mixes(req)?;

    // Each pigment's consumers and their initial (shallowest) levels.
    let pigments: BTreeSet<String> = mixes
        .iter()
        .flat_map(|m| m.pigments.iter().map(|p| p.0.clone()))
        .collect();
    let mut ladders: BTreeMap<String, (Vec<Consumer>, Vec<Choice>)> = BTreeMap::new();
    for p in &pigments {
        let mut consumers = Vec::new();
        for (j, m) in mixes.iter().enumerate() {
            if let Some(&(_, g)) = m.pigments.iter().find(|(q, _)| q == p) {
                consumers.push(Consumer {
                    mix: j,
                    pigment_g: g,
                    k_min: Ladder::k_min(rules, g),
                });
            }
        }
        let choices = consumers.iter().map(|c| Choice::Level(c.k_min)).collect();
        ladders.insert(p.clone(), (consumers, choices));
    }

    // Make every final mix fit: base either none or at least one minimum addition.
    let mut base_g: Vec<f64> = Vec::with_capacity(mixes.len());
    for (j, m) in mixes.iter().enumerate() {
        let mut shares: Vec<Share> = Vec::new();
        for (p, _) in &m.pigments {
            let (consumers, choices) = &ladders[p];
            let i = consumers
                .iter()
                .position(|c| c.mix == j)
                .expect("consumer of its own mix");
            shares.push(Share {
                pigment: p.clone(),
                index: i,
                pigment_g: consumers[i].pigment_g,
                choice: choices[i],
            });
        }
        let fixed = fit_mix(rules, m.part_a_g, &mut shares).map_err(|reason| {
            let item = &req.items[m.item];
            PlanError::PartTooSmall {
                recipe: item.recipe.name.clone(),
                part_mass_g: item.part_mass_g,
                needed_part_mass_g: needed_part_mass(rules, m),
                reason,
            }
        })?;
        for s in &shares {
            ladders.get_mut(&s.pigment).expect("pigment").1[s.index] = s.choice;
        }
        base_g.push(fixed);
    }

    // Usable shelf containers per pigment; the rest reported as skipped.
    let (slots, stock_skipped) = shelf_slots(req, &pigments);

    // Choose levels pigment by pigment.
    let mut built: BTreeMap<String, Built> = BTreeMap::new();
    for (p, (consumers, choices)) in ladders.iter_mut() {
        let ladder = Ladder {
            rules,
            consumers: consumers.clone(),
            slots: slots.get(p).cloned().unwrap_or_default(),
        };
        let b = if search {
            optimise(&ladder, choices, &mut base_g)
        } else {
            ladder.evaluate(choices)
        };
        let b = b.map_err(|message| PlanError::Infeasible {
            pigment: p.clone(),
            message,
        })?;
        built.insert(p.clone(), b);
    }

    Ok(assemble(
        req,
        &mixes,
        dropped,
        &ladders,
        &slots,
        &built,
        stock_skipped,
    ))
}

fn split_mixes(req: &PlanRequest) -> Result<(Vec<Mix>, Vec<Dropped>), PlanError> {
    let rules = &req.rules;
    let mut mixes = Vec::new();
    let mut dropped = Vec::new();
    for (idx, item) in req.items.iter().enumerate() {
        let r = &item.recipe;
        let mut kept = Vec::new();
        for (p, &f) in &r.fractions {
            if f <= 0.0 {
                continue;
            }
            let grams = f * item.part_mass_g;
            let reason = if f < rules.drop_below_fraction {
                Some(format!(
                    "{f:.3e} of the part is below the {:.0e} limit",
                    rules.drop_below_fraction
                ))
            } else if grams < rules.drop_below_g {
                Some(format!(
                    "{:.2} micrograms per part is below the {:.1} microgram limit",
                    grams * 1e6,
                    rules.drop_below_g * 1e6
                ))
            } else {
                None
            };
            match reason {
                Some(reason) => dropped.push(Dropped {
                    recipe: r.name.clone(),
                    pigment: p.clone(),
                    fraction: f,
                    grams,
                    reason,
                }),
                None => kept.push((p.clone(), f)),
            }
        }
        // validate() guarantees one part fits a container.
        let per_mix = ((rules.max_container_g / item.part_mass_g).floor() as u32).max(1);
        let n_mix = item.count.div_ceil(per_mix);
        for i in 0..n_mix {
            let count = item.count / n_mix + u32::from(i < item.count % n_mix);
            let mass_g = count as f64 * item.part_mass_g;
            let part_a_g = mass_g / (1.0 + rules.catalyst_ratio);
            let label = if n_mix > 1 {
                format!("{} #{}", r.name, i + 1)
            } else {
                r.name.clone()
            };
            mixes.push(Mix {
                item: idx,
                label,
                count,
                part_mass_g: item.part_mass_g,
                mass_g,
                part_a_g,
                catalyst_g: part_a_g * rules.catalyst_ratio,
                pigments: kept.iter().map(|(p, f)| (p.clone(), f * mass_g)).collect(),
            });
        }
    }
    Ok((mixes, dropped))
}

#[derive(Debug, Clone)]
struct Share {
    pigment: String,
    index: usize,
    pigment_g: f64,
    choice: Choice,
}

fn share_of(rules: &Rules, s: &Share) -> f64 {
    match s.choice {
        Choice::Level(k) => Ladder::share_g(rules, s.pigment_g, k),
        Choice::Exact { share_g, .. } => share_g,
    }
}

fn base_ok(rules: &Rules, base_g: f64, part_a_g: f64) -> bool {
    base_g >= rules.min_addition_g * (1.0 - 1e-12) || base_g.abs() <= 1e-9 * part_a_g
}

/// Fit a final mix: the catalyst must be weighable, and the base left after the pigment shares
/// must be zero or a weighable addition. Shares that do not fit are turned into exact-ratio
/// dilutions with the smallest weighable share, largest first. Returns the base mass, g.
fn fit_mix(rules: &Rules, part_a_g: f64, shares: &mut [Share]) -> Result<f64, String> {
    let min = rules.min_addition_g;
    let catalyst = part_a_g * rules.catalyst_ratio;
    if catalyst > 0.0 && catalyst < min * (1.0 - 1e-12) {
        return Err(format!(
            "its catalyst would weigh {catalyst:.2} g, below the {min} g minimum addition"
        ));
    }
    let base = |shares: &[Share]| part_a_g - shares.iter().map(|s| share_of(rules, s)).sum::<f64>();
    if base_ok(rules, base(shares), part_a_g) {
        return Ok(base(shares).max(0.0));
    }
    // Largest shares first; master-batch shares (level 0) cannot be made smaller.
    let mut order: Vec<usize> = (0..shares.len())
        .filter(|&i| shares[i].choice.level() > 0)
        .collect();
    order.sort_by(|&a, &b| share_of(rules, &shares[b]).total_cmp(&share_of(rules, &shares[a])));
    for n in 1..=order.len() {
        let exact = &order[..n];
        let fixed: f64 = (0..shares.len())
            .filter(|i| !exact.contains(i))
            .map(|i| share_of(rules, &shares[i]))
            .sum();
        let room = part_a_g - fixed - n as f64 * min;
        let extra = if room >= min * (1.0 - 1e-12) {
            Some(0.0)
        } else if room >= -1e-9 * part_a_g {
            Some(room.max(0.0)) // no base at all: the first exact share takes up the slack
        } else {
            None
        };
        if let Some(extra) = extra {
            let mut trial = shares.to_vec();
            for (rank, &i) in exact.iter().enumerate() {
                let share = min + if rank == 0 { extra } else { 0.0 };
                trial[i].choice =
                    exact_choice(rules, trial[i].pigment_g, share).ok_or_else(|| {
                        format!(
                            "no exact-ratio dilution of {} fits the largest container",
                            trial[i].pigment
                        )
                    })?;
            }
            shares.clone_from_slice(&trial);
            let b = base(shares);
            return Ok(if b.abs() <= 1e-9 * part_a_g { 0.0 } else { b });
        }
    }
    Err(format!(
        "its {:.2} g of part A cannot hold {} pigment dilutions of at least {min} g each plus a base addition of 0 or at least {min} g",
        part_a_g,
        shares.len()
    ))
}

/// An exact-ratio dilution giving `share_g` of dilution holding `pigment_g` of pigment, made
/// from one of the two ladder levels just richer than needed (ratio in [1/factor^2, 1)), the one
/// that needs the least silicone with both additions weighable.
fn exact_choice(rules: &Rules, pigment_g: f64, share_g: f64) -> Option<Choice> {
    let target = pigment_g / share_g;
    if target >= rules.master_fraction {
        return None;
    }
    let mut lmax = 0u32;
    while Ladder::concentration(rules, lmax + 1) > target * (1.0 + 1e-12) {
        lmax += 1;
    }
    let min = rules.min_addition_g;
    let mut best: Option<Choice> = None;
    for level in [lmax, lmax.saturating_sub(1)] {
        let r = target / Ladder::concentration(rules, level);
        if !(r > 0.0 && r < 1.0) {
            continue;
        }
        let total = rules
            .with_allowance_g(share_g)
            .max(min / r)
            .max(min / (1.0 - r));
        if total > rules.max_container_g {
            continue;
        }
        let better = match best {
            Some(Choice::Exact { total_g, .. }) => total < total_g - 1e-9,
            _ => true,
        };
        if better {
            best = Some(Choice::Exact {
                level,
                draw_g: r * total,
                total_g: total,
                share_g,
            });
        }
    }
    best
}

/// The smallest part mass (same count) for which this mix fits, by a geometric scan.
fn needed_part_mass(rules: &Rules, m: &Mix) -> f64 {
    let mut part = m.part_mass_g;
    // 2 % steps up to the largest container (from 0.01 g that is under 700 steps).
    for _ in 0..2000 {
        part *= 1.02;
        let mass = part * m.count as f64;
        if mass > rules.max_container_g {
            break;
        }
        let part_a = mass / (1.0 + rules.catalyst_ratio);
        let mut shares: Vec<Share> = m
            .pigments
            .iter()
            .enumerate()
            .map(|(i, (p, g))| {
                let g = g / m.mass_g * mass;
                Share {
                    pigment: p.clone(),
                    index: i,
                    pigment_g: g,
                    choice: Choice::Level(Ladder::k_min(rules, g)),
                }
            })
            .collect();
        if fit_mix(rules, part_a, &mut shares).is_ok() {
            return part.ceil();
        }
    }
    f64::NAN
}

/// Single-pigment, unexpired shelf containers at a ladder level become slots.
fn shelf_slots(
    req: &PlanRequest,
    pigments: &BTreeSet<String>,
) -> (BTreeMap<String, Vec<Slot>>, Vec<StockSkip>) {
    let rules = &req.rules;
    let mut slots: BTreeMap<String, Vec<Slot>> = BTreeMap::new();
    let mut skipped = Vec::new();
    for (i, s) in req.stock.iter().enumerate() {
        let mut skip = |reason: String| {
            skipped.push(StockSkip {
                label: s.label.clone(),
                reason,
            })
        };
        let present: Vec<(&String, &f64)> = s.fractions.iter().filter(|(_, &f)| f > 0.0).collect();
        if present.len() != 1 {
            skip(format!(
                "holds {} pigments; only single-pigment dilutions are reused",
                present.len()
            ));
            continue;
        }
        let (p, &c) = present[0];
        if !pigments.contains(p) {
            skip(format!("{p} is not needed by this batch"));
            continue;
        }
        if let (Some(exp), Some(today)) = (&s.expiry, &req.today) {
            if exp < today {
                skip(format!("expired on {exp}"));
                continue;
            }
        }
        let k = ((rules.master_fraction / c).ln() / rules.dilution_factor.ln()).round();
        let level_c = if (1.0..=200.0).contains(&k) {
            Ladder::concentration(rules, k as u32)
        } else {
            f64::NAN
        };
        let matches = (c / level_c - 1.0).abs() <= rules.concentration_match_tolerance; // false for NaN
        if !matches {
            skip(format!(
                "{:.6} % {p} is not a ladder concentration of this plan's rules",
                c * 100.0
            ));
            continue;
        }
        let usable_g = rules.servable_g(s.mass_g);
        if usable_g <= 0.0 {
            skip(format!("{} g is less than the loss allowance", s.mass_g));
            continue;
        }
        slots.entry(p.clone()).or_default().push(Slot {
            stock: i,
            level: k as u32,
            usable_g,
        });
    }
    for v in slots.values_mut() {
        v.sort_by(|a, b| {
            b.usable_g
                .total_cmp(&a.usable_g)
                .then(a.stock.cmp(&b.stock))
        });
    }
    (slots, skipped)
}

/// Lexicographic cost: weighings, then waste.
fn better(a: &Built, b: &Built) -> bool {
    a.weighings < b.weighings || (a.weighings == b.weighings && a.waste_g < b.waste_g - 1e-9)
}

/// Local search over the level of every ladder share: whole-batch moves to one level, then
/// single moves, until nothing improves. A move must keep the mix's base weighable.
fn optimise(ladder: &Ladder, choices: &mut [Choice], base_g: &mut [f64]) -> Result<Built, String> {
    let rules = ladder.rules;
    let mut best = ladder.evaluate(choices)?;
    let kcap = ladder
        .consumers
        .iter()
        .map(|c| c.k_min + SEARCH_SPAN)
        .max()
        .unwrap_or(0);
    let share = |i: usize, k: u32| Ladder::share_g(rules, ladder.consumers[i].pigment_g, k);
    // The part-A mass of each mix is its base plus all its shares; a move changes one share.
    let fits = |base_g: &[f64], i: usize, from: u32, to: u32| {
        let j = ladder.consumers[i].mix;
        let new_base = base_g[j] - (share(i, to) - share(i, from));
        let total = base_g[j] + share(i, from);
        base_ok(rules, new_base, total.max(1.0))
    };
    for _ in 0..SEARCH_PASSES {
        let mut improved = false;
        for level in 0..=kcap {
            let mut trial = choices.to_vec();
            let mut trial_base = base_g.to_vec();
            let mut changed = false;
            for (i, c) in ladder.consumers.iter().enumerate() {
                if let Choice::Level(from) = trial[i] {
                    let to = level.clamp(c.k_min, c.k_min + SEARCH_SPAN);
                    if to != from && fits(&trial_base, i, from, to) {
                        trial_base[c.mix] -= share(i, to) - share(i, from);
                        trial[i] = Choice::Level(to);
                        changed = true;
                    }
                }
            }
            if changed {
                if let Ok(b) = ladder.evaluate(&trial) {
                    if better(&b, &best) {
                        best = b;
                        choices.copy_from_slice(&trial);
                        base_g.copy_from_slice(&trial_base);
                        improved = true;
                    }
                }
            }
        }
        for i in 0..ladder.consumers.len() {
            if !matches!(choices[i], Choice::Level(_)) {
                continue;
            }
            let k_min = ladder.consumers[i].k_min;
            for to in k_min..=k_min + SEARCH_SPAN {
                let Choice::Level(cur) = choices[i] else {
                    break;
                };
                if to == cur || !fits(base_g, i, cur, to) {
                    continue;
                }
                choices[i] = Choice::Level(to);
                match ladder.evaluate(choices) {
                    Ok(b) if better(&b, &best) => {
                        best = b;
                        base_g[ladder.consumers[i].mix] -= share(i, to) - share(i, cur);
                        improved = true;
                    }
                    _ => choices[i] = Choice::Level(cur),
                }
            }
        }
        if !improved {
            break;
        }
    }
    Ok(best)
}

/// Where an input comes from before step ids are assigned.
#[derive(Debug, Clone)]
enum Src {
    Material(String),
    Stock(String),
    Proto(usize),
}

struct Proto {
    label: String,
    kind: StepKind,
    pigment: Option<String>,
    concentration: Option<f64>,
    inputs: Vec<(Src, f64)>,
    recipe: Option<String>,
}

fn fmt_sig(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let decimals = (digits as i32 - 1 - x.abs().log10().floor() as i32).max(0) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

fn assemble(
    req: &PlanRequest,
    mixes: &[Mix],
    dropped: Vec<Dropped>,
    ladders: &BTreeMap<String, (Vec<Consumer>, Vec<Choice>)>,
    slots: &BTreeMap<String, Vec<Slot>>,
    built: &BTreeMap<String, Built>,
    stock_skipped: Vec<StockSkip>,
) -> Plan {
    let rules = &req.rules;
    let f = rules.dilution_factor;
    let mut protos: Vec<Proto> = Vec::new();
    // (pigment, mix) -> source and grams of its share.
    let mut share_src: BTreeMap<(String, usize), (Src, f64)> = BTreeMap::new();
    let mut used_labels: BTreeSet<String> = BTreeSet::new();
    let mut unique = |label: String| {
        let mut l = label.clone();
        let mut n = 2;
        while !used_labels.insert(l.clone()) {
            l = format!("{label} #{n}");
            n += 1;
        }
        l
    };
    for (p, (consumers, choices)) in ladders {
        let b = &built[p];
        let p_slots = slots.get(p).map(Vec::as_slice).unwrap_or(&[]);
        let master = Src::Material(format!("master:{p}"));
        // New boxes in level order become steps; remember their proto index.
        let mut order: Vec<usize> = (0..b.boxes.len())
            .filter(|&i| b.boxes[i].slot.is_none())
            .collect();
        order.sort_by_key(|&i| (b.boxes[i].level, i));
        let mut proto_of: BTreeMap<usize, usize> = BTreeMap::new();
        let place_src = |place: Place, proto_of: &BTreeMap<usize, usize>| match place {
            Place::Master => master.clone(),
            Place::Box(i) => match b.boxes[i].slot {
                Some(s) => Src::Stock(req.stock[p_slots[s].stock].label.clone()),
                None => Src::Proto(proto_of[&i]),
            },
        };
        for &i in &order {
            let bx = &b.boxes[i];
            let parent = place_src(bx.parent.expect("new box has a parent"), &proto_of);
            let x = bx.total_g / f;
            let c = Ladder::concentration(rules, bx.level);
            proto_of.insert(i, protos.len());
            protos.push(Proto {
                label: unique(format!("{p} {} %", fmt_sig(c * 100.0, 5))),
                kind: StepKind::Dilution,
                pigment: Some(p.clone()),
                concentration: Some(c),
                inputs: vec![(parent, x), (Src::Material("base".into()), bx.total_g - x)],
                recipe: None,
            });
        }
        for (i, (c, choice)) in consumers.iter().zip(choices).enumerate() {
            let src = place_src(b.consumer_place[i], &proto_of);
            match *choice {
                Choice::Level(k) => {
                    share_src.insert(
                        (p.clone(), c.mix),
                        (src, Ladder::share_g(rules, c.pigment_g, k)),
                    );
                }
                Choice::Exact {
                    draw_g,
                    total_g,
                    share_g,
                    ..
                } => {
                    let conc = c.pigment_g / share_g;
                    share_src.insert((p.clone(), c.mix), (Src::Proto(protos.len()), share_g));
                    protos.push(Proto {
                        label: unique(format!(
                            "{p} {} % for {}",
                            fmt_sig(conc * 100.0, 5),
                            mixes[c.mix].label
                        )),
                        kind: StepKind::ExactDilution,
                        pigment: Some(p.clone()),
                        concentration: Some(conc),
                        inputs: vec![
                            (src, draw_g),
                            (Src::Material("base".into()), total_g - draw_g),
                        ],
                        recipe: None,
                    });
                }
            }
        }
    }
    let mut mix_proto = Vec::new();
    for (j, m) in mixes.iter().enumerate() {
        let mut inputs = Vec::new();
        for (p, _) in &m.pigments {
            inputs.push(share_src[&(p.clone(), j)].clone());
        }
        let base = m.part_a_g - inputs.iter().map(|x| x.1).sum::<f64>();
        if base > 1e-9 * m.part_a_g {
            inputs.push((Src::Material("base".into()), base));
        }
        if m.catalyst_g > 0.0 {
            inputs.push((Src::Material("catalyst".into()), m.catalyst_g));
        }
        mix_proto.push(protos.len());
        protos.push(Proto {
            label: unique(m.label.clone()),
            kind: StepKind::FinalMix,
            pigment: None,
            concentration: None,
            inputs,
            recipe: Some(req.items[m.item].recipe.name.clone()),
        });
    }

    let id = |i: usize| format!("s{}", i + 1);
    let mut steps: Vec<Step> = protos
        .iter()
        .enumerate()
        .map(|(i, pr)| Step {
            id: id(i),
            label: pr.label.clone(),
            kind: pr.kind,
            pigment: pr.pigment.clone(),
            concentration_percent: pr.concentration.map(|c| c * 100.0),
            inputs: pr
                .inputs
                .iter()
                .map(|(src, g)| match src {
                    Src::Material(m) => Input {
                        from: m.clone(),
                        source: SourceKind::Material,
                        grams: *g,
                    },
                    Src::Stock(l) => Input {
                        from: l.clone(),
                        source: SourceKind::Stock,
                        grams: *g,
                    },
                    Src::Proto(k) => Input {
                        from: id(*k),
                        source: SourceKind::Step,
                        grams: *g,
                    },
                })
                .collect(),
            fractions: BTreeMap::new(),
            total_grams: pr.inputs.iter().map(|x| x.1).sum(),
            relative_error: BTreeMap::new(),
            feeds: Vec::new(),
            drawn_grams: 0.0,
            recipe: pr.recipe.clone(),
        })
        .collect();
    for i in 0..steps.len() {
        for k in 0..steps[i].inputs.len() {
            let input = steps[i].inputs[k].clone();
            if input.source == SourceKind::Step {
                let src = input.from[1..].parse::<usize>().expect("step id") - 1;
                if !steps[src].feeds.contains(&steps[i].id) {
                    let fed = steps[i].id.clone();
                    steps[src].feeds.push(fed);
                }
                steps[src].drawn_grams += input.grams;
            }
        }
    }

    // Materials and shelf stock, then compositions and errors.
    let mut grams_of: BTreeMap<(SourceKind, String), f64> = BTreeMap::new();
    let mut stock_feeds: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for s in &steps {
        for x in &s.inputs {
            if x.source != SourceKind::Step {
                *grams_of.entry((x.source, x.from.clone())).or_default() += x.grams;
            }
            if x.source == SourceKind::Stock {
                stock_feeds
                    .entry(x.from.clone())
                    .or_default()
                    .push(s.id.clone());
            }
        }
    }
    let mut materials = Vec::new();
    let base_g = grams_of
        .get(&(SourceKind::Material, "base".into()))
        .copied()
        .unwrap_or(0.0);
    materials.push(Material {
        id: "base".into(),
        name: "base silicone (part A)".into(),
        kind: MaterialKind::Base,
        fractions: BTreeMap::new(),
        grams: base_g,
    });
    let cat_g = grams_of
        .get(&(SourceKind::Material, "catalyst".into()))
        .copied()
        .unwrap_or(0.0);
    materials.push(Material {
        id: "catalyst".into(),
        name: "catalyst (part B)".into(),
        kind: MaterialKind::Catalyst,
        fractions: BTreeMap::new(),
        grams: cat_g,
    });
    for p in ladders.keys() {
        let id = format!("master:{p}");
        if let Some(&g) = grams_of.get(&(SourceKind::Material, id.clone())) {
            materials.push(Material {
                id,
                name: format!(
                    "master batch {p} {} %",
                    fmt_sig(rules.master_fraction * 100.0, 4)
                ),
                kind: MaterialKind::MasterBatch,
                fractions: BTreeMap::from([(p.clone(), rules.master_fraction)]),
                grams: g,
            });
        }
    }
    let mut stock_used = Vec::new();
    for s in &req.stock {
        if let Some(&g) = grams_of.get(&(SourceKind::Stock, s.label.clone())) {
            stock_used.push(StockUse {
                label: s.label.clone(),
                fractions: s.fractions.clone(),
                grams_before: s.mass_g,
                grams_taken: g,
                grams_left: s.mass_g - g,
                feeds: stock_feeds.remove(&s.label).unwrap_or_default(),
            });
        }
    }

    let mut plan = Plan {
        version: PLAN_FORMAT_VERSION,
        steps,
        parts: Vec::new(),
        weighings: 0,
        waste_grams: 0.0,
        dropped,
        materials,
        leftovers: Vec::new(),
        stock_used,
        stock_skipped,
        rules: rules.clone(),
    };
    let fractions = accuracy::simulate(&plan, |i, j| plan.steps[i].inputs[j].grams);
    let errors = accuracy::propagate(&plan, rules.balance_accuracy_g);
    for (i, s) in plan.steps.iter_mut().enumerate() {
        s.fractions = fractions[i].clone();
        s.relative_error = errors[i].clone();
    }
    plan.weighings = plan.steps.iter().map(|s| s.inputs.len()).sum();
    for s in &plan.steps {
        if s.kind != StepKind::FinalMix {
            let left = s.total_grams - s.drawn_grams;
            plan.waste_grams += left;
            plan.leftovers.push(Leftover {
                step: s.id.clone(),
                label: s.label.clone(),
                fractions: s.fractions.clone(),
                grams: left,
            });
        }
    }
    for (j, m) in mixes.iter().enumerate() {
        let s = &plan.steps[mix_proto[j]];
        plan.parts.push(Part {
            recipe: req.items[m.item].recipe.name.clone(),
            label: s.label.clone(),
            step: s.id.clone(),
            count: m.count,
            part_mass_g: m.part_mass_g,
            fractions: s.fractions.clone(),
            relative_error: s.relative_error.clone(),
            target_fractions: req.items[m.item].recipe.fractions.clone(),
            thickness_mm: req.items[m.item].recipe.thickness_mm,
        });
    }
    plan
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On the paper's nine Table 2 recipes the search keeps the weighings of the fixed rule
    /// (they are set by the most dilute share of each pigment) and wastes less silicone.
    #[test]
    fn search_beats_fixed_rule_on_table2() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../data/recipes/papas2013-table2.json");
        let recipes = tintlab_model::Recipe::read_many(&path).unwrap();
        let req = PlanRequest::new(&recipes, 300.0, 1);
        let fixed = plan_with(&req, false).unwrap();
        let best = plan_with(&req, true).unwrap();
        println!(
            "fixed rule: {} weighings, {:.2} g waste; optimised: {} weighings, {:.2} g waste",
            fixed.weighings, fixed.waste_grams, best.weighings, best.waste_grams
        );
        assert!(best.weighings <= fixed.weighings);
        assert!(best.waste_grams < fixed.waste_grams - 1.0);
    }
}
