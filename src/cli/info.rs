//! `tintlab info`: where things are.

use anyhow::Result;
use clap::Args;
use serde::Serialize;

use super::{emit, Context};

#[derive(Debug, Args)]
pub struct InfoArgs {
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct Info {
    version: &'static str,
    db: String,
    log_file: String,
    data: String,
}

pub fn run(args: &InfoArgs, ctx: &Context) -> Result<()> {
    let info = Info {
        version: env!("CARGO_PKG_VERSION"),
        db: ctx.db.display().to_string(),
        log_file: ctx.log_file.display().to_string(),
        data: crate::paths::shipped_data_dir().display().to_string(),
    };
    emit(args.json, &info, || {
        format!(
            "tintlab {}\n  lab database: {}\n  log file:     {}\n  shipped data: {}\n\nRun `tintlab --help` for the commands.",
            info.version, info.db, info.log_file, info.data
        )
    })
}
