//! `simulate database --extra-white`: every colour dilution set repeated at further white
//! fractions (same colour concentrations), which the pigment fit takes as part of that
//! pigment's set; bad fractions refused.

mod support;

use support::cli::{fails, json, model_only_database};

#[test]
fn colour_sets_are_repeated_at_the_extra_white_levels() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).display().to_string();
    let samples = |d: serde_json::Value| d["samples"].as_array().unwrap().clone();
    let (plain_db, extra_db) = (p("plain.json"), p("extra.json"));
    let plain = samples(model_only_database(&plain_db, "3", &[]));
    let extra = samples(model_only_database(
        &extra_db,
        "3",
        &["--extra-white", "0.003,0.001"],
    ));
    let colour = |s: &serde_json::Value| s["set"] != "white";
    let n_colour = plain.iter().filter(|s| colour(s)).count();
    assert_eq!(n_colour, 5 * 3, "five colour pigments at three levels");
    assert_eq!(extra.len(), plain.len() + 2 * n_colour);
    for base in plain.iter().filter(|s| colour(s)) {
        let pigment = base["set"].as_str().unwrap();
        let c = base["fractions"][pigment].as_f64().unwrap();
        assert_eq!(base["fractions"]["white"], 0.0005);
        for w in [0.003, 0.001] {
            let twin = extra
                .iter()
                .find(|s| {
                    s["set"] == pigment
                        && s["fractions"][pigment] == c
                        && s["fractions"]["white"] == w
                })
                .unwrap_or_else(|| panic!("{pigment} {c} at white {w} missing"));
            assert_eq!(twin["fractions"].as_object().unwrap().len(), 2, "{twin}");
        }
    }
    // The pigment fit takes the repeated sets (only white besides the colour) as dilution sets.
    let fit = json(&[
        "pigments",
        "fit",
        &extra_db,
        "--out",
        &p("set.json"),
        "--json",
    ]);
    assert_eq!(fit["samples"].as_array().unwrap().len(), extra.len());
}

#[test]
fn bad_extra_white_fractions_are_refused() {
    for bad in ["0", "-0.001", "0.2", "nan"] {
        let arg = format!("--extra-white={bad}");
        let e = fails(&[
            "simulate",
            "database",
            "--pigments",
            "data/pigments/papas2013-table1.json",
            "--out",
            "/tmp/never-written-extra-white.json",
            "--model-only",
            &arg,
        ]);
        assert!(
            e.contains("--extra-white") || e.contains("extra-white"),
            "{bad}: {e}"
        );
    }
}

#[test]
fn bench_validate_refuses_extra_white_with_a_given_database() {
    let e = fails(&[
        "bench",
        "validate",
        "--database",
        "data/examples/measurement.json",
        "--extra-white",
        "0.003",
    ]);
    assert!(
        e.contains("--extra-white") && e.contains("simulate database"),
        "{e}"
    );
    let e = fails(&["bench", "validate", "--extra-white=0.5"]);
    assert!(e.contains("cure limit"), "{e}");
}

/// `--reflectance-photons` sets the reflectance's photons apart from the profile's (the
/// validation's database: 1M and 200k); each sample records both, and 0 is refused.
#[test]
fn reflectance_photons_are_set_apart_from_the_profiles() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("db.json").display().to_string();
    let args = [
        "simulate",
        "database",
        "--pigments",
        "data/pigments/papas2013-table1.json",
        "--out",
        &out,
        "--levels",
        "2",
        "--photons",
        "20000",
        "--reflectance-photons",
        "30000",
    ];
    support::cli::ok(&args);
    let db: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let samples = db["samples"].as_array().unwrap();
    assert!(!samples.is_empty());
    for s in samples {
        let how = s["measurement"]["provenance"]["importer"].as_str().unwrap();
        assert!(how.contains("30000 + 20000 photons per band"), "{how}");
    }
    let mut zero = args.to_vec();
    *zero.last_mut().unwrap() = "0";
    let e = fails(&zero);
    assert!(e.contains("--reflectance-photons 0"), "{e}");
}
