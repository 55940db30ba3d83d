//! `tintlab pigments fit`: global pigment parameters from a measurement database (paper section
//! 6.3), and `tintlab simulate database` (its arguments and runner live here; the `simulate`
//! group dispatches to them): a synthetic dilution database like the paper's section 6.1.

use std::path::PathBuf;

use anyhow::{Context as _, Result};
use clap::{Args, Subcommand};
use tintlab_fit::database::Database;
use tintlab_fit::dilution_db::{simulate_database, DilutionSpec};
use tintlab_fit::distance::{ReflectanceTerm, ReflectanceWeighting};
use tintlab_fit::forward::{ForwardModel, ProfileModel, DEFAULT_PROFILE_MODEL};
use tintlab_fit::pigment_fit::{fit_pigments, PigmentFitOptions};
use tintlab_fit::source::DEFAULT_FIBRE_DIAMETER_MM;
use tintlab_fit::synth::MeasureSpec;
use tintlab_model::{PigmentSet, BANDS};

use super::Context;

#[derive(Debug, Args)]
pub struct PigmentsArgs {
    #[command(subcommand)]
    pub command: PigmentsCommand,
}

#[derive(Debug, Subcommand)]
pub enum PigmentsCommand {
    /// Fit global pigment coefficients (sigma_s, sigma_a per band, 1/mm per unit mass fraction)
    /// to a measurement database (eq. 13): white set, then each colour set, then jointly.
    Fit(FitArgs),
}

#[derive(Debug, Args)]
pub struct FitArgs {
    /// The database file (`tintlab simulate database` writes one).
    pub database: PathBuf,
    /// Where to write the fitted pigment set (JSON).
    #[arg(long, value_name = "SET.json")]
    pub out: PathBuf,
    /// Replace --out if it exists.
    #[arg(long)]
    pub force: bool,
    /// Cure limit written into the set (total pigment mass fraction).
    #[arg(long, default_value_t = 0.05)]
    pub max_total: f64,
    /// Skip the joint refinement (stages only).
    #[arg(long)]
    pub no_joint: bool,
    #[command(flatten)]
    pub model: ModelArgs,
    /// Print one JSON document (the set, every sample's fit quality, the stages).
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &PigmentsArgs, _ctx: &Context) -> Result<()> {
    match &args.command {
        PigmentsCommand::Fit(a) => fit(a),
    }
}

/// `--profile-model`: which profile shape the forward model uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ProfileModelArg {
    /// Quantized diffusion (paper eq. 1), the paper's model.
    Qd,
    /// The Monte Carlo profile table, scaled to the sample's sigma_t.
    Mc,
}

impl From<ProfileModelArg> for ProfileModel {
    fn from(a: ProfileModelArg) -> Self {
        match a {
            ProfileModelArg::Qd => ProfileModel::Qd,
            ProfileModelArg::Mc => ProfileModel::Mc,
        }
    }
}

impl Default for ProfileModelArg {
    fn default() -> Self {
        match DEFAULT_PROFILE_MODEL {
            ProfileModel::Qd => ProfileModelArg::Qd,
            ProfileModel::Mc => ProfileModelArg::Mc,
        }
    }
}

/// The forward-model options of every command that predicts or fits appearance.
#[derive(Debug, Clone, Default, Args)]
pub struct ModelArgs {
    /// Profile shape of the forward model: qd (quantized diffusion) or mc (Monte Carlo table).
    /// Both take the reflectance from the Monte Carlo table. Recorded as "profile_model".
    #[arg(long, value_enum, default_value_t = ProfileModelArg::default())]
    pub profile_model: ProfileModelArg,
    /// Diameter of the device's profile fibre, mm; 0 for a pencil beam at its centre. Default:
    /// 1 mm (the device's); `measure fit` and `pigments fit` take the one the measurements
    /// record instead.
    #[arg(long, value_name = "MM")]
    pub fibre_mm: Option<f64>,
    /// How every fit weighs the reflectance against the profile: relative (default,
    /// w0 ((rho - rho')/rho')^2, far better on dark samples) or absolute (the paper's eq. 7,
    /// (rho - rho')^2). Recorded as "reflectance_term".
    #[arg(long, value_enum)]
    pub reflectance_term: Option<ReflectanceTermArg>,
    /// The weight w0 of the reflectance term in every fit (default 2 for relative, 1 for
    /// absolute). Recorded as "reflectance_weight".
    #[arg(long, value_name = "W0")]
    pub reflectance_weight: Option<f64>,
}

impl ModelArgs {
    /// `--reflectance-term` and `--reflectance-weight` (refused unless w0 is a number > 0).
    pub fn weighting(&self) -> Result<ReflectanceWeighting> {
        let term = match self.reflectance_term {
            Some(ReflectanceTermArg::Absolute) => ReflectanceTerm::Absolute,
            Some(ReflectanceTermArg::Relative) | None => ReflectanceTerm::Relative,
        };
        ReflectanceWeighting::new(term, self.reflectance_weight)
            .context("--reflectance-weight: give a number > 0")
    }
}

