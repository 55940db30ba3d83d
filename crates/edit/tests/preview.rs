//! The shadow-edge preview against independent references:
//! - the edge response of the QD profile against its closed form: QD is a sum of 2-D Gaussians
//!   (optics::quantized_diffusion docs), and a 2-D Gaussian of variance v has the edge response
//!   erfc(x / sqrt(2 v)) / 2, so the QD edge is sum_i w_i erfc(x / sqrt(2 v_i)) / 2 / sum_i w_i
//!   exactly, with the bins' (v_i, w_i) from the optics crate and erfc from `puruspe`;
//! - scale invariance: a semi-infinite medium with every coefficient doubled has the same
//!   profile at half the length, so its bleed is exactly half;
//! - the PNG decoded back: size, physical scale, lit side brighter, and the bleed measured on the
//!   decoded pixels agrees with the computed one and grows for a more translucent recipe.

use std::collections::BTreeMap;

use tintlab_color::{ColorPipeline, Illuminant, Observer};
use tintlab_edit::edge::EdgeResponse;
use tintlab_edit::image::{raster, write_png};
use tintlab_edit::preview::{preview, EdgePreview, RecipeEdges};
use tintlab_edit::Appearance;
use tintlab_fit::forward::{model_for, workspace_data_dir, ForwardModel, DEFAULT_PROFILE_MODEL};
use tintlab_model::{PigmentCoefficients, PigmentSet, Recipe};
use tintlab_optics::{QdOptions, QdParams, QuantizedDiffusion};

fn table1() -> PigmentSet {
    PigmentSet::read(&workspace_data_dir().join("pigments/papas2013-table1.json")).unwrap()
}

fn recipe(file: &str) -> Recipe {
    tintlab_model::read_json(
        &workspace_data_dir()
            .join("recipes/papas2013-table2")
            .join(file),
        "recipe",
    )
    .unwrap()
}

fn model() -> Box<dyn ForwardModel> {
    // Pencil beam: the preview shows the material's own profile, no measuring fibre.
    let m = model_for(DEFAULT_PROFILE_MODEL, None, &workspace_data_dir()).unwrap();
    assert!(m.name().contains("mc-table"), "needs the shipped tables");
    m
}

fn pipeline() -> ColorPipeline {
    ColorPipeline::with_defaults(Illuminant::D65, Observer::Cie1931TwoDegree).unwrap()
}

fn closed_form_edge(qd: &QuantizedDiffusion, x_mm: f64) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for (v, w) in qd.bin_weights() {
        num += w * 0.5 * puruspe::erfc(x_mm / (2.0 * v).sqrt());
        den += w;
    }
    num / den
}

/// Numerical edge of the tabulated QD profile vs the Gaussian-sum closed form, for bright and
/// dark, thick and thin materials, from 0.01 to 30 mean free paths on both sides of the edge.
#[test]
fn qd_edge_matches_closed_form() {
    let materials = [
        (0.999, 2.0, None),
        (0.99, 5.0, Some(10.0)),
        (0.95, 1.0, Some(2.0)),
        (0.7, 10.0, None),
        (0.9999, 0.5, Some(1.0)),
    ];
    let mut worst: f64 = 0.0;
    for (albedo, sigma_t, d) in materials {
        let qd = QuantizedDiffusion::with_options(
            QdParams {
                albedo,
                sigma_t_per_mm: sigma_t,
                thickness_mm: d,
                eta: 1.41,
            },
            QdOptions {
                bin_ratio: 1.3,
                ..QdOptions::default()
            },
        )
        .unwrap();
        let mfp = 1.0 / sigma_t;
        let e = EdgeResponse::from_profile(mfp, |r| Ok(qd.profile_many(r))).unwrap();
        // The tabulated total against the model's exact total (eq. 2's integral).
        let rel = (e.raw_total() - qd.total()).abs() / qd.total();
        assert!(
            rel < 1e-5,
            "a'={albedo}: total {} vs {}",
            e.raw_total(),
            qd.total()
        );
        for k in [0.01, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0] {
            for x in [k * mfp, -k * mfp] {
                let want = closed_form_edge(&qd, x);
                let got = e.fraction(x);
                let err = (got - want).abs();
                worst = worst.max(err);
                assert!(
                    err < 2e-5,
                    "a'={albedo} sigma_t={sigma_t} d={d:?} x={x:.4} mm: {got:.7} vs closed form {want:.7}"
                );
            }
        }
        assert_eq!(e.fraction(0.0), 0.5);
    }
    eprintln!("worst |numerical - closed form| edge response: {worst:.2e}");
}

