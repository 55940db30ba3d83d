//! Replicas: cured samples made to reproduce a stored target. A replica's record links
//! the sample to its target, the recipe it was made to, the plan the bench followed and the
//! pigment set the recipe came from; the weighings that made it are found through the lineage.
//!
//! Its *as-made* composition is computed from what the recorded weighings moved into the sample
//! (the ledger's per-material split of every weighing, which follows the dilution lineage
//! exactly: 5 g of a 1 % dilution carries 0.05 g of pigment), never from the planned recipe. The
//! fractions are mass fractions of the final part (base and catalyst included in the total).
//!
//! Every measured sample (replicas and dilution samples alike) is offered to the fitting side by
//! [`Store::fitting_samples`], so a replica joins the fitting database as soon as it is measured.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use chrono::{DateTime, Utc};
use rusqlite::{params, Connection, OptionalExtension};
use serde::{Deserialize, Serialize};

use crate::domain::*;
use crate::error::{Result, StoreError};
use crate::mass::ng_to_g;
use crate::pigment_sets::PigmentSetId;
use crate::rows::require_container;
use crate::Store;

/// What to record about a new replica.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NewReplica {
    /// Label of the cured-sample container (its weighings must be recorded already).
    pub sample: String,
    /// Name of the stored target it reproduces.
    pub target: String,
    /// The recipe as proposed: a Recipe JSON with `"fractions"` (mass fractions of the part).
    pub recipe: serde_json::Value,
    /// The stored recipe it was made to, if it was stored by name.
    pub recipe_name: Option<String>,
    /// The plan the bench followed; the sample's lineage must contain one of its weighings.
    pub plan_id: Option<PlanId>,
    /// The stored pigment set the recipe was computed with.
    pub pigment_set: Option<String>,
    /// The sample's thickness, mm (`None`: semi-infinite / as measured).
    pub thickness_mm: Option<f64>,
}

/// A stored replica with what the lab knows about it now.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Replica {
    pub sample: String,
    pub target: String,
    pub recipe: serde_json::Value,
    pub recipe_name: Option<String>,
    pub plan_id: Option<PlanId>,
    pub pigment_set: Option<String>,
    pub pigment_set_id: Option<PigmentSetId>,
    pub thickness_mm: Option<f64>,
    pub created: DateTime<Utc>,
    /// Pigment mass fractions of the part as made (from the weighings), zeros left out.
    pub as_made: BTreeMap<String, f64>,
    /// Every material's mass fraction as made (base and catalyst too); sums to 1.
    pub as_made_all: BTreeMap<String, f64>,
    /// Mass the weighings put into the sample, g.
    pub made_mass_g: f64,
    /// The weighings that made it: into the sample and, before it drew from them, into its
    /// ancestors; oldest first (corrections included).
    pub weighings: Vec<WeighingId>,
    /// The newest measurement of the sample, if any.
    pub measurement: Option<serde_json::Value>,
    pub measurements: usize,
}

/// One measured sample for the fitting database.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FittingSample {
    pub label: String,
    /// The dilution set the sample belongs to, `replica` for replicas, `mixture` otherwise.
    pub set: String,
    /// Pigment mass fractions of the sample (zeros left out).
    pub fractions: BTreeMap<String, f64>,
    /// `weighings` (as made) or `recipe` (the sample's stored recipe: nothing was weighed in
    /// this lab, e.g. a sample imported with its composition).
    pub fractions_from: String,
    /// The target, for a replica.
    pub replica_of: Option<String>,
    /// The pigment set a replica's recipe came from.
    pub pigment_set: Option<String>,
    /// The newest measurement.
    pub measurement: serde_json::Value,
}

/// The fitting database the lab holds, and the measured samples left out with the reason.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FittingSamples {
    pub samples: Vec<FittingSample>,
    pub skipped: Vec<(String, String)>,
}

