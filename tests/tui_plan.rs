//! The Plan screen's batch building and printing, driven through the app's action layer on a
//! seeded demo lab: pick two recipes and a part mass, plan on the worker, save the plan to the
//! lab, print, and read the PDFs back (pdftotext): every step's label and target grams in
//! working order, every container's label id. Plus the builder's screens as insta snapshots.

use std::process::Command;
use std::time::Duration;

use tintlab::tui::{Action, Screen, Session};

mod support;
use support::tui::{day, demo_session, pin, render};

/// The demo lab (1000 photons per band, seed 5) opened on the pinned day, times pinned.
fn session(dir: &tempfile::TempDir) -> Session {
    let (mut s, _) = demo_session(dir, 1000, 5, false, day());
    pin(&mut s);
    s
}

fn pdftotext(path: &std::path::Path) -> String {
    let out = Command::new("pdftotext")
        .arg("-layout")
        .arg(path)
        .arg("-")
        .output()
        .expect("pdftotext (poppler-utils) is needed");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Pick the first two recipes, the second at 200 g, and plan them on the worker.
fn build_two(s: &mut Session) {
    s.dispatch(Action::Goto(Screen::Plan));
    s.dispatch(Action::NewBatch);
    assert!(s.app.batch.building);
    s.dispatch(Action::Select);
    s.dispatch(Action::Down);
    s.dispatch(Action::Select);
    s.dispatch(Action::MoreMass);
    assert_eq!(s.app.batch.picked.len(), 2);
    assert_eq!(s.app.batch.picked[&1], 200.0);
    s.dispatch(Action::PlanBatch);
    assert!(s.app.batch.planning, "the planner runs off the UI thread");
    tintlab::tui::plan::poll(s, Some(Duration::from_secs(60)));
    assert!(!s.app.batch.planning);
}

#[test]
fn pick_two_recipes_plan_save_and_print() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = session(&dir);
    let stored_before = s.app.lab.plans.len();
    let names: Vec<String> = s.app.lab.recipes[..2]
        .iter()
        .map(|r| r.name.clone())
        .collect();
    build_two(&mut s);
    let built = s.app.batch.built.clone().expect("a planned batch");
    assert_eq!(built.name, "batch 2026-12-01");
    let parts: Vec<(String, f64)> = built
        .plan
        .parts
        .iter()
        .map(|p| (p.recipe.clone(), p.part_mass_g))
        .collect();
    assert_eq!(
        parts,
        vec![(names[0].clone(), 150.0), (names[1].clone(), 200.0)],
        "one part per picked recipe at its mass"
    );

    s.dispatch(Action::SaveResult);
    let id = s.app.batch.built.as_ref().unwrap().saved_id.expect("saved");
    assert_eq!(s.app.lab.plans.len(), stored_before + 1);
    let stored = &s.app.lab.plans[s.app.plan_selected];
    assert_eq!(
        stored.summary.id, id,
        "the saved plan is selected for the bench"
    );
    assert_eq!(stored.plan.as_ref(), Some(&built.plan), "stored as planned");
    assert!(stored.is_open());
    // Saving twice is refused with a message, not a second copy.
    s.dispatch(Action::SaveResult);
    assert_eq!(s.app.lab.plans.len(), stored_before + 1);

    let t = std::time::Instant::now();
    s.dispatch(Action::Print);
    assert!(s.app.batch.printing, "the sheets render off the UI thread");
    tintlab::tui::plan::poll(&mut s, Some(Duration::from_secs(60)));
    println!("printing took {:.0} ms", t.elapsed().as_secs_f64() * 1e3);
    let printed = s.app.batch.printed.last().cloned().expect("printed");
    let sheets = dir.path().join("sheets");
    assert_eq!(
        printed.protocol,
        sheets.join("batch-2026-12-01-protocol.pdf")
    );
    assert_eq!(printed.labels, sheets.join("batch-2026-12-01-labels.pdf"));
    assert!(
        printed.predicted,
        "the demo lab has a pigment set: swatches printed"
    );
    let msg = s.app.message.clone().unwrap();
    assert!(
        msg.contains(&printed.protocol.display().to_string()),
        "{msg}"
    );

    let text = pdftotext(&printed.protocol);
    let mut pos = text
        .find("Weighings in working order")
        .expect("weighing table");
    for step in &built.plan.steps {
        let at = text[pos..].find(&step.label).unwrap_or_else(|| {
            panic!("step {} label `{}` missing (in order)", step.id, step.label)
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
    assert!(text.contains("Batch batch 2026-12-01"));
    assert!(text.contains("Predicted L*"), "colour prediction printed");
    // Lots from the demo lab's inventory.
    assert!(!text.contains("Lot fields are blank"));
    let labels = pdftotext(&printed.labels);
    for step in &built.plan.steps {
        let id = tintlab_sheet::label_id("batch 2026-12-01", step);
        assert!(labels.contains(&id), "label {id} missing");
    }

    // Back on the stored plans, the saved plan prints under its own name too.
    s.dispatch(Action::Back);
    assert!(!s.app.batch.building);
    s.dispatch(Action::Print);
    tintlab::tui::plan::poll(&mut s, Some(Duration::from_secs(60)));
    assert_eq!(s.app.batch.printed.len(), 2);
    assert!(s.app.batch.printed[1].protocol.exists());
}

#[test]
fn builder_refuses_clearly_and_cancels() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = session(&dir);
    s.dispatch(Action::Goto(Screen::Plan));
    s.dispatch(Action::Print);
    tintlab::tui::plan::poll(&mut s, Some(Duration::from_secs(60)));
    // The demo's stored plan prints from the list.
    assert_eq!(s.app.batch.printed.len(), 1);
    assert!(s.app.batch.printed[0].protocol.exists() && s.app.batch.printed[0].labels.exists());
    s.dispatch(Action::NewBatch);
    for (action, says) in [
        (Action::PlanBatch, "pick recipes first"),
        (Action::SaveResult, "plan the batch first"),
        (Action::Print, "plan the batch first"),
    ] {
        s.dispatch(action);
        let message = s.app.message.as_deref().unwrap_or_default();
        assert!(message.contains(says), "{says:?} missing from {message:?}");
    }
    // Picking twice unpicks; the mass stays within its limits.
    s.dispatch(Action::Select);
    s.dispatch(Action::Select);
    assert!(s.app.batch.picked.is_empty());
    for _ in 0..10 {
        s.dispatch(Action::LessMass);
    }
    assert_eq!(s.app.batch.picked[&0], tintlab::tui::plan::MIN_PART_MASS_G);
    s.dispatch(Action::PlanBatch);
    s.dispatch(Action::CancelJob);
    assert!(!s.app.batch.planning && s.plan_job.is_none());
    assert!(s.app.message.as_deref().unwrap().contains("cancelled"));
}

#[test]
fn builder_screens() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = session(&dir);
    s.dispatch(Action::Goto(Screen::Plan));
    s.dispatch(Action::NewBatch);
    s.dispatch(Action::Select);
    s.dispatch(Action::Down);
    s.dispatch(Action::Down);
    s.dispatch(Action::Select);
    insta::assert_snapshot!("plan_builder_picked", render(&s, 120, 40));
    s.dispatch(Action::PlanBatch);
    tintlab::tui::plan::poll(&mut s, Some(Duration::from_secs(60)));
    // The planner's time and the message vary from run to run.
    s.app.batch.built.as_mut().unwrap().seconds = 0.0;
    s.app.message = None;
    s.dispatch(Action::Right);
    insta::assert_snapshot!("plan_builder_planned", render(&s, 120, 40));
    s.dispatch(Action::ToggleHelp);
    insta::assert_snapshot!("plan_help", render(&s, 120, 40));
}
