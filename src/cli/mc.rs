//! `tintlab mc`: one Monte Carlo slab simulation, printed as a summary or JSON.

use anyhow::{bail, Context as _, Result};
use clap::{Args, ValueEnum};
use serde_json::{json, Map, Value};
use tintlab_optics::monte_carlo::{simulate, ProfileGrid, Settings, Slab, Source};

use super::{emit, Context};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SourceArg {
    /// Pencil beam at normal incidence (MCML).
    Normal,
    /// The paper's device: collimated light at 45 degrees, radiance viewed at 0 degrees (eq. 6).
    Device,
}

#[derive(Debug, Args)]
pub struct McArgs {
    /// Reduced single-scattering albedo a' in [0, 1].
    #[arg(long, allow_hyphen_values = true)]
    pub albedo: f64,
    /// Reduced extinction coefficient sigma_t', 1/mm.
    #[arg(long = "sigma-t", allow_hyphen_values = true, value_name = "PER_MM")]
    pub sigma_t: f64,
    /// Slab thickness in mm, or `inf` for a semi-infinite slab.
    #[arg(long, allow_hyphen_values = true, value_name = "MM", value_parser = parse_thickness)]
    pub thickness: f64,
    /// Index of refraction of the slab.
    #[arg(long, default_value_t = 1.41, allow_hyphen_values = true)]
    pub eta: f64,
    /// Index of refraction above the slab (lit side).
    #[arg(long = "n-above", default_value_t = 1.0, allow_hyphen_values = true)]
    pub n_above: f64,
    /// Index of refraction below the slab (backing).
    #[arg(long = "n-below", default_value_t = 1.0, allow_hyphen_values = true)]
    pub n_below: f64,
    /// Light source geometry.
    #[arg(long, value_enum, default_value_t = SourceArg::Normal)]
    pub source: SourceArg,
    /// Photon packets to launch.
    #[arg(long, default_value_t = 1_000_000)]
    pub photons: u64,
    /// Random seed (the same seed gives the same result on any number of threads).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Radial bin width of the profile, mm.
    #[arg(
        long,
        default_value_t = 0.1,
        allow_hyphen_values = true,
        value_name = "MM"
    )]
    pub dr: f64,
    /// Largest radius of the profile, mm.
    #[arg(
        long = "r-max",
        default_value_t = 10.0,
        allow_hyphen_values = true,
        value_name = "MM"
    )]
    pub r_max: f64,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `inf` (or `infinity`, `semi-infinite`) means a semi-infinite slab.
pub fn parse_thickness(text: &str) -> Result<f64, String> {
    match text.trim().to_ascii_lowercase().as_str() {
        "inf" | "infinity" | "semi-infinite" => Ok(f64::INFINITY),
        other => other
            .parse::<f64>()
            .map_err(|_| format!("{text:?} is not a thickness: give mm (e.g. 2.5) or `inf`")),
    }
}

pub fn run(args: &McArgs, _ctx: &Context) -> Result<()> {
    if args.photons == 0 {
        bail!("--photons 0: simulate at least one photon packet (e.g. --photons 1000000)");
    }
    let slab = Slab {
        albedo: args.albedo,
        sigma_t_per_mm: args.sigma_t,
        thickness_mm: args.thickness,
        n_above: args.n_above,
        n_slab: args.eta,
        n_below: args.n_below,
    };
    let source = match args.source {
        SourceArg::Normal => Source::NormalPencil,
        SourceArg::Device => Source::Device45,
    };
    let settings = Settings {
        photons: args.photons,
        seed: args.seed,
        profile: Some(ProfileGrid {
            dr_mm: args.dr,
            r_max_mm: args.r_max,
        }),
        cone_half_angle_deg: None,
        log_profile: None,
        source_disk_diameter_mm: None,
    };
    let started = std::time::Instant::now();
    let r = simulate(&slab, source, &settings).context("Monte Carlo simulation")?;
    let seconds = started.elapsed().as_secs_f64();
    tracing::info!(photons = args.photons, seconds, "mc done");

    let mut values = Map::new();
    let mut errors = Map::new();
    values.insert("specular".into(), json!(r.specular));
    errors.insert("specular".into(), json!(0.0));
    for (key, e) in [
        ("diffuse_reflectance", r.diffuse_reflectance),
        ("transmittance", r.transmittance),
        ("absorbed", r.absorbed),
    ] {
        values.insert(key.into(), json!(e.value));
        errors.insert(key.into(), json!(e.std_error));
    }
    if let Some(d) = &r.device {
        values.insert("device_reflectance".into(), json!(d.reflectance.value));
        errors.insert("device_reflectance".into(), json!(d.reflectance.std_error));
        values.insert("device_brdf_per_sr".into(), json!(d.brdf_per_sr.value));
        errors.insert("device_brdf_per_sr".into(), json!(d.brdf_per_sr.std_error));
    }
    let profile = r.profile.as_ref().expect("profile requested");
    let mut doc = values.clone();
    doc.insert("std_error".into(), Value::Object(errors));
    doc.insert(
        "profile".into(),
        json!({
            "r_mm": profile.r_mm,
            "value": profile.value_per_mm2,
            "std_error": profile.std_error_per_mm2,
            "units": "escaping power per unit area per unit incident power, 1/mm^2",
        }),
    );
    doc.insert("photons".into(), json!(r.photons));
    doc.insert("seed".into(), json!(r.seed));
    doc.insert("seconds".into(), json!(seconds));
    emit(args.json, &Value::Object(doc), || {
        let thickness = if args.thickness.is_finite() {
            format!("{} mm", args.thickness)
        } else {
            "semi-infinite".into()
        };
        let mut s = format!(
            "slab: albedo {}, sigma_t {} 1/mm, thickness {thickness}, eta {} ({} source)\n",
            args.albedo,
            args.sigma_t,
            args.eta,
            match args.source {
                SourceArg::Normal => "normal pencil beam",
                SourceArg::Device => "device 45/0",
            }
        );
        s += &format!("  specular            {:.5}\n", r.specular);
        for (name, e) in [
            ("diffuse reflectance", r.diffuse_reflectance),
            ("transmittance", r.transmittance),
            ("absorbed", r.absorbed),
        ] {
            s += &format!("  {name:<19} {:.5} +- {:.5}\n", e.value, e.std_error);
        }
        if let Some(d) = &r.device {
            s += &format!(
                "  device rho (eq. 6)  {:.5} +- {:.5}\n",
                d.reflectance.value, d.reflectance.std_error
            );
        }
        s += &format!(
            "  {} photons in {seconds:.2} s; profile R_d(r) in 1/mm^2 with --json",
            r.photons
        );
        s
    })
}
