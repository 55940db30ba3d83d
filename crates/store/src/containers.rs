//! Containers: registering stock, the mass ledger every change goes through, listing with
//! lineage, details with ancestry and history, discarding and curing.

use std::collections::{BTreeMap, HashMap};

use rusqlite::{params, Connection};

use crate::domain::*;
use crate::error::{Result, StoreError};
use crate::mass::{ng_to_g, positive_g_to_ng};
use crate::rows::{clean_name, components_ng, container_row, require_container, require_material};
use crate::Store;

/// The prefix that makes a source a lot (`lot:MATERIAL:LOT`) rather than a container label.
pub const LOT_SOURCE_PREFIX: &str = "lot:";

impl Store {
    /// Register a container. With `contents`, it starts with that mass and composition (stock
    /// made before tintlab knew of it); otherwise empty, to be filled by weighings.
    pub fn add_container(
        &mut self,
        label: &str,
        spec: &NewContainer,
        contents: Option<&OpeningContents>,
    ) -> Result<Container> {
        let id = self.write(|tx| {
            let id = insert_container(tx, label, spec)?;
            if let Some(c) = contents {
                let deltas = opening_components(tx, c)?;
                apply_movement(tx, id, "opening", None, &deltas)?;
            }
            Ok(id)
        })?;
        self.container_by_id(id)
    }

    /// Every container with its composition and parents, ordered by label.
    pub fn containers(&self) -> Result<Vec<Container>> {
        load_containers(&self.conn, None)
    }

    pub fn container(&self, label: &str) -> Result<Container> {
        let row = require_container(&self.conn, label)?;
        self.container_by_id(row.id)
    }

    fn container_by_id(&self, id: ContainerId) -> Result<Container> {
        load_containers(&self.conn, Some(id))?
            .pop()
            .ok_or(StoreError::Invalid(format!("container id {id} vanished")))
    }

    /// A container with its full ancestry, its children and its mass history.
    pub fn container_detail(&self, label: &str) -> Result<ContainerDetail> {
        let container = self.container(label)?;
        let mut ancestry = vec![];
        let mut stack: Vec<(usize, Parent)> = container
            .parents
            .iter()
            .rev()
            .map(|p| (1, p.clone()))
            .collect();
        // The lineage is a DAG (a container is never its own ancestor), so this ends; the depth
        // cap only guards against a corrupted file.
        while let Some((depth, p)) = stack.pop() {
            if let (SourceRef::Container { label }, true) = (&p.source, depth < 64) {
                let parent = self.container(label)?;
                stack.extend(parent.parents.iter().rev().map(|q| (depth + 1, q.clone())));
            }
            ancestry.push(AncestryNode {
                depth,
                source: p.source,
                taken_g: p.taken_g,
            });
        }
        let mut st = self.conn.prepare(
            "SELECT c.label, SUM(w.actual_ng - COALESCE(p.actual_ng, 0)) FROM weighings w
             JOIN containers c ON c.id = w.target_container_id LEFT JOIN weighings p ON p.id = w.corrects_id
             WHERE w.source_container_id = ?1 GROUP BY c.label ORDER BY c.label",
        )?;
        let children = st
            .query_map([container.id], |r| {
                Ok((r.get::<_, String>(0)?, r.get::<_, i64>(1)?))
            })?
            .map(|r| {
                r.map(|(label, ng)| Parent {
                    source: SourceRef::Container { label },
                    taken_g: ng_to_g(ng),
                })
            })
            .collect::<rusqlite::Result<Vec<_>>>()?;
        let mut st = self.conn.prepare(
            "SELECT m.kind, m.delta_ng, m.weighing_id, m.created,
                    CASE WHEN w.id IS NULL THEN NULL
                         WHEN w.target_container_id = m.container_id THEN
                              COALESCE(sc.label, sm.name || ' lot ' || sl.lot_number)
                         ELSE tc.label END
             FROM movements m
             LEFT JOIN weighings w ON w.id = m.weighing_id
             LEFT JOIN containers sc ON sc.id = w.source_container_id
             LEFT JOIN lots sl ON sl.id = w.source_lot_id
             LEFT JOIN materials sm ON sm.id = sl.material_id
             LEFT JOIN containers tc ON tc.id = w.target_container_id
             WHERE m.container_id = ?1 ORDER BY m.id",
        )?;
        let history = st
            .query_map([container.id], |r| {
                Ok(HistoryEntry {
                    kind: r.get(0)?,
                    delta_g: ng_to_g(r.get(1)?),
                    weighing_id: r.get(2)?,
                    created: r.get(3)?,
                    counterpart: r.get(4)?,
                })
            })?
            .collect::<rusqlite::Result<Vec<_>>>()?;
        Ok(ContainerDetail {
            container,
            ancestry,
            children,
            history,
        })
    }

