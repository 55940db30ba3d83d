//! The device-geometry estimator (next-event estimation towards the camera at 0 degrees) against
//! plain angular binning of the packets that escape within a narrow cone around 0 degrees. Both
//! estimate the same BRDF f_r(45 -> 0); binning has no derivation to get wrong (only a small
//! bias from averaging f_r over the cone) but much more noise. Cases cover a semi-infinite slab, a
//! thin slab (light reaching the camera after a reflection at the bottom face) and a thin slab on a
//! high-index backing (bottom reflection 13 % at normal incidence), where the geometric series of
//! bottom and top reflections in the estimator matters.

use tintlab_optics::monte_carlo::{simulate, Settings, Slab, Source};

fn compare(slab: Slab, photons: u64, seed: u64) {
    let settings = Settings {
        photons,
        seed,
        profile: None,
        cone_half_angle_deg: Some(6.0),
        log_profile: None,
        source_disk_diameter_mm: None,
    };
    let r = simulate(&slab, Source::Device45, &settings).unwrap();
    let dev = r.device.unwrap();
    let binned = dev.binned.unwrap();
    let (nee, bin) = (dev.reflectance, binned.reflectance);
    // The two estimates share photons (positively correlated), so this combined error is an upper
    // bound on the error of their difference.
    let se = (nee.std_error.powi(2) + bin.std_error.powi(2)).sqrt();
    let z = (bin.value - nee.value) / se;
    eprintln!(
        "albedo {} tau {}: rho NEE {:.5} +- {:.5}, binned (6 deg) {:.5} +- {:.5}, z = {z:+.2}",
        slab.albedo,
        slab.optical_thickness(),
        nee.value,
        nee.std_error,
        bin.value,
        bin.std_error
    );
    assert!(
        z.abs() < 3.0,
        "NEE and binning disagree by {z:.2} standard errors"
    );
    // The point of next-event estimation: far less noise than binning for the same photons.
    assert!(
        nee.std_error < 0.35 * bin.std_error,
        "NEE error {} vs binned {}",
        nee.std_error,
        bin.std_error
    );
    assert!(nee.value > 0.0 && nee.value.is_finite());
}

#[test]
fn next_event_matches_binning_semi_infinite() {
    compare(Slab::new(0.95, 1.0, f64::INFINITY), 1_500_000, 11);
}

#[test]
fn next_event_matches_binning_thin_slab() {
    compare(Slab::new(0.9, 1.0, 1.0), 2_000_000, 12);
}

#[test]
fn next_event_matches_binning_with_reflective_backing() {
    let mut slab = Slab::new(0.7, 2.0, 0.25);
    slab.n_below = 3.0;
    compare(slab, 2_500_000, 13);
}

/// rho = pi f_r / (F_t(45) F_t(0)) (eq. 6): the conversion itself, with the Fresnel transmissions
/// from the Fresnel module.
#[test]
fn rho_is_pi_brdf_over_fresnel_transmissions() {
    let slab = Slab::new(0.8, 1.0, 2.0);
    let r = simulate(&slab, Source::Device45, &Settings::new(20_000, 3)).unwrap();
    let dev = r.device.unwrap();
    let ft45 =
        1.0 - tintlab_optics::fresnel::reflectance(1.0, 1.41, std::f64::consts::FRAC_1_SQRT_2);
    let ft0 = 1.0 - tintlab_optics::fresnel::reflectance(1.0, 1.41, 1.0);
    assert!((dev.fresnel_transmission_product - ft45 * ft0).abs() < 1e-12);
    assert!(
        (dev.reflectance.value - std::f64::consts::PI * dev.brdf_per_sr.value / (ft45 * ft0)).abs()
            < 1e-12
    );
    assert!((r.specular - (1.0 - ft45)).abs() < 1e-12);
}
