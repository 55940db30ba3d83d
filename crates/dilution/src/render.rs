//! A Plan as readable text: summary, the merged dilution tree, the step list with grams, and the
//! final parts with their predicted errors. Every number carries its unit.

use std::collections::BTreeMap;
use std::fmt::Write;

use crate::plan::{Plan, SourceKind, Step, StepKind};

fn pct(f: f64) -> String {
    if f == 0.0 {
        return "0 %".into();
    }
    let digits = (4 - (f * 100.0).abs().log10().floor() as i32).max(1) as usize;
    format!("{:.*} %", digits, f * 100.0)
}

/// The whole plan as text.
pub fn render_text(plan: &Plan) -> String {
    let mut out = String::new();
    let n_parts: u32 = plan.parts.iter().map(|p| p.count).sum();
    let _ = writeln!(
        out,
        "Plan: {} parts from {} final mixes, {} steps, {} weighings, {:.2} g of silicone left over in intermediates",
        n_parts,
        plan.parts.len(),
        plan.steps.len(),
        plan.weighings,
        plan.waste_grams
    );
    out.push_str("\nMaterials to fetch:\n");
    for m in &plan.materials {
        if m.grams > 0.0 {
            let _ = writeln!(out, "  {:<32} {:>10.2} g", m.name, m.grams);
        }
    }
    for s in &plan.stock_used {
        let _ = writeln!(
            out,
            "  shelf {:<26} {:>10.2} g of {:.2} g ({:.2} g left)",
            s.label, s.grams_taken, s.grams_before, s.grams_left
        );
    }
    if !plan.stock_skipped.is_empty() {
        out.push_str("\nShelf stock not used:\n");
        for s in &plan.stock_skipped {
            let _ = writeln!(out, "  {}: {}", s.label, s.reason);
        }
    }
    if !plan.dropped.is_empty() {
        out.push_str("\nDropped pigments (too little to matter):\n");
        for d in &plan.dropped {
            let _ = writeln!(
                out,
                "  {} in {}: {} ({})",
                d.pigment,
                d.recipe,
                pct(d.fraction),
                d.reason
            );
        }
    }
    out.push_str("\nDilution tree (merged; grams drawn on each arrow):\n");
    out.push_str(&render_tree(plan));
    out.push_str("\nSteps in working order:\n");
    for s in &plan.steps {
        render_step(plan, s, &mut out);
    }
    out.push_str(
        "\nFinal parts (predicted composition of the cured part, relative error bound):\n",
    );
    for p in &plan.parts {
        let _ = writeln!(
            out,
            "  {} ({}, {} x {:.1} g)",
            p.label, p.step, p.count, p.part_mass_g
        );
        for (pig, f) in &p.fractions {
            let e = p.relative_error.get(pig).copied().unwrap_or(0.0);
            let _ = writeln!(out, "    {:<8} {:>12}  +- {:.2} %", pig, pct(*f), e * 100.0);
        }
    }
    out
}

fn render_step(plan: &Plan, s: &Step, out: &mut String) {
    let kind = match s.kind {
        StepKind::Dilution => "dilution",
        StepKind::ExactDilution => "exact dilution",
        StepKind::FinalMix => "final mix",
    };
    let _ = writeln!(
        out,
        "  {:<5} {}  [{kind}, {:.2} g]",
        s.id, s.label, s.total_grams
    );
    for x in &s.inputs {
        let _ = writeln!(
            out,
            "          + {:>9.2} g  {}",
            x.grams,
            plan.source_name(x)
        );
    }
    if s.kind != StepKind::FinalMix {
        let e: f64 = s.relative_error.values().copied().fold(0.0, f64::max);
        let _ = writeln!(
            out,
            "          = {}; error +- {:.2} %; {:.2} g drawn, {:.2} g left; feeds {}",
            s.fractions
                .iter()
                .map(|(p, f)| format!("{p} {}", pct(*f)))
                .collect::<Vec<_>>()
                .join(", "),
            e * 100.0,
            s.drawn_grams,
            s.total_grams - s.drawn_grams,
            if s.feeds.is_empty() {
                "nothing".into()
            } else {
                s.feeds.join(", ")
            }
        );
    }
}

/// The dilution DAG drawn as a tree from each master batch or shelf container.
pub fn render_tree(plan: &Plan) -> String {
    let mut out = String::new();
    // Children of every source: (child step index, grams).
    let mut children: BTreeMap<(SourceKind, String), Vec<(usize, f64)>> = BTreeMap::new();
    for (i, s) in plan.steps.iter().enumerate() {
        for x in &s.inputs {
            children
                .entry((x.source, x.from.clone()))
                .or_default()
                .push((i, x.grams));
        }
    }
    let roots: Vec<(SourceKind, String, String)> = plan
        .materials
        .iter()
        .filter(|m| m.id.starts_with("master:"))
        .map(|m| (SourceKind::Material, m.id.clone(), m.name.clone()))
        .chain(plan.stock_used.iter().map(|s| {
            (
                SourceKind::Stock,
                s.label.clone(),
                format!("shelf container {}", s.label),
            )
        }))
        .collect();
    for (kind, id, name) in roots {
        let _ = writeln!(out, "  {name}");
        walk(plan, &children, (kind, id), "  ", &mut out);
    }
    out
}

fn walk(
    plan: &Plan,
    children: &BTreeMap<(SourceKind, String), Vec<(usize, f64)>>,
    key: (SourceKind, String),
    prefix: &str,
    out: &mut String,
) {
    let Some(kids) = children.get(&key) else {
        return;
    };
    for (n, &(i, g)) in kids.iter().enumerate() {
        let last = n + 1 == kids.len();
        let s = &plan.steps[i];
        let (branch, cont) = if last {
            ("└─", "   ")
        } else {
            ("├─", "│  ")
        };
        if s.kind == StepKind::FinalMix {
            let _ = writeln!(out, "{prefix}{branch} {g:.2} g -> {} {}", s.id, s.label);
        } else {
            let _ = writeln!(
                out,
                "{prefix}{branch} {g:.2} g -> {} {} ({:.2} g made)",
                s.id, s.label, s.total_grams
            );
            walk(
                plan,
                children,
                (SourceKind::Step, s.id.clone()),
                &format!("{prefix}{cont}"),
                out,
            );
        }
    }
}