    /// Throw a container's contents away: its mass goes to zero through a `discard` movement (so
    /// the waste stays on record) and it can no longer be used.
    pub fn discard(&mut self, label: &str) -> Result<Container> {
        let id = self.write(|tx| {
            let row = require_container(tx, label)?;
            if matches!(row.state, ContainerState::Discarded) {
                return Err(StoreError::NotOpen {
                    label: row.label,
                    state: row.state.to_string(),
                });
            }
            let deltas: Vec<(MaterialId, i64)> = components_ng(tx, row.id)?
                .into_iter()
                .map(|(m, ng)| (m, -ng))
                .collect();
            if !deltas.is_empty() {
                apply_movement(tx, row.id, "discard", None, &deltas)?;
            }
            set_state(tx, row.id, ContainerState::Discarded)?;
            Ok(row.id)
        })?;
        self.container_by_id(id)
    }

    /// Mark a final mix or cured sample as cured: it keeps its mass but is no longer an ingredient.
    pub fn mark_cured(&mut self, label: &str) -> Result<Container> {
        let id = self.write(|tx| {
            let row = require_container(tx, label)?;
            if !matches!(
                row.kind,
                ContainerKind::FinalMix | ContainerKind::CuredSample
            ) {
                return Err(StoreError::Invalid(format!(
                    "'{label}' is a {}; only a final_mix or cured_sample cures",
                    row.kind
                )));
            }
            if row.state != ContainerState::Open {
                return Err(StoreError::NotOpen {
                    label: row.label,
                    state: row.state.to_string(),
                });
            }
            set_state(tx, row.id, ContainerState::Cured)?;
            Ok(row.id)
        })?;
        self.container_by_id(id)
    }
}

pub(crate) fn insert_container(
    conn: &Connection,
    label: &str,
    spec: &NewContainer,
) -> Result<ContainerId> {
    let label = clean_name("a container label", label)?;
    // `lot:MATERIAL:LOT` names a lot wherever a source is given: a container labelled so could
    // never be drawn from.
    if label.to_ascii_lowercase().starts_with(LOT_SOURCE_PREFIX) {
        return Err(StoreError::Invalid(format!(
            "a container label may not start with '{LOT_SOURCE_PREFIX}' ('{label}'): sources written lot:MATERIAL:LOT name a lot, so this container could never be used as a source; choose another label"
        )));
    }
    if container_row(conn, &label)?.is_some() {
        return Err(StoreError::LabelTaken(label));
    }
    conn.prepare_cached(
        "INSERT INTO containers (label, kind, location, made_by, created, note) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
    )?
    .execute(params![label, spec.kind.as_str(), spec.location, spec.made_by, crate::now(), spec.note])?;
    Ok(conn.last_insert_rowid())
}

fn set_state(conn: &Connection, id: ContainerId, state: ContainerState) -> Result<()> {
    conn.execute(
        "UPDATE containers SET state = ?2, version = version + 1 WHERE id = ?1",
        params![id, state.as_str()],
    )?;
    Ok(())
}

/// Turn typed opening fractions into exact per-material masses that sum to the opening mass.
pub(crate) fn opening_components(
    conn: &Connection,
    c: &OpeningContents,
) -> Result<Vec<(MaterialId, i64)>> {
    let total_ng = positive_g_to_ng("the opening mass", c.mass_g)?;
    let mut sum = 0.0;
    for (name, &f) in &c.fractions {
        if !f.is_finite() || !(0.0..=1.0).contains(&f) {
            return Err(StoreError::Composition(format!(
                "the fraction of {name} is {f}; fractions must be between 0 and 1 (0.05 = 5 %)"
            )));
        }
        sum += f;
    }
    if sum > 1.0 + 1e-9 {
        return Err(StoreError::Composition(format!(
            "the fractions sum to {:.6} % which exceeds 100 %; they are mass fractions of the whole contents",
            sum * 100.0
        )));
    }
    let mut by_id: BTreeMap<MaterialId, i64> = BTreeMap::new();
    for (name, &f) in &c.fractions {
        let (id, _) = require_material(conn, name)?;
        *by_id.entry(id).or_default() += (f * total_ng as f64).round() as i64;
    }
    let assigned: i64 = by_id.values().sum();
    let rest = total_ng - assigned;
    if rest != 0 {
        let needs_remainder = sum < 1.0 - 1e-9;
        let target = if needs_remainder {
            Some(match &c.remainder {
                Some(name) => require_material(conn, name)?.0,
                None => sole_base(conn)?,
            })
        } else {
            // Rounding only: give the odd nanograms to the largest component.
            by_id.iter().max_by_key(|(_, &ng)| ng).map(|(&id, _)| id)
        };
        let id = target
            .ok_or_else(|| StoreError::Composition("no component to hold the mass".into()))?;
        let e = by_id.entry(id).or_default();
        *e += rest;
        if *e < 0 {
            return Err(StoreError::Composition(
                "the fractions do not add up to the mass".into(),
            ));
        }
    }
    Ok(by_id.into_iter().filter(|&(_, ng)| ng > 0).collect())
}

