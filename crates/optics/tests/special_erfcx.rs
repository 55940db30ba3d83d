//! erf, erfc and erfcx of `special` against 40-digit mpmath values
//! (fixtures/erfcx_mpmath.json, made by fixtures/make_erfcx_mpmath.py), x from -5 to 1e6.

use serde_json::Value;
use tintlab_optics::special::{erf, erfc, erfcx};

fn fixture() -> Vec<Value> {
    let text = include_str!("fixtures/erfcx_mpmath.json");
    let doc: Value = serde_json::from_str(text).expect("fixture parses");
    doc["points"].as_array().expect("points").clone()
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

#[test]
fn erfcx_matches_mpmath_from_minus_5_to_1e6() {
    let points = fixture();
    assert!(points.len() > 150);
    let mut worst = (0.0, 0.0);
    for p in &points {
        let x = p["x"].as_f64().unwrap();
        let want = p["erfcx"].as_f64().unwrap();
        let got = erfcx(x);
        assert!(got.is_finite() && got > 0.0, "erfcx({x}) = {got}");
        let e = rel(got, want);
        if e > worst.0 {
            worst = (e, x);
        }
        // For x < 0, erfcx = 2 exp(x^2) - erfcx(-x): the double x^2 carries a rounding error of
        // 0.5 ulp, which exp amplifies to x^2 * 1.1e-16 (2.8e-15 at x = -5).
        let tol = 4e-15 + 2.2e-16 * x * x * f64::from(x < 0.0);
        assert!(
            e <= tol,
            "erfcx({x}) = {got:e}, mpmath {want:e}, relative error {e:e} > {tol:e}"
        );
    }
    eprintln!(
        "erfcx: worst relative error {:.2e} at x = {}",
        worst.0, worst.1
    );
}

#[test]
fn erf_and_erfc_match_mpmath() {
    for p in fixture() {
        let x = p["x"].as_f64().unwrap();
        if let (Some(want_erf), Some(want_erfc)) = (p["erf"].as_f64(), p["erfc"].as_f64()) {
            // erf near 0 is computed as 1 - erfc: an absolute error of one ulp of 1.
            let e = (erf(x) - want_erf).abs();
            assert!(
                e <= 4e-16 + 4e-16 * want_erf.abs(),
                "erf({x}): {} vs {want_erf}, error {e:e}",
                erf(x)
            );
            // erfc's tail is exp(-x^2) times a series: relative error grows like x^2 ulp.
            let e = rel(erfc(x), want_erfc);
            let tol = 4e-15 + 2.2e-16 * x * x;
            assert!(
                e <= tol,
                "erfc({x}): {} vs {want_erfc}, relative error {e:e} > {tol:e}",
                erfc(x)
            );
        }
    }
}

#[test]
fn erfcx_is_decreasing_and_bounded_on_the_positive_axis() {
    // The QD weights rely on 0 < erfcx(k) <= 1 for k >= 0 (so erfcx(k) exp(e <= 0) cannot
    // overflow) and on erfcx being monotone (no spurious oscillation between branches).
    let mut prev = erfcx(0.0);
    assert_eq!(prev, 1.0);
    let mut x = 1e-6;
    while x < 1e7 {
        let y = erfcx(x);
        assert!(y > 0.0 && y <= prev, "erfcx({x}) = {y} after {prev}");
        prev = y;
        x *= 1.01;
    }
}
