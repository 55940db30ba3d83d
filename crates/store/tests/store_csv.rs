//! CSV export and import: a round trip reproduces the inventory (masses to the nanogram,
//! compositions exactly), re-importing is harmless, a bad row names its line and changes
//! nothing, and the composition cell parser is property-tested.

mod common;
use std::collections::BTreeMap;

use common::*;
use proptest::prelude::*;
use tintlab_store::csv_io::{format_composition, parse_composition};
use tintlab_store::*;

fn export(s: &Store) -> (String, String) {
    let (mut lots, mut containers) = (vec![], vec![]);
    s.export_lots(&mut lots).unwrap();
    s.export_containers(&mut containers).unwrap();
    (
        String::from_utf8(lots).unwrap(),
        String::from_utf8(containers).unwrap(),
    )
}

#[test]
fn round_trip_into_a_fresh_database() {
    let mut lab = lab();
    let s = &mut lab.store;
    s.record_weighings(&[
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
        NewWeighing::simple(
            Source::container("MB-W"),
            Target::new_or_existing("D,1 \"odd\"", ContainerKind::Dilution),
            20.0 / 3.0,
            "bob",
        ),
        NewWeighing::simple(
            Source::lot("red", "R1"),
            Target::existing("D,1 \"odd\""),
            0.000123,
            "bob",
        ),
    ])
    .unwrap();
    s.discard("MB-W").unwrap();
    let (lots, containers) = export(s);
    assert!(
        lots.starts_with(
            "material,kind,supplier,colour_ref,mix_ratio_a_per_b,lot_number,received,expiry\n"
        ),
        "{lots}"
    );
    assert!(
        containers.starts_with("label,kind,state,mass_g,composition,location,made_by,note\n"),
        "{containers}"
    );

    let dir = tempfile::tempdir().unwrap();
    let mut t = Store::open(dir.path().join("copy.sqlite")).unwrap();
    let a = t.import_lots(lots.as_bytes(), "lots.csv").unwrap();
    assert_eq!((a.materials_added, a.lots_added), (4, 5));
    let b = t
        .import_containers(containers.as_bytes(), "containers.csv")
        .unwrap();
    assert_eq!(b.containers_added, 3);
    for (orig, copy) in s.containers().unwrap().iter().zip(t.containers().unwrap()) {
        assert_eq!(orig.label, copy.label);
        assert_eq!((orig.kind, orig.state), (copy.kind, copy.state));
        assert_eq!(orig.mass_g, copy.mass_g);
        assert_eq!(
            orig.components
                .iter()
                .map(|c| (&c.material, c.mass_g))
                .collect::<Vec<_>>(),
            copy.components
                .iter()
                .map(|c| (&c.material, c.mass_g))
                .collect::<Vec<_>>()
        );
    }
    assert_eq!(
        export(&t),
        export(s),
        "export of the import is the same text"
    );
    assert_check_ok(&t);
    // Importing again changes nothing.
    let again = t
        .import_containers(containers.as_bytes(), "containers.csv")
        .unwrap();
    assert_eq!((again.containers_added, again.skipped_unchanged), (0, 3));
    assert_eq!(
        t.import_lots(lots.as_bytes(), "lots.csv")
            .unwrap()
            .skipped_unchanged,
        5
    );
}

#[test]
fn bad_rows_name_their_line_and_change_nothing() {
    let mut lab = lab();
    let s = &mut lab.store;
    let before = snapshot(s);
    let head = "label,kind,state,mass_g,composition,location,made_by,note\n";
    let cases = [
        (format!("{head}OK1,dilution,open,10,partA=1,,,\nBAD,dilution,open,10,white=0.6;red=0.5,,,\n"), "line 3", "100 %"),
        (format!("{head}BAD,dilution,open,-10,partA=1,,,\n"), "line 2", "grams"),
        (format!("{head}BAD,dilution,open,NaN,partA=1,,,\n"), "line 2", "grams"),
        (format!("{head}BAD,dilution,open,10,blue=1,,,\n"), "line 2", "blue"),
        (format!("{head}BAD,jar,open,10,partA=1,,,\n"), "line 2", "jar"),
        (format!("{head}BASE,base_stock,open,5,partA=1,,,\n"), "line 2", "already exists"),
        (format!("{head}BAD,dilution,open,10,white:0.5,,,\n"), "line 2", "material=fraction"),
        (format!("{head}BAD,dilution,discarded,10,partA=1,,,\n"), "line 2", "mass_g 0"),
        ("label,kind\nX,dilution\n".to_string(), "", "missing column"),
    ];
    for (text, line, what) in cases {
        let e = s
            .import_containers(text.as_bytes(), "c.csv")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("c.csv: ") && e.contains(line) && e.contains(what),
            "{e}"
        );
        assert_eq!(snapshot(s), before, "{e}");
    }
    let lot_head =
        "material,kind,supplier,colour_ref,mix_ratio_a_per_b,lot_number,received,expiry\n";
    for (text, what) in [
        (
            format!("{lot_head}white,base_a,,,,W7,2025-01-01,\n"),
            "exists as pigment",
        ),
        (
            format!("{lot_head}blue,pigment,,,,B1,2025-13-01,\n"),
            "line 2",
        ),
        (
            format!("{lot_head}white,pigment,,,,W1,2021-01-01,\n"),
            "other dates",
        ),
    ] {
        let e = s
            .import_lots(text.as_bytes(), "l.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains(what), "{e}");
        assert_eq!(snapshot(s), before, "{e}");
    }
}

proptest! {
    #[test]
    fn composition_cells_round_trip(m in prop::collection::btree_map("[a-z][a-z0-9_ ]{0,8}[a-z0-9]", 0.0f64..=1.0, 0..6)) {
        let text = format_composition(&m);
        prop_assert_eq!(parse_composition(&text).unwrap(), m);
    }

    #[test]
    fn composition_parser_never_panics(s in "\\PC{0,40}") {
        if let Ok(m) = parse_composition(&s) {
            prop_assert!(m.values().all(|f| f.is_finite() && (0.0..=1.0).contains(f)));
        }
    }
}

#[test]
fn composition_parser_errors() {
    assert!(parse_composition("white=0.5;white=0.1")
        .unwrap_err()
        .contains("twice"));
    assert!(parse_composition("=0.5")
        .unwrap_err()
        .contains("no material"));
    assert!(parse_composition("white=abc")
        .unwrap_err()
        .contains("not a number"));
    assert!(parse_composition("white=1.5")
        .unwrap_err()
        .contains("between 0 and 1"));
    assert_eq!(
        parse_composition(" white = 0.25 ; ").unwrap(),
        BTreeMap::from([("white".to_string(), 0.25)])
    );
}
