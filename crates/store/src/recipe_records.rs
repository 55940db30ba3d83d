//! Recipes as lab records: a computed recipe stored with the target it was made for, the pigment
//! set and forward model it came from, the method, thickness and part mass, the settings that
//! changed it, its predicted appearance and its distance to the target; a corrected or varied
//! recipe names its parent. A stored name is refused, never overwritten; records are
//! append-only (schema version 4).

use std::collections::BTreeSet;

use rusqlite::{params, Connection, OptionalExtension};
use serde::{Deserialize, Serialize};

use crate::error::{Result, StoreError};
use crate::rows::clean_name;
use crate::Store;

pub type RecipeId = i64;

/// How a recorded recipe was computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RecipeMethod {
    /// Eq. 14 with the global pigment parameters (paper section 6.4).
    Global,
    /// The local refinement around the recipe (section 7, eqs. 15-17).
    Local,
    /// The next recipe from a measured replica (`recipe correct`).
    Correction,
    /// A variation chosen in the appearance editor (section 8).
    Variation,
}

impl RecipeMethod {
    pub fn as_str(self) -> &'static str {
        match self {
            RecipeMethod::Global => "global",
            RecipeMethod::Local => "local",
            RecipeMethod::Correction => "correction",
            RecipeMethod::Variation => "variation",
        }
    }
}

impl std::str::FromStr for RecipeMethod {
    type Err = StoreError;
    fn from_str(s: &str) -> Result<Self> {
        Ok(match s {
            "global" => RecipeMethod::Global,
            "local" => RecipeMethod::Local,
            "correction" => RecipeMethod::Correction,
            "variation" => RecipeMethod::Variation,
            other => {
                return Err(StoreError::Invalid(format!(
                    "unknown recipe method '{other}' (global, local, correction, variation)"
                )))
            }
        })
    }
}

/// A recipe to record. `recipe` is the Recipe JSON (`name`, `thickness_mm`, `fractions`: mass
/// fractions of the cured part); its name is the record's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NewRecipeRecord {
    pub recipe: serde_json::Value,
    /// The stored target it was computed for.
    pub target: String,
    /// The stored pigment set it was computed with.
    pub pigment_set: String,
    /// The stored recipe it was corrected or varied from.
    pub parent: Option<String>,
    pub method: RecipeMethod,
    /// The forward model's profile shape (`qd` or `mc`).
    pub profile_model: String,
    /// `None`: a semi-infinite part.
    pub thickness_mm: Option<f64>,
    /// Cured mass of one part, g.
    pub part_mass_g: Option<f64>,
    /// Eq. 14's distance to the target at the recipe.
    pub distance: f64,
    /// The predicted appearance (per band reflectance and mean free path, CIELab).
    pub prediction: serde_json::Value,
    /// The options that changed the result.
    pub settings: serde_json::Value,
}

/// A stored recipe record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecipeRecord {
    pub id: RecipeId,
    pub name: String,
    pub target: String,
    pub pigment_set: String,
    pub parent: Option<String>,
    pub method: RecipeMethod,
    pub profile_model: String,
    pub thickness_mm: Option<f64>,
    pub part_mass_g: Option<f64>,
    pub distance: f64,
    pub prediction: serde_json::Value,
    pub settings: serde_json::Value,
    /// The Recipe JSON as stored (what `plan`, `sheet` and `edit` take).
    pub recipe: serde_json::Value,
    pub created: chrono::DateTime<chrono::Utc>,
}

