//! `tintlab info`: where things are, and which data files a run uses.

use anyhow::Result;
use clap::Args;
use serde::Serialize;

use super::{emit, Context};
use crate::shipped::Source;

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
    /// The lab's data directory (`--data-dir`, `TINTLAB_DATA`, else the default).
    data_dir: String,
    data_dir_exists: bool,
    /// Every shipped file and the copy this run uses.
    files: Vec<FileInfo>,
}

#[derive(Serialize)]
struct FileInfo {
    name: &'static str,
    what: &'static str,
    source: Source,
}

pub fn run(args: &InfoArgs, ctx: &Context) -> Result<()> {
    let data_dir = crate::paths::lab_data_dir();
    let info = Info {
        version: env!("CARGO_PKG_VERSION"),
        db: ctx.db.display().to_string(),
        log_file: ctx.log_file.display().to_string(),
        data_dir: data_dir.display().to_string(),
        data_dir_exists: data_dir.is_dir(),
        files: crate::shipped::ALL
            .iter()
            .map(|f| FileInfo {
                name: f.name,
                what: f.what,
                source: f.source(&data_dir),
            })
            .collect(),
    };
    emit(args.json, &info, || {
        let mut s = format!(
            "tintlab {}\n  lab database: {}\n  log file:     {}\n  data dir:     {}{}\n  data files (the data dir's copy replaces the built-in one):\n",
            info.version,
            info.db,
            info.log_file,
            info.data_dir,
            if info.data_dir_exists { "" } else { " (does not exist: all built in)" }
        );
        for f in &info.files {
            let used = match &f.source {
                Source::Lab(p) => p.display().to_string(),
                Source::Embedded => "built in".to_string(),
            };
            s += &format!("    {:<34} {used}  ({})\n", f.name, f.what);
        }
        s + "\nRun `tintlab --help` for the commands."
    })
}