fn sole_base(conn: &Connection) -> Result<MaterialId> {
    let ids: Vec<MaterialId> = conn
        .prepare("SELECT id FROM materials WHERE kind = 'base_a'")?
        .query_map([], |r| r.get(0))?
        .collect::<rusqlite::Result<_>>()?;
    match ids.as_slice() {
        [id] => Ok(*id),
        [] => Err(StoreError::Composition("the fractions sum below 100 % and there is no base_a material to make up the rest; add one or name the remainder".into())),
        _ => Err(StoreError::Composition("the fractions sum below 100 % and there are several base_a materials; name the one that makes up the rest".into())),
    }
}

/// Append one movement (with its per-material split) and apply it to the container: mass,
/// components, version, and `used_up` when a take empties it.
pub(crate) fn apply_movement(
    conn: &Connection,
    container: ContainerId,
    kind: &str,
    weighing: Option<WeighingId>,
    deltas: &[(MaterialId, i64)],
) -> Result<()> {
    let delta: i64 = deltas.iter().map(|d| d.1).sum();
    conn.prepare_cached("INSERT INTO movements (container_id, kind, delta_ng, weighing_id, created) VALUES (?1, ?2, ?3, ?4, ?5)")?
        .execute(params![container, kind, delta, weighing, crate::now()])?;
    let movement = conn.last_insert_rowid();
    let mut ins = conn.prepare_cached(
        "INSERT INTO movement_components (movement_id, material_id, delta_ng) VALUES (?1, ?2, ?3)",
    )?;
    // UPDATE first, INSERT only when new: an upsert would test the CHECK (mass_ng >= 0) on the
    // negative delta itself.
    let mut add = conn.prepare_cached(
        "UPDATE container_components SET mass_ng = mass_ng + ?3 WHERE container_id = ?1 AND material_id = ?2",
    )?;
    let mut insert = conn.prepare_cached(
        "INSERT INTO container_components (container_id, material_id, mass_ng) VALUES (?1, ?2, ?3)",
    )?;
    for &(material, d) in deltas {
        if d == 0 {
            continue;
        }
        ins.execute(params![movement, material, d])?;
        if add.execute(params![container, material, d])? == 0 {
            insert.execute(params![container, material, d])?;
        }
    }
    conn.prepare_cached(
        "DELETE FROM container_components WHERE container_id = ?1 AND mass_ng = 0",
    )?
    .execute([container])?;
    conn.prepare_cached(
        "UPDATE containers SET mass_ng = mass_ng + ?2, version = version + 1,
            state = CASE WHEN state = 'open' AND mass_ng + ?2 = 0 AND ?3 = 'transfer' THEN 'used_up'
                         WHEN state = 'used_up' AND mass_ng + ?2 > 0 THEN 'open'
                         ELSE state END
         WHERE id = ?1",
    )?
    .execute(params![container, delta, kind])?;
    Ok(())
}

/// A parent link: source container or lot, nanograms net.
type Link = (Option<ContainerId>, Option<LotId>, i64);

