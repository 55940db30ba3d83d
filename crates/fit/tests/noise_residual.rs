//! `sample_fit::profile_noise` and `noise_residual`, the residual a band's own measurement noise
//! gives: a closed form (a flat profile) and a second method (the mean E of eq. 9 over many
//! noisy realisations of a known profile, measured with `BandTarget` as the fits do).

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use tintlab_fit::distance::BandTarget;
use tintlab_fit::sample_fit::{noise_residual, profile_noise};
use tintlab_measure::{BandMeasurement, FitRange, Profile, Quality, ReflectanceConvention};

fn band(
    r_mm: Vec<f64>,
    value: Vec<f64>,
    se: Option<Vec<f64>>,
    rho_se: Option<f64>,
) -> BandMeasurement {
    let (r0, r1) = (r_mm[0], r_mm[r_mm.len() - 1]);
    BandMeasurement {
        reflectance: 0.4,
        reflectance_std_error: rho_se,
        profile: Profile {
            r_mm,
            value,
            std_error: se,
        },
        fit_range: FitRange::manual(r0, r1),
        quality: Quality::default(),
    }
}

fn gauss(rng: &mut Xoshiro256PlusPlus) -> f64 {
    use rand::RngExt;
    let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[test]
fn a_flat_profile_gives_a_ninth_of_the_squared_relative_error() {
    // c_i = 1 everywhere, the weights sum to one: E = (k / 3)^2 for a relative error k.
    let r: Vec<f64> = (0..20).map(|i| 1.0 + 0.25 * i as f64).collect();
    let v = vec![3.0; r.len()];
    let se: Vec<f64> = v.iter().map(|x| 0.02 * x).collect();
    let b = band(r, v, Some(se), Some(0.001));
    let e = profile_noise(&b);
    assert!((e - (0.02f64 / 3.0).powi(2)).abs() < 1e-15, "{e}");
    assert!((noise_residual(&b) - e - 1e-6).abs() < 1e-15);
}

#[test]
fn without_standard_errors_only_the_reflectance_counts() {
    let r: Vec<f64> = (0..5).map(|i| 1.0 + i as f64).collect();
    let b = band(r.clone(), vec![1.0; 5], None, None);
    assert_eq!(profile_noise(&b), 0.0);
    assert_eq!(noise_residual(&b), 0.0);
    let b = band(r, vec![1.0; 5], None, Some(0.002));
    assert!((noise_residual(&b) - 4e-6).abs() < 1e-18);
}

#[test]
fn agrees_with_the_mean_distance_of_noisy_realisations() {
    // A diffusion-like profile over two decades, 3 % noise near the source growing to 15 % in
    // the tail, as a Monte Carlo capture has.
    let r: Vec<f64> = (0..40).map(|i| 0.5 + 0.2 * i as f64).collect();
    let truth: Vec<f64> = r.iter().map(|x| (-1.2 * x).exp() / x).collect();
    let rel: Vec<f64> = (0..r.len())
        .map(|i| 0.03 + 0.12 * i as f64 / 39.0)
        .collect();
    let se: Vec<f64> = truth.iter().zip(&rel).map(|(v, k)| v * k).collect();
    let expected = profile_noise(&band(r.clone(), truth.clone(), Some(se.clone()), None));
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let n = 4000;
    let mut mean_e = 0.0;
    for _ in 0..n {
        let noisy: Vec<f64> = truth
            .iter()
            .zip(&rel)
            .map(|(v, k)| v * (1.0 + k * gauss(&mut rng)))
            .collect();
        let t = BandTarget::new(
            r.clone(),
            noisy,
            0.4,
            ReflectanceConvention::Device45_0,
            tintlab_fit::distance::ReflectanceWeighting::default(),
        )
        .unwrap();
        mean_e += t.distance_parts(&truth, 0.4).profile / n as f64;
    }
    println!("mean E {mean_e:.4e}, profile_noise {expected:.4e}");
    // First order, the mean's noise left out (each realisation is normalised by its own mean,
    // which takes out part of the noise: 0.93 here): within 10 % (the sampling error of 4000
    // realisations is ~2 %).
    assert!(
        (mean_e / expected - 1.0).abs() < 0.10,
        "mean E {mean_e:.3e} against {expected:.3e}"
    );
}
