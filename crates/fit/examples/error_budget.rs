//! Where the validation benchmark's reflectance error comes from: each contribution measured on
//! its own and printed as a table. A report, not a test: nothing here asserts a conclusion (the
//! conclusions the code relies on are guarded by `tests/pipeline_validation.rs` and
//! `tests/mc_validation.rs`). Run one part, or all with `all`:
//! `cargo run -p tintlab-fit --release --example error_budget -- PART` (`list` names them;
//! minutes of Monte Carlo each; `BUDGET_PHOTONS`, `BUDGET_DATABASE=FILE`, `BUDGET_FRESH_PHOTONS`
//! as each part's comments say).

#[path = "../tests/harness/mod.rs"]
mod harness;

use harness::harness_options;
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
    let rows = run(
        model,
        &t,
        &t,
        None,
        &standard_targets(),
        spec,
        &harness_options(),
    )
    .unwrap();
    println!("== {label} ({}) ==\n{}", model.name(), table(&rows));
    let s = summarise(&rows);
    println!(
        "{label}: mean rho {:.3} %, mfp {:.2} % ({:.0} s)\n",
        s[0].mean_reflectance_error_percent,
        s[0].mean_mfp_error_percent,
        start.elapsed().as_secs_f64()
    );
}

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
            let target = BandTarget::from_band(
                bm,
                ReflectanceConvention::Device45_0,
                tintlab_fit::distance::ReflectanceWeighting::default(),
            )
            .unwrap();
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
/// device noise on: what model and table errors cost. `VALIDATION_REFLECTANCE_TERM` and
/// `VALIDATION_REFLECTANCE_WEIGHT` set the reflectance term and its weight w0 (see
/// `tests/harness`).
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
        rows.extend(
            run_measured(model.as_ref(), &t, &t, None, &measured, &harness_options()).unwrap(),
        );
    }
    println!(
        "{}, {photons} photons\n{}",
        harness::describe(),
        side_by_side(&rows)
    );
}

/// Parameter recovery in a model-consistent world (the database "measured" by each model itself,
/// with device noise): what the fit alone recovers, so the Monte Carlo database's recovery
/// (printed by the full validation) can be split into fit-limited and model-limited errors.
fn budget_parameter_recovery_in_each_models_own_world() {
    use tintlab_fit::dilution_db::{simulate_database, DilutionSpec};
    use tintlab_fit::forward::{model_for, ProfileModel};
    use tintlab_fit::pigment_fit::fit_pigments;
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
        let fit = fit_pigments(model.as_ref(), &db, &harness::pigment_options()).unwrap();
        println!(
            "== {pm}: database measured by the model itself ({} samples, device noise), fit in {:.1} s ==\n{}",
            db.samples.len(),
            fit.seconds,
            recovery_table(&fit.set, &t)
        );
    }
}

fn data_dir() -> std::path::PathBuf {
    std::env::var_os("TINTLAB_FIT_DATA")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(workspace_data_dir)
}

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Both target sets, in the validation's order (target i gets seed `1 + 1000 i` there).
fn all_targets() -> Vec<tintlab_fit::validation::ValidationTarget> {
    standard_targets()
        .into_iter()
        .chain(tintlab_fit::validation::dark_thin_targets())
        .collect()
}

