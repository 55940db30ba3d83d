//! The validation benchmark against Monte Carlo (paper section 10.1), both profile models side
//! by side through the device's 1 mm fibre. The default test here only checks the recipe
//! optimiser with the ground-truth pigment set on two targets (no pigment fit, no local method,
//! few photons, loose bounds); the whole pipeline's headline figures in the default run are
//! `tests/pipeline_validation.rs`'s. The full benchmark (the 16 standard targets and the 7 dark
//! and thin ones, a pigment set fitted by each model from one simulated Monte Carlo database,
//! global and local) is
//! `cargo test -p tintlab-fit --release --test mc_validation -- --ignored --nocapture`
//! (about 30 min on this machine; `VALIDATION_PHOTONS` sets the photons per band of the profiles
//! and of the comparison runs, default 200000; `VALIDATION_REFLECTANCE_PHOTONS` those of the
//! targets' measured reflectance, default 4000000; `VALIDATION_DEVICE_NOISE=0` measures the
//! targets without device noise, as the paper's path-traced targets; `TINTLAB_FIT_DATA=DIR`
//! takes the tables from DIR/tables), and asserts the accuracy targets after printing every
//! table.
//!
//! Knobs for experiments and the error budget (none changes the default run):
//! - `VALIDATION_CACHE=DIR` keeps the database and the measured targets in DIR and reuses them,
//!   so a fit or recipe change is re-validated in about a minute instead of 15;
//! - `VALIDATION_SEED=N` another realisation of all the Monte Carlo (default 1);
//! - `VALIDATION_DB_PHOTONS=RHO,PROFILE` the database's photons per band (default
//!   `DilutionSpec`'s 1000000,200000);
//! - `VALIDATION_DB_EXTRA_WHITE=0.003` every colour dilution set repeated at 0.3 % white too
//!   (`simulate database --extra-white`; not the paper's design);
//! - `VALIDATION_DB_MODEL_ONLY=1` the database measured by the Monte Carlo profile model itself
//!   (no model error in the pigment fit); `VALIDATION_DB_RHO=model` only its reflectances,
//!   `VALIDATION_DB_PROFILE=model` only its profiles (`VALIDATION_DB_SET=white`: in that
//!   dilution set only); `VALIDATION_DB_PENCIL=1` its profiles
//!   measured and fitted with a pencil beam instead of the fibre (recipes keep the fibre);
//! - `VALIDATION_DB_MAX_SE=X` the database's fit ranges chosen again without profile points of
//!   relative standard error above X (default 0.5);
//! - `VALIDATION_MODELS=mc|qd` one model only (no assertions then);
//! - `VALIDATION_TRUE_SET=1` recipes with the ground-truth pigments, `VALIDATION_TRUE_PIGMENTS=
//!   white,base` with those pigments of the fitted set replaced by the truth;
//! - `VALIDATION_LOCAL_KREG=K` the local method's k_reg, `VALIDATION_LOCAL_FIXED=base,white` those
//!   coefficients kept at the global set's in its weighted fits, `VALIDATION_LOCAL_WEIGHTS=paper|
//!   similarity` its weights for both models (default: similarity with mc, paper with qd; see
//!   `tintlab_fit::local::LocalWeights`);
//! - `VALIDATION_REFLECTANCE_TERM=absolute|relative` and `VALIDATION_REFLECTANCE_WEIGHT=W0` the
//!   reflectance term of every fit (see `tintlab_fit::distance`), `VALIDATION_RECIPE_REFLECTANCE_WEIGHT
//!   =W0` the recipes' w0 alone.

mod harness;

use harness::harness_options;
use tintlab_fit::dilution_db::{simulate_database, DilutionSpec};
use tintlab_fit::forward::{model_for, workspace_data_dir, ProfileModel};
use tintlab_fit::local::LocalContext;
use tintlab_fit::pigment_fit::fit_pigments;
use tintlab_fit::synth::MeasureSpec;
use tintlab_fit::validation::{
    dark_thin_targets, measure_targets, measure_targets_split, recovery_table, run, run_measured,
    side_by_side, standard_targets, summarise, table, MeasuredTarget, ValidationTarget,
};
use tintlab_measure::Measurement;
use tintlab_model::PigmentSet;

