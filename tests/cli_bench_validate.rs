//! `bench validate` end to end on a small scale (the validation benchmark): a pigment set
//! fitted from a model-consistent database, recipes for the first targets by both methods, each
//! recipe's own Monte Carlo against its target's, the table and the summaries. The full-size
//! benchmark is `crates/fit/tests/mc_validation.rs` (minutes of Monte Carlo, `--ignored`).

mod support;

use support::cli::{json, model_only_database, ok};

#[test]
fn validates_recipes_against_their_targets_monte_carlo() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("db.json").display().to_string();
    model_only_database(&db, "3", &[]);
    // 400k photons for the measured reflectance: a standard error of about 0.15 %, so a recipe
    // that reproduces its target shows well under 0.5 %; a wrong one shows percents.
    let out = json(&[
        "bench",
        "validate",
        "--database",
        &db,
        "--targets",
        "2",
        "--photons",
        "20000",
        "--reflectance-photons",
        "400000",
        "--json",
    ]);
    assert_eq!(out["profile_models"], serde_json::json!(["mc"]));
    let rows = out["rows"].as_array().unwrap();
    let targets: Vec<&str> = rows.iter().map(|r| r["target"].as_str().unwrap()).collect();
    assert_eq!(
        targets,
        [
            "thick-bright-yellow",
            "thick-bright-yellow",
            "thick-pink",
            "thick-pink"
        ]
    );
    for (r, method) in rows.iter().zip(["global", "local"].iter().cycle()) {
        assert_eq!(r["method"], *method, "{r}");
        assert_eq!(r["group"], "standard");
        let rho = r["reflectance_error_percent"].as_f64().unwrap();
        let mfp = r["mfp_error_percent"].as_f64().unwrap();
        assert!(
            (0.0..0.5).contains(&rho),
            "{}: rho error {rho} %",
            r["target"]
        );
        assert!(
            (0.0..4.0).contains(&mfp),
            "{}: mfp error {mfp} %",
            r["target"]
        );
        let fractions: Vec<f64> = r["recipe"]
            .as_object()
            .unwrap()
            .values()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert!(fractions.iter().all(|f| *f >= 0.0), "{r}");
        let total: f64 = fractions.iter().sum();
        assert!(total > 0.0 && total <= 0.05 + 1e-12, "total {total}: {r}");
    }
    // The summaries are the rows' means, per method.
    for s in out["summary"].as_array().unwrap() {
        let method = s["method"].as_str().unwrap();
        let of: Vec<f64> = rows
            .iter()
            .filter(|r| r["method"] == method)
            .map(|r| r["reflectance_error_percent"].as_f64().unwrap())
            .collect();
        assert_eq!(s["targets"], of.len());
        let mean = of.iter().sum::<f64>() / of.len() as f64;
        let reported = s["mean_reflectance_error_percent"].as_f64().unwrap();
        assert!(
            (reported - mean).abs() < 1e-12,
            "{method}: {reported} vs {mean}"
        );
        // Neither target is dark or thin: no mean for them (null, not NaN or 0).
        assert!(s["dark_or_thin_reflectance_error_percent"].is_null(), "{s}");
    }
}

#[test]
fn the_text_report_has_the_table_and_dark_thin_targets_on_request() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("db.json").display().to_string();
    model_only_database(&db, "3", &[]);
    let text = ok(&[
        "bench",
        "validate",
        "--database",
        &db,
        "--targets",
        "1",
        "--dark-thin",
        "--photons",
        "2000",
        "--no-local",
    ]);
    assert!(text.contains("rho err %"), "{text}");
    // The first standard target and the seven dark and thin ones, global only.
    let rows: Vec<&str> = text
        .lines()
        .filter(|l| l.contains(" mc ") && l.contains(" global "))
        .collect();
    assert_eq!(rows.len(), 8, "{text}");
    assert!(rows[0].starts_with("thick-bright-yellow"), "{text}");
    assert!(rows[1..].iter().all(|l| l.starts_with("dt-")), "{text}");
    assert!(
        text.contains("mc standard global: 1 targets")
            && text.contains("(no dark or thin targets)"),
        "{text}"
    );
    assert!(text.contains("mc dark-thin global: 7 targets"), "{text}");
    assert!(!text.contains("NaN"), "{text}");
}