/// Budget (a): the target measurement's own Monte Carlo noise. The optimiser matches the
/// *measured* reflectance, so the noise of the target's run enters the recipe once; the recipe's
/// own run shares its seeds and repeats the same noise, so the comparison sees it in full (the
/// common seeds only cancel the *recipe's* noise). Prints the relative SE of the device_45_0
/// reflectance per target and band at `BUDGET_PHOTONS` (default 100000, the validation's seeds),
/// checks the SE estimate against a second independent run (mean |x1 - x2| / (sqrt 2 SE) should
/// be sqrt(2/pi) = 0.80), and the photons for a 0.1 % and a 0.05 % SE.
/// `BUDGET_PHOTONS=100000 cargo run -p tintlab-fit --release --example error_budget -- target_monte_carlo_noise`
fn budget_target_monte_carlo_noise() {
    let t = truth();
    let photons = env_u64("BUDGET_PHOTONS", 100_000);
    let spec = MeasureSpec {
        reflectance_photons: photons,
        ..MeasureSpec::default()
    };
    println!(
        "target                 group      band albedo    tau    rho      SE %   |x1-x2|/(v2 SE)  N(0.1 %)  N(0.05 %)  s/run"
    );
    let mut per_group: std::collections::BTreeMap<String, (f64, f64, f64, f64, f64)> =
        Default::default();
    for (i, target) in all_targets().iter().enumerate() {
        let slabs = slabs_of(
            &t.mix(&target.fractions).unwrap(),
            Some(target.thickness_mm),
            t.eta,
        );
        let target_seed = spec.seed.wrapping_add(1000 * i as u64);
        for (b, s) in slabs.iter().enumerate() {
            let seed = target_seed.wrapping_mul(7919).wrapping_add(b as u64);
            let start = std::time::Instant::now();
            let m1 = mc_band(s, &spec, seed, false).unwrap();
            let secs = start.elapsed().as_secs_f64();
            let m2 = mc_band(s, &spec, seed ^ 0xD1FF_5EED_0000_0001, false).unwrap();
            let rel_se = m1.reflectance_std_error / m1.reflectance;
            let z = (m1.reflectance - m2.reflectance).abs()
                / (std::f64::consts::SQRT_2 * m1.reflectance_std_error);
            let need = |goal: f64| photons as f64 * (rel_se / goal).powi(2);
            println!(
                "{:<22} {:<10} {b}    {:.4} {:7.2}  {:.5}  {:.3}  {:6.2}          {:9.2e} {:9.2e}  {:.3}",
                target.name,
                target.group,
                s.albedo,
                s.optical_thickness().unwrap(),
                m1.reflectance,
                100.0 * rel_se,
                z,
                need(1e-3),
                need(5e-4),
                secs
            );
            let g = per_group.entry(target.group.clone()).or_default();
            g.0 += 100.0 * rel_se;
            g.1 += z;
            g.2 += secs;
            g.3 += 1.0;
            g.4 = g.4.max(need(5e-4));
        }
    }
    for (g, (se, z, secs, n, worst)) in per_group {
        println!(
            "{g}: mean relative SE {:.3} % at {photons} photons (expected mean |noise| {:.3} %), \
             mean |x1-x2|/(v2 SE) {:.2} (0.80 expected), {:.2} s per band run, \
             the worst band needs {:.2e} photons for 0.05 %",
            se / n,
            (2.0 / std::f64::consts::PI).sqrt() * se / n,
            z / n,
            secs / n,
            worst
        );
    }
}