fn data_dir() -> std::path::PathBuf {
    std::env::var_os("TINTLAB_FIT_DATA")
        .map(Into::into)
        .unwrap_or_else(workspace_data_dir)
}

/// `VALIDATION_CACHE=DIR`: the measured targets are kept in DIR (with the database), so fits can
/// be rerun on the same measurements without the Monte Carlo that made them.
fn write_measured(path: &std::path::Path, measured: &[MeasuredTarget]) {
    let rows: Vec<serde_json::Value> = measured
        .iter()
        .map(|m| {
            serde_json::json!({
                "name": m.target.name,
                "measurement": m.measurement,
                "reflectance": m.reflectance,
            })
        })
        .collect();
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, serde_json::to_string(&rows).unwrap()).unwrap();
}

fn read_measured(
    path: &std::path::Path,
    targets: &[ValidationTarget],
    spec: &MeasureSpec,
    compare_photons: u64,
) -> Vec<MeasuredTarget> {
    let rows: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    assert_eq!(rows.len(), targets.len(), "{} is stale", path.display());
    targets
        .iter()
        .zip(rows)
        .enumerate()
        .map(|(i, (t, row))| {
            assert_eq!(row["name"], t.name.as_str(), "{} is stale", path.display());
            MeasuredTarget {
                target: t.clone(),
                measurement: Measurement::from_json_str(&row["measurement"].to_string()).unwrap(),
                reflectance: serde_json::from_value(row["reflectance"].clone()).unwrap(),
                // As measure_targets_split sets it.
                spec: MeasureSpec {
                    seed: spec.seed.wrapping_add(1000 * i as u64),
                    reflectance_photons: compare_photons,
                    ..*spec
                },
            }
        })
        .collect()
}

/// `db` with its reflectances (`rho`) and/or profiles (`profile`, on the same radii) replaced by
/// the Monte Carlo profile model's predictions at the true coefficients `t`, in every sample or
/// only in those of the dilution set `only_set` (`VALIDATION_DB_SET=white`).
fn with_model_parts(
    mut db: tintlab_fit::database::Database,
    t: &PigmentSet,
    rho: bool,
    profile: bool,
    only_set: Option<&str>,
) -> tintlab_fit::database::Database {
    if !(rho || profile) {
        return db;
    }
    let mc = model_for(ProfileModel::Mc, Some(1.0), &data_dir()).unwrap();
    for s in db
        .samples
        .iter_mut()
        .filter(|s| only_set.is_none_or(|set| s.set == set))
    {
        let slabs = tintlab_fit::synth::slabs_of(
            &t.mix(&s.fractions).unwrap(),
            s.measurement.thickness_mm,
            t.eta,
        );
        for (b, bm) in s.measurement.bands.values_mut().enumerate() {
            let p = mc
                .predict(
                    &slabs[b],
                    tintlab_measure::ReflectanceConvention::Device45_0,
                    &bm.profile.r_mm,
                )
                .unwrap();
            if rho {
                bm.reflectance = p.reflectance;
            }
            if profile {
                bm.profile.value = p.profile;
            }
        }
    }
    println!(
        "database {} from the model (VALIDATION_DB_RHO, VALIDATION_DB_PROFILE){}",
        match (rho, profile) {
            (true, true) => "reflectances and profiles",
            (true, false) => "reflectances",
            _ => "profiles",
        },
        only_set.map_or(String::new(), |set| format!(
            ", set {set} only (VALIDATION_DB_SET)"
        ))
    );
    db
}

