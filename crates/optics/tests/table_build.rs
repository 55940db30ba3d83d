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

/// [`small`] with one extra albedo node in its last interval for its two thick columns
/// (optical thickness 10 and semi-infinite), device convention.
fn refined() -> &'static ReflectanceTables {
    use tintlab_optics::reflectance_table::{refine_top, TopSpec};
    static T: OnceLock<ReflectanceTables> = OnceLock::new();
    T.get_or_init(|| {
        let spec = TopSpec {
            sub_intervals: 2,
            tau_max: f64::INFINITY,
            target_relative_se: 0.02,
            batch_photons: 512,
            ..TopSpec::default()
        };
        refine_top(
            small(),
            Convention::Device45_0,
            &spec,
            Some("test".into()),
            &|_, _| {},
        )
        .unwrap()
    })
}

#[test]
fn a_top_refinement_adds_nodes_in_the_thick_columns_and_keeps_everything_else() {
    let (base, t) = (small(), refined());
    let c = Convention::Device45_0;
    let r = t.table(c).top_refinement.as_ref().expect("refined");
    let g = &t.grid;
    // One node halfway (in sqrt(1 - albedo)) between the last two, for columns 3 (tau 10) and
    // 4 (semi-infinite).
    let (s_lo, s_hi) = ((1.0 - g.albedo[4]).sqrt(), (1.0 - g.albedo[5]).sqrt());
    assert_eq!(r.albedo.len(), 1);
    assert!((r.albedo[0] - (1.0 - (0.5 * (s_lo + s_hi)).powi(2))).abs() < 1e-12);
    assert_eq!((r.first_column, r.n_columns), (3, 2));
    assert_eq!(r.build.created.as_deref(), Some("test"));
    for jj in 0..2 {
        let (v, se) = (r.reflectance[0][jj], r.std_error[0][jj]);
        assert!(v > 0.0 && se <= 0.02 * v, "column {jj}: {v} +- {se}");
    }
    // The grid, the other convention and the profiles are the base's.
    assert_eq!(t.grid, base.grid);
    assert_eq!(
        t.table(Convention::NormalDiffuseSce),
        base.table(Convention::NormalDiffuseSce)
    );
    assert_eq!(t.table(c).reflectance, base.table(c).reflectance);
    assert!(t.has_profiles());
    // Through every node, the extra ones included.
    for (j, tau) in [(3, 10.0), (4, f64::INFINITY)] {
        for i in 0..g.n_albedo {
            let v = t.lookup(c, g.albedo[i], tau).unwrap();
            assert!((v - t.table(c).reflectance[i][j]).abs() < 1e-9, "{i} {j}");
        }
        let v = t.lookup(c, r.albedo[0], tau).unwrap();
        assert!(
            (v - r.reflectance[0][j - 3]).abs() < 1e-9,
            "extra node, column {j}"
        );
    }
    // Away from the extra nodes the interpolant is the base's: below albedo node 3 (the
    // tangent at node 4 now sees the extra node, which moves the interval before it too), and
    // in the last interval where the optical-thickness stencil has no refined column.
    for tau in [0.2, 1.0, 2.15, 10.0, 30.0, f64::INFINITY] {
        for a in [0.3, 0.7, 0.8] {
            let (v, w) = (
                t.lookup(c, a, tau).unwrap(),
                base.lookup(c, a, tau).unwrap(),
            );
            assert!((v - w).abs() < 1e-12, "albedo {a} tau {tau}: {v} vs {w}");
        }
    }
    for a in [0.97, 0.99] {
        let (v, w) = (
            t.lookup(c, a, 0.2).unwrap(),
            base.lookup(c, a, 0.2).unwrap(),
        );
        assert!((v - w).abs() < 1e-12, "albedo {a}: {v} vs {w}");
        let (v, w) = (
            t.lookup(c, a, 10.0).unwrap(),
            base.lookup(c, a, 10.0).unwrap(),
        );
        assert!(
            v != w,
            "albedo {a}: the refined column interpolates as before"
        );
    }
    // Inversion round-trips inside the refined interval.
    for a in [0.96, 0.98, 0.99, 0.995] {
        for tau in [10.0, 30.0, f64::INFINITY] {
            let v = t.lookup(c, a, tau).unwrap();
            let back = t.invert(c, v, tau).unwrap();
            assert!((back - a).abs() < 1e-9, "albedo {a} tau {tau}: back {back}");
        }
    }
    // The file keeps it; a rebuild of the convention carries it over.
    // (JSON parsing may differ in the last bit.)
    let again = ReflectanceTables::from_json(&t.to_json()).unwrap();
    let back = again.table(c).top_refinement.as_ref().expect("kept");
    assert_eq!((back.first_column, back.n_columns), (3, 2));
    assert_eq!(back.photons, r.photons);
    assert_eq!(back.build, r.build);
    for (x, y) in back.reflectance[0].iter().zip(&r.reflectance[0]) {
        assert!((x - y).abs() <= 1e-15 * y, "{x} vs {y}");
    }
    let (v, w) = (
        again.lookup(c, 0.99, 30.0).unwrap(),
        t.lookup(c, 0.99, 30.0).unwrap(),
    );
    assert!((v - w).abs() < 1e-14, "{v} vs {w}");
    let rebuilt = tintlab_optics::reflectance_table::rebuild_convention(
        t,
        c,
        &small_spec(),
        None,
        &|_, _| {},
    )
    .unwrap();
    assert_eq!(rebuilt.table(c).top_refinement.as_ref(), Some(r));
}

#[test]
fn bad_top_refinements_are_refused() {
    use tintlab_optics::reflectance_table::{refine_top, TopSpec};
    let c = Convention::Device45_0;
    let refuse = |spec: TopSpec, needle: &str| {
        let e = refine_top(small(), c, &spec, None, &|_, _| {})
            .unwrap_err()
            .to_string();
        assert!(e.contains(needle), "{e}");
    };
    refuse(
        TopSpec {
            sub_intervals: 1,
            ..TopSpec::default()
        },
        "2 to 64 parts",
    );
    refuse(
        TopSpec {
            tau_min: 2.0,
            ..TopSpec::default()
        },
        "share one random",
    );
    refuse(
        TopSpec {
            tau_min: 20.0,
            tau_max: 30.0,
            ..TopSpec::default()
        },
        "no optical-thickness node",
    );
    refuse(
        TopSpec {
            target_relative_se: 0.0,
            ..TopSpec::default()
        },
        "standard error must be > 0",
    );
    // A file whose extra nodes leave the last interval, or lack entries, does not load.
    let text = refined().to_json();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let top = &mut v["tables"]["device_45_0"]["top_refinement"];
    top["albedo"][0] = serde_json::json!(0.5);
    let e = ReflectanceTables::from_json(&v.to_string())
        .unwrap_err()
        .to_string();
    assert!(e.contains("top refinement is malformed"), "{e}");
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["tables"]["device_45_0"]["top_refinement"]["reflectance"][0]
        .as_array_mut()
        .unwrap()
        .pop();
    let e = ReflectanceTables::from_json(&v.to_string())
        .unwrap_err()
        .to_string();
    assert!(e.contains("top refinement is malformed"), "{e}");
}
