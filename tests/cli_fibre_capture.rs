//! Device captures seen through the 1 mm fibre, end to end through the built binary:
//! a capture simulated with the fibre, imported, and fitted with the default source (`measure
//! fit` without `--fibre-mm` takes the fibre the import recorded) gives back the simulated
//! parameters, for both profile models, while fitting it as a pencil beam (`--fibre-mm 0`) is
//! measurably worse when the fit range starts next to the fibre (0.97 mm from its centre, 0.47
//! mm from its edge).
//!
//! Two worlds: QD (the capture's truth is the QD forward model itself, pencil profiles the
//! simulator convolves with its fibre by ring weights: a model-consistent world, camera noise
//! only) fitted with `--profile-model qd`; and Monte Carlo (`tintlab simulate capture`: photons
//! enter through the fibre's disk, independent of the fitter's ring weights) fitted with
//! `--profile-model mc`, whose table carries its own 0.2-0.5 % profile error.

mod support;

use std::path::Path;

use support::cli::{fails_with, json, model_only_database};

use tintlab_fit::forward::{model_for, ProfileModel, SlabBand};
use tintlab_measure::simulate::{render_capture, DeviceSim, OutputFormat, SimOptions};
use tintlab_measure::simulate_mc::BandParams;
use tintlab_measure::simulate_qd::sample_from_qd;
use tintlab_measure::ReflectanceConvention;
use tintlab_model::BANDS;

const ALBEDO: [f64; 5] = [0.85, 0.9, 0.95, 0.98, 0.99];
const SIGMA_T_PER_MM: [f64; 5] = [3.0, 2.5, 2.0, 2.0, 1.5];
const THICKNESS_MM: f64 = 4.0;

/// `measure import` with every band's fit range starting at the first profile point next to
/// the fibre.
fn import(capture: &Path, out: &Path) -> serde_json::Value {
    let mut args = vec![
        "measure".to_string(),
        "import".into(),
        capture.display().to_string(),
        "--out".into(),
        out.display().to_string(),
        "--json".into(),
    ];
    for b in BANDS {
        args.push("--fit-range".into());
        args.push(format!("{b}=0.97:6"));
    }
    json(&args.iter().map(String::as_str).collect::<Vec<_>>())
}

#[derive(Debug)]
struct Fit {
    fibre_diameter_mm: f64,
    albedo: [f64; 5],
    sigma_t_per_mm: [f64; 5],
}

impl Fit {
    fn sigma_t_rel_err(&self) -> [f64; 5] {
        std::array::from_fn(|i| self.sigma_t_per_mm[i] / SIGMA_T_PER_MM[i] - 1.0)
    }
    fn mean_abs_sigma_t_err(&self) -> f64 {
        self.sigma_t_rel_err().iter().map(|e| e.abs()).sum::<f64>() / 5.0
    }
}

fn fit(measurement: &Path, extra: &[&str]) -> Fit {
    let m = measurement.display().to_string();
    let mut args = vec!["measure", "fit", m.as_str(), "--json"];
    args.extend(extra);
    let v = json(&args);
    let band = |i: usize, k: &str| v["bands"][BANDS[i].name()][k].as_f64().unwrap();
    Fit {
        fibre_diameter_mm: v["fibre_diameter_mm"].as_f64().unwrap(),
        albedo: std::array::from_fn(|i| band(i, "albedo")),
        sigma_t_per_mm: std::array::from_fn(|i| band(i, "sigma_t_per_mm")),
    }
}

fn pct(e: [f64; 5]) -> String {
    e.iter()
        .map(|e| format!("{:+.2} %", e * 100.0))
        .collect::<Vec<_>>()
        .join(", ")
}

