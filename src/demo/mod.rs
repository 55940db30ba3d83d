//! The demo lab: a fresh lab database seeded through the real components, so `tintlab demo`
//! shows every screen working. Materials and lots for the shipped pigment set (paper Table 1),
//! base silicone and catalyst, 5 % master batches and one dilution made by recorded weighings,
//! targets "measured" by the Monte Carlo of the optics crate (one of them out of gamut), the
//! paper's Table 2 recipes and a ready plan from the dilution planner that reuses the shelf stock.
//!
//! The synthetic dilution database of section 6.1 comes along as real cured samples with their
//! measurements ([`dilution`]), so the Pigments screen can refit from the lab's records.
//!
//! Nothing here writes anywhere but the database path it is given.

pub mod dilution;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, Result};
use serde::Serialize;
use tintlab_dilution::{PlanRequest, Rules, ShelfStock};
use tintlab_model::{PigmentSet, Recipe};
use tintlab_store::{
    ContainerKind, MaterialKind, NewContainer, NewLot, NewMaterial, NewWeighing, OpeningContents,
    PlanStatus, Source, Store, Target,
};

/// Who the demo lab says made its stock.
pub const DEMO_OPERATOR: &str = "demo";
/// The base stock container every master batch and dilution draws from.
pub const BASE_STOCK: &str = "BASE-A1";
/// The catalyst (part B) lot number.
pub const CATALYST_LOT: &str = "B-2026-11";
/// The demo plan's name.
pub const DEMO_PLAN: &str = "demo batch: Table 2, 3 parts";
/// Recipes of the paper's Table 2 the demo plan mixes.
pub const PLAN_RECIPES: [&str; 3] = ["low-fat milk", "blue fabric softener", "red soap"];
/// Cured mass of each demo part, g.
pub const PART_MASS_G: f64 = 150.0;

/// What seeding made.
#[derive(Debug, Clone, Serialize)]
pub struct DemoSummary {
    pub db: PathBuf,
    /// Where the file that was at `db` went, when it was not a demo lab (never lost).
    pub backup: Option<PathBuf>,
    pub materials: usize,
    pub lots: usize,
    pub containers: usize,
    pub weighings: usize,
    pub targets: Vec<String>,
    pub recipes: usize,
    /// Cured samples of the dilution database, with one measurement each.
    pub database_samples: usize,
    pub plan_id: i64,
    pub plan_steps: usize,
    pub seconds: f64,
}

/// How much Monte Carlo the targets get: small counts keep seeding fast (the targets are
/// demonstration data, not a validation set).
#[derive(Debug, Clone, Copy)]
pub struct DemoOptions {
    pub photons_per_band: u64,
    pub seed: u64,
}

impl Default for DemoOptions {
    fn default() -> Self {
        DemoOptions {
            photons_per_band: 4_000,
            seed: 2026,
        }
    }
}

/// The demo lab's default file: in the data directory, never the user's lab database.
pub fn default_demo_db() -> PathBuf {
    crate::paths::data_dir()
        .join("demo")
        .join("demo-lab.sqlite")
}

/// Remove an old demo database (and its WAL files) at `path`.
fn remove_old(path: &Path) -> Result<()> {
    for suffix in ["", "-wal", "-shm"] {
        let mut p = path.as_os_str().to_owned();
        p.push(suffix);
        let p = PathBuf::from(p);
        if p.exists() {
            std::fs::remove_file(&p)
                .with_context(|| format!("cannot remove the old demo lab {}", p.display()))?;
        }
    }
    Ok(())
}

/// Whether `path` holds a demo lab (one with the demo plan): only such a file is replaced
/// without a backup.
fn is_demo_lab(path: &Path) -> bool {
    Store::open_read_only(path)
        .and_then(|s| s.plans())
        .is_ok_and(|plans| plans.iter().any(|p| p.name == DEMO_PLAN))
}

