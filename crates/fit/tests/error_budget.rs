//! Where the validation benchmark's reflectance error comes from (issue 4 / 12): each
//! contribution measured on its own. Run with
//! `cargo test -p tintlab-fit --release --test error_budget -- --ignored --nocapture`.

use tintlab_fit::forward::{default_model, workspace_data_dir, ForwardModel};
use tintlab_fit::synth::{mc_band, slabs_of, MeasureSpec};
use tintlab_fit::validation::{run, standard_targets, summarise, table};
use tintlab_measure::ReflectanceConvention;
use tintlab_model::PigmentSet;

fn truth() -> PigmentSet {
    PigmentSet::read(&workspace_data_dir().join("pigments/papas2013-table1.json")).unwrap()
}

fn case(label: &str, model: &dyn ForwardModel, spec: &MeasureSpec) {
    let t = truth();
    let start = std::time::Instant::now();
    let rows = run(model, &t, &t, None, &standard_targets(), spec).unwrap();
    println!("== {label} ({}) ==\n{}", model.name(), table(&rows));
    let s = summarise(&rows);
    println!(
        "{label}: mean rho {:.3} %, mfp {:.2} % ({:.0} s)\n",
        s[0].mean_reflectance_error_percent,
        s[0].mean_mfp_error_percent,
        start.elapsed().as_secs_f64()
    );
}

