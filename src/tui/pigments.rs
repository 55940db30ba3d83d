//! The Pigments screen's work: the lab's dilution database as the store keeps it (cured
//! samples with a `dilution_set` and their measurements), the fit quality of the pigment set in
//! use over it (eq. 7 per sample and band, the set's prediction for the sample's composition
//! against its measurement), and a refit of the set from the database (section 6.3, eq. 13) on
//! a worker with live progress and cancel. A refit is shown next to the set in use and stored
//! only when the user saves it; the newest stored set is the one in use (as `--db LAB` picks).

use std::collections::BTreeMap;

use anyhow::{Context as _, Result};
use tintlab_fit::database::{Database, DatabaseSample};
use tintlab_fit::distance::BandTarget;
use tintlab_fit::forward::ForwardModel;
use tintlab_fit::pigment_fit::{fit_pigments, PigmentFitOptions};
use tintlab_measure::Measurement;
use tintlab_model::{PigmentSet, BANDS};
use tintlab_store::Store;

use super::task::Progress;

/// One database sample's quality under a pigment set.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleRow {
    pub name: String,
    /// Its dilution set.
    pub set: String,
    /// Eq. 7 per band (blue..red): the set's prediction against the measurement.
    pub distance: [f64; 5],
    /// Eq. 10 per band, from the samples' individual fits (known after a refit).
    pub confidence: Option<[f64; 5]>,
}

impl SampleRow {
    pub fn worst(&self) -> f64 {
        self.distance.iter().cloned().fold(0.0, f64::max)
    }
}

/// A pigment set's quality over the database.
#[derive(Debug, Clone, PartialEq)]
pub struct SetQuality {
    pub set_name: String,
    pub rows: Vec<SampleRow>,
    pub seconds: f64,
}

impl SetQuality {
    /// Mean over samples and bands of eq. 7.
    pub fn mean_distance(&self) -> f64 {
        let n = self.rows.len() * 5;
        if n == 0 {
            return 0.0;
        }
        self.rows.iter().flat_map(|r| r.distance).sum::<f64>() / n as f64
    }
}

/// A finished refit, not stored yet.
#[derive(Debug, Clone)]
pub struct Refit {
    pub set: PigmentSet,
    pub quality: SetQuality,
    /// The set in use when the refit started.
    pub from_set: String,
    pub provenance: String,
    /// Forward-model evaluations the refit took.
    pub evaluations: usize,
}

/// The Pigments screen's state.
#[derive(Debug, Clone, Default)]
pub struct PigmentsState {
    /// Quality of the set in use (by name), computed when the screen first opens.
    pub quality: Option<SetQuality>,
    /// The last refit, until it is saved or discarded.
    pub refit: Option<Refit>,
    /// Why the quality or the refit could not be computed.
    pub error: Option<String>,
    /// Selected database sample row.
    pub selected: usize,
}

impl PigmentsState {
    /// The quality for `set_name` if it is the one computed.
    pub fn quality_of(&self, set_name: &str) -> Option<&SetQuality> {
        self.quality.as_ref().filter(|q| q.set_name == set_name)
    }
}

/// The lab's dilution database: every measurement of a sample that has a dilution set, with
/// the sample's composition as the store computes it from what went into the container.
pub fn load_database(store: &Store) -> Result<Database> {
    let mut st = store.connection().prepare(
        "SELECT c.label, s.dilution_set, m.measurement_json FROM measurements m
         JOIN samples s ON s.container_id = m.sample_id JOIN containers c ON c.id = s.container_id
         WHERE s.dilution_set IS NOT NULL ORDER BY m.id",
    )?;
    let rows = st.query_map([], |r| {
        Ok((
            r.get::<_, String>(0)?,
            r.get::<_, String>(1)?,
            r.get::<_, String>(2)?,
        ))
    })?;
    let mut samples = Vec::new();
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    for row in rows {
        let (label, set, json) = row?;
        let measurement = Measurement::from_json_str(&json)
            .with_context(|| format!("the stored measurement of sample {label} cannot be read"))?;
        let fractions = store.container(&label)?.pigment_fractions();
        let n = seen.entry(label.clone()).or_insert(0);
        *n += 1;
        let name = if *n == 1 {
            label.clone()
        } else {
            format!("{label} #{n}")
        };
        samples.push(DatabaseSample {
            name,
            set,
            fractions,
            measurement,
        });
    }
    if samples.is_empty() {
        anyhow::bail!(
            "the lab has no dilution database: no measured sample belongs to a dilution set \
             (tintlab demo seeds one; in a real lab set a sample's dilution set with `tintlab db`)"
        );
    }
    Ok(Database::new(
        &format!("dilution database of {}", store.path().display()),
        samples,
    ))
}

