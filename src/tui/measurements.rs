//! The Measurements screen's work: the list it shows (an import waiting to be stored, the lab's
//! targets, the samples' measurements), the fit range moved with the keys, the single-sample fit
//! (section 6.2: albedo and sigma_t per band by eq. 7) over that range with the model's profile
//! for the plot, and importing a file or capture (crates/measure) on a worker, then storing it
//! as a target or on a cured sample.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Context as _, Result};
use tintlab_fit::forward::ForwardModel;
use tintlab_fit::sample_fit::{fit_measurement, BandFit};
use tintlab_measure::{FitRange, ImportRequest, Measurement};
use tintlab_model::{Band, BANDS};
use tintlab_store::Store;

use super::app::App;
use super::task::Progress;

/// A measurement stored on a sample.
#[derive(Debug, Clone)]
pub struct SampleMeasurement {
    pub label: String,
    pub dilution_set: Option<String>,
    pub measurement: Measurement,
}

/// Every stored sample measurement, oldest first (unreadable ones are skipped with a log line).
pub fn load_sample_measurements(store: &Store) -> Result<Vec<SampleMeasurement>> {
    let mut st = store.connection().prepare(
        "SELECT c.label, s.dilution_set, m.measurement_json FROM measurements m
         JOIN samples s ON s.container_id = m.sample_id JOIN containers c ON c.id = s.container_id
         ORDER BY m.id",
    )?;
    let rows = st.query_map([], |r| {
        Ok((
            r.get::<_, String>(0)?,
            r.get::<_, Option<String>>(1)?,
            r.get::<_, String>(2)?,
        ))
    })?;
    let mut out = Vec::new();
    for row in rows {
        let (label, dilution_set, json) = row?;
        match Measurement::from_json_str(&json) {
            Ok(measurement) => out.push(SampleMeasurement {
                label,
                dilution_set,
                measurement,
            }),
            Err(e) => tracing::warn!("skipping the unreadable measurement of {label}: {e}"),
        }
    }
    Ok(out)
}

/// Where a listed measurement lives.
#[derive(Debug, Clone, PartialEq)]
pub enum Origin {
    /// Imported in this session, not stored yet.
    Imported,
    Target,
    Sample {
        label: String,
        dilution_set: Option<String>,
    },
}

/// One row of the Measurements list.
#[derive(Debug, Clone)]
pub struct Entry<'a> {
    /// Stable key (fits and fit-range moves are kept per key).
    pub key: String,
    pub origin: Origin,
    pub measurement: &'a Measurement,
}

/// The list: the waiting import, the targets, then the sample measurements.
pub fn entries(app: &App) -> Vec<Entry<'_>> {
    let mut out = Vec::new();
    if let Some(i) = &app.meas.imported {
        out.push(Entry {
            key: "import".into(),
            origin: Origin::Imported,
            measurement: &i.measurement,
        });
    }
    for t in &app.lab.targets {
        out.push(Entry {
            key: format!("target:{}", t.name),
            origin: Origin::Target,
            measurement: t,
        });
    }
    let mut seen: BTreeMap<&str, usize> = BTreeMap::new();
    for s in &app.lab.sample_measurements {
        let n = seen.entry(&s.label).or_insert(0);
        *n += 1;
        out.push(Entry {
            key: format!("sample:{}#{n}", s.label),
            origin: Origin::Sample {
                label: s.label.clone(),
                dilution_set: s.dilution_set.clone(),
            },
            measurement: &s.measurement,
        });
    }
    out
}

