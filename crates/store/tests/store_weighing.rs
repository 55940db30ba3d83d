//! Weighings on a real file: mass taken and added exactly, compositions following from what went
//! in (checked against hand arithmetic), lineage, corrections, plans and progress, and `check`
//! catching a tampered file.

mod common;
use common::*;
use tintlab_store::*;

fn frac(c: &Container, m: &str) -> f64 {
    c.composition().get(m).copied().unwrap_or(0.0)
}

/// Record the weighings `(source, target, grams)` one after another, each by `operator`.
fn weigh(s: &mut Store, operator: &str, steps: Vec<(Source, Target, f64)>) -> Vec<Recorded> {
    steps
        .into_iter()
        .map(|(source, target, g)| {
            s.record_weighing(&NewWeighing::simple(source, target, g, operator))
                .unwrap()
        })
        .collect()
}

/// `grams` of the lab's base stock into a new container `label` of `kind`, by "x".
fn from_base(s: &mut Store, label: &str, kind: ContainerKind, grams: f64) -> Recorded {
    weigh(
        s,
        "x",
        vec![(
            Source::container("BASE"),
            Target::new_or_existing(label, kind),
            grams,
        )],
    )
    .remove(0)
}

/// A stable correction of weighing `corrects` to `actual_g`, by "x", without balance frames.
fn correction(corrects: WeighingId, actual_g: f64, note: Option<&str>) -> NewCorrection {
    NewCorrection {
        corrects,
        actual_g,
        stable: true,
        raw_frames: vec![],
        balance_id: None,
        operator: "x".into(),
        note: note.map(String::from),
    }
}

/// Master batch: 10 g white + 190 g part A = 5 % white. Dilution: 20 g of it + 20 g part A =
/// 2.5 %. Final: 10 g dilution + 10 g red-free base + 0.5 g red = white 10*0.025/20.5.
#[test]
fn compositions_follow_from_weighings() {
    let mut lab = lab();
    let s = &mut lab.store;
    let mb = s
        .record_weighings(&[
            NewWeighing::simple(
                Source::lot("white", "W1"),
                Target::new_or_existing("MB-W", ContainerKind::MasterBatch),
                10.0,
                "bob",
            ),
            NewWeighing::simple(
                Source::container("BASE"),
                Target::existing("MB-W"),
                190.0,
                "bob",
            ),
        ])
        .unwrap();
    assert!(mb[0].target_created && !mb[1].target_created);
    assert_eq!(mb[1].source_mass_g, Some(810.0));
    assert_eq!(mb[1].target_mass_g, 200.0);
    let c = s.container("MB-W").unwrap();
    assert_eq!(c.mass_g, 200.0);
    assert_eq!(frac(&c, "white"), 0.05);
    assert_eq!(frac(&c, "partA"), 0.95);
    assert_eq!(c.pigment_fractions().len(), 1);

    weigh(
        s,
        "bob",
        vec![
            (
                Source::container("MB-W"),
                Target::new_or_existing("D1", ContainerKind::Dilution),
                20.0,
            ),
            (Source::container("BASE"), Target::existing("D1"), 20.0),
        ],
    );
    let d1 = s.container("D1").unwrap();
    assert!((frac(&d1, "white") - 0.025).abs() < 1e-12);
    assert_eq!(s.container("MB-W").unwrap().mass_g, 180.0);
    assert_eq!(s.container("BASE").unwrap().mass_g, 790.0);

    weigh(
        s,
        "bob",
        vec![
            (
                Source::container("D1"),
                Target::new_or_existing("F1", ContainerKind::FinalMix),
                10.0,
            ),
            (Source::container("BASE"), Target::existing("F1"), 10.0),
            (Source::lot("red", "R1"), Target::existing("F1"), 0.5),
        ],
    );
    let f1 = s.container("F1").unwrap();
    assert_eq!(f1.mass_g, 20.5);
    assert!((frac(&f1, "white") - 10.0 * 0.025 / 20.5).abs() < 1e-12);
    assert!((frac(&f1, "red") - 0.5 / 20.5).abs() < 1e-12);
    let total: f64 = f1.composition().values().sum();
    assert!((total - 1.0).abs() < 1e-12);

    // Lineage: parents with grams, and the ancestry back to the lots.
    let parents: Vec<(String, f64)> = f1
        .parents
        .iter()
        .map(|p| (p.source.to_string(), p.taken_g))
        .collect();
    assert_eq!(
        parents,
        vec![
            ("BASE".into(), 10.0),
            ("D1".into(), 10.0),
            ("red lot R1".into(), 0.5)
        ]
    );
    let d = s.container_detail("F1").unwrap();
    let anc: Vec<(usize, String)> = d
        .ancestry
        .iter()
        .map(|a| (a.depth, a.source.to_string()))
        .collect();
    assert!(anc.contains(&(2, "MB-W".into())));
    assert!(anc.contains(&(3, "white lot W1".into())));
    assert!(anc.contains(&(4, "partA lot A1".into())));
    assert_eq!(d.history.iter().map(|h| h.delta_g).sum::<f64>(), 20.5);
    let mbd = s.container_detail("MB-W").unwrap();
    assert_eq!(
        mbd.children,
        vec![Parent {
            source: SourceRef::Container { label: "D1".into() },
            taken_g: 20.0
        }]
    );
    assert_check_ok(s);
}