/// `VALIDATION_DB_MAX_SE=X`: every database band's fit range chosen again with points of relative
/// standard error above X left out (the noise floor; default 0.5).
fn with_fit_ranges_below_se(
    mut db: tintlab_fit::database::Database,
    max_se: Option<String>,
) -> tintlab_fit::database::Database {
    let Some(x) = max_se.and_then(|v| v.parse::<f64>().ok()) else {
        return db;
    };
    let opts = tintlab_measure::FitRangeOptions {
        max_relative_se: x,
        ..Default::default()
    };
    let (mut before, mut after, mut kept) = (0usize, 0usize, 0usize);
    for s in &mut db.samples {
        for bm in s.measurement.bands.values_mut() {
            before += bm
                .profile
                .points_in(bm.fit_range.r0_mm, bm.fit_range.r1_mm)
                .0
                .len();
            match tintlab_measure::auto_fit_range(&bm.profile, &opts) {
                Ok(search) => bm.fit_range = search.range,
                Err(_) => kept += 1,
            }
            after += bm
                .profile
                .points_in(bm.fit_range.r0_mm, bm.fit_range.r1_mm)
                .0
                .len();
        }
    }
    println!(
        "database fit ranges without points above {x} relative SE (VALIDATION_DB_MAX_SE): {before} -> {after} points ({kept} bands too noisy everywhere kept their range)"
    );
    db
}

fn truth() -> PigmentSet {
    PigmentSet::read(&workspace_data_dir().join("pigments/papas2013-table1.json")).unwrap()
}

#[test]
fn true_pigment_recipes_match_two_targets_with_both_profile_models() {
    let t = truth();
    let targets: Vec<_> = standard_targets()
        .into_iter()
        .filter(|t| t.name == "thick-pink")
        .chain(
            dark_thin_targets()
                .into_iter()
                .filter(|t| t.name == "dt-wine"),
        )
        .collect();
    let spec = MeasureSpec {
        reflectance_photons: 30_000,
        profile_photons: 30_000,
        ..MeasureSpec::default()
    };
    let measured = measure_targets(&t, &targets, &spec).unwrap();
    let mut rows = Vec::new();
    for pm in [ProfileModel::Qd, ProfileModel::Mc] {
        let model = model_for(pm, Some(1.0), &data_dir()).unwrap();
        rows.extend(
            run_measured(model.as_ref(), &t, &t, None, &measured, &harness_options()).unwrap(),
        );
    }
    println!("{}", table(&rows));
    for r in &rows {
        // Loose bounds for 30k photons (MC noise about 0.5 %); the full benchmark is stricter.
        // QD's error on the dark thin target is what the MC model is for, so only MC is held to them.
        if r.profile_model == ProfileModel::Qd && r.group == "dark-thin" {
            continue;
        }
        assert!(
            r.reflectance_error_percent < 2.0,
            "{} {}: rho error {} %",
            r.target,
            r.profile_model,
            r.reflectance_error_percent
        );
        assert!(
            r.mfp_error_percent < 6.0,
            "{} {}: mfp error {} %",
            r.target,
            r.profile_model,
            r.mfp_error_percent
        );
    }
    // The old entry point still works (one model, measured inside).
    let model = model_for(ProfileModel::Mc, Some(1.0), &data_dir()).unwrap();
    let again = run(
        model.as_ref(),
        &t,
        &t,
        None,
        &targets[..1],
        &spec,
        &harness_options(),
    )
    .unwrap();
    assert_eq!(
        again[0].recipe,
        rows.iter()
            .find(|r| r.profile_model == ProfileModel::Mc)
            .unwrap()
            .recipe
    );
}

