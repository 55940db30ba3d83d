//! The radial profile R_d(r) (per unit area, per unit incident power): integrated over the plane
//! (2 pi r dr) it gives the diffuse reflectance, up to the weight escaping beyond r_max; and
//! tracking the lateral position does not change the totals beyond their noise.

use tintlab_optics::monte_carlo::{simulate, ProfileGrid, Settings, Slab, Source};

#[test]
fn profile_integrates_to_diffuse_reflectance() {
    for (slab, source) in [
        (Slab::new(0.9, 2.0, f64::INFINITY), Source::NormalPencil),
        (Slab::new(0.99, 1.0, 3.0), Source::NormalPencil),
        (Slab::new(0.95, 1.5, f64::INFINITY), Source::Device45),
    ] {
        let grid = ProfileGrid {
            dr_mm: 0.05,
            r_max_mm: 60.0,
        };
        let settings = Settings {
            photons: 200_000,
            seed: 5,
            profile: Some(grid),
            cone_half_angle_deg: None,
            log_profile: None,
            source_disk_diameter_mm: None,
        };
        let r = simulate(&slab, source, &settings).unwrap();
        let p = r.profile.unwrap();
        assert_eq!(p.r_mm.len(), 1200);
        assert!((p.r_mm[0] - 0.025).abs() < 1e-12);
        let integral = p.integral();
        let rd = r.diffuse_reflectance.value;
        eprintln!("{slab:?}: integral {integral:.6} vs R_d {rd:.6}");
        // Same photons: the only difference is weight escaping beyond r_max (>= 60 mean free
        // paths away, far below 1e-4 of the reflectance for these albedos).
        assert!(integral <= rd + 1e-12);
        assert!(
            rd - integral < 1e-4 * rd,
            "lost {} beyond r_max",
            rd - integral
        );
        // The profile falls off with r (compare bins well separated relative to the noise).
        assert!(p.value_per_mm2[2] > p.value_per_mm2[40]);
        assert!(p.value_per_mm2[40] > p.value_per_mm2[200]);
        assert!(p
            .value_per_mm2
            .iter()
            .zip(&p.std_error_per_mm2)
            .all(|(v, s)| v.is_finite() && *v >= 0.0 && *s >= 0.0));
    }
}

#[test]
fn profile_tracking_leaves_totals_unchanged() {
    let slab = Slab::new(0.9, 1.0, 2.0);
    let plain = simulate(&slab, Source::NormalPencil, &Settings::new(400_000, 1)).unwrap();
    let settings = Settings {
        photons: 400_000,
        seed: 2,
        profile: Some(ProfileGrid {
            dr_mm: 0.1,
            r_max_mm: 10.0,
        }),
        cone_half_angle_deg: None,
        log_profile: None,
        source_disk_diameter_mm: None,
    };
    let tracked = simulate(&slab, Source::NormalPencil, &settings).unwrap();
    for (a, b) in [
        (plain.diffuse_reflectance, tracked.diffuse_reflectance),
        (plain.transmittance, tracked.transmittance),
    ] {
        let z = (a.value - b.value) / (a.std_error.hypot(b.std_error));
        assert!(z.abs() < 3.5, "{a:?} vs {b:?}");
    }
}
