//! The drawing of the merged dilution tree, laid out by levels on landscape pages so no text is
//! smaller than [`MIN_FONT_PT`] however big the plan:
//!
//! 1. **Ladders**: one band per pigment, its master batch (or shelf container) at the left and
//!    its dilutions from the least to the most dilute, one column per level, a box per
//!    container and an arrow per transfer labelled with its grams. A ladder longer than the
//!    page is wide wraps onto the next line (an elbow arrow leads down to its continuation);
//!    bands that do not fit below go to the next page.
//! 2. **Final mixes**: a block per final mix: each source (ladder container, master batch,
//!    base, catalyst) as a tag with its id, an arrow with the grams into the mix's box. The ids
//!    are the ladder boxes' ids, so a container feeding several parts reads off both pages.
//!
//! Box and label sizes are fixed (they follow the text, not the page), and the layout breaks
//! pages instead of shrinking.

use std::collections::BTreeMap;

use tintlab_dilution::{Input, Plan, SourceKind, StepKind};

use crate::canvas::{black, grey, rgb, Canvas};
use crate::protocol::{grams, percent};

/// The smallest text the tree (and the whole protocol) prints, pt.
pub const MIN_FONT_PT: f32 = 6.0;
/// Text inside the boxes, pt.
const BOX_PT: f32 = 7.0;
/// Grams on the arrows, pt.
const LABEL_PT: f32 = 6.5;
const MM_PER_PT: f32 = 25.4 / 72.0;

fn line_step_mm(pt: f32) -> f32 {
    pt * MM_PER_PT * 1.25
}

struct Node {
    id: String,
    lines: Vec<String>,
    band: String,
    depth: usize,
    slot: usize,
}

/// Where a node landed: page (index among the tree's pages), top-left corner, mm.
#[derive(Clone, Copy)]
struct Placed {
    page: usize,
    x: f32,
    y: f32,
}

fn source_key(i: &Input) -> String {
    match i.source {
        SourceKind::Step => i.from.clone(),
        _ => format!("{:?}:{}", i.source, i.from),
    }
}

/// The ladder nodes: masters and shelf stock at depth 0, each dilution one deeper than its
/// deepest source; slots number the nodes sharing a band and depth.
fn ladder_nodes(plan: &Plan) -> Vec<Node> {
    let mut depth: BTreeMap<String, usize> = BTreeMap::new();
    let mut nodes: Vec<Node> = Vec::new();
    let mut slots: BTreeMap<(String, usize), usize> = BTreeMap::new();
    let mut push = |nodes: &mut Vec<Node>, id: String, lines: Vec<String>, band: String, d| {
        let k = slots.entry((band.clone(), d)).or_insert(0);
        nodes.push(Node {
            id,
            lines,
            band,
            depth: d,
            slot: *k,
        });
        *k += 1;
    };
    for step in &plan.steps {
        for i in &step.inputs {
            if i.source == SourceKind::Step || i.from == "base" || i.from == "catalyst" {
                continue;
            }
            let key = source_key(i);
            if depth.contains_key(&key) {
                continue;
            }
            let (pig, frac) = plan
                .source_fractions(i)
                .and_then(|f| f.iter().next().map(|(k, v)| (k.clone(), *v)))
                .unwrap_or_default();
            depth.insert(key.clone(), 0);
            let name = match i.source {
                SourceKind::Stock => format!("shelf {}", i.from),
                _ => "master".to_string(),
            };
            push(
                &mut nodes,
                key,
                vec![name, pig.clone(), percent(frac)],
                pig,
                0,
            );
        }
        if step.kind == StepKind::FinalMix {
            continue;
        }
        let d = 1 + step
            .inputs
            .iter()
            .filter_map(|i| depth.get(&source_key(i)))
            .max()
            .copied()
            .unwrap_or(0);
        depth.insert(step.id.clone(), d);
        push(
            &mut nodes,
            step.id.clone(),
            vec![
                step.id.clone(),
                step.concentration_percent
                    .map(|p| percent(p / 100.0))
                    .unwrap_or_else(|| step.label.clone()),
                grams(step.total_grams),
            ],
            step.pigment.clone().unwrap_or_default(),
            d,
        );
    }
    nodes
}

