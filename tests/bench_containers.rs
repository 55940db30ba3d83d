//! Container identity at the bench: two plans that make the same dilution level, each weighed
//! with `tintlab bench run PLAN --db LAB --simulate --headless`, end with two containers (each
//! labelled with its batch and step, as its printed label says), each holding only its own
//! run's weighings; `db check` agrees. A copy of a plan under the same name in the same lab is
//! refused at its first weighing rather than poured into the first run's container.

mod bench_common;

use std::path::{Path, PathBuf};
use std::process::Command;

use bench_common::*;
use tintlab_dilution::Plan;
use tintlab_store::{SourceRef, Store};

/// One small part (blue only) planned into `dir/NAME`.
fn plan_into(dir: &Path, name: &str) -> (PathBuf, Plan) {
    std::fs::create_dir_all(dir).unwrap();
    let recipe = dir.join("blue.json");
    std::fs::write(
        &recipe,
        r#"[{"name": "blue part", "thickness_mm": 10.0, "fractions": {"blue": 0.0001}}]"#,
    )
    .unwrap();
    let out = dir.join(name);
    let st = Command::new(bin())
        .arg("--log-file")
        .arg(dir.join("log"))
        .arg("plan")
        .arg(&recipe)
        .args(["--mass", "150", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let plan = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    (out, plan)
}

fn run(db: &Path, dir: &Path, plan: &Path) -> std::process::Output {
    bench(
        db,
        dir,
        &["run", plan.to_str().unwrap(), "--simulate", "--headless"],
    )
    .output()
    .unwrap()
}

#[test]
fn two_plans_making_the_same_level_make_two_containers() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lab.db");
    seed(&db);
    let (a_path, a) = plan_into(dir.path(), "monday.json");
    let (b_path, b) = plan_into(dir.path(), "tuesday.json");
    assert_eq!(a.steps, b.steps, "the same plan twice");
    let level = a
        .steps
        .iter()
        .find(|s| s.pigment.as_deref() == Some("blue"))
        .expect("a blue dilution step");
    for p in [&a_path, &b_path] {
        let out = run(&db, dir.path(), p);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }

    let store = Store::open(&db).unwrap();
    let plans = store.plans().unwrap();
    assert_eq!(plans.len(), 2);
    for (batch, plan) in [("monday", &plans[0]), ("tuesday", &plans[1])] {
        let label = format!("{batch}-{} {}", level.id, level.label);
        assert_eq!(label, level.container_label(batch));
        let c = store.container(&label).unwrap();
        let ws = store.weighings_of(&label).unwrap();
        let into: Vec<_> = ws.iter().filter(|w| w.target == label).collect();
        assert_eq!(into.len(), level.inputs.len(), "{label}: {ws:?}");
        assert!(
            into.iter().all(|w| w.plan_id == Some(plan.id)),
            "{label} holds only plan #{}'s weighings: {into:?}",
            plan.id
        );
        let poured: f64 = into.iter().map(|w| w.actual_g).sum();
        let drawn: f64 = ws
            .iter()
            .filter(|w| matches!(&w.source, SourceRef::Container { label: l } if *l == label))
            .map(|w| w.actual_g)
            .sum();
        assert!(
            (c.mass_g - (poured - drawn)).abs() < 1e-6,
            "{label}: {} g",
            c.mass_g
        );
    }
    // Every container a step made is its plan's own.
    let labels: Vec<String> = store
        .containers()
        .unwrap()
        .into_iter()
        .map(|c| c.label)
        .collect();
    for step in &a.steps {
        for batch in ["monday", "tuesday"] {
            assert!(labels.contains(&step.container_label(batch)), "{labels:?}");
        }
        assert!(
            !labels.contains(&step.label),
            "no container under the bare label {}",
            step.label
        );
    }
    let r = store.check().unwrap();
    assert!(r.ok(), "{:#?}", r.problems);
}

#[test]
fn a_copy_of_a_plan_under_the_same_name_is_refused_at_its_first_weighing() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lab.db");
    seed(&db);
    let (first, _) = plan_into(&dir.path().join("one"), "plan.json");
    let out = run(&db, dir.path(), &first);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Another plan file named plan.json (a different batch size, so a different plan).
    let other_dir = dir.path().join("two");
    std::fs::create_dir_all(&other_dir).unwrap();
    let recipe = other_dir.join("blue.json");
    std::fs::write(
        &recipe,
        r#"[{"name": "blue part", "thickness_mm": 10.0, "fractions": {"blue": 0.0001}}]"#,
    )
    .unwrap();
    let second = other_dir.join("plan.json");
    let st = Command::new(bin())
        .arg("--log-file")
        .arg(dir.path().join("log"))
        .arg("plan")
        .arg(&recipe)
        .args(["--mass", "200", "--out"])
        .arg(&second)
        .output()
        .unwrap();
    assert!(st.status.success());
    let before = Store::open(&db).unwrap().weighings().unwrap().len();
    let out = run(&db, dir.path(), &second);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(stderr.contains("was made by plan #1"), "{stderr}");
    let store = Store::open(&db).unwrap();
    assert_eq!(
        store.weighings().unwrap().len(),
        before,
        "nothing weighed into plan #1's cup"
    );
    assert!(store.check().unwrap().ok());
}