#[test]
fn qd_world_through_the_fibre_is_recovered_and_a_pencil_fit_is_worse() {
    let dir = tempfile::tempdir().unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
    // The truth: the QD forward model (reflectance from the shipped Monte Carlo table), the QD
    // time grid the fitter uses (bin ratio 1.3).
    let model = model_for(ProfileModel::Qd, Some(1.0), &data).unwrap();
    let params: [BandParams; 5] = std::array::from_fn(|i| BandParams {
        albedo: ALBEDO[i],
        sigma_t_per_mm: SIGMA_T_PER_MM[i],
    });
    let rho: [f64; 5] = std::array::from_fn(|i| {
        model
            .reflectance(
                &SlabBand {
                    albedo: ALBEDO[i],
                    sigma_t_per_mm: SIGMA_T_PER_MM[i],
                    thickness_mm: Some(THICKNESS_MM),
                    eta: 1.41,
                },
                ReflectanceConvention::Device45_0,
            )
            .unwrap()
    });
    let options = tintlab_optics::QdOptions {
        bin_ratio: 1.3,
        ..Default::default()
    };
    let truth = sample_from_qd(
        "qd world",
        &params,
        Some(THICKNESS_MM),
        1.41,
        &rho,
        25.0,
        options,
    )
    .unwrap();
    let mut opts = SimOptions::new(DeviceSim::new(200, 120, 0.08).unwrap());
    opts.format = OutputFormat::Png;
    opts.seed = 21;
    let capture = dir.path().join("capture");
    let record = render_capture(&truth, &opts, &capture).unwrap();
    assert_eq!(record.fibre_diameter_mm, 1.0);
    assert!(record.profile_rendering.contains("convolved"));
    let m = dir.path().join("m.json");
    let rep = import(&capture, &m);
    assert_eq!(rep["fibre_diameter_mm"], 1.0);

    let fibre = fit(&m, &["--profile-model", "qd"]);
    let pencil = fit(&m, &["--profile-model", "qd", "--fibre-mm", "0"]);
    eprintln!(
        "QD world, sigma_t error: fibre {} | pencil {}",
        pct(fibre.sigma_t_rel_err()),
        pct(pencil.sigma_t_rel_err())
    );
    assert_eq!(fibre.fibre_diameter_mm, 1.0, "read from the measurement");
    assert_eq!(pencil.fibre_diameter_mm, 0.0);
    for i in 0..5 {
        // Model-consistent world, camera noise only: 0.5 % on sigma_t, 5e-4 on the albedo.
        let e = fibre.sigma_t_rel_err()[i];
        assert!(e.abs() < 0.005, "{}: sigma_t {e:+e}", BANDS[i]);
        let da = fibre.albedo[i] - ALBEDO[i];
        assert!(da.abs() < 5e-4, "{}: albedo {da:+e}", BANDS[i]);
    }
    assert!(
        pencil.mean_abs_sigma_t_err() > 0.006
            && pencil.mean_abs_sigma_t_err() > 3.0 * fibre.mean_abs_sigma_t_err(),
        "pencil {:?} vs fibre {:?}",
        pencil.sigma_t_rel_err(),
        fibre.sigma_t_rel_err()
    );
}

#[test]
fn monte_carlo_capture_through_the_fibre_is_recovered_by_the_mc_model() {
    let dir = tempfile::tempdir().unwrap();
    let capture = dir.path().join("capture");
    let cap = capture.display().to_string();
    let albedo = ALBEDO.map(|a| a.to_string()).join(",");
    let sigma_t = SIGMA_T_PER_MM.map(|s| s.to_string()).join(",");
    let thickness = THICKNESS_MM.to_string();
    let sim = json(&[
        "simulate",
        "capture",
        "--albedo",
        &albedo,
        "--sigma-t",
        &sigma_t,
        "--thickness",
        &thickness,
        "--size",
        "200x120",
        "--mm-per-px",
        "0.08",
        "--photons",
        "500000",
        "--seed",
        "3",
        "--out",
        &cap,
        "--json",
    ]);
    assert_eq!(sim["fibre_diameter_mm"], 1.0);
    let toml = std::fs::read_to_string(capture.join("capture.toml")).unwrap();
    assert!(toml.contains("fibre_diameter_mm = 1.0"));
    let m = dir.path().join("m.json");
    import(&capture, &m);

    let fibre = fit(&m, &["--profile-model", "mc"]);
    let pencil = fit(&m, &["--profile-model", "mc", "--fibre-mm", "0"]);
    let explicit = fit(&m, &["--profile-model", "mc", "--fibre-mm", "1"]);
    eprintln!(
        "MC world, sigma_t error: fibre {} | pencil {}",
        pct(fibre.sigma_t_rel_err()),
        pct(pencil.sigma_t_rel_err())
    );
    assert_eq!(fibre.fibre_diameter_mm, 1.0);
    assert_eq!(fibre.sigma_t_per_mm, explicit.sigma_t_per_mm);
    for i in 0..5 {
        // 500k photons per band and the table's own profile error: 2 % on sigma_t, 1e-3 on
        // the albedo.
        let e = fibre.sigma_t_rel_err()[i];
        assert!(e.abs() < 0.02, "{}: sigma_t {e:+e}", BANDS[i]);
        let da = fibre.albedo[i] - ALBEDO[i];
        assert!(da.abs() < 1e-3, "{}: albedo {da:+e}", BANDS[i]);
    }
    assert!(fibre.mean_abs_sigma_t_err() < 0.01, "{fibre:?}");
    // The pencil beam, fitted to the same data (same noise, so the comparison is paired),
    // returns a larger sigma_t in every band (measured +0.8 to +1.5 % over three seeds): the
    // systematic error of ignoring the disk, beside which the fibre fit's errors are noise.
    for (i, b) in BANDS.iter().enumerate() {
        let shift = pencil.sigma_t_per_mm[i] / fibre.sigma_t_per_mm[i] - 1.0;
        assert!(shift > 0.006, "{b}: pencil - fibre {shift:+e}");
    }
    assert!(pencil.mean_abs_sigma_t_err() > fibre.mean_abs_sigma_t_err());
}

