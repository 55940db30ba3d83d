//! A target's history: every replica made for it, in order, with its distance to the
//! target (eq. 7 summed over bands, measured vs measured; `tintlab_fit::correct`) and the recipe
//! it was made to, loaded with the lab snapshot so the Targets screen can show convergence.

use std::collections::BTreeMap;

use anyhow::Result;
use tintlab_measure::Measurement;
use tintlab_store::Store;

/// One replica of a target.
#[derive(Debug, Clone, PartialEq)]
pub struct HistoryRow {
    /// The sample's label.
    pub sample: String,
    /// The stored recipe's name, when it was made to a stored recipe.
    pub recipe_name: Option<String>,
    /// The planned recipe's pigment mass fractions.
    pub planned: BTreeMap<String, f64>,
    /// As made, from the weighings.
    pub as_made: BTreeMap<String, f64>,
    /// Distance to the target (`None`: not measured yet, or the measurement is unreadable).
    pub distance: Option<f64>,
    /// Why there is no distance.
    pub note: Option<String>,
}

/// The history of every target that has replicas, by target name.
pub fn load(store: &Store, targets: &[Measurement]) -> Result<BTreeMap<String, Vec<HistoryRow>>> {
    let mut out = BTreeMap::new();
    for t in targets {
        let Ok(replicas) = store.replicas_of(&t.name) else {
            continue;
        };
        if replicas.is_empty() {
            continue;
        }
        let rows = replicas
            .into_iter()
            .map(|r| {
                let planned = r
                    .recipe
                    .get("fractions")
                    .and_then(|f| serde_json::from_value::<BTreeMap<String, f64>>(f.clone()).ok())
                    .unwrap_or_default();
                let (distance, note) = match &r.measurement {
                    None => (None, Some("not measured yet".to_string())),
                    Some(v) => match Measurement::from_json_str(&v.to_string())
                        .map_err(|e| e.to_string())
                        .and_then(|m| {
                            tintlab_fit::correct::replica_distance(t, &m).map_err(|e| e.to_string())
                        }) {
                        Ok(d) => (Some(d), None),
                        Err(e) => (None, Some(e)),
                    },
                };
                HistoryRow {
                    sample: r.sample,
                    recipe_name: r.recipe_name,
                    planned,
                    as_made: r.as_made,
                    distance,
                    note,
                }
            })
            .collect();
        out.insert(t.name.clone(), rows);
    }
    Ok(out)
}
