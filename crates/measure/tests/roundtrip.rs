//! Round trip: Monte Carlo truth -> device simulator -> capture folder -> import. The imported
//! reflectance must match the simulated rho within 0.5 % relative, and the imported profile the
//! simulated R_d(r) (averaged over the same scanline pixels, up to the unknown LED scale)
//! within its own standard errors, for bright and dark, thin and thick materials.

use std::path::Path;

use tintlab_measure::capture::{import_capture_path, ImportOptions};
use tintlab_measure::simulate::{render_capture, DeviceSim, OutputFormat, SampleTruth, SimOptions};
use tintlab_measure::simulate_mc::{sample_from_monte_carlo, BandParams, McSettings};
use tintlab_measure::{Measurement, QualityFlag, ReflectanceConvention};
use tintlab_model::BANDS;

fn params(albedo: [f64; 5], sigma_t: [f64; 5]) -> [BandParams; 5] {
    std::array::from_fn(|i| BandParams {
        albedo: albedo[i],
        sigma_t_per_mm: sigma_t[i],
    })
}

fn truth(name: &str, p: &[BandParams; 5], thickness: Option<f64>, seed: u64) -> SampleTruth {
    let mc = McSettings {
        profile_photons: 150_000,
        device_photons: 20_000,
        dr_mm: 0.05,
        r_max_mm: 18.0,
        seed,
        fibre_diameter_mm: 1.0,
    };
    sample_from_monte_carlo(name, p, thickness, 1.41, &mc).unwrap()
}

fn device() -> DeviceSim {
    DeviceSim::new(200, 120, 0.08).unwrap()
}

/// Import and compare with the truth; returns the measurement.
fn check(sample: &SampleTruth, format: OutputFormat, seed: u64, dir: &Path) -> Measurement {
    let mut opts = SimOptions::new(device());
    opts.format = format;
    opts.seed = seed;
    let record = render_capture(sample, &opts, dir).unwrap();
    let (m, diags) = import_capture_path(
        dir,
        &ImportOptions {
            hdr_dir: Some(dir.join("hdr")),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(m.reflectance_convention, ReflectanceConvention::Device45_0);
    assert_eq!(m.thickness_mm, sample.thickness_mm);
    let g = &opts.device.geometry;
    for b in BANDS {
        let t = &sample.bands[&b];
        let bm = m.band(b);
        // Reflectance: eq. 6 with drift correction must undo the simulated capture.
        let rel = bm.reflectance / t.reflectance - 1.0;
        assert!(
            rel.abs() < 0.005,
            "{} {b}: reflectance {} vs truth {} ({:+.3} %)",
            sample.name,
            bm.reflectance,
            t.reflectance,
            rel * 100.0
        );
        assert!(
            (diags[&b].led_drift / record.led_drift[&b] - 1.0).abs() < 0.01,
            "{b}: drift seen {} vs simulated {}",
            diags[&b].led_drift,
            record.led_drift[&b]
        );
        // Profile: the expected value of each point is R averaged over the scanline rows.
        let se = bm
            .profile
            .std_error
            .as_ref()
            .expect("a 5-row scanline gives standard errors");
        let rows: Vec<f64> = (-2..=2).map(|k| g.fibre_px[1] + k as f64).collect();
        let mut expect = Vec::new();
        for &r in &bm.profile.r_mm {
            // Recover the column from the mean radius (monotone in dx).
            let c = (0..opts.device.width_px)
                .map(|c| c as f64 - g.fibre_px[0])
                .filter(|dx| *dx >= 0.0)
                .min_by(|a, b| {
                    let ra = |dx: f64| {
                        rows.iter()
                            .map(|y| (dx * dx + (y - g.fibre_px[1]).powi(2)).sqrt())
                            .sum::<f64>()
                            / 5.0
                            * g.mm_per_px
                    };
                    (ra(*a) - r).abs().total_cmp(&(ra(*b) - r).abs())
                })
                .unwrap();
            expect.push(
                rows.iter()
                    .map(|y| {
                        t.profile
                            .eval((c * c + (y - g.fibre_px[1]).powi(2)).sqrt() * g.mm_per_px)
                    })
                    .sum::<f64>()
                    / 5.0,
            );
        }
        let v = &bm.profile.value;
        let w: Vec<f64> = se.iter().map(|s| 1.0 / (s * s).max(1e-300)).collect();
        let scale = (0..v.len()).map(|i| w[i] * v[i] * expect[i]).sum::<f64>()
            / (0..v.len())
                .map(|i| w[i] * expect[i] * expect[i])
                .sum::<f64>();
        let z: Vec<f64> = (0..v.len())
            .map(|i| (v[i] - scale * expect[i]) / se[i])
            .collect();
        let n = z.len() as f64;
        let mean_z2 = z.iter().map(|z| z * z).sum::<f64>() / n;
        let mean_z = z.iter().sum::<f64>() / n;
        // With standard errors estimated from 5 rows, z follows Student's t with 4 degrees of
        // freedom: E[z^2] = 2. A shape error of a few standard errors would push it far above.
        assert!(
            v.len() >= 20,
            "{} {b}: only {} profile points",
            sample.name,
            v.len()
        );
        assert!(
            mean_z2 < 4.0,
            "{} {b}: mean z^2 = {mean_z2:.2} over {} points",
            sample.name,
            v.len()
        );
        assert!(
            mean_z.abs() < 0.5,
            "{} {b}: mean z = {mean_z:.2}",
            sample.name
        );
        assert!(bm.fit_range.r1_mm > bm.fit_range.r0_mm);
        assert_ne!(
            bm.quality.flag,
            QualityFlag::Poor,
            "{} {b}: {:?}",
            sample.name,
            bm.quality
        );
    }
    // The written file reads back identically.
    let out = dir.join("measurement.json");
    m.write(&out).unwrap();
    assert_eq!(Measurement::read(&out).unwrap(), m);
    m
}

#[test]
fn bright_thick_png_stack() {
    let dir = tempfile::tempdir().unwrap();
    let s = truth(
        "bright thick",
        &params([0.995, 0.99, 0.985, 0.98, 0.975], [2.0; 5]),
        Some(20.0),
        11,
    );
    let m = check(&s, OutputFormat::Png, 5, dir.path());
    // Merged stacks were saved as EXR and every source file is hashed.
    assert!(dir.path().join("hdr/blue_profile.exr").is_file());
    assert!(m
        .provenance
        .source_files
        .iter()
        .all(|f| f.sha256.len() == 64));
}

#[test]
fn dark_semi_infinite_exr() {
    let dir = tempfile::tempdir().unwrap();
    let s = truth(
        "dark semi-infinite",
        &params([0.75, 0.8, 0.85, 0.9, 0.93], [4.0; 5]),
        None,
        12,
    );
    check(&s, OutputFormat::Exr, 6, dir.path());
}

#[test]
fn bright_thin_tiff_stack() {
    let dir = tempfile::tempdir().unwrap();
    let s = truth(
        "bright thin",
        &params([0.99, 0.99, 0.98, 0.98, 0.97], [1.5; 5]),
        Some(2.0),
        13,
    );
    check(&s, OutputFormat::Tiff, 7, dir.path());
}

#[test]
fn dark_thin_png_stack() {
    let dir = tempfile::tempdir().unwrap();
    let s = truth(
        "dark thin",
        &params([0.8, 0.85, 0.9, 0.92, 0.95], [3.0; 5]),
        Some(1.5),
        14,
    );
    check(&s, OutputFormat::Png, 8, dir.path());
}
