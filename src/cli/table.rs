//! `tintlab table build|check|lookup|invert`: the Monte Carlo reflectance tables.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result};
use clap::{Args, Subcommand};
use serde_json::json;
use tintlab_optics::reflectance_table::{
    self, BuildSpec, Convention, FineRegion, ReflectanceTables, TopSpec, SHIPPED_FILE_NAME,
};

use super::mc::parse_thickness;
use super::{emit, Context};

#[derive(Debug, Args)]
pub struct TableArgs {
    #[command(subcommand)]
    pub command: TableCommand,
}

#[derive(Debug, Subcommand)]
pub enum TableCommand {
    /// Rebuild both tables (device_45_0 and normal_diffuse_sce) by Monte Carlo (minutes, all cores),
    /// or one of them (--convention, keeping the other and the profiles from --base).
    Build(BuildArgs),
    /// Add albedo nodes inside the last albedo interval (0.99941-0.99999) of one convention's
    /// thick columns by Monte Carlo, copying everything else from --base.
    RefineTop(RefineTopArgs),
    /// Re-simulate random table entries and report the largest deviation in standard errors.
    Check(CheckArgs),
    /// Interpolated reflectance at an albedo and optical thickness.
    Lookup(LookupArgs),
    /// The albedo that gives a reflectance at an optical thickness.
    Invert(InvertArgs),
}

