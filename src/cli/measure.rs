//! `tintlab measure show|import`: read a Measurement back, or run the import pipeline on a
//! capture folder, a profile CSV or a Measurement file and report per band the reflectance, the
//! fit range and a quality flag (crate `tintlab-measure`).

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{bail, Context as _, Result};
use clap::{Args, Subcommand};
use serde::Serialize;
use tintlab_measure::{import_path, ImportRequest, Measurement};
use tintlab_model::Band;

use super::{emit, Context};

#[derive(Debug, Args)]
pub struct MeasureArgs {
    #[command(subcommand)]
    pub command: MeasureCommand,
}

#[derive(Debug, Subcommand)]
pub enum MeasureCommand {
    /// Print a Measurement JSON file (validated) as a table, or as JSON with --json.
    Show(ShowArgs),
    /// Import a device capture folder (capture.toml), a profile CSV or a Measurement JSON file.
    Import(ImportArgs),
    /// Fit the forward model to every band of one measurement (paper section 6.2): albedo,
    /// sigma_t, sigma_s, sigma_a per band and the residual of eq. 7.
    Fit(super::pigments::MeasureFitArgs),
}

#[derive(Debug, Args)]
pub struct ShowArgs {
    /// The Measurement JSON file.
    pub file: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct ImportArgs {
    /// A capture folder (with capture.toml or capture.json), a capture manifest, a profile CSV
    /// (r_mm plus one column per band) or a Measurement JSON file.
    pub path: PathBuf,
    /// Write the Measurement JSON here.
    #[arg(long, value_name = "FILE.json")]
    pub out: Option<PathBuf>,
    /// Replace --out if it exists (never one of the import's own files).
    #[arg(long)]
    pub force: bool,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Override a band's fit range, e.g. --fit-range blue=1.2:6.5 (mm); repeatable.
    #[arg(long = "fit-range", value_name = "BAND=R0:R1")]
    pub fit_range: Vec<String>,
    /// Tolerance of the automatic fit range: allowed deviation of log(r R) from a line (natural log).
    #[arg(long, default_value_t = 0.05)]
    pub tolerance: f64,
    /// Profile CSV only: reflectance side file (band,reflectance or wavelength_nm,reflectance).
    #[arg(long, value_name = "FILE.csv")]
    pub reflectance: Option<PathBuf>,
    /// Profile CSV only: sample thickness in mm, or "inf" for semi-infinite (overrides the file).
    #[arg(long, value_name = "MM|inf")]
    pub thickness: Option<String>,
    /// Profile CSV only: LED band definitions for spectra (default: the shipped data/bands.json).
    #[arg(long, value_name = "FILE.json")]
    pub bands: Option<PathBuf>,
    /// Capture only: where merged exposure stacks are saved as OpenEXR (default: <capture>/hdr).
    #[arg(long, value_name = "DIR")]
    pub hdr_dir: Option<PathBuf>,
}

pub fn run(args: &MeasureArgs, _ctx: &Context) -> Result<()> {
    match &args.command {
        MeasureCommand::Show(a) => show(a),
        MeasureCommand::Import(a) => import(a),
        MeasureCommand::Fit(a) => super::pigments::measure_fit(a),
    }
}

fn show(a: &ShowArgs) -> Result<()> {
    let m = Measurement::read(&a.file)?;
    emit(a.json, &m, || human_measurement(&m))
}

fn fmt_thickness(t: Option<f64>) -> String {
    t.map_or("semi-infinite".into(), |d| format!("{d} mm"))
}

fn human_measurement(m: &Measurement) -> String {
    let mut s = format!(
        "{}\n  thickness {}, eta {}, reflectance convention {}\n",
        m.name,
        fmt_thickness(m.thickness_mm),
        m.eta,
        m.reflectance_convention.name()
    );
    s += "  band     reflectance   profile (mm)     points   fit range (mm)        quality\n";
    for (b, bm) in &m.bands {
        let p = &bm.profile;
        s += &format!(
            "  {:<8} {:<13} {:>6.2} - {:<6.2}  {:>6}   {:>6.2} - {:<6.2} {:<6} {:?}\n",
            b.name(),
            format!("{:.4}", bm.reflectance),
            p.r_mm[0],
            p.r_mm[p.len() - 1],
            p.len(),
            bm.fit_range.r0_mm,
            bm.fit_range.r1_mm,
            format!("{:?}", bm.fit_range.source).to_lowercase(),
            bm.quality.flag
        );
        for n in &bm.quality.notes {
            s += &format!("           note: {n}\n");
        }
    }
    let pv = &m.provenance;
    for (k, v) in [
        ("sample", &pv.sample_id),
        ("target", &pv.target_id),
        ("date", &pv.date),
        ("operator", &pv.operator),
        ("device", &pv.device_id),
        ("calibration", &pv.calibration_id),
        ("importer", &pv.importer),
    ] {
        if let Some(v) = v {
            s += &format!("  {k}: {v}\n");
        }
    }
    s += &match pv.fibre_diameter_mm {
        Some(d) if d > 0.0 => format!("  profile source: fibre of {d} mm diameter\n"),
        Some(_) => "  profile source: pencil beam (0 mm)\n".to_string(),
        None => {
            "  profile source: not recorded (fits assume the device's 1 mm fibre)\n".to_string()
        }
    };
    if !pv.source_files.is_empty() {
        s += &format!(
            "  {} source file(s) with SHA-256 hashes (see --json)\n",
            pv.source_files.len()
        );
    }
    s.trim_end().to_string()
}

fn parse_fit_range(s: &str) -> Result<(Band, [f64; 2])> {
    let (b, r) = s
        .split_once('=')
        .with_context(|| format!("--fit-range {s}: write BAND=R0:R1, e.g. blue=1.2:6.5 (mm)"))?;
    let band = Band::parse(b.trim()).with_context(|| {
        format!("--fit-range {s}: unknown band '{b}' (blue, cyan, green, orange, red)")
    })?;
    let (r0, r1) = r
        .split_once(':')
        .with_context(|| format!("--fit-range {s}: write R0:R1 in mm, e.g. 1.2:6.5"))?;
    let r0: f64 = r0
        .trim()
        .parse()
        .with_context(|| format!("--fit-range {s}: '{r0}' is not a number"))?;
    let r1: f64 = r1
        .trim()
        .parse()
        .with_context(|| format!("--fit-range {s}: '{r1}' is not a number"))?;
    if !(r0.is_finite() && r1.is_finite() && r0 < r1) {
        bail!("--fit-range {s}: need r0 < r1 (mm)");
    }
    Ok((band, [r0, r1]))
}

/// The forward-model options for fitting `m`: `--fibre-mm` when given, else the fibre the
/// measurement records (`provenance.fibre_diameter_mm`, written by the capture import), else the
/// device's 1 mm. Returns the options and the diameter used (0 = pencil beam).
pub(crate) fn model_args_for(
    a: &super::pigments::ModelArgs,
    m: &Measurement,
) -> (super::pigments::ModelArgs, f64) {
    let d = a
        .fibre_mm
        .or(m.provenance.fibre_diameter_mm)
        .unwrap_or(tintlab_fit::source::DEFAULT_FIBRE_DIAMETER_MM);
    (
        super::pigments::ModelArgs {
            fibre_mm: Some(d),
            ..a.clone()
        },
        d,
    )
}

/// [`model_args_for`] for a set of measurements fitted with one model (a database): the fibre
/// they all record, refused when they record different ones (the forward model has one source).
pub(crate) fn model_args_for_all<'a>(
    a: &super::pigments::ModelArgs,
    measurements: impl IntoIterator<Item = &'a Measurement>,
) -> Result<(super::pigments::ModelArgs, f64)> {
    let mut recorded: Vec<f64> = Vec::new();
    if a.fibre_mm.is_none() {
        for m in measurements {
            if let Some(d) = m.provenance.fibre_diameter_mm {
                if !recorded.contains(&d) {
                    recorded.push(d);
                }
            }
        }
    }
    if recorded.len() > 1 {
        bail!(
            "the measurements record different profile fibres ({} mm); pass --fibre-mm to fit them with one",
            recorded
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(" mm, ")
        );
    }
    let d = a
        .fibre_mm
        .or(recorded.first().copied())
        .unwrap_or(tintlab_fit::source::DEFAULT_FIBRE_DIAMETER_MM);
    Ok((
        super::pigments::ModelArgs {
            fibre_mm: Some(d),
            ..a.clone()
        },
        d,
    ))
}

