//! The mixing protocol and the completed record: header (lab, batch, dates, operator and
//! checker lines), materials to fetch with lots and amounts, one row per weighing in working
//! order with target, tolerance and boxes for the reading and initials, a summary per final
//! part (recipe, predicted fractions and errors, curing), and the dilution tree drawing.

use tintlab_dilution::{Plan, Step};

use crate::canvas::{black, grey, rgb, Canvas};
use crate::error::{Result, SheetError};
use crate::font::Font;
use crate::prediction::PartPrediction;
use crate::record::RecordedWeighing;
use crate::template::{Column, ProtocolTemplate};
use crate::tree::{draw_tree, MIN_FONT_PT};
use crate::SheetInfo;

/// Tolerance of one addition, +- g: the balance accuracy the plan's error propagation assumes
/// (`Rules::balance_accuracy_g`), so a reading within it keeps the predicted errors valid.
pub fn tolerance_g(plan: &Plan) -> f64 {
    plan.rules.balance_accuracy_g
}

/// Grams with the two decimals a 0.01 g balance shows.
pub(crate) fn grams(x: f64) -> String {
    format!("{x:.2} g")
}

/// A percentage with enough significant digits for trace pigments (0.00012 %).
pub(crate) fn percent(fraction: f64) -> String {
    let p = fraction * 100.0;
    if p == 0.0 {
        return "0 %".into();
    }
    let digits = (3 - p.abs().log10().floor() as i32).clamp(1, 8) as usize;
    format!("{p:.digits$} %")
}

struct Row<'a> {
    step: &'a Step,
    input: usize,
    first_of_step: bool,
    add: String,
    target_g: f64,
    recorded: Option<&'a RecordedWeighing>,
}

fn rows<'a>(plan: &'a Plan, recorded: &'a [RecordedWeighing]) -> Vec<Row<'a>> {
    let mut out = Vec::with_capacity(plan.weighings);
    for step in &plan.steps {
        for (i, input) in step.inputs.iter().enumerate() {
            out.push(Row {
                step,
                input: i,
                first_of_step: i == 0,
                add: plan.source_name(input),
                target_g: input.grams,
                // The last recording wins: a re-weighed addition replaces the first reading.
                recorded: recorded
                    .iter()
                    .rev()
                    .find(|w| w.step == step.id && w.input == i),
            });
        }
    }
    out
}

fn kind_word(step: &Step) -> &'static str {
    match step.kind {
        tintlab_dilution::StepKind::Dilution => "dilution",
        tintlab_dilution::StepKind::ExactDilution => "exact dilution",
        tintlab_dilution::StepKind::FinalMix => "final mix",
    }
}

/// The protocol to work from.
pub fn render_protocol(plan: &Plan, tpl: &ProtocolTemplate, info: &SheetInfo) -> Result<Vec<u8>> {
    render(plan, tpl, info, None)
}

/// The completed record: the protocol filled in from `recorded`.
pub fn render_record(
    plan: &Plan,
    tpl: &ProtocolTemplate,
    info: &SheetInfo,
    recorded: &[RecordedWeighing],
) -> Result<Vec<u8>> {
    render(plan, tpl, info, Some(recorded))
}

fn render(
    plan: &Plan,
    tpl: &ProtocolTemplate,
    info: &SheetInfo,
    recorded: Option<&[RecordedWeighing]>,
) -> Result<Vec<u8>> {
    if plan.steps.is_empty() {
        return Err(SheetError::EmptyPlan);
    }
    let font = Font::embedded()?;
    let paper = info.paper.unwrap_or_else(|| tpl.paper());
    let table = if recorded.is_some() {
        &tpl.record
    } else {
        &tpl.protocol
    };
    let title = format!("{} – batch {}", table.title, info.batch);
    let mut c = Canvas::new(&title, &font, paper, tpl.page.margin_mm);
    let fs = tpl.page.font_size_pt;

    header(&mut c, plan, tpl, info, &table.title, fs);
    if let Some(rec) = recorded {
        record_summary(&mut c, plan, rec, fs);
    }
    materials(&mut c, plan, info, fs);
    weighings(&mut c, plan, &table.columns, recorded, fs)?;
    parts(&mut c, plan, tpl, info, fs);
    draw_tree(&mut c, plan, fs);
    let footer = format!("{} · {} · batch {}", tpl.lab.name, table.title, info.batch);
    Ok(c.finish(&footer, fs - 1.0))
}

