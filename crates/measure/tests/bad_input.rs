//! Bad input: each case gives an error naming the file and saying what to do, never a panic.

use std::path::Path;

use tintlab_measure::capture::{import_capture_path, ImportOptions};
use tintlab_measure::image::{read_exr, write_exr, write_frame, Frame, Image};
use tintlab_measure::simulate::{
    render_capture, BandTruth, DeviceSim, OutputFormat, RadialTable, SampleTruth, SimOptions,
};
use tintlab_measure::Measurement;
use tintlab_model::BANDS;

/// A test-only reference sample (eq. 8's asymptote), so these tests need no Monte Carlo.
fn sample() -> SampleTruth {
    let r: Vec<f64> = (0..400).map(|i| 0.025 + 0.05 * i as f64).collect();
    let v: Vec<f64> = r.iter().map(|r| (-0.8 * r).exp() / r).collect();
    SampleTruth {
        name: "reference".into(),
        thickness_mm: Some(10.0),
        eta: 1.41,
        bands: BANDS
            .iter()
            .map(|b| {
                (
                    *b,
                    BandTruth {
                        reflectance: 0.5,
                        reflectance_std_error: None,
                        profile: RadialTable::new(r.clone(), v.clone()).unwrap(),
                        albedo: None,
                        sigma_t_per_mm: None,
                    },
                )
            })
            .collect(),
        profile_source_diameter_mm: 0.0,
        source: "test reference profile".into(),
    }
}

fn capture(dir: &Path, format: OutputFormat) {
    let mut o = SimOptions::new(DeviceSim::new(120, 80, 0.1).unwrap());
    o.format = format;
    render_capture(&sample(), &o, dir).unwrap();
}

fn err(dir: &Path) -> String {
    import_capture_path(dir, &ImportOptions::default())
        .unwrap_err()
        .to_string()
}

fn edit_manifest(dir: &Path, from: &str, to: &str) {
    let p = dir.join("capture.toml");
    let t = std::fs::read_to_string(&p).unwrap();
    assert!(t.contains(from), "manifest has no '{from}'");
    std::fs::write(&p, t.replacen(from, to, 1)).unwrap();
}

#[test]
fn a_valid_capture_imports() {
    let d = tempfile::tempdir().unwrap();
    capture(d.path(), OutputFormat::Exr);
    let (m, _) = import_capture_path(d.path(), &ImportOptions::default()).unwrap();
    assert!((m.band(tintlab_model::Band::Red).reflectance / 0.5 - 1.0).abs() < 0.005);
}

#[test]
fn missing_band() {
    let d = tempfile::tempdir().unwrap();
    capture(d.path(), OutputFormat::Exr);
    edit_manifest(d.path(), "[bands.red", "[bands.rouge");
    let e = err(d.path());
    assert!(
        e.contains("capture.toml") && e.contains("unknown band 'rouge'"),
        "{e}"
    );
    edit_manifest(d.path(), "[bands.rouge", "[ignored.red");
    let e = err(d.path());
    assert!(e.contains("capture.toml"), "{e}");
}

#[test]
fn image_size_mismatch() {
    let d = tempfile::tempdir().unwrap();
    capture(d.path(), OutputFormat::Exr);
    write_exr(
        &d.path().join("green_reflectance.exr"),
        &Image::new(60, 40, vec![1.0; 2400]),
    )
    .unwrap();
    let e = err(d.path());
    assert!(
        e.contains("green_reflectance.exr") && e.contains("is 60x40 px") && e.contains("same size"),
        "{e}"
    );
}

#[test]
fn nan_inf_and_negative_pixels() {
    for (bad, want) in [
        (f32::NAN, "is NaN"),
        (f32::INFINITY, "is inf"),
        (-3.0, "negative"),
    ] {
        let d = tempfile::tempdir().unwrap();
        capture(d.path(), OutputFormat::Exr);
        let p = d.path().join("cyan_reflectance.exr");
        let mut img = read_exr(&p).unwrap();
        let (x, y) = (60, 40); // inside the sample patch
        img.data[y * img.width + x] = bad;
        write_exr(&p, &img).unwrap();
        let e = err(d.path());
        assert!(
            e.contains("cyan_reflectance.exr") && e.contains(want) && e.contains("sample patch"),
            "{e}"
        );
    }
    // On the profile scanline too.
    let d = tempfile::tempdir().unwrap();
    capture(d.path(), OutputFormat::Exr);
    let p = d.path().join("blue_profile.exr");
    let mut img = read_exr(&p).unwrap();
    img.data[40 * img.width + 50] = f32::NAN;
    write_exr(&p, &img).unwrap();
    let e = err(d.path());
    assert!(
        e.contains("blue_profile.exr") && e.contains("scanline"),
        "{e}"
    );
}