/// Budget (b), and the reflectance floor of the benchmark: at every target band's true
/// parameters, the device_45_0 table (of `TINTLAB_FIT_DATA`, default the shipped one) against a
/// fresh Monte Carlo run with `BUDGET_PHOTONS` (default 4M, SE about 0.04 %), next to the
/// stored relative SE of the nearest cell and the largest in the interpolation's 4 x 4 stencil.
/// Then the floor a recipe that matched the measured reflectance exactly would still show:
/// |rho_MC(P) - rho_table| / rho, with rho_MC(P) the target's run at the validation's seed and
/// `VALIDATION_PHOTONS` P (default 100000): target noise and table error together (no device
/// noise, no profile pull).
/// `BUDGET_PHOTONS=4000000 cargo run -p tintlab-fit --release --example error_budget -- reflectance_floor`
fn budget_reflectance_floor() {
    use rayon::prelude::*;
    use tintlab_optics::reflectance_table::{Convention, ReflectanceTables};
    let t = truth();
    let photons = env_u64("BUDGET_PHOTONS", 4_000_000);
    let p_val = env_u64("VALIDATION_PHOTONS", 100_000);
    let data = data_dir();
    let model =
        tintlab_fit::forward::model_for(tintlab_fit::forward::ProfileModel::Mc, Some(1.0), &data)
            .unwrap();
    let tables = ReflectanceTables::load(&data.join(tintlab_fit::forward::SHIPPED_TABLE)).unwrap();
    let g = &tables.grid;
    let cells = tables.table(Convention::Device45_0);
    let rel_se_at = |i: usize, j: usize| cells.std_error[i][j] / cells.reflectance[i][j];
    let coords = |albedo: f64, tau: f64| {
        let s = (1.0 - albedo).max(0.0).sqrt();
        let u = (1.0 - s) / (1.0 - g.s_min) * (g.n_albedo - 1) as f64;
        let v = ((tau.ln() - g.ln_tau_min) / g.ln_tau_step).max(0.0);
        (u, v)
    };
    let targets = all_targets();
    let jobs: Vec<(usize, usize)> = (0..targets.len())
        .flat_map(|i| (0..5).map(move |b| (i, b)))
        .collect();
    let start = std::time::Instant::now();
    let rows: Vec<_> = jobs
        .par_iter()
        .with_max_len(1)
        .map(|&(i, b)| {
            let target = &targets[i];
            let s = slabs_of(
                &t.mix(&target.fractions).unwrap(),
                Some(target.thickness_mm),
                t.eta,
            )[b];
            let seed = 1u64
                .wrapping_add(1000 * i as u64)
                .wrapping_mul(7919)
                .wrapping_add(b as u64);
            let hi = MeasureSpec {
                reflectance_photons: photons,
                ..MeasureSpec::default()
            };
            let lo = MeasureSpec {
                reflectance_photons: p_val,
                ..MeasureSpec::default()
            };
            let fresh = mc_band(&s, &hi, seed ^ 0xF1E5_7000, false).unwrap();
            let val = mc_band(&s, &lo, seed, false).unwrap();
            let table = model
                .reflectance(&s, ReflectanceConvention::Device45_0)
                .unwrap();
            let (u, v) = coords(s.albedo, s.optical_thickness().unwrap());
            let (ni, nj) = (
                (u.round() as usize).min(g.n_albedo - 1),
                (v.round() as usize).min(g.n_tau - 1),
            );
            let mut stencil_max: f64 = 0.0;
            for di in -1i64..=2 {
                for dj in -1i64..=2 {
                    let ii = (u.floor() as i64 + di).clamp(0, g.n_albedo as i64 - 1) as usize;
                    let jj = (v.floor() as i64 + dj).clamp(0, g.n_tau as i64 - 1) as usize;
                    stencil_max = stencil_max.max(rel_se_at(ii, jj));
                }
            }
            (i, b, s, fresh, val, table, rel_se_at(ni, nj), stencil_max)
        })
        .collect();
    println!(
        "{} band runs of {photons} photons in {:.0} s ({} threads)",
        rows.len(),
        start.elapsed().as_secs_f64(),
        rayon::current_num_threads()
    );
    println!("target                 band albedo    tau    MC rho   SE %    table err %  cell SE %  stencil max %  |MC(P)-table| %");
    let mut acc: std::collections::BTreeMap<String, [f64; 6]> = Default::default();
    for (i, b, s, fresh, val, table, cell_se, stencil) in rows {
        let target = &targets[i];
        let rho = fresh.reflectance;
        let table_err = 100.0 * (table - rho) / rho;
        let floor = 100.0 * (val.reflectance - table).abs() / rho;
        println!(
            "{:<22} {b}    {:.4} {:7.2}  {:.5}  {:.3}   {:+8.3}     {:.3}      {:.3}          {:.3}",
            target.name,
            s.albedo,
            s.optical_thickness().unwrap(),
            rho,
            100.0 * fresh.reflectance_std_error / rho,
            table_err,
            100.0 * cell_se,
            100.0 * stencil,
            floor
        );
        let a = acc.entry(target.group.clone()).or_default();
        a[0] += table_err.abs();
        a[1] += 100.0 * cell_se;
        a[2] += floor;
        a[3] += 100.0 * fresh.reflectance_std_error / rho;
        a[4] += 100.0 * (val.reflectance - rho).abs() / rho;
        a[5] += 1.0;
    }
    for (g, a) in acc {
        let n = a[5];
        println!(
            "{g}: mean |table - MC| {:.3} % (fresh MC SE {:.3} %), nearest cell's stored SE {:.3} %; \
             target noise at {p_val} photons |MC(P) - MC| {:.3} %; floor |MC(P) - table| {:.3} %",
            a[0] / n,
            a[3] / n,
            a[1] / n,
            a[4] / n,
            a[2] / n
        );
    }
}