fn title(c: &mut Canvas, text: &str, note: &str, fs: f32) {
    let m = c.margin_mm;
    c.text(m, c.y_mm + 5.0, fs + 3.0, text);
    let x = m + c.font.width_mm(text, fs + 3.0) + 6.0;
    let w = c.content_width_mm() - (x - m);
    let note = c.font.fit(note, (fs - 1.0).max(MIN_FONT_PT), w);
    c.text_coloured(
        x,
        c.y_mm + 5.0,
        (fs - 1.0).max(MIN_FONT_PT),
        &note,
        grey(0.3),
    );
    c.y_mm += 9.0;
}

pub(crate) fn draw_tree(c: &mut Canvas, plan: &Plan, fs: f32) {
    draw_ladders(c, plan, fs);
    draw_finals(c, plan, fs);
}

fn draw_ladders(c: &mut Canvas, plan: &Plan, fs: f32) {
    let nodes = ladder_nodes(plan);
    if nodes.is_empty() {
        return;
    }
    let font = c.font;
    let box_w = nodes
        .iter()
        .flat_map(|n| n.lines.iter())
        .map(|l| font.width_mm(l, BOX_PT))
        .fold(14.0_f32, f32::max)
        + 2.0;
    let box_h = 1.2 + 3.0 * line_step_mm(BOX_PT);
    let label_w = plan
        .steps
        .iter()
        .filter(|s| s.kind != StepKind::FinalMix)
        .flat_map(|s| s.inputs.iter())
        .map(|i| font.width_mm(&format!("{:.2} g", i.grams), LABEL_PT))
        .fold(8.0_f32, f32::max);
    let gap_x = label_w + 3.0;
    let col_w = box_w + gap_x;
    let slot_gap = 2.0;
    let group_gap = 6.0;
    let band_gap = 3.0;

    // Lay out first (pages, positions), draw after: arrows need both ends.
    c.new_landscape_page();
    let (pw, _) = c.current_size_mm();
    let m = c.margin_mm;
    let avail_w = pw - 2.0 * m;
    let per_line = (((avail_w + gap_x) / col_w).floor() as usize).max(1);
    let top = m + 9.0;
    let bottom = c.bottom_mm();
    let mut bands: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
    for n in &nodes {
        let e = bands.entry(n.band.as_str()).or_insert((0, 0));
        e.0 = e.0.max(n.depth + 1);
        e.1 = e.1.max(n.slot + 1);
    }
    let mut page = 0;
    let mut y = top;
    // (band, group) -> (page, y of the group's top)
    let mut group_at: BTreeMap<(&str, usize), (usize, f32)> = BTreeMap::new();
    let mut stripes: Vec<(usize, f32, f32)> = Vec::new();
    for (band, &(depths, slots)) in &bands {
        let groups = depths.div_ceil(per_line);
        let group_h = slots as f32 * box_h + (slots - 1) as f32 * slot_gap;
        let band_h = groups as f32 * (group_h + group_gap) - group_gap;
        // Keep a band on one page when it fits on a page at all.
        if y + band_h > bottom && y > top && band_h <= bottom - top {
            page += 1;
            y = top;
        }
        let mut band_top = (page, y);
        for g in 0..groups {
            if y + group_h > bottom && y > top {
                stripes.push((band_top.0, band_top.1, y - group_gap - band_top.1));
                page += 1;
                y = top;
                band_top = (page, y);
            }
            group_at.insert((band, g), (page, y));
            y += group_h + group_gap;
        }
        stripes.push((band_top.0, band_top.1, y - group_gap - band_top.1));
        y += band_gap;
    }
    let pos: BTreeMap<&str, Placed> = nodes
        .iter()
        .map(|n| {
            let (p, gy) = group_at[&(n.band.as_str(), n.depth / per_line)];
            let col = n.depth % per_line;
            (
                n.id.as_str(),
                Placed {
                    page: p,
                    x: m + col as f32 * col_w,
                    y: gy + n.slot as f32 * (box_h + slot_gap),
                },
            )
        })
        .collect();
    let pages = page + 1;

    for p in 0..pages {
        if p > 0 {
            c.new_landscape_page();
        }
        let head = if pages > 1 {
            format!("Dilution tree: ladders ({} of {pages})", p + 1)
        } else {
            "Dilution tree: ladders".to_string()
        };
        c.y_mm = m;
        title(
            c,
            &head,
            "boxes: containers (id, concentration, mass made); arrows: grams transferred; base and catalyst are in the weighing table; final mixes follow",
            fs,
        );
        for (k, &(sp, sy, sh)) in stripes.iter().enumerate() {
            if sp == p && k % 2 == 0 {
                c.fill_rect(m - 1.0, sy - 1.0, avail_w + 2.0, sh + 2.0, grey(0.95));
            }
        }
        // Arrows first (on the target's page), boxes on top.
        for step in plan.steps.iter().filter(|s| s.kind != StepKind::FinalMix) {
            let Some(&t) = pos.get(step.id.as_str()) else {
                continue;
            };
            for i in &step.inputs {
                let key = source_key(i);
                let Some(&s) = pos.get(key.as_str()) else {
                    continue;
                };
                let label = format!("{:.2} g", i.grams);
                if t.page == p && s.page == p {
                    arrow_between(c, s, t, box_w, box_h, gap_x, &label);
                } else if t.page == p {
                    // The source is on an earlier page: a stub naming it.
                    let y = t.y + box_h / 2.0;
                    let x0 = (t.x - gap_x + 0.5).max(2.0);
                    c.arrow(x0, y, t.x, y, 0.6, black());
                    let from = format!("from {} ({label})", i.from);
                    c.text(x0, y - 1.0, LABEL_PT, &from);
                } else if s.page == p {
                    let y = s.y + box_h / 2.0;
                    let x1 = s.x + box_w;
                    c.arrow(x1, y, x1 + gap_x - 0.5, y, 0.6, black());
                    c.text(x1 + 0.5, y - 1.0, LABEL_PT, &format!("to {}", step.id));
                }
            }
        }
        for n in &nodes {
            let at = pos[n.id.as_str()];
            if at.page != p {
                continue;
            }
            c.fill_rect(at.x, at.y, box_w, box_h, grey(1.0));
            c.rect(at.x, at.y, box_w, box_h, 0.6, black());
            let step = line_step_mm(BOX_PT);
            for (k, l) in n.lines.iter().enumerate() {
                c.text(at.x + 1.0, at.y + 0.4 + step * (k as f32 + 0.85), BOX_PT, l);
            }
        }
    }
}

