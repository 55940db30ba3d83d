//! `tintlab simulate capture` and `tintlab measure import|show` end to end: the built binary,
//! its JSON keys, and its errors on bad input.

use std::process::Command;

fn tintlab(args: &[&str]) -> std::process::Output {
    let log = std::env::temp_dir().join(format!("tintlab-cli-measure-{}.log", std::process::id()));
    Command::new(env!("CARGO_BIN_EXE_tintlab"))
        .args(args)
        .env("TINTLAB_LOG_FILE", log)
        .output()
        .expect("run tintlab")
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = tintlab(args);
    assert!(
        out.status.success(),
        "tintlab {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON document on stdout")
}

#[test]
fn simulate_import_show_round_trip() {
    let d = tempfile::tempdir().unwrap();
    let cap = d.path().join("cap");
    let cap_s = cap.to_str().unwrap();
    let sim = json(&[
        "simulate",
        "capture",
        "--albedo",
        "0.99,0.98,0.97,0.96,0.95",
        "--sigma-t",
        "2",
        "--thickness",
        "inf",
        "--out",
        cap_s,
        "--size",
        "160x100",
        "--mm-per-px",
        "0.1",
        "--photons",
        "60000",
        "--format",
        "exr",
        "--seed",
        "3",
        "--json",
    ]);
    assert!(sim["thickness_mm"].is_null());
    let out = d.path().join("m.json");
    let rep = json(&[
        "measure",
        "import",
        cap_s,
        "--out",
        out.to_str().unwrap(),
        "--fit-range",
        "red=1.5:5",
        "--json",
    ]);
    assert_eq!(rep["kind"], "capture");
    for b in ["blue", "cyan", "green", "orange", "red"] {
        let r = rep["bands"][b]["reflectance"].as_f64().unwrap();
        let t = sim["bands"][b]["device_reflectance"].as_f64().unwrap();
        assert!((r / t - 1.0).abs() < 0.005, "{b}: {r} vs {t}");
        assert!(rep["bands"][b]["fit_range"]["r0_mm"].is_number());
        assert!(rep["bands"][b]["quality"]["flag"].is_string());
    }
    assert_eq!(rep["bands"]["red"]["fit_range"]["source"], "manual");
    let shown = json(&["measure", "show", out.to_str().unwrap(), "--json"]);
    assert_eq!(shown["reflectance_convention"], "device_45_0");
    assert_eq!(shown["bands"]["red"]["fit_range"]["r1_mm"], 5.0);
    let text = tintlab(&["measure", "show", out.to_str().unwrap()]);
    assert!(
        text.status.success() && String::from_utf8_lossy(&text.stdout).contains("semi-infinite")
    );
}

#[test]
fn bad_input_is_a_clear_error() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("bad.json");
    std::fs::write(
        &p,
        r#"{"name": "x", "thickness_mm": 1, "reflectance_convention": "sce", "bands": {}}"#,
    )
    .unwrap();
    let out = tintlab(&["measure", "show", p.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success()
            && err.contains("bad.json")
            && err.contains("unknown reflectance convention 'sce'"),
        "{err}"
    );
    let out = tintlab(&[
        "measure",
        "import",
        d.path().join("nothing").to_str().unwrap(),
    ]);
    assert!(
        !out.status.success() && String::from_utf8_lossy(&out.stderr).contains("does not exist")
    );
    let out = tintlab(&[
        "simulate",
        "capture",
        "--albedo",
        "0.9,0.9",
        "--sigma-t",
        "1",
        "--thickness",
        "5",
        "--out",
        d.path().to_str().unwrap(),
    ]);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("five values"));
    let out = tintlab(&[
        "simulate",
        "capture",
        "--albedo",
        "1.5",
        "--sigma-t",
        "1",
        "--thickness",
        "5",
        "--out",
        d.path().join("bad-albedo").to_str().unwrap(),
        "--size",
        "80x60",
    ]);
    assert!(
        !out.status.success() && String::from_utf8_lossy(&out.stderr).contains("albedo"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = tintlab(&[
        "simulate",
        "capture",
        "--albedo",
        "0.9",
        "--sigma-t",
        "1",
        "--thickness=-2",
        "--out",
        d.path().to_str().unwrap(),
    ]);
    assert!(
        !out.status.success() && String::from_utf8_lossy(&out.stderr).contains("must be > 0 mm")
    );
}
