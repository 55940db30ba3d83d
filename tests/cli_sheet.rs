//! `tintlab sheet protocol|record|labels` end to end on a real plan from `tintlab plan --out`.

mod support;

use std::path::{Path, PathBuf};
use std::process::Command;

use support::cli::{fails, ok, ok_db, root};

fn make_plan(dir: &Path) -> PathBuf {
    let plan = dir.join("plan.json");
    let recipes = root().join("data/recipes/papas2013-table2.json");
    ok(&[
        "plan",
        recipes.to_str().unwrap(),
        "--mass",
        "300",
        "--out",
        plan.to_str().unwrap(),
    ]);
    plan
}

fn text_of(pdf: &Path) -> String {
    let out = Command::new("pdftotext")
        .arg(pdf)
        .arg("-")
        .output()
        .expect("pdftotext (poppler-utils) is needed");
    String::from_utf8(out.stdout).unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The shipped protocol template, and a copy of it edited by `edit` at `<dir>/lab.toml`.
fn edited_template(dir: &Path, edit: impl Fn(&str) -> String) -> (String, PathBuf) {
    let src = std::fs::read_to_string(root().join("templates/protocol.toml")).unwrap();
    let tpl = dir.join("lab.toml");
    std::fs::write(&tpl, edit(&src)).unwrap();
    (src, tpl)
}

#[test]
fn protocol_record_and_labels_from_the_cli() {
    let dir = tempfile::tempdir().unwrap();
    let plan = make_plan(dir.path());
    let weighings = dir.path().join("w.json");
    std::fs::write(&weighings, r#"[{"step":"s1","input":0,"actual_g":10.02,"time":"2026-12-14T08:00:00Z","operator":"CD"}]"#).unwrap();
    let (protocol, record, labels) = (
        dir.path().join("protocol.pdf"),
        dir.path().join("record.pdf"),
        dir.path().join("labels.pdf"),
    );
    // (sheet, its options, the PDF, what its text must contain)
    let cases: [(&str, Vec<&str>, &Path, &[&str]); 3] = [
        (
            "protocol",
            vec!["--batch", "B7", "--date", "2026-12-13"],
            &protocol,
            &["Batch B7", "s54", "Lot fields are blank"],
        ),
        (
            "record",
            vec!["--weighings", s(&weighings)],
            &record,
            &["10.02 g"],
        ),
        (
            "labels",
            vec!["--batch", "B7", "--paper", "letter"],
            &labels,
            &["B7-s1"],
        ),
    ];
    for (sheet, options, pdf, needles) in cases {
        let mut args = vec!["sheet", sheet, s(&plan), "--out", s(pdf)];
        args.extend(options);
        ok(&args);
        let text = text_of(pdf);
        for n in needles {
            assert!(
                text.contains(n),
                "sheet {sheet}: {n:?} missing from:\n{text}"
            );
        }
    }
}

#[test]
fn bad_inputs_give_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let plan = make_plan(dir.path());
    // A template with an unknown field: the error names the file and line.
    let (_, tpl) = edited_template(dir.path(), |src| {
        src.replacen(r#"field = "initials""#, r#"field = "initals""#, 1)
    });
    // A plan with no steps.
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    v["steps"] = serde_json::json!([]);
    let empty = dir.path().join("empty.json");
    std::fs::write(&empty, v.to_string()).unwrap();
    let (x, y) = (dir.path().join("x.pdf"), dir.path().join("y.pdf"));
    let cases: [(Vec<&str>, &[&str]); 2] = [
        (
            vec![
                "sheet",
                "protocol",
                s(&plan),
                "--out",
                s(&x),
                "--template",
                s(&tpl),
            ],
            &["lab.toml:", "unknown field `initals`"],
        ),
        (
            vec!["sheet", "labels", s(&empty), "--out", s(&y)],
            &["the plan has no steps"],
        ),
    ];
    for (args, needles) in cases {
        let err = fails(&args);
        for n in needles {
            assert!(err.contains(n), "{args:?}: {n:?} missing from {err}");
        }
    }
}

#[test]
fn protocol_prints_the_predicted_swatch_from_a_pigment_set() {
    let dir = tempfile::tempdir().unwrap();
    let plan = make_plan(dir.path());
    let set = root().join("data/pigments/papas2013-table1.json");
    let pdf = dir.path().join("p.pdf");
    let protocol = ["sheet", "protocol", s(&plan), "--out", s(&pdf), "--force"];
    ok(&[&protocol[..], &["--pigments", s(&set)]].concat());
    let text = text_of(&pdf);
    // Nine parts, each with its CIELab line at the recipe's 10 mm thickness.
    assert_eq!(text.matches("Predicted L*").count(), 9, "{text}");
    assert!(text.contains("(10 mm thick)"));
    assert!(text.contains("pigment set papas2013"));

    // A lab without a pigment set: the sheet says so.
    let db = dir.path().join("lab.sqlite");
    ok_db(&db, &["db", "init"]);
    ok_db(&db, &protocol);
    let text = text_of(&pdf)
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    assert!(text.contains("No prediction available"), "{text}");
    assert!(text.contains("holds no pigment set"), "{text}");

    // A pigment set file that is not there.
    let err = fails(&[&protocol[..], &["--pigments", "no-such-set.json"]].concat());
    assert!(err.contains("no-such-set.json"), "{err}");
}

#[test]
fn template_logo_errors_name_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let plan = make_plan(dir.path());
    let (src, tpl) = edited_template(dir.path(), |src| {
        src.replacen("[lab]\n", "[lab]\nlogo = \"missing-logo.png\"\n", 1)
    });
    let x = dir.path().join("x.pdf");
    let err = fails(&[
        "sheet",
        "protocol",
        s(&plan),
        "--out",
        s(&x),
        "--template",
        s(&tpl),
    ]);
    let line = src.lines().position(|l| l == "[lab]").unwrap() + 2;
    assert!(
        err.contains(&format!("lab.toml:{line}: logo: cannot read"))
            && err.contains("missing-logo.png"),
        "{err}"
    );
}
