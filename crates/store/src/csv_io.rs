//! CSV export and import of the inventory for the lab's spreadsheet users: lots (with their
//! materials) and containers (label, kind, state, mass, composition). Import is one transaction:
//! any bad row leaves the database unchanged, and the error names the row. Rows already present
//! with the same contents are skipped, so importing the same file twice is harmless. Lineage and
//! weighings are not part of the spreadsheet view; an imported container starts with an opening
//! balance.

use std::collections::BTreeMap;
use std::io::{Read, Write};

use chrono::NaiveDate;
use serde::{Deserialize, Serialize};

use crate::containers::{apply_movement, insert_container, opening_components};
use crate::domain::*;
use crate::error::{Result, StoreError};
use crate::materials::{insert_lot, insert_material};
use crate::rows::{container_row, lot_by_number, material_id};
use crate::Store;

pub const LOT_COLUMNS: &[&str] = &[
    "material",
    "kind",
    "supplier",
    "colour_ref",
    "mix_ratio_a_per_b",
    "lot_number",
    "received",
    "expiry",
];
pub const CONTAINER_COLUMNS: &[&str] = &[
    "label",
    "kind",
    "state",
    "mass_g",
    "composition",
    "location",
    "made_by",
    "note",
];

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LotRow {
    pub material: String,
    pub kind: MaterialKind,
    pub supplier: Option<String>,
    pub colour_ref: Option<String>,
    pub mix_ratio_a_per_b: Option<f64>,
    pub lot_number: String,
    pub received: NaiveDate,
    pub expiry: Option<NaiveDate>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContainerRow {
    pub label: String,
    pub kind: ContainerKind,
    pub state: ContainerState,
    pub mass_g: f64,
    /// `material=fraction;material=fraction`, mass fractions of the whole contents.
    pub composition: String,
    pub location: Option<String>,
    pub made_by: Option<String>,
    pub note: Option<String>,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ImportSummary {
    pub materials_added: usize,
    pub lots_added: usize,
    pub containers_added: usize,
    pub skipped_unchanged: usize,
    pub warnings: Vec<String>,
}

/// `white=0.05;base=0.95`, the composition cell. Fractions are written with 17 significant
/// digits so that an export re-imports to the same nanograms.
pub fn format_composition(fractions: &BTreeMap<String, f64>) -> String {
    fractions
        .iter()
        .map(|(m, f)| format!("{m}={f:.17e}"))
        .collect::<Vec<_>>()
        .join(";")
}

/// Parse a composition cell; an empty cell is an empty composition.
pub fn parse_composition(cell: &str) -> std::result::Result<BTreeMap<String, f64>, String> {
    let mut out = BTreeMap::new();
    for part in cell.split(';').map(str::trim).filter(|p| !p.is_empty()) {
        let (name, value) = part
            .split_once('=')
            .ok_or_else(|| format!("'{part}' is not material=fraction (e.g. white=0.05)"))?;
        let name = name.trim();
        if name.is_empty() {
            return Err(format!("'{part}' has no material name"));
        }
        let f: f64 = value
            .trim()
            .parse()
            .map_err(|_| format!("'{}' is not a number in '{part}'", value.trim()))?;
        if !f.is_finite() || !(0.0..=1.0).contains(&f) {
            return Err(format!(
                "the fraction of {name} is {f}; use a mass fraction between 0 and 1 (0.05 = 5 %)"
            ));
        }
        if out.insert(name.to_string(), f).is_some() {
            return Err(format!("{name} appears twice"));
        }
    }
    Ok(out)
}

fn csv_err(path: &str, e: impl std::fmt::Display) -> StoreError {
    StoreError::Csv {
        path: path.to_string(),
        message: e.to_string(),
    }
}

fn row_err(path: &str, line: u64, e: impl std::fmt::Display) -> StoreError {
    StoreError::Csv {
        path: path.to_string(),
        message: format!("line {line}: {e}"),
    }
}

impl Store {
    pub fn export_lots(&self, out: impl Write) -> Result<()> {
        let materials: BTreeMap<String, Material> = self
            .materials()?
            .into_iter()
            .map(|m| (m.name.clone(), m))
            .collect();
        let mut w = csv::Writer::from_writer(out);
        for lot in self.lots()? {
            let m = &materials[&lot.material];
            w.serialize(LotRow {
                material: lot.material.clone(),
                kind: m.kind,
                supplier: m.supplier.clone(),
                colour_ref: m.colour_ref.clone(),
                mix_ratio_a_per_b: m.mix_ratio_a_per_b,
                lot_number: lot.lot_number,
                received: lot.received,
                expiry: lot.expiry,
            })
            .map_err(|e| csv_err("lots", e))?;
        }
        w.flush().map_err(|e| csv_err("lots", e))?;
        Ok(())
    }

    pub fn export_containers(&self, out: impl Write) -> Result<()> {
        let mut w = csv::Writer::from_writer(out);
        for c in self.containers()? {
            w.serialize(ContainerRow {
                composition: format_composition(&c.composition()),
                label: c.label,
                kind: c.kind,
                state: c.state,
                mass_g: c.mass_g,
                location: c.location,
                made_by: c.made_by,
                note: c.note,
            })
            .map_err(|e| csv_err("containers", e))?;
        }
        w.flush().map_err(|e| csv_err("containers", e))?;
        Ok(())
    }

    /// Import lots (creating their materials when new). `name` labels errors (the file name).
    pub fn import_lots(&mut self, input: impl Read, name: &str) -> Result<ImportSummary> {
        let rows = read_rows::<LotRow>(input, name, LOT_COLUMNS)?;
        self.write(|tx| {
            let mut s = ImportSummary::default();
            for (line, r) in rows {
                let e = |m: String| row_err(name, line, m);
                match material_id(tx, &r.material)? {
                    Some((_, kind)) if kind != r.kind => {
                        return Err(e(format!(
                            "material '{}' exists as {kind}, not {}",
                            r.material, r.kind
                        )))
                    }
                    Some(_) => {}
                    None => {
                        insert_material(
                            tx,
                            &NewMaterial {
                                name: r.material.clone(),
                                kind: r.kind,
                                supplier: r.supplier.clone(),
                                colour_ref: r.colour_ref.clone(),
                                mix_ratio_a_per_b: r.mix_ratio_a_per_b,
                            },
                        )
                        .map_err(|x| e(x.to_string()))?;
                        s.materials_added += 1;
                    }
                }
                match lot_by_number(tx, &r.material, r.lot_number.trim())? {
                    Some(l) if l.received == r.received && l.expiry == r.expiry => {
                        s.skipped_unchanged += 1
                    }
                    Some(_) => {
                        return Err(e(format!(
                            "lot {} of {} exists with other dates",
                            r.lot_number, r.material
                        )));
                    }
                    None => {
                        let (_, w) = insert_lot(
                            tx,
                            &NewLot {
                                material: r.material.clone(),
                                lot_number: r.lot_number.clone(),
                                received: r.received,
                                expiry: r.expiry,
                            },
                        )
                        .map_err(|x| e(x.to_string()))?;
                        s.warnings.extend(w);
                        s.lots_added += 1;
                    }
                }
            }
            Ok(s)
        })
    }

    /// Import containers with their mass and composition as opening balances.
    pub fn import_containers(&mut self, input: impl Read, name: &str) -> Result<ImportSummary> {
        let rows = read_rows::<ContainerRow>(input, name, CONTAINER_COLUMNS)?;
        self.write(|tx| {
            let mut s = ImportSummary::default();
            for (line, r) in rows {
                let e = |m: String| row_err(name, line, m);
                let fractions = parse_composition(&r.composition).map_err(|m| e(format!("composition: {m}")))?;
                let sum: f64 = fractions.values().sum();
                if r.mass_g > 0.0 && !(sum > 1.0 - 1e-9 && sum < 1.0 + 1e-9) {
                    return Err(e(format!(
                        "composition sums to {:.6} %, not 100 %; list every material, base included",
                        sum * 100.0
                    )));
                }
                if let Some(existing) = container_row(tx, r.label.trim())? {
                    let same = existing.kind == r.kind
                        && existing.state == r.state
                        && crate::mass::nonneg_g_to_ng("mass_g", r.mass_g).ok() == Some(existing.mass_ng);
                    if same {
                        s.skipped_unchanged += 1;
                        continue;
                    }
                    return Err(e(format!("container '{}' already exists with other contents", r.label.trim())));
                }
                let spec = NewContainer { kind: r.kind, location: r.location.clone(), made_by: r.made_by.clone(), note: r.note.clone() };
                let id = insert_container(tx, &r.label, &spec).map_err(|x| e(x.to_string()))?;
                if r.mass_g != 0.0 {
                    let deltas = opening_components(tx, &OpeningContents { mass_g: r.mass_g, fractions, remainder: None })
                        .map_err(|x| e(x.to_string()))?;
                    apply_movement(tx, id, "opening", None, &deltas)?;
                }
                match r.state {
                    ContainerState::Open => {}
                    ContainerState::UsedUp | ContainerState::Discarded if r.mass_g != 0.0 => {
                        return Err(e(format!("a {} container must have mass_g 0", r.state)));
                    }
                    st => {
                        tx.execute("UPDATE containers SET state = ?2 WHERE id = ?1", rusqlite::params![id, st.as_str()])?;
                    }
                }
                s.containers_added += 1;
            }
            Ok(s)
        })
    }
}

/// A row that does not read, said in the file's terms: which column, what it must hold.
fn explain(e: &csv::Error, rec: &csv::StringRecord, headers: &csv::StringRecord) -> String {
    // Dates fail inside their parser, which names no column: find the one that is no date.
    for (h, v) in headers.iter().zip(rec.iter()) {
        if matches!(h, "received" | "expiry")
            && !v.is_empty()
            && NaiveDate::parse_from_str(v, "%Y-%m-%d").is_err()
        {
            return format!(
                "column '{h}': '{v}' is not a date; dates are written YYYY-MM-DD, e.g. 2026-03-01 (leave expiry empty for none)"
            );
        }
    }
    let csv::ErrorKind::Deserialize { err, .. } = e.kind() else {
        return e.to_string();
    };
    let Some(column) = err.field().and_then(|i| headers.get(i as usize)) else {
        return err.to_string();
    };
    let hint = match column {
        "received" | "expiry" => {
            " (dates are written YYYY-MM-DD, e.g. 2026-03-01; leave expiry empty for none)"
        }
        "mass_g" | "mix_ratio_a_per_b" => " (a plain number, e.g. 12.5)",
        "kind" | "state" => " (see the column's values in `tintlab stock export`)",
        _ => "",
    };
    format!("column '{column}': {}{hint}", err.kind())
}

fn read_rows<T: serde::de::DeserializeOwned>(
    input: impl Read,
    name: &str,
    columns: &[&str],
) -> Result<Vec<(u64, T)>> {
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(input);
    let headers = rdr.headers().map_err(|e| csv_err(name, e))?.clone();
    for c in columns {
        if !headers.iter().any(|h| h == *c) {
            return Err(csv_err(
                name,
                format!(
                    "missing column '{c}'; the header must name: {}",
                    columns.join(",")
                ),
            ));
        }
    }
    let mut out = vec![];
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_err(name, e))?;
        match rec.deserialize::<T>(Some(&headers)) {
            Ok(r) => out.push(r),
            Err(e) => {
                let line = rec.position().map(|p| p.line()).unwrap_or(0);
                return Err(row_err(name, line, explain(&e, &rec, &headers)));
            }
        }
    }
    // Line numbers as a person counts them in the file: the header is line 1.
    Ok(out
        .into_iter()
        .enumerate()
        .map(|(i, r)| (i as u64 + 2, r))
        .collect())
}
