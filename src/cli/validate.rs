//! `tintlab bench validate`: the validation benchmark of the paper's section 10.1 (issue 4):
//! synthetic targets simulated by Monte Carlo, matched by the recipe optimiser (global and
//! local), each recipe's own Monte Carlo compared with its target.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, Subcommand};
use tintlab_fit::database::Database;
use tintlab_fit::dilution_db::{simulate_database, DilutionSpec};
use tintlab_fit::local::LocalContext;
use tintlab_fit::pigment_fit::{fit_pigments, PigmentFitOptions};
use tintlab_fit::synth::MeasureSpec;
use tintlab_fit::validation::{run as run_validation, standard_targets, summarise, table};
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
    /// A database to fit the pigment set from (default: simulate one, about a minute).
    #[arg(long, value_name = "DB.json")]
    pub database: Option<PathBuf>,
    /// Match with the ground truth set instead of a fitted one (isolates the optimiser).
    #[arg(long)]
    pub with_truth: bool,
    /// Monte Carlo photons per band and run for the targets and the comparison.
    #[arg(long, default_value_t = 50_000)]
    pub photons: u64,
    /// Only the first N targets.
    #[arg(long)]
    pub targets: Option<usize>,
    /// Global method only.
    #[arg(long)]
    pub no_local: bool,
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
    let truth_path = a
        .truth
        .clone()
        .unwrap_or_else(|| crate::paths::shipped_data_dir().join("pigments/papas2013-table1.json"));
    let truth = PigmentSet::read(&truth_path)?;
    let model = super::pigments::model()?;
    let db = match &a.database {
        Some(p) => Database::read(p)?,
        None => simulate_database(model.as_ref(), &truth, &DilutionSpec::default())?,
    };
    let fit = fit_pigments(model.as_ref(), &db, &PigmentFitOptions::default())?;
    let set = if a.with_truth {
        truth.clone()
    } else {
        fit.set.clone()
    };
    let ctx = LocalContext::with_fits(&db, fit.sample_fits.clone());
    let mut targets = standard_targets();
    if let Some(n) = a.targets {
        targets.truncate(n.max(1));
    }
    let spec = MeasureSpec {
        reflectance_photons: a.photons,
        profile_photons: a.photons,
        ..MeasureSpec::default()
    };
    let rows = run_validation(
        model.as_ref(),
        &truth,
        &set,
        if a.no_local { None } else { Some(&ctx) },
        &targets,
        &spec,
    )?;
    #[derive(serde::Serialize)]
    struct Out<'a> {
        model: String,
        pigment_set: &'a str,
        rows: &'a [tintlab_fit::validation::ValidationRow],
        summary: Vec<tintlab_fit::validation::Summary>,
        seconds: f64,
    }
    let out = Out {
        model: model.name(),
        pigment_set: &set.name,
        rows: &rows,
        summary: summarise(&rows),
        seconds: start.elapsed().as_secs_f64(),
    };
    super::emit(a.json, &out, || {
        format!(
            "model {}, pigment set '{}'\n{}total {:.0} s",
            out.model,
            set.name,
            table(&rows),
            out.seconds
        )
    })
}
