//! What the protocol prints beyond text, checked on the rendered page: the predicted colour
//! swatch of every part (its CIELab text read back with pdftotext, its colour sampled from a
//! pdftoppm rendering), the lab's image logo (placed with its aspect ratio), and clear template
//! errors for a missing or unreadable logo.

use std::path::{Path, PathBuf};
use std::process::Command;

use tintlab_dilution::{plan, Plan, PlanRequest};
use tintlab_edit::tintlab_color::{ColorPipeline, Illuminant, Observer};
use tintlab_edit::Appearance;
use tintlab_model::{PigmentSet, Recipe};
use tintlab_sheet::*;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn table2_plan() -> Plan {
    let recipes =
        Recipe::read_many(&repo().join("data/recipes/papas2013-table2.json")).expect("recipes");
    plan(&PlanRequest::new(&recipes, 300.0, 1)).expect("plan")
}

fn info() -> SheetInfo {
    SheetInfo {
        batch: "B42".into(),
        plan_date: "2026-12-13".into(),
        printed: "2026-12-14".into(),
        ..Default::default()
    }
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tintlab-sheet-px-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(cmd: &mut Command) -> Vec<u8> {
    let out = cmd
        .output()
        .expect("poppler-utils (pdftotext, pdftoppm) must be installed");
    assert!(
        out.status.success(),
        "{cmd:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

/// A word from `pdftotext -bbox`: page (1-based), its left edge and bottom, pt from the top-left.
#[derive(Debug, Clone)]
struct Word {
    page: usize,
    text: String,
    x0: f64,
    y1: f64,
}

fn words(pdf: &Path) -> Vec<Word> {
    let html = String::from_utf8(run(Command::new("pdftotext")
        .arg("-bbox")
        .arg(pdf)
        .arg("-")))
    .unwrap();
    let attr = |s: &str, k: &str| -> f64 {
        let i = s.find(&format!("{k}=\"")).unwrap() + k.len() + 2;
        s[i..s[i..].find('"').unwrap() + i].parse().unwrap()
    };
    let mut out = Vec::new();
    let mut page = 0;
    for line in html.lines() {
        let l = line.trim();
        if l.starts_with("<page ") {
            page += 1;
        } else if l.starts_with("<word ") {
            let text = &l[l.find('>').unwrap() + 1..l.rfind("</word>").unwrap()];
            out.push(Word {
                page,
                text: text.replace("&amp;", "&"),
                x0: attr(l, "xMin"),
                y1: attr(l, "yMax"),
            });
        }
    }
    out
}

/// One page rendered at `dpi` as 8-bit RGB: (width, height, pixels).
fn render_page(pdf: &Path, page: usize, dpi: u32, dir: &Path) -> (usize, usize, Vec<u8>) {
    let stem = dir.join(format!("p{page}"));
    run(Command::new("pdftoppm")
        .args(["-png", "-r", &dpi.to_string(), "-singlefile"])
        .args(["-f", &page.to_string(), "-l", &page.to_string()])
        .arg(pdf)
        .arg(&stem));
    let file = std::fs::File::open(stem.with_extension("png")).unwrap();
    let mut dec = png::Decoder::new(std::io::BufReader::new(file));
    dec.set_transformations(png::Transformations::normalize_to_color8());
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    let ch = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        t => panic!("unexpected pdftoppm colour type {t:?}"),
    };
    let rgb = buf
        .chunks_exact(ch)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    (info.width as usize, info.height as usize, rgb)
}

fn px(img: &(usize, usize, Vec<u8>), x: usize, y: usize) -> [u8; 3] {
    let i = (y * img.0 + x) * 3;
    [img.2[i], img.2[i + 1], img.2[i + 2]]
}

const MM_PER_PT: f64 = 25.4 / 72.0;

#[test]
fn swatch_shows_the_predicted_colour_lab_and_mean_free_paths() {
    let plan = table2_plan();
    let set = PigmentSet::read(&repo().join("data/pigments/papas2013-table1.json")).unwrap();
    let model = tintlab_fit::forward::default_model(&repo().join("data")).unwrap();
    let pipeline = ColorPipeline::with_defaults(Illuminant::D65, Observer::Cie1931TwoDegree)
        .expect("colour tables");
    let preds = predict_parts(&plan, &set, model.as_ref(), &pipeline, "D65, 2°").unwrap();
    assert_eq!(preds.parts.len(), plan.parts.len());

    let mut i = info();
    i.predictions = Some(preds.clone());
    let pdf = render_protocol(&plan, &ProtocolTemplate::builtin(), &i).unwrap();
    let dir = tmp("swatch");
    let path = dir.join("protocol.pdf");
    std::fs::write(&path, &pdf).unwrap();
    let text = String::from_utf8(run(Command::new("pdftotext").arg(&path).arg("-"))).unwrap();
    assert!(
        text.contains("pigment set papas2013"),
        "source line missing"
    );

    let all = words(&path);
    let mut checked = 0;
    let mut pages = std::collections::BTreeMap::new();
    for part in &plan.parts {
        // The reference: the editor's colour of the plan's composition at the recipe's thickness.
        let app = Appearance::new(&set, model.as_ref(), &pipeline, part.thickness_mm).unwrap();
        let c: Vec<f64> = app
            .names
            .iter()
            .map(|n| part.fractions.get(n).copied().unwrap_or(0.0))
            .collect();
        let colour = app.color(&c).unwrap();
        let mfp = app.mean_free_path_mm(&c).unwrap();
        let lab_text = format!(
            "Predicted L* {:.1} a* {:.1} b* {:.1}",
            colour.lab.l, colour.lab.a, colour.lab.b
        );
        let squashed = text.split_whitespace().collect::<Vec<_>>().join(" ");
        assert!(
            squashed.contains(&lab_text),
            "`{lab_text}` missing for {}",
            part.recipe
        );
        for (band, mm) in set.bands.iter().zip(&mfp) {
            let t = format!("{} {mm:.2} mm", band.name());
            assert!(
                squashed.contains(&t),
                "mean free path `{t}` missing for {}",
                part.recipe
            );
        }
        let want = colour.srgb.to_u8();
        assert_eq!(preds.parts[&part.step].srgb_u8, want);

        // Find this part's "Predicted" word: the k-th occurrence in the document order of parts.
        let k = plan.parts.iter().position(|p| p.step == part.step).unwrap();
        let w = all
            .windows(2)
            .filter(|p| p[0].text == "Predicted" && p[1].text == "L*")
            .nth(k)
            .unwrap()[0]
            .clone();
        let img = pages
            .entry(w.page)
            .or_insert_with(|| render_page(&path, w.page, 72, &dir))
            .clone();
        // At 72 dpi a pixel is a point. The swatch (24 x 12 mm) ends 3 mm left of the text; the
        // text's baseline sits 3.2 mm below the swatch's top.
        let cx = w.x0 - (3.0 + 12.0) / MM_PER_PT;
        let cy = w.y1 + (6.0 - 3.2) / MM_PER_PT;
        for (dx, dy) in [
            (0.0, 0.0),
            (-15.0, -5.0),
            (15.0, 5.0),
            (-15.0, 5.0),
            (15.0, -5.0),
        ] {
            let got = px(&img, (cx + dx) as usize, (cy + dy) as usize);
            for ch in 0..3 {
                assert!(
                    (got[ch] as i32 - want[ch] as i32).abs() <= 2,
                    "{}: swatch pixel {got:?} at ({cx:.0}+{dx}, {cy:.0}+{dy}) on page {} differs from the predicted sRGB {want:?} by more than 2",
                    part.recipe, w.page
                );
            }
        }
        checked += 1;
    }
    assert_eq!(checked, plan.parts.len());
}

#[test]
fn without_a_pigment_set_the_sheet_says_no_prediction_is_available() {
    let plan = table2_plan();
    let mut i = info();
    i.prediction_note = Some("No prediction available: no pigment set given.".into());
    let pdf = render_protocol(&plan, &ProtocolTemplate::builtin(), &i).unwrap();
    let dir = tmp("nopred");
    let path = dir.join("p.pdf");
    std::fs::write(&path, &pdf).unwrap();
    let text = String::from_utf8(run(Command::new("pdftotext").arg(&path).arg("-"))).unwrap();
    let squashed = text.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(squashed.contains("Predicted colour swatch: not printed. No prediction available"));
    assert!(!squashed.contains("Predicted L*"));
}

/// A 90 x 30 px PNG: left third red, middle green, right third blue, with a transparent row
/// band at the bottom so the alpha path is exercised.
fn write_logo(path: &Path) {
    let (w, h) = (90u32, 30u32);
    let mut data = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let rgb = match x / 30 {
                0 => [220, 20, 20],
                1 => [20, 160, 40],
                _ => [30, 40, 210],
            };
            let a = if y >= 27 { 0 } else { 255 };
            data.extend_from_slice(&[rgb[0], rgb[1], rgb[2], a]);
        }
    }
    let f = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(f), w, h);
    enc.set_color(png::ColorType::Rgba);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header().unwrap().write_image_data(&data).unwrap();
}

