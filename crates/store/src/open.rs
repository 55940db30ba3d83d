//! Opening the database: connection settings, the embedded migrations, and the backup written
//! before any migration touches an existing file.

use std::path::{Path, PathBuf};
use std::sync::LazyLock;
use std::time::Duration;

use include_dir::{include_dir, Dir};
use rusqlite::Connection;
use rusqlite_migration::Migrations;

use crate::error::{Result, StoreError};

static MIGRATIONS_DIR: Dir<'static> = include_dir!("$CARGO_MANIFEST_DIR/../../migrations");

/// The schema migrations, in order (`migrations/NN-name/up.sql` at the repository root).
pub static MIGRATIONS: LazyLock<Migrations<'static>> = LazyLock::new(|| {
    Migrations::from_directory(&MIGRATIONS_DIR)
        .expect("the embedded migrations directory is well-formed")
});

/// How long a writer waits for another process's transaction before giving up.
pub const BUSY_TIMEOUT: Duration = Duration::from_secs(10);

/// The schema version this build migrates to.
pub fn latest_version() -> usize {
    MIGRATIONS_DIR.dirs().count()
}

/// Connection settings every tintlab connection uses: WAL so readers never block the writer,
/// synchronous=FULL so a confirmed weighing survives a power cut, foreign keys enforced.
pub fn configure(conn: &Connection) -> Result<()> {
    conn.busy_timeout(BUSY_TIMEOUT)?;
    let mode: String = conn.query_row("PRAGMA journal_mode = WAL", [], |r| r.get(0))?;
    if !mode.eq_ignore_ascii_case("wal") && !mode.eq_ignore_ascii_case("memory") {
        return Err(StoreError::Invalid(format!(
            "could not switch the database to WAL mode (got '{mode}')"
        )));
    }
    conn.pragma_update(None, "synchronous", "FULL")?;
    conn.pragma_update(None, "foreign_keys", "ON")?;
    Ok(())
}

pub fn user_version(conn: &Connection) -> Result<usize> {
    let v: i64 = conn.query_row("PRAGMA user_version", [], |r| r.get(0))?;
    Ok(v.max(0) as usize)
}

/// What opening did.
#[derive(Debug, Clone, PartialEq)]
pub struct OpenReport {
    pub path: PathBuf,
    pub created: bool,
    pub from_version: usize,
    pub to_version: usize,
    /// The copy written before migrating, if any.
    pub backup: Option<PathBuf>,
}

/// Open (creating if needed) and migrate to the latest schema. An existing file that is behind
/// is copied to `<file>.pre-v<N>-<timestamp>.bak` before the first migration runs.
pub fn open(path: &Path) -> Result<(Connection, OpenReport)> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(|source| StoreError::Io {
                path: dir.display().to_string(),
                source,
            })?;
        }
    }
    let existed = path.exists()
        && std::fs::metadata(path)
            .map(|m| m.len() > 0)
            .unwrap_or(false);
    let mut conn = Connection::open(path)?;
    configure(&conn)?;
    let from_version = user_version(&conn)?;
    let known = latest_version();
    if from_version > known {
        return Err(StoreError::NewerSchema {
            path: path.display().to_string(),
            found: from_version,
            known,
        });
    }
    let mut backup = None;
    if from_version < known {
        if existed {
            let stamp = chrono::Utc::now().format("%Y%m%dT%H%M%S%.3fZ");
            let name = format!(
                "{}.pre-v{}-{stamp}.bak",
                path.file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "lab.sqlite".into()),
                from_version
            );
            let dest = path.with_file_name(name);
            backup_to(&conn, &dest)?;
            backup = Some(dest);
        }
        MIGRATIONS.to_latest(&mut conn)?;
    }
    let report = OpenReport {
        path: path.to_path_buf(),
        created: !existed,
        from_version,
        to_version: known,
        backup,
    };
    Ok((conn, report))
}

/// A consistent copy of the live database (SQLite's online backup), safe while others write.
pub fn backup_to(conn: &Connection, dest: &Path) -> Result<()> {
    if dest.exists() {
        return Err(StoreError::Invalid(format!(
            "{} already exists; choose a new backup path",
            dest.display()
        )));
    }
    conn.backup("main", dest, None::<fn(rusqlite::backup::Progress)>)?;
    Ok(())
}