impl Store {
    /// Record a computed recipe. Refused, with nothing written: a name already stored (as a
    /// record or a plain recipe), an unknown target, pigment set or parent, a fraction of a
    /// pigment the set does not have, or a thickness, mass or distance that is not a number > 0
    /// (>= 0 for the distance).
    pub fn save_recipe_record(&mut self, r: &NewRecipeRecord) -> Result<RecipeId> {
        let name = r
            .recipe
            .get("name")
            .and_then(|n| n.as_str())
            .ok_or_else(|| StoreError::Invalid("the recipe JSON needs a \"name\"".into()))?;
        let name = clean_name("a recipe name", name)?;
        for (what, v) in [("thickness", r.thickness_mm), ("part mass", r.part_mass_g)] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0) {
                    return Err(StoreError::Invalid(format!(
                        "the recipe's {what} is {v}; it must be a number > 0"
                    )));
                }
            }
        }
        if !(r.distance.is_finite() && r.distance >= 0.0) {
            return Err(StoreError::Invalid(format!(
                "the recipe's distance is {}; it must be a number >= 0",
                r.distance
            )));
        }
        let recipe_json = serde_json::to_string(&r.recipe)?;
        let prediction = serde_json::to_string(&r.prediction)?;
        let settings = serde_json::to_string(&r.settings)?;
        self.write(|tx| {
            if recipe_exists(tx, &name)? {
                return Err(StoreError::Invalid(format!(
                    "the lab already has a recipe named '{name}'; a stored recipe is never overwritten: choose another name"
                )));
            }
            let target_id: i64 = tx
                .query_row("SELECT id FROM targets WHERE name = ?1", [&r.target], |x| {
                    x.get(0)
                })
                .optional()?
                .ok_or_else(|| {
                    StoreError::Invalid(format!(
                        "the lab has no target named '{}'; import it first (`tintlab measure import ... --db LAB --target`, or the app's Measurements screen)",
                        r.target
                    ))
                })?;
            let (set_id, set_json): (i64, String) = tx
                .query_row(
                    "SELECT id, pigment_set_json FROM pigment_sets WHERE name = ?1",
                    [&r.pigment_set],
                    |x| Ok((x.get(0)?, x.get(1)?)),
                )
                .optional()?
                .ok_or_else(|| {
                    StoreError::Invalid(format!(
                        "the lab has no pigment set named '{}'; a recipe is recorded with one of the lab's pigment sets",
                        r.pigment_set
                    ))
                })?;
            let lacking = lacking_pigments(&r.recipe, &set_json)?;
            if !lacking.is_empty() {
                return Err(StoreError::Invalid(format!(
                    "recipe '{name}' uses {} that the lab's pigment set '{}' does not have; compute it with that set",
                    lacking.join(", "),
                    r.pigment_set
                )));
            }
            let parent_id = match &r.parent {
                None => None,
                Some(p) => Some(recipe_id(tx, p)?.ok_or_else(|| {
                    StoreError::Invalid(format!("the lab has no recipe named '{p}' to derive '{name}' from"))
                })?),
            };
            tx.execute(
                "INSERT INTO recipes (name, recipe_json, created) VALUES (?1, ?2, ?3)",
                params![name, recipe_json, crate::now()],
            )?;
            let id = tx.last_insert_rowid();
            tx.execute(
                "INSERT INTO recipe_records (recipe_id, target_id, pigment_set_id, parent_id, method,
                    profile_model, thickness_mm, part_mass_g, distance, prediction_json, settings_json, created)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12)",
                params![
                    id,
                    target_id,
                    set_id,
                    parent_id,
                    r.method.as_str(),
                    r.profile_model,
                    r.thickness_mm,
                    r.part_mass_g,
                    r.distance,
                    prediction,
                    settings,
                    crate::now()
                ],
            )?;
            Ok(id)
        })
    }

    /// Every recipe record, oldest first.
    pub fn recipe_records(&self) -> Result<Vec<RecipeRecord>> {
        records_where(&self.conn, "1 = 1", [])
    }

    /// The records computed for target `target`, oldest first.
    pub fn recipe_records_of(&self, target: &str) -> Result<Vec<RecipeRecord>> {
        records_where(&self.conn, "t.name = ?1", [target])
    }

    /// The record of recipe `name`; `None` when the lab has no recipe record of that name.
    pub fn recipe_record(&self, name: &str) -> Result<Option<RecipeRecord>> {
        Ok(records_where(&self.conn, "r.name = ?1", [name])?
            .into_iter()
            .next())
    }

    /// The names of every stored recipe (records and plain recipes), sorted.
    pub fn recipe_names(&self) -> Result<Vec<String>> {
        let mut st = self
            .conn
            .prepare("SELECT name FROM recipes ORDER BY name")?;
        let rows = st.query_map([], |r| r.get::<_, String>(0))?;
        Ok(rows.collect::<rusqlite::Result<Vec<_>>>()?)
    }

    /// `base` if no recipe has that name, else the first free `base v2`, `base v3`, ...: how the
    /// app versions a name instead of overwriting.
    pub fn free_recipe_name(&self, base: &str) -> Result<String> {
        let base = clean_name("a recipe name", base)?;
        if !recipe_exists(&self.conn, &base)? {
            return Ok(base);
        }
        for k in 2.. {
            let candidate = format!("{base} v{k}");
            if !recipe_exists(&self.conn, &candidate)? {
                return Ok(candidate);
            }
        }
        unreachable!("an unbounded range ends only by returning")
    }
}

impl Store {
    /// The plan steps whose weighings made the container `label` or any of its ancestors (its
    /// lineage), oldest weighing first, each once: where a cured sample poured from a plan's
    /// final mix came from.
    pub fn plan_steps_behind(&self, label: &str) -> Result<Vec<(crate::PlanId, String)>> {
        let row = crate::rows::require_container(&self.conn, label)?;
        let mut st = self.conn.prepare(
            "WITH RECURSIVE anc(id) AS (
                 SELECT ?1
                 UNION
                 SELECT l.parent_container_id FROM lineage l JOIN anc ON l.child_id = anc.id
                 WHERE l.parent_container_id IS NOT NULL)
             SELECT w.plan_id, w.step_id, MIN(w.id) AS first FROM weighings w JOIN anc ON w.target_container_id = anc.id
             WHERE w.plan_id IS NOT NULL AND w.step_id IS NOT NULL
             GROUP BY w.plan_id, w.step_id ORDER BY first",
        )?;
        let rows = st.query_map([row.id], |r| Ok((r.get(0)?, r.get(1)?)))?;
        Ok(rows.collect::<rusqlite::Result<Vec<_>>>()?)
    }
}

