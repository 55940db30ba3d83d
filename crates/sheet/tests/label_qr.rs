//! The labels' QR codes read back as a scanner would: the label PDF rendered by poppler's
//! `pdftoppm` (not by tintlab), every QR code on the page found and decoded by `rqrr` (an
//! independent decoder), and each one must sit on the label of the container it names, with that
//! container's id (the id printed on the label, [`label_id`]).

use std::path::PathBuf;
use std::process::Command;

use tintlab_dilution::{plan, Plan, PlanRequest};
use tintlab_model::Recipe;
use tintlab_sheet::*;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The paper's Table 2 recipes planned at 300 g per part: a real multi-page plan.
fn table2_plan() -> Plan {
    let recipes =
        Recipe::read_many(&repo().join("data/recipes/papas2013-table2.json")).expect("recipes");
    plan(&PlanRequest::new(&recipes, 300.0, 1)).expect("plan")
}

/// Page `page` (1-based) of `pdf` rendered at `dpi` in grey: (width, height, luma).
fn render_grey(pdf: &[u8], page: usize, dpi: u32, name: &str) -> (usize, usize, Vec<u8>) {
    let dir = std::env::temp_dir().join(format!("tintlab-label-qr-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("labels.pdf");
    std::fs::write(&path, pdf).unwrap();
    let stem = dir.join(format!("p{page}"));
    let out = Command::new("pdftoppm")
        .args(["-png", "-gray", "-r", &dpi.to_string(), "-singlefile"])
        .args(["-f", &page.to_string(), "-l", &page.to_string()])
        .arg(&path)
        .arg(&stem)
        .output()
        .expect("pdftoppm (poppler-utils) must be installed: apt-get install poppler-utils");
    assert!(
        out.status.success(),
        "pdftoppm failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let file = std::fs::File::open(stem.with_extension("png")).unwrap();
    let mut dec = png::Decoder::new(std::io::BufReader::new(file));
    dec.set_transformations(png::Transformations::normalize_to_color8());
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    let ch = match info.color_type {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        t => panic!("unexpected pdftoppm colour type {t:?}"),
    };
    let luma = buf.chunks_exact(ch).map(|p| p[0]).collect();
    std::fs::remove_dir_all(&dir).ok();
    (info.width as usize, info.height as usize, luma)
}

/// Every QR code inside the rectangle (x0, y0, width, height, mm from the top-left) of the page,
/// decoded, as a scanner aimed at that one label reads it (the decoder is given that label only:
/// given the whole sheet it pairs finder patterns of neighbouring labels into codes that are not
/// there).
fn decode_label(img: &(usize, usize, Vec<u8>), dpi: u32, rect: [f32; 4]) -> Vec<String> {
    let (w, h, luma) = img;
    let px = |mm: f32| (mm * dpi as f32 / 25.4).round().max(0.0) as usize;
    let (x0, y0) = (px(rect[0]).min(*w), px(rect[1]).min(*h));
    let (x1, y1) = (px(rect[0] + rect[2]).min(*w), px(rect[1] + rect[3]).min(*h));
    let mut prepared = rqrr::PreparedImage::prepare_from_greyscale(x1 - x0, y1 - y0, |x, y| {
        luma[(y0 + y) * w + x0 + x]
    });
    prepared
        .detect_grids()
        .into_iter()
        .map(|g| match g.decode() {
            Ok((_, text)) => text,
            Err(e) => format!("UNDECODABLE ({e:?})"),
        })
        .collect()
}

/// The labels of `pages` (1-based) of `plan`'s label sheets.
fn check_labels(plan: &Plan, tpl: &LabelTemplate, batch: &str, name: &str, pages: &[usize]) {
    let info = SheetInfo {
        batch: batch.into(),
        plan_date: "2026-12-13".into(),
        printed: "2026-12-14".into(),
        ..Default::default()
    };
    let pdf = render_labels(plan, tpl, &info).unwrap();
    let per_page = (tpl.columns * tpl.rows) as usize;
    // 150 dpi: a 26 mm code of 25 modules has 6 pixels per module, what a bench scanner or a
    // phone camera resolves easily; the test asserts nothing about smaller renderings.
    let dpi = 150;
    let mut decoded = 0;
    for &page in pages {
        let img = render_grey(&pdf, page, dpi, name);
        let on_page = &plan.steps[(page - 1) * per_page..(page * per_page).min(plan.steps.len())];
        for (slot, step) in on_page.iter().enumerate() {
            let (col, row) = ((slot as u32) % tpl.columns, (slot as u32) / tpl.columns);
            let x0 = tpl.left_mm + col as f32 * (tpl.label_width_mm + tpl.gap_x_mm);
            let y0 = tpl.top_mm + row as f32 * (tpl.label_height_mm + tpl.gap_y_mm);
            let codes = decode_label(&img, dpi, [x0, y0, tpl.label_width_mm, tpl.label_height_mm]);
            assert_eq!(
                codes,
                vec![label_id(batch, step)],
                "{name} page {page}: the QR code on step {}'s label",
                step.id
            );
            decoded += 1;
        }
    }
    assert!(decoded > 0);
}

#[test]
fn every_label_qr_code_decodes_to_the_container_it_labels() {
    let plan = table2_plan();
    assert!(plan.steps.len() > 14, "a plan of more than one A4 page");
    // Every A4 page (all of the plan's containers), the first and last Letter pages.
    let a4 = LabelTemplate::builtin(Paper::A4);
    let a4_pages: Vec<usize> =
        (1..=plan.steps.len().div_ceil((a4.columns * a4.rows) as usize)).collect();
    check_labels(&plan, &a4, "B42", "a4", &a4_pages);
    let letter = LabelTemplate::builtin(Paper::Letter);
    let last = plan
        .steps
        .len()
        .div_ceil((letter.columns * letter.rows) as usize);
    check_labels(&plan, &letter, "2026-12-LAB", "letter", &[1, last]);
}