impl Store {
    /// Record (or re-record for the same target) a replica. Refused with the database unchanged:
    /// an unknown sample, target, recipe name, plan or pigment set; a container that is not a
    /// cured sample or that no weighing filled; a recipe JSON without fractions; a plan none of
    /// whose weighings made the sample; a sample already recorded as a replica of another target.
    pub fn record_replica(&mut self, r: &NewReplica) -> Result<Replica> {
        if let Some(t) = r.thickness_mm {
            if !(t.is_finite() && t > 0.0) {
                return Err(StoreError::Invalid(format!(
                    "thickness {t} mm is not valid; give a thickness > 0 mm"
                )));
            }
        }
        let fractions = r.recipe.get("fractions").and_then(|f| f.as_object());
        match fractions {
            Some(f)
                if f.values()
                    .all(|v| v.as_f64().is_some_and(|x| x.is_finite() && x >= 0.0)) => {}
            _ => return Err(StoreError::Invalid(
                "the replica's recipe JSON needs \"fractions\": {pigment: mass fraction >= 0, ...}"
                    .into(),
            )),
        }
        let recipe_json = serde_json::to_string(&r.recipe)?;
        self.write(|tx| {
            let row = require_container(tx, &r.sample)?;
            if row.kind != ContainerKind::CuredSample {
                return Err(StoreError::KindMismatch {
                    label: row.label,
                    expected: "cured_sample (pour the replica from its final mix into a new cured_sample container)".into(),
                    actual: row.kind.to_string(),
                });
            }
            let (_, made_ng) = made_components(tx, row.id)?;
            if made_ng <= 0 {
                return Err(StoreError::Invalid(format!(
                    "no weighing put anything into '{}'; a replica's composition comes from its weighings, so record them first",
                    r.sample
                )));
            }
            let target_id: i64 = tx
                .query_row("SELECT id FROM targets WHERE name = ?1", [&r.target], |x| x.get(0))
                .optional()?
                .ok_or_else(|| StoreError::Invalid(format!("no target named '{}' in the lab", r.target)))?;
            let recipe_id: Option<i64> = match &r.recipe_name {
                Some(n) => Some(
                    tx.query_row("SELECT id FROM recipes WHERE name = ?1", [n], |x| x.get(0))
                        .optional()?
                        .ok_or_else(|| StoreError::Invalid(format!("no recipe named '{n}' in the lab")))?,
                ),
                None => None,
            };
            let set_id: Option<i64> = match &r.pigment_set {
                Some(n) => Some(
                    tx.query_row("SELECT id FROM pigment_sets WHERE name = ?1", [n], |x| x.get(0))
                        .optional()?
                        .ok_or_else(|| StoreError::Invalid(format!("no pigment set named '{n}' in the lab")))?,
                ),
                None => None,
            };
            if let Some(p) = r.plan_id {
                tx.query_row("SELECT id FROM plans WHERE id = ?1", [p], |x| x.get::<_, i64>(0))
                    .optional()?
                    .ok_or(StoreError::UnknownPlan(p))?;
                let ws = lineage_weighings(tx, row.id)?;
                let in_plan = ws.iter().any(|(_, plan)| *plan == Some(p));
                if !in_plan {
                    return Err(StoreError::Invalid(format!(
                        "none of the weighings that made '{}' belongs to plan {p}; give the plan the bench followed for it",
                        r.sample
                    )));
                }
            }
            let existing: Option<(i64, String)> = tx
                .query_row(
                    "SELECT r.target_id, t.name FROM replicas r JOIN targets t ON t.id = r.target_id WHERE r.sample_id = ?1",
                    [row.id],
                    |x| Ok((x.get(0)?, x.get(1)?)),
                )
                .optional()?;
            if let Some((tid, tname)) = existing {
                if tid != target_id {
                    return Err(StoreError::Invalid(format!(
                        "'{}' is already recorded as a replica of target '{tname}', not '{}'",
                        r.sample, r.target
                    )));
                }
            }
            tx.execute(
                "INSERT INTO samples (container_id, thickness_mm, recipe_json) VALUES (?1, ?2, ?3)
                 ON CONFLICT (container_id) DO UPDATE SET thickness_mm = excluded.thickness_mm,
                    recipe_json = excluded.recipe_json",
                params![row.id, r.thickness_mm, recipe_json],
            )?;
            tx.execute(
                "INSERT INTO replicas (sample_id, target_id, recipe_id, plan_id, pigment_set_id, recipe_json, created)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)
                 ON CONFLICT (sample_id) DO UPDATE SET recipe_id = excluded.recipe_id, plan_id = excluded.plan_id,
                    pigment_set_id = excluded.pigment_set_id, recipe_json = excluded.recipe_json",
                params![row.id, target_id, recipe_id, r.plan_id, set_id, recipe_json, crate::now()],
            )?;
            Ok(())
        })?;
        self.replica(&r.sample)
    }

