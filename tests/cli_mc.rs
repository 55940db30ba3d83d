//! `tintlab mc` end to end: the JSON contract, reproducibility, the readable output
//! and clear errors for bad arguments.

mod support;
use support::cli::{fails_with, json, run as tintlab, with_options};

const BASE: [&str; 7] = [
    "mc",
    "--albedo",
    "0.9",
    "--sigma-t",
    "2",
    "--photons",
    "40000",
];

#[test]
fn normal_source_json_has_the_documented_keys() {
    let mut args = BASE.to_vec();
    args.extend([
        "--thickness",
        "1.5",
        "--dr",
        "0.25",
        "--r-max",
        "2",
        "--json",
    ]);
    let v = json(&args);
    for k in [
        "specular",
        "diffuse_reflectance",
        "transmittance",
        "absorbed",
    ] {
        assert!(v[k].is_f64(), "{k}: {v}");
        assert!(v["std_error"][k].is_f64(), "std_error.{k}");
    }
    assert!(
        v.get("device_reflectance").is_none(),
        "device_reflectance only for the device source"
    );
    assert_eq!(v["photons"], 40000);
    let r = v["profile"]["r_mm"].as_array().unwrap();
    let val = v["profile"]["value"].as_array().unwrap();
    assert_eq!(r.len(), 8);
    assert_eq!(val.len(), 8);
    assert!((r[0].as_f64().unwrap() - 0.125).abs() < 1e-12);
    let total: f64 = [
        "specular",
        "diffuse_reflectance",
        "transmittance",
        "absorbed",
    ]
    .iter()
    .map(|k| v[*k].as_f64().unwrap())
    .sum();
    assert!((total - 1.0).abs() < 0.01, "energy {total}");
    assert!((v["specular"].as_f64().unwrap() - 0.0289423).abs() < 1e-6);
}

#[test]
fn device_source_semi_infinite_and_reproducible() {
    let mut args = BASE.to_vec();
    args.extend([
        "--thickness",
        "inf",
        "--source",
        "device",
        "--seed",
        "7",
        "--json",
    ]);
    let a = json(&args);
    let rho = a["device_reflectance"].as_f64().unwrap();
    assert!(rho > 0.2 && rho < 0.4, "rho {rho}");
    assert!(a["std_error"]["device_reflectance"].as_f64().unwrap() > 0.0);
    assert_eq!(a["transmittance"], 0.0);
    let b = json(&args);
    assert_eq!(a["device_reflectance"], b["device_reflectance"]);
    assert_eq!(a["profile"], b["profile"]);
}

#[test]
fn readable_summary() {
    let mut args = BASE.to_vec();
    args.extend(["--thickness", "2"]);
    let out = tintlab(&args);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("diffuse reflectance") && text.contains("1/mm") && text.contains("2 mm"),
        "{text}"
    );
}

#[test]
fn bad_arguments_give_clear_errors() {
    let base = [
        "mc",
        "--albedo",
        "0.5",
        "--sigma-t",
        "1",
        "--thickness",
        "1",
    ];
    // (changes to base, what the error must mention)
    #[rustfmt::skip]
    let cases: &[(&[&str], &str)] = &[
        (&["--albedo", "1.2"], "albedo"),
        (&["--albedo", "-0.5"], "albedo"),
        (&["--albedo", "NaN"], "albedo"),
        (&["--photons", "0"], "photons"),
        (&["--dr", "0"], "dr"),
        (&["--eta", "-1"], "n_slab"),
        (&["--thickness", "-2"], "thickness"),
        (&["--thickness", "thick"], "thickness"),
        (&["--sigma-t", "0"], "sigma_t"),
        (&["--source", "side"], "source"),
        (&["--albedo", "1", "--thickness", "inf"], "albedo 1"),
    ];
    for (changes, needle) in cases {
        fails_with(&with_options(&base, changes), needle);
    }
    fails_with(&["mc", "--albedo", "0.5", "--sigma-t", "1"], "--thickness");
}
