//! The device simulator sees the sample through its fibre: the rendered profile is
//! the pencil-beam profile convolved with the fibre's disk, checked against an independent direct
//! 2-D quadrature over the disk; the capture records the fibre and the import carries it into the
//! Measurement; captures without the field (older manifests) still import, with a stated meaning.

use std::path::Path;

use tintlab_measure::capture::{import_capture_path, ImportOptions};
use tintlab_measure::simulate::{
    render_capture, seen_profile, DeviceSim, OutputFormat, RadialTable, SampleTruth, SimOptions,
};
use tintlab_measure::simulate_mc::BandParams;
use tintlab_measure::simulate_qd::sample_from_qd;
use tintlab_measure::Measurement;
use tintlab_model::{Band, BANDS};
use tintlab_optics::{QdOptions, QdParams, QuantizedDiffusion};

fn params(albedo: [f64; 5], sigma_t: [f64; 5]) -> [BandParams; 5] {
    std::array::from_fn(|i| BandParams {
        albedo: albedo[i],
        sigma_t_per_mm: sigma_t[i],
    })
}

/// The disk average 1/(pi a^2) int_disk R(|x - y|) dy at distance `r` from the disk's centre, by
/// brute force: polar coordinates (s, phi) about the centre, midpoint rule in s (the integrand
/// is smooth on the disk when r > a) and the trapezoid rule in phi (periodic: exponentially
/// accurate). Shares nothing with the ring-weight quadrature.
fn disk_average(r: f64, diameter_mm: f64, f: impl Fn(f64) -> f64) -> f64 {
    let a = 0.5 * diameter_mm;
    let (ns, nphi) = (240, 256);
    let mut sum = 0.0;
    for i in 0..ns {
        let s = a * (i as f64 + 0.5) / ns as f64;
        let mut ring = 0.0;
        for j in 0..nphi {
            let phi = std::f64::consts::TAU * j as f64 / nphi as f64;
            let (dx, dy) = (r - s * phi.cos(), s * phi.sin());
            ring += f((dx * dx + dy * dy).sqrt());
        }
        sum += ring / nphi as f64 * s;
    }
    // int_0^a s ds = a^2 / 2 normalises the area weights.
    sum * (a / ns as f64) / (0.5 * a * a)
}

fn qd(p: BandParams, thickness_mm: Option<f64>) -> QuantizedDiffusion {
    QuantizedDiffusion::new(QdParams {
        albedo: p.albedo,
        sigma_t_per_mm: p.sigma_t_per_mm,
        thickness_mm,
        eta: 1.41,
    })
    .unwrap()
}

#[test]
fn the_seen_profile_is_the_disk_average_of_the_pencil_profile() {
    // A dark thin slab (steep near field) and a bright thick one (long tail); 1 mm and 2 mm fibres.
    let cases = [
        (
            BandParams {
                albedo: 0.75,
                sigma_t_per_mm: 4.0,
            },
            Some(1.5),
        ),
        (
            BandParams {
                albedo: 0.99,
                sigma_t_per_mm: 1.5,
            },
            Some(20.0),
        ),
    ];
    let mut worst: f64 = 0.0;
    for (p, d) in cases {
        let truth =
            sample_from_qd("t", &[p; 5], d, 1.41, &[0.5; 5], 30.0, QdOptions::default()).unwrap();
        let pencil = &truth.bands[&Band::Green].profile;
        let model = qd(p, d);
        for diameter in [1.0, 2.0] {
            let seen = seen_profile(pencil, diameter, 0.8, 25.0, 0.02).unwrap();
            // Off the 0.02 mm grid, from 0.4 mm outside the disk's edge (the device's first
            // usable point is 0.4 mm beyond its 1 mm fibre's) to the far tail.
            for dr in [0.4071, 0.7345, 1.4, 2.833, 6.55, 14.4] {
                let r = 0.5 * diameter + dr;
                let reference = disk_average(r, diameter, |x| model.profile(x));
                let rel = seen.eval(r) / reference - 1.0;
                worst = worst.max(rel.abs());
                // Tolerance: the QD table's interpolation (2.5e-5), the ring weights (1e-5), the
                // 0.02 mm grid (1e-4) and the reference's midpoint rule (~1e-5).
                assert!(
                    rel.abs() < 2e-4,
                    "albedo {} d {d:?}, fibre {diameter} mm, r {r}: {} vs {reference} ({rel:e})",
                    p.albedo,
                    seen.eval(r)
                );
                // And the disk matters: the pencil profile differs by far more than that.
                let pencil_rel = model.profile(r) / reference - 1.0;
                if dr < 1.5 {
                    assert!(pencil_rel.abs() > 0.01, "r {r}: {pencil_rel:e}");
                }
            }
        }
    }
    eprintln!("worst relative difference from the 2-D quadrature: {worst:e}");
}

