//! Shared set-up for the replica-loop tests: a lab whose materials are the pigments
//! of Table 1, replicas "made" by recorded weighings, and samples "measured" by the Monte Carlo
//! with the TRUE pigments through the device simulator (image capture, then import), as a real
//! capture would be.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Output;

use tintlab_measure::capture::{import_capture_path, ImportOptions};
use tintlab_measure::simulate::{render_capture, DeviceSim, OutputFormat, SimOptions};
use tintlab_measure::simulate_mc::{params_from_mix, sample_from_monte_carlo, McSettings};
use tintlab_measure::Measurement;
use tintlab_model::PigmentSet;
use tintlab_store::*;

pub const BASE: &str = "BASE";
pub const OPERATOR: &str = "loop-test";

pub fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data")
}

/// The ground truth: the paper's Table 1.
pub fn truth() -> PigmentSet {
    PigmentSet::read(&data_dir().join("pigments/papas2013-table1.json")).unwrap()
}

/// The imperfect database: Table 1 with some coefficients off by 10-30 %.
pub fn perturbed(truth: &PigmentSet) -> PigmentSet {
    let mut s = truth.clone();
    s.name = "table1-perturbed".into();
    s.source = Some("Table 1 with red sigma_a +25 %, yellow sigma_a -20 %, white sigma_s -12 %, yellow sigma_s +15 % (an imperfect fit)".into());
    let p = &mut s.pigments;
    p.get_mut("red")
        .unwrap()
        .sigma_a
        .iter_mut()
        .for_each(|x| *x *= 1.25);
    p.get_mut("yellow")
        .unwrap()
        .sigma_a
        .iter_mut()
        .for_each(|x| *x *= 0.80);
    p.get_mut("white")
        .unwrap()
        .sigma_s
        .iter_mut()
        .for_each(|x| *x *= 0.88);
    p.get_mut("yellow")
        .unwrap()
        .sigma_s
        .iter_mut()
        .for_each(|x| *x *= 1.15);
    s
}

/// Monte Carlo effort per simulated capture (modest: the default test profile must stay fast).
pub struct Effort {
    pub profile_photons: u64,
    pub device_photons: u64,
}

pub const MODEST: Effort = Effort {
    profile_photons: 250_000,
    device_photons: 20_000,
};

/// "Measure" a mixture of the TRUE pigments: Monte Carlo truth, the device simulator's capture
/// folder (PNG exposure stacks with noise, drift and reference patches), then the importer.
pub fn measure(
    name: &str,
    truth: &PigmentSet,
    fractions: &BTreeMap<String, f64>,
    thickness_mm: f64,
    seed: u64,
    effort: &Effort,
    dir: &Path,
) -> Measurement {
    let nonzero: BTreeMap<String, f64> = fractions
        .iter()
        .filter(|(_, f)| **f > 0.0)
        .map(|(k, v)| (k.clone(), *v))
        .collect();
    let params = params_from_mix(&truth.mix(&nonzero).unwrap()).unwrap();
    let mc = McSettings {
        profile_photons: effort.profile_photons,
        device_photons: effort.device_photons,
        dr_mm: 0.05,
        r_max_mm: 16.0,
        seed,
        fibre_diameter_mm: 1.0,
    };
    let sample =
        sample_from_monte_carlo(name, &params, Some(thickness_mm), truth.eta, &mc).unwrap();
    let mut opts = SimOptions::new(DeviceSim::new(200, 120, 0.08).unwrap());
    opts.format = OutputFormat::Png;
    opts.seed = seed;
    opts.sample_id = Some(name.to_string());
    let out = dir.join(format!("capture-{name}"));
    render_capture(&sample, &opts, &out).unwrap();
    let (mut m, _) = import_capture_path(
        &out,
        &ImportOptions {
            hash_sources: false,
            ..ImportOptions::default()
        },
    )
    .unwrap();
    m.name = name.to_string();
    m
}