#[derive(Debug, Args)]
pub struct TableFileArg {
    /// Table file to use (default: the lab data directory's tables/reflectance_tables.json, else
    /// the embedded tables; see `tintlab info`).
    #[arg(long, value_name = "FILE")]
    pub table: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct BuildArgs {
    /// Directory to write reflectance_tables.json into (default: the current directory). To use
    /// the tables, put the file in the lab's data directory's tables/ (see `tintlab info`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Replace reflectance_tables.json in that directory if it exists.
    #[arg(long)]
    pub force: bool,
    /// Base random seed.
    #[arg(long, default_value_t = BuildSpec::default().seed)]
    pub seed: u64,
    /// Albedo nodes (uniform in sqrt(1 - albedo)).
    #[arg(long = "albedo-nodes", default_value_t = BuildSpec::default().n_albedo)]
    pub albedo_nodes: usize,
    /// Optical-thickness nodes, the semi-infinite one included (uniform in ln tau).
    #[arg(long = "tau-nodes", default_value_t = BuildSpec::default().n_tau)]
    pub tau_nodes: usize,
    /// Largest albedo node (the nodes are uniform in sqrt(1 - albedo) from 0 up to it).
    #[arg(long = "albedo-max", default_value_t = BuildSpec::default().albedo_max)]
    pub albedo_max: f64,
    /// Target standard error of each entry relative to its value.
    #[arg(long = "target-se", default_value_t = BuildSpec::default().target_relative_se)]
    pub target_se: f64,
    /// Photons every normal-beam cell runs at least, for its radial profile.
    #[arg(long = "profile-min-photons", default_value_t = BuildSpec::default().profile_min_photons)]
    pub profile_min_photons: u64,
    /// Build the reflectance totals only, without the radial profiles.
    #[arg(long = "no-profiles")]
    pub no_profiles: bool,
    /// Rebuild only this convention (device_45_0 or normal_diffuse_sce) and keep the other one
    /// and the radial profiles from --base.
    #[arg(long, value_parser = parse_convention, requires = "base")]
    pub convention: Option<Convention>,
    /// The table file a --convention rebuild keeps the rest from (same grid).
    #[arg(long, value_name = "FILE", requires = "convention")]
    pub base: Option<PathBuf>,
    /// Lower relative standard error inside the region given by --fine-albedo-min/-max and
    /// --fine-tau-min/-max (e.g. 0.0005 where fits need the table most).
    #[arg(long = "fine-se")]
    pub fine_se: Option<f64>,
    /// Smallest albedo node of the fine region.
    #[arg(long = "fine-albedo-min", default_value_t = 0.0, requires = "fine_se")]
    pub fine_albedo_min: f64,
    /// Largest albedo node of the fine region.
    #[arg(long = "fine-albedo-max", default_value_t = 1.0, requires = "fine_se")]
    pub fine_albedo_max: f64,
    /// Smallest optical-thickness node of the fine region.
    #[arg(long = "fine-tau-min", default_value_t = 0.0, requires = "fine_se")]
    pub fine_tau_min: f64,
    /// Largest optical-thickness node of the fine region (`inf` includes the semi-infinite one).
    #[arg(long = "fine-tau-max", default_value_t = f64::INFINITY, value_parser = parse_thickness, requires = "fine_se")]
    pub fine_tau_max: f64,
    /// Photons every normal-beam cell of the fine region runs at least, for its radial profile
    /// (bright thick cells otherwise stop at 32k photons, 2-4.5 % noise per profile entry).
    #[arg(
        long = "fine-profile-min-photons",
        default_value_t = 0,
        requires = "fine_se"
    )]
    pub fine_profile_min_photons: u64,
    /// With --base: copy every cell outside the fine region from the base file (profiles
    /// included) and simulate only the fine region.
    #[arg(long = "keep-outside-fine", requires_all = ["base", "fine_se"])]
    pub keep_outside_fine: bool,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct RefineTopArgs {
    /// The table file to refine (its grid, cells and profiles are kept).
    #[arg(long, value_name = "FILE")]
    pub base: PathBuf,
    /// Directory to write reflectance_tables.json into (default: the current directory). To use
    /// the tables, put the file in the lab's data directory's tables/ (see `tintlab info`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Replace reflectance_tables.json in that directory if it exists.
    #[arg(long)]
    pub force: bool,
    /// The convention to refine.
    #[arg(long, value_parser = parse_convention, default_value = "device_45_0")]
    pub convention: Convention,
    /// Split the last albedo interval into this many parts (uniform in sqrt(1 - albedo)).
    #[arg(long = "sub-intervals", default_value_t = TopSpec::default().sub_intervals)]
    pub sub_intervals: usize,
    /// Smallest optical-thickness node refined (at least 10).
    #[arg(long = "tau-min", default_value_t = TopSpec::default().tau_min)]
    pub tau_min: f64,
    /// Largest optical-thickness node refined (`inf` includes the semi-infinite one).
    #[arg(long = "tau-max", default_value_t = TopSpec::default().tau_max, value_parser = parse_thickness)]
    pub tau_max: f64,
    /// Relative standard error every new cell stops at.
    #[arg(long = "target-se", default_value_t = TopSpec::default().target_relative_se)]
    pub target_se: f64,
    /// Base random seed.
    #[arg(long, default_value_t = TopSpec::default().seed)]
    pub seed: u64,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// How many random entries to re-simulate.
    #[arg(long, default_value_t = 20)]
    pub samples: usize,
    /// Seed choosing the entries and their new random streams.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub file: TableFileArg,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct LookupArgs {
    /// Reduced albedo in [0, 1].
    #[arg(long, allow_hyphen_values = true)]
    pub albedo: f64,
    /// Optical thickness sigma_t * d, or `inf`.
    #[arg(long = "optical-thickness", allow_hyphen_values = true, value_parser = parse_thickness)]
    pub optical_thickness: f64,
    /// device_45_0 (the paper's rho, eq. 6) or normal_diffuse_sce (Rd, specular excluded).
    #[arg(long, value_parser = parse_convention)]
    pub convention: Convention,
    #[command(flatten)]
    pub file: TableFileArg,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct InvertArgs {
    /// Reflectance in the given convention.
    #[arg(long, allow_hyphen_values = true)]
    pub reflectance: f64,
    /// Optical thickness sigma_t * d, or `inf`.
    #[arg(long = "optical-thickness", allow_hyphen_values = true, value_parser = parse_thickness)]
    pub optical_thickness: f64,
    /// device_45_0 (the paper's rho, eq. 6) or normal_diffuse_sce (Rd, specular excluded).
    #[arg(long, value_parser = parse_convention)]
    pub convention: Convention,
    #[command(flatten)]
    pub file: TableFileArg,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

fn parse_convention(text: &str) -> Result<Convention, String> {
    text.parse::<Convention>().map_err(|e| e.to_string())
}

fn default_table_path() -> PathBuf {
    crate::paths::lab_data_dir()
        .join("tables")
        .join(SHIPPED_FILE_NAME)
}

/// `--table FILE`, else the data directory's tables (TINTLAB_DATA, rebuilt by `table build`),
/// else the copy compiled into the binary.
fn load(file: &TableFileArg) -> Result<std::borrow::Cow<'static, ReflectanceTables>> {
    use std::borrow::Cow;
    if let Some(path) = &file.table {
        return Ok(Cow::Owned(ReflectanceTables::load(path)?));
    }
    let path = default_table_path();
    if path.exists() {
        return Ok(Cow::Owned(ReflectanceTables::load(&path)?));
    }
    Ok(Cow::Borrowed(
        reflectance_table::shipped().context("the reflectance tables compiled into tintlab")?,
    ))
}

fn tau_text(tau: f64) -> String {
    if tau.is_finite() {
        format!("{tau}")
    } else {
        "inf (semi-infinite)".into()
    }
}

pub fn run(args: &TableArgs, _ctx: &Context) -> Result<()> {
    match &args.command {
        TableCommand::Build(a) => build(a),
        TableCommand::RefineTop(a) => refine_top(a),
        TableCommand::Check(a) => check(a),
        TableCommand::Lookup(a) => {
            let tables = load(&a.file)?;
            let r = tables.lookup(a.convention, a.albedo, a.optical_thickness)?;
            emit(a.json, &json!({ "reflectance": r }), || {
                format!(
                    "reflectance {r:.5} ({}) at albedo {}, optical thickness {}",
                    a.convention,
                    a.albedo,
                    tau_text(a.optical_thickness)
                )
            })
        }
        TableCommand::Invert(a) => {
            let tables = load(&a.file)?;
            let albedo = tables.invert(a.convention, a.reflectance, a.optical_thickness)?;
            emit(a.json, &json!({ "albedo": albedo }), || {
                format!(
                    "albedo {albedo:.6} gives reflectance {} ({}) at optical thickness {}",
                    a.reflectance,
                    a.convention,
                    tau_text(a.optical_thickness)
                )
            })
        }
    }
}

fn build(a: &BuildArgs) -> Result<()> {
    let spec = BuildSpec {
        seed: a.seed,
        n_albedo: a.albedo_nodes,
        n_tau: a.tau_nodes,
        albedo_max: a.albedo_max,
        target_relative_se: a.target_se,
        profile_min_photons: a.profile_min_photons,
        profile_radii: if a.no_profiles {
            None
        } else {
            BuildSpec::default().profile_radii
        },
        fine: a.fine_se.map(|se| FineRegion {
            albedo_min: a.fine_albedo_min,
            albedo_max: a.fine_albedo_max,
            tau_min: a.fine_tau_min,
            tau_max: a.fine_tau_max,
            target_relative_se: se,
            profile_min_photons: a.fine_profile_min_photons,
        }),
        keep_outside_fine: a.keep_outside_fine,
        ..BuildSpec::default()
    };
    let out = out_file(a.out.as_deref())?;
    let inputs: Vec<&Path> = a.base.as_deref().into_iter().collect();
    super::check_out(&out, a.force, &inputs)?;
    let grid = spec.grid()?;
    let conventions = if a.convention.is_some() { 1 } else { 2 };
    let bar = super::progress::bar(
        conventions * grid.n_albedo * grid.n_tau,
        "simulating table cells",
    );
    let created = Some(chrono::Utc::now().to_rfc3339());
    let tables = match (a.convention, &a.base) {
        (Some(c), Some(base_path)) => {
            let base = ReflectanceTables::load(base_path)
                .with_context(|| format!("the base table file {}", base_path.display()))?;
            reflectance_table::rebuild_convention(&base, c, &spec, created, &|done, _| {
                bar.set_position(done as u64)
            })?
        }
        _ => reflectance_table::build(&spec, created, &|done, _| bar.set_position(done as u64))?,
    };
    bar.finish_and_clear();
    super::write_out(&out, a.force, &inputs, tables.to_json().as_bytes())?;
    tracing::info!(file = %out.display(), seconds = tables.build.seconds, "table build done");
    let bytes = std::fs::metadata(&out).map(|m| m.len()).unwrap_or(0);
    emit(
        a.json,
        &json!({ "file": out.display().to_string(), "seconds": tables.build.seconds, "bytes": bytes,
                 "albedo_nodes": grid.n_albedo, "tau_nodes": grid.n_tau,
                 "rebuilt_convention": a.convention.map(|c| c.as_str()),
                 "fine": spec.fine,
                 "profile_radii": spec.profile_radii.map(|r| r.n_radii).unwrap_or(0) }),
        || {
            format!(
                "wrote {} ({} x {} entries per convention, {} profile radii per cell, {:.0} kB) in {:.0} s",
                out.display(),
                grid.n_albedo,
                grid.n_tau,
                spec.profile_radii.map(|r| r.n_radii).unwrap_or(0),
                bytes as f64 / 1e3,
                tables.build.seconds
            )
        },
    )
}

fn refine_top(a: &RefineTopArgs) -> Result<()> {
    let spec = TopSpec {
        sub_intervals: a.sub_intervals,
        tau_min: a.tau_min,
        tau_max: a.tau_max,
        target_relative_se: a.target_se,
        seed: a.seed,
        ..TopSpec::default()
    };
    let base = ReflectanceTables::load(&a.base)
        .with_context(|| format!("the base table file {}", a.base.display()))?;
    let out = out_file(a.out.as_deref())?;
    super::check_out(&out, a.force, &[&a.base])?;
    let bar = super::progress::bar(0, "simulating extra top nodes");
    let created = Some(chrono::Utc::now().to_rfc3339());
    let tables =
        reflectance_table::refine_top(&base, a.convention, &spec, created, &|done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64)
        })?;
    bar.finish_and_clear();
    super::write_out(&out, a.force, &[&a.base], tables.to_json().as_bytes())?;
    let r = tables
        .table(a.convention)
        .top_refinement
        .as_ref()
        .expect("refine_top adds the refinement");
    let seconds = r.build.seconds;
    tracing::info!(file = %out.display(), seconds, "table refinement done");
    emit(
        a.json,
        &json!({ "file": out.display().to_string(), "seconds": seconds,
                 "convention": a.convention.as_str(), "albedo": r.albedo,
                 "first_column": r.first_column, "n_columns": r.n_columns }),
        || {
            format!(
                "wrote {}: {} extra albedo nodes ({:.6} .. {:.6}) in {} {} columns in {seconds:.0} s",
                out.display(),
                r.albedo.len(),
                r.albedo[0],
                r.albedo[r.albedo.len() - 1],
                r.n_columns,
                a.convention
            )
        },
    )
}