fn device() -> DeviceSim {
    DeviceSim::new(200, 120, 0.08).unwrap()
}

fn render(sample: &SampleTruth, fibre_mm: f64, noise: f64, dir: &Path) -> SimOptions {
    let mut device = device();
    device.fibre_diameter_mm = fibre_mm;
    let mut opts = SimOptions::new(device);
    opts.format = OutputFormat::Exr;
    opts.camera.noise_scale = noise;
    opts.seed = 3;
    render_capture(sample, &opts, dir).unwrap();
    opts
}

fn import(dir: &Path) -> Measurement {
    import_capture_path(
        dir,
        &ImportOptions {
            hash_sources: false,
            ..Default::default()
        },
    )
    .unwrap()
    .0
}

/// The imported profile's points vs `expect(r)` averaged over the 5 scanline rows, after the
/// best common scale (the LED's); the largest relative deviation.
fn shape_error(m: &Measurement, band: Band, opts: &SimOptions, expect: &RadialTable) -> f64 {
    let g = &opts.device.geometry;
    let p = &m.band(band).profile;
    let mut pairs = Vec::new();
    for (&r, &v) in p.r_mm.iter().zip(&p.value) {
        // The column whose mean scanline radius is r (columns are 1 px apart, radii increase).
        let dx = (0..opts.device.width_px)
            .map(|c| c as f64 - g.fibre_px[0])
            .filter(|dx| *dx >= 0.0)
            .min_by(|a, b| {
                let mean_r = |dx: f64| {
                    (-2..=2)
                        .map(|k| (dx * dx + (k * k) as f64).sqrt())
                        .sum::<f64>()
                        / 5.0
                        * g.mm_per_px
                };
                (mean_r(*a) - r).abs().total_cmp(&(mean_r(*b) - r).abs())
            })
            .unwrap();
        let e = (-2..=2)
            .map(|k| expect.eval((dx * dx + (k * k) as f64).sqrt() * g.mm_per_px))
            .sum::<f64>()
            / 5.0;
        pairs.push((v, e));
        if std::env::var("FIBRE_DEBUG").is_ok() {
            eprintln!("{band} r {r:.3} dx {dx} v {v:e} e {e:e} ratio {:e}", v / e);
        }
    }
    // Only down to 1e-4 of the first point (below, the 16-bit quantisation of even the longest
    // exposure dominates a noiseless capture).
    let first = pairs[0].1;
    let pairs: Vec<(f64, f64)> = pairs
        .into_iter()
        .filter(|(_, e)| *e > 1e-4 * first)
        .collect();
    assert!(pairs.len() >= 20, "{band}: {} points", pairs.len());
    let scale = pairs.iter().map(|(v, e)| v / e).sum::<f64>() / pairs.len() as f64;
    pairs
        .iter()
        .map(|(v, e)| (v / (scale * e) - 1.0).abs())
        .fold(0.0, f64::max)
}