fn line_h(fs: f32) -> f32 {
    fs * 0.3528 * 1.45
}

fn header(
    c: &mut Canvas,
    plan: &Plan,
    tpl: &ProtocolTemplate,
    info: &SheetInfo,
    title: &str,
    fs: f32,
) {
    let m = c.margin_mm;
    let w = c.content_width_mm();
    let mut x = m;
    let mut logo_bottom = 0.0_f32;
    if let Some(img) = &tpl.lab.logo_image {
        // Keep the aspect ratio: the template's height unless that makes it too wide.
        let w_mm = (tpl.lab.logo_height_mm * img.aspect()).min(tpl.lab.logo_max_width_mm);
        let h_mm = c.image(img, m, c.y_mm, w_mm);
        x = m + w_mm + 3.0;
        logo_bottom = c.y_mm + h_mm + 2.0;
    } else if !tpl.lab.logo_text.is_empty() {
        c.rect(m, c.y_mm, 14.0, 14.0, 1.2, black());
        let y = c.y_mm + 9.5;
        c.text_centre(m + 7.0, y, fs + 5.0, &tpl.lab.logo_text);
        x = m + 17.0;
    }
    let y0 = c.y_mm;
    c.text(x, y0 + 5.0, fs + 6.0, title);
    c.text(x, y0 + 10.0, fs + 1.0, &tpl.lab.name);
    c.text(x, y0 + 14.0, fs, &tpl.lab.address);
    c.text_right(m + w, y0 + 5.0, fs + 4.0, &format!("Batch {}", info.batch));
    // A logo taller than the title block pushes the fields down below it.
    c.y_mm = (y0 + 19.0).max(logo_bottom);
    // Header fields as label: value pairs, wrapped over as many lines as needed.
    let mut items = Vec::new();
    for f in &tpl.header.fields {
        let (k, v) = match f.get_ref().as_str() {
            "batch" => ("Batch", info.batch.clone()),
            "plan_date" => ("Plan date", info.plan_date.clone()),
            "printed" => ("Printed", info.printed.clone()),
            "weighings" => ("Weighings", plan.weighings.to_string()),
            "parts" => ("Final mixes", plan.parts.len().to_string()),
            "waste" => ("Surplus made", grams(plan.waste_grams)),
            "balance" => (
                "Balance accuracy",
                format!("± {}", grams(plan.rules.balance_accuracy_g)),
            ),
            _ => continue,
        };
        items.push(format!("{k}: {v}"));
    }
    for line in c.font.wrap(&items.join("     "), fs, w) {
        c.text(m, c.y_mm, fs, &line);
        c.y_mm += line_h(fs);
    }
    c.y_mm += 3.0;
    let half = w / 2.0;
    for (i, who) in ["Operator", "Checker"].iter().enumerate() {
        let x0 = m + i as f32 * half;
        c.text(x0, c.y_mm + 4.0, fs, &format!("{who}:"));
        c.line(
            x0 + 16.0,
            c.y_mm + 4.5,
            x0 + half - 38.0,
            c.y_mm + 4.5,
            0.5,
            black(),
        );
        c.text(x0 + half - 36.0, c.y_mm + 4.0, fs, "Date / sign:");
        c.line(
            x0 + half - 17.0,
            c.y_mm + 4.5,
            x0 + half - 3.0,
            c.y_mm + 4.5,
            0.5,
            black(),
        );
    }
    c.y_mm += 10.0;
}

fn section(c: &mut Canvas, title: &str, fs: f32, first_block_mm: f32) {
    c.keep(7.0 + first_block_mm);
    c.text(c.margin_mm, c.y_mm + 4.0, fs + 2.5, title);
    c.line(
        c.margin_mm,
        c.y_mm + 5.5,
        c.margin_mm + c.content_width_mm(),
        c.y_mm + 5.5,
        0.8,
        black(),
    );
    c.y_mm += 8.0;
}

