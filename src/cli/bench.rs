//! `tintlab bench`: the bench command group. `run` leads the technician through a plan at the
//! balance, `status` prints how far a plan got; the fitting helper's `validate`
//! (src/cli/validate.rs) joins the same group.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{bail, Context as _, Result};
use clap::{Args, Subcommand};
use tintlab_balance::ProtocolKind;
use tintlab_store::PlanStatus;

use crate::bench::port::PortSpec;
use crate::bench::{self as runner, BalanceSource, RunOptions, Runner};
use crate::tui::worker::BalanceLink;
use crate::tui::{Action, Screen};

use super::balance::ProtocolChoice;
use super::{emit, validate, Context};

#[derive(Debug, Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub command: BenchCommand,
}

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Mix a plan at the bench on the Bench screen: one addition at a time, read live from the
    /// balance; every confirmed weighing is recorded at once (global --db LAB); a rerun resumes
    /// where it stopped.
    Run(RunArgs),
    /// How far a plan got: done steps, the current step, every recorded weighing and every
    /// decision on a re-optimisation proposal.
    Status(StatusArgs),
    #[command(flatten)]
    Fit(validate::BenchCommand),
}

#[derive(Debug, Args)]
pub struct RunArgs {
    /// The plan file (`tintlab plan ... --out PLAN.json`).
    #[arg(value_name = "PLAN.json")]
    pub plan: PathBuf,
    /// The balance's serial port (prefer /dev/serial/by-id/... names: they survive a reconnect).
    #[arg(long, value_name = "PATH", conflicts_with = "simulate")]
    pub port: Option<String>,
    /// The balance's protocol on --port; `auto` probes each one at its usual settings.
    #[arg(long, value_enum, default_value = "auto", requires = "port")]
    pub protocol: ProtocolChoice,
    /// How long the balance on --port has to send a first parsable reading, s.
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    pub wait_s: f64,
    /// Use a simulated balance (the screen's p key pours on it; headless: tintlab pours).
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
                    "{} of {} steps done; current step: {}; {} weighings and {} re-optimisation decisions recorded",
                    s.done_steps,
                    s.total_steps,
                    s.current_step.as_deref().unwrap_or("none (plan complete)"),
                    s.weighings.len(),
                    s.decisions.len()
                )
            })
        }
        BenchCommand::Fit(command) => validate::run(&validate::BenchArgs { command }, ctx),
    }
}

fn run_bench(a: &RunArgs, ctx: &Context) -> Result<()> {
    if !(a.wait_s.is_finite() && a.wait_s > 0.0 && a.wait_s <= 600.0) {
        bail!("--wait-s must be between 0 and 600 s, not {}", a.wait_s);
    }
    let source = match (&a.port, a.simulate) {
        (Some(p), _) => BalanceSource::Port(PortSpec {
            path: p.clone(),
            protocol: protocol_kind(a.protocol),
            wait: Duration::from_secs_f64(a.wait_s),
        }),
        (None, true) => BalanceSource::Simulate,
        (None, false) => bail!("say where the balance is: --port PATH, or --simulate"),
    };
    if a.headless {
        if !a.simulate {
            bail!("--headless pours on the simulated balance: add --simulate");
        }
        let mut r = Runner::open(&ctx.db, &a.plan, source, &a.operator)?;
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
    bench_screen(a, ctx, source)
}

fn protocol_kind(p: ProtocolChoice) -> Option<ProtocolKind> {
    match p {
        ProtocolChoice::Auto => None,
        ProtocolChoice::MtSics => Some(ProtocolKind::MtSics),
        ProtocolChoice::Sbi => Some(ProtocolKind::Sbi),
        ProtocolChoice::Ohaus => Some(ProtocolKind::Ohaus),
        ProtocolChoice::And => Some(ProtocolKind::And),
    }
}

/// The TUI on the lab, started on the Bench screen with the plan active and the balance
/// attached; every weighing records the operator. Errors (no lab, plan not fitting the lab, no
/// port, busy port, not a balance, no terminal) come before the screen opens.
fn bench_screen(a: &RunArgs, ctx: &Context, source: BalanceSource) -> Result<()> {
    let runner::Prepared {
        mut store,
        plan_id,
        machine,
    } = runner::prepare(&ctx.db, &a.plan)?;
    let name = runner::plan_name(&a.plan);
    if machine.is_done() {
        let v = machine.view();
        return super::print_stdout(&format!(
            "plan {name} is complete ({} of {} steps done); `tintlab bench status {}` lists its weighings",
            v.done_steps,
            v.total_steps,
            a.plan.display()
        ));
    }
    let status = store.plan(plan_id)?.summary.status;
    if !matches!(status, PlanStatus::Active) {
        store.set_plan_status(plan_id, PlanStatus::Active)?;
    }
    drop(store);
    let link = match source {
        BalanceSource::Port(spec) => BalanceLink::port(&spec)?,
        BalanceSource::Simulate => BalanceLink::simulated()?,
    };
    if !std::io::stdout().is_terminal() || !std::io::stdin().is_terminal() {
        bail!("`tintlab bench run` opens the bench screen and needs a terminal; for a scripted run without one use --headless --simulate [--script KEYS]");
    }
    let mut session = crate::tui::open_session(&ctx.db)?;
    session.attach_balance(link);
    session.app.operator = a.operator.clone();
    session.app.plan_selected = session
        .app
        .lab
        .plans
        .iter()
        .position(|p| p.summary.id == plan_id)
        .context("the plan vanished from the lab database after it was stored")?;
    session.dispatch(Action::Goto(Screen::Bench));
    session.app.message = Some(format!(
        "bench: plan #{plan_id} {name}, operator {}; ? shows the keys, q quits (a rerun resumes here)",
        a.operator
    ));
    crate::tui::run(session)
}