/// Budgets (c), (d) and (e) one factor at a time, for the recipe stage of the benchmark (global
/// method, all 23 targets, results per group): the targets are measured once per device-noise
/// setting and every other setting reuses them.
/// - `BUDGET_PHOTONS` (default 100000): profile and comparison photons per band;
///   `BUDGET_REFLECTANCE_PHOTONS` (default the same): the measured reflectance's photons (a);
/// - `BUDGET_WEIGHTS` (default "1"): weights w0 of the reflectance term to scan (d), applied to
///   the pigment fit too when the set is fitted (the term is `VALIDATION_REFLECTANCE_TERM`'s,
///   relative by default; set `absolute` to scan eq. 7's own term);
/// - `BUDGET_PIGMENTS` = `true` (default, Table 1), `fitted` (fitted from the Monte Carlo
///   dilution database by the same model, as the full validation does) or `both` (c);
/// - `BUDGET_DEVICE_NOISE` = `on` (default, the validation's 0.1 % on rho and 1 % per profile
///   value), `off` or `both` (e);
/// - `BUDGET_MODELS` = `mc` (default), `qd` or `both`;
/// - `BUDGET_DB_PHOTONS` (default 50000): the dilution database's reflectance photons;
///   `BUDGET_DB_PROFILE_PHOTONS` (default 50000) its profile photons, `BUDGET_DB_NOISE=off`
///   without device noise; `BUDGET_PIGMENT_WEIGHT`: a fixed reflectance weight for the pigment
///   fit.
///
/// e.g. `BUDGET_WEIGHTS=1,10,100,1000 cargo run -p tintlab-fit --release --example error_budget -- recipe_factors`
fn budget_recipe_factors() {
    use tintlab_fit::dilution_db::{simulate_database, DilutionSpec};
    use tintlab_fit::distance::ReflectanceWeighting;
    use tintlab_fit::forward::{model_for, ProfileModel};
    use tintlab_fit::pigment_fit::{fit_pigments, PigmentFitOptions};
    use tintlab_fit::validation::{measure_targets_split, run_measured};
    let t = truth();
    let data = data_dir();
    let photons = env_u64("BUDGET_PHOTONS", 100_000);
    let rho_photons = env_u64("BUDGET_REFLECTANCE_PHOTONS", photons);
    let weights: Vec<f64> = std::env::var("BUDGET_WEIGHTS")
        .unwrap_or_else(|_| "1".into())
        .split(',')
        .map(|w| {
            w.trim()
                .parse()
                .expect("BUDGET_WEIGHTS: comma-separated numbers")
        })
        .collect();
    let pigments: Vec<bool> = match std::env::var("BUDGET_PIGMENTS").as_deref() {
        Ok("fitted") => vec![true],
        Ok("both") => vec![false, true],
        _ => vec![false],
    };
    let noises: Vec<bool> = match std::env::var("BUDGET_DEVICE_NOISE").as_deref() {
        Ok("off") => vec![false],
        Ok("both") => vec![true, false],
        _ => vec![true],
    };
    let models = match std::env::var("BUDGET_MODELS").as_deref() {
        Ok("qd") => vec![ProfileModel::Qd],
        Ok("both") => vec![ProfileModel::Qd, ProfileModel::Mc],
        _ => vec![ProfileModel::Mc],
    };
    let start = std::time::Instant::now();
    // The database's own measurement: `BUDGET_DB_PHOTONS` reflectance photons (default 50000,
    // a quick database; the validation's is 1000000);
    // `BUDGET_PIGMENT_WEIGHT` fixes eq. 7's weight of the pigment fit (default: each scanned
    // weight, as for the recipe).
    let db_photons = env_u64("BUDGET_DB_PHOTONS", 50_000);
    let pigment_weight: Option<f64> = std::env::var("BUDGET_PIGMENT_WEIGHT")
        .ok()
        .map(|w| w.parse().expect("BUDGET_PIGMENT_WEIGHT: a number"));
    let db = pigments.contains(&true).then(|| {
        let design = model_for(ProfileModel::Qd, Some(1.0), &data).unwrap();
        let mut ds = DilutionSpec::default();
        ds.measure.reflectance_photons = db_photons;
        ds.measure.profile_photons = env_u64("BUDGET_DB_PROFILE_PHOTONS", 50_000);
        if std::env::var("BUDGET_DB_NOISE").as_deref() == Ok("off") {
            ds.measure.reflectance_noise_rel = 0.0;
            ds.measure.profile_noise_rel = 0.0;
        }
        simulate_database(design.as_ref(), &t, &ds).unwrap()
    });
    println!(
        "database reflectance photons {db_photons}, profile photons {}, device noise {}, pigment-fit weight {}",
        env_u64("BUDGET_DB_PROFILE_PHOTONS", 50_000),
        std::env::var("BUDGET_DB_NOISE").unwrap_or_else(|_| "on".into()),
        pigment_weight.map_or("= the recipe's".to_string(), |w| w.to_string())
    );
    println!(
        "reflectance {rho_photons} photons, profile and comparison {photons}, table dir {}",
        data.display()
    );
    println!(
        "noise model  weight   pigments group       rho err %  mfp err %   (worst rho, worst mfp)"
    );
    for noise in noises {
        let mut spec = MeasureSpec {
            reflectance_photons: rho_photons,
            profile_photons: photons,
            ..MeasureSpec::default()
        };
        if !noise {
            spec.reflectance_noise_rel = 0.0;
            spec.profile_noise_rel = 0.0;
        }
        let measured = measure_targets_split(&t, &all_targets(), &spec, photons).unwrap();
        for &pm in &models {
            let model = model_for(pm, Some(1.0), &data).unwrap();
            for &w in &weights {
                let with_w0 = |w0: f64| ReflectanceWeighting {
                    w0,
                    ..harness::reflectance()
                };
                let mut opts = harness_options();
                opts.recipe.reflectance = with_w0(w);
                for &fitted in &pigments {
                    let set = match (&db, fitted) {
                        (Some(db), true) => {
                            let pigment_opts = PigmentFitOptions {
                                reflectance: with_w0(pigment_weight.unwrap_or(w)),
                                ..PigmentFitOptions::default()
                            };
                            fit_pigments(model.as_ref(), db, &pigment_opts).unwrap().set
                        }
                        _ => t.clone(),
                    };
                    let rows =
                        run_measured(model.as_ref(), &t, &set, None, &measured, &opts).unwrap();
                    for group in ["standard", "dark-thin"] {
                        let r: Vec<_> = rows.iter().filter(|r| r.group == group).collect();
                        let n = r.len() as f64;
                        let rho = r.iter().map(|x| x.reflectance_error_percent).sum::<f64>() / n;
                        let mfp = r.iter().map(|x| x.mfp_error_percent).sum::<f64>() / n;
                        let wr = r
                            .iter()
                            .map(|x| x.reflectance_error_percent)
                            .fold(0.0, f64::max);
                        let wm = r.iter().map(|x| x.mfp_error_percent).fold(0.0, f64::max);
                        println!(
                            "{:<5} {:<5} {:<8} {:<8} {:<10} {:>9.3}  {:>9.2}   ({wr:.3}, {wm:.2})",
                            if noise { "on" } else { "off" },
                            pm.as_str(),
                            w,
                            if fitted { "fitted" } else { "true" },
                            group,
                            rho,
                            mfp
                        );
                    }
                    if std::env::var_os("BUDGET_TABLE").is_some() {
                        println!("{}", table(&rows));
                    }
                }
            }
        }
        println!("({:.0} s so far)", start.elapsed().as_secs_f64());
    }
    println!("total {:.0} s", start.elapsed().as_secs_f64());
}

