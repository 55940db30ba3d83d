//! Shared by the bench tests: a lab seeded with what the Table 2 plan draws, and the plan file.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use tintlab_store::*;

pub const PIGMENTS: [&str; 6] = ["black", "blue", "green", "red", "white", "yellow"];

pub fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_tintlab"))
}

pub fn seed(db: &Path) {
    let mut s = Store::open(db).unwrap();
    let day = chrono::NaiveDate::from_ymd_opt(2026, 1, 1).unwrap();
    let exp = Some(chrono::NaiveDate::from_ymd_opt(2099, 1, 1).unwrap());
    for p in PIGMENTS {
        s.add_material(&NewMaterial::new(p, MaterialKind::Pigment))
            .unwrap();
        s.add_lot(&NewLot {
            material: p.into(),
            lot_number: format!("{p}-1"),
            received: day,
            expiry: exp,
        })
        .unwrap();
    }
    s.add_material(&NewMaterial::new("base A", MaterialKind::BaseA))
        .unwrap();
    s.add_material(&NewMaterial::new("catalyst B", MaterialKind::CatalystB))
        .unwrap();
    s.add_lot(&NewLot {
        material: "catalyst B".into(),
        lot_number: "B-1".into(),
        received: day,
        expiry: exp,
    })
    .unwrap();
    s.add_container(
        "BASE",
        &NewContainer::of_kind(ContainerKind::BaseStock),
        Some(&OpeningContents {
            mass_g: 6000.0,
            fractions: BTreeMap::new(),
            remainder: Some("base A".into()),
        }),
    )
    .unwrap();
    for p in PIGMENTS {
        let label = format!("M-{p}");
        s.record_weighings(&[
            NewWeighing::simple(
                Source::lot(p, format!("{p}-1")),
                Target::new_or_existing(&label, ContainerKind::MasterBatch),
                15.0,
                "seed",
            ),
            NewWeighing::simple(
                Source::container("BASE"),
                Target::existing(&label),
                285.0,
                "seed",
            ),
        ])
        .unwrap();
    }
}

/// The Table 2 plan, 300 g parts, written by `tintlab plan`.
pub fn plan_file(dir: &Path) -> PathBuf {
    let out = dir.join("table2.json");
    let recipes = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/recipes/papas2013-table2.json");
    let st = Command::new(bin())
        .args(["--log-file"])
        .arg(dir.join("log"))
        .arg("plan")
        .arg(&recipes)
        .args(["--mass", "300", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    out
}

pub fn bench(db: &Path, dir: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(bin());
    c.arg("--db")
        .arg(db)
        .arg("--log-file")
        .arg(dir.join("log"))
        .arg("bench")
        .args(args);
    c
}
