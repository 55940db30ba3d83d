//! `tintlab edit variations`: the JSON document keeps the issue's keys, and a missing pigment
//! source is a clear error.

use std::process::Command;

fn tintlab() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tintlab"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c.env(
        "TINTLAB_LOG_FILE",
        std::env::temp_dir().join("tintlab-cli-edit-test.log"),
    );
    c.env_remove("TINTLAB_DB");
    c
}

#[test]
fn variations_json_has_the_issue_keys() {
    let out = tintlab()
        .args([
            "edit",
            "variations",
            "data/recipes/papas2013-table2/white-chocolate.json",
            "--pigments",
            "data/pigments/papas2013-table1.json",
            "--step",
            "2.0",
            "--illuminant",
            "D65",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["current"]["lab"]["L"].as_f64().unwrap() > 0.0);
    assert!(v["current"]["srgb"].is_object());
    let color = v["color"].as_array().unwrap();
    assert_eq!(color.len(), 6);
    for c in color {
        for k in ["axis", "sign", "fractions", "lab", "delta_e", "reachable"] {
            assert!(c.get(k).is_some(), "colour variation lacks {k}: {c}");
        }
        if c["reachable"].as_bool().unwrap() {
            let de = c["delta_e"].as_f64().unwrap();
            assert!((de - 2.0).abs() < 0.2, "{c}");
        }
    }
    let t = v["translucency"].as_array().unwrap();
    assert_eq!(t.len(), 6);
    assert!(t.iter().any(|x| x["axis"] == "T" && x["reachable"] == true));
}

#[test]
fn db_source_is_a_clear_error() {
    let out = tintlab()
        .args([
            "--db",
            "/nonexistent/lab.db",
            "edit",
            "variations",
            "data/recipes/papas2013-table2/white-chocolate.json",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("--pigments"), "{e}");
}

#[test]
fn bad_illuminant_is_a_clear_error() {
    let out = tintlab()
        .args([
            "edit",
            "variations",
            "data/recipes/papas2013-table2/white-chocolate.json",
            "--pigments",
            "data/pigments/papas2013-table1.json",
            "--illuminant",
            "F99",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("D65"));
}
