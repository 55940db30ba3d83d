//! The QD model's total diffuse reflectance against Prahl's adding-doubling (iadpython), the
//! fixture fixtures/adding_doubling.json (bare slab in air, n = 1.41, normal incidence, the
//! specular reflection excluded: `rd`).
//!
//! QD's total is per unit power transmitted into the slab (the paper's eq. 1), adding-doubling's
//! rd per unit incident power, so the comparison multiplies QD by the entry transmittance
//! T(0) = 1 - ((n - 1)/(n + 1))^2. With that factor and a single a' in the source, QD is within
//! 3.8 % of adding-doubling for every albedo >= 0.9 at optical thickness >= 1 (the required bound is
//! 5 %; the largest gaps, -3.7 %, are at optical thickness 1, and thick samples agree within
//! 1.8 %). Thinner slabs are outside diffusion's validity: at sigma_t' d = 0.5 QD is 6-10 % low,
//! at 0.1 it misses the single-scattering-dominated reflectance by 34-42 %. Those points are
//! printed, and only their sign is asserted.

use serde_json::Value;
use tintlab_optics::fresnel::transmittance;
use tintlab_optics::{QdParams, QuantizedDiffusion};

#[test]
fn qd_total_matches_adding_doubling_for_bright_materials() {
    let doc: Value = serde_json::from_str(include_str!("fixtures/adding_doubling.json")).unwrap();
    let eta = doc["eta"].as_f64().unwrap();
    assert_eq!(doc["n_above"].as_f64(), Some(1.0));
    assert_eq!(doc["n_below"].as_f64(), Some(1.0));
    let t_entry = transmittance(1.0, eta, 1.0);
    assert!((1.0 - t_entry - doc["specular"].as_f64().unwrap()).abs() < 1e-15);

    let mut checked = 0;
    let mut worst: f64 = 0.0;
    eprintln!("albedo  sigma_t*d      AD rd    QD T0*total   deviation");
    for p in doc["points"].as_array().unwrap() {
        let albedo = p["albedo"].as_f64().unwrap();
        if albedo < 0.9 {
            continue;
        }
        let tau = p["optical_thickness"].as_f64(); // None = semi-infinite
        let rd = p["rd"].as_f64().unwrap();
        // sigma_t' = 1/mm, so the thickness in mm is the optical thickness.
        let qd = QuantizedDiffusion::new(QdParams {
            albedo,
            sigma_t_per_mm: 1.0,
            thickness_mm: tau,
            eta,
        })
        .unwrap();
        let predicted = t_entry * qd.total();
        let dev = predicted / rd - 1.0;
        let label = tau.map_or("inf".to_string(), |t| format!("{t}"));
        eprintln!(
            "{albedo:<7} {label:<9} {rd:>10.5} {predicted:>12.5} {:>+10.2} %",
            100.0 * dev
        );
        match tau {
            Some(t) if t < 1.0 => {
                // Diffusion misses the low-order scattering that dominates thin slabs: too low.
                assert!(
                    dev < 0.0,
                    "albedo {albedo}, tau {t}: thin-slab QD above adding-doubling ({dev:+.3})"
                );
            }
            _ => {
                assert!(dev.abs() < 0.05, "albedo {albedo}, tau {label}: QD {predicted} vs adding-doubling {rd} ({:+.2} %)", 100.0 * dev);
                worst = worst.max(dev.abs());
                checked += 1;
            }
        }
    }
    assert!(
        checked >= 20,
        "only {checked} points in the diffusion regime"
    );
    eprintln!(
        "worst |deviation| at optical thickness >= 1: {:.2} % over {checked} points",
        100.0 * worst
    );
}