#[test]
fn a_noiseless_capture_shows_the_convolved_profile_and_records_its_fibre() {
    let dir = tempfile::tempdir().unwrap();
    let p = params([0.8, 0.85, 0.9, 0.95, 0.98], [3.0, 3.0, 2.5, 2.0, 2.0]);
    let truth = sample_from_qd(
        "qd",
        &p,
        Some(3.0),
        1.41,
        &[0.4; 5],
        25.0,
        QdOptions::default(),
    )
    .unwrap();
    let opts = render(&truth, 1.0, 0.0, dir.path());
    let toml = std::fs::read_to_string(dir.path().join("capture.toml")).unwrap();
    assert!(toml.contains("fibre_diameter_mm = 1.0"), "{toml}");
    let m = import(dir.path());
    assert_eq!(m.provenance.fibre_diameter_mm, Some(1.0));
    assert!(m
        .provenance
        .notes
        .iter()
        .any(|n| n.contains("fibre of 1 mm diameter")));
    for b in BANDS {
        let pencil = &truth.bands[&b].profile;
        let seen = seen_profile(pencil, 1.0, 0.8, 25.0, 0.02).unwrap();
        let with_fibre = shape_error(&m, b, &opts, &seen);
        let as_pencil = shape_error(&m, b, &opts, pencil);
        // Noiseless: only the 16-bit quantisation of the merged stacks (< 0.2 %) is left.
        assert!(with_fibre < 2e-3, "{b}: {with_fibre:e}");
        assert!(
            as_pencil > 10.0 * with_fibre,
            "{b}: {as_pencil:e} vs {with_fibre:e}"
        );
    }
    // A pencil-beam capture of the same sample records 0 mm and shows the pencil profile.
    let dir0 = tempfile::tempdir().unwrap();
    let opts0 = render(&truth, 0.0, 0.0, dir0.path());
    let m0 = import(dir0.path());
    assert_eq!(m0.provenance.fibre_diameter_mm, Some(0.0));
    let pencil = &truth.bands[&Band::Red].profile;
    assert!(shape_error(&m0, Band::Red, &opts0, pencil) < 2e-3);
}

