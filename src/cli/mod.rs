//! The command line: one clap tree, every subcommand in its own module. Commands that compute
//! print a readable summary, or one JSON document on stdout with `--json`; errors go to stderr
//! with a non-zero exit code.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};
use serde::Serialize;
use tintlab_files::{Output, Overwrite};

mod balance;
mod bench;
mod db;
mod edit;
mod info;
mod mc;
mod measure;
mod pigments;
mod plan;
mod progress;
mod qd;
mod recipe;
mod recipe_correct;
mod replica;
pub(crate) mod sheet;
mod shell;
mod simulate;
mod stock;
mod table;
mod tui;
mod validate;

#[derive(Debug, Parser)]
#[command(name = "tintlab", version, about = "Pigment recipes, dilution plans and guided weighing for translucent silicone", long_about = None)]
pub struct Cli {
    /// The lab database (SQLite). Default: the user's data directory.
    #[arg(long, global = true, env = "TINTLAB_DB", value_name = "PATH")]
    pub db: Option<PathBuf>,

    /// Where to write the log (default: <data dir>/logs/tintlab.log).
    #[arg(long, global = true, env = "TINTLAB_LOG_FILE", value_name = "PATH")]
    pub log_file: Option<PathBuf>,

    /// The lab's data directory: files there (tables/reflectance_tables.json,
    /// pigments/papas2013-table1.json, ...) replace the copies built into tintlab. Default:
    /// <data dir>/data; `tintlab info` shows which files are used.
    #[arg(long, global = true, env = "TINTLAB_DATA", value_name = "DIR")]
    pub data_dir: Option<PathBuf>,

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
    /// Measurements: show a Measurement file, import a device capture, profile CSV or spectrum.
    Measure(measure::MeasureArgs),
    /// Simulators that make realistic inputs (capture: the contact device's capture folder).
    Simulate(simulate::SimulateArgs),
    /// Open the terminal app on a freshly seeded demo lab with a simulated balance (never your real lab).
    Demo(tui::DemoArgs),
    /// Pigment parameters: fit a pigment set to a measurement database (eq. 13).
    Pigments(pigments::PigmentsArgs),
    /// The recipe (mass fractions) that reproduces a measured target (eq. 14; local: eq. 15-17).
    Recipe(recipe::RecipeArgs),
    /// Replicas of stored targets: `add` records a cured sample as one (for `recipe correct`),
    /// `list` shows them with their as-made composition.
    Replica(replica::ReplicaArgs),
    /// At the bench: `run` mixes a plan at the balance, `status` shows its progress; `validate`
    /// runs the recipe validation benchmark of the paper's section 10.1.
    Bench(bench::BenchArgs),
    /// Printed sheets (PDF): mixing protocol, completed record, container labels with QR codes.
    Sheet(sheet::SheetArgs),
    /// The appearance editor: colour and translucency variations of a recipe within the gamut.
    Edit(edit::EditArgs),
    /// Print a shell completion script (e.g. `source <(tintlab completions bash)`).
    Completions(shell::CompletionsArgs),
    /// Print the man page (roff): `tintlab man > tintlab.1`.
    Man(shell::ManArgs),
}

/// Options every command shares.
#[derive(Debug, Clone)]
pub struct Context {
    pub db: PathBuf,
    /// `--db` (or TINTLAB_DB) was given, not defaulted: commands that may read a lab
    /// optionally (e.g. `plan`'s shelf stock) only do so then.
    pub db_explicit: bool,
    /// Where this run logs (`--log-file`, or the default under the data directory).
    pub log_file: PathBuf,
    /// The lab's defaults file (see [`crate::config`]).
    pub config: crate::config::Config,
}

pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // clap prints help/version to stdout and usage errors to stderr itself.
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    crate::paths::set_lab_data_dir(cli.data_dir.clone());
    let log_path = cli.log_file.clone().unwrap_or_else(crate::paths::log_file);
    let _guard = crate::logging::init(&log_path);
    let ctx = Context {
        db: cli.db.clone().unwrap_or_else(crate::paths::default_db),
        db_explicit: cli.db.is_some(),
        log_file: log_path.clone(),
        config: crate::config::Config::default(),
    };
    tracing::info!(args = ?std::env::args().collect::<Vec<_>>(), "start");
    let result = crate::config::Config::load().and_then(|config| {
        let ctx = Context { config, ..ctx };
        run(cli, &ctx)
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let text = crate::errors::chain_text(&e);
            tracing::error!("{text}");
            eprintln!("error: {text}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli, ctx: &Context) -> Result<()> {
    match cli.command {
        None => tui::run_lab(ctx),
        Some(Command::Info(args)) => info::run(&args, ctx),
        Some(Command::Balance(args)) => balance::run(&args, ctx),
        Some(Command::Db(args)) => db::run(&args, ctx),
        Some(Command::Stock(args)) => stock::run(&args, ctx),
        Some(Command::Plan(args)) => plan::run(&args, ctx),
        Some(Command::Mc(args)) => mc::run(&args, ctx),
        Some(Command::Table(args)) => table::run(&args, ctx),
        Some(Command::Qd(args)) => qd::run(&args, ctx),
        Some(Command::Pigments(args)) => pigments::run(&args, ctx),
        Some(Command::Recipe(args)) => recipe::run(&args, ctx),
        Some(Command::Replica(args)) => replica::run(&args, ctx),
        Some(Command::Bench(args)) => bench::run(args, ctx),
        Some(Command::Demo(args)) => tui::run_demo(&args, ctx),
        Some(Command::Measure(args)) => measure::run(&args, ctx),
        Some(Command::Simulate(args)) => simulate::run(&args, ctx),
        Some(Command::Sheet(args)) => sheet::run(&args, ctx),
        Some(Command::Edit(args)) => edit::run(&args, ctx),
        Some(Command::Completions(args)) => shell::completions(&args),
        Some(Command::Man(args)) => shell::man(&args),
    }
}

/// Write a command's output file through the one atomic writer (`tintlab-files`): refused when
/// it exists unless `force` (`--force`), always refused when it is one of `inputs`.
pub fn write_out(path: &Path, force: bool, inputs: &[&Path], bytes: &[u8]) -> Result<()> {
    let out = Output::new(path, Overwrite::from_force(force)).with_inputs(inputs);
    Ok(tintlab_files::write_output_bytes(&out, bytes)?)
}

/// Check an output path against the same rules before expensive work, so a refusal costs
/// nothing (the write checks again).
pub fn check_out(path: &Path, force: bool, inputs: &[&Path]) -> Result<()> {
    Ok(Output::new(path, Overwrite::from_force(force))
        .with_inputs(inputs)
        .check()?)
}

/// Print `value` as one JSON document when `json` is set, otherwise the human summary.
pub fn emit<T: Serialize>(json: bool, value: &T, human: impl FnOnce() -> String) -> Result<()> {
    let text = if json {
        serde_json::to_string_pretty(value)?
    } else {
        human()
    };
    print_stdout(&text)
}

/// Write one document to stdout. A reader that closes the pipe early (`| head`) is not an error
/// worth a panic: `println!` would panic on EPIPE, so write explicitly and stop quietly.
pub fn print_stdout(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}").and_then(|_| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}
