//! `tintlab simulate ...`: simulators that make realistic inputs. `simulate capture` renders
//! the capture folder the contact device would give for a slab of known optical parameters
//! (or a recipe and pigment set), through the Monte Carlo of `tintlab-optics` and the device
//! simulator of `tintlab-measure`.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{bail, Context as _, Result};
use clap::{Args, Subcommand, ValueEnum};
use serde::Serialize;
use tintlab_measure::simulate::{render_capture, DeviceSim, OutputFormat, SimOptions};
use tintlab_measure::simulate_mc::{
    params_from_mix, sample_from_monte_carlo, BandParams, McSettings,
};
use tintlab_model::{Band, BANDS};

use super::{emit, Context};

#[derive(Debug, Args)]
pub struct SimulateArgs {
    #[command(subcommand)]
    pub command: SimulateCommand,
}

#[derive(Debug, Subcommand)]
pub enum SimulateCommand {
    /// Render a device capture folder (images, capture.toml, truth.json) for a known sample.
    Capture(CaptureArgs),
    /// A synthetic dilution database like the paper's section 6.1 (Monte Carlo + noise).
    Database(super::pigments::SimulateDatabaseArgs),
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Format {
    /// 16-bit PNG exposure stacks.
    Png,
    /// 16-bit TIFF exposure stacks.
    Tiff,
    /// Merged HDR OpenEXR images.
    Exr,
}

#[derive(Debug, Args)]
pub struct CaptureArgs {
    /// Reduced albedo per band, blue,cyan,green,orange,red (or one value for all).
    #[arg(long, value_delimiter = ',', num_args = 1.., required_unless_present = "recipe")]
    pub albedo: Vec<f64>,
    /// Reduced extinction sigma_t' per band, 1/mm (or one value for all).
    #[arg(long = "sigma-t", value_delimiter = ',', num_args = 1.., required_unless_present = "recipe")]
    pub sigma_t: Vec<f64>,
    /// Sample thickness in mm, or inf for semi-infinite (default with --recipe: the recipe's).
    #[arg(long, value_name = "MM|inf")]
    pub thickness: Option<String>,
    /// A recipe JSON (mass fractions) instead of --albedo/--sigma-t; needs --pigments.
    #[arg(long, value_name = "RECIPE.json", requires = "pigments", conflicts_with_all = ["albedo", "sigma_t"])]
    pub recipe: Option<PathBuf>,
    /// The pigment set JSON the recipe's coefficients come from.
    #[arg(long, value_name = "SET.json")]
    pub pigments: Option<PathBuf>,
    /// The capture folder to write (created; an existing folder must be empty).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Write into --out even when it already holds files (they are replaced).
    #[arg(long)]
    pub force: bool,
    /// Camera noise scale: 0 = noiseless, 1 = the simulated camera's shot and read noise.
    #[arg(long, default_value_t = 1.0)]
    pub noise: f64,
    /// Random seed (Monte Carlo, noise, LED drift).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Largest LED drift between calibration and sample capture (relative, uniform +-).
    #[arg(long, default_value_t = 0.03)]
    pub drift: f64,
    /// Refractive index of the sample.
    #[arg(long, default_value_t = 1.41)]
    pub eta: f64,
    /// Image format.
    #[arg(long, value_enum, default_value_t = Format::Png)]
    pub format: Format,
    /// Camera size in pixels, WxH (the paper's camera: 1600x1200).
    #[arg(long, default_value = "1600x1200")]
    pub size: String,
    /// Pixel size on the sample, mm.
    #[arg(long = "mm-per-px", default_value_t = 0.0125)]
    pub mm_per_px: f64,
    /// Monte Carlo photon packets per band for the profile (the device reflectance uses half).
    #[arg(long, default_value_t = 400_000)]
    pub photons: u64,
    /// Diameter of the device's profile fibre in contact with the sample, mm (the Monte Carlo's
    /// photons enter through that disk); 0 for an ideal pencil beam at its centre. Recorded in
    /// capture.toml as geometry.fibre_diameter_mm.
    #[arg(long = "fibre-mm", value_name = "MM", default_value_t = tintlab_measure::manifest::DEVICE_FIBRE_DIAMETER_MM)]
    pub fibre_mm: f64,
    /// Sample name (default: from the recipe or "simulated sample").
    #[arg(long)]
    pub name: Option<String>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &SimulateArgs, _ctx: &Context) -> Result<()> {
    match &args.command {
        SimulateCommand::Capture(a) => capture(a),
        SimulateCommand::Database(a) => super::pigments::simulate_database_cmd(a),
    }
}

fn five(name: &str, v: &[f64]) -> Result<[f64; 5]> {
    match v.len() {
        1 => Ok([v[0]; 5]),
        5 => Ok([v[0], v[1], v[2], v[3], v[4]]),
        n => bail!(
            "--{name}: give five values (blue,cyan,green,orange,red) or one for all bands, not {n}"
        ),
    }
}

#[derive(Serialize)]
struct BandOut {
    albedo: f64,
    sigma_t_per_mm: f64,
    device_reflectance: f64,
    device_reflectance_std_error: Option<f64>,
    led_drift: f64,
}

#[derive(Serialize)]
struct CaptureOut {
    out: String,
    manifest: String,
    truth: String,
    name: String,
    thickness_mm: Option<f64>,
    fibre_diameter_mm: f64,
    bands: BTreeMap<Band, BandOut>,
}

fn capture(a: &CaptureArgs) -> Result<()> {
    let (w, h) = a
        .size
        .split_once(['x', 'X'])
        .and_then(|(w, h)| {
            Some((
                w.trim().parse::<usize>().ok()?,
                h.trim().parse::<usize>().ok()?,
            ))
        })
        .with_context(|| format!("--size {}: write WxH in pixels, e.g. 1600x1200", a.size))?;
    if w * h > 50_000_000 {
        bail!("--size {}: at most 50 Mpixel", a.size);
    }
    if a.photons == 0 {
        bail!("--photons 0: simulate at least one photon packet");
    }
    let max_fibre = tintlab_measure::manifest::MAX_FIBRE_DIAMETER_MM;
    if !(a.fibre_mm.is_finite() && (0.0..=max_fibre).contains(&a.fibre_mm)) {
        bail!(
            "--fibre-mm {}: give the fibre diameter in mm (the device's is {}), 0 for a pencil beam, at most {max_fibre}",
            a.fibre_mm,
            tintlab_measure::manifest::DEVICE_FIBRE_DIAMETER_MM
        );
    }
    let thickness_arg = a
        .thickness
        .as_deref()
        .map(super::measure::parse_thickness)
        .transpose()?;
    let mut thickness = thickness_arg.flatten();
    let (params, name) = match (&a.recipe, &a.pigments) {
        (Some(r), Some(p)) => {
            let set = tintlab_model::PigmentSet::read(p)?;
            if !set.has_standard_bands() {
                bail!(
                    "{}: the pigment set's bands are {:?}; the device has blue, cyan, green, orange, red",
                    p.display(),
                    set.bands
                );
            }
            let recipe: tintlab_model::Recipe = tintlab_model::read_json(r, "recipe")?;
            recipe
                .validate(set.max_total_fraction)
                .with_context(|| r.display().to_string())?;
            let mix = set
                .mix(&recipe.fractions)
                .with_context(|| r.display().to_string())?;
            if a.thickness.is_none() {
                thickness = recipe.thickness_mm;
            }
            (params_from_mix(&mix)?, recipe.name.clone())
        }
        _ => {
            let al = five("albedo", &a.albedo)?;
            let st = five("sigma-t", &a.sigma_t)?;
            if a.thickness.is_none() {
                bail!(
                    "--thickness is required: the sample thickness in mm, or inf for semi-infinite"
                );
            }
            let p: [BandParams; 5] = std::array::from_fn(|i| BandParams {
                albedo: al[i],
                sigma_t_per_mm: st[i],
            });
            (p, "simulated sample".to_string())
        }
    };
    let name = a.name.clone().unwrap_or(name);
    let diag = (w as f64).hypot(h as f64) * a.mm_per_px;
    let mc = McSettings {
        profile_photons: a.photons,
        device_photons: (a.photons / 2).max(1),
        dr_mm: 0.05,
        r_max_mm: diag + 1.0,
        seed: a.seed,
        fibre_diameter_mm: a.fibre_mm,
    };
    if a.out.exists() {
        let empty = std::fs::read_dir(&a.out).is_ok_and(|mut d| d.next().is_none());
        if !a.out.is_dir() {
            bail!(
                "--out {} is a file; give a folder for the capture",
                a.out.display()
            );
        }
        if !empty && !a.force {
            bail!(
                "--out {} already holds files; pass --force to write the capture over them, or give a new folder",
                a.out.display()
            );
        }
    }
    let sample = sample_from_monte_carlo(&name, &params, thickness, a.eta, &mc)?;
    let mut device = DeviceSim::new(w, h, a.mm_per_px)?;
    device.fibre_diameter_mm = a.fibre_mm;
    let mut opts = SimOptions::new(device);
    opts.camera.noise_scale = a.noise;
    opts.led_drift = a.drift;
    opts.seed = a.seed;
    opts.format = match a.format {
        Format::Png => OutputFormat::Png,
        Format::Tiff => OutputFormat::Tiff,
        Format::Exr => OutputFormat::Exr,
    };
    opts.date = Some(chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true));
    let record = render_capture(&sample, &opts, &a.out)?;
    let out = CaptureOut {
        out: a.out.display().to_string(),
        manifest: a.out.join("capture.toml").display().to_string(),
        truth: a.out.join("truth.json").display().to_string(),
        name: name.clone(),
        thickness_mm: thickness,
        fibre_diameter_mm: a.fibre_mm,
        bands: BANDS
            .iter()
            .map(|b| {
                let t = &sample.bands[b];
                (
                    *b,
                    BandOut {
                        albedo: params[b.index()].albedo,
                        sigma_t_per_mm: params[b.index()].sigma_t_per_mm,
                        device_reflectance: t.reflectance,
                        device_reflectance_std_error: t.reflectance_std_error,
                        led_drift: record.led_drift[b],
                    },
                )
            })
            .collect(),
    };
    emit(a.json, &out, || {
        let mut s = format!(
            "rendered a {w}x{h} px capture of '{name}' ({}) into {}\n  band     albedo   sigma_t (1/mm)   device rho   LED drift\n",
            thickness.map_or("semi-infinite".into(), |d| format!("{d} mm")),
            a.out.display()
        );
        for (b, o) in &out.bands {
            s += &format!(
                "  {:<8} {:<8.5} {:<16.4} {:<12.5} {:+.2} %\n",
                b.name(),
                o.albedo,
                o.sigma_t_per_mm,
                o.device_reflectance,
                (o.led_drift - 1.0) * 100.0
            );
        }
        s += &if a.fibre_mm > 0.0 {
            format!(
                "  profile source: the {} mm fibre disk in contact (Monte Carlo disk source), recorded in capture.toml for the fit\n",
                a.fibre_mm
            )
        } else {
            "  profile source: an ideal pencil beam (--fibre-mm 0), recorded in capture.toml for the fit\n"
                .to_string()
        };
        s += &format!("import it with: tintlab measure import {}", a.out.display());
        s
    })
}