fn template_with_logo(dir: &Path, logo_line: &str) -> PathBuf {
    let src = std::fs::read_to_string(repo().join("templates/protocol.toml")).unwrap();
    let src = src.replacen("[lab]\n", &format!("[lab]\n{logo_line}\n"), 1);
    let path = dir.join("lab-protocol.toml");
    std::fs::write(&path, src).unwrap();
    path
}

#[test]
fn png_logo_is_placed_with_its_aspect_ratio() {
    let dir = tmp("logo");
    std::fs::create_dir_all(dir.join("img")).unwrap();
    write_logo(&dir.join("img/logo.png"));
    // Relative to the template file, not to the working directory.
    let tpl =
        ProtocolTemplate::load(&template_with_logo(&dir, r#"logo = "img/logo.png""#)).unwrap();
    let pdf = render_protocol(&table2_plan(), &tpl, &info()).unwrap();
    let path = dir.join("p.pdf");
    std::fs::write(&path, &pdf).unwrap();
    let dpi = 144.0;
    let img = render_page(&path, 1, dpi as u32, &dir);
    let to_px = |mm: f64| (mm / 25.4 * dpi) as usize;
    // Margin 14 mm; logo 14 mm high -> 42 mm wide (3:1), top-left at the margin.
    let (m, h_mm, w_mm) = (14.0, 14.0, 42.0);
    let y = to_px(m + h_mm * 0.4);
    for (third, want) in [
        (0.5, [220, 20, 20]),
        (1.5, [20, 160, 40]),
        (2.5, [30, 40, 210]),
    ] {
        let got = px(&img, to_px(m + w_mm / 3.0 * third), y);
        for ch in 0..3 {
            assert!(
                (got[ch] as i32 - want[ch]).abs() <= 6,
                "logo third {third}: pixel {got:?}, expected {want:?}"
            );
        }
    }
    // The logo's extent: scan for its saturated colours (the header text beside it is black).
    let coloured = |p: [u8; 3]| p.iter().max().unwrap() - p.iter().min().unwrap() > 80;
    let row: Vec<usize> = (0..to_px(80.0))
        .filter(|&x| coloured(px(&img, x, y)))
        .collect();
    let (x0, x1) = (*row.first().unwrap(), *row.last().unwrap());
    let width_mm = (x1 - x0 + 1) as f64 / dpi * 25.4;
    assert!(
        (width_mm - w_mm).abs() < 0.6,
        "logo width {width_mm:.2} mm, expected {w_mm} mm"
    );
    let col_x = to_px(m + 7.0);
    let col: Vec<usize> = (0..to_px(60.0))
        .filter(|&yy| coloured(px(&img, col_x, yy)))
        .collect();
    let (y0, y1) = (*col.first().unwrap(), *col.last().unwrap());
    // 27 of the 30 rows are opaque (the bottom 3 are transparent: white on paper).
    let height_mm = (y1 - y0 + 1) as f64 / dpi * 25.4;
    let want_h = h_mm * 27.0 / 30.0;
    assert!(
        (height_mm - want_h).abs() < 0.6,
        "opaque logo height {height_mm:.2} mm, expected {want_h:.2} mm"
    );
    assert!(
        (width_mm / height_mm - 3.0 * 30.0 / 27.0).abs() < 0.1,
        "aspect ratio kept"
    );
}

#[test]
fn jpeg_logo_is_read() {
    // A JPEG written by Python Pillow (a solid 40 x 20 px orange block, quality 95), a test fixture.
    let fixture = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/logo.jpg");
    let img = LogoImage::read(&fixture).unwrap();
    assert_eq!((img.width_px, img.height_px, img.channels), (40, 20, 3));
    let p = &img.pixels[..3];
    assert!(
        (p[0] as i32 - 255).abs() < 8 && (p[1] as i32 - 128).abs() < 8 && p[2] < 10,
        "{p:?}"
    );
}

#[test]
fn missing_or_unreadable_logo_names_the_template_line() {
    let dir = tmp("badlogo");
    let tpl = template_with_logo(&dir, r#"logo = "nowhere.png""#);
    let line = std::fs::read_to_string(&tpl)
        .unwrap()
        .lines()
        .position(|l| l.starts_with("logo ="))
        .unwrap()
        + 1;
    let e = ProtocolTemplate::load(&tpl).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!("{}:{line}: logo: cannot read", tpl.display())),
        "{e}"
    );
    assert!(e.contains("nowhere.png"), "{e}");

    std::fs::write(dir.join("notes.png"), "this is text, not an image").unwrap();
    let tpl = template_with_logo(&dir, r#"logo = "notes.png""#);
    let e = ProtocolTemplate::load(&tpl).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!("{}:{line}: logo: ", tpl.display()))
            && e.contains("not a PNG or JPEG"),
        "{e}"
    );
    // A truncated PNG: the signature is right, the data is not.
    let mut bytes = Vec::new();
    write_logo(&dir.join("full.png"));
    bytes.extend_from_slice(&std::fs::read(dir.join("full.png")).unwrap()[..40]);
    std::fs::write(dir.join("cut.png"), bytes).unwrap();
    let tpl = template_with_logo(&dir, r#"logo = "cut.png""#);
    let e = ProtocolTemplate::load(&tpl).unwrap_err().to_string();
    assert!(e.contains("not a readable PNG"), "{e}");
}

/// Every font size set in the document (the `Tf` operators of every page's content stream,
/// parsed back by printpdf's reader), with the page it is on.
fn font_sizes(pdf: &[u8]) -> Vec<(usize, f32)> {
    let mut warnings = Vec::new();
    let doc = printpdf::PdfDocument::parse(pdf, &Default::default(), &mut warnings)
        .expect("the PDF parses");
    let mut out = Vec::new();
    for (i, page) in doc.pages.iter().enumerate() {
        for op in &page.ops {
            if let printpdf::Op::SetFont { size, .. } = op {
                out.push((i + 1, size.0));
            }
        }
    }
    out
}

#[test]
fn no_text_below_the_minimum_size_on_the_table2_protocol_and_a_wide_plan() {
    let t2 = table2_plan();
    // Also a much bigger batch: the nine recipes at three part masses (27 final mixes).
    let recipes =
        Recipe::read_many(&repo().join("data/recipes/papas2013-table2.json")).expect("recipes");
    let mut many = Vec::new();
    for (k, scale) in [1.0, 0.5, 0.25].iter().enumerate() {
        for r in &recipes {
            let mut r = r.clone();
            r.name = format!("{} #{k}", r.name);
            for f in r.fractions.values_mut() {
                *f *= scale;
            }
            many.push(r);
        }
    }
    let big = plan(&PlanRequest::new(&many, 300.0, 1)).expect("big plan");
    let dir = tmp("minfont");
    for (name, p) in [("table2", &t2), ("big", &big)] {
        let pdf = render_protocol(p, &ProtocolTemplate::builtin(), &info()).unwrap();
        let sizes = font_sizes(&pdf);
        assert!(
            sizes.len() > 500,
            "{name}: the content streams set fonts ({})",
            sizes.len()
        );
        let (page, min) = sizes
            .iter()
            .copied()
            .fold((0, f32::MAX), |a, b| if b.1 < a.1 { b } else { a });
        assert!(
            min >= MIN_FONT_PT - 1e-4,
            "{name}: text of {min} pt on page {page} (minimum {MIN_FONT_PT} pt)"
        );
        // Cross-check with poppler on the tree pages: word heights scale with the font size;
        // calibrate the scale on the footer ("page x of y", 7.5 pt).
        let path = dir.join(format!("{name}.pdf"));
        std::fs::write(&path, &pdf).unwrap();
        let html = String::from_utf8(run(Command::new("pdftotext")
            .arg("-bbox")
            .arg(&path)
            .arg("-")))
        .unwrap();
        let mut footer_h = None;
        let mut tree_min = f64::MAX;
        let mut in_tree = false;
        for line in html.lines().map(str::trim) {
            if line.starts_with("<page ") {
                in_tree = false;
            }
            if !line.starts_with("<word ") {
                continue;
            }
            let get = |k: &str| -> f64 {
                let i = line.find(&format!("{k}=\"")).unwrap() + k.len() + 2;
                line[i..i + line[i..].find('"').unwrap()].parse().unwrap()
            };
            let h = get("yMax") - get("yMin");
            let word = &line[line.find('>').unwrap() + 1..line.rfind("</word>").unwrap()];
            if word == "page" && footer_h.is_none() {
                footer_h = Some(h);
            }
            if word == "tree:" {
                in_tree = true;
            }
            if in_tree && word != "page" {
                tree_min = tree_min.min(h);
            }
        }
        let pt_per_h = 7.5 / footer_h.expect("a footer");
        assert!(tree_min < f64::MAX, "{name}: tree pages found");
        let smallest_pt = tree_min * pt_per_h;
        assert!(
            smallest_pt >= MIN_FONT_PT as f64 - 0.05,
            "{name}: poppler sees tree text of {smallest_pt:.2} pt"
        );
        println!("{name}: {} pages, smallest font {min} pt (poppler on the tree pages: {smallest_pt:.2} pt)", pdf_pages(&path));
    }
}

fn pdf_pages(path: &Path) -> usize {
    let text = String::from_utf8(run(Command::new("pdftotext").arg(path).arg("-"))).unwrap();
    text.matches('\u{c}').count()
}
