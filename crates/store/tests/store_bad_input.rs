//! Bad input gets a specific error and leaves the database exactly as it was; an expired lot is
//! recorded with a warning.

mod common;
use std::collections::BTreeMap;

use common::*;
use tintlab_store::*;

fn refused(s: &mut Store, w: NewWeighing) -> StoreError {
    let before = snapshot(s);
    let err = s.record_weighing(&w).unwrap_err();
    assert_eq!(
        snapshot(s),
        before,
        "a refused weighing changed the database: {err}"
    );
    err
}

#[test]
fn unknown_labels_lots_and_plans() {
    let mut lab = lab();
    let s = &mut lab.store;
    let e = refused(
        s,
        NewWeighing::simple(
            Source::container("NOPE"),
            Target::existing("BASE"),
            1.0,
            "x",
        ),
    );
    assert!(
        matches!(&e, StoreError::UnknownContainer(l) if l == "NOPE"),
        "{e}"
    );
    assert!(e.to_string().contains("'NOPE'") && e.to_string().contains("stock list"));
    let e = refused(
        s,
        NewWeighing::simple(
            Source::container("BASE"),
            Target::existing("NEW-ONE"),
            1.0,
            "x",
        ),
    );
    assert!(matches!(e, StoreError::UnknownTarget(_)), "{e}");
    let e = refused(
        s,
        NewWeighing::simple(
            Source::lot("white", "W9"),
            Target::existing("BASE"),
            1.0,
            "x",
        ),
    );
    assert!(matches!(e, StoreError::UnknownLot { .. }), "{e}");
    let mut w = NewWeighing::simple(
        Source::container("BASE"),
        Target::new_or_existing("X", ContainerKind::Dilution),
        1.0,
        "x",
    );
    w.plan_id = Some(42);
    let e = refused(s, w);
    assert!(matches!(e, StoreError::UnknownPlan(42)), "{e}");
    let e = refused(
        s,
        NewWeighing::simple(
            Source::container("BASE"),
            Target::new_or_existing("BASE", ContainerKind::Dilution),
            1.0,
            "x",
        ),
    );
    assert!(matches!(e, StoreError::KindMismatch { .. }), "{e}");
}

#[test]
fn negative_nan_zero_infinite_masses() {
    let mut lab = lab();
    let s = &mut lab.store;
    for bad in [-1.0, 0.0, f64::NAN, f64::INFINITY, -0.0, 1e-12, 2e6] {
        let e = refused(
            s,
            NewWeighing::simple(
                Source::container("BASE"),
                Target::new_or_existing("D", ContainerKind::Dilution),
                bad,
                "x",
            ),
        );
        assert!(matches!(e, StoreError::InvalidMass { .. }), "{bad}: {e}");
        assert!(e.to_string().contains("grams"), "{e}");
    }
    let mut w = NewWeighing::simple(
        Source::container("BASE"),
        Target::new_or_existing("D", ContainerKind::Dilution),
        1.0,
        "x",
    );
    w.target_g = Some(f64::NAN);
    assert!(matches!(refused(s, w), StoreError::InvalidMass { .. }));
    let mut w = NewWeighing::simple(
        Source::Container {
            label: "BASE".into(),
            seen_mass_g: Some(-3.0),
        },
        Target::existing("BASE"),
        1.0,
        "x",
    );
    w.target = Target::new_or_existing("D", ContainerKind::Dilution);
    assert!(matches!(refused(s, w), StoreError::InvalidMass { .. }));
    let e = refused(
        s,
        NewWeighing::simple(
            Source::container("BASE"),
            Target::new_or_existing("D", ContainerKind::Dilution),
            1.0,
            "  ",
        ),
    );
    assert!(e.to_string().contains("operator"), "{e}");
}

#[test]
fn over_draw_and_stale_mass() {
    let mut lab = lab();
    let s = &mut lab.store;
    let e = refused(
        s,
        NewWeighing::simple(
            Source::container("BASE"),
            Target::new_or_existing("D", ContainerKind::Dilution),
            1000.000001,
            "x",
        ),
    );
    assert!(matches!(e, StoreError::InsufficientMass { .. }), "{e}");
    assert!(e.to_string().contains("holds 1000.0000 g"), "{e}");
    let e = refused(
        s,
        NewWeighing::simple(
            Source::Container {
                label: "BASE".into(),
                seen_mass_g: Some(999.0),
            },
            Target::new_or_existing("D", ContainerKind::Dilution),
            1.0,
            "x",
        ),
    );
    assert!(matches!(e, StoreError::StaleMass { .. }), "{e}");
    // The right seen mass goes through, and exactly all of it can be taken.
    s.record_weighing(&NewWeighing::simple(
        Source::Container {
            label: "BASE".into(),
            seen_mass_g: Some(1000.0),
        },
        Target::new_or_existing("D", ContainerKind::Dilution),
        1000.0,
        "x",
    ))
    .unwrap();
    assert_eq!(s.container("BASE").unwrap().mass_g, 0.0);
    assert_check_ok(s);
}

