//! The command line: one clap tree, every subcommand in its own module. Commands that compute
//! print a readable summary, or one JSON document on stdout with `--json`; errors go to stderr
//! with a non-zero exit code.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};
use serde::Serialize;

mod balance;
mod db;
mod info;
mod mc;
mod plan;
mod qd;
mod table;
mod stock;

#[derive(Debug, Parser)]
#[command(name = "tintlab", version, about = "Pigment recipes, dilution plans and guided weighing for translucent silicone", long_about = None)]
pub struct Cli {
    /// The lab database (SQLite). Default: the user's data directory.
    #[arg(long, global = true, env = "TINTLAB_DB", value_name = "PATH")]
    pub db: Option<PathBuf>,

    /// Where to write the log (default: <data dir>/logs/tintlab.log).
    #[arg(long, global = true, env = "TINTLAB_LOG_FILE", value_name = "PATH")]
    pub log_file: Option<PathBuf>,

    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Show where tintlab keeps its database, logs and shipped data.
    Info(info::InfoArgs),
    /// The laboratory balance: read, tare, zero, identify, list ports, simulate a balance.
    Balance(balance::BalanceArgs),
    /// The lab database: init (create or migrate), check (integrity and mass accounting), backup.
    Db(db::DbArgs),
    /// The lab's inventory: list, show (with lineage), add (materials, lots, master batches,
    /// weighings), discard, correct, export and import as CSV.
    Stock(stock::StockArgs),
    /// Plan the merged dilution tree for a batch of recipes (steps, grams, predicted errors).
    Plan(plan::PlanArgs),
    /// Monte Carlo light transport in a slab: totals, device reflectance (eq. 6), radial profile.
    Mc(mc::McArgs),
    /// Reflectance tables (Monte Carlo): build, check, lookup, invert.
    Table(table::TableArgs),
    /// Quantized-diffusion reflectance profile and total (the paper's eq. 1).
    Qd(qd::QdArgs),
}

/// Options every command shares.
#[derive(Debug, Clone)]
pub struct Context {
    pub db: PathBuf,
    /// `--db` (or TINTLAB_DB) was given, not defaulted: commands that may read a lab
    /// optionally (e.g. `plan`'s shelf stock) only do so then.
    pub db_explicit: bool,
}

pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // clap prints help/version to stdout and usage errors to stderr itself.
            let _ = e.print();
            return if e.use_stderr() { ExitCode::from(2) } else { ExitCode::SUCCESS };
        }
    };
    let log_path = cli.log_file.clone().unwrap_or_else(crate::paths::log_file);
    let _guard = crate::logging::init(&log_path);
    let ctx = Context { db: cli.db.clone().unwrap_or_else(crate::paths::default_db), db_explicit: cli.db.is_some() };
    tracing::info!(args = ?std::env::args().collect::<Vec<_>>(), "start");
    match run(cli, &ctx) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e:#}");
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli, ctx: &Context) -> Result<()> {
    match cli.command {
        None => info::run(&info::InfoArgs { json: false }, ctx),
        Some(Command::Info(args)) => info::run(&args, ctx),
        Some(Command::Balance(args)) => balance::run(&args, ctx),
        Some(Command::Db(args)) => db::run(&args, ctx),
        Some(Command::Stock(args)) => stock::run(&args, ctx),
        Some(Command::Plan(args)) => plan::run(&args, ctx),
        Some(Command::Mc(args)) => mc::run(&args, ctx),
        Some(Command::Table(args)) => table::run(&args, ctx),
        Some(Command::Qd(args)) => qd::run(&args, ctx),
    }
}

/// Print `value` as one JSON document when `json` is set, otherwise the human summary.
pub fn emit<T: Serialize>(json: bool, value: &T, human: impl FnOnce() -> String) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(value)?);
    } else {
        println!("{}", human());
    }
    Ok(())
}
