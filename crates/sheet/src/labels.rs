//! Container labels: one per container the plan makes (dilutions and final mixes), on a label
//! sheet laid out by a template, each with its id, contents, concentration, mass, date, maker
//! and a QR code of the id that the bench scans.

use qrcode::{Color as QrColor, EcLevel, QrCode};
use tintlab_dilution::{Plan, Step};

use crate::canvas::{black, grey, Canvas};
use crate::error::{Result, SheetError};
use crate::font::Font;
use crate::protocol::{grams, percent};
use crate::template::LabelTemplate;
use crate::SheetInfo;

/// The id encoded in the label of `step`'s container (its QR code); the label prints the whole
/// container label ([`Step::container_label`]), which starts with it.
pub fn label_id(batch: &str, step: &Step) -> String {
    step.label_id(batch)
}

fn concentration(step: &Step) -> String {
    match step.concentration_percent {
        Some(p) => format!(
            "{} {}",
            step.pigment.clone().unwrap_or_default(),
            percent(p / 100.0)
        ),
        None => step
            .fractions
            .iter()
            .map(|(k, v)| format!("{k} {}", percent(*v)))
            .collect::<Vec<_>>()
            .join(", "),
    }
}

fn draw_qr(c: &mut Canvas, text: &str, x: f32, y: f32, size: f32) -> Result<()> {
    let code = QrCode::with_error_correction_level(text.as_bytes(), EcLevel::M)
        .map_err(|_| SheetError::Qr(text.into()))?;
    let n = code.width();
    // A quiet zone of 2 modules on each side (enough for phone and bench scanners at this size).
    let module = size / (n as f32 + 4.0);
    let colours = code.to_colors();
    for r in 0..n {
        // Merge runs of dark modules into one rectangle per row run: fewer drawing ops.
        let mut cidx = 0;
        while cidx < n {
            if colours[r * n + cidx] == QrColor::Dark {
                let start = cidx;
                while cidx < n && colours[r * n + cidx] == QrColor::Dark {
                    cidx += 1;
                }
                let xx = x + (start as f32 + 2.0) * module;
                let yy = y + (r as f32 + 2.0) * module;
                c.fill_rect(
                    xx,
                    yy,
                    (cidx - start) as f32 * module + 0.01,
                    module + 0.01,
                    black(),
                );
            } else {
                cidx += 1;
            }
        }
    }
    Ok(())
}

/// A sheet (or sheets) of labels, one per step of `plan`.
pub fn render_labels(plan: &Plan, tpl: &LabelTemplate, info: &SheetInfo) -> Result<Vec<u8>> {
    if plan.steps.is_empty() {
        return Err(SheetError::EmptyPlan);
    }
    let font = Font::embedded()?;
    let mut c = Canvas::new(
        &format!("Labels – batch {}", info.batch),
        &font,
        tpl.paper(),
        0.0,
    );
    let per_page = (tpl.columns * tpl.rows) as usize;
    let fs = tpl.font_size_pt;
    let lh = fs * 0.3528 * 1.35;
    for (k, step) in plan.steps.iter().enumerate() {
        if k > 0 && k % per_page == 0 {
            c.new_page();
        }
        let slot = k % per_page;
        let (col, row) = ((slot as u32) % tpl.columns, (slot as u32) / tpl.columns);
        let x = tpl.left_mm + col as f32 * (tpl.label_width_mm + tpl.gap_x_mm);
        let y = tpl.top_mm + row as f32 * (tpl.label_height_mm + tpl.gap_y_mm);
        if tpl.outline {
            c.rect(
                x,
                y,
                tpl.label_width_mm,
                tpl.label_height_mm,
                0.3,
                grey(0.6),
            );
        }
        let id = label_id(&info.batch, step);
        let qr = tpl.qr_size_mm.min(tpl.label_height_mm - 2.0);
        draw_qr(
            &mut c,
            &id,
            x + 1.0,
            y + (tpl.label_height_mm - qr) / 2.0,
            qr,
        )?;
        let tx = x + qr + 3.0;
        let tw = tpl.label_width_mm - qr - 5.0;
        let mut ty = y + 2.5 + lh;
        for f in &tpl.fields {
            let (size, text) = match f.get_ref().as_str() {
                "label_id" => (fs + 2.0, step.container_label(&info.batch)),
                "contents" => (
                    fs + 0.5,
                    match &step.pigment {
                        Some(p) => format!("{p} dilution in base (part A)"),
                        None => format!("{} (final mix)", step.label),
                    },
                ),
                "concentration" => (fs, concentration(step)),
                "mass" => (fs, format!("mass {}", grams(step.total_grams))),
                "date" => (fs, format!("made {}", info.printed)),
                "maker" => (
                    fs,
                    if info.maker.is_empty() {
                        "by ____________".into()
                    } else {
                        format!("by {}", info.maker)
                    },
                ),
                "batch" => (fs, format!("batch {}", info.batch)),
                "step" => (fs, format!("step {}", step.id)),
                _ => continue,
            };
            // The container label is printed whole (wrapped), as the lab database has it.
            let lines = if f.get_ref() == "label_id" {
                c.font.wrap(&text, size, tw)
            } else {
                vec![text]
            };
            for line in lines {
                if ty > y + tpl.label_height_mm - 1.0 {
                    break;
                }
                let t = c.font.fit(&line, size, tw);
                c.text(tx, ty, size, &t);
                ty += lh * size / fs;
            }
        }
    }
    Ok(c.finish("", 0.1))
}