#[test]
fn fully_clipped_stack() {
    let d = tempfile::tempdir().unwrap();
    capture(d.path(), OutputFormat::Png);
    for k in 0..3 {
        write_frame(
            &d.path().join(format!("orange_reflectance_{k}.png")),
            &Frame {
                width: 120,
                height: 80,
                data: vec![65535; 9600],
            },
        )
        .unwrap();
    }
    let e = err(d.path());
    assert!(
        e.contains("orange_reflectance_0.png")
            && e.contains("fully clipped")
            && e.contains("shorter exposures"),
        "{e}"
    );
}

#[test]
fn fibre_outside_the_image() {
    let d = tempfile::tempdir().unwrap();
    capture(d.path(), OutputFormat::Exr);
    edit_manifest(
        d.path(),
        "fibre_px = [5.0, 40.0]",
        "fibre_px = [500.0, 40.0]",
    );
    let e = err(d.path());
    assert!(
        e.contains("capture.toml") && e.contains("lies outside the 120x80 px image"),
        "{e}"
    );
}

#[test]
fn missing_or_bad_thickness_in_a_manifest() {
    let d = tempfile::tempdir().unwrap();
    capture(d.path(), OutputFormat::Exr);
    edit_manifest(d.path(), "thickness_mm = 10.0", "thickness_mm = 0.0");
    assert!(err(d.path()).contains("positive number of mm"));
    edit_manifest(d.path(), "thickness_mm = 0.0", "");
    assert!(err(d.path()).contains("thickness_mm is missing"));
}

/// Measurement JSON files: the error names the file and the problem.
#[test]
fn bad_measurement_files() {
    let d = tempfile::tempdir().unwrap();
    capture(d.path(), OutputFormat::Exr);
    let (m, _) = import_capture_path(d.path(), &ImportOptions::default()).unwrap();
    let good = serde_json::to_value(&m).unwrap();
    type Edit = Box<dyn Fn(&mut serde_json::Value)>;
    let cases: Vec<(Edit, &str)> = vec![
        (
            Box::new(|v| {
                v["bands"]
                    .as_object_mut()
                    .unwrap()
                    .remove("red")
                    .map(|_| ())
                    .unwrap()
            }),
            "missing band(s) red",
        ),
        (
            Box::new(|v| v["bands"]["blue"]["profile"]["r_mm"][3] = serde_json::json!(0.1)),
            "not increasing at index 3",
        ),
        (
            Box::new(|v| {
                v["bands"]["blue"]["profile"] = serde_json::json!({"r_mm": [], "value": []});
            }),
            "profile is empty",
        ),
        (
            Box::new(|v| v["reflectance_convention"] = serde_json::json!("device_0_45")),
            "unknown reflectance convention 'device_0_45'",
        ),
        (
            Box::new(|v| {
                v.as_object_mut().unwrap().remove("thickness_mm");
            }),
            "\"thickness_mm\" is missing",
        ),
        (
            Box::new(|v| v["thickness_mm"] = serde_json::json!(-1.0)),
            "the thickness must be > 0 mm",
        ),
        (
            Box::new(|v| v["thickness_mm"] = serde_json::json!(0.0)),
            "the thickness must be > 0 mm",
        ),
        (
            // 1 mm typed in metres.
            Box::new(|v| v["thickness_mm"] = serde_json::json!(0.001)),
            "below the thinnest sample tintlab models (0.05 mm)",
        ),
        (
            Box::new(|v| v["bands"]["blue"]["reflectance"] = serde_json::json!(61.0)),
            "not 61 %",
        ),
    ];
    for (k, (edit, want)) in cases.iter().enumerate() {
        let mut v = good.clone();
        edit(&mut v);
        let p = d.path().join(format!("bad{k}.json"));
        std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
        let e = Measurement::read(&p).unwrap_err().to_string();
        assert!(
            e.contains(&format!("bad{k}.json")) && e.contains(want),
            "case {k}: expected '{want}' in: {e}"
        );
    }
    // NaN cannot be written in JSON; a NaN-like token is a parse error naming the file.
    let p = d.path().join("nan.json");
    std::fs::write(
        &p,
        serde_json::to_string(&good).unwrap().replacen(
            "\"reflectance\":",
            "\"reflectance\":NaN,\"x\":",
            1,
        ),
    )
    .unwrap();
    let e = Measurement::read(&p).unwrap_err().to_string();
    assert!(
        e.contains("nan.json") && e.contains("not a valid Measurement JSON"),
        "{e}"
    );
}
