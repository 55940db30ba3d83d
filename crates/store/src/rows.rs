//! Row lookups shared by the writers and readers: ids by label or name, and container rows.

use rusqlite::{Connection, OptionalExtension};

use crate::domain::*;
use crate::error::{Result, StoreError};

/// The fields of a container row a writer needs.
#[derive(Debug, Clone)]
pub(crate) struct ContainerRow {
    pub id: ContainerId,
    pub label: String,
    pub kind: ContainerKind,
    pub state: ContainerState,
    pub mass_ng: i64,
}

pub(crate) fn container_row(conn: &Connection, label: &str) -> Result<Option<ContainerRow>> {
    conn.prepare_cached("SELECT id, label, kind, state, mass_ng FROM containers WHERE label = ?1")?
        .query_row([label], |r| {
            Ok((
                r.get(0)?,
                r.get(1)?,
                r.get::<_, String>(2)?,
                r.get::<_, String>(3)?,
                r.get(4)?,
            ))
        })
        .optional()?
        .map(|(id, label, kind, state, mass_ng)| {
            Ok(ContainerRow {
                id,
                label,
                kind: kind.parse()?,
                state: state.parse()?,
                mass_ng,
            })
        })
        .transpose()
}

pub(crate) fn container_row_by_id(conn: &Connection, id: ContainerId) -> Result<ContainerRow> {
    let label: String =
        conn.query_row("SELECT label FROM containers WHERE id = ?1", [id], |r| {
            r.get(0)
        })?;
    container_row(conn, &label)?.ok_or(StoreError::UnknownContainer(label))
}

pub(crate) fn require_container(conn: &Connection, label: &str) -> Result<ContainerRow> {
    container_row(conn, label)?.ok_or_else(|| StoreError::UnknownContainer(label.to_string()))
}

pub(crate) fn material_id(
    conn: &Connection,
    name: &str,
) -> Result<Option<(MaterialId, MaterialKind)>> {
    conn.prepare_cached("SELECT id, kind FROM materials WHERE name = ?1")?
        .query_row([name], |r| Ok((r.get(0)?, r.get::<_, String>(1)?)))
        .optional()?
        .map(|(id, k)| Ok((id, k.parse()?)))
        .transpose()
}

pub(crate) fn require_material(
    conn: &Connection,
    name: &str,
) -> Result<(MaterialId, MaterialKind)> {
    material_id(conn, name)?.ok_or_else(|| StoreError::UnknownMaterial(name.to_string()))
}

/// Per-material masses of a container, ordered by material id.
pub(crate) fn components_ng(
    conn: &Connection,
    container: ContainerId,
) -> Result<Vec<(MaterialId, i64)>> {
    let mut st = conn.prepare_cached(
        "SELECT material_id, mass_ng FROM container_components WHERE container_id = ?1 AND mass_ng > 0 ORDER BY material_id",
    )?;
    let rows = st
        .query_map([container], |r| Ok((r.get(0)?, r.get(1)?)))?
        .collect::<rusqlite::Result<Vec<_>>>()?;
    Ok(rows)
}

pub(crate) fn lot_by_number(
    conn: &Connection,
    material: &str,
    lot_number: &str,
) -> Result<Option<Lot>> {
    conn.prepare_cached(
        "SELECT l.id, m.name, m.kind, l.lot_number, l.received, l.expiry FROM lots l JOIN materials m ON m.id = l.material_id
         WHERE m.name = ?1 AND l.lot_number = ?2",
    )?
    .query_row([material, lot_number], |r| {
        Ok((r.get(0)?, r.get(1)?, r.get::<_, String>(2)?, r.get(3)?, r.get(4)?, r.get(5)?))
    })
    .optional()?
    .map(|(id, material, kind, lot_number, received, expiry)| {
        Ok(Lot { id, material, material_kind: kind.parse()?, lot_number, received, expiry })
    })
    .transpose()
}

/// Non-empty, trimmed text for names and labels.
pub(crate) fn clean_name(what: &str, s: &str) -> Result<String> {
    let t = s.trim();
    if t.is_empty() {
        return Err(StoreError::Invalid(format!("{what} must not be empty")));
    }
    if t.chars().any(|c| c.is_control()) {
        return Err(StoreError::Invalid(format!(
            "{what} '{}' contains control characters",
            t.escape_debug()
        )));
    }
    Ok(t.to_string())
}