/// The device_45_0 reflectance of every target band's true parameters from the tables of each
/// directory in `BUDGET_TABLE_DIRS` (colon-separated data directories, default the shipped one),
/// no Monte Carlo: to compare rebuilt tables with a saved high-photon reference (the output of
/// [`budget_reflectance_floor`], same row order).
/// `BUDGET_TABLE_DIRS=data:OTHER_DATA_DIR cargo run -p tintlab-fit --release --example error_budget -- table_lookups`
fn budget_table_lookups() {
    let t = truth();
    let dirs: Vec<std::path::PathBuf> = std::env::var("BUDGET_TABLE_DIRS")
        .map(|v| v.split(':').map(Into::into).collect())
        .unwrap_or_else(|_| vec![workspace_data_dir()]);
    let models: Vec<_> = dirs
        .iter()
        .map(|d| {
            tintlab_fit::forward::model_for(tintlab_fit::forward::ProfileModel::Qd, None, d)
                .unwrap()
        })
        .collect();
    for target in all_targets() {
        let slabs = slabs_of(
            &t.mix(&target.fractions).unwrap(),
            Some(target.thickness_mm),
            t.eta,
        );
        for (b, s) in slabs.iter().enumerate() {
            let v: Vec<String> = models
                .iter()
                .map(|m| {
                    format!(
                        "{:.6}",
                        m.reflectance(s, ReflectanceConvention::Device45_0).unwrap()
                    )
                })
                .collect();
            println!("LOOKUP {} {b} {}", target.name, v.join(" "));
        }
    }
}

