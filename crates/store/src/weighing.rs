//! Recording confirmed weighings: one transaction takes the mass from the source, adds it with
//! its composition to the destination (creating it if new), and appends the weighing. Also
//! corrections, which are new weighings referencing the one they correct.

use rusqlite::{params, Connection, OptionalExtension};

use crate::containers::{apply_movement, insert_container};
use crate::domain::*;
use crate::error::{Result, StoreError};
use crate::mass::{ng_to_g, nonneg_g_to_ng, positive_g_to_ng, split_proportional};
use crate::materials::expiry_warning;
use crate::rows::{
    clean_name, components_ng, container_row, container_row_by_id, lot_by_number,
    require_container, ContainerRow,
};
use crate::Store;

impl Store {
    /// Record one confirmed weighing in its own transaction; on return it is on disk.
    ///
    /// Refused, with the database unchanged: an unknown source or target (without a
    /// new-container spec), a mass that is not a finite positive number of grams, a take larger
    /// than the source holds, a source or target that is not open, a stale `seen_mass_g`.
    /// An expired lot is recorded with a warning.
    pub fn record_weighing(&mut self, w: &NewWeighing) -> Result<Recorded> {
        self.write(|tx| record(tx, w))
    }

    /// Record several weighings atomically (all or none), e.g. a master batch's pigment and base.
    pub fn record_weighings(&mut self, ws: &[NewWeighing]) -> Result<Vec<Recorded>> {
        self.write(|tx| ws.iter().map(|w| record(tx, w)).collect())
    }

    /// Correct an earlier weighing: `actual_g` is what really went in. The difference moves
    /// between the same source and target; the original row stays as it was.
    pub fn record_correction(&mut self, c: &NewCorrection) -> Result<Recorded> {
        self.write(|tx| correct(tx, c))
    }

    pub fn weighing(&self, id: WeighingId) -> Result<Weighing> {
        weighings_where(&self.conn, "w.id = ?1", params![id])?
            .pop()
            .ok_or(StoreError::UnknownWeighing(id))
    }

    /// Every weighing, oldest first.
    pub fn weighings(&self) -> Result<Vec<Weighing>> {
        weighings_where(&self.conn, "1", params![])
    }

    /// Weighings into or out of a container, oldest first.
    pub fn weighings_of(&self, label: &str) -> Result<Vec<Weighing>> {
        let row = require_container(&self.conn, label)?;
        weighings_where(
            &self.conn,
            "w.target_container_id = ?1 OR w.source_container_id = ?1",
            params![row.id],
        )
    }
}

fn check_seen(row: &ContainerRow, seen: Option<f64>) -> Result<()> {
    if let Some(seen_g) = seen {
        let seen_ng = nonneg_g_to_ng("the seen mass", seen_g)?;
        if seen_ng != row.mass_ng {
            return Err(StoreError::StaleMass {
                label: row.label.clone(),
                seen_g,
                current_g: ng_to_g(row.mass_ng),
            });
        }
    }
    Ok(())
}

fn require_open(row: &ContainerRow) -> Result<()> {
    if row.state != ContainerState::Open {
        return Err(StoreError::NotOpen {
            label: row.label.clone(),
            state: row.state.to_string(),
        });
    }
    Ok(())
}

/// The per-material masses a take of `take_ng` from a container carries along.
/// A plan step makes its own container: a weighing of plan `plan_id` must not put mass into a
/// container that an earlier plan run already filled (the shelf and the lab would disagree).
fn require_not_other_plans(conn: &Connection, row: &ContainerRow, plan_id: PlanId) -> Result<()> {
    let other: Option<i64> = conn
        .prepare_cached(
            "SELECT plan_id FROM weighings WHERE target_container_id = ?1 AND plan_id IS NOT NULL
             AND plan_id <> ?2 LIMIT 1",
        )?
        .query_row(params![row.id, plan_id], |r| r.get(0))
        .optional()?;
    match other {
        Some(other) => Err(StoreError::Invalid(format!(
            "container '{}' was made by plan #{other}; plan #{plan_id} makes its own containers \
             (a plan step's container is labelled with its batch and step: give this plan another \
             name, or plan it again)",
            row.label
        ))),
        None => Ok(()),
    }
}

