//! Bad inputs give specific errors (never a panic), and runs are reproducible for a seed
//! whatever the thread count.

use tintlab_optics::monte_carlo::{simulate, ProfileGrid, Settings, Slab, Source};
use tintlab_optics::OpticsError;

fn err(slab: Slab, settings: Settings) -> String {
    match simulate(&slab, Source::NormalPencil, &settings) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("{slab:?} {settings:?} was accepted"),
    }
}

#[test]
fn bad_parameters_are_named() {
    let s = Settings::new(100, 1);
    assert!(err(Slab::new(1.2, 1.0, 1.0), s).contains("albedo"));
    assert!(err(Slab::new(-0.1, 1.0, 1.0), s).contains("albedo"));
    assert!(err(Slab::new(f64::NAN, 1.0, 1.0), s).contains("albedo"));
    assert!(err(Slab::new(0.5, 0.0, 1.0), s).contains("sigma_t"));
    assert!(err(Slab::new(0.5, f64::NAN, 1.0), s).contains("sigma_t"));
    assert!(err(Slab::new(0.5, 1.0, -1.0), s).contains("thickness"));
    assert!(err(Slab::new(0.5, 1.0, f64::NAN), s).contains("thickness"));
    assert!(err(Slab::new(0.5, 1.0, 1.0).with_n_slab(0.0), s).contains("n_slab"));
    assert!(err(Slab::new(1.0, 1.0, f64::INFINITY), s).contains("albedo 1"));
    assert!(err(Slab::new(0.5, 1.0, 1.0), Settings::new(0, 1)).contains("photons"));
    let bad_grid = Settings {
        profile: Some(ProfileGrid {
            dr_mm: 0.0,
            r_max_mm: 1.0,
        }),
        ..s
    };
    assert!(err(Slab::new(0.5, 1.0, 1.0), bad_grid).contains("dr_mm"));
    let bad_grid = Settings {
        profile: Some(ProfileGrid {
            dr_mm: 0.1,
            r_max_mm: f64::INFINITY,
        }),
        ..s
    };
    assert!(err(Slab::new(0.5, 1.0, 1.0), bad_grid).contains("r_max"));
    assert!(matches!(
        Slab::new(2.0, 1.0, 1.0).validate(),
        Err(OpticsError::InvalidParameter { name: "albedo", .. })
    ));
}

#[test]
fn edge_cases_run() {
    // No absorption in a finite slab: everything leaves, R + T = 1 - specular exactly per photon.
    let r = simulate(
        &Slab::new(1.0, 1.0, 2.0),
        Source::NormalPencil,
        &Settings::new(20_000, 1),
    )
    .unwrap();
    assert_eq!(r.absorbed.value, 0.0);
    assert!((r.specular + r.diffuse_reflectance.value + r.transmittance.value - 1.0).abs() < 1e-9);
    // No scattering: nothing comes back diffusely except the beam reflected by the bottom face.
    let r = simulate(
        &Slab::new(0.0, 1.0, 1.0),
        Source::NormalPencil,
        &Settings::new(20_000, 1),
    )
    .unwrap();
    let t_unscattered = (1.0 - r.specular) * (-1.0f64).exp();
    assert!((r.transmittance.value - t_unscattered).abs() < 4.0 * r.transmittance.std_error + 1e-3);
    // Zero thickness: a bare interface pair.
    let r = simulate(
        &Slab::new(0.5, 1.0, 0.0),
        Source::Device45,
        &Settings::new(1_000, 1),
    )
    .unwrap();
    assert_eq!(r.absorbed.value, 0.0);
    // One photon: a result, with an undefined (NaN) error rather than a panic.
    let r = simulate(
        &Slab::new(0.5, 1.0, 1.0),
        Source::NormalPencil,
        &Settings::new(1, 1),
    )
    .unwrap();
    assert_eq!(r.photons, 1);
}

#[test]
fn reproducible_for_a_seed_whatever_the_threads() {
    let slab = Slab::new(0.95, 1.0, 3.0);
    let settings = Settings {
        photons: 30_000,
        seed: 42,
        profile: Some(ProfileGrid {
            dr_mm: 0.2,
            r_max_mm: 5.0,
        }),
        cone_half_angle_deg: Some(5.0),
        log_profile: None,
        source_disk_diameter_mm: None,
    };
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| simulate(&slab, Source::Device45, &settings).unwrap())
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
    let other = simulate(
        &slab,
        Source::Device45,
        &Settings {
            seed: 43,
            ..settings
        },
    )
    .unwrap();
    assert_ne!(
        one.diffuse_reflectance.value,
        other.diffuse_reflectance.value
    );
}
