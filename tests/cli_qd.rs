//! `tintlab qd` end to end: the built binary, its JSON contract and its errors.

mod support;

use support::cli::{failed, json, run as tintlab, with_options};

/// The slab every error case starts from: albedo 0.9, sigma_t 1/mm, 2 mm thick.
const BASE: [&str; 7] = [
    "qd",
    "--albedo",
    "0.9",
    "--sigma-t",
    "1",
    "--thickness",
    "2",
];

fn base_with<'a>(changes: &[&'a str]) -> Vec<&'a str> {
    with_options(&BASE, changes)
}

#[test]
fn json_has_the_documented_keys_and_the_library_values() {
    let doc = json(&[base_with(&["--r", "0.5,1,2"]), vec!["--json"]].concat());
    let total = doc["total"].as_f64().unwrap();
    let r: Vec<f64> = doc["profile"]["r_mm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let v: Vec<f64> = doc["profile"]["value"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(r, vec![0.5, 1.0, 2.0]);
    let model =
        tintlab_optics::QuantizedDiffusion::new(tintlab_optics::QdParams::slab(0.9, 1.0, 2.0))
            .unwrap();
    // serde_json's default float parser may miss the last bit.
    let close = |a: f64, b: f64| (a / b - 1.0).abs() < 1e-15;
    assert!(close(total, model.total()));
    for (ri, vi) in r.iter().zip(&v) {
        assert!(close(*vi, model.profile(*ri)));
    }
    assert!(v[0] > v[1] && v[1] > v[2]);
}

#[test]
fn regular_grid_and_semi_infinite() {
    let doc = json(&[
        "qd",
        "--albedo",
        "0.99",
        "--sigma-t",
        "2",
        "--thickness",
        "inf",
        "--r-max",
        "1",
        "--dr",
        "0.1",
        "--json",
    ]);
    let r = doc["profile"]["r_mm"].as_array().unwrap();
    assert_eq!(r.len(), 10, "r = 0.1, 0.2, ..., 1.0");
    assert!((r[9].as_f64().unwrap() - 1.0).abs() < 1e-12);
    let semi =
        tintlab_optics::QuantizedDiffusion::new(tintlab_optics::QdParams::semi_infinite(0.99, 2.0))
            .unwrap();
    assert!((doc["total"].as_f64().unwrap() / semi.total() - 1.0).abs() < 1e-15);
    // --eta reaches the model: without an index mismatch no light is trapped by total internal
    // reflection, so less is absorbed and more comes back.
    let matched = json(&[
        "qd",
        "--albedo",
        "0.99",
        "--sigma-t",
        "2",
        "--thickness",
        "inf",
        "--eta",
        "1.0",
        "--r",
        "1",
        "--json",
    ]);
    assert!(matched["total"].as_f64().unwrap() > doc["total"].as_f64().unwrap());
}

#[test]
fn human_output_is_a_table_with_units() {
    let out = tintlab(&base_with(&["--r", "0.5,1"]));
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("r [mm]")
            && text.contains("1/mm^2")
            && text.contains("total diffuse reflectance"),
        "{text}"
    );
    assert_eq!(text.lines().filter(|l| l.trim_start().starts_with("0.5000") || l.trim_start().starts_with("1.0000")).count(), 2, "{text}");
}

#[test]
fn bad_arguments_fail_cleanly() {
    // (changes to BASE, what the error must mention)
    let cases: &[(&[&str], &str)] = &[
        (&["--albedo", "1.5"], "albedo"),
        (&["--albedo", "-0.1"], "albedo"),
        (&["--albedo", "NaN"], "albedo"),
        (&["--sigma-t", "0"], "sigma_t"),
        (&["--thickness", "-1"], "thickness"),
        (&["--thickness", "thick"], "thickness"),
        (&["--eta", "nan"], "eta"),
        (&["--r", "1,-2"], "--r"),
        (&["--dr", "0"], "--dr"),
        (&["--r-max", "1e9", "--dr", "1e-6"], "radii"),
        (&["--r", "1", "--dr", "0.1"], "cannot be used"),
    ];
    let mut all: Vec<(Vec<&str>, &str)> = cases.iter().map(|(c, n)| (base_with(c), *n)).collect();
    all.push((vec!["qd", "--sigma-t", "1", "--thickness", "2"], "--albedo"));
    for (args, needle) in &all {
        let out = tintlab(args);
        let stdout_empty = out.stdout.is_empty();
        let err = failed(args, out);
        assert!(
            err.contains(needle),
            "{args:?}: stderr should mention {needle:?}: {err}"
        );
        assert!(stdout_empty, "{args:?} printed to stdout on error");
    }
}

#[test]
fn help_describes_the_command() {
    let out = tintlab(&["qd", "--help"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for flag in [
        "--albedo",
        "--sigma-t",
        "--thickness",
        "--eta",
        "--r",
        "--r-max",
        "--dr",
        "--json",
    ] {
        assert!(text.contains(flag), "--help lacks {flag}");
    }
}
