//! The QD model against references it must reproduce: its continuous-time limit (steady-state
//! Green's functions, a different method), a 30-digit evaluation of the same discretised model,
//! the classical dipole at large r, its own total, thick slabs versus semi-infinite, the
//! similarity law, and the paper's eq. 8 slope. References: fixtures/qd_reference.json, made by
//! fixtures/make_qd_reference.py.

use serde_json::Value;
use std::f64::consts::PI;
use tintlab_optics::quantized_diffusion::{QdOptions, TimeQuadrature};
use tintlab_optics::{QdParams, QuantizedDiffusion};

fn reference() -> Value {
    serde_json::from_str(include_str!("fixtures/qd_reference.json")).unwrap()
}

fn case_params(c: &Value) -> QdParams {
    QdParams {
        albedo: c["albedo"].as_f64().unwrap(),
        sigma_t_per_mm: c["sigma_t_per_mm"].as_f64().unwrap(),
        thickness_mm: c["thickness_mm"].as_f64(),
        eta: 1.41,
    }
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// The time ladder is the only approximation QD makes on top of its physics; its effect is
/// measured against the continuous-time limit. Measured with the default log-time trapezoid
/// (Z = 1.2): totals within 0.005 %, profiles within 0.01 % from 0.05 mean free paths out to
/// s_tr r = 40 (0.05 % at one point where the reference's own quadrature error is 0.08 %).
/// Bounds: 0.05 % on totals, 0.1 % plus three times the reference's error estimate on profiles.
#[test]
fn time_bins_converge_to_the_continuous_model() {
    let doc = reference();
    assert!((doc["eta"].as_f64().unwrap() - 1.41).abs() < 1e-12);
    let mut worst_total: f64 = 0.0;
    let mut worst_profile: f64 = 0.0;
    for c in doc["continuous"].as_array().unwrap() {
        let p = case_params(c);
        let qd = QuantizedDiffusion::new(p).unwrap();
        let want_total = c["total"].as_f64().unwrap();
        let e = qd.total() / want_total - 1.0;
        worst_total = worst_total.max(e.abs());
        assert!(
            e.abs() < 5e-4,
            "{p:?}: total {} vs continuous {want_total} ({:+.3} %)",
            qd.total(),
            100.0 * e
        );
        let radii = floats(&c["r_mm"]);
        let want = floats(&c["profile_per_mm2"]);
        let quad_err = floats(&c["quad_error_estimate"]);
        for ((r, w), q) in radii.iter().zip(&want).zip(&quad_err) {
            let got = qd.profile(*r);
            let e = got / w - 1.0;
            let tol = 1e-3 + 3.0 * q / w;
            worst_profile = worst_profile.max(e.abs());
            assert!(
                e.abs() < tol,
                "{p:?}, r = {r} mm: {got:e} vs continuous {w:e} ({:+.3} %)",
                100.0 * e
            );
        }
    }
    eprintln!(
        "binned vs continuous: worst total {:.3} %, worst profile {:.3} %",
        100.0 * worst_total,
        100.0 * worst_profile
    );
}

/// The erfcx rearrangement and eigenmode switch against plain erf/erfc formulas and image sums
/// at 250 digits (measured worst relative error 3.5e-14), for the same nodes, at the
/// extremes of the parameter range (albedo 0.01 and 0.99999, optical thickness 0.01 to
/// semi-infinite, sigma_t 0.02 to 100 /mm, r = 0 to 50 mm).
#[test]
fn floating_point_evaluation_matches_250_digit_arithmetic() {
    let doc = reference();
    let mut worst: f64 = 0.0;
    for c in doc["binned"].as_array().unwrap() {
        let p = case_params(c);
        let qd = QuantizedDiffusion::new(p).unwrap();
        let want_total = c["total"].as_f64().unwrap();
        assert!(
            (qd.total() / want_total - 1.0).abs() < 1e-12,
            "{p:?}: total {} vs {want_total}",
            qd.total()
        );
        for (r, w) in floats(&c["r_mm"]).iter().zip(floats(&c["profile_per_mm2"])) {
            let got = qd.profile(*r);
            if w < 1e-250 {
                assert!(
                    got < 1e-240,
                    "{p:?}, r {r}: {got:e} where the reference underflows"
                );
                continue;
            }
            let e = (got / w - 1.0).abs();
            worst = worst.max(e);
            assert!(e < 1e-12, "{p:?}, r = {r} mm: {got:e} vs 250-digit {w:e}");
        }
    }
    eprintln!("f64 vs 250-digit evaluation: worst relative profile error {worst:.2e}");
}

/// Trapezoid rule in u = ln r of 2 pi r^2 R(r) du, plus the disc below r_min.
fn plane_integral(qd: &QuantizedDiffusion, r_min: f64, r_max: f64, n: usize) -> f64 {
    let (u0, u1) = (r_min.ln(), r_max.ln());
    let h = (u1 - u0) / n as f64;
    let mut s = 0.0;
    for i in 0..=n {
        let r = (u0 + h * i as f64).exp();
        let w = if i == 0 || i == n { 0.5 } else { 1.0 };
        s += w * 2.0 * PI * r * r * qd.profile(r);
    }
    s * h + PI * r_min * r_min * qd.profile(0.0)
}

#[test]
fn profile_integrates_to_the_total() {
    for &(albedo, sigma_t, d) in &[
        (0.3, 1.0, None),
        (0.9, 1.0, None),
        (0.99, 2.0, Some(5.0)),
        (0.999, 1.0, Some(0.2)),
        (0.99999, 0.5, None),
        (0.05, 20.0, Some(0.01)),
    ] {
        let qd = QuantizedDiffusion::new(QdParams {
            albedo,
            sigma_t_per_mm: sigma_t,
            thickness_mm: d,
            eta: 1.41,
        })
        .unwrap();
        // From far inside the first bin's width to where the widest bin has decayed by e^-60.
        let v_max = qd.bin_weights().map(|(v, _)| v).fold(0.0, f64::max);
        let r_max = (120.0 * v_max).sqrt();
        let integral = plane_integral(&qd, 1e-7 / sigma_t, r_max, 20_000);
        let e = integral / qd.total() - 1.0;
        assert!(
            e.abs() < 1e-6,
            "a {albedo}, s {sigma_t}, d {d:?}: 2 pi int r R dr = {integral} vs total {} ({e:e})",
            qd.total()
        );
    }
}

/// At r much larger than the source depth the extended source acts like one point dipole at the
/// mean depth 1/sigma_t' (first order in depth), which is the classical dipole of Jensen et al.
/// (2001) with the same boundary: R_cl(r) = a' [C_phi phi(r) + C_E E(r)] with the source at
/// z_r = 1/sigma_t' and its image at -(z_r + 2 z_b). Their ratio tends to one as 1/r.
#[test]
fn semi_infinite_profile_approaches_classical_dipole_at_large_r() {
    for &albedo in &[0.5, 0.9, 0.99] {
        let qd = QuantizedDiffusion::new(QdParams::semi_infinite(albedo, 1.0)).unwrap();
        let b = *qd.boundary();
        let (d, zb, s_tr) = (
            qd.diffusion_mm(),
            qd.extrapolation_distance_mm(),
            qd.effective_transport_per_mm(),
        );
        let z_r = 1.0;
        let dipole = |r: f64| {
            let (r1, r2) = (
                (r * r + z_r * z_r).sqrt(),
                (r * r + (z_r + 2.0 * zb).powi(2)).sqrt(),
            );
            let phi = ((-s_tr * r1).exp() / r1 - (-s_tr * r2).exp() / r2) / (4.0 * PI * d);
            let flux = (z_r * (1.0 + s_tr * r1) * (-s_tr * r1).exp() / r1.powi(3)
                + (z_r + 2.0 * zb) * (1.0 + s_tr * r2) * (-s_tr * r2).exp() / r2.powi(3))
                / (4.0 * PI);
            albedo * (b.c_phi * phi + b.c_e * flux)
        };
        let mut prev_err = f64::INFINITY;
        for &x in &[10.0, 20.0, 40.0, 80.0] {
            // x = s_tr r, and at least 10 mean free paths.
            let r = (x / s_tr).max(x);
            let err = (qd.profile(r) / dipole(r) - 1.0).abs();
            eprintln!("albedo {albedo}: r = {r:.1} mm, |QD / classical dipole - 1| = {err:.4}");
            // Measured: the gap shrinks by 0.72-0.5 per doubling of r (1/r once r >> z_b).
            assert!(
                err < 0.8 * prev_err,
                "albedo {albedo}: ratio does not converge ({err} after {prev_err})"
            );
            prev_err = err;
        }
        assert!(
            prev_err < 0.03,
            "albedo {albedo}: |QD/dipole - 1| = {prev_err} at the largest r"
        );
    }
}

#[test]
fn thick_slabs_converge_to_semi_infinite() {
    for &albedo in &[0.3, 0.9, 0.99, 0.999] {
        let semi = QuantizedDiffusion::new(QdParams::semi_infinite(albedo, 1.0)).unwrap();
        // Once the slab is 40 diffusion lengths (1/s_tr) thick its back face is invisible.
        let d = 40.0 / semi.effective_transport_per_mm() + 10.0;
        let slab = QuantizedDiffusion::new(QdParams::slab(albedo, 1.0, d)).unwrap();
        assert!(
            (slab.total() / semi.total() - 1.0).abs() < 1e-9,
            "albedo {albedo}: {} vs {}",
            slab.total(),
            semi.total()
        );
        for &r in &[0.0, 0.1, 1.0, 5.0, 20.0] {
            let (a, b) = (slab.profile(r), semi.profile(r));
            assert!(
                (a / b - 1.0).abs() < 1e-8,
                "albedo {albedo}, r {r}: slab {a:e} vs semi-infinite {b:e}"
            );
        }
        // ...and a thinner slab reflects less, since light leaks out of its back.
        let thin = QuantizedDiffusion::new(QdParams::slab(albedo, 1.0, 2.0)).unwrap();
        assert!(thin.total() < semi.total());
    }
}

/// Dimensional analysis: scaling sigma_t by k and lengths by 1/k leaves the optics unchanged,
/// so R_{k s}(r / k) = k^2 R_s(r) and the totals are equal.
#[test]
fn similarity_law_holds() {
    for &(albedo, d) in &[(0.9, None), (0.99, Some(3.0))] {
        let base = QuantizedDiffusion::new(QdParams {
            albedo,
            sigma_t_per_mm: 1.0,
            thickness_mm: d,
            eta: 1.41,
        })
        .unwrap();
        for &k in &[0.01, 7.0, 300.0] {
            let scaled = QuantizedDiffusion::new(QdParams {
                albedo,
                sigma_t_per_mm: k,
                thickness_mm: d.map(|d| d / k),
                eta: 1.41,
            })
            .unwrap();
            assert!((scaled.total() / base.total() - 1.0).abs() < 1e-12);
            for &r in &[0.01, 0.5, 3.0, 30.0] {
                let (a, b) = (scaled.profile(r / k), k * k * base.profile(r));
                assert!(
                    (a / b - 1.0).abs() < 1e-10,
                    "albedo {albedo}, k {k}, r {r}: {a:e} vs {b:e}"
                );
            }
        }
    }
}

/// The paper's eq. 8: for r >> 1/sigma_t, log(r R_d) is a line of slope -sqrt(sigma_a / D). The
/// dipole asymptote is R ~ (1 + 1/(s_tr r)) exp(-s_tr r) / r^2, so strictly it is log(r^2 R_d)
/// whose slope tends to -s_tr (log(r R_d) has an extra -1/r); the remaining corrections fall like
/// 1/r^2 (1/(s_tr r)^2 and the image offsets h^2 / 2r^2). Checked: within 1.5 % at s_tr r = 25,
/// closer at s_tr r = 50.
#[test]
fn log_r_profile_slope_is_the_effective_transport_coefficient() {
    for &(albedo, sigma_t) in &[(0.9, 1.0), (0.99, 2.0), (0.999, 0.5)] {
        let qd = QuantizedDiffusion::new(QdParams::semi_infinite(albedo, sigma_t)).unwrap();
        let s_tr = qd.effective_transport_per_mm();
        let slope_error = |x: f64| {
            let r = x / s_tr;
            let h = 0.01 * r;
            let f = |r: f64| (r * r * qd.profile(r)).ln();
            let slope = (f(r + h) - f(r - h)) / (2.0 * h);
            (slope / -s_tr - 1.0).abs()
        };
        let (e25, e50) = (slope_error(25.0), slope_error(50.0));
        eprintln!("albedo {albedo}: |slope of log(r^2 R) / -s_tr - 1| = {e25:.4} at s_tr r = 25, {e50:.4} at 50");
        assert!(
            e25 < 0.015,
            "albedo {albedo}: slope off by {e25} at s_tr r = 25"
        );
        assert!(
            e50 < e25,
            "albedo {albedo}: slope error grows with r ({e25} -> {e50})"
        );
    }
}

/// d'Eon & Irving's own bin weights describe the same model: with a fine ladder they converge to
/// the default quadrature (their bias shrinks like (Z - 1)^2), and at their golden ratio they sit
/// 1.5-2 % low, the bias the default avoids.
#[test]
fn midpoint_bins_converge_to_the_same_model() {
    for &(albedo, d) in &[(0.9, None), (0.99, Some(1.0)), (0.5, None)] {
        let p = QdParams {
            albedo,
            sigma_t_per_mm: 1.0,
            thickness_mm: d,
            eta: 1.41,
        };
        let default = QuantizedDiffusion::new(p).unwrap();
        let bins = |ratio: f64, first_bin_mfp: f64| {
            let o = QdOptions {
                bin_ratio: ratio,
                first_bin_mfp,
                quadrature: TimeQuadrature::MidpointBins,
                ..QdOptions::default()
            };
            QuantizedDiffusion::with_options(p, o).unwrap()
        };
        let (fine, golden) = (bins(1.05, 1e-6), bins(1.618, 1e-4));
        let e_fine = fine.total() / default.total() - 1.0;
        let e_golden = golden.total() / default.total() - 1.0;
        assert!(
            e_fine.abs() < 0.002,
            "albedo {albedo}: fine midpoint bins {e_fine:+.4}"
        );
        assert!(
            (-0.025..-0.01).contains(&e_golden),
            "albedo {albedo}: golden-ratio bins {e_golden:+.4}"
        );
        for &r in &[0.1, 1.0, 3.0] {
            assert!(
                (fine.profile(r) / default.profile(r) - 1.0).abs() < 0.002,
                "albedo {albedo}, r {r}"
            );
        }
    }
}
