//! Listing the lab's stored pigment sets and choosing one: by name, or the newest when no name is
//! given (what `--db LAB` means for commands that need a pigment set). Targets are listed here
//! too, for commands that take a target by name.

use rusqlite::OptionalExtension;
use serde::{Deserialize, Serialize};

use crate::error::{Result, StoreError};
use crate::Store;

pub type PigmentSetId = i64;
pub type TargetId = i64;

/// A stored pigment set without its coefficients.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PigmentSetInfo {
    pub id: PigmentSetId,
    pub name: String,
    /// Where it came from (a fit of which database, a paper), as saved.
    pub provenance: Option<String>,
    pub created: chrono::DateTime<chrono::Utc>,
}

/// A stored pigment set with its JSON (the shared pigment-set format).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StoredPigmentSet {
    pub info: PigmentSetInfo,
    pub set: serde_json::Value,
}

impl Store {
    /// Every stored pigment set, newest first (by the time it was first stored, then by id).
    pub fn pigment_sets(&self) -> Result<Vec<PigmentSetInfo>> {
        let mut st = self.conn.prepare(
            "SELECT id, name, provenance, created FROM pigment_sets ORDER BY created DESC, id DESC",
        )?;
        let rows = st.query_map([], |r| {
            Ok(PigmentSetInfo {
                id: r.get(0)?,
                name: r.get(1)?,
                provenance: r.get(2)?,
                created: r.get(3)?,
            })
        })?;
        Ok(rows.collect::<rusqlite::Result<Vec<_>>>()?)
    }

    /// The pigment set named `name`, or the newest stored one when `name` is `None`. The error
    /// says which sets exist (or that there are none, and how to get one).
    pub fn choose_pigment_set(&self, name: Option<&str>) -> Result<StoredPigmentSet> {
        let all = self.pigment_sets()?;
        let info = match name {
            Some(n) => all.iter().find(|i| i.name == n).cloned().ok_or_else(|| {
                if all.is_empty() {
                    no_sets(self)
                } else {
                    StoreError::Invalid(format!(
                        "the lab has no pigment set named '{n}'; stored sets (newest first): {}",
                        all.iter()
                            .map(|i| format!("'{}'", i.name))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ))
                }
            })?,
            None => all.first().cloned().ok_or_else(|| no_sets(self))?,
        };
        let set = self.pigment_set_json_by_id(info.id)?;
        Ok(StoredPigmentSet { info, set })
    }

    pub(crate) fn pigment_set_json_by_id(&self, id: PigmentSetId) -> Result<serde_json::Value> {
        let json: String = self.conn.query_row(
            "SELECT pigment_set_json FROM pigment_sets WHERE id = ?1",
            [id],
            |r| r.get(0),
        )?;
        Ok(serde_json::from_str(&json)?)
    }

    /// The id of the pigment set named `name`, if stored.
    pub fn pigment_set_id(&self, name: &str) -> Result<Option<PigmentSetId>> {
        Ok(self
            .conn
            .query_row("SELECT id FROM pigment_sets WHERE name = ?1", [name], |r| {
                r.get(0)
            })
            .optional()?)
    }

    /// The names of the stored targets, sorted.
    pub fn target_names(&self) -> Result<Vec<String>> {
        let mut st = self
            .conn
            .prepare("SELECT name FROM targets ORDER BY name")?;
        let rows = st.query_map([], |r| r.get::<_, String>(0))?;
        Ok(rows.collect::<rusqlite::Result<Vec<_>>>()?)
    }

    /// The id of the target named `name`, if stored.
    pub fn target_id(&self, name: &str) -> Result<Option<TargetId>> {
        Ok(self
            .conn
            .query_row("SELECT id FROM targets WHERE name = ?1", [name], |r| {
                r.get(0)
            })
            .optional()?)
    }
}

fn no_sets(store: &Store) -> StoreError {
    StoreError::Invalid(format!(
        "the lab database {} has no pigment sets yet; fit one (`tintlab pigments fit DATABASE --out SET.json`) and pass it with --pigments SET.json, or store one in the lab (the Pigments screen of the app)",
        store.path().display()
    ))
}
