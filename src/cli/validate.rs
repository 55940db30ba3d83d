//! `tintlab bench validate`: the validation benchmark of the paper's section 10.1:
//! synthetic targets simulated by Monte Carlo, matched by the recipe optimiser (global and
//! local), each recipe's own Monte Carlo compared with its target; `--both-models` compares the
//! QD and Monte Carlo profile models on the same targets.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, Subcommand};
use tintlab_fit::database::Database;
use tintlab_fit::dilution_db::{simulate_database, DilutionSpec};
use tintlab_fit::forward::ProfileModel;
use tintlab_fit::local::LocalContext;
use tintlab_fit::pigment_fit::{fit_pigments, PigmentFitOptions};
use tintlab_fit::synth::MeasureSpec;
use tintlab_fit::validation::{
    dark_thin_targets, measure_targets_split, run_measured, side_by_side, standard_targets,
    summarise, table,
};
use tintlab_model::PigmentSet;

use super::Context;

#[derive(Debug, Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub command: BenchCommand,
}

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Run the recipe validation benchmark and print its table (takes minutes).
    Validate(ValidateArgs),
}

#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// Ground truth pigment set (default: the shipped papas2013-table1.json).
    #[arg(long, value_name = "SET.json")]
    pub truth: Option<PathBuf>,
    /// A database to fit the pigment set from (default: simulate one with the validation's
    /// 1M / 200k photons per band for reflectance / profile, about 10 minutes on 2 cores).
    #[arg(long, value_name = "DB.json")]
    pub database: Option<PathBuf>,
    /// When simulating the database: repeat every colour dilution set at these further white
    /// mass fractions (as `simulate database --extra-white`; e.g. 0.003).
    #[arg(long, value_name = "FRACTION", value_delimiter = ',')]
    pub extra_white: Vec<f64>,
    /// Match with the ground truth set instead of a fitted one (isolates the optimiser).
    #[arg(long)]
    pub with_truth: bool,
    /// Monte Carlo photons per band and run for the targets and the comparison.
    #[arg(long, default_value_t = 50_000)]
    pub photons: u64,
    /// Photons of the targets' measured reflectance per band (default: --photons). Its noise
    /// enters the recipe in full, so a 0.05 % SE needs millions; the comparison runs share
    /// seeds and stay at --photons.
    #[arg(long = "reflectance-photons")]
    pub reflectance_photons: Option<u64>,
    /// Measure the targets without device noise (only Monte Carlo noise, as the paper's
    /// path-traced targets).
    #[arg(long = "no-device-noise")]
    pub no_device_noise: bool,
    /// Only the first N targets.
    #[arg(long)]
    pub targets: Option<usize>,
    /// Global method only.
    #[arg(long)]
    pub no_local: bool,
    /// Add the 7 dark and optically thin targets to the standard 16 (or its first N).
    #[arg(long)]
    pub dark_thin: bool,
    /// Run both profile models (qd and mc) on the same targets, side by side.
    #[arg(long)]
    pub both_models: bool,
    #[command(flatten)]
    pub model: super::pigments::ModelArgs,
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &BenchArgs, _ctx: &Context) -> Result<()> {
    match &args.command {
        BenchCommand::Validate(a) => validate(a),
    }
}