/// Eq. 7 per band for every sample, predicted with `set` (progress: one step per sample).
pub fn quality(
    model: &dyn ForwardModel,
    set: &PigmentSet,
    db: &Database,
    progress: &Progress,
) -> Result<SetQuality, String> {
    let t0 = std::time::Instant::now();
    progress.phase(format!("fit quality of {}", set.name), db.samples.len());
    let mut rows = Vec::with_capacity(db.samples.len());
    for s in &db.samples {
        progress.check()?;
        let mix = set.mix(&s.fractions).map_err(|e| {
            format!(
                "sample {}: {e} (the pigment set '{}' lacks a pigment of the database)",
                s.name, set.name
            )
        })?;
        let slabs = tintlab_fit::synth::slabs_of(&mix, s.measurement.thickness_mm, set.eta);
        let mut distance = [0.0; 5];
        for (b, band) in BANDS.iter().enumerate() {
            let target = BandTarget::from_band(
                s.measurement.band(*band),
                s.measurement.reflectance_convention,
                // Eq. 7's total is shown, not a solver's weighted sum: any weighting does.
                tintlab_fit::distance::ReflectanceWeighting::default(),
            )
            .map_err(|e| format!("sample {} band {band}: {e}", s.name))?;
            distance[b] = target
                .distance_of(model, &slabs[b])
                .map_err(|e| format!("sample {} band {band}: {e}", s.name))?
                .total();
        }
        rows.push(SampleRow {
            name: s.name.clone(),
            set: s.set.clone(),
            distance,
            confidence: None,
        });
        progress.step();
    }
    Ok(SetQuality {
        set_name: set.name.clone(),
        rows,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// Refit the pigment set from the database (eq. 13); `in_use` supplies eta and the cure limit.
pub fn refit(
    model: &dyn ForwardModel,
    in_use: &PigmentSet,
    db: &Database,
    stamp: &str,
    progress: &Progress,
) -> Result<Refit, String> {
    progress.phase(
        format!(
            "refit from {} samples: individual fits, then eq. 13 per band",
            db.samples.len()
        ),
        0,
    );
    let opts = PigmentFitOptions {
        eta: in_use.eta,
        max_total_fraction: in_use.max_total_fraction,
        ..PigmentFitOptions::default()
    };
    let fit = fit_pigments(model, db, &opts).map_err(|e| {
        if progress.is_cancelled() {
            super::task::CANCELLED.to_string()
        } else {
            format!("the refit failed: {e}")
        }
    })?;
    let mut set = fit.set.clone();
    set.name = format!("refit {stamp}");
    let rows = fit
        .samples
        .iter()
        .map(|q| {
            let mut distance = [0.0; 5];
            let mut confidence = [0.0; 5];
            for (b, band) in BANDS.iter().enumerate() {
                distance[b] = q.bands[band].distance;
                confidence[b] = q.bands[band].confidence;
            }
            SampleRow {
                name: q.name.clone(),
                set: q.set.clone(),
                distance,
                confidence: Some(confidence),
            }
        })
        .collect();
    Ok(Refit {
        provenance: format!(
            "{} (refitted in the app from the set in use '{}')",
            set.source.clone().unwrap_or_default(),
            in_use.name
        ),
        quality: SetQuality {
            set_name: set.name.clone(),
            rows,
            seconds: fit.seconds,
        },
        set,
        from_set: in_use.name.clone(),
        evaluations: progress.snapshot().3,
    })
}