fn record_summary(c: &mut Canvas, plan: &Plan, rec: &[RecordedWeighing], fs: f32) {
    let all = rows(plan, rec);
    let done = all.iter().filter(|r| r.recorded.is_some()).count();
    let tol = tolerance_g(plan);
    let dev = all
        .iter()
        .filter(|r| {
            r.recorded
                .is_some_and(|w| (w.actual_g - r.target_g).abs() > tol)
        })
        .count();
    let reopt = rec.iter().filter(|w| w.reoptimised).count();
    let text = format!(
        "Recorded: {done} of {} weighings. Outside ± {}: {dev}. Re-optimisations: {reopt}.{}",
        all.len(),
        grams(tol),
        if done < all.len() {
            " Rows marked NOT RECORDED were not weighed."
        } else {
            ""
        }
    );
    for line in c.font.wrap(&text, fs + 0.5, c.content_width_mm()) {
        c.text(c.margin_mm, c.y_mm + 3.0, fs + 0.5, &line);
        c.y_mm += line_h(fs + 0.5);
    }
    c.y_mm += 3.0;
}

fn materials(c: &mut Canvas, plan: &Plan, info: &SheetInfo, fs: f32) {
    let rh = 6.5;
    section(c, "Materials to fetch", fs, 2.0 * rh);
    let m = c.margin_mm;
    let cols = [
        (m, "Material"),
        (m + 70.0, "Lot / container"),
        (m + 160.0, "Amount"),
    ];
    let head = |c: &mut Canvas| {
        for (x, t) in cols {
            c.text(x + 1.0, c.y_mm + 4.0, fs, t);
        }
        c.line(m, c.y_mm + 5.5, m + 182.0, c.y_mm + 5.5, 0.5, black());
        c.y_mm += rh;
    };
    head(c);
    for mat in &plan.materials {
        if c.keep(rh) {
            head(c);
        }
        let y = c.y_mm + 4.5;
        c.text(m + 1.0, y, fs, &c.font.fit(&mat.name, fs, 68.0));
        match info.lots.get(&mat.id).filter(|l| !l.is_empty()) {
            Some(lots) => {
                let t = c.font.fit(&lots.join(", "), fs, 86.0);
                c.text(m + 71.0, y, fs, &t);
            }
            None => {
                c.text(m + 71.0, y, fs - 1.0, "lot:");
                c.line(m + 77.0, y + 0.5, m + 150.0, y + 0.5, 0.4, grey(0.3));
            }
        }
        c.text_right(m + 182.0 - 1.0, y, fs, &grams(mat.grams));
        c.line(m, c.y_mm + rh, m + 182.0, c.y_mm + rh, 0.2, grey(0.6));
        c.y_mm += rh;
    }
    for su in &plan.stock_used {
        if c.keep(rh) {
            head(c);
        }
        let y = c.y_mm + 4.5;
        c.text(m + 1.0, y, fs, &format!("shelf container {}", su.label));
        c.text(m + 71.0, y, fs, &su.label);
        c.text_right(m + 181.0, y, fs, &grams(su.grams_taken));
        c.y_mm += rh;
    }
    if let Some(note) = &info.lots_note {
        c.y_mm += 1.0;
        for line in c.font.wrap(note, fs - 1.0, c.content_width_mm()) {
            c.text(m, c.y_mm + 3.0, fs - 1.0, &line);
            c.y_mm += line_h(fs - 1.0);
        }
    }
    c.y_mm += 4.0;
}