fn take_from_container(
    conn: &Connection,
    row: &ContainerRow,
    take_ng: i64,
) -> Result<Vec<(MaterialId, i64)>> {
    if take_ng > row.mass_ng {
        return Err(StoreError::InsufficientMass {
            label: row.label.clone(),
            requested_g: ng_to_g(take_ng),
            available_g: ng_to_g(row.mass_ng),
        });
    }
    let comps = components_ng(conn, row.id)?;
    let parts: Vec<i64> = comps.iter().map(|c| c.1).collect();
    if parts.iter().sum::<i64>() != row.mass_ng {
        return Err(StoreError::Invalid(format!(
            "container '{}' has inconsistent composition records; run `tintlab db check`",
            row.label
        )));
    }
    let shares = split_proportional(&parts, take_ng);
    Ok(comps
        .iter()
        .zip(shares)
        .map(|(&(m, _), s)| (m, s))
        .collect())
}

fn check_plan(
    conn: &Connection,
    plan_id: Option<PlanId>,
    step_id: &Option<String>,
    completes: bool,
) -> Result<()> {
    if let Some(p) = plan_id {
        let exists: Option<i64> = conn
            .query_row("SELECT id FROM plans WHERE id = ?1", [p], |r| r.get(0))
            .optional()?;
        if exists.is_none() {
            return Err(StoreError::UnknownPlan(p));
        }
    }
    if completes && (plan_id.is_none() || step_id.is_none()) {
        return Err(StoreError::Invalid(
            "a weighing that completes a step needs both plan_id and step_id".into(),
        ));
    }
    if step_id.is_some() && plan_id.is_none() {
        return Err(StoreError::Invalid(
            "a weighing with a step_id needs its plan_id".into(),
        ));
    }
    Ok(())
}

fn record(conn: &Connection, w: &NewWeighing) -> Result<Recorded> {
    let take_ng = positive_g_to_ng("the weighed mass (actual_g)", w.actual_g)?;
    if let Some(t) = w.target_g {
        nonneg_g_to_ng("the target mass (target_g)", t)?;
    }
    let operator = clean_name("the operator", &w.operator)?;
    check_plan(conn, w.plan_id, &w.step_id, w.completes_step)?;
    let mut warnings = vec![];

    // Source first: nothing is created before every check on it has passed.
    let (source_row, source_lot, deltas) = match &w.source {
        Source::Container { label, seen_mass_g } => {
            let row = require_container(conn, label)?;
            require_open(&row)?;
            check_seen(&row, *seen_mass_g)?;
            let deltas = take_from_container(conn, &row, take_ng)?;
            (Some(row), None, deltas)
        }
        Source::Lot {
            material,
            lot_number,
        } => {
            let lot = lot_by_number(conn, material, lot_number)?.ok_or_else(|| {
                StoreError::UnknownLot {
                    material: material.clone(),
                    lot_number: lot_number.clone(),
                }
            })?;
            if lot.is_expired_on(crate::today()) {
                warnings.push(expiry_warning(&lot));
            }
            let (material_id, _) = crate::rows::require_material(conn, &lot.material)?;
            (None, Some(lot), vec![(material_id, take_ng)])
        }
    };

    let (target_id, created) = match container_row(conn, &w.target.label)? {
        Some(row) => {
            require_open(&row)?;
            check_seen(&row, w.target.seen_mass_g)?;
            if let Some(spec) = &w.target.create {
                if spec.kind != row.kind {
                    return Err(StoreError::KindMismatch {
                        label: row.label,
                        expected: spec.kind.to_string(),
                        actual: row.kind.to_string(),
                    });
                }
            }
            if let Some(plan_id) = w.plan_id {
                require_not_other_plans(conn, &row, plan_id)?;
            }
            (row.id, false)
        }
        None => match &w.target.create {
            Some(spec) => {
                let mut spec = spec.clone();
                if spec.made_by.is_none() {
                    spec.made_by = Some(operator.clone());
                }
                (insert_container(conn, &w.target.label, &spec)?, true)
            }
            None => return Err(StoreError::UnknownTarget(w.target.label.clone())),
        },
    };
    if source_row.as_ref().is_some_and(|s| s.id == target_id) {
        return Err(StoreError::Invalid(format!(
            "source and target are the same container '{}'",
            w.target.label
        )));
    }

    let raw = serde_json::to_string(&w.raw_frames)?;
    conn.prepare_cached(
        "INSERT INTO weighings (plan_id, step_id, source_container_id, source_lot_id, target_container_id, target_g,
             actual_g, actual_ng, stable, raw_frames, balance_id, operator, created, note)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14)",
    )?
    .execute(params![
        w.plan_id,
        w.step_id,
        source_row.as_ref().map(|r| r.id),
        source_lot.as_ref().map(|l| l.id),
        target_id,
        w.target_g,
        w.actual_g,
        take_ng,
        w.stable,
        raw,
        w.balance_id,
        operator,
        crate::now(),
        w.note
    ])?;
    let weighing_id = conn.last_insert_rowid();

    if let Some(src) = &source_row {
        let out: Vec<(MaterialId, i64)> = deltas.iter().map(|&(m, d)| (m, -d)).collect();
        apply_movement(conn, src.id, "transfer", Some(weighing_id), &out)?;
    }
    apply_movement(conn, target_id, "transfer", Some(weighing_id), &deltas)?;
    if w.completes_step {
        crate::plans::insert_done(
            conn,
            w.plan_id.unwrap_or_default(),
            w.step_id.as_deref().unwrap_or_default(),
            Some(weighing_id),
        )?;
    }
    Ok(Recorded {
        weighing_id,
        source_mass_g: match &source_row {
            Some(s) => Some(ng_to_g(container_row_by_id(conn, s.id)?.mass_ng)),
            None => None,
        },
        target_mass_g: ng_to_g(container_row_by_id(conn, target_id)?.mass_ng),
        target_created: created,
        warnings,
    })
}

