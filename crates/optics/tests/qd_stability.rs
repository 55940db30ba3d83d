//! Numerical robustness of the QD model over the whole parameter range recipes need (albedo
//! 0.01 to 0.99999, optical thickness 0.1 to semi-infinite, r from 0 to 50 mm) and beyond, energy
//! conservation at albedo 1, and clear errors for bad input.

use proptest::prelude::*;
use tintlab_optics::quantized_diffusion::QdOptions;
use tintlab_optics::{OpticsError, QdParams, QuantizedDiffusion};

const ALBEDOS: [f64; 18] = [
    0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.8, 0.9, 0.95, 0.98, 0.99, 0.995, 0.999, 0.9995,
    0.9999, 0.99999,
];
const OPTICAL_THICKNESS: [f64; 11] = [
    0.1,
    0.2,
    0.5,
    1.0,
    2.0,
    5.0,
    10.0,
    30.0,
    100.0,
    1000.0,
    f64::INFINITY,
];
const SIGMA_T_PER_MM: [f64; 4] = [0.05, 0.5, 5.0, 50.0];

fn radii_mm() -> Vec<f64> {
    let mut r = vec![0.0];
    r.extend((0..=40).map(|k| 1e-3 * (5e4f64).powf(f64::from(k) / 40.0))); // 1 um .. 50 mm
    r
}

/// Checks one model; returns the number of profile values checked.
fn check(p: QdParams) -> usize {
    let qd = QuantizedDiffusion::new(p).unwrap_or_else(|e| panic!("{p:?}: {e}"));
    let total = qd.total();
    assert!(
        total.is_finite() && (0.0..=1.0 + 1e-9).contains(&total),
        "{p:?}: total {total}"
    );
    // Negative bin weights are dropped as cancellation noise; they must be noise-sized.
    assert!(
        qd.discarded_weight() <= 1e-12 * total.max(1e-300),
        "{p:?}: discarded {:e} of {total:e}",
        qd.discarded_weight()
    );
    let mut prev = f64::INFINITY;
    let radii = radii_mm();
    for &r in &radii {
        let v = qd.profile(r);
        assert!(v.is_finite() && v >= 0.0, "{p:?}: R_d({r} mm) = {v}");
        assert!(
            v <= prev,
            "{p:?}: R_d rises from {prev:e} to {v:e} at r = {r} mm"
        );
        prev = v;
    }
    radii.len()
}

#[test]
fn dense_grid_has_no_nan_overflow_or_negative_values() {
    let mut values = 0;
    for &albedo in &ALBEDOS {
        for &sigma_t in &SIGMA_T_PER_MM {
            for &tau in &OPTICAL_THICKNESS {
                let thickness_mm = if tau.is_finite() {
                    Some(tau / sigma_t)
                } else {
                    None
                };
                values += check(QdParams {
                    albedo,
                    sigma_t_per_mm: sigma_t,
                    thickness_mm,
                    eta: 1.41,
                });
            }
        }
    }
    assert_eq!(
        values,
        ALBEDOS.len() * SIGMA_T_PER_MM.len() * OPTICAL_THICKNESS.len() * 42
    );
}

#[test]
fn albedo_limits_are_handled() {
    // No scattering: nothing comes back.
    let black = QuantizedDiffusion::new(QdParams::semi_infinite(0.0, 1.0)).unwrap();
    assert_eq!(black.total(), 0.0);
    assert_eq!(black.profile(0.5), 0.0);
    // No absorption, semi-infinite: diffusion with these boundary conditions conserves energy
    // exactly (C_phi 2A + C_E = 1), so all light comes back, up to the t^-1/2 tail cut at
    // sigma_t t = 1e12.
    let white = QuantizedDiffusion::new(QdParams::semi_infinite(1.0, 1.0)).unwrap();
    assert!(
        (white.total() - 1.0).abs() < 1e-5,
        "albedo 1: total {}",
        white.total()
    );
    check(QdParams::semi_infinite(1.0, 1.0));
    check(QdParams::slab(1.0, 1.0, 0.1));
    // Index-matched boundary (eta = 1, A = 1) and a medium optically thinner than outside.
    check(QdParams::slab(0.9, 1.0, 2.0).with_eta(1.0));
    check(QdParams::slab(0.9, 1.0, 2.0).with_eta(0.8));
}

#[test]
fn infinite_thickness_means_semi_infinite() {
    let a = QuantizedDiffusion::new(QdParams::slab(0.95, 2.0, f64::INFINITY)).unwrap();
    let b = QuantizedDiffusion::new(QdParams::semi_infinite(0.95, 2.0)).unwrap();
    assert_eq!(a.thickness_mm(), None);
    assert_eq!(a.total(), b.total());
    assert_eq!(a.profile(1.0), b.profile(1.0));
}

fn invalid_name(p: QdParams) -> &'static str {
    match QuantizedDiffusion::new(p) {
        Err(OpticsError::InvalidParameter { name, .. }) => name,
        other => panic!("{p:?}: expected an invalid-parameter error, got {other:?}"),
    }
}

#[test]
fn bad_input_is_rejected_with_the_parameter_named() {
    let ok = QdParams::slab(0.9, 1.0, 2.0);
    for albedo in [-0.1, 1.0 + 1e-12, f64::NAN, f64::INFINITY] {
        assert_eq!(invalid_name(QdParams { albedo, ..ok }), "albedo");
    }
    for sigma_t_per_mm in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert_eq!(
            invalid_name(QdParams {
                sigma_t_per_mm,
                ..ok
            }),
            "sigma_t_per_mm"
        );
    }
    for d in [0.0, -2.0, f64::NAN, f64::NEG_INFINITY] {
        assert_eq!(
            invalid_name(QdParams {
                thickness_mm: Some(d),
                ..ok
            }),
            "thickness_mm"
        );
    }
    for eta in [f64::NAN, 0.1, 10.0] {
        assert_eq!(invalid_name(QdParams { eta, ..ok }), "eta");
    }
    let msg = QuantizedDiffusion::new(QdParams { albedo: 1.5, ..ok })
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("albedo = 1.5") && msg.contains("[0, 1]"),
        "{msg}"
    );
    let msg = QuantizedDiffusion::new(QdParams {
        thickness_mm: Some(-1.0),
        ..ok
    })
    .unwrap_err()
    .to_string();
    assert!(
        msg.contains("semi-infinite"),
        "the thickness error should say how to ask for semi-infinite: {msg}"
    );
    let bad = QdOptions {
        bin_ratio: 1.0,
        ..QdOptions::default()
    };
    assert!(QuantizedDiffusion::with_options(ok, bad).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn random_parameters_give_finite_nonnegative_profiles(
        albedo in 0.0f64..=1.0,
        log_sigma_t in -3.0f64..3.0,
        log_d in prop::option::of(-3.0f64..3.0),
        r in 0.0f64..50.0,
    ) {
        let p = QdParams {
            albedo,
            sigma_t_per_mm: 10f64.powf(log_sigma_t),
            thickness_mm: log_d.map(|x| 10f64.powf(x)),
            eta: 1.41,
        };
        let qd = QuantizedDiffusion::new(p).unwrap();
        let v = qd.profile(r);
        prop_assert!(v.is_finite() && v >= 0.0, "{:?}: R_d({}) = {}", p, r, v);
        prop_assert!(qd.total().is_finite() && qd.total() >= 0.0 && qd.total() <= 1.0 + 1e-9);
        prop_assert!(qd.profile(r + 1.0) <= v);
    }
}
