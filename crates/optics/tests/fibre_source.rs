//! The fibre-disk convolution against independent references: the closed form of a
//! Gaussian at the disk's centre, a brute-force 2-D quadrature over the disk in its own polar
//! coordinates (a different parametrisation from the ring kernel), power conservation, and a
//! Monte Carlo run whose photons enter uniformly over the disk.

use tintlab_optics::fibre::FibreSource;
use tintlab_optics::monte_carlo::{simulate, LogProfileGrid, Settings, Slab, Source};

use std::f64::consts::PI;

/// Gauss-Legendre nodes and weights on [0, 1] (Golub-Welsch would be overkill: Newton on P_n).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-15 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        out.push((0.5 * (1.0 + x), 0.5 * w));
    }
    out
}

/// (1 / pi a^2) int_disk R(|x - y|) dy in the disk's polar coordinates (t, phi): Gauss-Legendre
/// in t, the trapezoid rule in phi (periodic, so it converges exponentially).
fn brute_force(r: f64, a: f64, profile: impl Fn(f64) -> f64, n_t: usize, n_phi: usize) -> f64 {
    let gl = gauss_legendre(n_t);
    let mut sum = 0.0;
    for &(u, w) in &gl {
        let t = a * u;
        let mut ring = 0.0;
        for j in 0..n_phi {
            let phi = 2.0 * PI * (j as f64 + 0.5) / n_phi as f64;
            let d2 = r * r + t * t - 2.0 * r * t * phi.cos();
            ring += profile(d2.max(0.0).sqrt());
        }
        sum += w * a * t * ring * 2.0 * PI / n_phi as f64;
    }
    sum / (PI * a * a)
}

fn gaussian(s: f64) -> impl Fn(f64) -> f64 {
    move |rho: f64| (-rho * rho / (2.0 * s * s)).exp() / (2.0 * PI * s * s)
}

#[test]
fn gaussian_at_the_centre_matches_the_closed_form() {
    // P(0) = (1 - exp(-a^2 / 2 s^2)) / (pi a^2): the Gaussian's mass inside the disk.
    for &(d, s) in &[(1.0, 0.3), (1.0, 0.02), (2.5, 1.0), (0.2, 5.0)] {
        let f = FibreSource::new(d, &[0.0]).unwrap();
        let a = 0.5 * d;
        let exact = -(-a * a / (2.0 * s * s)).exp_m1() / (PI * a * a);
        let got = f.convolve(gaussian(s))[0];
        // Narrow Gaussians (s = D / 50) are harder for the graded rule than any slab profile
        // (whose fall-off is exponential, not Gaussian): 3e-5 there, 1e-7 otherwise.
        let tol = if s < 0.1 * d { 3e-5 } else { 1e-7 };
        eprintln!("centre D {d} s {s}: rel error {:.2e}", got / exact - 1.0);
        assert!(
            (got / exact - 1.0).abs() < tol,
            "D {d} s {s}: {got} vs {exact}"
        );
    }
}

#[test]
fn gaussian_and_dark_profiles_match_a_brute_force_disk_quadrature() {
    let a = 0.5;
    let radii = [0.05, 0.3, 0.49, 0.5, 0.51, 0.7, 1.0, 2.0, 4.0];
    let f = FibreSource::new(2.0 * a, &radii).unwrap();
    // A broad and a narrow Gaussian (smooth: the brute force converges to ~1e-12).
    for s in [0.3, 0.05] {
        let got = f.convolve(gaussian(s));
        for (k, &r) in radii.iter().enumerate() {
            let reference = brute_force(r, a, gaussian(s), 400, 2000);
            eprintln!(
                "Gaussian s {s} r {r}: rel error {:.2e}",
                got[k] / reference - 1.0
            );
            let tol = if s < 0.1 { 3e-5 } else { 1e-6 } * reference + 1e-12;
            assert!(
                (got[k] - reference).abs() <= tol,
                "Gaussian s {s} at r {r}: {} vs {reference}",
                got[k]
            );
        }
    }
    // A dark slab's profile outside the fibre (what the device sees): exp(-mu rho) / rho with
    // mu = 20 /mm falls by e^-20 across the disk. Outside the disk the integrand is smooth.
    let mu = 20.0;
    let dark = |rho: f64| (-mu * rho).exp() / rho;
    let got = f.convolve(dark);
    for (k, &r) in radii.iter().enumerate().filter(|(_, r)| **r >= 0.7) {
        let reference = brute_force(r, a, dark, 600, 4000);
        eprintln!("dark r {r}: rel error {:.2e}", got[k] / reference - 1.0);
        assert!(
            (got[k] / reference - 1.0).abs() < 1e-5,
            "exp(-20 rho)/rho at r {r}: {} vs {reference}",
            got[k]
        );
    }
}