fn validate(a: &ValidateArgs) -> Result<()> {
    let start = std::time::Instant::now();
    let truth = match &a.truth {
        Some(path) => PigmentSet::read(path)?,
        None => crate::shipped::pigment_set(&crate::paths::lab_data_dir())?.0,
    };
    let chosen: ProfileModel = a.model.profile_model.into();
    let models: Vec<ProfileModel> = if a.both_models {
        vec![ProfileModel::Qd, ProfileModel::Mc]
    } else {
        vec![chosen]
    };
    if a.database.is_some() && !a.extra_white.is_empty() {
        anyhow::bail!("--extra-white shapes a simulated database; it cannot change --database (make that one with `simulate database --extra-white`)");
    }
    super::pigments::check_extra_white(&a.extra_white, truth.max_total_fraction)?;
    let progress = super::progress::spinner("reading the database");
    let db = match &a.database {
        Some(p) => Database::read(p)?,
        None => {
            let design = super::pigments::model_from(&a.model)?;
            let spec = DilutionSpec {
                extra_white_fractions: a.extra_white.clone(),
                ..DilutionSpec::default()
            };
            progress.set_message("simulating the dilution database (Monte Carlo)");
            simulate_database(design.as_ref(), &truth, &spec)?
        }
    };
    let mut targets = standard_targets();
    if let Some(n) = a.targets {
        targets.truncate(n.max(1));
    }
    if a.dark_thin {
        targets.extend(dark_thin_targets());
    }
    let mut spec = MeasureSpec {
        reflectance_photons: a.reflectance_photons.unwrap_or(a.photons),
        profile_photons: a.photons,
        ..MeasureSpec::default()
    };
    if a.no_device_noise {
        spec.reflectance_noise_rel = 0.0;
        spec.profile_noise_rel = 0.0;
    }
    // The targets are measured once and shared by the models (same seeds, same noise).
    progress.set_message(format!("measuring {} targets (Monte Carlo)", targets.len()));
    let measured = measure_targets_split(&truth, &targets, &spec, a.photons)?;
    let weighting = a.model.weighting()?;
    let recipe_opts = tintlab_fit::local::LocalOptions {
        recipe: tintlab_fit::recipe::RecipeOptions {
            reflectance: weighting,
            ..Default::default()
        },
        ..Default::default()
    };
    let mut rows = Vec::new();
    let mut names = Vec::new();
    let mut set_names = Vec::new();
    for pm in &models {
        let args = super::pigments::ModelArgs {
            profile_model: match pm {
                ProfileModel::Qd => super::pigments::ProfileModelArg::Qd,
                ProfileModel::Mc => super::pigments::ProfileModelArg::Mc,
            },
            ..a.model.clone()
        };
        let model = super::pigments::model_from(&args)?;
        let pigment_opts = PigmentFitOptions {
            reflectance: weighting,
            ..PigmentFitOptions::default()
        };
        progress.set_message(format!("fitting pigments ({pm})"));
        let fit = fit_pigments(model.as_ref(), &db, &pigment_opts)?;
        let set = if a.with_truth {
            truth.clone()
        } else {
            fit.set.clone()
        };
        let ctx = LocalContext::with_fits(&db, fit.sample_fits.clone());
        progress.set_message(format!("recipes for {} targets ({pm})", measured.len()));
        rows.extend(run_measured(
            model.as_ref(),
            &truth,
            &set,
            if a.no_local { None } else { Some(&ctx) },
            &measured,
            &recipe_opts,
        )?);
        names.push(model.name());
        set_names.push(set.name.clone());
    }
    progress.finish_and_clear();
    #[derive(serde::Serialize)]
    struct Out<'a> {
        profile_models: &'a [ProfileModel],
        models: &'a [String],
        pigment_sets: &'a [String],
        /// The reflectance term of every fit (pigments and recipes).
        #[serde(flatten)]
        reflectance: tintlab_fit::distance::ReflectanceWeighting,
        rows: &'a [tintlab_fit::validation::ValidationRow],
        summary: Vec<tintlab_fit::validation::Summary>,
        seconds: f64,
    }
    let out = Out {
        profile_models: &models,
        models: &names,
        pigment_sets: &set_names,
        reflectance: weighting,
        rows: &rows,
        summary: summarise(&rows),
        seconds: start.elapsed().as_secs_f64(),
    };
    super::emit(a.json, &out, || {
        format!(
            "models {}, pigment set(s) {}\n{}{}total {:.0} s",
            names.join(" | "),
            set_names.join(" | "),
            table(&rows),
            if models.len() > 1 {
                format!("\n{}", side_by_side(&rows))
            } else {
                String::new()
            },
            out.seconds
        )
    })
}
