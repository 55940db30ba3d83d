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

/// How a command opens the lab.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OpenMode {
    /// `db init` (and the demo's own lab): create the file if needed, migrate it if behind.
    CreateOrUpgrade,
    /// An existing lab at this build's schema, read and written.
    Existing,
    /// An existing lab, read only: the file is opened read-only and nothing is migrated.
    ReadOnly,
}

/// A write refused by SQLite because the file is read-only, named.
pub(crate) fn name_read_only(e: StoreError, path: &Path) -> StoreError {
    match &e {
        StoreError::Sqlite(s)
            if matches!(
                s.sqlite_error_code(),
                Some(rusqlite::ErrorCode::ReadOnly) | Some(rusqlite::ErrorCode::CannotOpen)
            ) =>
        {
            StoreError::ReadOnly {
                path: path.display().to_string(),
            }
        }
        _ => e,
    }
}

fn not_a_lab(path: &Path, why: impl Into<String>) -> StoreError {
    StoreError::NotALab {
        path: path.display().to_string(),
        why: why.into(),
    }
}

/// The tables every tintlab lab has had since its first schema.
const LAB_TABLES: [&str; 3] = ["materials", "containers", "weighings"];

/// Whether the open file is a tintlab lab: Ok(true) a lab, Ok(false) an empty database; an
/// error for a file that is not SQLite or is another application's database.
fn identify(conn: &Connection, path: &Path) -> Result<bool> {
    let tables: Vec<String> = conn
        .prepare("SELECT name FROM sqlite_master WHERE type = 'table'")
        .and_then(|mut st| {
            st.query_map([], |r| r.get::<_, String>(0))?
                .collect::<rusqlite::Result<Vec<_>>>()
        })
        .map_err(|e| match e.sqlite_error_code() {
            Some(rusqlite::ErrorCode::NotADatabase) => {
                not_a_lab(path, "it is not an SQLite database file")
            }
            _ => StoreError::from(e),
        })?;
    if tables.is_empty() && user_version(conn)? == 0 {
        return Ok(false);
    }
    if LAB_TABLES.iter().all(|t| tables.iter().any(|n| n == t)) {
        Ok(true)
    } else {
        Err(not_a_lab(
            path,
            format!(
                "it is an SQLite database of another application, with {} table(s) and none of a lab's",
                tables.len()
            ),
        ))
    }
}

/// Open the lab at `db` as `mode` says.
pub fn open_with(db: &Path, mode: OpenMode) -> Result<(Connection, OpenReport)> {
    let path = crate::location::sqlite_file(db)?;
    match mode {
        OpenMode::CreateOrUpgrade => open_create(path),
        OpenMode::Existing | OpenMode::ReadOnly => open_lab(path, mode),
    }
}

fn open_lab(path: &Path, mode: OpenMode) -> Result<(Connection, OpenReport)> {
    use rusqlite::OpenFlags;
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(StoreError::NoLab {
                path: path.display().to_string(),
            })
        }
        Err(source) => {
            return Err(StoreError::Io {
                path: path.display().to_string(),
                source,
            })
        }
    };
    if !meta.is_file() {
        return Err(not_a_lab(path, "it is not a regular file"));
    }
    if meta.len() == 0 {
        return Err(not_a_lab(path, "it is an empty file"));
    }
    let flags = match mode {
        OpenMode::ReadOnly => OpenFlags::SQLITE_OPEN_READ_ONLY,
        _ => OpenFlags::SQLITE_OPEN_READ_WRITE,
    } | OpenFlags::SQLITE_OPEN_NO_MUTEX;
    let conn =
        Connection::open_with_flags(path, flags).map_err(|e| name_read_only(e.into(), path))?;
    conn.busy_timeout(BUSY_TIMEOUT)?;
    if !identify(&conn, path)? {
        return Err(not_a_lab(path, "it is an empty SQLite database"));
    }
    let found = user_version(&conn)?;
    let known = latest_version();
    if found > known {
        return Err(StoreError::NewerSchema {
            path: path.display().to_string(),
            found,
            known,
        });
    }
    if found < known {
        return Err(StoreError::Outdated {
            path: path.display().to_string(),
            found,
            latest: known,
        });
    }
    match mode {
        OpenMode::ReadOnly => conn.pragma_update(None, "foreign_keys", "ON")?,
        _ => configure(&conn).map_err(|e| name_read_only(e, path))?,
    }
    Ok((
        conn,
        OpenReport {
            path: path.to_path_buf(),
            created: false,
            from_version: found,
            to_version: known,
            backup: None,
        },
    ))
}

/// Open (creating if needed) and migrate to the latest schema. An existing file that is behind
/// is copied to `<file>.pre-v<N>-<timestamp>.bak` before the first migration runs; a file that
/// is not a lab (another application's SQLite database, or not SQLite) is refused untouched.
fn open_create(path: &Path) -> Result<(Connection, OpenReport)> {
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
    if path.exists() && !std::fs::metadata(path).is_ok_and(|m| m.is_file()) {
        return Err(not_a_lab(path, "it is not a regular file"));
    }
    let mut conn = Connection::open(path).map_err(|e| name_read_only(e.into(), path))?;
    conn.busy_timeout(BUSY_TIMEOUT)?;
    let is_lab = identify(&conn, path)?;
    let from_version = user_version(&conn)?;
    let known = latest_version();
    if from_version > known {
        return Err(StoreError::NewerSchema {
            path: path.display().to_string(),
            found: from_version,
            known,
        });
    }
    configure(&conn).map_err(|e| name_read_only(e, path))?;
    let mut backup = None;
    if from_version < known {
        if existed && is_lab {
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
        MIGRATIONS
            .to_latest(&mut conn)
            .map_err(|e| name_read_only(e.into(), path))?;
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
/// The copy is written to a temporary file beside `dest` and renamed into place when complete,
/// so a kill or a full disk never leaves a partial (or empty) backup; `dest` must not exist.
pub fn backup_to(conn: &Connection, dest: &Path) -> Result<()> {
    use tintlab_files::{write_output_via_path, Output, Overwrite};
    if std::fs::symlink_metadata(dest).is_ok() {
        return Err(StoreError::Invalid(format!(
            "{} already exists; choose a new backup path",
            dest.display()
        )));
    }
    write_output_via_path(&Output::new(dest, Overwrite::Refuse), |tmp| {
        conn.backup("main", tmp, None::<fn(rusqlite::backup::Progress)>)
            .map_err(StoreError::from)
    })
}