/// A transfer between two ladder boxes on one page: straight when the target is to the right,
/// an elbow through the gap below the source's line when the ladder wrapped.
fn arrow_between(
    c: &mut Canvas,
    s: Placed,
    t: Placed,
    box_w: f32,
    box_h: f32,
    gap_x: f32,
    label: &str,
) {
    let lw = c.font.width_mm(label, LABEL_PT);
    if t.x > s.x {
        let (x1, y1) = (s.x + box_w, s.y + box_h / 2.0);
        let (x2, y2) = (t.x, t.y + box_h / 2.0);
        c.arrow(x1, y1, x2, y2, 0.6, black());
        let lx = (x1 + x2) / 2.0 - lw / 2.0;
        let ly = (y1 + y2) / 2.0 - 0.9;
        c.text(lx, ly, LABEL_PT, label);
    } else {
        // Down from the source's bottom into the gap, left to just before the target's column,
        // down to its middle, then right into it.
        let sx = s.x + box_w / 2.0;
        let y_gap = t.y - 3.0;
        let x_in = t.x - (gap_x / 2.0).min(c.margin_mm - 2.0).max(2.0);
        let ty = t.y + box_h / 2.0;
        let col = rgb(0.25, 0.25, 0.25);
        c.line(sx, s.y + box_h, sx, y_gap, 0.6, col.clone());
        c.line(sx, y_gap, x_in, y_gap, 0.6, col.clone());
        c.line(x_in, y_gap, x_in, ty, 0.6, col.clone());
        c.arrow(x_in, ty, t.x, ty, 0.6, col);
        c.text(sx + 1.0, y_gap - 0.7, LABEL_PT, label);
    }
}

