//! Building a (small) table end to end, re-checking it against independent runs, its file round
//! trip, and the loader's response to damaged files (property test: never a panic).

use std::sync::OnceLock;

use proptest::prelude::*;
use tintlab_optics::reflectance_table::{build, check, BuildSpec, Convention, ReflectanceTables};

fn small() -> &'static ReflectanceTables {
    static T: OnceLock<ReflectanceTables> = OnceLock::new();
    T.get_or_init(|| {
        // Profiles too (so damaged files exercise their loader), on the totals' photons.
        build(&small_spec(), Some("test".into()), &|_, _| {}).unwrap()
    })
}

/// The grid and stopping rule of [`small`]: 6 x 5 cells at 2 % SE, batches of 512 photons.
fn small_spec() -> BuildSpec {
    BuildSpec {
        n_albedo: 6,
        albedo_max: 0.999,
        n_tau: 5,
        tau_min: 0.1,
        tau_max_finite: 10.0,
        target_relative_se: 0.02,
        batch_photons: 512,
        profile_min_photons: 0,
        ..BuildSpec::default()
    }
}

#[test]
fn small_build_has_metadata_and_meets_its_target() {
    let t = small();
    assert_eq!(t.grid.n_albedo, 6);
    assert_eq!(t.grid.optical_thickness.len(), 5);
    assert_eq!(t.build.created.as_deref(), Some("test"));
    for c in Convention::ALL {
        let tab = t.table(c);
        for i in 0..6 {
            for j in 0..5 {
                let (r, se) = (tab.reflectance[i][j], tab.std_error[i][j]);
                assert!(
                    se <= (0.02 * r).max(t.build.absolute_se_floor)
                        || tab.photons[i][j] >= t.build.max_batches * t.build.batch_photons
                );
            }
            // The scattered reflectance grows with optical thickness (same albedo), up to the
            // semi-infinite one; the unscattered part (normal beam reflected by the bottom face)
            // fades instead.
            let scattered: Vec<f64> = (0..5)
                .map(|j| {
                    let tau = t.grid.optical_thickness[j].unwrap_or(f64::INFINITY);
                    tab.reflectance[i][j] - t.unscattered_reflectance(c, tau)
                })
                .collect();
            for j in 0..4 {
                let noise = 3.0 * tab.std_error[i][j].hypot(tab.std_error[i][j + 1]) + 1e-12;
                assert!(
                    scattered[j + 1] >= scattered[j] - noise,
                    "{c} row {i}: {scattered:?}"
                );
            }
        }
        // Albedo 0: nothing scatters; the device sees nothing, the normal beam only its own
        // reflection from the bottom face (exact closed form, against the simulation).
        for j in 0..5 {
            let tau = t.grid.optical_thickness[j].unwrap_or(f64::INFINITY);
            let u = t.unscattered_reflectance(c, tau);
            let (r, se) = (tab.reflectance[0][j], tab.std_error[0][j]);
            assert!(
                (r - u).abs() <= 4.0 * se + 1e-6,
                "{c} tau {tau}: {r} +- {se} vs {u}"
            );
        }
    }
}

#[test]
fn check_against_independent_runs() {
    let report = check(small(), 12, 3, &|_, _| {}).unwrap();
    assert_eq!(report.samples.len(), 12);
    // Independent streams: the stored and re-simulated values differ, but only by noise.
    assert!(report.samples.iter().any(|s| s.simulated != s.stored));
    assert!(report.max_abs_deviation_se < 4.0, "{report:?}");
    assert!(check(small(), 0, 3, &|_, _| {}).is_err());
}

#[test]
fn file_round_trip_and_validation() {
    let t = small();
    let text = t.to_json();
    let back = ReflectanceTables::from_json(&text).unwrap();
    // JSON keeps 17 significant digits; parsing may differ in the last bit.
    assert_eq!(back.grid.n_albedo, t.grid.n_albedo);
    assert_eq!(back.build, t.build);
    for c in Convention::ALL {
        let (a, b) = (&back.table(c), &t.table(c));
        assert_eq!(a.photons, b.photons);
        for (ra, rb) in a
            .reflectance
            .iter()
            .flatten()
            .zip(b.reflectance.iter().flatten())
        {
            assert!((ra - rb).abs() <= 1e-15 * rb.abs(), "{ra} vs {rb}");
        }
        assert!(
            (back.lookup(c, 0.77, 1.7).unwrap() - t.lookup(c, 0.77, 1.7).unwrap()).abs() < 1e-14
        );
    }
    // Unknown fields (a later version's per-cell profiles) are ignored by this reader.
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["tables"]["device_45_0"]["profiles"] = serde_json::json!([[1, 2], [3]]);
    assert!(ReflectanceTables::from_json(&v.to_string()).is_ok());
    // A newer format version is refused with advice.
    let mut w = v.clone();
    w["format_version"] = serde_json::json!(99);
    assert!(ReflectanceTables::from_json(&w.to_string())
        .unwrap_err()
        .to_string()
        .contains("table build"));
    // Wrong shapes and bad values are refused.
    let mut w = v.clone();
    w["tables"]["normal_diffuse_sce"]["reflectance"][2] = serde_json::json!([0.1]);
    assert!(ReflectanceTables::from_json(&w.to_string()).is_err());
    let mut w = v.clone();
    w["tables"]["normal_diffuse_sce"]["reflectance"][2][1] = serde_json::json!(-0.5);
    assert!(ReflectanceTables::from_json(&w.to_string()).is_err());
    let mut w = v;
    w["tables"].as_object_mut().unwrap().remove("device_45_0");
    assert!(ReflectanceTables::from_json(&w.to_string())
        .unwrap_err()
        .to_string()
        .contains("device_45_0"));
    assert!(ReflectanceTables::from_json("{").is_err());
    assert!(
        ReflectanceTables::load(std::path::Path::new("/nonexistent/tables.json"))
            .unwrap_err()
            .to_string()
            .contains("/nonexistent")
    );
}