/// Whether a recipe called `name` is stored and is a record (which `save_recipe` must not
/// overwrite).
pub(crate) fn is_record(conn: &Connection, name: &str) -> Result<bool> {
    Ok(conn
        .query_row(
            "SELECT 1 FROM recipe_records x JOIN recipes r ON r.id = x.recipe_id WHERE r.name = ?1",
            [name],
            |r| r.get::<_, i64>(0),
        )
        .optional()?
        .is_some())
}

fn recipe_exists(conn: &Connection, name: &str) -> Result<bool> {
    Ok(recipe_id(conn, name)?.is_some())
}

fn recipe_id(conn: &Connection, name: &str) -> Result<Option<RecipeId>> {
    Ok(conn
        .query_row("SELECT id FROM recipes WHERE name = ?1", [name], |r| {
            r.get(0)
        })
        .optional()?)
}

/// The pigments with a fraction > 0 in `recipe` that the pigment set JSON does not list.
fn lacking_pigments(recipe: &serde_json::Value, set_json: &str) -> Result<Vec<String>> {
    let set: serde_json::Value = serde_json::from_str(set_json)?;
    let known: BTreeSet<&str> = set
        .get("pigments")
        .and_then(|p| p.as_object())
        .map(|m| m.keys().map(String::as_str).collect())
        .unwrap_or_default();
    let fractions = recipe
        .get("fractions")
        .and_then(|f| f.as_object())
        .ok_or_else(|| StoreError::Invalid("the recipe JSON needs \"fractions\"".into()))?;
    let mut out = Vec::new();
    for (p, f) in fractions {
        let f = f.as_f64().ok_or_else(|| {
            StoreError::Invalid(format!("the recipe's fraction of {p} is not a number"))
        })?;
        if !(f.is_finite() && f >= 0.0) {
            return Err(StoreError::Invalid(format!(
                "the recipe's fraction of {p} is {f}; fractions are mass fractions >= 0"
            )));
        }
        if f > 0.0 && !known.contains(p.as_str()) {
            out.push(p.clone());
        }
    }
    Ok(out)
}

fn records_where<P: rusqlite::Params>(
    conn: &Connection,
    filter: &str,
    args: P,
) -> Result<Vec<RecipeRecord>> {
    let sql = format!(
        "SELECT r.id, r.name, t.name, s.name, p.name, x.method, x.profile_model, x.thickness_mm,
                x.part_mass_g, x.distance, x.prediction_json, x.settings_json, r.recipe_json, x.created
         FROM recipe_records x
         JOIN recipes r ON r.id = x.recipe_id
         JOIN targets t ON t.id = x.target_id
         JOIN pigment_sets s ON s.id = x.pigment_set_id
         LEFT JOIN recipes p ON p.id = x.parent_id
         WHERE {filter} ORDER BY r.id"
    );
    let mut st = conn.prepare(&sql)?;
    type Row = (
        RecipeId,
        String,
        String,
        String,
        Option<String>,
        String,
        String,
        Option<f64>,
        Option<f64>,
        f64,
        String,
        String,
        String,
        chrono::DateTime<chrono::Utc>,
    );
    let rows = st.query_map(args, |r| {
        Ok::<Row, rusqlite::Error>((
            r.get(0)?,
            r.get(1)?,
            r.get(2)?,
            r.get(3)?,
            r.get(4)?,
            r.get(5)?,
            r.get(6)?,
            r.get(7)?,
            r.get(8)?,
            r.get(9)?,
            r.get(10)?,
            r.get(11)?,
            r.get(12)?,
            r.get(13)?,
        ))
    })?;
    rows.map(|row| {
        let (
            id,
            name,
            target,
            pigment_set,
            parent,
            method,
            profile_model,
            thickness_mm,
            part_mass_g,
            distance,
            prediction,
            settings,
            recipe,
            created,
        ) = row?;
        Ok(RecipeRecord {
            id,
            name,
            target,
            pigment_set,
            parent,
            method: method.parse()?,
            profile_model,
            thickness_mm,
            part_mass_g,
            distance,
            prediction: serde_json::from_str(&prediction)?,
            settings: serde_json::from_str(&settings)?,
            recipe: serde_json::from_str(&recipe)?,
            created,
        })
    })
    .collect()
}