/// A text prompt at the bottom of the screen.
#[derive(Debug, Clone, PartialEq)]
pub enum PromptKind {
    /// The path of a file or capture to import.
    ImportPath,
    /// Where to store the import: a target, or a cured sample's label.
    StoreAs,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Prompt {
    pub kind: PromptKind,
    pub text: String,
}

/// An import that came back from the worker.
#[derive(Debug, Clone)]
pub struct Imported {
    pub measurement: Measurement,
    /// "capture", "csv" or "measurement".
    pub kind: String,
    pub source: String,
}

/// One band of a single-sample fit, with the model's profile for the plot.
#[derive(Debug, Clone, PartialEq)]
pub struct BandFitView {
    pub fit: BandFit,
    /// The fit range the fit used, mm.
    pub r0_mm: f64,
    pub r1_mm: f64,
    /// (r in mm, model profile) at the measured radii, scaled to the measurement's mean over
    /// the fit range (eq. 9 compares shapes after the same normalisation).
    pub curve: Vec<(f64, f64)>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct FitView {
    pub bands: BTreeMap<Band, Result<BandFitView, String>>,
    pub seconds: f64,
}

/// The Measurements screen's state.
#[derive(Debug, Clone, Default)]
pub struct MeasState {
    pub prompt: Option<Prompt>,
    pub imported: Option<Imported>,
    /// The last import's error, shown until the next import.
    pub import_error: Option<String>,
    /// Fits per entry key.
    pub fits: BTreeMap<String, FitView>,
    /// Fit-range moves per (entry key, band index), in profile points (start, end).
    pub shift: BTreeMap<(String, usize), (i32, i32)>,
}

/// The fit range after the key moves, as indices into the profile.
pub fn fit_indices(r_mm: &[f64], r0: f64, r1: f64, shift: (i32, i32)) -> (usize, usize) {
    let n = r_mm.len();
    if n < 2 {
        return (0, n.saturating_sub(1));
    }
    let i0 = r_mm.iter().position(|r| *r >= r0).unwrap_or(0) as i64 + shift.0 as i64;
    let i1 = r_mm.iter().rposition(|r| *r <= r1).unwrap_or(n - 1) as i64 + shift.1 as i64;
    // At least three points (the fit's minimum) when the profile has them.
    let gap = 2.min(n as i64 - 1);
    let i1 = i1.clamp(gap, n as i64 - 1);
    let i0 = i0.clamp(0, i1 - gap);
    (i0 as usize, i1 as usize)
}

/// `m` with the moved fit ranges (as manual ranges) of the bands that were moved.
pub fn with_moved_ranges(
    m: &Measurement,
    key: &str,
    shift: &BTreeMap<(String, usize), (i32, i32)>,
) -> Measurement {
    let mut out = m.clone();
    for (b, band) in BANDS.iter().enumerate() {
        let Some(s) = shift.get(&(key.to_string(), b)).copied() else {
            continue;
        };
        if s == (0, 0) {
            continue;
        }
        if let Some(bm) = out.bands.get_mut(band) {
            let (i0, i1) = fit_indices(&bm.profile.r_mm, bm.fit_range.r0_mm, bm.fit_range.r1_mm, s);
            bm.fit_range = FitRange::manual(bm.profile.r_mm[i0], bm.profile.r_mm[i1]);
        }
    }
    out
}

/// The single-sample fit of every band of `m` over its fit ranges, with the model curves.
pub fn fit(model: &dyn ForwardModel, m: &Measurement, progress: &Progress) -> FitView {
    let t0 = std::time::Instant::now();
    progress.phase(format!("single-sample fit of {}", m.name), 0);
    let mut bands = BTreeMap::new();
    // The app fits with the default reflectance term (the CLI's `measure fit` offers the others).
    let weighting = tintlab_fit::distance::ReflectanceWeighting::default();
    match fit_measurement(model, m, weighting) {
        Ok(fits) => {
            for (band, f) in fits {
                bands.insert(band, curve(model, m, band, f));
            }
        }
        Err(_) => {
            // One band failing fails them all in fit_measurement: fit band by band to say which.
            for band in BANDS {
                let bm = m.band(band);
                let r = tintlab_fit::sample_fit::fit_band(
                    model,
                    bm,
                    m.reflectance_convention,
                    m.thickness_mm,
                    m.eta,
                    weighting,
                )
                .map_err(|be| be.to_string())
                .and_then(|f| curve(model, m, band, f));
                bands.insert(band, r);
            }
        }
    }
    FitView {
        bands,
        seconds: t0.elapsed().as_secs_f64(),
    }
}

fn curve(
    model: &dyn ForwardModel,
    m: &Measurement,
    band: Band,
    f: BandFit,
) -> Result<BandFitView, String> {
    let bm = m.band(band);
    let slab = tintlab_fit::forward::SlabBand {
        albedo: f.albedo,
        sigma_t_per_mm: f.sigma_t_per_mm,
        thickness_mm: m.thickness_mm,
        eta: m.eta,
    };
    let r = &bm.profile.r_mm;
    let p = model
        .predict(&slab, m.reflectance_convention, r)
        .map_err(|e| e.to_string())?
        .profile;
    let (r0, r1) = (bm.fit_range.r0_mm, bm.fit_range.r1_mm);
    let inside: Vec<usize> = (0..r.len())
        .filter(|i| r[*i] >= r0 && r[*i] <= r1)
        .collect();
    let w =
        tintlab_fit::distance::trapezoid_weights(&inside.iter().map(|i| r[*i]).collect::<Vec<_>>());
    let mean = |v: &[f64]| -> f64 { inside.iter().zip(&w).map(|(i, w)| v[*i] * w).sum() };
    let (mm, mp) = (mean(&bm.profile.value), mean(&p));
    let scale = if mp > 0.0 { mm / mp } else { 1.0 };
    Ok(BandFitView {
        fit: f,
        r0_mm: r0,
        r1_mm: r1,
        curve: r.iter().zip(&p).map(|(r, v)| (*r, v * scale)).collect(),
    })
}

/// The path typed at the prompt: `~/` expanded, surrounding quotes removed (pasted paths).
pub fn prompt_path(text: &str) -> Result<PathBuf, String> {
    let t = text.trim().trim_matches(|c| c == '\'' || c == '"');
    if t.is_empty() {
        return Err("type the path of a capture folder, a capture manifest (capture.toml), a profile .csv or a Measurement .json".into());
    }
    if let Some(rest) = t.strip_prefix("~/") {
        if let Some(home) = std::env::var_os("HOME") {
            return Ok(PathBuf::from(home).join(rest));
        }
    }
    Ok(PathBuf::from(t))
}

/// The forward model for an imported measurement (the profile source it records), or why not.
pub type ModelFor<'a> = dyn Fn(&Measurement) -> Result<Box<dyn ForwardModel>, String> + 'a;

/// Import a file or capture and fit it (the worker's job).
/// Import `path` and fit it with the model `model_for` gives for the imported measurement (the
/// profile source it records).
pub fn import_and_fit(
    model_for: &ModelFor<'_>,
    path: PathBuf,
    progress: &Progress,
) -> Result<(Imported, FitView), String> {
    progress.phase(format!("importing {}", path.display()), 0);
    let (m, report) = tintlab_measure::import_path(&ImportRequest {
        path: path.clone(),
        ..Default::default()
    })
    .map_err(|e| e.to_string())?;
    progress.check()?;
    let model = model_for(&m)?;
    let w = super::task::Watched {
        inner: model.as_ref(),
        progress,
    };
    let f = fit(&w, &m, progress);
    Ok((
        Imported {
            measurement: m,
            kind: report.kind.to_string(),
            source: report.source,
        },
        f,
    ))
}

/// Where the user asked to store an import.
#[derive(Debug, Clone, PartialEq)]
pub enum StoreAs {
    Target(String),
    Sample(String),
}

/// Read the store-as prompt: empty or `target [NAME]` -> a target (named after the
/// measurement by default); anything else is a cured sample's label.
pub fn parse_store_as(text: &str, measurement_name: &str) -> StoreAs {
    let t = text.trim();
    if t.is_empty() || t.eq_ignore_ascii_case("target") {
        return StoreAs::Target(measurement_name.to_string());
    }
    if let Some(name) = t.strip_prefix("target ") {
        return StoreAs::Target(name.trim().to_string());
    }
    StoreAs::Sample(t.to_string())
}

/// Store the import; returns what to tell the user.
pub fn store_import(store: &mut Store, m: &Measurement, to: &StoreAs) -> Result<String> {
    match to {
        StoreAs::Target(name) => {
            if store.target(name).is_ok() {
                anyhow::bail!(
                    "a target named '{name}' exists already; type `target NEW NAME` to store it under another name"
                );
            }
            let mut m = m.clone();
            m.name = name.clone();
            store.save_target(&serde_json::to_value(&m)?)?;
            Ok(format!("stored as the target '{name}'"))
        }
        StoreAs::Sample(label) => {
            let c = store.container(label).with_context(|| {
                format!("no container '{label}': type the label of a cured sample, or `target`")
            })?;
            if c.kind != tintlab_store::ContainerKind::CuredSample {
                anyhow::bail!(
                    "'{label}' is a {}; measurements belong to cured samples (or store it as a target)",
                    c.kind
                );
            }
            let described = store
                .connection()
                .query_row(
                    "SELECT count(*) FROM samples WHERE container_id = ?1",
                    [c.id],
                    |r| r.get::<_, i64>(0),
                )
                .context("cannot read the samples table")?
                > 0;
            if !described {
                store.set_sample(label, m.thickness_mm, None, None)?;
            }
            store.add_measurement(label, &serde_json::to_value(m)?)?;
            // A part poured from a plan's final mix of a recorded recipe is a replica of its
            // target (as `tintlab replica add` records it), ready for the correction.
            match crate::recipe_record::register_replica_from_lineage(store, label, m.thickness_mm)?
            {
                Some(target) => Ok(format!(
                    "stored on the sample {label}, recorded as a replica of the target '{target}'"
                )),
                None => Ok(format!("stored on the sample {label}")),
            }
        }
    }
}
