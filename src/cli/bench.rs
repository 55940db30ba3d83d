//! `tintlab bench`: the bench command group. `run` leads the technician through a plan at the
//! balance (issue 8), `status` prints how far a plan got; the fitting helper's `validate`
//! (src/cli/validate.rs) joins the same group.

use std::io::BufRead;
use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::{Args, Subcommand};

use crate::bench::{self as runner, BalanceSource, RunOptions, Runner};
use tintlab_bench::{Event, Key};

use super::{emit, validate, Context};

#[derive(Debug, Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub command: BenchCommand,
}

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Mix a plan at the bench: one addition at a time, read live from the balance; every
    /// confirmed weighing is recorded at once (global --db LAB); a rerun resumes where it stopped.
    Run(RunArgs),
    /// How far a plan got: done steps, the current step and every recorded weighing.
    Status(StatusArgs),
    #[command(flatten)]
    Fit(validate::BenchCommand),
}

#[derive(Debug, Args)]
pub struct RunArgs {
    /// The plan file (`tintlab plan ... --out PLAN.json`).
    #[arg(value_name = "PLAN.json")]
    pub plan: PathBuf,
    /// The balance's serial port.
    #[arg(long, value_name = "PATH", conflicts_with = "simulate")]
    pub port: Option<String>,
    /// Use a simulated balance (headless: tintlab pours on it).
    #[arg(long)]
    pub simulate: bool,
    /// Who weighs (recorded with every weighing).
    #[arg(long, value_name = "NAME", default_value = "bench")]
    pub operator: String,
    /// Drive the run without a terminal (tests): needs --simulate.
    #[arg(long)]
    pub headless: bool,
    /// Headless off-target pours: `STEP.INPUT=+GRAMS,...` (e.g. `s1.1=+1.0,s46.0=+0.5`), balance
    /// faults `STEP.INPUT=disconnect|unit|overload`, and what to do when a step's ratios cannot
    /// be restored: `STEP=reoptimise` (take the re-optimised amounts) or `STEP=decline` (default).
    #[arg(long, value_name = "KEYS", requires = "headless")]
    pub script: Option<String>,
    /// Headless: print the view after every confirmed addition as one JSON line.
    #[arg(long, requires = "headless")]
    pub json_lines: bool,
}

#[derive(Debug, Args)]
pub struct StatusArgs {
    #[arg(value_name = "PLAN.json")]
    pub plan: PathBuf,
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: BenchArgs, ctx: &Context) -> Result<()> {
    match args.command {
        BenchCommand::Run(a) => run_bench(&a, ctx),
        BenchCommand::Status(a) => {
            let s = runner::status(&ctx.db, &a.plan)?;
            emit(a.json, &s, || {
                format!(
                    "{} of {} steps done; current step: {}; {} weighings recorded",
                    s.done_steps,
                    s.total_steps,
                    s.current_step.as_deref().unwrap_or("none (plan complete)"),
                    s.weighings.len()
                )
            })
        }
        BenchCommand::Fit(command) => validate::run(&validate::BenchArgs { command }, ctx),
    }
}

fn run_bench(a: &RunArgs, ctx: &Context) -> Result<()> {
    let source = match (&a.port, a.simulate) {
        (Some(p), _) => BalanceSource::Port(p.clone()),
        (None, true) => BalanceSource::Simulate,
        (None, false) => bail!("say where the balance is: --port PATH, or --simulate"),
    };
    if a.headless && !a.simulate {
        bail!("--headless pours on the simulated balance: add --simulate");
    }
    let mut r = Runner::open(&ctx.db, &a.plan, source, &a.operator)?;
    if a.headless {
        r.run_headless(&RunOptions {
            operator: a.operator.clone(),
            headless: true,
            script: a.script.clone(),
            json_lines: a.json_lines,
        })?;
        let v = r.view();
        eprintln!("{} of {} steps done", v.done_steps, v.total_steps);
        return Ok(());
    }
    line_mode(&mut r)
}

/// Until the TUI draws the bench: a plain line-mode screen. Keys: t tare, r read, c confirm,
/// o override, a accept, p GRAMS pour on the simulated balance, q quit.
fn line_mode(r: &mut Runner) -> Result<()> {
    let stdin = std::io::stdin();
    show(r);
    for line in stdin.lock().lines() {
        let line = line?;
        let mut it = line.split_whitespace();
        match it.next() {
            Some("q") => break,
            Some("t") => r.step(Event::Key(Key::Tare))?,
            Some("c") => {
                r.read()?;
                r.step(Event::Key(Key::Confirm))?
            }
            Some("o") => {
                r.read()?;
                r.step(Event::Key(Key::Override))?
            }
            Some("a") | Some("D") => r.step(Event::Key(Key::Decline))?,
            Some("A") => r.step(Event::Key(Key::AcceptProposal))?,
            Some("p") => match (
                r.sim().cloned(),
                it.next().and_then(|g| g.parse::<f64>().ok()),
            ) {
                (Some(h), Some(g)) if g.is_finite() => h.add(g),
                (None, _) => println!("p pours on the simulated balance only (--simulate)"),
                _ => println!("write p GRAMS, e.g. p 10.0"),
            },
            _ => {}
        }
        r.read()?;
        show(r);
        if r.machine.is_done() {
            println!("plan complete");
            break;
        }
    }
    Ok(())
}

fn show(r: &Runner) {
    let v = r.view();
    println!(
        "[{}/{} steps] {} {} | target {} (+- {:.3} g) | live {} {} {}",
        v.done_steps,
        v.total_steps,
        v.step_id.as_deref().unwrap_or("-"),
        v.container_label.as_deref().unwrap_or(""),
        v.target_g
            .map(|t| format!("{t:.3} g"))
            .unwrap_or("-".into()),
        v.tolerance_g,
        v.live_g.map(|g| format!("{g:.3} g")).unwrap_or("-".into()),
        if v.live_stable { "stable" } else { "moving" },
        v.band
            .map(|b| format!("{b:?}").to_lowercase())
            .unwrap_or_default()
    );
    println!("  {}", v.instruction);
    if let Some(c) = &v.last_confirmed {
        println!(
            "  last confirmed: {} {} {:.3} g",
            c.step_id, c.from, c.actual_g
        );
    }
    if let Some(n) = v.notices.last() {
        println!("  note: {n}");
    }
    match &v.proposal {
        tintlab_bench::ProposalState::Ready { proposal } => {
            println!("  {}", crate::bench::describe(proposal));
            println!("  A accepts the re-optimised amounts, D declines (best rescaling)");
        }
        tintlab_bench::ProposalState::Unavailable { reason } => {
            println!("  no re-optimisation: {reason}; D declines (best rescaling)")
        }
        _ => {}
    }
    println!("  keys: t tare, c confirm, o override, A/D accept/decline a re-optimisation, p GRAMS (simulated), q quit");
}