#[test]
fn a_pencil_beam_capture_is_fitted_as_one_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let capture = dir.path().join("capture");
    let cap = capture.display().to_string();
    let sim = json(&[
        "simulate",
        "capture",
        "--albedo",
        "0.9",
        "--sigma-t",
        "2",
        "--thickness",
        "5",
        "--size",
        "120x80",
        "--mm-per-px",
        "0.1",
        "--photons",
        "100000",
        "--fibre-mm",
        "0",
        "--out",
        &cap,
        "--json",
    ]);
    assert_eq!(sim["fibre_diameter_mm"], 0.0);
    let m = dir.path().join("m.json");
    let text = support::cli::ok(&["measure", "import", &cap, "--out", &m.display().to_string()]);
    assert!(
        text.contains("profile source: pencil beam (0 mm)"),
        "{text}"
    );
    let default = fit(&m, &["--profile-model", "qd"]);
    let explicit = fit(&m, &["--profile-model", "qd", "--fibre-mm", "0"]);
    assert_eq!(default.fibre_diameter_mm, 0.0);
    assert_eq!(default.sigma_t_per_mm, explicit.sigma_t_per_mm);
    // The option still wins over the recorded source.
    assert_eq!(
        fit(&m, &["--profile-model", "qd", "--fibre-mm", "1"]).fibre_diameter_mm,
        1.0
    );
    for bad in ["-1", "nan", "30"] {
        fails_with(
            &[
                "simulate",
                "capture",
                "--albedo",
                "0.9",
                "--sigma-t",
                "2",
                "--thickness",
                "5",
                "--out",
                &cap,
                "--json",
                &format!("--fibre-mm={bad}"),
            ],
            "--fibre-mm",
        );
    }
}

#[test]
fn pigments_fit_takes_the_fibre_its_measurements_record() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("db.json");
    let dbs = db.display().to_string();
    let mut doc = model_only_database(&dbs, "2", &["--profile-model", "qd", "--fibre-mm", "0"]);
    let set_fibre = |doc: &mut serde_json::Value, first: f64, rest: f64| {
        for (k, s) in doc["samples"]
            .as_array_mut()
            .unwrap()
            .iter_mut()
            .enumerate()
        {
            s["measurement"]["provenance"]["fibre_diameter_mm"] =
                serde_json::json!(if k == 0 { first } else { rest });
        }
    };
    // Measurements of two different sources cannot share one forward model.
    set_fibre(&mut doc, 1.0, 0.0);
    let mixed = dir.path().join("mixed.json");
    std::fs::write(&mixed, doc.to_string()).unwrap();
    let set = dir.path().join("set.json").display().to_string();
    fails_with(
        &[
            "pigments",
            "fit",
            &mixed.display().to_string(),
            "--out",
            &set,
            "--json",
        ],
        "different profile fibres (1 mm, 0 mm); pass --fibre-mm",
    );
    // All recorded as pencil beams (as simulated): fitted as pencil beams without --fibre-mm.
    set_fibre(&mut doc, 0.0, 0.0);
    let pencil = dir.path().join("pencil.json");
    std::fs::write(&pencil, doc.to_string()).unwrap();
    let fit = json(&[
        "pigments",
        "fit",
        &pencil.display().to_string(),
        "--out",
        &set,
        "--profile-model",
        "qd",
        "--no-joint",
        "--json",
    ]);
    let model = fit["model"].as_str().unwrap();
    assert!(!model.contains("fibre"), "{model}");
    let fit = json(&[
        "pigments",
        "fit",
        &pencil.display().to_string(),
        "--out",
        &set,
        "--profile-model",
        "qd",
        "--no-joint",
        "--force",
        "--fibre-mm",
        "1",
        "--json",
    ]);
    assert!(fit["model"].as_str().unwrap().contains("fibre 1 mm"));
}