/// A lab with a lot of every pigment of `set`, part A base stock and a part B catalyst lot.
pub fn new_lab(path: &Path, set: &PigmentSet) -> Store {
    let mut s = Store::open(path).unwrap();
    for p in set.pigment_names() {
        s.add_material(&NewMaterial::new(p, MaterialKind::Pigment))
            .unwrap();
        s.add_lot(&NewLot {
            material: p.into(),
            lot_number: format!("{p}-1"),
            received: "2026-01-01".parse().unwrap(),
            expiry: None,
        })
        .unwrap();
    }
    s.add_material(&NewMaterial::new("partA", MaterialKind::BaseA))
        .unwrap();
    s.add_lot(&NewLot {
        material: "partA".into(),
        lot_number: "A-1".into(),
        received: "2026-01-01".parse().unwrap(),
        expiry: None,
    })
    .unwrap();
    s.record_weighing(&NewWeighing::simple(
        Source::lot("partA", "A-1"),
        Target::new_or_existing(BASE, ContainerKind::BaseStock),
        10_000.0,
        OPERATOR,
    ))
    .unwrap();
    s
}

/// Make a replica of `part_g` grams by weighings: each pigment straight from its lot at the
/// recipe's fraction times `pour_factor[pigment]` (1 = as planned; 1.3 = a 30 % over-pour),
/// the base to make up the part, into final mix `F-<label>`, then poured into the cured sample
/// `<label>`, recorded as the replica of `target` with `tintlab replica add` (as a technician
/// records it).
#[allow(clippy::too_many_arguments)]
pub fn make_replica(
    s: &mut Store,
    label: &str,
    target: &str,
    recipe_name: &str,
    recipe: &BTreeMap<String, f64>,
    pour_factor: &BTreeMap<String, f64>,
    set_name: &str,
    thickness_mm: f64,
) -> Replica {
    weigh_replica(s, label, recipe, pour_factor);
    register_replica(
        s,
        label,
        target,
        recipe_name,
        recipe,
        set_name,
        thickness_mm,
    )
}

/// The weighings of [`make_replica`]: pigments, base to 100 g into `F-<label>`, 90 g of it
/// poured into the cured sample `<label>`.
pub fn weigh_replica(
    s: &mut Store,
    label: &str,
    recipe: &BTreeMap<String, f64>,
    pour_factor: &BTreeMap<String, f64>,
) {
    let part_g = 100.0;
    let mix = format!("F-{label}");
    let mut pigment_g = 0.0;
    let mut first = true;
    for (p, f) in recipe {
        // Below a microgram in a 100 g part nothing is weighed (as the planner drops it).
        let g = f * part_g * pour_factor.get(p).copied().unwrap_or(1.0);
        if g < 1e-6 {
            continue;
        }
        pigment_g += g;
        let t = if first {
            Target::new_or_existing(&mix, ContainerKind::FinalMix)
        } else {
            Target::existing(&mix)
        };
        first = false;
        s.record_weighing(&NewWeighing::simple(
            Source::lot(p, format!("{p}-1")),
            t,
            g,
            OPERATOR,
        ))
        .unwrap();
    }
    s.record_weighing(&NewWeighing::simple(
        Source::container(BASE),
        Target::new_or_existing(&mix, ContainerKind::FinalMix),
        part_g - pigment_g,
        OPERATOR,
    ))
    .unwrap();
    s.record_weighing(&NewWeighing::simple(
        Source::container(&mix),
        Target::new_or_existing(label, ContainerKind::CuredSample),
        part_g * 0.9,
        OPERATOR,
    ))
    .unwrap();
}

/// Store `recipe` in the lab as `recipe_name` and record the weighed sample `label` as a
/// replica of `target` through `tintlab replica add`; the replica as the command printed it.
pub fn register_replica(
    s: &mut Store,
    label: &str,
    target: &str,
    recipe_name: &str,
    recipe: &BTreeMap<String, f64>,
    set_name: &str,
    thickness_mm: f64,
) -> Replica {
    let recipe_json =
        serde_json::json!({"name": recipe_name, "thickness_mm": thickness_mm, "fractions": recipe});
    s.save_recipe(&recipe_json).unwrap();
    let thickness = thickness_mm.to_string();
    let printed = json(
        s.path(),
        &[
            "replica",
            "add",
            label,
            "--target",
            target,
            "--recipe",
            recipe_name,
            "--pigment-set",
            set_name,
            "--thickness",
            &thickness,
            "--json",
        ],
    );
    let replica: Replica = serde_json::from_value(printed).unwrap();
    assert_eq!(replica, s.replica(label).unwrap(), "printed = stored");
    replica
}

