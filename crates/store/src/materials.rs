//! Materials (pigments, base part A, catalyst part B) and the lots received of them.

use rusqlite::{params, Connection};

use crate::domain::*;
use crate::error::{Result, StoreError};
use crate::rows::{clean_name, lot_by_number, require_material};
use crate::Store;

/// The default part A : part B mass ratio of a catalyst.
pub const DEFAULT_MIX_RATIO_A_PER_B: f64 = 10.0;

impl Store {
    /// Add a material; its name must be new.
    pub fn add_material(&mut self, m: &NewMaterial) -> Result<Material> {
        self.write(|tx| insert_material(tx, m))
    }

    pub fn materials(&self) -> Result<Vec<Material>> {
        let mut st = self.conn.prepare(
            "SELECT id, name, kind, supplier, colour_ref, mix_ratio_a_per_b FROM materials ORDER BY kind, name",
        )?;
        let rows = st.query_map([], |r| {
            Ok((
                r.get(0)?,
                r.get(1)?,
                r.get::<_, String>(2)?,
                r.get(3)?,
                r.get(4)?,
                r.get(5)?,
            ))
        })?;
        rows.map(|row| {
            let (id, name, kind, supplier, colour_ref, mix_ratio_a_per_b) = row?;
            Ok(Material {
                id,
                name,
                kind: kind.parse()?,
                supplier,
                colour_ref,
                mix_ratio_a_per_b,
            })
        })
        .collect()
    }

    pub fn material(&self, name: &str) -> Result<Material> {
        self.materials()?
            .into_iter()
            .find(|m| m.name == name)
            .ok_or_else(|| StoreError::UnknownMaterial(name.into()))
    }

    /// Receive a lot of a known material. Returns the lot and a warning if it is already past expiry.
    pub fn add_lot(&mut self, lot: &NewLot) -> Result<(Lot, Vec<String>)> {
        self.write(|tx| insert_lot(tx, lot))
    }

    pub fn lots(&self) -> Result<Vec<Lot>> {
        let mut st = self.conn.prepare(
            "SELECT l.id, m.name, m.kind, l.lot_number, l.received, l.expiry FROM lots l JOIN materials m ON m.id = l.material_id
             ORDER BY m.name, l.received, l.lot_number",
        )?;
        let rows = st.query_map([], |r| {
            Ok((
                r.get(0)?,
                r.get(1)?,
                r.get::<_, String>(2)?,
                r.get(3)?,
                r.get(4)?,
                r.get(5)?,
            ))
        })?;
        rows.map(|row| {
            let (id, material, kind, lot_number, received, expiry) = row?;
            Ok(Lot {
                id,
                material,
                material_kind: kind.parse()?,
                lot_number,
                received,
                expiry,
            })
        })
        .collect()
    }

    pub fn lot(&self, material: &str, lot_number: &str) -> Result<Lot> {
        lot_by_number(&self.conn, material, lot_number)?.ok_or_else(|| StoreError::UnknownLot {
            material: material.into(),
            lot_number: lot_number.into(),
        })
    }
}

pub(crate) fn insert_material(conn: &Connection, m: &NewMaterial) -> Result<Material> {
    let name = clean_name("a material name", &m.name)?;
    let ratio = match (m.kind, m.mix_ratio_a_per_b) {
        (MaterialKind::CatalystB, None) => Some(DEFAULT_MIX_RATIO_A_PER_B),
        (MaterialKind::CatalystB, Some(r)) if r.is_finite() && r > 0.0 => Some(r),
        (MaterialKind::CatalystB, Some(r)) => {
            return Err(StoreError::Invalid(format!("mix ratio {r} is not valid; give part A : part B by mass as a number > 0 (10 for 10:1)")))
        }
        (_, Some(_)) => return Err(StoreError::Invalid(format!("only a catalyst_b material has a mix ratio ('{name}' is a {})", m.kind))),
        (_, None) => None,
    };
    if crate::rows::material_id(conn, &name)?.is_some() {
        return Err(StoreError::Invalid(format!(
            "a material named '{name}' already exists"
        )));
    }
    conn.execute(
        "INSERT INTO materials (name, kind, supplier, colour_ref, mix_ratio_a_per_b, created) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
        params![name, m.kind.as_str(), m.supplier, m.colour_ref, ratio, crate::now()],
    )?;
    Ok(Material {
        id: conn.last_insert_rowid(),
        name,
        kind: m.kind,
        supplier: m.supplier.clone(),
        colour_ref: m.colour_ref.clone(),
        mix_ratio_a_per_b: ratio,
    })
}

pub(crate) fn insert_lot(conn: &Connection, lot: &NewLot) -> Result<(Lot, Vec<String>)> {
    let (material_id, kind) = require_material(conn, &lot.material)?;
    let lot_number = clean_name("a lot number", &lot.lot_number)?;
    if let Some(exp) = lot.expiry {
        if exp < lot.received {
            return Err(StoreError::Invalid(format!(
                "lot {lot_number} of {}: expiry {exp} is before the day it was received ({}); check the dates",
                lot.material, lot.received
            )));
        }
    }
    if lot_by_number(conn, &lot.material, &lot_number)?.is_some() {
        return Err(StoreError::Invalid(format!(
            "lot '{lot_number}' of '{}' was already received",
            lot.material
        )));
    }
    conn.execute(
        "INSERT INTO lots (material_id, lot_number, received, expiry, created) VALUES (?1, ?2, ?3, ?4, ?5)",
        params![material_id, lot_number, lot.received, lot.expiry, crate::now()],
    )?;
    let stored = Lot {
        id: conn.last_insert_rowid(),
        material: lot.material.clone(),
        material_kind: kind,
        lot_number,
        received: lot.received,
        expiry: lot.expiry,
    };
    let mut warnings = vec![];
    if stored.is_expired_on(crate::today()) {
        warnings.push(expiry_warning(&stored));
    }
    Ok((stored, warnings))
}

pub(crate) fn expiry_warning(lot: &Lot) -> String {
    format!(
        "lot {} of {} expired on {}; check that it still cures before using it",
        lot.lot_number,
        lot.material,
        lot.expiry.map(|d| d.to_string()).unwrap_or_default()
    )
}