#[test]
fn taking_everything_uses_the_container_up_and_discard_records_waste() {
    let mut lab = lab();
    let s = &mut lab.store;
    weigh(
        s,
        "x",
        vec![
            (
                Source::container("BASE"),
                Target::new_or_existing("D", ContainerKind::Dilution),
                30.0,
            ),
            (
                Source::container("D"),
                Target::new_or_existing("E", ContainerKind::Dilution),
                30.0,
            ),
        ],
    );
    let d = s.container("D").unwrap();
    assert_eq!((d.state, d.mass_g), (ContainerState::UsedUp, 0.0));
    let e = s.discard("E").unwrap();
    assert_eq!((e.state, e.mass_g), (ContainerState::Discarded, 0.0));
    let hist = s.container_detail("E").unwrap().history;
    assert_eq!(hist.last().unwrap().kind, "discard");
    assert_eq!(hist.last().unwrap().delta_g, -30.0);
    let err = s
        .record_weighing(&NewWeighing::simple(
            Source::container("E"),
            Target::existing("BASE"),
            1.0,
            "x",
        ))
        .unwrap_err();
    assert!(matches!(err, StoreError::NotOpen { .. }), "{err}");
    assert_check_ok(s);
}

#[test]
fn corrections_are_new_rows_and_fix_mass_and_composition() {
    let mut lab = lab();
    let s = &mut lab.store;
    let w = weigh(
        s,
        "x",
        vec![
            (
                Source::container("BASE"),
                Target::new_or_existing("MB", ContainerKind::MasterBatch),
                95.0,
            ),
            (Source::lot("white", "W1"), Target::existing("MB"), 6.0),
        ],
    )
    .remove(1);
    // It was really 5 g: give 1 g of white back (to the lot, untracked).
    let c = s
        .record_correction(&correction(w.weighing_id, 5.0, Some("misread")))
        .unwrap();
    let mb = s.container("MB").unwrap();
    assert_eq!(mb.mass_g, 100.0);
    assert!((frac(&mb, "white") - 0.05).abs() < 1e-15);
    let orig = s.weighing(w.weighing_id).unwrap();
    assert_eq!(orig.actual_g, 6.0, "the original row is untouched");
    assert_eq!(
        s.weighing(c.weighing_id).unwrap().corrects,
        Some(w.weighing_id)
    );
    // Correcting the corrected row again is refused; correct the newest.
    let err = s
        .record_correction(&correction(w.weighing_id, 4.0, None))
        .unwrap_err();
    assert!(matches!(err, StoreError::AlreadyCorrected { .. }));
    // Upwards correction of a container-to-container weighing takes more from the source.
    let base0 = s.container("BASE").unwrap().mass_g;
    let w2 = weigh(
        s,
        "x",
        vec![(Source::container("BASE"), Target::existing("MB"), 10.0)],
    )
    .remove(0);
    s.record_correction(&correction(w2.weighing_id, 12.5, None))
        .unwrap();
    assert_eq!(s.container("BASE").unwrap().mass_g, base0 - 12.5);
    assert_eq!(s.container("MB").unwrap().mass_g, 112.5);
    assert_eq!(
        s.container("MB")
            .unwrap()
            .parents
            .iter()
            .find(|p| p.source.to_string() == "BASE")
            .unwrap()
            .taken_g,
        107.5
    );
    // The database refuses edits of the log itself.
    assert!(s
        .connection()
        .execute("UPDATE weighings SET actual_g = 1 WHERE id = 1", [])
        .is_err());
    assert!(s
        .connection()
        .execute("DELETE FROM weighings WHERE id = 1", [])
        .is_err());
    assert_check_ok(s);
}

