//! `--reflectance-term relative|absolute` on the fitting commands: recorded as
//! "reflectance_term" in their JSON, it changes the fit (the relative term weighs a dark band's
//! reflectance far more), and bad values are refused.

mod support;

use support::cli::{fails, json, model_only_database};

fn measure_fit(term: Option<&str>) -> serde_json::Value {
    let mut args = vec!["measure", "fit", "data/examples/measurement.json", "--json"];
    if let Some(t) = term {
        args.extend(["--reflectance-term", t]);
    }
    json(&args)
}

#[test]
fn the_term_is_recorded_and_takes_effect() {
    let default = measure_fit(None);
    assert_eq!(default["reflectance_term"], "relative", "{default}");
    let relative = measure_fit(Some("relative"));
    assert_eq!(relative["bands"], default["bands"]);
    let absolute = measure_fit(Some("absolute"));
    assert_eq!(absolute["reflectance_term"], "absolute");
    // Same measurement, another objective: the fitted reflectance error differs in some band,
    // and where the relative term weighs that error more (0.5 / rho'^2 > 1, rho' < 0.7) it
    // leaves the band's reflectance no further off than the absolute term does.
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string("data/examples/measurement.json").unwrap())
            .unwrap();
    let bands = ["blue", "cyan", "green", "orange", "red"];
    let rd =
        |v: &serde_json::Value, b: &str| v["bands"][b]["reflectance_distance"].as_f64().unwrap();
    assert!(
        bands.iter().any(|b| rd(&relative, b) != rd(&absolute, b)),
        "{relative}\n{absolute}"
    );
    let mut checked = 0;
    for b in bands {
        let rho = m["bands"][b]["reflectance"].as_f64().unwrap();
        if rho >= 0.7 {
            continue;
        }
        checked += 1;
        assert!(
            rd(&relative, b) <= rd(&absolute, b) * 1.01 + 1e-12,
            "{b}: relative {} vs absolute {}",
            rd(&relative, b),
            rd(&absolute, b)
        );
    }
    assert!(
        checked >= 2,
        "the example has {checked} bands darker than 0.7"
    );
}

#[test]
fn pigment_fits_and_recipes_record_it() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).display().to_string();
    let (db, set) = (p("db.json"), p("set.json"));
    let d = model_only_database(&db, "3", &[]);
    let fit = json(&[
        "pigments",
        "fit",
        &db,
        "--out",
        &set,
        "--reflectance-term",
        "absolute",
        "--json",
    ]);
    assert_eq!(fit["reflectance_term"], "absolute", "{fit}");
    let target = p("target.json");
    std::fs::write(&target, d["samples"][8]["measurement"].to_string()).unwrap();
    for term in ["relative", "absolute"] {
        let r = json(&[
            "recipe",
            &target,
            "--pigments",
            &set,
            "--reflectance-term",
            term,
            "--json",
        ]);
        assert_eq!(r["reflectance_term"], term, "{r}");
    }
}

#[test]
fn bad_terms_are_refused() {
    let e = fails(&[
        "measure",
        "fit",
        "data/examples/measurement.json",
        "--reflectance-term",
        "squared",
    ]);
    assert!(e.contains("relative") && e.contains("absolute"), "{e}");
}

/// The recipe of the shipped example target with the shipped pigment set, with `env` set.
fn recipe_with_env(extra: &[&str], env: &[(&str, &str)]) -> serde_json::Value {
    let mut c = support::cli::tintlab();
    c.args([
        "recipe",
        "data/examples/measurement.json",
        "--pigments",
        "data/pigments/papas2013-table1.json",
        "--json",
    ])
    .args(extra);
    for (k, v) in env {
        c.env(k, v);
    }
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn the_weight_is_an_option_recorded_where_it_acts() {
    let default = recipe_with_env(&[], &[]);
    assert_eq!(default["reflectance_term"], "relative", "{default}");
    assert_eq!(default["reflectance_weight"], 2.0, "{default}");
    let heavy = recipe_with_env(&["--reflectance-weight", "50"], &[]);
    assert_eq!(heavy["reflectance_weight"], 50.0, "{heavy}");
    assert_ne!(
        heavy["fractions"], default["fractions"],
        "w0 50 weighs the reflectance 25 times more: the recipe moves"
    );
    let absolute = recipe_with_env(&["--reflectance-term", "absolute"], &[]);
    assert_eq!(absolute["reflectance_weight"], 1.0, "{absolute}");
    for bad in ["0", "-1", "nan", "inf"] {
        let e = fails(&[
            "recipe",
            "data/examples/measurement.json",
            "--pigments",
            "data/pigments/papas2013-table1.json",
            &format!("--reflectance-weight={bad}"),
        ]);
        assert!(e.contains("reflectance"), "{bad}: {e}");
    }
}

#[test]
fn the_old_environment_knobs_change_nothing() {
    let default = recipe_with_env(&[], &[]);
    let knobs = [
        ("TINTLAB_REFLECTANCE_TERM", "absolute"),
        ("TINTLAB_REFLECTANCE_WEIGHT", "50"),
        ("TINTLAB_RECIPE_REFLECTANCE_WEIGHT", "0.1"),
        ("TINTLAB_LOCAL_KREG", "1"),
        ("TINTLAB_LOCAL_FIXED", "base,white"),
        ("TINTLAB_LOCAL_WEIGHTS", "paper"),
    ];
    let with_knobs = recipe_with_env(&[], &knobs);
    assert_eq!(with_knobs["fractions"], default["fractions"]);
    assert_eq!(with_knobs["reflectance_term"], default["reflectance_term"]);
    assert_eq!(
        with_knobs["reflectance_weight"],
        default["reflectance_weight"]
    );
}