/// Keep whatever is at `db` unless it is an earlier demo lab: a lab is copied with SQLite's
/// online backup (its write-ahead log included), any other file moved aside, both to
/// `<name>.<time>.bak` beside it. Returns the backup's path.
fn keep_existing(db: &Path) -> Result<Option<PathBuf>> {
    if std::fs::symlink_metadata(db).is_err() || is_demo_lab(db) {
        return Ok(None);
    }
    let stamp = chrono::Utc::now().format("%Y%m%dT%H%M%S%.3fZ").to_string();
    if let Ok(lab) = Store::open_read_only(db) {
        let name = db
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let dest = db.with_file_name(format!("{name}.{stamp}.bak"));
        lab.backup(&dest).with_context(|| {
            format!(
                "cannot back up {} before seeding the demo lab there",
                db.display()
            )
        })?;
        return Ok(Some(dest));
    }
    Ok(tintlab_files::back_up_existing(db, &stamp)?)
}

/// Seed a fresh demo lab at `db`. An earlier demo lab there is replaced; any other file is
/// backed up first ([`DemoSummary::backup`]).
pub fn seed(db: &Path, data_dir: &Path, opts: &DemoOptions) -> Result<DemoSummary> {
    let t0 = Instant::now();
    tintlab_store::location::sqlite_file(db)?;
    if db.is_dir() {
        anyhow::bail!(
            "{} is a folder; give the demo lab a file path",
            db.display()
        );
    }
    if let Some(dir) = db.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let backup = keep_existing(db)?;
    remove_old(db)?;
    let mut store =
        Store::open(db).with_context(|| format!("cannot create the demo lab {}", db.display()))?;
    // The demo lab is rebuilt on every start: no need to wait for the disk on each of its ~200
    // seeding transactions (the app reopens it with the store's own synchronous=FULL).
    store
        .connection()
        .pragma_update(None, "synchronous", "OFF")
        .context("cannot configure the demo lab")?;
    let (set, set_source) = crate::shipped::pigment_set(data_dir)?;
    let (recipes, _) = crate::shipped::recipes(data_dir)?;
    let today = crate::clock::today();

    // Materials and lots.
    for name in stock_pigments(&set) {
        let mut m = NewMaterial::new(name, MaterialKind::Pigment);
        m.supplier = Some("demo pigments".into());
        store.add_material(&m)?;
        let lot_number = format!("{}-0412", name.to_uppercase());
        // The yellow lot expires soon, so Today has something to warn about.
        let expiry = if name == "yellow" {
            today + chrono::Days::new(12)
        } else {
            today + chrono::Days::new(400)
        };
        store.add_lot(&NewLot {
            material: name.into(),
            lot_number,
            received: today - chrono::Days::new(30),
            expiry: Some(expiry),
        })?;
    }
    store.add_material(&NewMaterial::new("base silicone A", MaterialKind::BaseA))?;
    let mut catalyst = NewMaterial::new("catalyst B", MaterialKind::CatalystB);
    catalyst.mix_ratio_a_per_b = Some(1.0 / rules_catalyst_ratio());
    store.add_material(&catalyst)?;
    store.add_lot(&NewLot {
        material: "base silicone A".into(),
        lot_number: "A-2026-11".into(),
        received: today - chrono::Days::new(20),
        expiry: Some(today + chrono::Days::new(300)),
    })?;
    store.add_lot(&NewLot {
        material: "catalyst B".into(),
        lot_number: CATALYST_LOT.into(),
        received: today - chrono::Days::new(20),
        expiry: Some(today + chrono::Days::new(300)),
    })?;

    // Base stock on the shelf, then a 5 % master batch of every pigment (Rules::master_fraction).
    let mut spec = NewContainer::of_kind(ContainerKind::BaseStock);
    spec.location = Some("shelf 1".into());
    spec.made_by = Some(DEMO_OPERATOR.into());
    store.add_container(
        BASE_STOCK,
        &spec,
        Some(&OpeningContents {
            mass_g: 5000.0,
            fractions: BTreeMap::new(),
            remainder: Some("base silicone A".into()),
        }),
    )?;
    let rules = Rules::default();
    for name in stock_pigments(&set) {
        let label = master_label(name);
        let total_g = if name == "green" { 40.0 } else { 200.0 };
        let pigment_g = total_g * rules.master_fraction;
        let mut target = Target::new_or_existing(&label, ContainerKind::MasterBatch);
        if let Some(c) = target.create.as_mut() {
            c.location = Some("shelf 2".into());
            c.made_by = Some(DEMO_OPERATOR.into());
        }
        store.record_weighings(&[
            NewWeighing::simple(
                Source::lot(name, format!("{}-0412", name.to_uppercase())),
                target,
                pigment_g,
                DEMO_OPERATOR,
            ),
            NewWeighing::simple(
                Source::container(BASE_STOCK),
                Target::existing(&label),
                total_g - pigment_g,
                DEMO_OPERATOR,
            ),
        ])?;
    }
    // One rung of dilution stock (1.25 % white: 5 % / 2 / 2), made from the master batch.
    let mut target = Target::new_or_existing("D-white-1.25", ContainerKind::Dilution);
    if let Some(c) = target.create.as_mut() {
        c.location = Some("shelf 2".into());
        c.made_by = Some(DEMO_OPERATOR.into());
    }
    store.record_weighings(&[
        NewWeighing::simple(
            Source::container(master_label("white")),
            target,
            20.0,
            DEMO_OPERATOR,
        ),
        NewWeighing::simple(
            Source::container(BASE_STOCK),
            Target::existing("D-white-1.25"),
            60.0,
            DEMO_OPERATOR,
        ),
    ])?;

    store.save_pigment_set(
        &serde_json::to_value(&set)?,
        &format!(
            "shipped {} ({set_source})",
            crate::shipped::PIGMENT_SET.name
        ),
    )?;
    for r in &recipes {
        store.save_recipe(&serde_json::to_value(r)?)?;
    }
    let database = dilution::shipped(data_dir)?;
    let database_samples = dilution::seed_samples(&mut store, &database, "base silicone A")?;

    // Targets: two Table 2 recipes and one out-of-gamut material, "measured" by Monte Carlo
    // (or taken from the shipped copy of exactly that Monte Carlo, see `measure_targets`).
    let mut target_names = Vec::new();
    for m in measure_targets(data_dir, &set, &recipes, opts)? {
        store.save_target(&serde_json::to_value(&m)?)?;
        target_names.push(m.name.clone());
    }

    // The ready plan, reusing the shelf's dilution stock.
    let chosen: Vec<Recipe> = PLAN_RECIPES
        .iter()
        .filter_map(|n| recipes.iter().find(|r| r.name == *n).cloned())
        .collect();
    let mut req = PlanRequest::new(&chosen, PART_MASS_G, 1);
    req.rules.max_total_fraction = set.max_total_fraction;
    req.known_pigments = Some(stock_pigments(&set).into_iter().map(String::from).collect());
    req.today = Some(today.to_string());
    req.stock = store
        .containers()?
        .into_iter()
        .filter(|c| c.kind == ContainerKind::Dilution)
        .map(|c| ShelfStock {
            label: c.label.clone(),
            fractions: c.pigment_fractions(),
            mass_g: c.mass_g,
            expiry: None,
        })
        .collect();
    let plan = tintlab_dilution::plan(&req).context("the planner refused the demo batch")?;
    let plan_id = store.save_plan(DEMO_PLAN, &serde_json::to_value(&plan)?, PlanStatus::Active)?;

    Ok(DemoSummary {
        db: db.to_path_buf(),
        backup,
        materials: store.materials()?.len(),
        lots: store.lots()?.len(),
        containers: store.containers()?.len(),
        weighings: store.weighings()?.len(),
        targets: target_names,
        recipes: recipes.len(),
        database_samples,
        plan_id,
        plan_steps: plan.steps.len(),
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// The shipped Monte Carlo of the demo targets, relative to the data directory: a cache of
/// [`simulate_targets`] with the default [`DemoOptions`] (the Monte Carlo is seeded per photon,
/// so it is the same on every machine; `tests/demo_dilution.rs` checks the file against a fresh
/// run). Start-up reads it instead of spending ~0.3 s simulating.
pub const TARGETS_FILE: &str = "demo/targets.json";

#[derive(Debug, Serialize, serde::Deserialize)]
pub struct ShippedTargets {
    pub photons_per_band: u64,
    pub seed: u64,
    pub targets: Vec<serde_json::Value>,
}

/// The demo targets, simulated by Monte Carlo with `opts`.
pub fn simulate_targets(
    set: &PigmentSet,
    recipes: &[Recipe],
    opts: &DemoOptions,
) -> Result<Vec<tintlab_measure::Measurement>> {
    let spec = tintlab_fit::synth::MeasureSpec {
        reflectance_photons: opts.photons_per_band,
        profile_photons: opts.photons_per_band,
        r_max_mm: 15.0,
        seed: opts.seed,
        ..Default::default()
    };
    let mut out = Vec::new();
    for (name, note, slabs) in &demo_targets(set, recipes)? {
        let mut m = tintlab_fit::synth::measure_by_mc(name, slabs, &spec)
            .with_context(|| format!("cannot simulate the demo target {name}"))?;
        m.provenance.notes.push(note.clone());
        out.push(m);
    }
    Ok(out)
}

/// The shipped targets when they were made with `opts`, else a fresh simulation.
fn measure_targets(
    data_dir: &Path,
    set: &PigmentSet,
    recipes: &[Recipe],
    opts: &DemoOptions,
) -> Result<Vec<tintlab_measure::Measurement>> {
    let (text, path) = crate::shipped::DEMO_TARGETS.read_text(data_dir)?;
    let shipped: ShippedTargets = serde_json::from_str(&text)
        .with_context(|| format!("{path} is not a demo targets file"))?;
    if shipped.photons_per_band == opts.photons_per_band && shipped.seed == opts.seed {
        return shipped
            .targets
            .iter()
            .map(|t| {
                tintlab_measure::Measurement::from_json_str(&t.to_string())
                    .with_context(|| format!("in {path}"))
            })
            .collect();
    }
    simulate_targets(set, recipes, opts)
}

/// Part A per part B of the demo silicone (the planner's default catalyst ratio, 10:1).
fn rules_catalyst_ratio() -> f64 {
    Rules::default().catalyst_ratio
}

/// The store label of a pigment's master batch.
pub fn master_label(pigment: &str) -> String {
    format!("MB-{pigment}")
}

/// A demo target: name, provenance note, per-band slabs.
type DemoTarget = (String, String, Vec<tintlab_fit::forward::SlabBand>);

/// The pigments of a set that get lots and master batches: all but the base silicone itself,
/// which the set carries as a "pigment" for its own scattering.
pub fn stock_pigments(set: &PigmentSet) -> Vec<&str> {
    set.pigment_names()
        .into_iter()
        .filter(|p| *p != "base")
        .collect()
}

fn demo_targets(set: &PigmentSet, recipes: &[Recipe]) -> Result<Vec<DemoTarget>> {
    let mut out = Vec::new();
    for name in ["white chocolate", "strawberry yogurt drink"] {
        let r = recipes
            .iter()
            .find(|r| r.name == name)
            .with_context(|| format!("Table 2 has no recipe '{name}'"))?;
        let mix = set.mix(&r.fractions)?;
        out.push((
            format!("target: {name}"),
            format!("Monte Carlo of the Table 2 recipe '{name}' (reachable by construction)"),
            tintlab_fit::synth::slabs_of(&mix, r.thickness_mm, set.eta),
        ));
    }
    // A cyan glow: it absorbs orange and red 600 times more than green (sigma_a 0.3 against
    // 0.0005 1/mm). The pigment that absorbs orange most selectively (blue) has only 6 times the
    // contrast, so no mix within the cure limit reaches it.
    let sigma_s_per_mm = 1.5;
    let sigma_a_per_mm = [0.0005, 0.0005, 0.0005, 0.3, 0.3];
    out.push((
        "target: cyan glow (out of gamut)".into(),
        "Monte Carlo of a made-up material (reduced scattering 1.5 1/mm, absorption 0.0005 1/mm in blue to green, 0.3 1/mm in orange and red): out of gamut by construction".into(),
        sigma_a_per_mm
            .iter()
            .map(|a| tintlab_fit::forward::SlabBand::from_coefficients(sigma_s_per_mm, *a, Some(10.0), set.eta))
            .collect(),
    ));
    Ok(out)
}