#[test]
#[ignore = "full benchmark: about 30 minutes of Monte Carlo; run with --ignored (see module docs)"]
fn full_validation_meets_the_accuracy_targets() {
    let photons = std::env::var("VALIDATION_PHOTONS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200_000u64);
    let t = truth();
    let start = std::time::Instant::now();
    // One database for both models (designed with QD, "measured" by Monte Carlo with the fibre).
    let design = model_for(ProfileModel::Qd, Some(1.0), &data_dir()).unwrap();
    let cache = std::env::var_os("VALIDATION_CACHE").map(std::path::PathBuf::from);
    // VALIDATION_DB_PHOTONS=RHO,PROFILE: photons per band of the database's Monte Carlo
    // measurement (default DilutionSpec's).
    let mut db_spec = DilutionSpec::default();
    // VALIDATION_SEED=N: another realisation of the database's and the targets' Monte Carlo.
    let seed: Option<u64> = std::env::var("VALIDATION_SEED")
        .ok()
        .map(|v| v.parse().expect("VALIDATION_SEED=integer"));
    let seed_tag = seed.map_or(String::new(), |s| format!("-seed{s}"));
    if let Some(s) = seed {
        db_spec.measure.seed = s;
    }
    let db_photons = std::env::var("VALIDATION_DB_PHOTONS").ok();
    if let Some(v) = &db_photons {
        let (r, p) = v
            .split_once(',')
            .expect("VALIDATION_DB_PHOTONS=RHO,PROFILE");
        db_spec.measure.reflectance_photons = r.parse().unwrap();
        db_spec.measure.profile_photons = p.parse().unwrap();
    }
    // VALIDATION_DB_EXTRA_WHITE=0.003[,..]: every colour set repeated at these white fractions.
    let extra_white = std::env::var("VALIDATION_DB_EXTRA_WHITE").ok();
    if let Some(v) = &extra_white {
        db_spec.extra_white_fractions = v.split(',').map(|x| x.parse().unwrap()).collect();
    }
    let mut db_tag = match &extra_white {
        Some(v) => format!("{seed_tag}-xw{v}"),
        None => seed_tag.clone(),
    };
    // VALIDATION_DB_PENCIL=1: the database's profiles measured with a pencil beam instead of the
    // 1 mm fibre, and the pigment fit with the pencil-beam model (the recipes keep the fibre):
    // whether the fibre's share of the profile model error matters (error budget).
    let db_pencil = std::env::var("VALIDATION_DB_PENCIL").as_deref() == Ok("1");
    if db_pencil {
        db_spec.measure.fibre_diameter_mm = None;
        db_tag.push_str("-pencil");
    }
    // VALIDATION_DB_MODEL_ONLY=1: the database "measured" by the MC-profile forward model itself
    // (its table and profile tables) instead of Monte Carlo: the pigment fit then sees no
    // model error, which separates model error from identifiability (error budget).
    let db_model_only = std::env::var("VALIDATION_DB_MODEL_ONLY").as_deref() == Ok("1");
    let design = if db_model_only {
        db_spec.monte_carlo = false;
        db_tag.push_str("-model");
        model_for(ProfileModel::Mc, Some(1.0), &data_dir()).unwrap()
    } else {
        design
    };
    println!(
        "database photons per band: reflectance {}, profile {} (VALIDATION_DB_PHOTONS)",
        db_spec.measure.reflectance_photons, db_spec.measure.profile_photons
    );
    // The photons are always in the name, so a cache of another database is never reused.
    let db_file = cache.as_ref().map(|d| {
        d.join(format!(
            "database-{}-{}{db_tag}.json",
            db_spec.measure.reflectance_photons, db_spec.measure.profile_photons
        ))
    });
    let db = match &db_file {
        Some(f) if f.exists() => tintlab_fit::database::Database::read(f).unwrap(),
        _ => {
            let db = simulate_database(design.as_ref(), &t, &db_spec).unwrap();
            if let Some(f) = &db_file {
                std::fs::create_dir_all(f.parent().unwrap()).unwrap();
                db.write(f).unwrap();
            }
            db
        }
    };
    // VALIDATION_DB_RHO=model / VALIDATION_DB_PROFILE=model: the database's reflectances /
    // profiles replaced by the Monte Carlo profile model's own at the true coefficients (the
    // other part stays Monte Carlo): how the pigment fit's model error splits between the
    // reflectance table and the profiles (error budget).
    let db = with_model_parts(
        db,
        &t,
        std::env::var("VALIDATION_DB_RHO").as_deref() == Ok("model"),
        std::env::var("VALIDATION_DB_PROFILE").as_deref() == Ok("model"),
        std::env::var("VALIDATION_DB_SET").ok().as_deref(),
    );
    let db = with_fit_ranges_below_se(db, std::env::var("VALIDATION_DB_MAX_SE").ok());
    // The measured reflectance's own noise enters the recipe in full (see
    // `measure_targets_split`): 4M photons give a 0.03-0.05 % SE; the profile and the
    // comparison runs (common random numbers) need far fewer.
    let rho_photons = std::env::var("VALIDATION_REFLECTANCE_PHOTONS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(4_000_000u64);
    let device_noise = std::env::var("VALIDATION_DEVICE_NOISE").as_deref() != Ok("0");
    let mut spec = MeasureSpec {
        reflectance_photons: rho_photons,
        profile_photons: photons,
        seed: seed.unwrap_or(MeasureSpec::default().seed),
        ..MeasureSpec::default()
    };
    if !device_noise {
        spec.reflectance_noise_rel = 0.0;
        spec.profile_noise_rel = 0.0;
    }
    let targets: Vec<_> = standard_targets()
        .into_iter()
        .chain(dark_thin_targets())
        .collect();
    let targets_file = cache.as_ref().map(|d| {
        d.join(format!(
            "targets-{rho_photons}-{photons}-{}{seed_tag}.json",
            if device_noise { "noise" } else { "quiet" }
        ))
    });
    let measured = match &targets_file {
        Some(f) if f.exists() => read_measured(f, &targets, &spec, photons),
        _ => {
            let m = measure_targets_split(&t, &targets, &spec, photons).unwrap();
            if let Some(f) = &targets_file {
                write_measured(f, &m);
            }
            m
        }
    };
    println!(
        "{} (VALIDATION_REFLECTANCE_TERM, VALIDATION_REFLECTANCE_WEIGHT, VALIDATION_RECIPE_REFLECTANCE_WEIGHT, VALIDATION_LOCAL_*); targets' reflectance \
         {rho_photons} photons (VALIDATION_REFLECTANCE_PHOTONS), profiles and comparison {photons} \
         (VALIDATION_PHOTONS); device noise on the targets {} (VALIDATION_DEVICE_NOISE=0: off); \
         tables from {}",
        harness::describe(),
        if device_noise {
            "0.1 % on rho, 1 % per profile value"
        } else {
            "off"
        },
        data_dir().display()
    );
    println!(
        "database and {} targets measured in {:.0} s",
        targets.len(),
        start.elapsed().as_secs_f64()
    );
    let mut rows = Vec::new();
    // VALIDATION_MODELS=mc runs one model only (for experiments; the assertions need both).
    let models: Vec<ProfileModel> = match std::env::var("VALIDATION_MODELS").as_deref() {
        Ok("mc") => vec![ProfileModel::Mc],
        Ok("qd") => vec![ProfileModel::Qd],
        _ => vec![ProfileModel::Qd, ProfileModel::Mc],
    };
    for pm in models.iter().copied() {
        let model = model_for(pm, Some(1.0), &data_dir()).unwrap();
        let fit_model = if db_pencil {
            model_for(pm, None, &data_dir()).unwrap()
        } else {
            model_for(pm, Some(1.0), &data_dir()).unwrap()
        };
        let fit = fit_pigments(fit_model.as_ref(), &db, &harness::pigment_options()).unwrap();
        println!(
            "== parameter recovery, {pm} ({}), {:.1} s ==\n{}",
            model.name(),
            fit.seconds,
            recovery_table(&fit.set, &t)
        );
        // The base's coefficients are below the table's 1 /mm cut-off: absolute values.
        let (fb, tb) = (&fit.set.pigments["base"], &t.pigments["base"]);
        println!(
            "base sigma_s fit {:?} true {:?}\nbase sigma_a fit {:?} true {:?} (1/mm)",
            fb.sigma_s
                .iter()
                .map(|v| format!("{v:.4}"))
                .collect::<Vec<_>>(),
            tb.sigma_s,
            fb.sigma_a
                .iter()
                .map(|v| format!("{v:.5}"))
                .collect::<Vec<_>>(),
            tb.sigma_a
        );
        let ctx = LocalContext::with_fits(&db, fit.sample_fits.clone());
        // VALIDATION_TRUE_SET=1: recipes with the ground truth instead of the fitted set (what
        // the pigment fit costs; error budget).
        let set = if std::env::var("VALIDATION_TRUE_SET").as_deref() == Ok("1") {
            println!("recipes with the TRUE pigment set (VALIDATION_TRUE_SET=1)");
            t.clone()
        } else if let Ok(list) = std::env::var("VALIDATION_TRUE_PIGMENTS") {
            // VALIDATION_TRUE_PIGMENTS=white,base: the fitted set with these taken from the truth.
            let mut set = fit.set.clone();
            for p in list.split(',') {
                set.pigments.insert(p.to_string(), t.pigments[p].clone());
            }
            println!("recipes with the fitted set, {list} from the truth");
            set
        } else {
            fit.set.clone()
        };
        rows.extend(
            run_measured(
                model.as_ref(),
                &t,
                &set,
                Some(&ctx),
                &measured,
                &harness_options(),
            )
            .unwrap(),
        );
        println!("{pm} done at {:.0} s", start.elapsed().as_secs_f64());
    }
    println!("{}", table(&rows));
    println!("{}", side_by_side(&rows));
    // VALIDATION_PRINT_RECIPES=1: every recipe beside its target's true fractions.
    if std::env::var("VALIDATION_PRINT_RECIPES").as_deref() == Ok("1") {
        let fmt = |m: &std::collections::BTreeMap<String, f64>| {
            m.iter()
                .filter(|(_, v)| **v > 0.0)
                .map(|(k, v)| format!("{k} {:.4} %", 100.0 * v))
                .collect::<Vec<_>>()
                .join(", ")
        };
        for r in &rows {
            println!(
                "{:<22} {:<6} recipe: {} | true: {}",
                r.target,
                r.method,
                fmt(&r.recipe),
                fmt(&r.true_fractions)
            );
        }
    }
    let s = summarise(&rows);
    if models.len() < 2 {
        println!("one model only (VALIDATION_MODELS): no assertions");
        return;
    }
    let get = |pm: ProfileModel, group: &str, method: &str| {
        s.iter()
            .find(|x| x.profile_model == pm && x.group == group && x.method == method)
            .unwrap()
            .clone()
    };
    let mc_dt = get(ProfileModel::Mc, "dark-thin", "global");
    let qd_dt = get(ProfileModel::Qd, "dark-thin", "global");
    let mc_std = get(ProfileModel::Mc, "standard", "global");
    let mc_std_local = get(ProfileModel::Mc, "standard", "local");
    let mut failures = Vec::new();
    let mut check = |ok: bool, what: String| {
        println!("{} {what}", if ok { "PASS" } else { "FAIL" });
        if !ok {
            failures.push(what);
        }
    };
    check(
        mc_dt.mean_reflectance_error_percent <= 0.3,
        format!(
            "dark and thin targets: MC global, mean rho error {:.3} % <= 0.3 % (QD {:.3} %)",
            mc_dt.mean_reflectance_error_percent, qd_dt.mean_reflectance_error_percent
        ),
    );
    check(
        mc_dt.mean_mfp_error_percent <= 3.0,
        format!(
            "dark and thin targets: MC global, mean mfp error {:.2} % <= 3 % (QD {:.2} %)",
            mc_dt.mean_mfp_error_percent, qd_dt.mean_mfp_error_percent
        ),
    );
    check(
        mc_std.mean_reflectance_error_percent <= 0.10,
        format!(
            "standard target set: MC global, mean rho error {:.3} % <= 0.10 %",
            mc_std.mean_reflectance_error_percent
        ),
    );
    check(
        mc_std.mean_mfp_error_percent <= 4.0,
        format!(
            "standard target set: MC global, mean mfp error {:.2} % <= 4 %",
            mc_std.mean_mfp_error_percent
        ),
    );
    check(
        mc_std_local.dark_or_thin_reflectance_error_percent
            < mc_std.dark_or_thin_reflectance_error_percent,
        format!(
            "standard target set: local better than global on dark or thin (MC): {:.3} % < {:.3} %",
            mc_std_local.dark_or_thin_reflectance_error_percent,
            mc_std.dark_or_thin_reflectance_error_percent
        ),
    );
    println!("total {:.0} s", start.elapsed().as_secs_f64());
    assert!(failures.is_empty(), "{failures:#?}");
}
