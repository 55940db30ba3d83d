//! `tintlab sheet protocol|record|labels` end to end on a real plan from `tintlab plan --out`.

use std::path::PathBuf;
use std::process::Command;

fn tintlab() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tintlab"))
}

fn make_plan(dir: &std::path::Path) -> PathBuf {
    let plan = dir.join("plan.json");
    let recipes =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/recipes/papas2013-table2.json");
    let out = tintlab()
        .arg("plan")
        .arg(&recipes)
        .args(["--mass", "300", "--out"])
        .arg(&plan)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "plan failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    plan
}

fn text_of(pdf: &std::path::Path) -> String {
    let out = Command::new("pdftotext")
        .arg(pdf)
        .arg("-")
        .output()
        .expect("pdftotext (poppler-utils) is needed");
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn protocol_record_and_labels_from_the_cli() {
    let dir = tempfile::tempdir().unwrap();
    let plan = make_plan(dir.path());

    let pdf = dir.path().join("protocol.pdf");
    let out = tintlab()
        .env_remove("TINTLAB_DB")
        .args(["sheet", "protocol"])
        .arg(&plan)
        .arg("--out")
        .arg(&pdf)
        .args(["--batch", "B7", "--date", "2026-12-13"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = text_of(&pdf);
    assert!(
        text.contains("Batch B7") && text.contains("s54") && text.contains("Lot fields are blank")
    );

    let weighings = dir.path().join("w.json");
    std::fs::write(&weighings, r#"[{"step":"s1","input":0,"actual_g":10.02,"time":"2026-12-14T08:00:00Z","operator":"CD"}]"#).unwrap();
    let rec = dir.path().join("record.pdf");
    let out = tintlab()
        .args(["sheet", "record"])
        .arg(&plan)
        .arg("--out")
        .arg(&rec)
        .arg("--weighings")
        .arg(&weighings)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text_of(&rec).contains("10.02 g"));

    let labels = dir.path().join("labels.pdf");
    let out = tintlab()
        .args(["sheet", "labels"])
        .arg(&plan)
        .arg("--out")
        .arg(&labels)
        .args(["--batch", "B7", "--paper", "letter"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text_of(&labels).contains("B7-s1"));
}

#[test]
fn bad_inputs_give_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let plan = make_plan(dir.path());
    // A template with an unknown field: the error names the file and line.
    let tpl = dir.path().join("lab.toml");
    let src = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("templates/protocol.toml"),
    )
    .unwrap();
    std::fs::write(
        &tpl,
        src.replacen(r#"field = "initials""#, r#"field = "initals""#, 1),
    )
    .unwrap();
    let out = tintlab()
        .args(["sheet", "protocol"])
        .arg(&plan)
        .arg("--out")
        .arg(dir.path().join("x.pdf"))
        .arg("--template")
        .arg(&tpl)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("lab.toml:") && err.contains("unknown field `initals`"),
        "{err}"
    );

    // A plan with no steps.
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    v["steps"] = serde_json::json!([]);
    let empty = dir.path().join("empty.json");
    std::fs::write(&empty, v.to_string()).unwrap();
    let out = tintlab()
        .args(["sheet", "labels"])
        .arg(&empty)
        .arg("--out")
        .arg(dir.path().join("y.pdf"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("the plan has no steps"));
}

#[test]
fn protocol_prints_the_predicted_swatch_from_a_pigment_set() {
    let dir = tempfile::tempdir().unwrap();
    let plan = make_plan(dir.path());
    let set = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/pigments/papas2013-table1.json");
    let pdf = dir.path().join("p.pdf");
    let out = tintlab()
        .env_remove("TINTLAB_DB")
        .args(["sheet", "protocol"])
        .arg(&plan)
        .arg("--out")
        .arg(&pdf)
        .arg("--pigments")
        .arg(&set)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = text_of(&pdf);
    // Nine parts, each with its CIELab line at the recipe's 10 mm thickness.
    assert_eq!(text.matches("Predicted L*").count(), 9, "{text}");
    assert!(text.contains("(10 mm thick)"));
    assert!(text.contains("pigment set papas2013"));

    // A lab without a pigment set: the sheet says so.
    let db = dir.path().join("lab.sqlite");
    let out = tintlab()
        .arg("--db")
        .arg(&db)
        .args(["db", "init"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = tintlab()
        .arg("--db")
        .arg(&db)
        .args(["sheet", "protocol"])
        .arg(&plan)
        .arg("--out")
        .arg(&pdf)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = text_of(&pdf)
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    assert!(text.contains("No prediction available"), "{text}");
    assert!(text.contains("holds no pigment set"), "{text}");

    // A pigment set file that is not there.
    let out = tintlab()
        .env_remove("TINTLAB_DB")
        .args(["sheet", "protocol"])
        .arg(&plan)
        .arg("--out")
        .arg(&pdf)
        .args(["--pigments", "no-such-set.json"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no-such-set.json"));
}

#[test]
fn template_logo_errors_name_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let plan = make_plan(dir.path());
    let src = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("templates/protocol.toml"),
    )
    .unwrap();
    let tpl = dir.path().join("lab.toml");
    std::fs::write(
        &tpl,
        src.replacen("[lab]\n", "[lab]\nlogo = \"missing-logo.png\"\n", 1),
    )
    .unwrap();
    let out = tintlab()
        .args(["sheet", "protocol"])
        .arg(&plan)
        .arg("--out")
        .arg(dir.path().join("x.pdf"))
        .arg("--template")
        .arg(&tpl)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    let line = src.lines().position(|l| l == "[lab]").unwrap() + 2;
    assert!(
        err.contains(&format!("lab.toml:{line}: logo: cannot read"))
            && err.contains("missing-logo.png"),
        "{err}"
    );
}
