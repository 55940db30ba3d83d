//! Five bands -> spectrum: the trainer against the shipped basis (computed by numpy), band
//! round trips, bounds, and the colour error on spectra held out of training.

use serde_json::Value;
use tintlab_color::{
    delta_e2000, ColorPipeline, Illuminant, LedBands, Observer, ReflectanceBasis,
    SpectralReconstructor, Spectrum,
};

fn public_set() -> Vec<Spectrum> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/color/reflectance_rawtoaces190.json");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["spectra"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(n, s)| {
            let vals: Vec<f64> = s
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            Spectrum::from_slice(&vals, n).unwrap()
        })
        .collect()
}

fn dot(a: &Spectrum, b: &Spectrum) -> f64 {
    a.0.iter().zip(&b.0).map(|(x, y)| x * y).sum()
}

/// The Rust PCA on the public set reproduces the shipped basis that numpy computed.
#[test]
fn trainer_reproduces_shipped_basis() {
    let set = public_set();
    assert_eq!(set.len(), 185);
    let shipped = ReflectanceBasis::rawtoaces190();
    let trained = ReflectanceBasis::train(&set, 10, "t", "t").unwrap();
    for i in 0..81 {
        assert!((trained.mean.0[i] - shipped.mean.0[i]).abs() < 1e-7);
    }
    for j in 0..10 {
        let c = dot(&trained.components[j], &shipped.components[j]);
        assert!(c > 1.0 - 1e-6, "component {j}: cosine {c}");
        assert!((trained.variances[j] / shipped.variances[j] - 1.0).abs() < 1e-6);
    }
    // Orthonormal.
    for a in 0..10 {
        for b in 0..10 {
            let d = dot(&trained.components[a], &trained.components[b]);
            assert!((d - if a == b { 1.0 } else { 0.0 }).abs() < 1e-10);
        }
    }
    // Serialises to the shipped format and back.
    let again = ReflectanceBasis::from_json_str(&trained.to_json(), "round trip").unwrap();
    assert_eq!(again.components.len(), 10);
}

#[test]
fn trainer_refuses_unusable_input() {
    let set = public_set();
    assert!(ReflectanceBasis::train(&set[..2], 1, "t", "t").is_err());
    assert!(ReflectanceBasis::train(&set[..5], 5, "t", "t").is_err());
    let same = vec![Spectrum::constant(0.5); 6];
    assert!(ReflectanceBasis::train(&same, 2, "t", "t").is_err());
}

struct Stats {
    mean: f64,
    p90: f64,
    max: f64,
}

fn stats(mut v: Vec<f64>) -> Stats {
    v.sort_by(f64::total_cmp);
    Stats {
        mean: v.iter().sum::<f64>() / v.len() as f64,
        p90: v[(v.len() * 9) / 10],
        max: *v.last().unwrap(),
    }
}

/// 5-fold cross-validation on the public set: train on 4/5, reconstruct each held-out spectrum
/// from its five band values, compare colours (D65, 2°). Five narrow LED bands (470-630 nm)
/// leave the spectrum's ends unobserved, so this is the pipeline's intrinsic colour error.
/// Measured: mean ΔE00 2.21, p90 4.17, max 7.75 (a numpy prototype of the same estimator gave
/// 2.27 / 4.45 / 9.3); every spectrum's bands are reproduced within 1e-3 (measured 3.3e-4),
/// including the 18 whose estimate needed the [0, 1] bounds.
#[test]
fn held_out_spectra_reconstruct_within_stated_delta_e() {
    let set = public_set();
    let bands = LedBands::device_default().unwrap();
    let mut de = Vec::new();
    let mut worst_residual: f64 = 0.0;
    let mut n_bounded = 0;
    for fold in 0..5 {
        let train: Vec<Spectrum> = set
            .iter()
            .enumerate()
            .filter(|(i, _)| i % 5 != fold)
            .map(|(_, s)| *s)
            .collect();
        let basis = ReflectanceBasis::train(&train, 10, "fold", "cv").unwrap();
        let p = ColorPipeline::new(
            Illuminant::D65,
            Observer::Cie1931TwoDegree,
            basis,
            bands.clone(),
        )
        .unwrap();
        for s in set
            .iter()
            .enumerate()
            .filter(|(i, _)| i % 5 == fold)
            .map(|(_, s)| s)
        {
            let b = bands.band_values(s);
            let r = p.reconstruct(&b).unwrap();
            assert!(r.converged);
            n_bounded += r.bounded as usize;
            assert!(r.spectrum.min() >= 0.0 && r.spectrum.max() <= 1.0);
            worst_residual = worst_residual.max(r.band_residual);
            de.push(delta_e2000(
                p.lab_from_spectrum(s),
                p.lab_from_spectrum(&r.spectrum),
            ));
        }
    }
    let n = de.len();
    let s = stats(de);
    eprintln!("held-out reconstruction ({n} spectra): ΔE00 mean {:.2} p90 {:.2} max {:.2}; band residual max {worst_residual:.1e}; {n_bounded} needed the bounds", s.mean, s.p90, s.max);
    assert!(s.mean <= 2.5 && s.p90 <= 5.0 && s.max <= 10.0);
    assert!(worst_residual <= 1e-3);
}

