//! One entry point for `tintlab measure import DIR|FILE`: a capture folder or manifest, a
//! profile CSV, or a Measurement JSON file, each turned into a validated Measurement plus a
//! per-band report (reflectance, fit range, quality).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;
use tintlab_model::Band;

use crate::bands::BandSet;
use crate::capture::{import_capture_path, BandDiagnostics, ImportOptions};
use crate::error::{MeasureError, Result};
use crate::fit_range::{FitRange, FitRangeOptions};
use crate::manifest::MANIFEST_NAMES;
use crate::measurement::{Measurement, Quality, ReflectanceConvention};
use crate::plain::{import_profile_csv, PlainOptions};

/// What to import and how.
#[derive(Debug, Clone, Default)]
pub struct ImportRequest {
    pub path: PathBuf,
    /// Where merged exposure stacks go; default `<capture>/hdr`.
    pub hdr_dir: Option<PathBuf>,
    pub fit_overrides: BTreeMap<Band, [f64; 2]>,
    pub fit: Option<FitRangeOptions>,
    /// Plain files: a reflectance side file.
    pub reflectance_file: Option<PathBuf>,
    /// Plain files: thickness override (Some(None) = semi-infinite).
    pub thickness_mm: Option<Option<f64>>,
    /// Plain files: band definitions for spectra (default: the shipped data/bands.json).
    pub bands: Option<BandSet>,
}

/// The per-band summary printed by `measure import`.
#[derive(Debug, Clone, Serialize)]
pub struct BandReport {
    pub reflectance: f64,
    pub reflectance_std_error: Option<f64>,
    pub fit_range: FitRange,
    pub profile_points: usize,
    pub profile_r_mm: [f64; 2],
    pub quality: Quality,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub capture: Option<BandDiagnostics>,
}

#[derive(Debug, Clone, Serialize)]
pub struct ImportReport {
    /// "capture", "csv" or "measurement".
    pub kind: &'static str,
    pub source: String,
    pub name: String,
    pub reflectance_convention: ReflectanceConvention,
    pub thickness_mm: Option<f64>,
    /// The profile fibre's diameter the measurement records, mm (0 = pencil beam; None = not
    /// recorded).
    pub fibre_diameter_mm: Option<f64>,
    pub bands: BTreeMap<Band, BandReport>,
}

/// Import whatever `req.path` is.
pub fn import_path(req: &ImportRequest) -> Result<(Measurement, ImportReport)> {
    let p = &req.path;
    if !p.exists() {
        return Err(MeasureError::file(
            p,
            "does not exist; give a capture folder, a capture manifest, a profile CSV or a Measurement JSON file",
        ));
    }
    let fit = req.fit.clone().unwrap_or_default();
    let file_name = p.file_name().and_then(|s| s.to_str()).unwrap_or("");
    let ext = crate::image::extension(p);
    let (kind, m, diags) = if p.is_dir() || MANIFEST_NAMES.contains(&file_name) {
        let dir = if p.is_dir() {
            p.clone()
        } else {
            p.parent().map(Path::to_path_buf).unwrap_or_default()
        };
        let opts = ImportOptions {
            hdr_dir: Some(req.hdr_dir.clone().unwrap_or_else(|| dir.join("hdr"))),
            fit,
            fit_overrides: req.fit_overrides.clone(),
            ..Default::default()
        };
        let (m, d) = import_capture_path(p, &opts)?;
        ("capture", m, Some(d))
    } else if ext == "csv" {
        let opts = PlainOptions {
            reflectance_file: req.reflectance_file.clone(),
            thickness_mm: req.thickness_mm,
            bands: req.bands.clone().unwrap_or_else(BandSet::shipped),
            fit,
            fit_overrides: req.fit_overrides.clone(),
        };
        ("csv", import_profile_csv(p, &opts)?, None)
    } else if ext == "json" {
        let mut m = Measurement::read(p)?;
        for (b, [r0, r1]) in &req.fit_overrides {
            let f = FitRange::manual(*r0, *r1);
            f.validate_for(&m.bands[b].profile)
                .map_err(|e| MeasureError::file(p, format!("band {b}: manual {e}")))?;
            m.bands.get_mut(b).expect("validated").fit_range = f;
        }
        ("measurement", m, None)
    } else {
        return Err(MeasureError::file(
            p,
            "is not something tintlab imports: give a capture folder (with capture.toml), a profile .csv or a Measurement .json",
        ));
    };
    let report = ImportReport {
        kind,
        source: p.display().to_string(),
        name: m.name.clone(),
        reflectance_convention: m.reflectance_convention,
        thickness_mm: m.thickness_mm,
        fibre_diameter_mm: m.provenance.fibre_diameter_mm,
        bands: m
            .bands
            .iter()
            .map(|(b, bm)| {
                (
                    *b,
                    BandReport {
                        reflectance: bm.reflectance,
                        reflectance_std_error: bm.reflectance_std_error,
                        fit_range: bm.fit_range.clone(),
                        profile_points: bm.profile.len(),
                        profile_r_mm: [bm.profile.r_mm[0], bm.profile.r_mm[bm.profile.len() - 1]],
                        quality: bm.quality.clone(),
                        capture: diags.as_ref().map(|d| d[b].clone()),
                    },
                )
            })
            .collect(),
    };
    Ok((m, report))
}