/// The comparison's own noise: the validation compares a recipe's run with the target's at
/// `BUDGET_PHOTONS` (default 100000) with common seeds. For every target and a recipe a few per
/// cent off (white x 0.97, the other pigments x 1.05, a typical benchmark miss), the relative
/// difference of the two runs is computed with two independent seed pairs; half the spread of
/// the two estimates, |d1 - d2| / sqrt 2, is the noise the comparison adds to a reported error.
/// `cargo run -p tintlab-fit --release --example error_budget -- comparison_noise`
fn budget_comparison_noise() {
    use rayon::prelude::*;
    let t = truth();
    let photons = env_u64("BUDGET_PHOTONS", 100_000);
    let spec = MeasureSpec {
        reflectance_photons: photons,
        ..MeasureSpec::default()
    };
    let targets = all_targets();
    let rows: Vec<(String, String, f64, f64)> = targets
        .par_iter()
        .with_max_len(1)
        .enumerate()
        .flat_map_iter(|(i, target)| {
            let recipe: std::collections::BTreeMap<String, f64> = target
                .fractions
                .iter()
                .map(|(p, c)| (p.clone(), if p == "white" { 0.97 } else { 1.05 } * c))
                .collect();
            let ts = slabs_of(
                &t.mix(&target.fractions).unwrap(),
                Some(target.thickness_mm),
                t.eta,
            );
            let rs = slabs_of(&t.mix(&recipe).unwrap(), Some(target.thickness_mm), t.eta);
            (0..ts.len())
                .map(|b| {
                    let d = |seed: u64| {
                        let a = mc_band(&ts[b], &spec, seed, false).unwrap().reflectance;
                        let r = mc_band(&rs[b], &spec, seed, false).unwrap().reflectance;
                        100.0 * (r - a) / a
                    };
                    let s1 = (1 + 1000 * i as u64).wrapping_mul(7919) + b as u64;
                    let (d1, d2) = (d(s1), d(s1 ^ 0xC0FF_EE00_1234));
                    (target.name.clone(), target.group.clone(), d1, d2)
                })
                .collect::<Vec<_>>()
        })
        .collect();
    let mut acc: std::collections::BTreeMap<String, (f64, f64, f64)> = Default::default();
    for (name, group, d1, d2) in &rows {
        println!("{name:<22} {d1:+8.3} % {d2:+8.3} %");
        let a = acc.entry(group.clone()).or_default();
        a.0 += (d1 - d2).abs() / std::f64::consts::SQRT_2;
        a.1 += 0.5 * (d1.abs() + d2.abs());
        a.2 += 1.0;
    }
    for (g, (noise, size, n)) in acc {
        println!(
            "{g}: mean |relative difference| {:.3} %, comparison noise |d1 - d2| / sqrt 2 = {:.3} % \
             ({photons} photons, common seeds)",
            size / n,
            noise / n
        );
    }
}

/// The database `BUDGET_DATABASE` names, or `None` (and a hint) without it.
fn budget_database() -> Option<tintlab_fit::database::Database> {
    let Some(path) = std::env::var_os("BUDGET_DATABASE") else {
        println!("set BUDGET_DATABASE=FILE");
        return None;
    };
    Some(tintlab_fit::database::Database::read(std::path::Path::new(&path)).unwrap())
}

/// The database samples at the *true* coefficients: the Monte Carlo profile model's reflectance
/// against the database's (Monte Carlo + device noise), and the profile term E of eq. 9 of the
/// database's profile against the model's, per sample and band, with a summary per dilution set.
/// What the pigment fit has to absorb into the pigment set. `BUDGET_DATABASE=FILE` (required,
/// e.g. a `VALIDATION_CACHE` database); `BUDGET_FRESH_PHOTONS=N` also re-measures each sample's
/// reflectance by Monte Carlo with N photons and no device noise (separates table error from
/// the database's noise).
fn budget_database_at_the_truth() {
    use tintlab_fit::distance::BandTarget;
    use tintlab_fit::forward::{model_for, ProfileModel};
    let Some(db) = budget_database() else {
        return;
    };
    let fresh = env_u64("BUDGET_FRESH_PHOTONS", 0);
    let t = truth();
    let mc = model_for(ProfileModel::Mc, Some(1.0), &data_dir()).unwrap();
    let spec = MeasureSpec {
        reflectance_photons: fresh.max(1),
        ..MeasureSpec::default()
    };
    let mut per_set: std::collections::BTreeMap<String, (f64, f64, f64, f64, f64, f64)> =
        Default::default();
    println!("sample                         band albedo    tau    model-db %  model-fresh % (SE)  E        E from noise");
    for (i, s) in db.samples.iter().enumerate() {
        let slabs = slabs_of(
            &t.mix(&s.fractions).unwrap(),
            s.measurement.thickness_mm,
            t.eta,
        );
        for (b, (band, bm)) in s.measurement.bands.iter().enumerate() {
            let target = BandTarget::from_band(
                bm,
                ReflectanceConvention::Device45_0,
                tintlab_fit::distance::ReflectanceWeighting::default(),
            )
            .unwrap();
            let d = target.distance_of(mc.as_ref(), &slabs[b]).unwrap();
            // E expected from the profile's own noise alone.
            let e_noise = tintlab_fit::sample_fit::profile_noise(bm);
            let model_rho = mc
                .reflectance(&slabs[b], ReflectanceConvention::Device45_0)
                .unwrap();
            let rel_db = 100.0 * (model_rho - bm.reflectance) / bm.reflectance;
            let (rel_fresh, se) = if fresh > 0 {
                let m = mc_band(&slabs[b], &spec, 1000 + 10 * i as u64 + b as u64, false).unwrap();
                (
                    100.0 * (model_rho - m.reflectance) / m.reflectance,
                    100.0 * m.reflectance_std_error / m.reflectance,
                )
            } else {
                (f64::NAN, f64::NAN)
            };
            println!(
                "{:<30} {band:<4} {:.5} {:7.2}  {:+8.3}   {:+8.3} ({:.3})   {:.2e} {:.2e}",
                s.name,
                slabs[b].albedo,
                slabs[b].optical_thickness().unwrap_or(f64::INFINITY),
                rel_db,
                rel_fresh,
                se,
                d.profile,
                e_noise
            );
            let e = per_set.entry(s.set.clone()).or_default();
            e.0 += rel_db;
            e.1 += rel_db.abs();
            e.2 += if fresh > 0 { rel_fresh } else { 0.0 };
            e.3 += d.profile;
            e.4 += 1.0;
            e.5 += e_noise;
        }
    }
    println!("set          n   mean model-db %  mean |model-db| %  mean model-fresh %  mean E    from noise");
    for (set, (sd, ad, sf, se, n, en)) in per_set {
        println!(
            "{set:<12} {n:3}  {:+8.3}        {:8.3}          {:+8.3}         {:.2e}  {:.2e}",
            sd / n,
            ad / n,
            sf / n,
            se / n,
            en / n
        );
    }
}

