//! `tintlab db init|check|backup`: create or migrate the lab database, verify it, copy it.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _, Result};
use clap::{Args, Subcommand};
use serde::Serialize;
use tintlab_store::Store;

use super::{emit, Context};

#[derive(Debug, Args)]
pub struct DbArgs {
    #[command(subcommand)]
    pub command: DbCommand,
}

#[derive(Debug, Subcommand)]
pub enum DbCommand {
    /// Create the lab database (or migrate an existing one to this version's schema; a backup
    /// is written first).
    Init {
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Verify the database: SQLite integrity, and that every container's mass and composition
    /// agree with its history. Exits non-zero when anything is wrong.
    Check {
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Write a consistent copy of the database to PATH (safe while tintlab is in use).
    Backup {
        /// Where to write the copy; must not exist yet.
        path: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
}

/// Open the lab database for reading and writing: it must exist and be up to date (only
/// `db init` creates or upgrades one).
pub fn open_existing(db: &Path) -> Result<Store> {
    Ok(Store::open_existing(db)?)
}

/// Open the lab database read-only, for commands that only read: the file is never created,
/// migrated or otherwise changed.
pub fn open_read_only(db: &Path) -> Result<Store> {
    Ok(Store::open_read_only(db)?)
}

#[derive(Serialize)]
struct InitOut {
    db: String,
    created: bool,
    from_version: usize,
    schema_version: usize,
    backup: Option<String>,
}

#[derive(Serialize)]
struct BackupOut {
    db: String,
    backup: String,
    bytes: u64,
}

pub fn run(args: &DbArgs, ctx: &Context) -> Result<()> {
    match &args.command {
        DbCommand::Init { json } => {
            let store = Store::open(&ctx.db)?;
            let r = store.open_report();
            let out = InitOut {
                db: ctx.db.display().to_string(),
                created: r.created,
                from_version: r.from_version,
                schema_version: r.to_version,
                backup: r.backup.as_ref().map(|p| p.display().to_string()),
            };
            emit(*json, &out, || {
                let mut s = if out.created {
                    format!(
                        "created the lab database {} (schema version {})",
                        out.db, out.schema_version
                    )
                } else if out.from_version < out.schema_version {
                    format!(
                        "migrated {} from schema version {} to {}",
                        out.db, out.from_version, out.schema_version
                    )
                } else {
                    format!(
                        "{} is up to date (schema version {})",
                        out.db, out.schema_version
                    )
                };
                if let Some(b) = &out.backup {
                    s.push_str(&format!("\nbackup of the previous version: {b}"));
                }
                s
            })
        }
        DbCommand::Check { json } => {
            let store = open_read_only(&ctx.db)?;
            let report = store.check().context("the check could not run")?;
            emit(*json, &report, || {
                let mut s = format!(
                    "{}: schema version {}, integrity {}, {} containers and {} weighings checked",
                    ctx.db.display(),
                    report.schema_version,
                    report.integrity,
                    report.containers_checked,
                    report.weighings_checked
                );
                if report.ok() {
                    s.push_str(
                        "\nok: every container's mass and composition agree with its history",
                    );
                } else {
                    for p in &report.problems {
                        s.push_str(&format!("\nPROBLEM {}: {}", p.subject, p.message));
                    }
                }
                s
            })?;
            if !report.ok() {
                bail!(
                    "{} problem(s) found in {}; restore a backup or ask for help before recording more weighings",
                    report.problems.len(),
                    ctx.db.display()
                );
            }
            Ok(())
        }
        DbCommand::Backup { path, json } => {
            let store = open_read_only(&ctx.db)?;
            store
                .backup(path)
                .with_context(|| format!("cannot back up to {}", path.display()))?;
            let out = BackupOut {
                db: ctx.db.display().to_string(),
                backup: path.display().to_string(),
                bytes: std::fs::metadata(path).map(|m| m.len()).unwrap_or(0),
            };
            emit(*json, &out, || {
                format!("copied {} to {} ({} bytes)", out.db, out.backup, out.bytes)
            })
        }
    }
}