// One table cell: the canvas, where the cell is (column, x, row top and height) and what goes
// in it (row, plan, font size) are each plain values; a struct for them would only be unpacked.
#[allow(clippy::too_many_arguments)]
fn cell(
    c: &mut Canvas,
    col: &Column,
    x: f32,
    y_top: f32,
    rh: f32,
    row: &Row,
    plan: &Plan,
    fs: f32,
) {
    let w = col.width_mm;
    let base = y_top + rh * 0.5 + fs * 0.3528 * 0.35;
    let tol = tolerance_g(plan);
    // Shrink a cell's text (down to 75 %) before cutting it with an ellipsis.
    let left = |c: &mut Canvas, t: &str| {
        let mut size = fs;
        while size - 0.25 >= (fs * 0.75).max(MIN_FONT_PT) && c.font.width_mm(t, size) > w - 2.0 {
            size -= 0.25;
        }
        let t = c.font.fit(t, size, w - 2.0);
        c.text(x + 1.0, base, size, &t);
    };
    match col.field.get_ref().as_str() {
        "step" if row.first_of_step => left(c, &row.step.id),
        "step" => {}
        "container" => {
            if row.first_of_step {
                // The label is copied onto the container: shrink it rather than cut it.
                let mut size = fs;
                while size - 0.25 >= (fs * 0.7).max(MIN_FONT_PT)
                    && c.font.width_mm(&row.step.label, size) > w - 2.0
                {
                    size -= 0.25;
                }
                let t = c.font.fit(&row.step.label, size, w - 2.0);
                c.text(x + 1.0, base, size, &t);
            } else if row.input == 1 {
                let t = format!("{}, {}", kind_word(row.step), grams(row.step.total_grams));
                let t = c.font.fit(&t, fs - 1.5, w - 2.0);
                c.text_coloured(x + 1.0, base, fs - 1.5, &t, grey(0.35));
            }
        }
        "add" => left(c, &row.add),
        "target_g" => c.text_right(x + w - 1.0, base, fs, &grams(row.target_g)),
        "tolerance_g" => c.text_right(x + w - 1.0, base, fs, &format!("± {tol:.2} g")),
        "actual_g" => match row.recorded {
            Some(r) => c.text_right(x + w - 1.0, base, fs, &grams(r.actual_g)),
            None => {
                c.rect(x + 1.0, y_top + 0.8, w - 2.0, rh - 1.6, 0.6, black());
                c.text_coloured(x + w - 3.5, base, fs - 1.0, "g", grey(0.4));
            }
        },
        "initials" => match row.recorded {
            Some(r) => left(c, &r.operator),
            None => c.rect(x + 1.0, y_top + 0.8, w - 2.0, rh - 1.6, 0.6, black()),
        },
        "operator" => {
            if let Some(r) = row.recorded {
                left(c, &r.operator)
            }
        }
        "time" => {
            if let Some(r) = row.recorded {
                // Show the time of day of an ISO timestamp; anything else as given.
                let t = r
                    .time
                    .split(['T', ' '])
                    .nth(1)
                    .map(|t| t.chars().take(5).collect())
                    .unwrap_or_else(|| r.time.clone());
                left(c, &t)
            }
        }
        "deviation" => match row.recorded {
            None => c.text_coloured(x + 1.0, base, fs - 0.5, "NOT RECORDED", rgb(0.7, 0.0, 0.0)),
            Some(r) => {
                let d = r.actual_g - row.target_g;
                let mut parts = Vec::new();
                if d.abs() > tol {
                    parts.push(format!(
                        "{} {:+.2} g",
                        if d > 0.0 { "OVER" } else { "UNDER" },
                        d
                    ));
                }
                if r.reoptimised {
                    parts.push("re-optimised".into());
                }
                if let Some(n) = &r.note {
                    parts.push(n.clone());
                }
                let flagged = !parts.is_empty();
                let t = if flagged {
                    parts.join("; ")
                } else {
                    "ok".into()
                };
                let t = c.font.fit(&t, fs - 1.0, w - 2.0);
                let col = if flagged {
                    rgb(0.7, 0.0, 0.0)
                } else {
                    grey(0.3)
                };
                c.text_coloured(x + 1.0, base, fs - 1.0, &t, col);
            }
        },
        _ => {}
    }
}

