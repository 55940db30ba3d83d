//! Profile SHAPES of the Monte Carlo simulator and of quantized diffusion, normalised over 1-10
//! mean free paths (the paper compares shapes only: eq. 9 divides each profile by its mean, since
//! the device's light-source intensity is unknown).
//!
//! Both profiles are compared as averages over annular windows of 1 mean free path (the MC
//! tallies annuli; the QD profile is averaged over the same annuli by Gauss-Legendre
//! quadrature), each divided by its mean over the whole range.

use tintlab_optics::monte_carlo::{simulate, ProfileGrid, Settings, Slab, Source};
use tintlab_optics::{QdParams, QuantizedDiffusion};

/// Annulus average of the QD profile over [r0, r1]: int R 2 pi r dr / (pi (r1^2 - r0^2)).
fn qd_annulus_mean(qd: &QuantizedDiffusion, r0: f64, r1: f64) -> f64 {
    // 8-point Gauss-Legendre on each of 8 sub-intervals: exact to far below the MC noise.
    const X: [f64; 4] = [
        0.1834346424956498,
        0.525_532_409_916_329,
        0.7966664774136267,
        0.9602898564975363,
    ];
    const W: [f64; 4] = [
        0.362_683_783_378_362,
        0.3137066458778873,
        0.2223810344533745,
        0.1012285362903763,
    ];
    let mut s = 0.0;
    let n = 8;
    let h = (r1 - r0) / f64::from(n);
    for k in 0..n {
        let mid = r0 + h * (f64::from(k) + 0.5);
        for (x, w) in X.iter().zip(W) {
            for r in [mid - 0.5 * h * x, mid + 0.5 * h * x] {
                s += w * 0.5 * h * r * qd.profile(r);
            }
        }
    }
    2.0 * s / (r1 * r1 - r0 * r0)
}

struct Case {
    albedo: f64,
    thickness_mm: Option<f64>,
    photons: u64,
    /// Largest |QD shape / MC shape - 1| beyond 3 MC standard errors, per window (see below).
    tolerance: f64,
}