/// A chart measured elsewhere (ColorChecker, Ohta 1997) through the shipped basis.
#[test]
fn colorchecker_reconstructs_within_stated_delta_e() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/colorchecker_ohta_reference.json");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let p = ColorPipeline::with_defaults(Illuminant::D65, Observer::Cie1931TwoDegree).unwrap();
    let bands = LedBands::device_default().unwrap();
    let mut de = Vec::new();
    for (n, s) in v["spectra"].as_object().unwrap() {
        let vals: Vec<f64> = s
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let s = Spectrum::from_slice(&vals, n).unwrap();
        let lab = p.lab_from_bands(&bands.band_values(&s)).unwrap();
        de.push(delta_e2000(p.lab_from_spectrum(&s), lab));
    }
    let s = stats(de);
    eprintln!(
        "ColorChecker through bands: ΔE00 mean {:.2} p90 {:.2} max {:.2}",
        s.mean, s.p90, s.max
    );
    assert!(s.mean <= 3.0 && s.max <= 10.0);
}

/// Extreme band values (all black, all white, and combinations that overlapping bands make
/// unreachable with smooth spectra, such as green 0.9 beside cyan 0.02): the bound solver
/// converges and keeps the spectrum inside [0, 1]. Black and white are reachable and stay
/// within 0.005 of their bands; the unreachable ones are the nearest compromise (measured
/// residuals 0.28 and 0.15). Reachable spectra that need the bounds are covered by the
/// held-out test (18 of them, reproduced within 3.3e-4).
#[test]
fn bounds_hold_for_extreme_band_values() {
    let r = SpectralReconstructor::new(
        ReflectanceBasis::rawtoaces190(),
        LedBands::device_default().unwrap(),
    )
    .unwrap();
    for b in [
        [0.0; 5],
        [1.0; 5],
        [0.02, 0.02, 0.9, 0.02, 0.02],
        [0.9, 0.05, 0.05, 0.05, 0.9],
        [0.001, 0.002, 0.01, 0.6, 0.95],
    ] {
        let rec = r.reconstruct(&b).unwrap();
        eprintln!(
            "{b:?}: band residual {:.3} converged {} min {} max {}",
            rec.band_residual,
            rec.converged,
            rec.spectrum.min(),
            rec.spectrum.max()
        );
        assert!(rec.converged, "{b:?}");
        assert!(rec.spectrum.min() >= 0.0 && rec.spectrum.max() <= 1.0);
        let reachable = b == [0.0; 5] || b == [1.0; 5];
        assert!(
            rec.band_residual < if reachable { 0.005 } else { 0.35 },
            "{b:?}: residual {}",
            rec.band_residual
        );
    }
    // White bands give a white (L* ~ 100) and black bands a black.
    let p = ColorPipeline::with_defaults(Illuminant::D65, Observer::Cie1931TwoDegree).unwrap();
    let white = p.lab_from_bands(&[1.0; 5]).unwrap();
    assert!(white.l > 98.0 && white.chroma() < 3.0, "{white:?}");
    let black = p.lab_from_bands(&[0.0; 5]).unwrap();
    assert!(black.l < 2.0, "{black:?}");
}

#[test]
fn non_finite_band_values_are_refused_with_the_band_named() {
    let p = ColorPipeline::with_defaults(Illuminant::D50, Observer::Cie1931TwoDegree).unwrap();
    let e = p
        .lab_from_bands(&[0.5, f64::NAN, 0.5, 0.5, 0.5])
        .unwrap_err()
        .to_string();
    assert!(e.contains("cyan"), "{e}");
}

/// Grey bands give a neutral colour under every illuminant (adaptation to D65 works): the sRGB
/// components of a 50 % grey are equal within 0.01.
#[test]
fn grey_is_neutral_in_srgb_under_every_illuminant() {
    for ill in [
        Illuminant::D65,
        Illuminant::D50,
        Illuminant::A,
        Illuminant::Blackbody { kelvin: 4700.0 },
    ] {
        let p = ColorPipeline::with_defaults(ill, Observer::Cie1931TwoDegree).unwrap();
        let c = p.color_from_spectrum(&Spectrum::constant(0.5));
        assert!(
            (c.srgb.r - c.srgb.g).abs() < 1e-9 && (c.srgb.g - c.srgb.b).abs() < 1e-9,
            "{ill}: {:?}",
            c.srgb
        );
        let white = p.color_from_spectrum(&Spectrum::constant(1.0));
        assert!(
            white.srgb.in_gamut && (white.srgb.r - 1.0).abs() < 1e-9,
            "{ill}: {:?}",
            white.srgb
        );
    }
}

