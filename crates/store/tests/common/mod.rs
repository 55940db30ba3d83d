//! Shared set-up for the store's integration tests: a real SQLite file in a temp dir, with a
//! small lab (white and red pigment lots, a part A base stock).
#![allow(dead_code)]

use chrono::NaiveDate;
use tintlab_store::*;

pub struct Lab {
    pub dir: tempfile::TempDir,
    pub store: Store,
}

pub fn db_path(dir: &tempfile::TempDir) -> std::path::PathBuf {
    dir.path().join("lab.sqlite")
}

pub fn date(s: &str) -> NaiveDate {
    s.parse().unwrap()
}

/// Materials white, red (pigments), partA (base_a), partB (catalyst); lots W1, R1 (not expiring),
/// R-OLD (expired 2020), A1; container BASE holding 1000 g of part A.
pub fn lab() -> Lab {
    let dir = tempfile::tempdir().unwrap();
    let mut store = Store::open(db_path(&dir)).unwrap();
    seed(&mut store);
    Lab { dir, store }
}

pub fn seed(store: &mut Store) {
    for (name, kind) in [
        ("white", MaterialKind::Pigment),
        ("red", MaterialKind::Pigment),
        ("partA", MaterialKind::BaseA),
        ("partB", MaterialKind::CatalystB),
    ] {
        store.add_material(&NewMaterial::new(name, kind)).unwrap();
    }
    for (m, lot, exp) in [
        ("white", "W1", None),
        ("red", "R1", None),
        ("red", "R-OLD", Some("2020-06-30")),
        ("partA", "A1", None),
        ("partB", "B1", None),
    ] {
        store
            .add_lot(&NewLot {
                material: m.into(),
                lot_number: lot.into(),
                received: date("2020-01-01"),
                expiry: exp.map(date),
            })
            .unwrap();
    }
    store
        .record_weighing(&NewWeighing::simple(
            Source::lot("partA", "A1"),
            Target::new_or_existing("BASE", ContainerKind::BaseStock),
            1000.0,
            "alice",
        ))
        .unwrap();
}

/// Everything that a refused write must leave as it was.
pub fn snapshot(store: &Store) -> (Vec<Container>, Vec<Weighing>, Vec<Lot>, Vec<Material>) {
    (
        store.containers().unwrap(),
        store.weighings().unwrap(),
        store.lots().unwrap(),
        store.materials().unwrap(),
    )
}

pub fn assert_check_ok(store: &Store) {
    let r = store.check().unwrap();
    assert!(r.ok(), "db check found problems: {:#?}", r.problems);
}