fn weighings(
    c: &mut Canvas,
    plan: &Plan,
    cols: &[Column],
    recorded: Option<&[RecordedWeighing]>,
    fs: f32,
) -> Result<()> {
    let total_w: f32 = cols.iter().map(|k| k.width_mm).sum();
    if total_w > c.content_width_mm() + 0.5 {
        return Err(SheetError::Layout(format!(
            "the table columns are {total_w:.1} mm wide, the page leaves {:.1} mm: narrow the columns' width_mm in the template",
            c.content_width_mm()
        )));
    }
    let rh = if recorded.is_some() { 6.0 } else { 7.5 };
    let hh = 6.0;
    let all = rows(plan, recorded.unwrap_or(&[]));
    section(c, "Weighings in working order", fs, hh + 2.0 * rh);
    let m = c.margin_mm;
    let head = |c: &mut Canvas| {
        let mut x = m;
        c.fill_rect(m, c.y_mm, total_w, hh, grey(0.88));
        for col in cols {
            let numeric = matches!(
                col.field.get_ref().as_str(),
                "target_g" | "tolerance_g" | "actual_g"
            );
            let t = c.font.fit(&col.title, fs, col.width_mm - 2.0);
            if numeric {
                c.text_right(x + col.width_mm - 1.0, c.y_mm + 4.2, fs, &t);
            } else {
                c.text(x + 1.0, c.y_mm + 4.2, fs, &t);
            }
            x += col.width_mm;
        }
        c.line(m, c.y_mm + hh, m + total_w, c.y_mm + hh, 0.8, black());
        c.y_mm += hh;
    };
    head(c);
    let capacity = c.bottom_mm() - c.margin_mm - hh;
    let mut i = 0;
    while i < all.len() {
        let row = &all[i];
        if row.first_of_step {
            // Keep a step's additions on one page when they fit on a page at all.
            let n = row.step.inputs.len() as f32;
            let need = (n * rh).min(capacity);
            if c.keep(need.max(rh)) {
                head(c);
            }
        } else if c.keep(rh) {
            head(c);
        }
        let y = c.y_mm;
        if i % 2 == 1 {
            c.fill_rect(m, y, total_w, rh, grey(0.965));
        }
        let mut x = m;
        for col in cols {
            cell(c, col, x, y, rh, row, plan, fs);
            x += col.width_mm;
        }
        let last_of_step = all.get(i + 1).is_none_or(|r| r.first_of_step);
        let (t, g) = if last_of_step {
            (0.9, black())
        } else {
            (0.2, grey(0.6))
        };
        c.line(m, y + rh, m + total_w, y + rh, t, g);
        c.y_mm += rh;
        i += 1;
    }
    c.y_mm += 5.0;
    Ok(())
}

fn parts(c: &mut Canvas, plan: &Plan, tpl: &ProtocolTemplate, info: &SheetInfo, fs: f32) {
    let m = c.margin_mm;
    let lh = line_h(fs);
    section(c, "Final parts", fs, 30.0);
    let intro = match &info.predictions {
        Some(p) => format!(
            "Predicted appearance of each part from the composition this plan delivers ({}): the swatch is its sRGB colour (clipped to the sRGB gamut where marked), printed colours vary with printer and paper, so compare against the CIELab values. Translucency: transport mean free path 1/σ′ₜ per band, mm (longer: more translucent).",
            p.source
        ),
        None => format!(
            "Predicted colour swatch: not printed. {}",
            info.prediction_note.as_deref().unwrap_or(
                "No pigment set was given to predict the parts' appearance (pass --pigments SET.json, or --db LAB with a stored pigment set)."
            )
        ),
    };
    for line in c.font.wrap(&intro, fs - 0.5, c.content_width_mm()) {
        c.text_coloured(m, c.y_mm + 3.0, fs - 0.5, &line, grey(0.3));
        c.y_mm += lh;
    }
    c.y_mm += 2.0;
    for part in &plan.parts {
        let step = plan.step(&part.step);
        let catalyst_g = step
            .and_then(|s| s.inputs.iter().find(|i| i.from == "catalyst"))
            .map(|i| i.grams)
            .unwrap_or(0.0);
        let pigments: Vec<_> = part.target_fractions.keys().collect();
        let prediction = info
            .predictions
            .as_ref()
            .and_then(|p| p.parts.get(&part.step));
        let swatch_h = if prediction.is_some() {
            SWATCH_H_MM + 3.0
        } else {
            0.0
        };
        let block = 13.0 + (pigments.len() as f32 + 1.0) * lh + 3.0 * lh + swatch_h;
        c.keep(block);
        let y = c.y_mm;
        c.text(
            m,
            y + 4.0,
            fs + 1.5,
            &format!("{} ({})", part.recipe, part.step),
        );
        c.text_right(
            m + c.content_width_mm(),
            y + 4.0,
            fs,
            &format!(
                "{} × {} part, container “{}”",
                part.count,
                grams(part.part_mass_g),
                part.label
            ),
        );
        c.y_mm += 7.0;
        let xs = [m + 2.0, m + 70.0, m + 105.0, m + 140.0];
        c.text(xs[0], c.y_mm + 3.0, fs - 0.5, "Pigment");
        for (x, t) in xs[1..]
            .iter()
            .zip(["Recipe", "Predicted", "Rel. error (±)"])
        {
            c.text_right(*x + 30.0, c.y_mm + 3.0, fs - 0.5, t);
        }
        c.line(m, c.y_mm + 4.2, m + 175.0, c.y_mm + 4.2, 0.3, grey(0.4));
        c.y_mm += lh + 0.8;
        for p in pigments {
            let target = part.target_fractions.get(p).copied().unwrap_or(0.0);
            let pred = part.fractions.get(p).copied();
            let err = part.relative_error.get(p).copied();
            let yy = c.y_mm + 3.0;
            let dropped = plan
                .dropped
                .iter()
                .any(|d| &d.pigment == p && d.recipe == part.recipe);
            c.text(xs[0], yy, fs, p);
            c.text_right(xs[1] + 30.0, yy, fs, &percent(target));
            c.text_right(
                xs[2] + 30.0,
                yy,
                fs,
                &pred.map(percent).unwrap_or_else(|| "dropped".into()),
            );
            c.text_right(
                xs[3] + 30.0,
                yy,
                fs,
                &err.map(|e| format!("{:.2} %", e * 100.0))
                    .unwrap_or_else(|| "–".into()),
            );
            if dropped {
                c.text_coloured(
                    xs[3] + 33.0,
                    yy,
                    fs - 1.0,
                    "below drop threshold",
                    grey(0.35),
                );
            }
            c.y_mm += lh;
        }
        if let Some(p) = prediction {
            swatch(c, p, fs);
        }
        let cure = format!(
            "Curing: catalyst {} (ratio 1 : {:.0} to part A). {} {}",
            grams(catalyst_g),
            1.0 / plan.rules.catalyst_ratio,
            tpl.curing.catalyst,
            tpl.curing.time
        );
        for line in c.font.wrap(&cure, fs - 0.5, c.content_width_mm() - 4.0) {
            c.text(m + 2.0, c.y_mm + 3.0, fs - 0.5, &line);
            c.y_mm += lh;
        }
        c.line(
            m,
            c.y_mm + 1.5,
            m + c.content_width_mm(),
            c.y_mm + 1.5,
            0.3,
            grey(0.6),
        );
        c.y_mm += 4.0;
    }
}

