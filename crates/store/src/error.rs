//! The store's typed errors. Each message says what was wrong and what to do about it; the CLI
//! shows them as they are.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum StoreError {
    #[error("no container labelled '{0}'; `tintlab stock list` shows the labels")]
    UnknownContainer(String),
    #[error(
        "no container labelled '{0}', and the weighing gave no new-container spec to create it"
    )]
    UnknownTarget(String),
    #[error("no material named '{0}'; add it first with `tintlab stock add material`")]
    UnknownMaterial(String),
    #[error("no lot '{lot_number}' of material '{material}'; receive it first with `tintlab stock add lot`")]
    UnknownLot {
        material: String,
        lot_number: String,
    },
    #[error("no plan with id {0}")]
    UnknownPlan(i64),
    #[error("no weighing with id {0}")]
    UnknownWeighing(i64),
    #[error("{what} is {value} g; it must be a finite number of grams {rule}")]
    InvalidMass {
        what: &'static str,
        value: f64,
        rule: &'static str,
    },
    #[error(
        "container '{label}' holds {available_g:.4} g; cannot take {requested_g:.4} g from it"
    )]
    InsufficientMass {
        label: String,
        requested_g: f64,
        available_g: f64,
    },
    #[error("container '{label}' now holds {current_g:.6} g, not the {seen_g:.6} g this weighing was based on (it changed since it was read, perhaps by another tintlab); re-read it and weigh again")]
    StaleMass {
        label: String,
        seen_g: f64,
        current_g: f64,
    },
    #[error(
        "container '{label}' is {state}; only open containers can be weighed into or taken from"
    )]
    NotOpen { label: String, state: String },
    #[error("a container labelled '{0}' already exists; choose another label")]
    LabelTaken(String),
    #[error("container '{label}' is a {actual}, not a {expected}")]
    KindMismatch {
        label: String,
        expected: String,
        actual: String,
    },
    #[error("invalid composition: {0}")]
    Composition(String),
    #[error("{0}")]
    Invalid(String),
    #[error("weighing {id} was already corrected by weighing {by}; correct {by} instead")]
    AlreadyCorrected { id: i64, by: i64 },
    #[error("the database {path} has schema version {found}, newer than this tintlab knows ({known}); use a newer tintlab")]
    NewerSchema {
        path: String,
        found: usize,
        known: usize,
    },
    #[error(
        "the database is locked by another tintlab process (waited {waited_ms} ms); try again"
    )]
    Busy { waited_ms: u64 },
    #[error("{path}: {message}")]
    Csv { path: String, message: String },
    #[error("cannot write {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("--db {location}: this build stores labs in SQLite files only, and {scheme}:// names a database server (PostgreSQL is not available yet); give the path of a lab file, e.g. --db lab.sqlite")]
    UnsupportedLocation { location: String, scheme: String },
    #[error("no lab database at {path}; create it with `tintlab db init` (or choose another with --db PATH)")]
    NoLab { path: String },
    #[error("{path} is not a tintlab lab ({why}); give the path of a lab, or create a new one with `tintlab --db NEW.sqlite db init`")]
    NotALab { path: String, why: String },
    #[error("the lab {path} has schema version {found}, older than this tintlab's {latest}; upgrade it with `tintlab --db {path} db init` (a backup is written first)")]
    Outdated {
        path: String,
        found: usize,
        latest: usize,
    },
    #[error("cannot write to the lab {path}: the file or its folder is read-only; fix the permissions, or use a command that only reads")]
    ReadOnly { path: String },
    #[error(transparent)]
    Files(#[from] tintlab_files::FileError),
    #[error("stored JSON is unreadable: {0}")]
    Json(#[from] serde_json::Error),
    #[error("database error: {0}")]
    Sqlite(rusqlite::Error),
    #[error("migration failed: {0}")]
    Migration(#[from] rusqlite_migration::Error),
}

impl From<rusqlite::Error> for StoreError {
    fn from(e: rusqlite::Error) -> Self {
        if e.sqlite_error_code() == Some(rusqlite::ErrorCode::DatabaseBusy) {
            return StoreError::Busy {
                waited_ms: crate::open::BUSY_TIMEOUT.as_millis() as u64,
            };
        }
        StoreError::Sqlite(e)
    }
}

impl From<rusqlite::types::FromSqlError> for StoreError {
    fn from(e: rusqlite::types::FromSqlError) -> Self {
        StoreError::Sqlite(rusqlite::Error::FromSqlConversionFailure(
            0,
            rusqlite::types::Type::Text,
            Box::new(e),
        ))
    }
}

pub type Result<T, E = StoreError> = std::result::Result<T, E>;