    /// The replica recorded for a sample container.
    pub fn replica(&self, sample: &str) -> Result<Replica> {
        let row = require_container(&self.conn, sample)?;
        let sql = format!("{REPLICA_SELECT} WHERE r.sample_id = ?1");
        let raw = self
            .conn
            .query_row(&sql, [row.id], raw_replica)
            .optional()?
            .ok_or_else(|| {
                StoreError::Invalid(format!(
                    "'{sample}' is not recorded as a replica of any target; record it as a replica first (its target, recipe and plan)"
                ))
            })?;
        finish(&self.conn, raw)
    }

    /// Every replica of a target, oldest first: the target's history.
    pub fn replicas_of(&self, target: &str) -> Result<Vec<Replica>> {
        let id = self
            .target_id(target)?
            .ok_or_else(|| StoreError::Invalid(format!("no target named '{target}' in the lab")))?;
        let sql =
            format!("{REPLICA_SELECT} WHERE r.target_id = ?1 ORDER BY r.created, r.sample_id");
        let mut st = self.conn.prepare(&sql)?;
        let raws = st
            .query_map([id], raw_replica)?
            .collect::<rusqlite::Result<Vec<_>>>()?;
        raws.into_iter().map(|r| finish(&self.conn, r)).collect()
    }

    /// As-made pigment fractions of any container from the weighings that filled it.
    pub fn as_made_fractions(&self, label: &str) -> Result<BTreeMap<String, f64>> {
        let row = require_container(&self.conn, label)?;
        let (comps, total) = made_components(&self.conn, row.id)?;
        Ok(pigments_only(&comps, total))
    }

    /// Every measured sample, for the fitting database: the newest measurement of each, with its
    /// as-made composition (or its stored recipe's when nothing was weighed into it).
    pub fn fitting_samples(&self) -> Result<FittingSamples> {
        let mut st = self.conn.prepare(
            "SELECT c.id, c.label, s.dilution_set, s.recipe_json, t.name, ps.name,
                    (SELECT m.measurement_json FROM measurements m WHERE m.sample_id = s.container_id ORDER BY m.id DESC LIMIT 1)
             FROM samples s JOIN containers c ON c.id = s.container_id
             LEFT JOIN replicas r ON r.sample_id = s.container_id
             LEFT JOIN targets t ON t.id = r.target_id
             LEFT JOIN pigment_sets ps ON ps.id = r.pigment_set_id
             ORDER BY c.id",
        )?;
        type RawRow = (
            i64,
            String,
            Option<String>,
            Option<String>,
            Option<String>,
            Option<String>,
            Option<String>,
        );
        let rows = st
            .query_map([], |r| {
                Ok((
                    r.get(0)?,
                    r.get(1)?,
                    r.get(2)?,
                    r.get(3)?,
                    r.get(4)?,
                    r.get(5)?,
                    r.get(6)?,
                ))
            })?
            .collect::<rusqlite::Result<Vec<RawRow>>>()?;
        let mut out = FittingSamples {
            samples: vec![],
            skipped: vec![],
        };
        for (id, label, dilution_set, recipe_json, target, set, measurement) in rows {
            let Some(measurement) = measurement else {
                continue;
            };
            let measurement: serde_json::Value = serde_json::from_str(&measurement)?;
            let (comps, total) = made_components(&self.conn, id)?;
            let (fractions, from) = if total > 0 {
                (pigments_only(&comps, total), "weighings")
            } else {
                match recipe_json.as_deref().map(recipe_fractions).transpose()? {
                    Some(Some(f)) => (f, "recipe"),
                    _ => {
                        out.skipped.push((
                            label,
                            "no weighing filled it and its stored recipe has no fractions, so its composition is unknown".into(),
                        ));
                        continue;
                    }
                }
            };
            let set_name = match (&target, dilution_set) {
                (Some(_), _) => "replica".to_string(),
                (None, Some(d)) => d,
                (None, None) => "mixture".to_string(),
            };
            out.samples.push(FittingSample {
                label,
                set: set_name,
                fractions,
                fractions_from: from.into(),
                replica_of: target,
                pigment_set: set,
                measurement,
            });
        }
        Ok(out)
    }
}