/// Size of a part's colour swatch, mm.
pub const SWATCH_W_MM: f32 = 24.0;
pub const SWATCH_H_MM: f32 = 12.0;

/// The predicted colour as a filled box with a thin frame, CIELab and the mean free paths
/// beside it.
fn swatch(c: &mut Canvas, p: &PartPrediction, fs: f32) {
    let x = c.margin_mm + 2.0;
    let y = c.y_mm + 1.0;
    let [r, g, b] = p.srgb_u8.map(|v| v as f32 / 255.0);
    c.fill_rect(x, y, SWATCH_W_MM, SWATCH_H_MM, rgb(r, g, b));
    c.rect(x, y, SWATCH_W_MM, SWATCH_H_MM, 0.4, grey(0.3));
    let tx = x + SWATCH_W_MM + 3.0;
    let lh = line_h(fs);
    let [l, a, bb] = p.lab;
    let d = p
        .thickness_mm
        .map_or("semi-infinite".to_string(), |d| format!("{d} mm thick"));
    c.text(
        tx,
        y + 3.2,
        fs,
        &format!("Predicted L* {l:.1}   a* {a:.1}   b* {bb:.1}   ({d})"),
    );
    let hex = format!(
        "sRGB #{:02x}{:02x}{:02x}{}",
        p.srgb_u8[0],
        p.srgb_u8[1],
        p.srgb_u8[2],
        if p.in_srgb_gamut {
            ""
        } else {
            ", outside the sRGB gamut: swatch clipped"
        }
    );
    c.text_coloured(tx, y + 3.2 + lh, fs - 0.5, &hex, grey(0.3));
    let mfp: Vec<String> = p
        .mean_free_path_mm
        .iter()
        .map(|(band, mm)| format!("{band} {mm:.2} mm"))
        .collect();
    c.text(
        tx,
        y + 3.2 + 2.0 * lh,
        fs - 0.5,
        &format!("Mean free path 1/σ′ₜ: {}", mfp.join(", ")),
    );
    c.y_mm += SWATCH_H_MM + 3.0;
}
