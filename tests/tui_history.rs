//! The Targets screen's history panel: a demo lab with three replicas of one target
//! (two measured, one not yet), made by recorded weighings; the screen shows every replica with
//! its distance to the target, its share of the first replica's distance and its as-made
//! recipe, and the distance plot. Insta snapshot on TestBackend, plus checks on the history
//! data itself (the distances are the library's measured-vs-measured distances).

use std::collections::BTreeMap;
use std::path::PathBuf;

use chrono::{NaiveDate, TimeZone, Utc};
use ratatui::backend::TestBackend;
use ratatui::Terminal;
use tintlab::demo::{self, DemoOptions};
use tintlab::tui::{view, Action, KeyMap, Screen, Session};
use tintlab_measure::Measurement;
use tintlab_model::PigmentSet;
use tintlab_store::*;

fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data")
}

const TARGET: &str = "target: white chocolate";

/// Weigh a replica of `fractions` (100 g part) from fresh lots and the demo's base stock.
fn replica(s: &mut Store, label: &str, fractions: &BTreeMap<String, f64>) -> Replica {
    let mix = format!("F-{label}");
    let mut pigments_g = 0.0;
    for (p, f) in fractions {
        let g = f * 100.0;
        if g < 1e-6 {
            continue;
        }
        pigments_g += g;
        s.record_weighing(&NewWeighing::simple(
            Source::lot(p, "HIST-1"),
            Target::new_or_existing(&mix, ContainerKind::FinalMix),
            g,
            "tester",
        ))
        .unwrap();
    }
    s.record_weighing(&NewWeighing::simple(
        Source::container(demo::BASE_STOCK),
        Target::new_or_existing(&mix, ContainerKind::FinalMix),
        100.0 - pigments_g,
        "tester",
    ))
    .unwrap();
    s.record_weighing(&NewWeighing::simple(
        Source::container(&mix),
        Target::new_or_existing(label, ContainerKind::CuredSample),
        80.0,
        "tester",
    ))
    .unwrap();
    s.record_replica(&NewReplica {
        sample: label.into(),
        target: TARGET.into(),
        recipe: serde_json::json!({"name": format!("{label} recipe"), "fractions": fractions}),
        recipe_name: None,
        plan_id: None,
        pigment_set: None,
        thickness_mm: None,
    })
    .unwrap()
}

#[test]
fn targets_screen_shows_the_replica_history() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("demo.sqlite");
    demo::seed(
        &db,
        &data_dir(),
        &DemoOptions {
            photons_per_band: 2000,
            seed: 7,
        },
    )
    .unwrap();
    let mut store = Store::open(&db).unwrap();
    let set: PigmentSet =
        serde_json::from_value(store.choose_pigment_set(None).unwrap().set).unwrap();
    let target = Measurement::from_json_str(&store.target(TARGET).unwrap().to_string()).unwrap();
    let recipe: BTreeMap<String, f64> =
        serde_json::from_value(store.recipe("white chocolate").unwrap()["fractions"].clone())
            .unwrap();
    for p in recipe.keys() {
        if !store.materials().unwrap().iter().any(|m| &m.name == p) {
            store
                .add_material(&NewMaterial::new(p.clone(), MaterialKind::Pigment))
                .unwrap();
        }
        store
            .add_lot(&NewLot {
                material: p.clone(),
                lot_number: "HIST-1".into(),
                received: "2026-11-01".parse().unwrap(),
                expiry: None,
            })
            .unwrap();
    }
    let model =
        tintlab_fit::forward::model_for(tintlab_fit::forward::ProfileModel::Qd, None, &data_dir())
            .unwrap();
    // Replica 1 with 40 % too much of every pigment, replica 2 with 5 % too little, replica 3
    // made but not measured yet. "Measured" with the forward model (fast and deterministic).
    let mut distances = Vec::new();
    for (k, factor) in [(1, 1.4), (2, 0.95), (3, 1.0)] {
        let label = format!("WC-R{k}");
        let f: BTreeMap<String, f64> = recipe
            .iter()
            .map(|(p, x)| (p.clone(), x * factor))
            .collect();
        let r = replica(&mut store, &label, &f);
        if k == 3 {
            continue;
        }
        let slabs = tintlab_fit::synth::slabs_of(
            &set.mix(&r.as_made).unwrap(),
            target.thickness_mm,
            set.eta,
        );
        let m = tintlab_fit::synth::measure_by_model(
            &label,
            &slabs,
            model.as_ref(),
            &tintlab_fit::synth::MeasureSpec {
                seed: k,
                ..Default::default()
            },
        )
        .unwrap();
        distances.push(tintlab_fit::correct::replica_distance(&target, &m).unwrap());
        store
            .add_measurement(&label, &serde_json::to_value(&m).unwrap())
            .unwrap();
    }
    assert!(
        distances[1] < distances[0],
        "closer recipe, smaller distance: {distances:?}"
    );

    let mut s = Session::new(
        store,
        KeyMap::default(),
        false,
        chrono::Local::now().date_naive(),
        data_dir(),
    )
    .unwrap();
    s.app.lab.pin_times(
        NaiveDate::from_ymd_opt(2026, 12, 1).unwrap(),
        Utc.with_ymd_and_hms(2026, 12, 1, 9, 30, 0).unwrap(),
    );
    let rows = &s.app.lab.target_history[TARGET];
    assert_eq!(
        rows.iter().map(|r| r.sample.as_str()).collect::<Vec<_>>(),
        ["WC-R1", "WC-R2", "WC-R3"]
    );
    assert_eq!(rows[0].distance, Some(distances[0]));
    assert_eq!(rows[1].distance, Some(distances[1]));
    assert_eq!(rows[2].distance, None);
    assert_eq!(rows[2].note.as_deref(), Some("not measured yet"));
    assert_eq!(
        s.app.lab.target_history.len(),
        1,
        "only targets with replicas"
    );

    s.dispatch(Action::Goto(Screen::Targets));
    let index = s
        .app
        .lab
        .targets
        .iter()
        .position(|t| t.name == TARGET)
        .unwrap();
    for _ in 0..index {
        s.dispatch(Action::Down);
    }
    let mut t = Terminal::new(TestBackend::new(120, 40)).unwrap();
    t.draw(|f| view::render(f, &s.app)).unwrap();
    let screen = t.backend().to_string();
    assert!(
        screen.contains("Replicas of target: white chocolate"),
        "{screen}"
    );
    assert!(screen.contains("unmeasured"), "{screen}");
    insta::assert_snapshot!("targets_history", screen);
}