#[test]
fn bad_build_specs_are_refused() {
    let bad = BuildSpec {
        n_albedo: 2,
        ..BuildSpec::default()
    };
    assert!(build(&bad, None, &|_, _| {}).is_err());
    let bad = BuildSpec {
        tau_min: 0.0,
        ..BuildSpec::default()
    };
    assert!(build(&bad, None, &|_, _| {}).is_err());
    let bad = BuildSpec {
        batch_photons: 0,
        ..BuildSpec::default()
    };
    assert!(build(&bad, None, &|_, _| {}).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    /// Damaged files (a byte replaced, or the text cut short) load or fail cleanly; when one still
    /// loads, lookups on it never panic.
    #[test]
    fn damaged_files_never_panic(pos in 0usize..100_000, byte in any::<u8>(), cut in any::<bool>()) {
        let text = small().to_json();
        let mut bytes = text.into_bytes();
        let pos = pos % bytes.len();
        if cut { bytes.truncate(pos) } else { bytes[pos] = byte }
        if let Ok(s) = String::from_utf8(bytes) {
            if let Ok(t) = ReflectanceTables::from_json(&s) {
                for c in Convention::ALL {
                    let _ = t.lookup(c, 0.7, 1.3);
                    let _ = t.invert(c, 0.1, f64::INFINITY);
                }
                if let Ok(p) = t.profiles() {
                    if let Ok(s) = p.slice(0.7, 1.3) {
                        let _ = s.value_per_mfp2(0.5) + s.std_error_per_mfp2(30.0);
                    }
                }
            }
        }
    }
}

#[test]
fn rebuilding_one_convention_keeps_the_rest_and_meets_the_fine_region_target() {
    use tintlab_optics::reflectance_table::{rebuild_convention, FineRegion};
    let base = small();
    let fine = FineRegion {
        albedo_min: 0.5,
        albedo_max: 1.0,
        tau_min: 0.5,
        tau_max: 5.0,
        target_relative_se: 0.005,
        profile_min_photons: 0,
    };
    let spec = BuildSpec {
        seed: 99,
        fine: Some(fine),
        ..small_spec()
    };
    let t = rebuild_convention(base, Convention::Device45_0, &spec, None, &|_, _| {}).unwrap();
    // The other convention and the profiles are the base's, untouched.
    assert_eq!(
        t.table(Convention::NormalDiffuseSce),
        base.table(Convention::NormalDiffuseSce)
    );
    let (a, tau, r) = (0.9, 1.0, 0.5);
    assert_eq!(
        t.profiles().unwrap().value_per_mfp2(a, tau, r).unwrap(),
        base.profiles().unwrap().value_per_mfp2(a, tau, r).unwrap()
    );
    let kept = t.build.kept_from_base.as_ref().unwrap();
    assert_eq!(kept.conventions, vec![Convention::NormalDiffuseSce]);
    assert!(kept.profiles);
    assert_eq!(t.build.fine, Some(fine));
    // The rebuilt one is new (another seed), and each cell met its own region's target.
    let (new, old) = (
        t.table(Convention::Device45_0),
        base.table(Convention::Device45_0),
    );
    assert_ne!(new, old);
    let cap = t.build.max_batches * t.build.batch_photons;
    let mut inside = 0;
    for i in 0..6 {
        for j in 0..5 {
            let albedo = t.grid.albedo[i];
            let tau_j = t.grid.optical_thickness[j].unwrap_or(f64::INFINITY);
            let is_fine = albedo >= 0.5 && (0.5..=5.0).contains(&tau_j);
            let (rel, floor) = if is_fine {
                inside += 1;
                (0.005, t.build.absolute_se_floor * 0.005 / 0.02)
            } else {
                (0.02, t.build.absolute_se_floor)
            };
            let (v, se) = (new.reflectance[i][j], new.std_error[i][j]);
            assert!(
                se <= (rel * v).max(floor) || new.photons[i][j] >= cap,
                "cell {i},{j} (fine {is_fine}): {v} +- {se}"
            );
            // Same physics as the base, within the two builds' noise.
            let d = (v - old.reflectance[i][j]).abs();
            assert!(
                d <= 5.0 * se.hypot(old.std_error[i][j]) + 1e-9,
                "cell {i},{j}: {v} vs {}",
                old.reflectance[i][j]
            );
        }
    }
    assert!(inside >= 4, "the test region must hold cells: {inside}");
    // The file round trip keeps the new metadata; an older file without it still loads.
    let back = ReflectanceTables::from_json(&t.to_json()).unwrap();
    assert_eq!(back.build, t.build);
    assert!(ReflectanceTables::from_json(&base.to_json())
        .unwrap()
        .build
        .kept_from_base
        .is_none());
    // With the base's own seed and stopping rule, the cells outside the fine region are copied,
    // and the result is exactly what a full build with the same fine region simulates.
    let same = BuildSpec {
        seed: BuildSpec::default().seed,
        ..spec.clone()
    };
    let reusing =
        rebuild_convention(base, Convention::Device45_0, &same, None, &|_, _| {}).unwrap();
    let kept = reusing.build.kept_from_base.as_ref().unwrap();
    assert_eq!(kept.reused_cells, 6 * 5 - inside);
    let full = build(&same, None, &|_, _| {}).unwrap();
    assert_eq!(
        reusing.table(Convention::Device45_0),
        full.table(Convention::Device45_0)
    );
    // A grid that differs from the base's, or a fine region coarser than the rest, is refused.
    let other_grid = BuildSpec {
        n_albedo: 7,
        ..spec.clone()
    };
    let e = rebuild_convention(base, Convention::Device45_0, &other_grid, None, &|_, _| {})
        .unwrap_err();
    assert!(e.to_string().contains("grid"), "{e}");
    let coarse = BuildSpec {
        fine: Some(FineRegion {
            target_relative_se: 0.05,
            ..fine
        }),
        ..spec
    };
    assert!(build(&coarse, None, &|_, _| {}).is_err());
}

#[test]
fn a_fine_region_rebuild_can_keep_everything_else_and_run_more_profile_photons() {
    use tintlab_optics::reflectance_table::{rebuild_convention, FineRegion};
    let base = small();
    let fine = FineRegion {
        albedo_min: 0.9,
        albedo_max: 1.0,
        tau_min: 1.0,
        tau_max: 10.0,
        target_relative_se: 0.02,
        profile_min_photons: 40_000,
    };
    let spec = BuildSpec {
        seed: 7,
        fine: Some(fine),
        keep_outside_fine: true,
        ..small_spec()
    };
    let t =
        rebuild_convention(base, Convention::NormalDiffuseSce, &spec, None, &|_, _| {}).unwrap();
    let (new, old) = (
        t.table(Convention::NormalDiffuseSce),
        base.table(Convention::NormalDiffuseSce),
    );
    let (pn, po) = (t.profiles().unwrap(), base.profiles().unwrap());
    let mut inside = 0;
    for i in 0..6 {
        for j in 0..5 {
            let albedo = t.grid.albedo[i];
            let tau_j = t.grid.optical_thickness[j].unwrap_or(f64::INFINITY);
            if albedo >= 0.9 && (1.0..=10.0).contains(&tau_j) {
                inside += 1;
                // Simulated again, with the region's profile photons.
                assert!(
                    new.photons[i][j] >= 40_000,
                    "cell {i},{j}: {}",
                    new.photons[i][j]
                );
                assert_ne!(new.reflectance[i][j], old.reflectance[i][j], "cell {i},{j}");
                let d = (new.reflectance[i][j] - old.reflectance[i][j]).abs();
                assert!(d <= 5.0 * new.std_error[i][j].hypot(old.std_error[i][j]));
            } else {
                // Copied: totals and the radial profile, bit for bit.
                assert_eq!(new.reflectance[i][j], old.reflectance[i][j], "cell {i},{j}");
                assert_eq!(new.photons[i][j], old.photons[i][j]);
                assert_eq!(
                    pn.annulus_mean_per_mfp2[i][j], po.annulus_mean_per_mfp2[i][j],
                    "profile of cell {i},{j}"
                );
            }
        }
    }
    assert!(inside >= 2, "the test region must hold cells: {inside}");
    let kept = t.build.kept_from_base.as_ref().unwrap();
    assert!(kept.outside_fine);
    assert_eq!(kept.reused_cells, 6 * 5 - inside);
    assert_eq!(kept.conventions, vec![Convention::Device45_0]);
    assert!(!kept.profiles, "the profiles were rebuilt (in the region)");
    assert_eq!(
        t.table(Convention::Device45_0),
        base.table(Convention::Device45_0)
    );
    let back = ReflectanceTables::from_json(&t.to_json()).unwrap();
    assert_eq!(back.build, t.build);
    // Keeping the rest needs a fine region.
    let no_region = BuildSpec { fine: None, ..spec };
    let e = rebuild_convention(
        base,
        Convention::NormalDiffuseSce,
        &no_region,
        None,
        &|_, _| {},
    )
    .unwrap_err();
    assert!(e.to_string().contains("fine region"), "{e}");
}