#[test]
fn plans_and_progress_for_resuming() {
    let mut lab = lab();
    let s = &mut lab.store;
    let plan = serde_json::json!({"steps": [{"id": "s1", "label": "D-W-1"}, {"id": "s2", "label": "F-1"}]});
    let id = s.save_plan("batch 1", &plan, PlanStatus::Active).unwrap();
    assert_eq!(s.plan(id).unwrap().plan, plan);
    let mut w = NewWeighing::simple(
        Source::container("BASE"),
        Target::new_or_existing("D-W-1", ContainerKind::Dilution),
        20.0,
        "x",
    );
    w.plan_id = Some(id);
    w.step_id = Some("s1".into());
    w.target_g = Some(20.0);
    w.raw_frames = vec!["S S     20.00 g".into()];
    w.balance_id = Some("MT-SICS 1234".into());
    s.record_weighing(&w).unwrap();
    let p = s.plan_progress(id).unwrap();
    assert!(!p.is_done("s1"));
    assert_eq!(p.weighings_for("s1").count(), 1);
    w.source = Source::lot("white", "W1");
    w.actual_g = 1.0;
    w.completes_step = true;
    s.record_weighing(&w).unwrap();
    let p = s.plan_progress(id).unwrap();
    assert!(p.is_done("s1") && !p.is_done("s2"));
    assert_eq!(
        p.last_weighing().unwrap().raw_frames,
        vec!["S S     20.00 g".to_string()]
    );
    assert_eq!(p.weighings.len(), 2);
    s.set_plan_status(id, PlanStatus::Done).unwrap();
    assert_eq!(s.plans().unwrap()[0].status, PlanStatus::Done);
    assert!(matches!(
        s.plan_progress(id + 1),
        Err(StoreError::UnknownPlan(_))
    ));
}

#[test]
fn check_finds_tampering() {
    let mut lab = lab();
    let s = &mut lab.store;
    from_base(s, "D", ContainerKind::Dilution, 30.0);
    assert_check_ok(s);
    // Someone edits a mass by hand: both the ledger and the composition disagree.
    s.connection()
        .execute(
            "UPDATE containers SET mass_ng = mass_ng + 1000000 WHERE label = 'D'",
            [],
        )
        .unwrap();
    let r = s.check().unwrap();
    assert!(!r.ok());
    let text = format!("{:?}", r.problems);
    assert!(
        text.contains("container D") && text.contains("history sums to 30"),
        "{text}"
    );
    s.connection()
        .execute(
            "UPDATE containers SET mass_ng = mass_ng - 1000000 WHERE label = 'D'",
            [],
        )
        .unwrap();
    assert_check_ok(s);
    s.connection().execute("UPDATE container_components SET mass_ng = mass_ng - 5 WHERE container_id = (SELECT id FROM containers WHERE label = 'BASE')", []).unwrap();
    let r = s.check().unwrap();
    assert!(
        r.problems
            .iter()
            .any(|p| p.subject == "container BASE" && p.message.contains("partA")),
        "{:?}",
        r.problems
    );
}

#[test]
fn records_samples_and_json() {
    let mut lab = lab();
    let s = &mut lab.store;
    from_base(s, "S1", ContainerKind::CuredSample, 30.0);
    s.set_sample(
        "S1",
        Some(10.0),
        Some(&serde_json::json!({"name": "r", "fractions": {}})),
        Some("dil-2026"),
    )
    .unwrap();
    let m = serde_json::json!({"name": "S1 capture", "thickness_mm": 10.0, "bands": {}});
    s.add_measurement("S1", &m).unwrap();
    assert_eq!(s.measurements_in_set("dil-2026").unwrap(), vec![m]);
    let ps = serde_json::json!({"name": "fit-1", "pigments": {}});
    s.save_pigment_set(&ps, "fit of dil-2026").unwrap();
    assert_eq!(s.pigment_set("fit-1").unwrap(), ps);
    assert!(s.set_sample("BASE", Some(1.0), None, None).is_err());
    assert!(s.set_sample("S1", Some(-1.0), None, None).is_err());
    s.mark_cured("S1").unwrap();
    assert_eq!(s.container("S1").unwrap().state, ContainerState::Cured);
}
