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

/// A lab dir with the seeded database and the Table 2 plan file.
pub struct BenchLab {
    pub dir: tempfile::TempDir,
    pub db: PathBuf,
    pub plan_path: PathBuf,
    pub plan: tintlab_dilution::Plan,
}

pub fn bench_lab() -> BenchLab {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lab.db");
    seed(&db);
    let plan_path = plan_file(dir.path());
    let plan = serde_json::from_str(&std::fs::read_to_string(&plan_path).unwrap()).unwrap();
    BenchLab {
        dir,
        db,
        plan_path,
        plan,
    }
}

impl BenchLab {
    /// `bench run PLAN --simulate --headless [--script KEYS]`, not yet run.
    pub fn headless(&self, script: Option<&str>) -> Command {
        let mut c = bench(
            &self.db,
            self.dir.path(),
            &[
                "run",
                self.plan_path.to_str().unwrap(),
                "--simulate",
                "--headless",
            ],
        );
        if let Some(s) = script {
            c.args(["--script", s]);
        }
        c
    }

    /// Run it to the end; it must succeed. Returns its stderr.
    pub fn run_headless(&self, script: Option<&str>) -> String {
        let out = self.headless(script).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "{stderr}");
        stderr
    }

    /// The plan's id and progress in the lab (`None` before anything was weighed).
    pub fn progress(&self) -> Option<(PlanId, PlanProgress)> {
        let store = Store::open(&self.db).unwrap();
        let id = tintlab::bench::find_plan(&store, "table2.json", &self.plan).unwrap()?;
        Some((id, store.plan_progress(id).unwrap()))
    }

    /// `bench status PLAN --json`.
    pub fn status_json(&self) -> serde_json::Value {
        let out = bench(
            &self.db,
            self.dir.path(),
            &["status", self.plan_path.to_str().unwrap(), "--json"],
        )
        .output()
        .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).unwrap()
    }
}

/// What re-optimisation looks up in the lab: the Table 1 pigment set and the Table 2 recipes.
pub fn seed_reoptimisation(db: &Path) {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
    let mut s = Store::open(db).unwrap();
    let set: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(data.join("pigments/papas2013-table1.json")).unwrap(),
    )
    .unwrap();
    s.save_pigment_set(&set, "test").unwrap();
    for r in tintlab_model::Recipe::read_many(&data.join("recipes/papas2013-table2.json")).unwrap()
    {
        s.save_recipe(&serde_json::to_value(&r).unwrap()).unwrap();
    }
}

/// The recorded grams of every input of every step, in plan order; the weighings must follow it.
pub fn grams_by_step(
    plan: &tintlab_dilution::Plan,
    rec: &[tintlab_bench::Recorded],
) -> Vec<Vec<f64>> {
    let mut k = 0;
    let mut grams = vec![Vec::new(); plan.steps.len()];
    for (i, s) in plan.steps.iter().enumerate() {
        for _ in &s.inputs {
            assert_eq!(rec[k].step_id, s.id, "weighing {k} out of order");
            grams[i].push(rec[k].grams);
            k += 1;
        }
    }
    grams
}

/// Each step's composition recomputed from the grams (the planner's own routine); every part
/// but `except` meets its recipe within the planner's error bound.
pub fn assert_parts_within_bound(
    plan: &tintlab_dilution::Plan,
    grams: &[Vec<f64>],
    except: Option<&str>,
) -> Vec<BTreeMap<String, f64>> {
    let got = tintlab_dilution::accuracy::simulate(plan, |i, j| grams[i][j]);
    for part in plan
        .parts
        .iter()
        .filter(|p| Some(p.step.as_str()) != except)
    {
        let i = plan.steps.iter().position(|s| s.id == part.step).unwrap();
        for (p, &want) in &part.fractions {
            let have = got[i][p];
            let bound = part.relative_error[p];
            assert!(
                ((have - want) / want).abs() <= bound,
                "{} {p}: {have:e} vs {want:e}, bound {bound}",
                part.recipe
            );
        }
    }
    got
}