/// plan, step, source container, source lot, target, target_g, actual_ng of the corrected row.
type OrigRow = (
    Option<PlanId>,
    Option<String>,
    Option<ContainerId>,
    Option<LotId>,
    ContainerId,
    Option<f64>,
    i64,
);

fn correct(conn: &Connection, c: &NewCorrection) -> Result<Recorded> {
    let new_ng = nonneg_g_to_ng("the corrected mass (actual_g)", c.actual_g)?;
    let operator = clean_name("the operator", &c.operator)?;
    let orig: OrigRow = conn
        .query_row(
            "SELECT plan_id, step_id, source_container_id, source_lot_id, target_container_id, target_g, actual_ng
             FROM weighings WHERE id = ?1",
            [c.corrects],
            |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?, r.get(5)?, r.get(6)?)),
        )
        .optional()?
        .ok_or(StoreError::UnknownWeighing(c.corrects))?;
    let (plan_id, step_id, src_c, src_l, target_id, target_g, old_ng) = orig;
    if let Some(by) = conn
        .query_row(
            "SELECT id FROM weighings WHERE corrects_id = ?1",
            [c.corrects],
            |r| r.get::<_, i64>(0),
        )
        .optional()?
    {
        return Err(StoreError::AlreadyCorrected { id: c.corrects, by });
    }
    let target = container_row_by_id(conn, target_id)?;
    let source = src_c.map(|id| container_row_by_id(conn, id)).transpose()?;
    let delta = new_ng - old_ng;
    let mut warnings = vec![];

    // Work out both sides before writing anything.
    let moves: Vec<(MaterialId, i64)> = if delta > 0 {
        require_open(&target)?;
        match &source {
            Some(s) => {
                require_open(s)?;
                take_from_container(conn, s, delta)?
            }
            None => {
                let material: MaterialId =
                    conn.query_row("SELECT material_id FROM lots WHERE id = ?1", [src_l], |r| {
                        r.get(0)
                    })?;
                vec![(material, delta)]
            }
        }
    } else if delta < 0 {
        // Give back what this weighing (and its earlier corrections) brought, in its proportions.
        let back = -delta;
        require_open(&target)?;
        if let Some(s) = &source {
            if s.state == ContainerState::Discarded {
                return Err(StoreError::NotOpen {
                    label: s.label.clone(),
                    state: s.state.to_string(),
                });
            }
        }
        let chain = correction_chain(conn, c.corrects)?;
        let mut brought: std::collections::BTreeMap<MaterialId, i64> = Default::default();
        for wid in &chain {
            let mut st = conn.prepare_cached(
                "SELECT mc.material_id, mc.delta_ng FROM movement_components mc JOIN movements m ON m.id = mc.movement_id
                 WHERE m.weighing_id = ?1 AND m.container_id = ?2",
            )?;
            for row in st.query_map(params![wid, target_id], |r| {
                Ok((r.get::<_, i64>(0)?, r.get::<_, i64>(1)?))
            })? {
                let (m, d) = row?;
                *brought.entry(m).or_default() += d;
            }
        }
        let parts: Vec<i64> = brought.values().map(|&v| v.max(0)).collect();
        if back > parts.iter().sum::<i64>() {
            return Err(StoreError::Invalid(
                "the correction would return more than the weighing brought".into(),
            ));
        }
        let shares = split_proportional(&parts, back);
        let current: std::collections::HashMap<MaterialId, i64> =
            components_ng(conn, target_id)?.into_iter().collect();
        let moves: Vec<(MaterialId, i64)> = brought.keys().copied().zip(shares).collect();
        for &(m, s) in &moves {
            if s > current.get(&m).copied().unwrap_or(0) {
                return Err(StoreError::Invalid(format!(
                    "container '{}' has been used since weighing {}, so its mass cannot be given back; record a new weighing instead",
                    target.label, c.corrects
                )));
            }
        }
        moves.into_iter().map(|(m, s)| (m, -s)).collect()
    } else {
        vec![]
    };
    if let (Some(lot_id), true) = (src_l, delta > 0) {
        let (material, lot_number): (String, String) = conn.query_row(
            "SELECT m.name, l.lot_number FROM lots l JOIN materials m ON m.id = l.material_id WHERE l.id = ?1",
            [lot_id],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )?;
        let lot = lot_by_number(conn, &material, &lot_number)?.expect("lot row exists");
        if lot.is_expired_on(crate::today()) {
            warnings.push(expiry_warning(&lot));
        }
    }

    conn.prepare_cached(
        "INSERT INTO weighings (plan_id, step_id, source_container_id, source_lot_id, target_container_id, target_g,
             actual_g, actual_ng, stable, raw_frames, balance_id, operator, created, note, corrects_id)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15)",
    )?
    .execute(params![
        plan_id,
        step_id,
        src_c,
        src_l,
        target_id,
        target_g,
        c.actual_g,
        new_ng,
        c.stable,
        serde_json::to_string(&c.raw_frames)?,
        c.balance_id,
        operator,
        crate::now(),
        c.note,
        c.corrects
    ])?;
    let weighing_id = conn.last_insert_rowid();
    // `moves` is what the target gains (negative when giving back); the source gets the opposite.
    if !moves.is_empty() {
        if let Some(s) = &source {
            let opposite: Vec<(MaterialId, i64)> = moves.iter().map(|&(m, d)| (m, -d)).collect();
            apply_movement(conn, s.id, "transfer", Some(weighing_id), &opposite)?;
        }
        apply_movement(conn, target_id, "transfer", Some(weighing_id), &moves)?;
    }
    Ok(Recorded {
        weighing_id,
        source_mass_g: match &source {
            Some(s) => Some(ng_to_g(container_row_by_id(conn, s.id)?.mass_ng)),
            None => None,
        },
        target_mass_g: ng_to_g(container_row_by_id(conn, target_id)?.mass_ng),
        target_created: false,
        warnings,
    })
}

