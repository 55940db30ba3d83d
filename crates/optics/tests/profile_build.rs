//! A small table built with profiles: the profile integrates to the total of the same runs, the
//! interpolation passes through the nodes, the file round trip keeps the profiles, and a table
//! file without profiles says how to get them.

use std::sync::OnceLock;

use tintlab_optics::reflectance_table::{build, BuildSpec, Convention, ReflectanceTables};

fn small() -> &'static ReflectanceTables {
    static T: OnceLock<ReflectanceTables> = OnceLock::new();
    T.get_or_init(|| {
        let spec = BuildSpec {
            n_albedo: 6,
            albedo_max: 0.99,
            n_tau: 5,
            tau_min: 0.1,
            tau_max_finite: 10.0,
            target_relative_se: 0.01,
            batch_photons: 1024,
            profile_min_photons: 1 << 17,
            ..BuildSpec::default()
        };
        build(&spec, Some("test".into()), &|_, _| {}).unwrap()
    })
}

#[test]
fn profile_integrates_to_the_scattered_total() {
    let t = small();
    let p = t.profiles().unwrap();
    let radii = p.radii().mc_grid();
    let edges = radii.edges_mm();
    let tab = t.table(Convention::NormalDiffuseSce);
    for i in 1..6 {
        for j in 0..5 {
            let tau = t.grid.optical_thickness[j].unwrap_or(f64::INFINITY);
            let mean = &p.annulus_mean_per_mfp2[i][j];
            let se = &p.std_error_per_mfp2[i][j];
            let (mut sum, mut var) = (0.0, 0.0);
            for k in 0..mean.len() {
                let area = std::f64::consts::PI * (edges[k + 1].powi(2) - edges[k].powi(2));
                sum += mean[k] * area;
                var += (se[k] * area).powi(2);
            }
            let scattered = tab.reflectance[i][j]
                - t.unscattered_reflectance(Convention::NormalDiffuseSce, tau);
            // The annuli miss r < 0.0093 mfp and r > 53.5 mfp (< 0.2 % here: albedo <= 0.99),
            // and the 5-digit rounding; the annuli's errors are correlated, so compare with
            // the total's SE rather than their sum in quadrature.
            let tol = 0.003 * scattered + 3.0 * tab.std_error[i][j] + 3.0 * var.sqrt();
            assert!(
                (sum - scattered).abs() <= tol,
                "albedo {} tau {tau}: profile integral {sum} vs total {scattered} (tol {tol})",
                t.grid.albedo[i]
            );
        }
    }
}

#[test]
fn slices_pass_through_the_nodes_and_scale_with_sigma_t() {
    let t = small();
    let p = t.profiles().unwrap();
    let r = p.radii_mfp();
    for i in 1..6 {
        for j in 0..5 {
            let a = t.grid.albedo[i];
            let tau = t.grid.optical_thickness[j].unwrap_or(f64::INFINITY);
            let s = p.slice(a, tau).unwrap();
            for k in (0..r.len()).step_by(7) {
                let mean = p.annulus_mean_per_mfp2[i][j][k];
                let rel = p.std_error_per_mfp2[i][j][k] / mean;
                if rel.is_nan() || rel >= 0.1 {
                    continue;
                }
                // The point value at a node differs from the annulus mean by the
                // finite-annulus correction (< 6 % for slopes down to -10 in log-log) and by
                // the smoothing of the Monte Carlo noise (within the entry's errors).
                let v = s.value_per_mfp2(r[k]);
                assert!(
                    (v / mean - 1.0).abs() < 0.06 + 3.0 * rel,
                    "albedo {a} tau {tau} r {} (rel SE {rel}): {v} vs annulus mean {mean}",
                    r[k]
                );
                let sigma = 3.7;
                let phys = s.value_per_mm2(r[k] / sigma, sigma);
                assert!((phys / (sigma * sigma * v) - 1.0).abs() < 1e-12);
            }
        }
    }
    assert_eq!(p.slice(0.0, 1.0).unwrap().value_per_mfp2(1.0), 0.0);
    assert!(p.slice(1.5, 1.0).is_err());
    assert!(p.slice(0.5, -1.0).is_err());
    assert!(p.slice(f64::NAN, 1.0).is_err());
}

#[test]
fn round_trip_keeps_profiles_and_old_files_say_what_to_do() {
    let t = small();
    let back = ReflectanceTables::from_json(&t.to_json()).unwrap();
    // (The grid's derived floats may differ in the last bit through JSON; the data may not.)
    let (pb, pt) = (back.profiles().unwrap(), t.profiles().unwrap());
    assert_eq!(pb.annulus_mean_per_mfp2, pt.annulus_mean_per_mfp2);
    assert_eq!(pb.std_error_per_mfp2, pt.std_error_per_mfp2);
    let (a, tau, r) = (0.77, 0.8, 2.3);
    assert_eq!(
        back.profiles().unwrap().value_per_mfp2(a, tau, r).unwrap(),
        t.profiles().unwrap().value_per_mfp2(a, tau, r).unwrap()
    );
    let spec = BuildSpec {
        n_albedo: 4,
        n_tau: 4,
        tau_min: 0.5,
        tau_max_finite: 2.0,
        batch_photons: 256,
        min_batches: 4,
        max_batches: 8,
        profile_radii: None,
        ..BuildSpec::default()
    };
    let bare = build(&spec, None, &|_, _| {}).unwrap();
    assert!(!bare.has_profiles());
    let e = bare.profiles().unwrap_err().to_string();
    assert!(e.contains("tintlab table build"), "{e}");
}

mod props {
    use super::small;
    use proptest::prelude::*;
    use tintlab_optics::fibre::FibreSource;

    proptest! {
        /// Any (albedo, thickness, radius) in range gives a finite, non-negative profile and SE;
        /// anything out of range is an error, never a panic or NaN.
        #[test]
        fn slices_are_finite_and_non_negative(
            albedo in 0.0f64..=1.0,
            tau in prop_oneof![Just(f64::INFINITY), Just(0.0), 1e-4f64..1e5],
            r in prop_oneof![Just(0.0), 1e-9f64..1e4],
            sigma_t in 1e-3f64..1e3,
        ) {
            let p = small().profiles().unwrap();
            let s = p.slice(albedo, tau).unwrap();
            let v = s.value_per_mfp2(r);
            let e = s.std_error_per_mfp2(r);
            prop_assert!(v.is_finite() && v >= 0.0, "{v}");
            prop_assert!(e.is_finite() && e >= 0.0, "{e}");
            let m = s.value_per_mm2(r, sigma_t);
            prop_assert!(m.is_finite() && m >= 0.0, "{m}");
        }

        #[test]
        fn out_of_range_inputs_are_errors(
            albedo in prop_oneof![Just(f64::NAN), Just(-1e-9), 1.0000001f64..10.0],
            tau in prop_oneof![Just(f64::NAN), -10.0f64..-1e-12],
        ) {
            let p = small().profiles().unwrap();
            prop_assert!(p.slice(albedo, 1.0).is_err());
            prop_assert!(p.slice(0.5, tau).is_err());
        }

        /// A constant profile is kept at every radius, for any disk: the kernel integrates to
        /// the disk's area.
        #[test]
        fn fibre_keeps_a_constant(
            d in 1e-3f64..20.0,
            radii in proptest::collection::vec(0.0f64..50.0, 1..8),
        ) {
            let f = FibreSource::new(d, &radii).unwrap();
            for v in f.convolve(|_| 2.5) {
                prop_assert!((v - 2.5).abs() < 1e-8, "{v}");
            }
        }
    }
}