#[test]
fn expired_lot_is_recorded_with_a_warning() {
    let mut lab = lab();
    let s = &mut lab.store;
    let r = s
        .record_weighing(&NewWeighing::simple(
            Source::lot("red", "R-OLD"),
            Target::new_or_existing("MB-R", ContainerKind::MasterBatch),
            5.0,
            "x",
        ))
        .unwrap();
    assert_eq!(r.warnings.len(), 1);
    assert!(
        r.warnings[0].contains("expired on 2020-06-30"),
        "{:?}",
        r.warnings
    );
    let r = s
        .record_weighing(&NewWeighing::simple(
            Source::lot("red", "R1"),
            Target::existing("MB-R"),
            5.0,
            "x",
        ))
        .unwrap();
    assert!(r.warnings.is_empty());
    let (_, w) = s
        .add_lot(&NewLot {
            material: "white".into(),
            lot_number: "W-OLD".into(),
            received: date("2019-01-01"),
            expiry: Some(date("2019-12-31")),
        })
        .unwrap();
    assert_eq!(w.len(), 1);
    let before = snapshot(s);
    let e = s
        .add_lot(&NewLot {
            material: "white".into(),
            lot_number: "W-X".into(),
            received: date("2025-01-01"),
            expiry: Some(date("2024-01-01")),
        })
        .unwrap_err();
    assert!(
        e.to_string().contains("before the day it was received"),
        "{e}"
    );
    assert!(s
        .add_lot(&NewLot {
            material: "blue".into(),
            lot_number: "B".into(),
            received: date("2025-01-01"),
            expiry: None
        })
        .is_err());
    assert_eq!(snapshot(s), before);
}

#[test]
fn typed_composition_above_100_percent_or_invalid() {
    let mut lab = lab();
    let s = &mut lab.store;
    let before = snapshot(s);
    let spec = NewContainer::of_kind(ContainerKind::MasterBatch);
    let over = OpeningContents {
        mass_g: 100.0,
        fractions: BTreeMap::from([("white".into(), 0.6), ("red".into(), 0.5)]),
        remainder: None,
    };
    let e = s.add_container("OLD-MB", &spec, Some(&over)).unwrap_err();
    assert!(
        matches!(e, StoreError::Composition(_)) && e.to_string().contains("exceeds 100 %"),
        "{e}"
    );
    let neg = OpeningContents {
        mass_g: 100.0,
        fractions: BTreeMap::from([("white".into(), -0.1)]),
        remainder: None,
    };
    assert!(matches!(
        s.add_container("OLD-MB", &spec, Some(&neg)).unwrap_err(),
        StoreError::Composition(_)
    ));
    let nan = OpeningContents {
        mass_g: 100.0,
        fractions: BTreeMap::from([("white".into(), f64::NAN)]),
        remainder: None,
    };
    assert!(matches!(
        s.add_container("OLD-MB", &spec, Some(&nan)).unwrap_err(),
        StoreError::Composition(_)
    ));
    let unknown = OpeningContents {
        mass_g: 100.0,
        fractions: BTreeMap::from([("blue".into(), 0.05)]),
        remainder: None,
    };
    assert!(matches!(
        s.add_container("OLD-MB", &spec, Some(&unknown))
            .unwrap_err(),
        StoreError::UnknownMaterial(_)
    ));
    assert!(matches!(
        s.add_container("BASE", &spec, None).unwrap_err(),
        StoreError::LabelTaken(_)
    ));
    assert_eq!(snapshot(s), before);
    // A valid one: 5 % white, the rest the only base_a material.
    let ok = OpeningContents {
        mass_g: 100.0,
        fractions: BTreeMap::from([("white".into(), 0.05)]),
        remainder: None,
    };
    let c = s.add_container("OLD-MB", &spec, Some(&ok)).unwrap();
    assert_eq!(
        c.composition(),
        BTreeMap::from([("partA".into(), 0.95), ("white".into(), 0.05)])
    );
    assert_check_ok(s);
}