fn draw_finals(c: &mut Canvas, plan: &Plan, fs: f32) {
    let finals: Vec<_> = plan
        .steps
        .iter()
        .filter(|s| s.kind == StepKind::FinalMix)
        .collect();
    if finals.is_empty() {
        return;
    }
    let font = c.font;
    let row_h = line_step_mm(BOX_PT) + 1.6;
    let tag = |i: &Input| -> String {
        match i.source {
            SourceKind::Step => match plan.step(&i.from) {
                Some(s) => match (&s.pigment, s.concentration_percent) {
                    (Some(p), Some(cp)) => format!("{} · {p} {}", s.id, percent(cp / 100.0)),
                    _ => format!("{} · {}", s.id, s.label),
                },
                None => i.from.clone(),
            },
            _ => plan.source_name(i),
        }
    };
    let tag_w = finals
        .iter()
        .flat_map(|s| s.inputs.iter())
        .map(|i| font.width_mm(&tag(i), BOX_PT))
        .fold(20.0_f32, f32::max)
        + 2.0;
    let arrow_w = finals
        .iter()
        .flat_map(|s| s.inputs.iter())
        .map(|i| font.width_mm(&format!("{:.2} g", i.grams), LABEL_PT))
        .fold(8.0_f32, f32::max)
        + 4.0;
    let box_lines = |s: &tintlab_dilution::Step| {
        vec![
            s.id.clone(),
            s.label.clone(),
            format!("total {}", grams(s.total_grams)),
        ]
    };
    let box_w = finals
        .iter()
        .flat_map(|s| box_lines(s))
        .map(|l| font.width_mm(&l, BOX_PT))
        .fold(25.0_f32, f32::max)
        + 2.0;
    let block_w = tag_w + arrow_w + box_w;
    c.new_landscape_page();
    let m = c.margin_mm;
    let avail_w = c.content_width_mm();
    let per_row = (((avail_w + 8.0) / (block_w + 8.0)).floor() as usize).max(1);
    let note =
        "each source (ladder container id, master batch, base, catalyst) with the grams it adds";
    title(c, "Dilution tree: final mixes", note, fs);
    for chunk in finals.chunks(per_row) {
        let heights: Vec<f32> = chunk
            .iter()
            .map(|s| (s.inputs.len() as f32 * row_h).max(3.0 * line_step_mm(BOX_PT) + 1.5))
            .collect();
        let h = heights.iter().copied().fold(0.0, f32::max);
        if c.keep(h + 4.0) {
            title(c, "Dilution tree: final mixes (continued)", note, fs);
        }
        let y0 = c.y_mm;
        for (j, s) in chunk.iter().enumerate() {
            let x0 = m + j as f32 * (block_w + 8.0);
            let bx = x0 + tag_w + arrow_w;
            let bh = heights[j];
            c.fill_rect(bx, y0, box_w, bh, rgb(0.93, 0.95, 1.0));
            c.rect(bx, y0, box_w, bh, 1.0, black());
            for (k, l) in box_lines(s).iter().enumerate() {
                c.text(
                    bx + 1.0,
                    y0 + 0.4 + line_step_mm(BOX_PT) * (k as f32 + 0.85),
                    BOX_PT,
                    l,
                );
            }
            // The inputs' rows centred on the box.
            let top = y0 + (bh - s.inputs.len() as f32 * row_h) / 2.0;
            for (k, i) in s.inputs.iter().enumerate() {
                let ry = top + k as f32 * row_h;
                let mid = ry + row_h / 2.0;
                let silicone = i.from == "base" || i.from == "catalyst";
                let (frame, ink) = if silicone {
                    (grey(0.6), grey(0.35))
                } else {
                    (black(), black())
                };
                c.rect(x0, ry + 0.3, tag_w, row_h - 0.6, 0.4, frame);
                c.text_coloured(
                    x0 + 1.0,
                    mid + BOX_PT * MM_PER_PT * 0.35,
                    BOX_PT,
                    &tag(i),
                    ink,
                );
                let colour = if silicone {
                    grey(0.45)
                } else {
                    rgb(0.2, 0.3, 0.6)
                };
                c.arrow(x0 + tag_w, mid, bx, mid, 0.5, colour);
                let label = format!("{:.2} g", i.grams);
                c.text(x0 + tag_w + 1.5, mid - 0.7, LABEL_PT, &label);
            }
        }
        c.y_mm = y0 + h + 4.0;
    }
}