/// Doubling every coefficient of a semi-infinite medium (pigments in a clear base) halves the
/// bleed of every band.
#[test]
fn doubling_the_coefficients_halves_the_bleed() {
    let mut set = table1();
    set.pigments.insert(
        PigmentSet::BASE.into(),
        PigmentCoefficients {
            sigma_s: vec![0.0; 5],
            sigma_a: vec![0.0; 5],
        },
    );
    let model = model();
    let pipe = pipeline();
    let app = Appearance::new(&set, model.as_ref(), &pipe, None).unwrap();
    let mut c = app
        .fraction_vector(&recipe("silicone-mixture-1.json"))
        .unwrap();
    let a = RecipeEdges::compute(&app, &c).unwrap();
    c.iter_mut().for_each(|x| *x *= 2.0);
    let b = RecipeEdges::compute(&app, &c).unwrap();
    for (ea, eb) in a.edges.iter().zip(&b.edges) {
        let (wa, wb) = (
            ea.shadow_distance_mm(0.25).unwrap(),
            eb.shadow_distance_mm(0.25).unwrap(),
        );
        assert!(
            (wa / wb - 2.0).abs() < 1e-4,
            "bleed {wa:.5} mm vs {wb:.5} mm: ratio {}",
            wa / wb
        );
    }
    // Same albedo per band: the reflectance (and the colour) is unchanged.
    for (ra, rb) in a.reflectance.iter().zip(&b.reflectance) {
        assert!((ra - rb).abs() < 1e-9, "{ra} vs {rb}");
    }
}

fn srgb_to_linear(v: u8) -> f64 {
    tintlab_color::srgb::decode(v as f64 / 255.0)
}

fn luminance(p: &[u8]) -> f64 {
    0.2126 * srgb_to_linear(p[0]) + 0.7152 * srgb_to_linear(p[1]) + 0.0722 * srgb_to_linear(p[2])
}

struct Decoded {
    width: u32,
    height: u32,
    px_per_m: u32,
    rgb: Vec<u8>,
}

fn decode(path: &std::path::Path) -> Decoded {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = dec.read_info().unwrap();
    let dims = reader.info().pixel_dims.expect("pHYs chunk");
    assert_eq!(dims.unit, png::Unit::Meter);
    assert_eq!(dims.xppu, dims.yppu);
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    buf.truncate(info.buffer_size());
    Decoded {
        width: info.width,
        height: info.height,
        px_per_m: dims.xppu,
        rgb: buf,
    }
}

/// Distance below the edge (mm) where the decoded column at `x` first falls under a quarter of
/// the lit side's luminance, interpolated between rows.
fn measured_bleed_mm(d: &Decoded, x: usize) -> f64 {
    let mm_per_px = 1000.0 / d.px_per_m as f64;
    let y_of = |row: usize| {
        let i = (row * d.width as usize + x) * 3;
        luminance(&d.rgb[i..i + 3])
    };
    let lit = y_of(0);
    let target = 0.25 * lit;
    let edge = d.height as usize / 2;
    for row in edge..d.height as usize {
        if y_of(row) < target {
            let (y0, y1) = (y_of(row - 1), y_of(row));
            let frac = (y0 - target) / (y0 - y1);
            let centre = row as f64 - 1.0 + frac + 0.5;
            return (centre - edge as f64) * mm_per_px;
        }
    }
    f64::INFINITY
}

fn render(set: &PigmentSet, r: &Recipe, field_mm: Option<f64>) -> EdgePreview {
    let model = model();
    let pipe = pipeline();
    let app = Appearance::new(set, model.as_ref(), &pipe, r.thickness_mm).unwrap();
    let c = app.fraction_vector(r).unwrap();
    preview(&app, &c, field_mm, 400).unwrap()
}