#[test]
#[ignore = "minutes of Monte Carlo; see module docs"]
fn budget_qd_true_pigments() {
    let model = default_model(&workspace_data_dir()).unwrap();
    let photons = std::env::var("BUDGET_PHOTONS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200_000u64);
    let noisy = MeasureSpec {
        reflectance_photons: photons,
        profile_photons: photons,
        ..MeasureSpec::default()
    };
    case("true pigments, device noise", model.as_ref(), &noisy);
    let quiet = MeasureSpec {
        reflectance_noise_rel: 0.0,
        profile_noise_rel: 0.0,
        ..noisy
    };
    case("true pigments, no device noise", model.as_ref(), &quiet);
}

/// The table's reflectance at every target band's true parameters against Monte Carlo with many
/// photons: the table's own error, which no fit can remove.
#[test]
#[ignore = "minutes of Monte Carlo; see module docs"]
fn budget_table_vs_monte_carlo() {
    let model = default_model(&workspace_data_dir()).unwrap();
    let t = truth();
    let photons = std::env::var("BUDGET_PHOTONS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1_000_000u64);
    let spec = MeasureSpec {
        reflectance_photons: photons,
        ..MeasureSpec::default()
    };
    let (mut sum, mut n, mut sum_se) = (0.0, 0.0, 0.0);
    println!("target                 band  albedo  tau     table    MC        rel err %  MC SE %");
    for (i, target) in standard_targets().iter().enumerate() {
        let slabs = slabs_of(
            &t.mix(&target.fractions).unwrap(),
            Some(target.thickness_mm),
            t.eta,
        );
        for (b, s) in slabs.iter().enumerate() {
            let table = model
                .reflectance(s, ReflectanceConvention::Device45_0)
                .unwrap();
            let mc = mc_band(s, &spec, 77 + 10 * i as u64 + b as u64, false).unwrap();
            let rel = 100.0 * (table - mc.reflectance) / mc.reflectance;
            let se = 100.0 * mc.reflectance_std_error / mc.reflectance;
            println!(
                "{:<22} {b}    {:.4}  {:7.2} {:.5}  {:.5}  {:+8.3}  {:7.3}",
                target.name,
                s.albedo,
                s.optical_thickness().unwrap(),
                table,
                mc.reflectance,
                rel,
                se
            );
            sum += rel.abs();
            sum_se += se;
            n += 1.0;
        }
    }
    println!(
        "mean |table - MC| / MC = {:.3} % (MC SE {:.3} % on average, {photons} photons)",
        sum / n,
        sum_se / n
    );
}

/// The profile term E of eq. 9 at the *true* parameters of every target band, for both models
/// through the fibre: what the model's shape error alone costs (the fit trades it against the
/// reflectance term, which is what pulls the recipe off). No device noise.
#[test]
#[ignore = "a minute of Monte Carlo; see module docs"]
fn budget_profile_distance_at_the_truth() {
    use tintlab_fit::distance::BandTarget;
    use tintlab_fit::forward::{model_for, ProfileModel};
    use tintlab_fit::validation::{dark_thin_targets, measure_targets};
    let data = std::env::var_os("TINTLAB_FIT_DATA")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(workspace_data_dir);
    let photons = std::env::var("BUDGET_PHOTONS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200_000u64);
    let t = truth();
    let spec = MeasureSpec {
        reflectance_photons: 1000,
        profile_photons: photons,
        reflectance_noise_rel: 0.0,
        profile_noise_rel: 0.0,
        ..MeasureSpec::default()
    };
    let targets: Vec<_> = standard_targets()
        .into_iter()
        .chain(dark_thin_targets())
        .collect();
    let measured = measure_targets(&t, &targets, &spec).unwrap();
    let qd = model_for(ProfileModel::Qd, Some(1.0), &data).unwrap();
    let mc = model_for(ProfileModel::Mc, Some(1.0), &data).unwrap();
    println!("target                 band albedo   tau    fit range mm   E qd      E mc");
    let (mut sq, mut sm, mut n) = (0.0, 0.0, 0.0);
    for m in &measured {
        let slabs = slabs_of(
            &t.mix(&m.target.fractions).unwrap(),
            Some(m.target.thickness_mm),
            t.eta,
        );
        for (b, band) in tintlab_model::BANDS.iter().enumerate() {
            let bm = m.measurement.band(*band);
            let target = BandTarget::from_band(bm, ReflectanceConvention::Device45_0).unwrap();
            let eq = target.distance_of(qd.as_ref(), &slabs[b]).unwrap().profile;
            let em = target.distance_of(mc.as_ref(), &slabs[b]).unwrap().profile;
            println!(
                "{:<22} {b}    {:.4} {:6.2}  {:5.2}-{:5.2}   {:.2e}  {:.2e}",
                m.target.name,
                slabs[b].albedo,
                slabs[b].optical_thickness().unwrap(),
                bm.fit_range.r0_mm,
                bm.fit_range.r1_mm,
                eq,
                em
            );
            sq += eq;
            sm += em;
            n += 1.0;
        }
    }
    println!(
        "mean E at the truth: qd {:.2e}, mc {:.2e} ({photons} photons)",
        sq / n,
        sm / n
    );
}

/// Both models with the true pigments (no pigment-fit error) on all 23 targets, global method,
/// device noise on: what model and table errors cost. `TINTLAB_REFLECTANCE_WEIGHT` sets the
/// weight of eq. 7's reflectance term (default 1, the paper's).
#[test]
#[ignore = "minutes of Monte Carlo; see module docs"]
fn budget_true_pigments_both_models() {
    use tintlab_fit::forward::{model_for, ProfileModel};
    use tintlab_fit::validation::{dark_thin_targets, measure_targets, run_measured, side_by_side};
    let data = std::env::var_os("TINTLAB_FIT_DATA")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(workspace_data_dir);
    let photons = std::env::var("BUDGET_PHOTONS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200_000u64);
    let t = truth();
    let spec = MeasureSpec {
        reflectance_photons: photons,
        profile_photons: photons,
        ..MeasureSpec::default()
    };
    let targets: Vec<_> = standard_targets()
        .into_iter()
        .chain(dark_thin_targets())
        .collect();
    let measured = measure_targets(&t, &targets, &spec).unwrap();
    let mut rows = Vec::new();
    for pm in [ProfileModel::Qd, ProfileModel::Mc] {
        let model = model_for(pm, Some(1.0), &data).unwrap();
        rows.extend(run_measured(model.as_ref(), &t, &t, None, &measured).unwrap());
    }
    println!(
        "reflectance weight {}, {photons} photons\n{}",
        tintlab_fit::distance::default_reflectance_weight(),
        side_by_side(&rows)
    );
}

/// Parameter recovery in a model-consistent world (the database "measured" by each model itself,
/// with device noise): what the fit alone recovers, so the Monte Carlo database's recovery
/// (printed by the full validation) can be split into fit-limited and model-limited errors.
#[test]
#[ignore = "a minute; see module docs"]
fn budget_parameter_recovery_in_each_models_own_world() {
    use tintlab_fit::dilution_db::{simulate_database, DilutionSpec};
    use tintlab_fit::forward::{model_for, ProfileModel};
    use tintlab_fit::pigment_fit::{fit_pigments, PigmentFitOptions};
    use tintlab_fit::validation::recovery_table;
    let data = std::env::var_os("TINTLAB_FIT_DATA")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(workspace_data_dir);
    let t = truth();
    for pm in [ProfileModel::Qd, ProfileModel::Mc] {
        let model = model_for(pm, Some(1.0), &data).unwrap();
        let spec = DilutionSpec {
            monte_carlo: false,
            ..DilutionSpec::default()
        };
        let db = simulate_database(model.as_ref(), &t, &spec).unwrap();
        let fit = fit_pigments(model.as_ref(), &db, &PigmentFitOptions::default()).unwrap();
        println!(
            "== {pm}: database measured by the model itself ({} samples, device noise), fit in {:.1} s ==\n{}",
            db.samples.len(),
            fit.seconds,
            recovery_table(&fit.set, &t)
        );
    }
}