/// `DIR/reflectance_tables.json` for `--out DIR` (created if needed; default the current
/// directory: a build never writes into the installation or the source tree).
fn out_file(out: Option<&Path>) -> Result<PathBuf> {
    let out_dir = out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    std::fs::create_dir_all(&out_dir)
        .with_context(|| format!("cannot create {}", out_dir.display()))?;
    Ok(out_dir.join(SHIPPED_FILE_NAME))
}

fn check(a: &CheckArgs) -> Result<()> {
    let tables = load(&a.file)?;
    let bar = super::progress::bar(a.samples, "re-simulating entries");
    let report = reflectance_table::check(&tables, a.samples, a.seed, &|done, _| {
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();
    emit(a.json, &report, || {
        let mut s = String::from(
            "convention          albedo     tau        stored     simulated  deviation (SE)\n",
        );
        for x in &report.samples {
            s += &format!(
                "{:<19} {:<10.6} {:<10} {:<10.5} {:<10.5} {:+.2}\n",
                x.convention.as_str(),
                x.albedo,
                x.optical_thickness
                    .map(|t| format!("{t:.4}"))
                    .unwrap_or("inf".into()),
                x.stored,
                x.simulated,
                x.deviation_se
            );
        }
        s += &format!(
            "largest deviation: {:.2} standard errors over {} entries",
            report.max_abs_deviation_se,
            report.samples.len()
        );
        s
    })
}
