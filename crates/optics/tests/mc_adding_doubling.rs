//! The Monte Carlo slab simulator against Prahl's adding-doubling (iadpython), an independent
//! method: normal pencil beam, eta 1.41 in air, albedo 0.3 to 0.9999, optical thickness 0.1 to
//! semi-infinite. Tolerance: 3 standard errors or 0.3 % absolute, whichever is larger,
//! for the diffuse reflectance (specular excluded, fixture `rd`) and the total transmittance
//! (fixture `td`, unscattered beam included). Run with `--nocapture` to see every deviation.

use rayon::prelude::*;
use serde::Deserialize;
use tintlab_optics::monte_carlo::{simulate, Settings, Slab, Source};

#[derive(Deserialize)]
struct Fixture {
    eta: f64,
    n_above: f64,
    n_below: f64,
    specular: f64,
    points: Vec<Point>,
}

#[derive(Deserialize)]
struct Point {
    albedo: f64,
    optical_thickness: Option<f64>,
    rd: f64,
    td: f64,
}

fn fixture() -> Fixture {
    let text = include_str!("fixtures/adding_doubling.json");
    serde_json::from_str(text).expect("fixture parses")
}

/// Enough photons for a standard error near 1e-3 on the brightest points, in a few seconds.
const PHOTONS: u64 = 300_000;

#[test]
fn diffuse_reflectance_and_transmittance_match_adding_doubling() {
    let fx = fixture();
    assert!(fx.points.len() >= 20);
    let rows: Vec<_> = fx
        .points
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let thickness = p.optical_thickness.unwrap_or(f64::INFINITY);
            let mut slab = Slab::new(p.albedo, 1.0, thickness).with_n_slab(fx.eta);
            slab.n_above = fx.n_above;
            slab.n_below = fx.n_below;
            let r = simulate(
                &slab,
                Source::NormalPencil,
                &Settings::new(PHOTONS, 1000 + i as u64),
            )
            .unwrap();
            assert!(
                (r.specular - fx.specular).abs() < 1e-12,
                "specular {} vs {}",
                r.specular,
                fx.specular
            );
            (p, r)
        })
        .collect();
    let mut failures = Vec::new();
    let mut worst_z: f64 = 0.0;
    eprintln!(
        "albedo   tau      rd_ad    rd_mc    se       z_rd    td_ad    td_mc    se       z_td"
    );
    for (p, r) in &rows {
        let (rd, td) = (r.diffuse_reflectance, r.transmittance);
        let z_rd = (rd.value - p.rd) / rd.std_error;
        let z_td = if td.std_error > 0.0 {
            (td.value - p.td) / td.std_error
        } else {
            0.0
        };
        eprintln!(
            "{:<8} {:<8} {:.5}  {:.5}  {:.5}  {:+6.2}  {:.5}  {:.5}  {:.5}  {:+6.2}",
            p.albedo,
            p.optical_thickness
                .map(|t| t.to_string())
                .unwrap_or("inf".into()),
            p.rd,
            rd.value,
            rd.std_error,
            z_rd,
            p.td,
            td.value,
            td.std_error,
            z_td
        );
        worst_z = worst_z.max(z_rd.abs()).max(z_td.abs());
        for (name, mc, se, ad) in [
            ("rd", rd.value, rd.std_error, p.rd),
            ("td", td.value, td.std_error, p.td),
        ] {
            let tol = (3.0 * se).max(0.003);
            if (mc - ad).abs() > tol {
                failures.push(format!(
                    "albedo {} tau {:?}: {name} MC {mc:.5} +- {se:.5} vs AD {ad:.5} (tolerance {tol:.5})",
                    p.albedo, p.optical_thickness
                ));
            }
        }
        // Energy is conserved on average: R_sp + R_d + T + A = 1 within the noise.
        let total = r.specular + rd.value + td.value + r.absorbed.value;
        assert!(
            (total - 1.0).abs() < 5.0 * (rd.std_error + td.std_error + r.absorbed.std_error) + 1e-9,
            "energy {total}"
        );
    }
    eprintln!("largest |deviation| = {worst_z:.2} standard errors");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