/// The forward model the tests compare with: QD profiles with the Monte Carlo reflectance table
/// seen through the device's 1 mm fibre, like the device simulator's captures.
pub fn model() -> Box<dyn tintlab_fit::forward::ForwardModel> {
    tintlab_fit::forward::model_for(
        tintlab_fit::forward::ProfileModel::Qd,
        Some(1.0),
        &data_dir(),
    )
    .unwrap()
}

/// The CLI options that select the same model as [`model`].
pub const MODEL_ARGS: [&str; 4] = ["--profile-model", "qd", "--fibre-mm", "1"];

/// `tintlab ARGS --db DB` through the shared runner (`tests/support`, which every binary using
/// this module declares), with [`MODEL_ARGS`] added to `recipe` commands.
pub fn tintlab(db: &Path, args: &[&str]) -> Output {
    let mut all: Vec<&str> = args.to_vec();
    if matches!(args.first(), Some(&"recipe")) {
        all.extend(MODEL_ARGS);
    }
    crate::support::cli::run_db(db, &all)
}

pub fn json(db: &Path, args: &[&str]) -> serde_json::Value {
    let out = crate::support::cli::succeeded(args, tintlab(db, args));
    serde_json::from_str(&out).expect("one JSON document on stdout")
}

pub fn fails(db: &Path, args: &[&str]) -> String {
    crate::support::cli::failed(args, tintlab(db, args))
}

/// A recipe's mass fractions; a pigment at 0 is the same as one not named.
pub fn fractions(v: &serde_json::Value) -> BTreeMap<String, f64> {
    v.as_object()
        .unwrap()
        .iter()
        .map(|(k, x)| (k.clone(), x.as_f64().unwrap()))
        .filter(|(_, x)| *x != 0.0)
        .collect()
}

/// Store the imperfect database as real samples: the section 6.1 dilution design "measured" by
/// the forward model with the imperfect set itself (so its global fit is that set), each sample
/// a cured-sample container known by its recipe (nothing weighed in this lab). Returns how many.
pub fn store_imperfect_database(s: &mut Store, imperfect: &PigmentSet) -> usize {
    let model = model();
    let spec = tintlab_fit::dilution_db::DilutionSpec {
        monte_carlo: false,
        ..Default::default()
    };
    let db = tintlab_fit::dilution_db::simulate_database(model.as_ref(), imperfect, &spec).unwrap();
    for (i, smp) in db.samples.iter().enumerate() {
        let label = format!("DB-{i:02}");
        s.add_container(
            &label,
            &NewContainer::of_kind(ContainerKind::CuredSample),
            None,
        )
        .unwrap();
        s.set_sample(
            &label,
            smp.measurement.thickness_mm,
            Some(&serde_json::json!({"name": smp.name, "fractions": smp.fractions})),
            Some("imperfect-db"),
        )
        .unwrap();
        s.add_measurement(&label, &serde_json::to_value(&smp.measurement).unwrap())
            .unwrap();
    }
    db.samples.len()
}

/// "Measure" a mixture with the forward model itself ([`model`]): fast, and with the true
/// pigments only the composition can make the model miss.
pub fn model_measure(
    name: &str,
    set: &PigmentSet,
    f: &BTreeMap<String, f64>,
    d_mm: f64,
    seed: u64,
) -> Measurement {
    let m = model();
    let slabs = tintlab_fit::synth::slabs_of(&set.mix(f).unwrap(), Some(d_mm), set.eta);
    tintlab_fit::synth::measure_by_model(
        name,
        &slabs,
        m.as_ref(),
        &tintlab_fit::synth::MeasureSpec {
            seed,
            ..Default::default()
        },
    )
    .unwrap()
}

/// Pigment fractions from `(name, fraction)` pairs.
pub fn fr(pairs: &[(&str, f64)]) -> BTreeMap<String, f64> {
    pairs.iter().map(|(k, v)| (k.to_string(), *v)).collect()
}