/// Each database sample's residual (eq. 7's F at its single-sample fit, the d_m of eq. 10)
/// against what its own measurement noise alone gives (`sample_fit::noise_residual`), per band
/// and profile model: the median ratio says whether the z confidences of eq. 10 see model error
/// (ratio above 1) or only noise (near 1), which is why the local method leaves z out with `mc`
/// (`tintlab_fit::local::LocalWeights`). `BUDGET_DATABASE=FILE` (required, e.g. a
/// `VALIDATION_CACHE` database).
fn budget_residuals_against_noise() {
    use tintlab_fit::forward::{model_for, ProfileModel};
    use tintlab_fit::local::LocalContext;
    use tintlab_fit::sample_fit::{noise_residual, percentile};
    let Some(db) = budget_database() else {
        return;
    };
    println!(
        "model band   n  residual/noise: min   25 %  median  75 %   max   (z < 1 for {{d > d_75}})"
    );
    for pm in [ProfileModel::Qd, ProfileModel::Mc] {
        let model = model_for(pm, Some(1.0), &data_dir()).unwrap();
        let ctx = LocalContext::new(
            model.as_ref(),
            &db,
            tintlab_fit::distance::ReflectanceWeighting::default(),
        )
        .unwrap();
        for (b, band) in tintlab_model::BANDS.iter().enumerate() {
            let mut ratio: Vec<f64> = db
                .samples
                .iter()
                .zip(&ctx.sample_fits)
                .map(|(s, f)| f[band].residual / noise_residual(&s.measurement.bands[band]))
                .collect();
            ratio.sort_by(|a, b| a.total_cmp(b));
            let low_z = ctx.confidences[b].iter().filter(|z| **z < 1.0).count();
            println!(
                "{:<5} {band:<6} {:3}  {:.2}  {:.2}  {:.2}  {:.2}  {:.2}   z < 1: {low_z}",
                pm.as_str(),
                ratio.len(),
                ratio[0],
                percentile(&ratio, 0.25),
                percentile(&ratio, 0.5),
                percentile(&ratio, 0.75),
                ratio[ratio.len() - 1],
            );
        }
    }
}

