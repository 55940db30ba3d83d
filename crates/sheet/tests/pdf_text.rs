//! Generated PDFs read back with pdftotext (poppler-utils): every step's label and every target
//! mass appear in working order, multi-page plans paginate, and bad input is refused clearly.

use std::path::PathBuf;
use std::process::Command;

use tintlab_dilution::{plan, Plan, PlanRequest};
use tintlab_model::Recipe;
use tintlab_sheet::*;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The paper's Table 2 recipes planned at 300 g per part: a real 54-step plan.
fn table2_plan() -> Plan {
    let recipes =
        Recipe::read_many(&repo().join("data/recipes/papas2013-table2.json")).expect("recipes");
    plan(&PlanRequest::new(&recipes, 300.0, 1)).expect("plan")
}

fn info() -> SheetInfo {
    SheetInfo {
        batch: "B42".into(),
        plan_date: "2026-12-13".into(),
        printed: "2026-12-14".into(),
        ..Default::default()
    }
}

fn pdftotext(pdf: &[u8], name: &str) -> String {
    let dir = std::env::temp_dir().join(format!("tintlab-sheet-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("out.pdf");
    std::fs::write(&path, pdf).unwrap();
    let out = Command::new("pdftotext")
        .arg("-layout")
        .arg(&path)
        .arg("-")
        .output()
        .expect("pdftotext (poppler-utils) must be installed: apt-get install poppler-utils");
    assert!(
        out.status.success(),
        "pdftotext failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn page_count(text: &str) -> usize {
    text.matches('\u{c}').count()
}

/// Every step label and each addition's target grams, in working order, after `marker`.
fn assert_steps_in_order(text: &str, plan: &Plan, marker: &str) {
    let mut pos = text
        .find(marker)
        .unwrap_or_else(|| panic!("no `{marker}` in the PDF text"));
    for step in &plan.steps {
        let at = text[pos..].find(&step.label).unwrap_or_else(|| {
            panic!(
                "step {} label `{}` missing after offset {pos}",
                step.id, step.label
            )
        });
        pos += at + step.label.len();
        for input in &step.inputs {
            let g = format!("{:.2} g", input.grams);
            let at = text[pos..]
                .find(&g)
                .unwrap_or_else(|| panic!("step {} target {g} missing (in order)", step.id));
            pos += at + g.len();
        }
    }
}

#[test]
fn protocol_lists_every_step_and_target_in_order_and_paginates() {
    let plan = table2_plan();
    assert!(plan.steps.len() > 40, "the Table 2 plan has many steps");
    let tpl = ProtocolTemplate::builtin();
    let pdf = render_protocol(&plan, &tpl, &info()).unwrap();
    let text = pdftotext(&pdf, "protocol");
    assert_steps_in_order(&text, &plan, "Weighings in working order");
    let n = page_count(&text);
    assert!(
        n >= 4,
        "{} steps / {} weighings should need several pages, got {n}",
        plan.steps.len(),
        plan.weighings
    );
    for i in 1..=n {
        assert!(
            text.contains(&format!("page {i} of {n}")),
            "footer `page {i} of {n}` missing"
        );
    }
    // Header, materials and the per-part summary.
    for needle in [
        "Batch B42",
        "Plan date: 2026-12-13",
        "Operator:",
        "Checker:",
        "Materials to fetch",
        "Final parts",
        "Dilution tree",
    ] {
        assert!(text.contains(needle), "`{needle}` missing");
    }
    for m in &plan.materials {
        assert!(text.contains(&m.name), "material {} missing", m.name);
        assert!(
            text.contains(&format!("{:.2} g", m.grams)),
            "amount of {} missing",
            m.name
        );
    }
    for p in &plan.parts {
        assert!(text.contains(&p.recipe), "part {} missing", p.recipe);
    }
    // The embedded font carries ± (WinAnsi has it, but µ/σ would not be in a built-in font).
    assert!(text.contains("± 0.05 g"));
}

#[test]
fn letter_paper_paginates_and_keeps_all_rows() {
    let plan = table2_plan();
    let tpl = ProtocolTemplate::builtin();
    let mut i = info();
    i.paper = Some(Paper::Letter);
    let pdf = render_protocol(&plan, &tpl, &i).unwrap();
    let text = pdftotext(&pdf, "letter");
    assert_steps_in_order(&text, &plan, "Weighings in working order");
}

#[test]
fn record_fills_actuals_and_flags_deviations() {
    let plan = table2_plan();
    let s1 = &plan.steps[0];
    let json = format!(
        r#"[{{"step":"{id}","input":0,"actual_g":{a},"time":"2026-12-14T09:05:00Z","operator":"AB"}},
            {{"step":"{id}","input":1,"actual_g":{b},"time":"2026-12-14T09:07:00Z","operator":"AB","reoptimised":true}}]"#,
        id = s1.id,
        a = s1.inputs[0].grams + 0.01,
        b = s1.inputs[1].grams + 0.40,
    );
    let rec = parse_recorded(&json, &plan).unwrap();
    let pdf = render_record(&plan, &ProtocolTemplate::builtin(), &info(), &rec).unwrap();
    let text = pdftotext(&pdf, "record");
    assert!(text.contains(&format!("{:.2} g", s1.inputs[0].grams + 0.01)));
    assert!(text.contains("OVER +0.40 g"), "over-pour flagged");
    assert!(text.contains("re-optimised"));
    assert!(text.contains("09:05"));
    assert!(text.contains(&format!("Recorded: 2 of {} weighings", plan.weighings)));
    assert!(text.contains("NOT RECORDED"));
    assert_steps_in_order(&text, &plan, "Weighings in working order");
}

#[test]
fn labels_carry_id_contents_mass_and_paginate() {
    let plan = table2_plan();
    let tpl = LabelTemplate::builtin(Paper::A4);
    let pdf = render_labels(&plan, &tpl, &info()).unwrap();
    let text = pdftotext(&pdf, "labels");
    let per_page = (tpl.columns * tpl.rows) as usize;
    assert_eq!(page_count(&text), plan.steps.len().div_ceil(per_page));
    for s in &plan.steps {
        assert!(
            text.contains(&label_id("B42", s)),
            "label id of {} missing",
            s.id
        );
        assert!(text.contains(&format!("mass {:.2} g", s.total_grams)));
    }
    let letter = render_labels(&plan, &LabelTemplate::builtin(Paper::Letter), &info()).unwrap();
    assert!(pdftotext(&letter, "labels-letter").contains(&label_id("B42", &plan.steps[0])));
}

#[test]
fn empty_plan_is_refused() {
    let mut plan = table2_plan();
    plan.steps.clear();
    let e = render_protocol(&plan, &ProtocolTemplate::builtin(), &info()).unwrap_err();
    assert!(matches!(e, SheetError::EmptyPlan), "{e}");
    assert!(render_labels(&plan, &LabelTemplate::builtin(Paper::A4), &info()).is_err());
}

#[test]
fn unknown_template_field_names_its_line() {
    let text = std::fs::read_to_string(repo().join("templates/protocol.toml")).unwrap();
    let bad = text.replacen(r#"{ field = "add""#, r#"{ field = "colour""#, 1);
    let line = bad
        .lines()
        .position(|l| l.contains(r#"field = "colour""#))
        .unwrap()
        + 1;
    let e = ProtocolTemplate::parse(&bad, "lab.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with(&format!("lab.toml:{line}: unknown field `colour`")),
        "{e}"
    );
    let labels = std::fs::read_to_string(repo().join("templates/labels-a4.toml")).unwrap();
    let bad = labels.replacen(r#""maker""#, r#""owner""#, 1);
    let line = bad.lines().position(|l| l.contains(r#""owner""#)).unwrap() + 1;
    let e = LabelTemplate::parse(&bad, "labels.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with(&format!("labels.toml:{line}: unknown field `owner`")),
        "{e}"
    );
}