/// The weighing and every weighing it corrects, back to the original.
pub(crate) fn correction_chain(conn: &Connection, id: WeighingId) -> Result<Vec<WeighingId>> {
    let mut chain = vec![id];
    let mut cur = id;
    while let Some(prev) = conn.query_row(
        "SELECT corrects_id FROM weighings WHERE id = ?1",
        [cur],
        |r| r.get::<_, Option<i64>>(0),
    )? {
        if chain.contains(&prev) || chain.len() > 10_000 {
            return Err(StoreError::Invalid(format!(
                "weighing {id} has a circular correction chain; run `tintlab db check`"
            )));
        }
        chain.push(prev);
        cur = prev;
    }
    Ok(chain)
}

pub(crate) fn weighings_where(
    conn: &Connection,
    cond: &str,
    p: &[&dyn rusqlite::ToSql],
) -> Result<Vec<Weighing>> {
    let mut st = conn.prepare_cached(&format!(
        "SELECT w.id, w.plan_id, w.step_id, sc.label, sm.name, sl.lot_number, tc.label, w.target_g, w.actual_g,
                w.stable, w.raw_frames, w.balance_id, w.operator, w.created, w.corrects_id, w.note
         FROM weighings w
         JOIN containers tc ON tc.id = w.target_container_id
         LEFT JOIN containers sc ON sc.id = w.source_container_id
         LEFT JOIN lots sl ON sl.id = w.source_lot_id
         LEFT JOIN materials sm ON sm.id = sl.material_id
         WHERE {cond} ORDER BY w.id"
    ))?;
    let mut rows = st.query(p)?;
    let mut out = vec![];
    while let Some(r) = rows.next()? {
        let source = match r.get::<_, Option<String>>(3)? {
            Some(label) => SourceRef::Container { label },
            None => SourceRef::Lot {
                material: r.get(4)?,
                lot_number: r.get(5)?,
            },
        };
        let raw: String = r.get(10)?;
        out.push(Weighing {
            id: r.get(0)?,
            plan_id: r.get(1)?,
            step_id: r.get(2)?,
            source,
            target: r.get(6)?,
            target_g: r.get(7)?,
            actual_g: r.get(8)?,
            stable: r.get(9)?,
            raw_frames: serde_json::from_str(&raw)?,
            balance_id: r.get(11)?,
            operator: r.get(12)?,
            created: r.get(13)?,
            corrects: r.get(14)?,
            note: r.get(15)?,
        });
    }
    Ok(out)
}