/// `--reflectance-term` (see `tintlab_fit::distance::ReflectanceTerm`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ReflectanceTermArg {
    Relative,
    Absolute,
}

/// The forward model the fitting commands use by default.
pub fn model() -> Result<Box<dyn ForwardModel>> {
    model_from(&ModelArgs::default())
}

/// The forward model chosen by `--profile-model` and `--fibre-mm`.
pub fn model_from(a: &ModelArgs) -> Result<Box<dyn ForwardModel>> {
    let fibre_mm = a.fibre_mm.unwrap_or(DEFAULT_FIBRE_DIAMETER_MM);
    let max = tintlab_measure::manifest::MAX_FIBRE_DIAMETER_MM;
    if !(fibre_mm.is_finite() && (0.0..=max).contains(&fibre_mm)) {
        anyhow::bail!(
            "--fibre-mm {}: give the fibre diameter in mm, at most {max} mm (the device's is {DEFAULT_FIBRE_DIAMETER_MM}), or 0 for a pencil beam",
            fibre_mm
        );
    }
    let fibre = (fibre_mm > 0.0).then_some(fibre_mm);
    // Checked with the model so that a bad weight fails before any work.
    a.weighting()?;
    let data = crate::paths::lab_data_dir();
    tintlab_fit::forward::model_for(a.profile_model.into(), fibre, &data).with_context(|| {
        format!(
            "loading the forward model (--profile-model {}) from {}",
            ProfileModel::from(a.profile_model),
            data.display()
        )
    })
}