/// Load containers (all, or one) with components and parents in a few queries. Materials, lots
/// and labels are looked up in memory, so the bulk queries read integers only (listing 10,000
/// containers is a benchmark target).
pub(crate) fn load_containers(
    conn: &Connection,
    only: Option<ContainerId>,
) -> Result<Vec<Container>> {
    let materials: HashMap<MaterialId, (String, MaterialKind)> = {
        let mut st = conn.prepare_cached("SELECT id, name, kind FROM materials")?;
        let mut rows = st.query([])?;
        let mut m = HashMap::new();
        while let Some(r) = rows.next()? {
            m.insert(r.get(0)?, (r.get(1)?, r.get_ref(2)?.as_str()?.parse()?));
        }
        m
    };
    let filter = if only.is_some() {
        "WHERE c.id = ?1"
    } else {
        "WHERE ?1 IS NULL"
    };
    let mut st = conn.prepare_cached(&format!(
        "SELECT c.id, c.label, c.kind, c.state, c.mass_ng, c.version, c.location, c.made_by, c.created, c.note
         FROM containers c {filter} ORDER BY c.label"
    ))?;
    let mut out: Vec<Container> = vec![];
    let mut rows = st.query([only])?;
    while let Some(r) = rows.next()? {
        out.push(Container {
            id: r.get(0)?,
            label: r.get(1)?,
            kind: r.get_ref(2)?.as_str()?.parse()?,
            state: r.get_ref(3)?.as_str()?.parse()?,
            mass_g: ng_to_g(r.get(4)?),
            version: r.get(5)?,
            components: vec![],
            parents: vec![],
            location: r.get(6)?,
            made_by: r.get(7)?,
            created: r.get(8)?,
            note: r.get(9)?,
        });
    }
    let index: HashMap<ContainerId, usize> =
        out.iter().enumerate().map(|(i, c)| (c.id, i)).collect();
    let mut comp_ng: Vec<Vec<(MaterialId, i64)>> = vec![vec![]; out.len()];
    {
        let filter = if only.is_some() {
            "WHERE container_id = ?1"
        } else {
            "WHERE ?1 IS NULL"
        };
        let mut st = conn.prepare_cached(&format!(
            "SELECT container_id, material_id, mass_ng FROM container_components {filter}"
        ))?;
        let mut rows = st.query([only])?;
        while let Some(r) = rows.next()? {
            if let Some(&i) = index.get(&r.get(0)?) {
                comp_ng[i].push((r.get(1)?, r.get(2)?));
            }
        }
    }
    for (c, comps) in out.iter_mut().zip(comp_ng) {
        let total: i64 = comps.iter().map(|x| x.1).sum();
        c.components = comps
            .into_iter()
            .map(|(m, ng)| {
                let (material, kind) = materials
                    .get(&m)
                    .cloned()
                    .unwrap_or_else(|| (format!("material {m}"), MaterialKind::Pigment));
                Component {
                    material,
                    kind,
                    mass_g: ng_to_g(ng),
                    fraction: if total > 0 {
                        ng as f64 / total as f64
                    } else {
                        0.0
                    },
                }
            })
            .collect();
        c.components.sort_by(|a, b| {
            b.mass_g
                .total_cmp(&a.mass_g)
                .then_with(|| a.material.cmp(&b.material))
        });
    }
    // Straight from the weighing log (one row per weighing, indexed), not the movements:
    // `db check` verifies that the two agree. A correction contributes the difference it made.
    let mut links: Vec<Vec<Link>> = vec![vec![]; out.len()];
    {
        let filter = if only.is_some() {
            "WHERE w.target_container_id = ?1"
        } else {
            "WHERE ?1 IS NULL"
        };
        let mut st = conn.prepare_cached(&format!(
            "SELECT w.target_container_id, w.source_container_id, w.source_lot_id, w.actual_ng - COALESCE(p.actual_ng, 0)
             FROM weighings w LEFT JOIN weighings p ON p.id = w.corrects_id {filter}"
        ))?;
        let mut rows = st.query([only])?;
        while let Some(r) = rows.next()? {
            if let Some(&i) = index.get(&r.get(0)?) {
                links[i].push((r.get(1)?, r.get(2)?, r.get(3)?));
            }
        }
    }
    let lots: HashMap<LotId, (String, String)> = conn
        .prepare_cached("SELECT l.id, m.name, l.lot_number FROM lots l JOIN materials m ON m.id = l.material_id")?
        .query_map([], |r| Ok((r.get(0)?, (r.get(1)?, r.get(2)?))))?
        .collect::<rusqlite::Result<_>>()?;
    let mut parents_of = Vec::with_capacity(out.len());
    for mut l in links {
        l.sort_unstable_by_key(|x| (x.0, x.1));
        let mut merged: Vec<Link> = Vec::with_capacity(l.len());
        for x in l {
            match merged.last_mut() {
                Some(m) if (m.0, m.1) == (x.0, x.1) => m.2 += x.2,
                _ => merged.push(x),
            }
        }
        let mut parents = Vec::with_capacity(merged.len());
        for (pc, pl, ng) in merged {
            let source = match (pc, pl) {
                (Some(pc), _) => SourceRef::Container {
                    label: match index.get(&pc) {
                        Some(&j) => out[j].label.clone(),
                        None => conn.query_row(
                            "SELECT label FROM containers WHERE id = ?1",
                            [pc],
                            |r| r.get(0),
                        )?,
                    },
                },
                (None, Some(pl)) => {
                    let (material, lot_number) = lots.get(&pl).cloned().unwrap_or_default();
                    SourceRef::Lot {
                        material,
                        lot_number,
                    }
                }
                (None, None) => continue,
            };
            parents.push(Parent {
                source,
                taken_g: ng_to_g(ng),
            });
        }
        parents.sort_by(|a, b| a.source.cmp(&b.source));
        parents_of.push(parents);
    }
    for (c, p) in out.iter_mut().zip(parents_of) {
        c.parents = p;
    }
    Ok(out)
}
