//! `tintlab table lookup|invert|build|check` end to end: the JSON contract on the
//! shipped tables, a small build and check into a temporary directory, and clear errors.

mod support;
use support::cli::{fails_with, json, run as tintlab, with_options};

#[test]
fn lookup_and_invert_round_trip() {
    for conv in ["device_45_0", "normal_diffuse_sce"] {
        for tau in ["2.5", "inf"] {
            let v = json(&[
                "table",
                "lookup",
                "--albedo",
                "0.97",
                "--optical-thickness",
                tau,
                "--convention",
                conv,
                "--json",
            ]);
            let r = v["reflectance"].as_f64().unwrap();
            assert!(r > 0.1 && r < 1.0, "{conv} {tau}: {r}");
            let r_text = r.to_string();
            let w = json(&[
                "table",
                "invert",
                "--reflectance",
                &r_text,
                "--optical-thickness",
                tau,
                "--convention",
                conv,
                "--json",
            ]);
            let a = w["albedo"].as_f64().unwrap();
            assert!((a - 0.97).abs() < 1e-6, "{conv} {tau}: {a}");
        }
    }
    // Semi-infinite reflects more than 2.5 optical depths of the same material.
    let thick = json(&[
        "table",
        "lookup",
        "--albedo",
        "0.97",
        "--optical-thickness",
        "inf",
        "--convention",
        "device_45_0",
        "--json",
    ]);
    let thin = json(&[
        "table",
        "lookup",
        "--albedo",
        "0.97",
        "--optical-thickness",
        "2.5",
        "--convention",
        "device_45_0",
        "--json",
    ]);
    assert!(thick["reflectance"].as_f64() > thin["reflectance"].as_f64());
    let out = tintlab(&[
        "table",
        "lookup",
        "--albedo",
        "0.97",
        "--optical-thickness",
        "inf",
        "--convention",
        "device_45_0",
    ]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("semi-infinite"));
}

#[test]
fn bad_arguments_give_clear_errors() {
    let lookup = [
        "table",
        "lookup",
        "--albedo",
        "0.5",
        "--optical-thickness",
        "1",
        "--convention",
        "device_45_0",
    ];
    let invert = ["table", "invert", "--convention", "device_45_0"];
    // (command, changes to it, what the error must mention)
    #[rustfmt::skip]
    let cases: &[(&[&str], &[&str], &str)] = &[
        (&lookup, &["--albedo", "1.5"], "albedo"),
        (&lookup, &["--albedo", "NaN"], "albedo"),
        (&lookup, &["--albedo", "-0.1"], "albedo"),
        (&lookup, &["--optical-thickness", "-1"], "optical_thickness"),
        (&lookup, &["--convention", "sce"], "normal_diffuse_sce"),
        (&invert, &["--reflectance", "1.8", "--optical-thickness", "inf"], "outside"),
        (&invert, &["--reflectance", "0.6", "--optical-thickness", "0.1", "--convention", "normal_diffuse_sce"], "outside"),
        (&lookup, &["--table", "/nonexistent/t.json"], "/nonexistent/t.json"),
        (&["table", "check"], &["--samples", "0"], "samples"),
        (&["table", "build"], &["--albedo-nodes", "2", "--out", "/tmp"], "nodes"),
    ];
    for (command, changes, needle) in cases {
        fails_with(&with_options(command, changes), needle);
    }
}

#[test]
fn small_build_then_check_and_use() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().display().to_string();
    let v = json(&[
        "table",
        "build",
        "--out",
        &out_dir,
        "--albedo-nodes",
        "5",
        "--tau-nodes",
        "4",
        "--albedo-max",
        "0.99",
        "--target-se",
        "0.05",
        "--json",
    ]);
    let file = dir.path().join("reflectance_tables.json");
    assert!(file.exists());
    assert_eq!(v["file"], file.display().to_string());
    let file_text = file.display().to_string();
    let c = json(&[
        "table",
        "check",
        "--samples",
        "4",
        "--table",
        &file_text,
        "--json",
    ]);
    assert_eq!(c["samples"].as_array().unwrap().len(), 4);
    let worst = c["max_abs_deviation_se"].as_f64().unwrap();
    assert!(
        worst < 4.5,
        "re-simulation deviates by {worst} standard errors"
    );
    let l = json(&[
        "table",
        "lookup",
        "--albedo",
        "0.5",
        "--optical-thickness",
        "3",
        "--convention",
        "normal_diffuse_sce",
        "--table",
        &file_text,
        "--json",
    ]);
    assert!(l["reflectance"].as_f64().unwrap() > 0.0);

    // One extra albedo node in the last interval of the thick columns (22.4, 1e4, semi-infinite).
    let refined_dir = dir.path().join("refined");
    let refined_dir_text = refined_dir.display().to_string();
    let refine = |extra: &[&str]| -> Vec<String> {
        let mut args = vec![
            "table",
            "refine-top",
            "--base",
            &file_text,
            "--out",
            &refined_dir_text,
            "--target-se",
            "0.05",
            "--tau-max",
            "inf",
        ];
        args.extend_from_slice(extra);
        args.into_iter().map(String::from).collect()
    };
    let args = refine(&["--sub-intervals", "2", "--json"]);
    let r = json(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(r["convention"], "device_45_0");
    assert_eq!(r["albedo"].as_array().unwrap().len(), 1);
    assert_eq!(
        (r["first_column"].as_u64(), r["n_columns"].as_u64()),
        (Some(1), Some(3))
    );
    let refined_file = refined_dir
        .join("reflectance_tables.json")
        .display()
        .to_string();
    let l = json(&[
        "table",
        "lookup",
        "--albedo",
        "0.96",
        "--optical-thickness",
        "50",
        "--convention",
        "device_45_0",
        "--table",
        &refined_file,
        "--json",
    ]);
    assert!(l["reflectance"].as_f64().unwrap() > 0.3);
    for (extra, needle) in [
        (&["--sub-intervals", "1"][..], "2 to 64 parts"),
        (&["--tau-min", "3"][..], "share one random"),
    ] {
        // --force: the refined file exists from the run above; the argument is what is wrong.
        let args = refine(&[extra, &["--force"]].concat());
        fails_with(&args.iter().map(String::as_str).collect::<Vec<_>>(), needle);
    }
}