fn fit(a: &FitArgs) -> Result<()> {
    if !(a.max_total > 0.0 && a.max_total <= 1.0) {
        anyhow::bail!(
            "--max-total {} must be a mass fraction in (0, 1] (0.05 = 5 %)",
            a.max_total
        );
    }
    super::check_out(&a.out, a.force, &[&a.database])?;
    let db = Database::read(&a.database)?;
    let (model_args, _) =
        super::measure::model_args_for_all(&a.model, db.samples.iter().map(|s| &s.measurement))?;
    let model = model_from(&model_args)?;
    let opts = PigmentFitOptions {
        joint_refinement: !a.no_joint,
        max_total_fraction: a.max_total,
        reflectance: model_args.weighting()?,
        ..PigmentFitOptions::default()
    };
    let progress =
        super::progress::spinner(&format!("fitting pigments to {} samples", db.samples.len()));
    let fit = fit_pigments(model.as_ref(), &db, &opts);
    progress.finish_and_clear();
    let fit = fit.with_context(|| format!("fitting pigments to {}", a.database.display()))?;
    let text = serde_json::to_string_pretty(&fit.set)? + "\n";
    super::write_out(&a.out, a.force, &[&a.database], text.as_bytes())?;
    super::emit(a.json, &fit, || {
        let mut s = format!(
            "fitted {} pigments (and the base) to {} samples in {:.1} s with model {}; wrote {}\n",
            fit.set.pigment_names().len(),
            db.samples.len(),
            fit.seconds,
            fit.model,
            a.out.display()
        );
        s += "coefficients in 1/mm per unit mass fraction (bands blue, cyan, green, orange, red)\n";
        for (name, c) in &fit.set.pigments {
            let f = |v: &[f64]| {
                v.iter()
                    .map(|x| format!("{x:9.3}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            s += &format!(
                "  {name:<8} sigma_s {}\n  {:<8} sigma_a {}\n",
                f(&c.sigma_s),
                "",
                f(&c.sigma_a)
            );
        }
        if let Some(truth) = &db.truth {
            s += "relative difference from the database's ground truth (where the truth is > 1 /mm):\n";
            for (name, c) in &fit.set.pigments {
                if let Some(t) = truth.pigments.get(name) {
                    let rel = |f: &[f64], t: &[f64]| {
                        f.iter()
                            .zip(t)
                            .map(|(f, t)| {
                                if *t > 1.0 {
                                    format!("{:+7.1}%", 100.0 * (f - t) / t)
                                } else {
                                    "      -".into()
                                }
                            })
                            .collect::<Vec<_>>()
                            .join(" ")
                    };
                    s += &format!(
                        "  {name:<8} sigma_s {}   sigma_a {}\n",
                        rel(&c.sigma_s, &t.sigma_s),
                        rel(&c.sigma_a, &t.sigma_a)
                    );
                }
            }
        }
        s += "sample fit quality (eq. 7 with the fitted set, per band):\n";
        for q in &fit.samples {
            let d: Vec<String> = BANDS
                .iter()
                .map(|b| format!("{:.1e}", q.bands[b].distance))
                .collect();
            s += &format!("  {:<20} {}\n", q.name, d.join(" "));
        }
        s
    })
}

#[derive(Debug, Args)]
pub struct SimulateDatabaseArgs {
    /// Ground-truth pigment set (e.g. data/pigments/papas2013-table1.json).
    #[arg(long, value_name = "SET.json")]
    pub pigments: PathBuf,
    /// Where to write the database.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Replace --out if it exists.
    #[arg(long)]
    pub force: bool,
    /// Concentrations per colour dilution set.
    #[arg(long, default_value_t = 5)]
    pub levels: usize,
    /// Monte Carlo photon packets per band and run (the profile's, and the reflectance's unless
    /// --reflectance-photons is given). The default is fast (about a minute); the validation
    /// benchmark's database uses --reflectance-photons 1000000 --photons 200000 (about 10 min).
    #[arg(long, default_value_t = 50_000)]
    pub photons: u64,
    /// Photon packets per band of each sample's reflectance (default: --photons). Its Monte
    /// Carlo noise at 50 000 (about 0.3-0.4 %) is several times the simulated device's 0.1 %.
    #[arg(long = "reflectance-photons", value_name = "N")]
    pub reflectance_photons: Option<u64>,
    /// Relative noise added to each reflectance (device noise), e.g. 0.001 = 0.1 %.
    #[arg(long, default_value_t = 0.001)]
    pub reflectance_noise: f64,
    /// Relative noise added to each profile value.
    #[arg(long, default_value_t = 0.01)]
    pub profile_noise: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// "Measure" with the forward model instead of Monte Carlo (fast, model-consistent).
    #[arg(long)]
    pub model_only: bool,
    /// Repeat every colour dilution set at these further white mass fractions (comma list, e.g.
    /// 0.003 = 0.3 %), besides the paper's 0.05 %: not the paper's design, but one extra level
    /// near the white load of the targets more than halves the validation's reflectance error
    /// (docs/validation.md).
    #[arg(long, value_name = "FRACTION", value_delimiter = ',')]
    pub extra_white: Vec<f64>,
    /// The forward model of the concentration rule (and of --model-only).
    #[command(flatten)]
    pub model: ModelArgs,
    #[arg(long)]
    pub json: bool,
}

/// `--extra-white` fractions must be mass fractions inside the cure limit.
pub fn check_extra_white(fractions: &[f64], max_total_fraction: f64) -> Result<()> {
    for &w in fractions {
        if !(w.is_finite() && w > 0.0 && w < max_total_fraction) {
            anyhow::bail!(
                "--extra-white {w}: give white mass fractions between 0 and the cure limit {max_total_fraction} (0.003 = 0.3 %)"
            );
        }
    }
    Ok(())
}

pub fn simulate_database_cmd(a: &SimulateDatabaseArgs) -> Result<()> {
    if a.levels < 2 {
        anyhow::bail!(
            "--levels {}: a dilution set needs at least 2 concentrations",
            a.levels
        );
    }
    if a.photons == 0 || a.reflectance_photons == Some(0) {
        anyhow::bail!(
            "{} 0: simulate at least one photon packet",
            if a.photons == 0 {
                "--photons"
            } else {
                "--reflectance-photons"
            }
        );
    }
    super::check_out(&a.out, a.force, &[&a.pigments])?;
    let truth = PigmentSet::read(&a.pigments)?;
    let model = model_from(&a.model)?;
    let spec = DilutionSpec {
        levels: a.levels,
        monte_carlo: !a.model_only,
        measure: MeasureSpec {
            reflectance_photons: a.reflectance_photons.unwrap_or(a.photons),
            profile_photons: a.photons,
            reflectance_noise_rel: a.reflectance_noise,
            profile_noise_rel: a.profile_noise,
            seed: a.seed,
            ..MeasureSpec::default()
        },
        extra_white_fractions: a.extra_white.clone(),
        ..DilutionSpec::default()
    };
    check_extra_white(&a.extra_white, truth.max_total_fraction)?;
    let t = std::time::Instant::now();
    let progress = super::progress::spinner("simulating the dilution database (Monte Carlo)");
    let db = simulate_database(model.as_ref(), &truth, &spec);
    progress.finish_and_clear();
    let db = db?;
    super::write_out(&a.out, a.force, &[&a.pigments], db.to_json()?.as_bytes())?;
    /// One sample of the written database: name, set, composition, thickness in mm.
    type SampleRow<'a> = (
        &'a str,
        &'a str,
        &'a std::collections::BTreeMap<String, f64>,
        Option<f64>,
    );
    #[derive(serde::Serialize)]
    struct Out<'a> {
        out: String,
        samples: Vec<SampleRow<'a>>,
        seconds: f64,
        notes: &'a [String],
    }
    let out = Out {
        out: a.out.display().to_string(),
        samples: db
            .samples
            .iter()
            .map(|s| {
                (
                    s.name.as_str(),
                    s.set.as_str(),
                    &s.fractions,
                    s.measurement.thickness_mm,
                )
            })
            .collect(),
        seconds: t.elapsed().as_secs_f64(),
        notes: &db.notes,
    };
    super::emit(a.json, &out, || {
        let mut s = format!(
            "wrote {} samples to {} in {:.1} s\n",
            db.samples.len(),
            a.out.display(),
            out.seconds
        );
        for smp in &db.samples {
            let f: Vec<String> = smp
                .fractions
                .iter()
                .map(|(k, v)| format!("{k} {:.5} %", v * 100.0))
                .collect();
            s += &format!(
                "  {:<22} set {:<7} {} , {} mm thick\n",
                smp.name,
                smp.set,
                f.join(" + "),
                smp.measurement.thickness_mm.unwrap_or(f64::INFINITY)
            );
        }
        s += &db.notes.join("\n");
        s
    })
}