#[test]
fn old_captures_without_the_field_still_import() {
    let dir = tempfile::tempdir().unwrap();
    let p = params([0.9; 5], [2.0; 5]);
    let truth = sample_from_qd(
        "old",
        &p,
        Some(5.0),
        1.41,
        &[0.4; 5],
        20.0,
        QdOptions::default(),
    )
    .unwrap();
    render(&truth, 0.0, 1.0, dir.path());
    let path = dir.path().join("capture.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let old = text.replace("fibre_diameter_mm = 0.0\n", "");
    assert_ne!(old, text);
    // The simulator's own captures from before the field: pencil beam, said so.
    std::fs::write(&path, &old).unwrap();
    let m = import(dir.path());
    assert_eq!(m.provenance.fibre_diameter_mm, Some(0.0));
    assert!(
        m.provenance
            .notes
            .iter()
            .any(|n| n.contains("taken as a pencil beam")),
        "{:?}",
        m.provenance.notes
    );
    // A real device's manifest without the field: the device's 1 mm fibre.
    std::fs::write(
        &path,
        old.replace("simulated-contact-device", "contact-device-1"),
    )
    .unwrap();
    let m = import(dir.path());
    assert_eq!(m.provenance.fibre_diameter_mm, Some(1.0));
    assert!(m
        .provenance
        .notes
        .iter()
        .any(|n| n.contains("taken as the device's 1 mm fibre")));
    // A Measurement file from before the field reads as "not recorded" and round-trips.
    let mut doc: serde_json::Value = serde_json::from_str(&m.to_json_string()).unwrap();
    doc["provenance"]
        .as_object_mut()
        .unwrap()
        .remove("fibre_diameter_mm")
        .unwrap();
    let json = doc.to_string();
    let back = Measurement::from_json_str(&json).unwrap();
    assert_eq!(back.provenance.fibre_diameter_mm, None);
    // The shipped example is an import of a simulator capture of that time: a pencil beam.
    let example =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/examples/measurement.json");
    let ex = Measurement::read(&example).unwrap();
    assert_eq!(ex.provenance.fibre_diameter_mm, Some(0.0));
    assert!(ex
        .provenance
        .notes
        .iter()
        .any(|n| n.contains("taken as a pencil beam")));
    // ... and the same file from a real device stays "not recorded".
    let real = std::fs::read_to_string(&example)
        .unwrap()
        .replace("simulated-contact-device", "contact-device-1");
    assert_eq!(
        Measurement::from_json_str(&real)
            .unwrap()
            .provenance
            .fibre_diameter_mm,
        None
    );
    assert_eq!(
        Measurement::from_json_str(&back.to_json_string()).unwrap(),
        back
    );
}

#[test]
fn bad_fibres_are_refused_with_what_to_do() {
    let dir = tempfile::tempdir().unwrap();
    let p = params([0.9; 5], [2.0; 5]);
    let truth = sample_from_qd(
        "bad",
        &p,
        Some(5.0),
        1.41,
        &[0.4; 5],
        20.0,
        QdOptions::default(),
    )
    .unwrap();
    render(&truth, 1.0, 1.0, dir.path());
    let path = dir.path().join("capture.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    for bad in ["-1.0", "nan", "250.0"] {
        std::fs::write(
            &path,
            text.replace(
                "fibre_diameter_mm = 1.0",
                &format!("fibre_diameter_mm = {bad}"),
            ),
        )
        .unwrap();
        let e = import_capture_path(dir.path(), &ImportOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("capture.toml") && e.contains("geometry.fibre_diameter_mm"),
            "{bad}: {e}"
        );
    }
    // A Measurement with a bad recorded fibre.
    std::fs::write(&path, &text).unwrap();
    let mut m = import(dir.path());
    m.provenance.fibre_diameter_mm = Some(-0.5);
    let e = Measurement::from_json_str(&m.to_json_string())
        .unwrap_err()
        .to_string();
    assert!(e.contains("provenance.fibre_diameter_mm = -0.5"), "{e}");
    // Profiles of one disk cannot be shown through another fibre (no deconvolution).
    let mut disk = truth.clone();
    disk.profile_source_diameter_mm = 1.0;
    let mut device = device();
    device.fibre_diameter_mm = 0.5;
    let e = render_capture(&disk, &SimOptions::new(device), &dir.path().join("x"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("1 mm disk source") && e.contains("0.5 mm"),
        "{e}"
    );
    let mut device = self::device();
    device.fibre_diameter_mm = f64::NAN;
    assert!(render_capture(&truth, &SimOptions::new(device), &dir.path().join("y")).is_err());
}

/// Slow (2 x 5 bands x 2M photons, ~20 s CPU in release):
/// `cargo test --release -p tintlab-measure --test fibre -- --ignored --nocapture`
/// (`FIBRE_MC_PHOTONS=N` to change the photons). Measured: worst 2.6 % over 25 points.
#[test]
#[ignore]
fn the_monte_carlo_disk_source_agrees_with_the_convolved_pencil_beam() {
    // The two ways the simulator can show the fibre: photons entering through the disk (what
    // `simulate capture` does) and the pencil-beam run convolved by ring weights. Independent
    // runs (different photons), so they agree within their Monte Carlo noise: the smoothed
    // profiles' nodes have at most 2 % standard error each (2.8 % combined); 5 % allows that
    // with margin at the noisiest nodes (the optics crate's `fibre_source` test compares the
    // raw tallies more tightly).
    use tintlab_measure::simulate_mc::{sample_from_monte_carlo, McSettings};
    let p = params([0.85, 0.9, 0.95, 0.97, 0.99], [3.0, 2.5, 2.0, 2.0, 1.5]);
    let mc = |fibre_diameter_mm: f64, seed: u64| McSettings {
        profile_photons: std::env::var("FIBRE_MC_PHOTONS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(2_000_000),
        device_photons: 1_000,
        dr_mm: 0.05,
        r_max_mm: 8.0,
        seed,
        fibre_diameter_mm,
    };
    let disk = sample_from_monte_carlo("disk", &p, Some(4.0), 1.41, &mc(1.0, 5)).unwrap();
    let pencil = sample_from_monte_carlo("pencil", &p, Some(4.0), 1.41, &mc(0.0, 6)).unwrap();
    assert_eq!(disk.profile_source_diameter_mm, 1.0);
    assert_eq!(pencil.profile_source_diameter_mm, 0.0);
    let mut worst: f64 = 0.0;
    for b in BANDS {
        let seen = seen_profile(&pencil.bands[&b].profile, 1.0, 0.8, 8.0, 0.02).unwrap();
        for r in [0.95, 1.3, 1.8, 2.5, 3.5] {
            let rel = disk.bands[&b].profile.eval(r) / seen.eval(r) - 1.0;
            worst = worst.max(rel.abs());
            assert!(
                rel.abs() < 0.05,
                "{b}, r {r} mm: disk / convolved - 1 = {rel:+.4}"
            );
        }
    }
    eprintln!("worst |disk / convolved pencil - 1|: {worst:.4}");
}
