//! tintlab-store: the lab's memory in one SQLite file. Materials and their lots, every physical
//! container (master batches, dilutions, base stock, final mixes, cured samples) with its mass,
//! its composition computed from what went in, and its lineage; the append-only log of confirmed
//! weighings; the planner's plans, the bench's progress through them and its decisions on
//! re-optimisation proposals; samples, measurements,
//! pigment sets and recipes as JSON in the shared formats, recipes with what they were computed
//! from (recipe records).
//!
//! Every write is one transaction (`BEGIN IMMEDIATE`, WAL, synchronous=FULL): a confirmed
//! weighing is on disk when [`Store::record_weighing`] returns, and two processes never lose each
//! other's updates. Masses are exact integer nanograms inside, grams at the API.

pub mod check;
pub mod csv_io;
pub mod domain;
pub mod error;
pub mod location;
pub mod mass;
pub mod open;
pub mod pigment_sets;
pub mod recipe_records;
pub mod replicas;

mod containers;
mod decisions;
mod materials;
mod plans;
mod records;
mod rows;
mod weighing;

use std::path::{Path, PathBuf};

use rusqlite::{Connection, Transaction, TransactionBehavior};

pub use check::{CheckReport, Problem};
pub use containers::LOT_SOURCE_PREFIX;
pub use csv_io::ImportSummary;
pub use decisions::{BenchDecision, DecisionId, DecisionKind, NewDecision};
pub use domain::*;
pub use error::{Result, StoreError};
pub use location::Location;
pub use open::{OpenMode, OpenReport, MIGRATIONS};
pub use pigment_sets::{PigmentSetId, PigmentSetInfo, StoredPigmentSet, TargetId};
pub use recipe_records::{NewRecipeRecord, RecipeId, RecipeMethod, RecipeRecord};
pub use replicas::{FittingSample, FittingSamples, NewReplica, Replica};

/// An open lab database.
pub struct Store {
    conn: Connection,
    path: PathBuf,
    report: OpenReport,
}

impl Store {
    /// Open or create the database at `path`, migrating it to the latest schema (with a backup
    /// first when an existing file is behind). Only `db init` and the demo do this; a file that
    /// is some other SQLite database is refused.
    pub fn open(path: impl AsRef<Path>) -> Result<Store> {
        Store::open_with(path, OpenMode::CreateOrUpgrade)
    }

    /// Open an existing lab, up to date, for reading and writing (never created or migrated).
    pub fn open_existing(path: impl AsRef<Path>) -> Result<Store> {
        Store::open_with(path, OpenMode::Existing)
    }

    /// Open an existing lab read-only: nothing in the file changes, not even its journal mode.
    pub fn open_read_only(path: impl AsRef<Path>) -> Result<Store> {
        Store::open_with(path, OpenMode::ReadOnly)
    }

    pub fn open_with(path: impl AsRef<Path>, mode: OpenMode) -> Result<Store> {
        let path = path.as_ref();
        let (conn, report) = open::open_with(path, mode)?;
        Ok(Store {
            conn,
            path: path.to_path_buf(),
            report,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// What opening did (created, migrated from which version, backup path).
    pub fn open_report(&self) -> &OpenReport {
        &self.report
    }

    pub fn schema_version(&self) -> Result<usize> {
        open::user_version(&self.conn)
    }

    /// A consistent copy of the database at `dest` (which must not exist), safe while others write.
    pub fn backup(&self, dest: impl AsRef<Path>) -> Result<()> {
        open::backup_to(&self.conn, dest.as_ref())
    }

    /// The raw connection, for tests and read-only tools.
    pub fn connection(&self) -> &Connection {
        &self.conn
    }

    /// Run `f` in one write transaction, taken at once (`BEGIN IMMEDIATE`) so that what `f` reads
    /// cannot change before it writes. Any error rolls everything back.
    fn write<T>(&mut self, f: impl FnOnce(&Transaction<'_>) -> Result<T>) -> Result<T> {
        let path = &self.path;
        let conn = &mut self.conn;
        let result = (|| {
            let tx = conn.transaction_with_behavior(TransactionBehavior::Immediate)?;
            let out = f(&tx)?;
            tx.commit()?;
            Ok(out)
        })();
        result.map_err(|e| open::name_read_only(e, path))
    }
}

pub(crate) fn now() -> chrono::DateTime<chrono::Utc> {
    chrono::Utc::now()
}

pub(crate) fn today() -> chrono::NaiveDate {
    chrono::Local::now().date_naive()
}