#[derive(Debug, Args)]
pub struct MeasureFitArgs {
    /// The Measurement JSON (`tintlab measure import` writes one).
    pub measurement: PathBuf,
    #[command(flatten)]
    pub model: ModelArgs,
    /// Print one JSON document.
    #[arg(long)]
    pub json: bool,
}

/// `tintlab measure fit`: the single-sample fit of every band (paper section 6.2): the initial
/// guess loop, then Levenberg-Marquardt on eq. 7.
pub fn measure_fit(a: &MeasureFitArgs) -> Result<()> {
    let m = tintlab_measure::Measurement::read(&a.measurement)?;
    let (model_args, fibre_diameter_mm) = super::measure::model_args_for(&a.model, &m);
    let model = model_from(&model_args)?;
    let start = std::time::Instant::now();
    let weighting = model_args.weighting()?;
    let fits = tintlab_fit::sample_fit::fit_measurement(model.as_ref(), &m, weighting)
        .with_context(|| format!("fitting {}", a.measurement.display()))?;
    #[derive(serde::Serialize)]
    struct BandOut {
        albedo: f64,
        sigma_t_per_mm: f64,
        sigma_s_per_mm: f64,
        sigma_a_per_mm: f64,
        mean_free_path_mm: f64,
        residual: f64,
        profile_distance: f64,
        reflectance_distance: f64,
        initial_albedo: f64,
        initial_sigma_t_per_mm: f64,
    }
    #[derive(serde::Serialize)]
    struct Out {
        measurement: String,
        thickness_mm: Option<f64>,
        profile_model: ProfileModel,
        #[serde(flatten)]
        reflectance: ReflectanceWeighting,
        model: String,
        fibre_diameter_mm: f64,
        bands: std::collections::BTreeMap<tintlab_model::Band, BandOut>,
        seconds: f64,
    }
    let out = Out {
        measurement: m.name.clone(),
        thickness_mm: m.thickness_mm,
        profile_model: model.profile_model(),
        reflectance: weighting,
        model: model.name(),
        fibre_diameter_mm,
        bands: fits
            .iter()
            .map(|(b, f)| {
                (
                    *b,
                    BandOut {
                        albedo: f.albedo,
                        sigma_t_per_mm: f.sigma_t_per_mm,
                        sigma_s_per_mm: f.sigma_s_per_mm(),
                        sigma_a_per_mm: f.sigma_a_per_mm(),
                        mean_free_path_mm: 1.0 / f.sigma_t_per_mm,
                        residual: f.residual,
                        profile_distance: f.distance.profile,
                        reflectance_distance: f.distance.reflectance,
                        initial_albedo: f.initial_albedo,
                        initial_sigma_t_per_mm: f.initial_sigma_t_per_mm,
                    },
                )
            })
            .collect(),
        seconds: start.elapsed().as_secs_f64(),
    };
    super::emit(a.json, &out, || {
        let mut s = format!(
            "single-sample fit of '{}' ({}), model {} (profile model {}), {:.2} s\n",
            out.measurement,
            out.thickness_mm
                .map_or("semi-infinite".to_string(), |d| format!("{d} mm thick")),
            out.model,
            out.profile_model,
            out.seconds
        );
        s += "  band     albedo   sigma_t (1/mm)  sigma_s (1/mm)  sigma_a (1/mm)  mfp (mm)  residual (eq. 7)\n";
        for (b, f) in &out.bands {
            s += &format!(
                "  {:<7} {:8.5} {:14.4} {:15.4} {:15.5} {:9.4} {:12.3e}\n",
                b.name(),
                f.albedo,
                f.sigma_t_per_mm,
                f.sigma_s_per_mm,
                f.sigma_a_per_mm,
                f.mean_free_path_mm,
                f.residual
            );
        }
        s
    })
}
