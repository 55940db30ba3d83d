//! `tintlab` with no arguments (the TUI on the lab database) and `tintlab demo` (the TUI on a
//! freshly seeded demo lab with a simulated balance; `--seed-only` seeds and prints).

use std::path::PathBuf;

use anyhow::{Context as _, Result};
use clap::Args;

use super::{emit, Context};
use crate::demo::{self, DemoOptions};

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Seed the demo lab at PATH and exit without opening the app. An earlier demo lab at PATH
    /// is replaced; any other file there is backed up to PATH.<time>.bak first.
    #[arg(long, value_name = "PATH")]
    pub seed_only: Option<PathBuf>,
    /// Where to put the demo lab (default: <data dir>/demo/demo-lab.sqlite; never the real lab).
    #[arg(long, value_name = "PATH", conflicts_with = "seed_only")]
    pub at: Option<PathBuf>,
    /// Photons per band for the Monte Carlo targets (more: smoother profiles, slower start).
    #[arg(long, default_value_t = 4000, value_name = "N")]
    pub photons: u64,
    /// Print the seeding summary as JSON (with --seed-only).
    #[arg(long)]
    pub json: bool,
}

/// `tintlab` alone: the app on the lab database.
pub fn run_lab(ctx: &Context) -> Result<()> {
    crate::tui::require_terminal()?;
    let session = crate::tui::open_session(&ctx.db)?;
    crate::tui::run(session)
}

pub fn run_demo(args: &DemoArgs, ctx: &Context) -> Result<()> {
    let opts = DemoOptions {
        photons_per_band: args.photons.max(100),
        ..Default::default()
    };
    let data = crate::paths::lab_data_dir();
    if let Some(path) = &args.seed_only {
        refuse_real_lab(path, ctx)?;
        let s = demo::seed(path, &data, &opts)?;
        return emit(args.json, &s, || {
            let kept = s
                .backup
                .as_ref()
                .map(|b| format!("the file that was there is kept as {}\n", b.display()))
                .unwrap_or_default();
            kept + &format!(
                "demo lab seeded at {} in {:.2} s: {} materials, {} lots, {} containers, {} weighings, {} targets, {} recipes, plan #{} with {} steps",
                s.db.display(),
                s.seconds,
                s.materials,
                s.lots,
                s.containers,
                s.weighings,
                s.targets.len(),
                s.recipes,
                s.plan_id,
                s.plan_steps
            )
        });
    }
    let path = args.at.clone().unwrap_or_else(demo::default_demo_db);
    refuse_real_lab(&path, ctx)?;
    crate::tui::require_terminal()?;
    demo::seed(&path, &data, &opts).context("cannot seed the demo lab")?;
    let mut session = crate::tui::open_session(&path)?;
    let link = crate::tui::worker::BalanceLink::simulated()?;
    session.attach_balance(link);
    session.app.message = Some(format!(
        "demo lab at {} with a simulated balance; ? shows the keys",
        path.display()
    ));
    crate::tui::run(session)
}

/// The demo replaces its file: never let it be the user's lab.
fn refuse_real_lab(path: &std::path::Path, ctx: &Context) -> Result<()> {
    let same = |a: &std::path::Path, b: &std::path::Path| match (a.canonicalize(), b.canonicalize())
    {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    };
    if same(path, &ctx.db) || same(path, &crate::paths::default_db()) {
        anyhow::bail!(
            "{} is a lab database; the demo replaces its file, so give it another path",
            path.display()
        );
    }
    Ok(())
}