const REPLICA_SELECT: &str = "SELECT r.sample_id, c.label, t.name, r.recipe_json, rc.name, r.plan_id, ps.name,
        r.pigment_set_id, s.thickness_mm, r.created
    FROM replicas r JOIN containers c ON c.id = r.sample_id JOIN targets t ON t.id = r.target_id
    JOIN samples s ON s.container_id = r.sample_id
    LEFT JOIN recipes rc ON rc.id = r.recipe_id LEFT JOIN pigment_sets ps ON ps.id = r.pigment_set_id";

struct RawReplica {
    id: ContainerId,
    sample: String,
    target: String,
    recipe_json: String,
    recipe_name: Option<String>,
    plan_id: Option<PlanId>,
    pigment_set: Option<String>,
    pigment_set_id: Option<PigmentSetId>,
    thickness_mm: Option<f64>,
    created: DateTime<Utc>,
}

fn raw_replica(r: &rusqlite::Row<'_>) -> rusqlite::Result<RawReplica> {
    Ok(RawReplica {
        id: r.get(0)?,
        sample: r.get(1)?,
        target: r.get(2)?,
        recipe_json: r.get(3)?,
        recipe_name: r.get(4)?,
        plan_id: r.get(5)?,
        pigment_set: r.get(6)?,
        pigment_set_id: r.get(7)?,
        thickness_mm: r.get(8)?,
        created: r.get(9)?,
    })
}

fn finish(conn: &Connection, raw: RawReplica) -> Result<Replica> {
    let (comps, total) = made_components(conn, raw.id)?;
    let as_made_all = comps
        .iter()
        .filter(|(_, (_, ng))| *ng > 0)
        .map(|(name, (_, ng))| (name.clone(), *ng as f64 / total.max(1) as f64))
        .collect();
    let measurements: Vec<String> = conn
        .prepare_cached(
            "SELECT measurement_json FROM measurements WHERE sample_id = ?1 ORDER BY id",
        )?
        .query_map([raw.id], |r| r.get(0))?
        .collect::<rusqlite::Result<_>>()?;
    let measurement = measurements
        .last()
        .map(|m| serde_json::from_str(m))
        .transpose()?;
    Ok(Replica {
        sample: raw.sample,
        target: raw.target,
        recipe: serde_json::from_str(&raw.recipe_json)?,
        recipe_name: raw.recipe_name,
        plan_id: raw.plan_id,
        pigment_set: raw.pigment_set,
        pigment_set_id: raw.pigment_set_id,
        thickness_mm: raw.thickness_mm,
        created: raw.created,
        as_made: pigments_only(&comps, total),
        as_made_all,
        made_mass_g: ng_to_g(total),
        weighings: lineage_weighings(conn, raw.id)?
            .into_iter()
            .map(|(w, _)| w)
            .collect(),
        measurement,
        measurements: measurements.len(),
    })
}

/// Material name -> (kind, nanograms).
type MadeComponents = BTreeMap<String, (MaterialKind, i64)>;

