//! The fitting side's records, kept as JSON in the shared formats: samples (a cured container
//! with its thickness, recipe and dilution set), their measurements, targets, pigment sets with
//! provenance, and recipes.

use rusqlite::{params, OptionalExtension};

use crate::domain::ContainerKind;
use crate::error::{Result, StoreError};
use crate::rows::{clean_name, require_container};
use crate::Store;

impl Store {
    /// Describe a cured sample container: its thickness, the recipe it was made to, and the
    /// dilution set (measurement database) it belongs to.
    pub fn set_sample(
        &mut self,
        label: &str,
        thickness_mm: Option<f64>,
        recipe: Option<&serde_json::Value>,
        dilution_set: Option<&str>,
    ) -> Result<()> {
        if let Some(t) = thickness_mm {
            if !t.is_finite() || t <= 0.0 {
                return Err(StoreError::Invalid(format!(
                    "thickness {t} mm is not valid; give a thickness > 0 mm"
                )));
            }
        }
        let recipe = recipe.map(serde_json::to_string).transpose()?;
        self.write(|tx| {
            let row = require_container(tx, label)?;
            if row.kind != ContainerKind::CuredSample {
                return Err(StoreError::KindMismatch { label: row.label, expected: "cured_sample".into(), actual: row.kind.to_string() });
            }
            tx.execute(
                "INSERT INTO samples (container_id, thickness_mm, recipe_json, dilution_set) VALUES (?1, ?2, ?3, ?4)
                 ON CONFLICT (container_id) DO UPDATE SET thickness_mm = excluded.thickness_mm,
                    recipe_json = excluded.recipe_json, dilution_set = excluded.dilution_set",
                params![row.id, thickness_mm, recipe, dilution_set],
            )?;
            Ok(())
        })
    }

    /// Attach a measurement (the Measurement JSON) to a sample; returns its id.
    pub fn add_measurement(
        &mut self,
        sample_label: &str,
        measurement: &serde_json::Value,
    ) -> Result<i64> {
        let name = measurement
            .get("name")
            .and_then(|n| n.as_str())
            .unwrap_or(sample_label)
            .to_string();
        let json = serde_json::to_string(measurement)?;
        self.write(|tx| {
            let row = require_container(tx, sample_label)?;
            let is_sample: Option<i64> =
                tx.query_row("SELECT container_id FROM samples WHERE container_id = ?1", [row.id], |r| r.get(0)).optional()?;
            if is_sample.is_none() {
                return Err(StoreError::Invalid(format!("'{sample_label}' is not described as a sample yet; set its thickness and recipe first")));
            }
            tx.execute(
                "INSERT INTO measurements (sample_id, name, measurement_json, created) VALUES (?1, ?2, ?3, ?4)",
                params![row.id, name, json, crate::now()],
            )?;
            Ok(tx.last_insert_rowid())
        })
    }

    /// Measurements of the samples in a dilution set (the pigment fit's database).
    pub fn measurements_in_set(&self, dilution_set: &str) -> Result<Vec<serde_json::Value>> {
        let mut st = self.conn.prepare(
            "SELECT m.measurement_json FROM measurements m JOIN samples s ON s.container_id = m.sample_id
             WHERE s.dilution_set = ?1 ORDER BY m.id",
        )?;
        let rows = st.query_map([dilution_set], |r| r.get::<_, String>(0))?;
        rows.map(|j| Ok(serde_json::from_str(&j?)?)).collect()
    }

    pub fn save_target(&mut self, measurement: &serde_json::Value) -> Result<()> {
        self.save_named("targets", "measurement_json", None, measurement)
    }

    /// Store a pigment set (the pigment set JSON) with where it came from (a fit, a paper).
    pub fn save_pigment_set(&mut self, set: &serde_json::Value, provenance: &str) -> Result<()> {
        self.save_named("pigment_sets", "pigment_set_json", Some(provenance), set)
    }

    /// Store a plain recipe (the Recipe JSON), replacing one of the same name, unless that one
    /// is a lab record ([`Store::save_recipe_record`]), which is never overwritten.
    pub fn save_recipe(&mut self, recipe: &serde_json::Value) -> Result<()> {
        if let Some(name) = recipe.get("name").and_then(|n| n.as_str()) {
            if crate::recipe_records::is_record(&self.conn, name)? {
                return Err(StoreError::Invalid(format!(
                    "recipe '{name}' is a lab record and is never overwritten; store this one under another name"
                )));
            }
        }
        self.save_named("recipes", "recipe_json", None, recipe)
    }

    pub fn target(&self, name: &str) -> Result<serde_json::Value> {
        self.load_named("targets", "measurement_json", name)
    }
    pub fn pigment_set(&self, name: &str) -> Result<serde_json::Value> {
        self.load_named("pigment_sets", "pigment_set_json", name)
    }
    pub fn recipe(&self, name: &str) -> Result<serde_json::Value> {
        self.load_named("recipes", "recipe_json", name)
    }

    fn save_named(
        &mut self,
        table: &str,
        column: &str,
        provenance: Option<&str>,
        value: &serde_json::Value,
    ) -> Result<()> {
        let name = value
            .get("name")
            .and_then(|n| n.as_str())
            .ok_or_else(|| StoreError::Invalid(format!("the JSON for {table} needs a \"name\"")))?;
        let name = clean_name("the name", name)?;
        let json = serde_json::to_string(value)?;
        self.write(|tx| {
            let sql = format!(
                "INSERT INTO {table} (name, {column}, created{}) VALUES (?1, ?2, ?3{})
                 ON CONFLICT (name) DO UPDATE SET {column} = excluded.{column}{}",
                if provenance.is_some() {
                    ", provenance"
                } else {
                    ""
                },
                if provenance.is_some() { ", ?4" } else { "" },
                if provenance.is_some() {
                    ", provenance = excluded.provenance"
                } else {
                    ""
                },
            );
            match provenance {
                Some(p) => tx.execute(&sql, params![name, json, crate::now(), p])?,
                None => tx.execute(&sql, params![name, json, crate::now()])?,
            };
            Ok(())
        })
    }

    fn load_named(&self, table: &str, column: &str, name: &str) -> Result<serde_json::Value> {
        let json: Option<String> = self
            .conn
            .query_row(
                &format!("SELECT {column} FROM {table} WHERE name = ?1"),
                [name],
                |r| r.get(0),
            )
            .optional()?;
        let json =
            json.ok_or_else(|| StoreError::Invalid(format!("no entry named '{name}' in {table}")))?;
        Ok(serde_json::from_str(&json)?)
    }
}