/// Profile shape of chosen database samples at the true coefficients: a fresh Monte Carlo
/// through the fibre (`BUDGET_PHOTONS`, default 1M, no device noise) against both models, radius
/// by radius (also in mean free paths: the profile table covers 0.01-50 mfp, beyond it the `mc`
/// model follows QD's far field). Each profile is normalised by its mean over the sample's fit
/// range, as eq. 9 does. `BUDGET_DATABASE=FILE`, `BUDGET_SAMPLES=name,name`, `BUDGET_BAND=green`.
fn budget_profile_shape_of_database_samples() {
    use tintlab_fit::forward::{model_for, ProfileModel};
    let Some(db) = budget_database() else {
        return;
    };
    let names = std::env::var("BUDGET_SAMPLES").unwrap_or_else(|_| "white-0.8000%".into());
    let band_name = std::env::var("BUDGET_BAND").unwrap_or_else(|_| "green".into());
    let photons = env_u64("BUDGET_PHOTONS", 1_000_000);
    let t = truth();
    let qd = model_for(ProfileModel::Qd, Some(1.0), &data_dir()).unwrap();
    let mc = model_for(ProfileModel::Mc, Some(1.0), &data_dir()).unwrap();
    let spec = MeasureSpec {
        profile_photons: photons,
        reflectance_photons: 1000,
        ..MeasureSpec::default()
    };
    for name in names.split(',') {
        let s = db.samples.iter().find(|s| s.name == name).expect("sample");
        let slabs = slabs_of(
            &t.mix(&s.fractions).unwrap(),
            s.measurement.thickness_mm,
            t.eta,
        );
        let b = s
            .measurement
            .bands
            .keys()
            .position(|k| k.to_string() == band_name)
            .unwrap();
        let bm = s.measurement.bands.values().nth(b).unwrap();
        let slab = &slabs[b];
        let fresh = mc_band(slab, &spec, 4242, true).unwrap();
        let (r0, r1) = (bm.fit_range.r0_mm, bm.fit_range.r1_mm);
        let idx: Vec<usize> = (0..fresh.r_mm.len())
            .filter(|&i| fresh.r_mm[i] >= r0 && fresh.r_mm[i] <= r1)
            .collect();
        let r: Vec<f64> = idx.iter().map(|&i| fresh.r_mm[i]).collect();
        let pm = mc
            .predict(slab, ReflectanceConvention::Device45_0, &r)
            .unwrap()
            .profile;
        let pq = qd
            .predict(slab, ReflectanceConvention::Device45_0, &r)
            .unwrap()
            .profile;
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let f: Vec<f64> = idx.iter().map(|&i| fresh.value[i]).collect();
        let (mf, mm, mq) = (mean(&f), mean(&pm), mean(&pq));
        println!(
            "== {name} {band_name}: albedo {:.5}, sigma_t {:.3} /mm, thickness {:?} mm, fit {r0}-{r1} mm",
            slab.albedo, slab.sigma_t_per_mm, slab.thickness_mm
        );
        println!("  r mm   r mfp    MC/mean  (SE %)   mc/MC    qd/MC");
        for (k, &i) in idx.iter().enumerate() {
            if k % 4 != 0 {
                continue;
            }
            println!(
                "{:6.2} {:7.1}  {:.4e} ({:5.2})  {:.4}   {:.4}",
                r[k],
                r[k] * slab.sigma_t_per_mm,
                f[k] / mf,
                100.0 * fresh.std_error[i] / fresh.value[i],
                (pm[k] / mm) / (f[k] / mf),
                (pq[k] / mq) / (f[k] / mf)
            );
        }
    }
}

/// The report's parts, by name.
const PARTS: &[(&str, fn())] = &[
    ("qd_true_pigments", budget_qd_true_pigments),
    ("table_vs_monte_carlo", budget_table_vs_monte_carlo),
    (
        "profile_distance_at_the_truth",
        budget_profile_distance_at_the_truth,
    ),
    (
        "true_pigments_both_models",
        budget_true_pigments_both_models,
    ),
    (
        "parameter_recovery_in_each_models_own_world",
        budget_parameter_recovery_in_each_models_own_world,
    ),
    ("target_monte_carlo_noise", budget_target_monte_carlo_noise),
    ("reflectance_floor", budget_reflectance_floor),
    ("recipe_factors", budget_recipe_factors),
    ("table_lookups", budget_table_lookups),
    ("comparison_noise", budget_comparison_noise),
    ("database_at_the_truth", budget_database_at_the_truth),
    ("residuals_against_noise", budget_residuals_against_noise),
    (
        "profile_shape_of_database_samples",
        budget_profile_shape_of_database_samples,
    ),
];

fn main() {
    let arg = std::env::args().nth(1).unwrap_or_else(|| "list".into());
    let wanted: Vec<&(&str, fn())> = match arg.as_str() {
        "all" => PARTS.iter().collect(),
        name => PARTS.iter().filter(|(n, _)| *n == name).collect(),
    };
    if wanted.is_empty() {
        if arg != "list" {
            eprintln!("no part '{arg}' in the error budget");
        }
        eprintln!("parts (or `all`):");
        for (n, _) in PARTS {
            eprintln!("  {n}");
        }
        std::process::exit(if arg == "list" { 0 } else { 2 });
    }
    for (name, part) in wanted {
        println!("==== {name} ====");
        part();
    }
}