pub(crate) fn parse_thickness(s: &str) -> Result<Option<f64>> {
    let t = s.trim().to_ascii_lowercase();
    if ["inf", "infinite", "semi-infinite"].contains(&t.as_str()) {
        return Ok(None);
    }
    let d: f64 = t
        .parse()
        .with_context(|| format!("thickness '{s}': give mm (e.g. 10) or inf for semi-infinite"))?;
    tintlab_model::check_thickness_mm(d).map_err(anyhow::Error::msg)?;
    Ok(Some(d))
}

#[derive(Serialize)]
struct ImportOutput<'a> {
    #[serde(flatten)]
    report: &'a tintlab_measure::ImportReport,
    out: Option<String>,
}

fn import(a: &ImportArgs) -> Result<()> {
    if !(a.tolerance.is_finite() && a.tolerance > 0.0) {
        bail!(
            "--tolerance {}: give a positive tolerance in natural-log units (0.05 = 5 %)",
            a.tolerance
        );
    }
    let mut overrides = BTreeMap::new();
    for s in &a.fit_range {
        let (b, r) = parse_fit_range(s)?;
        overrides.insert(b, r);
    }
    let bands = match &a.bands {
        Some(p) => Some(tintlab_measure::bands::BandSet::read(p)?),
        None => None,
    };
    let req = ImportRequest {
        path: a.path.clone(),
        hdr_dir: a.hdr_dir.clone(),
        fit_overrides: overrides,
        fit: Some(tintlab_measure::FitRangeOptions {
            tolerance: a.tolerance,
            ..Default::default()
        }),
        reflectance_file: a.reflectance.clone(),
        thickness_mm: a.thickness.as_deref().map(parse_thickness).transpose()?,
        bands,
    };
    // A capture folder's manifest is an input too (the folder itself is not a file).
    let manifests = ["capture.toml", "capture.json"].map(|n| a.path.join(n));
    if let Some(out) = &a.out {
        super::check_out(out, a.force, &[&a.path, &manifests[0], &manifests[1]])?;
    }
    let (m, report) = import_path(&req)?;
    if let Some(out) = &a.out {
        // Every file the import read (the manifest, images, side files) is an input.
        let read: Vec<PathBuf> = m
            .provenance
            .source_files
            .iter()
            .map(|f| PathBuf::from(&f.path))
            .collect();
        let mut inputs: Vec<&std::path::Path> = read.iter().map(|p| p.as_path()).collect();
        inputs.push(&a.path);
        inputs.extend(manifests.iter().map(|p| p.as_path()));
        inputs.extend(a.reflectance.as_deref());
        inputs.extend(a.bands.as_deref());
        m.validate().map_err(|e| e.in_file(out))?;
        super::write_out(
            out,
            a.force,
            &inputs,
            (m.to_json_string() + "\n").as_bytes(),
        )?;
    }
    let output = ImportOutput {
        report: &report,
        out: a.out.as_ref().map(|p| p.display().to_string()),
    };
    emit(a.json, &output, || {
        let mut s = format!(
            "imported {} ({}): {}\n",
            report.source,
            report.kind,
            human_measurement(&m)
        );
        for (b, r) in &report.bands {
            if let Some(c) = &r.capture {
                s += &format!(
                    "\n  {b}: LED drift {:+.2} %, reference patches agree within {:.2} %",
                    (c.led_drift - 1.0) * 100.0,
                    c.reference_spread * 100.0
                );
            }
        }
        if let Some(out) = &a.out {
            s += &format!("\nwrote {}", out.display());
        }
        s
    })
}