/// Per material (name -> (kind, ng)) what the weighings *into* the container moved, net of
/// corrections, plus the opening contents of stock registered with a typed composition, and the
/// total. Takes out of the container are not subtracted: the fractions of
/// what went in are the composition as made, whatever was poured off later.
fn made_components(conn: &Connection, container: ContainerId) -> Result<(MadeComponents, i64)> {
    let mut st = conn.prepare_cached(
        "SELECT mat.name, mat.kind, SUM(mc.delta_ng)
         FROM movements m
         LEFT JOIN weighings w ON w.id = m.weighing_id
         JOIN movement_components mc ON mc.movement_id = m.id
         JOIN materials mat ON mat.id = mc.material_id
         WHERE m.container_id = ?1
           AND ((m.kind = 'transfer' AND w.target_container_id = ?1) OR m.kind = 'opening')
         GROUP BY mat.id ORDER BY mat.name",
    )?;
    let mut out = BTreeMap::new();
    let mut total: i64 = 0;
    for row in st.query_map([container], |r| {
        Ok((
            r.get::<_, String>(0)?,
            r.get::<_, String>(1)?,
            r.get::<_, i64>(2)?,
        ))
    })? {
        let (name, kind, ng) = row?;
        let ng = ng.max(0);
        total += ng;
        out.insert(name, (kind.parse()?, ng));
    }
    Ok((out, total))
}

fn pigments_only(
    comps: &BTreeMap<String, (MaterialKind, i64)>,
    total: i64,
) -> BTreeMap<String, f64> {
    if total <= 0 {
        return BTreeMap::new();
    }
    comps
        .iter()
        .filter(|(_, (k, ng))| *k == MaterialKind::Pigment && *ng > 0)
        .map(|(n, (_, ng))| (n.clone(), *ng as f64 / total as f64))
        .collect()
}

/// The fractions of a stored recipe JSON, if it has them.
fn recipe_fractions(json: &str) -> Result<Option<BTreeMap<String, f64>>> {
    let v: serde_json::Value = serde_json::from_str(json)?;
    let Some(obj) = v.get("fractions").and_then(|f| f.as_object()) else {
        return Ok(None);
    };
    let mut out = BTreeMap::new();
    for (k, x) in obj {
        match x.as_f64() {
            Some(f) if f.is_finite() && f >= 0.0 => {
                if f > 0.0 {
                    out.insert(k.clone(), f);
                }
            }
            _ => return Ok(None),
        }
    }
    Ok(Some(out))
}

/// The weighings that made a container, with their plan: those into it, and those into each
/// ancestor recorded before the ancestor was drawn from on the way down (later additions to a
/// dilution did not make this sample). Oldest first.
fn lineage_weighings(
    conn: &Connection,
    container: ContainerId,
) -> Result<Vec<(WeighingId, Option<PlanId>)>> {
    // bound[c]: only weighings into c with an id below this contributed.
    let mut bound: HashMap<ContainerId, WeighingId> = HashMap::new();
    bound.insert(container, WeighingId::MAX);
    let mut queue = vec![container];
    let mut found: BTreeSet<(WeighingId, Option<PlanId>)> = BTreeSet::new();
    let mut st = conn.prepare_cached(
        "SELECT id, plan_id, source_container_id FROM weighings WHERE target_container_id = ?1 AND id < ?2",
    )?;
    let mut steps = 0usize;
    while let Some(c) = queue.pop() {
        steps += 1;
        if steps > 100_000 {
            return Err(StoreError::Invalid(
                "the lineage is too deep or circular; run `tintlab db check`".into(),
            ));
        }
        let b = bound[&c];
        let rows = st
            .query_map(params![c, b], |r| {
                Ok((
                    r.get::<_, i64>(0)?,
                    r.get::<_, Option<i64>>(1)?,
                    r.get::<_, Option<i64>>(2)?,
                ))
            })?
            .collect::<rusqlite::Result<Vec<_>>>()?;
        for (id, plan, source) in rows {
            found.insert((id, plan));
            if let Some(s) = source {
                let e = bound.entry(s).or_insert(0);
                if id > *e {
                    *e = id;
                    queue.push(s);
                }
            }
        }
    }
    Ok(found.into_iter().collect())
}