/// Tolerances, established from these runs (sigma_t' = 1/mm, so 1 mm = 1 mean free path) and
/// what diffusion theory predicts: diffusion is exact only in the limit of many scatterings per
/// absorption length, so its error grows toward the source (low-order scattering) and with
/// absorption. Measured (seed 20261213), the normalised QD shape relative to MC per window:
///   a' = 0.99 semi-infinite: +1.4 % at 1-2 mfp, -0.3..-0.6 % at 3-7, -2.4 % at 8-9
///   a' = 0.99, 2 mfp slab:   +1.4 % at 1-2, -1.6 % at 3-5, within noise further out
///   a' = 0.95 semi-infinite: +1.2 % at 1-2, falling steadily to -4.1 % at 9-10
///   a' = 0.9 semi-infinite:  +1.0 % at 1-2, falling to -3.3 % at 7-8 and -6.7 % at 9-10
///   a' = 0.7 semi-infinite:  within 2 % to 5 mfp, -7 % and -15 % (noise 2-5 %) beyond
/// i.e. QD's profile falls slightly faster than transport's, more so with more absorption. The
/// MC noise per window (1 standard error) is 0.3-1.7 % (4.7 % at a' = 0.7, 9-10 mfp). A window
/// passes when |deviation| <= tolerance + 3 standard errors; the tolerances bound the systematic
/// part with about 1 % to spare: 2 % for a' = 0.99, 3 % for a' = 0.95, 5 % for a' = 0.9, and
/// 12 % for a' = 0.7, where the test documents how far diffusion is off rather than claiming
/// agreement (the paper's reason to take reflectance from Monte Carlo and to refine locally).
#[test]
fn qd_and_monte_carlo_profiles_have_the_same_shape() {
    let cases = [
        Case {
            albedo: 0.99,
            thickness_mm: None,
            photons: 1_000_000,
            tolerance: 0.02,
        },
        Case {
            albedo: 0.99,
            thickness_mm: Some(2.0),
            photons: 1_000_000,
            tolerance: 0.02,
        },
        Case {
            albedo: 0.95,
            thickness_mm: None,
            photons: 1_200_000,
            tolerance: 0.03,
        },
        Case {
            albedo: 0.9,
            thickness_mm: None,
            photons: 1_500_000,
            tolerance: 0.05,
        },
        Case {
            albedo: 0.7,
            thickness_mm: None,
            photons: 2_000_000,
            tolerance: 0.12,
        },
    ];
    let (r_lo, r_hi, window) = (1.0, 10.0, 1.0);
    let n_win = ((r_hi - r_lo) / window) as usize;
    for case in &cases {
        let sigma_t = 1.0;
        let slab = Slab::new(
            case.albedo,
            sigma_t,
            case.thickness_mm.unwrap_or(f64::INFINITY),
        );
        let settings = Settings {
            photons: case.photons,
            seed: 20261213,
            profile: Some(ProfileGrid {
                dr_mm: 0.1,
                r_max_mm: r_hi,
            }),
            cone_half_angle_deg: None,
            log_profile: None,
            source_disk_diameter_mm: None,
        };
        let mc = simulate(&slab, Source::NormalPencil, &settings).unwrap();
        let p = mc.profile.unwrap();
        let qd = QuantizedDiffusion::new(QdParams {
            albedo: case.albedo,
            sigma_t_per_mm: sigma_t,
            thickness_mm: case.thickness_mm,
            eta: 1.41,
        })
        .unwrap();

        // Window averages: MC bins are annuli [i dr, (i+1) dr) reported at their centres.
        let mut mc_win = vec![0.0; n_win];
        let mut mc_var = vec![0.0; n_win];
        let mut area = vec![0.0; n_win];
        for ((r, v), se) in p
            .r_mm
            .iter()
            .zip(&p.value_per_mm2)
            .zip(&p.std_error_per_mm2)
        {
            if *r < r_lo || *r >= r_hi {
                continue;
            }
            let k = ((r - r_lo) / window) as usize;
            let a = 2.0 * std::f64::consts::PI * r * p.dr_mm;
            mc_win[k] += v * a;
            // A packet leaves the top face at one place (partial internal reflection aside), so
            // the bins' errors are nearly independent and add in quadrature.
            mc_var[k] += (se * a).powi(2);
            area[k] += a;
        }
        let mc_mean: Vec<f64> = mc_win.iter().zip(&area).map(|(w, a)| w / a).collect();
        let mc_se: Vec<f64> = mc_var
            .iter()
            .zip(&area)
            .map(|(w, a)| w.sqrt() / a)
            .collect();
        let qd_mean: Vec<f64> = (0..n_win)
            .map(|k| {
                qd_annulus_mean(
                    &qd,
                    r_lo + window * k as f64,
                    r_lo + window * (k + 1) as f64,
                )
            })
            .collect();
        // Normalise each by its mean over the range (area-weighted, as the windows are annuli).
        let norm = |w: &[f64]| {
            w.iter().zip(&area).map(|(x, a)| x * a).sum::<f64>() / area.iter().sum::<f64>()
        };
        let (mc_norm, qd_norm) = (norm(&mc_mean), norm(&qd_mean));
        let mut worst: f64 = 0.0;
        let mut worst_beyond_noise: f64 = f64::NEG_INFINITY;
        let mut line = String::new();
        for k in 0..n_win {
            let dev = (qd_mean[k] / qd_norm) / (mc_mean[k] / mc_norm) - 1.0;
            let noise = mc_se[k] / mc_mean[k];
            line += &format!(
                " {:.0}-{:.0}:{:+.1}%(+-{:.1})",
                r_lo + window * k as f64,
                r_lo + window * (k + 1) as f64,
                100.0 * dev,
                100.0 * noise
            );
            worst = worst.max(dev.abs());
            worst_beyond_noise = worst_beyond_noise.max(dev.abs() - 3.0 * noise);
        }
        eprintln!(
            "a' {} d {:?}: worst {:.1} %, worst beyond 3 standard errors {:+.1} % |{line}",
            case.albedo,
            case.thickness_mm,
            100.0 * worst,
            100.0 * worst_beyond_noise
        );
        assert!(
            worst_beyond_noise < case.tolerance,
            "a' {} d {:?}: QD and MC profile shapes differ by {:.1} % (bound {:.0} %):{line}",
            case.albedo,
            case.thickness_mm,
            100.0 * worst,
            100.0 * case.tolerance
        );
    }
}
