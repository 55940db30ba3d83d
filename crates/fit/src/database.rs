//! The measurement database (paper section 6.1): samples of known composition, each with its
//! Measurement, grouped into dilution sets (`"white"`: white only; `"<pigment>"`: that pigment
//! with a little white; anything else: a mixture used only in joint refinement).
//!
//! File format (`tintlab-database`, version 1):
//! `{"format": "tintlab-database", "format_version": 1, "name": ..., "samples": [{"name": ...,
//!   "set": "white", "fractions": {"white": 0.001}, "measurement": {Measurement JSON}}, ...],
//!   "truth": {pigment set, optional: the ground truth of a synthetic database}, "notes": [...]}`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use serde::Serialize;
use tintlab_measure::Measurement;
use tintlab_model::PigmentSet;

use crate::error::{FitError, Result};

pub const FORMAT_NAME: &str = "tintlab-database";
pub const FORMAT_VERSION: u32 = 1;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DatabaseSample {
    pub name: String,
    /// The dilution set the sample belongs to.
    pub set: String,
    /// Mass fractions of the pigments (base = the rest).
    pub fractions: BTreeMap<String, f64>,
    pub measurement: Measurement,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Database {
    pub format: String,
    pub format_version: u32,
    pub name: String,
    pub samples: Vec<DatabaseSample>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub truth: Option<PigmentSet>,
    #[serde(default)]
    pub notes: Vec<String>,
}

#[derive(serde::Deserialize)]
struct RawSample {
    name: String,
    set: String,
    fractions: BTreeMap<String, f64>,
    measurement: serde_json::Value,
}

#[derive(serde::Deserialize)]
struct RawDatabase {
    format: String,
    format_version: u32,
    name: String,
    samples: Vec<RawSample>,
    #[serde(default)]
    truth: Option<PigmentSet>,
    #[serde(default)]
    notes: Vec<String>,
}

impl Database {
    pub fn new(name: &str, samples: Vec<DatabaseSample>) -> Database {
        Database {
            format: FORMAT_NAME.into(),
            format_version: FORMAT_VERSION,
            name: name.into(),
            samples,
            truth: None,
            notes: Vec::new(),
        }
    }

    pub fn read(path: &Path) -> Result<Database> {
        let text = std::fs::read_to_string(path).map_err(|e| FitError::File {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_json_str(&text)
            .map_err(|e| FitError::Invalid(format!("{}: {e}", path.display())))
    }

    pub fn from_json_str(text: &str) -> Result<Database> {
        let raw: RawDatabase = serde_json::from_str(text)
            .map_err(|e| FitError::Invalid(format!("not a tintlab database file: {e}")))?;
        if raw.format != FORMAT_NAME {
            return Err(FitError::Invalid(format!(
                "format is '{}', expected '{FORMAT_NAME}'",
                raw.format
            )));
        }
        if raw.format_version == 0 || raw.format_version > FORMAT_VERSION {
            return Err(FitError::Invalid(format!("database format_version {} is not supported (this tintlab reads 1 to {FORMAT_VERSION})", raw.format_version)));
        }
        let mut samples = Vec::with_capacity(raw.samples.len());
        for s in raw.samples {
            let m = Measurement::from_json_str(&s.measurement.to_string())
                .map_err(|e| FitError::Invalid(format!("sample '{}': {e}", s.name)))?;
            samples.push(DatabaseSample {
                name: s.name,
                set: s.set,
                fractions: s.fractions,
                measurement: m,
            });
        }
        let db = Database {
            format: raw.format,
            format_version: raw.format_version,
            name: raw.name,
            samples,
            truth: raw.truth,
            notes: raw.notes,
        };
        db.validate()?;
        Ok(db)
    }

    pub fn write(&self, path: &Path) -> Result<()> {
        let text = self.to_json()?;
        std::fs::write(path, text).map_err(|e| FitError::File {
            path: path.display().to_string(),
            message: e.to_string(),
        })
    }

    /// Validate, then the file's text (one JSON document and a newline), for writers that put
    /// it somewhere themselves (the CLI's atomic `--out`).
    pub fn to_json(&self) -> Result<String> {
        self.validate()?;
        let text = serde_json::to_string(self).map_err(|e| FitError::Invalid(e.to_string()))?;
        Ok(text + "\n")
    }

    /// Every pigment named in any sample (sorted; never `base`).
    pub fn pigment_names(&self) -> Vec<String> {
        let s: BTreeSet<&String> = self
            .samples
            .iter()
            .flat_map(|s| s.fractions.keys())
            .collect();
        s.into_iter().cloned().collect()
    }

    pub fn validate(&self) -> Result<()> {
        if self.samples.is_empty() {
            return Err(FitError::Invalid("the database has no samples".into()));
        }
        let mut names = BTreeSet::new();
        for s in &self.samples {
            if !names.insert(&s.name) {
                return Err(FitError::Invalid(format!(
                    "two samples are named '{}'; sample names must be unique",
                    s.name
                )));
            }
            s.measurement
                .validate()
                .map_err(|e| FitError::Invalid(format!("sample '{}': {e}", s.name)))?;
            let mut total = 0.0;
            for (p, &f) in &s.fractions {
                if p == PigmentSet::BASE {
                    return Err(FitError::Invalid(format!(
                        "sample '{}' lists 'base': the base is the remainder, leave it out",
                        s.name
                    )));
                }
                if !(f.is_finite() && f >= 0.0) {
                    return Err(FitError::Invalid(format!(
                        "sample '{}': fraction of {p} is {f}; mass fractions must be >= 0",
                        s.name
                    )));
                }
                total += f;
            }
            if total >= 1.0 {
                return Err(FitError::Invalid(format!(
                    "sample '{}': pigment fractions sum to {total} (mass fractions, 0.002 = 0.2 %)",
                    s.name
                )));
            }
        }
        Ok(())
    }
}