/// Independent check of the bound solver: the Karush-Kuhn-Tucker conditions, which are
/// sufficient for the optimum of a convex QP. At the returned weights w the spectrum satisfies
/// the bounds, and the objective's gradient g = Aᵀ(Aw - (b - Gm))/σ² + Λ⁻¹w is balanced by
/// non-negative multipliers on the active bounds, g + Σ λ_i c_i = 0, λ >= 0. The multipliers
/// are found here by accelerated projected gradient (FISTA) on ½|g + Cᵀλ|², not by the solver.
#[test]
fn bounded_solutions_satisfy_kkt_conditions() {
    use nalgebra::{DMatrix, DVector};
    let basis = ReflectanceBasis::rawtoaces190();
    let bands = LedBands::device_default().unwrap();
    let r = SpectralReconstructor::new(basis.clone(), bands.clone()).unwrap();
    let k = basis.components.len();
    let s2 = tintlab_color::reconstruct::DEFAULT_BAND_NOISE_SD.powi(2);
    let a = DMatrix::from_fn(5, k, |row, c| {
        bands
            .weights(row)
            .iter()
            .zip(&basis.components[c].0)
            .map(|(g, b)| g * b)
            .sum::<f64>()
    });
    let gm: Vec<f64> = (0..5)
        .map(|row| {
            bands
                .weights(row)
                .iter()
                .zip(&basis.mean.0)
                .map(|(g, m)| g * m)
                .sum()
        })
        .collect();
    let mut cases: Vec<[f64; 5]> = vec![
        [0.0; 5],
        [1.0; 5],
        [0.02, 0.02, 0.9, 0.02, 0.02],
        [0.9, 0.05, 0.05, 0.05, 0.9],
    ];
    for i in 0..40 {
        let t = i as f64 / 40.0;
        cases.push([
            0.05 + 0.9 * t,
            0.3 + 0.4 * (7.0 * t).sin().abs(),
            0.5 * (1.0 - t) + 0.1,
            0.2 + 0.7 * t * t,
            0.9 - 0.8 * t,
        ]);
    }
    let mut checked = 0;
    let mut worst: f64 = 0.0;
    for b in cases {
        let rec = r.reconstruct(&b).unwrap();
        if !rec.bounded {
            continue;
        }
        checked += 1;
        let w = DVector::from_vec(rec.weights.clone());
        let resid = &a * &w - DVector::from_iterator(5, (0..5).map(|i| b[i] - gm[i]));
        let mut g = a.transpose() * resid / s2;
        for j in 0..k {
            g[j] += w[j] / basis.variances[j];
        }
        // Active bounds (slack below 1e-9) as rows c_i of C (c = B_i for upper, -B_i for lower).
        let mut rows: Vec<Vec<f64>> = Vec::new();
        for i in 0..81 {
            let v = basis.mean.0[i] + (0..k).map(|j| basis.components[j].0[i] * w[j]).sum::<f64>();
            assert!(
                v > -1e-9 && v < 1.0 + 1e-9,
                "{b:?}: bound violated at sample {i}: {v}"
            );
            let col: Vec<f64> = (0..k).map(|j| basis.components[j].0[i]).collect();
            if v > 1.0 - 1e-9 {
                rows.push(col);
            } else if v < 1e-9 {
                rows.push(col.iter().map(|x| -x).collect());
            }
        }
        let m = rows.len();
        let ct = DMatrix::from_fn(k, m, |j, a| rows[a][j]);
        let lip = (ct.transpose() * &ct).norm(); // Frobenius >= spectral norm: a safe step.
        let (mut lam, mut y, mut t) = (DVector::zeros(m), DVector::zeros(m), 1.0f64);
        for _ in 0..50_000 {
            let grad = ct.transpose() * (&g + &ct * &y);
            let next = (&y - grad / lip).map(|v: f64| v.max(0.0));
            let t_next = (1.0 + (1.0 + 4.0 * t * t).sqrt()) / 2.0;
            y = &next + (&next - &lam) * ((t - 1.0) / t_next);
            lam = next;
            t = t_next;
        }
        let stationarity = (&g + &ct * &lam).norm() / g.norm().max(1.0);
        worst = worst.max(stationarity);
        assert!(
            stationarity < 1e-4,
            "{b:?}: KKT stationarity residual {stationarity:.2e} with {m} active bounds"
        );
    }
    eprintln!(
        "KKT check: {checked} bounded cases, worst relative stationarity residual {worst:.1e}"
    );
    assert!(checked >= 10);
}