#[test]
fn png_round_trip_and_translucency_order() {
    let set = table1();
    let milk = recipe("low-fat-milk.json");
    let mut thin_milk = milk.clone();
    thin_milk.name = "low-fat milk, half the pigment".into();
    thin_milk.fractions = milk
        .fractions
        .iter()
        .map(|(k, v)| (k.clone(), 0.5 * v))
        .collect::<BTreeMap<_, _>>();
    let dense = render(&set, &milk, None);
    let thin = render(&set, &thin_milk, Some(dense.field_mm));
    let dir = tempfile::tempdir().unwrap();
    let mut bleeds = Vec::new();
    for (p, name) in [(&dense, "dense.png"), (&thin, "thin.png")] {
        let path = dir.path().join(name);
        write_png(&raster(&[p], 300).unwrap(), &path, "test").unwrap();
        let d = decode(&path);
        assert_eq!((d.width, d.height), (300, 400));
        let want_ppm = (1000.0 / p.mm_per_px).round() as u32;
        assert_eq!(d.px_per_m, want_ppm);
        // Lit side brighter than the shadow side, far from the edge, away from the scale bar.
        let col = 250;
        let y = |row: usize| {
            let i = (row * 300 + col) * 3;
            luminance(&d.rgb[i..i + 3])
        };
        assert!(
            y(5) > 20.0 * y(395).max(1e-4),
            "lit {} shadow {}",
            y(5),
            y(395)
        );
        assert!(y(5) > y(199) && y(199) > y(200) && y(200) > y(300));
        let measured = measured_bleed_mm(&d, col);
        // Two pixels of tolerance: 8-bit quantisation and the row sampling.
        assert!(
            (measured - p.bleed_mm).abs() < 2.0 * p.mm_per_px,
            "{name}: measured {measured:.3} mm on the PNG, computed {:.3} mm",
            p.bleed_mm
        );
        bleeds.push(measured);
    }
    eprintln!(
        "low-fat milk bleed {:.3} mm, with half the pigment {:.3} mm (field {} mm)",
        bleeds[0], bleeds[1], dense.field_mm
    );
    assert!(
        bleeds[1] > 1.3 * bleeds[0],
        "half the pigment must bleed farther: {bleeds:?}"
    );
    // Per band too, and the mean free paths say why.
    for (a, b) in dense.bands.iter().zip(&thin.bands) {
        assert!(b.bleed_mm > a.bleed_mm && b.mean_free_path_mm > a.mean_free_path_mm);
    }
}

/// The lit side of the preview is the recipe's own colour, the edge row pair straddles half.
#[test]
fn lit_side_is_the_recipe_colour() {
    let set = table1();
    let r = recipe("red-soap.json");
    let p = render(&set, &r, None);
    let model = model();
    let pipe = pipeline();
    let app = Appearance::new(&set, model.as_ref(), &pipe, r.thickness_mm).unwrap();
    let c = app.color(&app.fraction_vector(&r).unwrap()).unwrap();
    for (a, b) in p.rows[0].iter().zip(c.srgb.to_u8()) {
        assert!(
            a.abs_diff(b) <= 2,
            "{:?} vs {:?}",
            p.rows[0],
            c.srgb.to_u8()
        );
    }
    assert_eq!(p.lit.srgb.to_u8(), c.srgb.to_u8());
    assert!(p.row_position_mm(199) < 0.0 && p.row_position_mm(200) > 0.0);
    assert!(p.bleed_mm > 0.0 && p.bleed_mm < p.field_mm / 2.0);
}

proptest::proptest! {
    /// Any QD material (albedo 0.3-0.99999, sigma_t 0.2-50 /mm, thin to semi-infinite): the
    /// numerical edge equals the Gaussian-sum closed form, is 1/2 on the edge, decreases into
    /// the shadow and is antisymmetric about the edge.
    #[test]
    fn qd_edge_closed_form_any_material(
        log_one_minus_albedo in -5.0f64..-0.16,
        log_sigma_t in -0.7f64..1.7,
        thickness in proptest::option::of(0.05f64..30.0),
        k in -2.0f64..1.5,
    ) {
        let albedo = 1.0 - 10f64.powf(log_one_minus_albedo);
        let sigma_t = 10f64.powf(log_sigma_t);
        let qd = QuantizedDiffusion::with_options(
            QdParams { albedo, sigma_t_per_mm: sigma_t, thickness_mm: thickness, eta: 1.41 },
            QdOptions { bin_ratio: 1.3, ..QdOptions::default() },
        ).unwrap();
        let mfp = 1.0 / sigma_t;
        let e = EdgeResponse::from_profile(mfp, |r| Ok(qd.profile_many(r))).unwrap();
        let x = 10f64.powf(k) * mfp;
        let want = closed_form_edge(&qd, x);
        let got = e.fraction(x);
        proptest::prop_assert!((got - want).abs() < 5e-5, "x {x}: {got} vs {want}");
        proptest::prop_assert!((e.fraction(-x) + got - 1.0).abs() < 1e-12);
        proptest::prop_assert!(e.fraction(1.5 * x) <= got + 1e-12);
        proptest::prop_assert!(got <= 0.5);
    }
}