#[test]
fn convolution_conserves_power() {
    // int P 2 pi r dr = int R 2 pi rho d rho = 1 for a normalised Gaussian of s = 0.4 mm, D = 1 mm.
    let n = 4000;
    let r_max = 4.0;
    let radii: Vec<f64> = (0..n)
        .map(|i| (i as f64 + 0.5) * r_max / n as f64)
        .collect();
    let f = FibreSource::new(1.0, &radii).unwrap();
    let p = f.convolve(gaussian(0.4));
    let total: f64 = radii
        .iter()
        .zip(&p)
        .map(|(r, v)| 2.0 * PI * r * v * r_max / n as f64)
        .sum();
    assert!((total - 1.0).abs() < 1e-5, "{total}");
}

#[test]
fn monte_carlo_disk_source_matches_the_convolved_pencil_profile() {
    // Photons entering uniformly over a 1 mm disk (the simulator's own disk source) against the
    // ring-weight convolution of the pencil-beam profile of independent runs. The pencil profile
    // is tabulated in fine geometric annuli and interpolated log-log for the convolution;
    // a' = 0.95, sigma_t = 4 /mm, semi-infinite.
    let slab = Slab::new(0.95, 4.0, f64::INFINITY);
    let photons = 400_000;
    let mut pencil = Settings::new(photons, 7);
    pencil.log_profile = Some(LogProfileGrid {
        n_radii: 160,
        r_min_mm: 0.01,
        r_max_mm: 12.0,
    });
    let p = simulate(&slab, Source::NormalPencil, &pencil)
        .unwrap()
        .log_profile
        .unwrap();
    let (ln_r, ln_v): (Vec<f64>, Vec<f64>) = p
        .r_mm
        .iter()
        .zip(&p.value_per_mm2)
        .filter(|(_, v)| **v > 0.0)
        .map(|(r, v)| (r.ln(), v.ln()))
        .unzip();
    // Log-log linear between annuli; below the first, single scattering's 1/rho.
    let interp = |rho: f64| -> f64 {
        if rho < p.r_mm[0] {
            return ln_v[0].exp() * p.r_mm[0] / rho.max(1e-9);
        }
        let x = rho.ln();
        let k = ln_r.partition_point(|&q| q < x).clamp(1, ln_r.len() - 1);
        let t = (x - ln_r[k - 1]) / (ln_r[k] - ln_r[k - 1]);
        (ln_v[k - 1] + t * (ln_v[k] - ln_v[k - 1])).exp()
    };
    let mut disk = Settings::new(photons, 8);
    disk.source_disk_diameter_mm = Some(1.0);
    disk.profile = Some(tintlab_optics::monte_carlo::ProfileGrid {
        dr_mm: 0.05,
        r_max_mm: 3.5,
    });
    let d = simulate(&slab, Source::NormalPencil, &disk)
        .unwrap()
        .profile
        .unwrap();
    // Bins [i dr, (i + 1) dr) against the convolution at their centres (the bin-mean bias is
    // below 0.05 % here: the convolved profile falls like exp(-1.55 r / mm)).
    let bins = [2, 7, 12, 16, 20, 30, 40, 60];
    let centres: Vec<f64> = bins.iter().map(|&b| d.r_mm[b]).collect();
    let convolved = FibreSource::new(1.0, &centres).unwrap().convolve(interp);
    for (k, &b) in bins.iter().enumerate() {
        let (mc, se) = (d.value_per_mm2[b], d.std_error_per_mm2[b]);
        let tol = 0.02 * mc + 3.0 * se;
        assert!(
            (convolved[k] - mc).abs() <= tol,
            "r {}: convolved pencil {} vs disk-source MC {mc} +- {se}",
            centres[k],
            convolved[k]
        );
    }
}
