//! `tintlab qd`: the quantized-diffusion profile and total of one material, printed as
//! a table or JSON.

use anyhow::{bail, Context as _, Result};
use clap::Args;
use serde_json::json;
use tintlab_optics::fresnel::transmittance;
use tintlab_optics::{QdParams, QuantizedDiffusion};

use super::{emit, Context};

/// Radii beyond this many are surely a typo in --dr (and would flood the terminal).
const MAX_RADII: usize = 100_000;

#[derive(Debug, Args)]
#[command(
    about = "Quantized-diffusion reflectance profile R_d(r) and its total for a slab or semi-infinite sample",
    long_about = "Quantized-diffusion reflectance profile R_d(r) and its total for a slab or semi-infinite \
sample (d'Eon & Irving 2011, the paper's eq. 1). Parameters are reduced (isotropic scattering). \
The profile is per unit power entering the sample, in 1/mm^2; `total` is its integral over the \
plane. Multiply by the entry transmittance (printed) for values per unit incident power, the \
convention of `tintlab mc`."
)]
pub struct QdArgs {
    /// Reduced single-scattering albedo a' in [0, 1].
    #[arg(long, allow_hyphen_values = true)]
    pub albedo: f64,
    /// Reduced extinction coefficient sigma_t', 1/mm.
    #[arg(long = "sigma-t", allow_hyphen_values = true, value_name = "PER_MM")]
    pub sigma_t: f64,
    /// Sample thickness in mm, or `inf` for a semi-infinite sample.
    #[arg(long, allow_hyphen_values = true, value_name = "MM|inf", value_parser = parse_thickness)]
    pub thickness: Thickness,
    /// Relative index of refraction n_sample / n_outside (the same on both faces).
    #[arg(long, default_value_t = 1.41, allow_hyphen_values = true)]
    pub eta: f64,
    /// Radii to evaluate, mm, comma-separated (e.g. 0.5,1,2).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, value_name = "MM,MM,...", conflicts_with_all = ["r_max", "dr"])]
    pub r: Option<Vec<f64>>,
    /// Largest radius of a regular grid r = dr, 2 dr, ..., r-max, mm (default 10).
    #[arg(long = "r-max", allow_hyphen_values = true, value_name = "MM")]
    pub r_max: Option<f64>,
    /// Step of the regular grid, mm (default 0.5).
    #[arg(long, allow_hyphen_values = true, value_name = "MM")]
    pub dr: Option<f64>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// A finite thickness in mm or semi-infinite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thickness(pub Option<f64>);

fn parse_thickness(text: &str) -> Result<Thickness, String> {
    match text.trim().to_ascii_lowercase().as_str() {
        "inf" | "infinity" | "semi-infinite" => Ok(Thickness(None)),
        other => match other.parse::<f64>() {
            Ok(d) if d.is_finite() && d > 0.0 => Ok(Thickness(Some(d))),
            Ok(d) if d == f64::INFINITY => Ok(Thickness(None)),
            Ok(d) => Err(format!("{d} mm is not a thickness: give a positive number of mm, or `inf` for semi-infinite")),
            Err(_) => Err(format!("{text:?} is not a thickness: give mm (e.g. 2.5) or `inf` for semi-infinite")),
        },
    }
}

/// The radii the user asked for, validated.
fn radii(args: &QdArgs) -> Result<Vec<f64>> {
    if let Some(list) = &args.r {
        if list.is_empty() {
            bail!("--r needs at least one radius in mm, e.g. --r 0.5,1,2");
        }
        if list.len() > MAX_RADII {
            bail!(
                "--r lists {} radii; at most {MAX_RADII} are allowed",
                list.len()
            );
        }
        if let Some(bad) = list.iter().find(|r| !(r.is_finite() && **r >= 0.0)) {
            bail!("--r {bad}: every radius must be a finite distance >= 0 mm");
        }
        return Ok(list.clone());
    }
    let r_max = args.r_max.unwrap_or(10.0);
    let dr = args.dr.unwrap_or(0.5);
    if !(r_max.is_finite() && r_max > 0.0) {
        bail!("--r-max {r_max}: the largest radius must be a finite number of mm > 0");
    }
    if !(dr.is_finite() && dr > 0.0) {
        bail!("--dr {dr}: the grid step must be a finite number of mm > 0");
    }
    // Tolerate rounding so that --r-max 1 --dr 0.1 ends at 1.
    let n = (r_max / dr * (1.0 + 1e-12)).floor();
    if n < 1.0 {
        bail!("--dr {dr} mm is larger than --r-max {r_max} mm: no radius to evaluate");
    }
    if n > MAX_RADII as f64 {
        bail!("--r-max {r_max} / --dr {dr} gives {n} radii; at most {MAX_RADII} are allowed (use a larger --dr)");
    }
    Ok((1..=n as usize).map(|i| i as f64 * dr).collect())
}

pub fn run(args: &QdArgs, _ctx: &Context) -> Result<()> {
    let radii = radii(args)?;
    let params = QdParams {
        albedo: args.albedo,
        sigma_t_per_mm: args.sigma_t,
        thickness_mm: args.thickness.0,
        eta: args.eta,
    };
    let model = QuantizedDiffusion::new(params).context("quantized diffusion")?;
    let values = model.profile_many(&radii);
    let total = model.total();
    let t_entry = transmittance(1.0, args.eta, 1.0);
    tracing::info!(?params, total, radii = radii.len(), "qd done");

    let doc = json!({
        "total": total,
        "total_per_incident": total * t_entry,
        "profile": {
            "r_mm": radii,
            "value": values,
            "units": "diffuse exitance per unit area per unit power entering the sample, 1/mm^2",
        },
    });
    emit(args.json, &doc, || {
        let thickness = match args.thickness.0 {
            Some(d) => format!("{d} mm (optical thickness {:.4})", d * args.sigma_t),
            None => "semi-infinite".to_string(),
        };
        let mut s = format!(
            "quantized diffusion: albedo {}, sigma_t' {} 1/mm, thickness {thickness}, eta {}\n",
            args.albedo, args.sigma_t, args.eta
        );
        s += &format!(
            "  total diffuse reflectance  {total:.5}  (per unit power entering the sample)\n"
        );
        s += &format!(
            "                             {:.5}  (per unit incident power: x {t_entry:.5} entry transmittance)\n",
            total * t_entry
        );
        s += &format!(
            "  mean free path 1/sigma_t'  {:.4} mm\n",
            1.0 / args.sigma_t
        );
        s += "\n     r [mm]   R_d(r) [1/mm^2]\n";
        for (r, v) in radii.iter().zip(&values) {
            s += &format!("  {r:>9.4}   {v:>15.6e}\n");
        }
        s.pop();
        s
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thickness_parser_accepts_numbers_and_inf_only() {
        assert_eq!(parse_thickness("2.5"), Ok(Thickness(Some(2.5))));
        assert_eq!(parse_thickness("inf"), Ok(Thickness(None)));
        assert_eq!(parse_thickness("Semi-Infinite"), Ok(Thickness(None)));
        assert!(parse_thickness("0").is_err());
        assert!(parse_thickness("-1").is_err());
        assert!(parse_thickness("NaN").is_err());
        assert!(parse_thickness("thick").is_err());
    }
}
