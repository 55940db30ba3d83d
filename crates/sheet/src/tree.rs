//! The drawing of the merged dilution tree on its own landscape page: one row band per pigment
//! (master batch, then its dilutions from the least to the most dilute, left to right), the
//! final mixes in the right-hand column, a box per container and an arrow per transfer labelled
//! with its grams. Base and catalyst feed nearly every box and are left to the weighing table.

use std::collections::BTreeMap;

use tintlab_dilution::{Plan, SourceKind, StepKind};

use crate::canvas::{black, grey, rgb, Canvas};
use crate::protocol::grams;

struct Node {
    id: String,
    lines: Vec<String>,
    col: usize,
    row: f32,
    final_mix: bool,
}

pub(crate) fn draw_tree(c: &mut Canvas, plan: &Plan, fs: f32) {
    c.new_landscape_page();
    let m = c.margin_mm;
    c.text(m, c.y_mm + 5.0, fs + 3.0, "Dilution tree");
    c.text_coloured(
        m + 40.0,
        c.y_mm + 5.0,
        fs - 1.0,
        "boxes: containers (id, label, mass made); arrows: grams transferred; base and catalyst are in the weighing table",
        grey(0.3),
    );
    c.y_mm += 9.0;

    // Column of each node: masters and shelf stock 0, a dilution one right of its deepest source.
    let mut col: BTreeMap<String, usize> = BTreeMap::new();
    let mut pigment_of: BTreeMap<String, String> = BTreeMap::new();
    let mut nodes: Vec<Node> = Vec::new();
    let source_key = |i: &tintlab_dilution::Input| match i.source {
        SourceKind::Step => i.from.clone(),
        _ => format!("{:?}:{}", i.source, i.from),
    };
    for step in &plan.steps {
        for i in &step.inputs {
            if i.source == SourceKind::Step || i.from == "base" || i.from == "catalyst" {
                continue;
            }
            let key = source_key(i);
            if col.contains_key(&key) {
                continue;
            }
            let pig = plan
                .source_fractions(i)
                .and_then(|f| f.keys().next().cloned())
                .unwrap_or_default();
            col.insert(key.clone(), 0);
            pigment_of.insert(key.clone(), pig.clone());
            let frac = plan
                .source_fractions(i)
                .and_then(|f| f.values().next().copied())
                .unwrap_or(0.0);
            let name = match i.source {
                SourceKind::Stock => format!("shelf {}", i.from),
                _ => "master".to_string(),
            };
            nodes.push(Node {
                id: key,
                lines: vec![name, pig.clone(), crate::protocol::percent(frac)],
                col: 0,
                row: 0.0,
                final_mix: false,
            });
        }
        if step.kind == StepKind::FinalMix {
            continue;
        }
        let d = 1 + step
            .inputs
            .iter()
            .filter_map(|i| col.get(&source_key(i)))
            .max()
            .copied()
            .unwrap_or(0);
        col.insert(step.id.clone(), d);
        pigment_of.insert(step.id.clone(), step.pigment.clone().unwrap_or_default());
        nodes.push(Node {
            id: step.id.clone(),
            lines: vec![
                step.id.clone(),
                step.concentration_percent
                    // The pigment is the row's (its master batch is at the left).
                    .map(|p| crate::protocol::percent(p / 100.0))
                    .unwrap_or_else(|| step.label.clone()),
                grams(step.total_grams),
            ],
            col: d,
            row: 0.0,
            final_mix: false,
        });
    }
    let max_col = nodes.iter().map(|n| n.col).max().unwrap_or(0);
    let final_col = max_col + 1;
    // Rows: a band per pigment as tall as its most crowded column.
    let mut bands: BTreeMap<String, BTreeMap<usize, usize>> = BTreeMap::new();
    let mut slot: BTreeMap<String, (String, usize)> = BTreeMap::new();
    for n in &nodes {
        let pig = pigment_of.get(&n.id).cloned().unwrap_or_default();
        let counts = bands.entry(pig.clone()).or_default();
        let k = counts.entry(n.col).or_insert(0);
        slot.insert(n.id.clone(), (pig, *k));
        *k += 1;
    }
    let mut band_start: BTreeMap<String, usize> = BTreeMap::new();
    let mut total_rows = 0;
    for (pig, counts) in &bands {
        band_start.insert(pig.clone(), total_rows);
        total_rows += counts.values().max().copied().unwrap_or(1);
    }
    for n in &mut nodes {
        let (pig, k) = &slot[&n.id];
        n.row = (band_start[pig] + k) as f32;
    }
    let finals: Vec<_> = plan
        .steps
        .iter()
        .filter(|s| s.kind == StepKind::FinalMix)
        .collect();
    let rows_f = total_rows.max(1) as f32;
    for (j, s) in finals.iter().enumerate() {
        let row = if finals.len() > 1 {
            j as f32 * (rows_f - 1.0).max(0.0) / (finals.len() - 1) as f32
        } else {
            0.0
        };
        nodes.push(Node {
            id: s.id.clone(),
            lines: vec![s.id.clone(), s.label.clone(), grams(s.total_grams)],
            col: final_col,
            row,
            final_mix: true,
        });
    }

    let (pw, ph) = c.current_size_mm();
    let avail_w = pw - 2.0 * m;
    let avail_h = ph - m - c.footer_mm - c.y_mm;
    let n_cols = (final_col + 1) as f32;
    let col_w = avail_w / (n_cols + 1.0);
    let rows_needed = rows_f.max(finals.len() as f32 * 1.15);
    let row_h = (avail_h / rows_needed).min(16.0);
    let box_w = col_w * 0.62;
    let box_h = (row_h * 0.78).min(11.0);
    let tfs = (box_h / 0.3528 / 4.0).clamp(3.0, fs - 1.0);
    let fbox_w = col_w * 1.6;
    let final_step = if finals.len() > 1 {
        (avail_h - box_h) / (finals.len() - 1) as f32
    } else {
        0.0
    };
    // Final boxes are taller: their inputs arrive spread over the left edge, one label each.
    let fbox_h = if finals.len() > 1 {
        (final_step * 0.82).min(30.0).max(box_h)
    } else {
        (avail_h * 0.5).min(30.0)
    };
    let top = c.y_mm;
    let pos: BTreeMap<String, (f32, f32)> = nodes
        .iter()
        .map(|n| {
            // The finals column sits a little further right, leaving room for the grams labels.
            let x = m + (n.col as f32 + if n.final_mix { 0.4 } else { 0.0 }) * col_w;
            let y = if n.final_mix {
                let j = finals.iter().position(|s| s.id == n.id).unwrap_or(0) as f32;
                top + j * final_step
            } else {
                top + n.row * row_h
            };
            (n.id.clone(), (x, y))
        })
        .collect();
    // Pigment bands as faint stripes so a ladder reads as one row.
    for (k, pig) in bands.keys().enumerate() {
        let y = top + band_start[pig] as f32 * row_h - (row_h - box_h) / 2.0;
        let h = bands[pig].values().max().copied().unwrap_or(1) as f32 * row_h;
        if k % 2 == 0 {
            c.fill_rect(
                m,
                y,
                final_col as f32 * col_w - (col_w - box_w) / 2.0,
                h,
                grey(0.95),
            );
        }
    }
    // Arrows first, boxes on top.
    for step in &plan.steps {
        let Some(&(tx, ty)) = pos.get(&step.id) else {
            continue;
        };
        let n_in = step
            .inputs
            .iter()
            .filter(|i| pos.contains_key(&source_key(i)))
            .count()
            .max(1);
        let mut k = 0;
        for i in &step.inputs {
            let Some(&(sx, sy)) = pos.get(&source_key(i)) else {
                continue;
            };
            k += 1;
            let x1 = sx + box_w;
            let y1 = sy + box_h / 2.0;
            let final_mix = step.kind == StepKind::FinalMix;
            let y2 = if final_mix {
                ty + fbox_h * k as f32 / (n_in + 1) as f32
            } else {
                ty + box_h / 2.0
            };
            let colour = if final_mix {
                rgb(0.2, 0.3, 0.6)
            } else {
                black()
            };
            c.arrow(x1, y1, tx, y2, if final_mix { 0.35 } else { 0.6 }, colour);
            let label = format!("{:.2} g", i.grams);
            // Ladder labels sit in the gap between boxes: size them to it.
            let gap = (tx - x1 - 0.6).max(1.0);
            let w1 = c.font.width_mm(&label, 1.0);
            let lfs = if final_mix {
                tfs * 0.85
            } else {
                (gap / w1).min(tfs * 0.9)
            };
            let lw = w1 * lfs;
            let (lx, ly) = if final_mix {
                (tx - lw - 2.0, y2 - 0.5)
            } else {
                ((x1 + tx) / 2.0 - lw / 2.0, (y1 + y2) / 2.0 - 0.8)
            };
            c.text(lx, ly, lfs, &label);
        }
    }
    for n in &nodes {
        let (x, y) = pos[&n.id];
        let box_h = if n.final_mix { fbox_h } else { box_h };
        let bw = if n.final_mix { fbox_w } else { box_w };
        if n.final_mix {
            c.fill_rect(x, y, bw, box_h, rgb(0.93, 0.95, 1.0));
        } else {
            c.fill_rect(x, y, bw, box_h, grey(1.0));
        }
        c.rect(
            x,
            y,
            bw,
            box_h,
            if n.final_mix { 1.0 } else { 0.6 },
            black(),
        );
        let w = if n.final_mix { fbox_w } else { box_w };
        // Shrink a box's text to its width rather than cut the label short.
        let mut size = tfs;
        while size > 3.0 && n.lines.iter().any(|l| c.font.width_mm(l, size) > w - 1.4) {
            size -= 0.2;
        }
        let step = size * 0.3528 * 1.25;
        for (k, l) in n.lines.iter().enumerate() {
            let t = c.font.fit(l, size, w - 1.4);
            c.text(x + 0.7, y + 0.6 + step * (k as f32 + 0.8), size, &t);
        }
    }
}
