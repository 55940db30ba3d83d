//! `tintlab pigments fit`: global pigment parameters from a measurement database (paper section
//! 6.3), and `tintlab simulate database` (its arguments and runner live here; the `simulate`
//! group dispatches to them): a synthetic dilution database like the paper's section 6.1.

use std::path::PathBuf;

use anyhow::{Context as _, Result};
use clap::{Args, Subcommand};
use tintlab_fit::database::Database;
use tintlab_fit::dilution_db::{simulate_database, DilutionSpec};
use tintlab_fit::pigment_fit::{fit_pigments, PigmentFitOptions};
use tintlab_fit::synth::MeasureSpec;
use tintlab_model::{PigmentSet, BANDS};

use super::Context;

#[derive(Debug, Args)]
pub struct PigmentsArgs {
    #[command(subcommand)]
    pub command: PigmentsCommand,
}

#[derive(Debug, Subcommand)]
pub enum PigmentsCommand {
    /// Fit global pigment coefficients (sigma_s, sigma_a per band, 1/mm per unit mass fraction)
    /// to a measurement database (eq. 13): white set, then each colour set, then jointly.
    Fit(FitArgs),
}

#[derive(Debug, Args)]
pub struct FitArgs {
    /// The database file (`tintlab simulate database` writes one).
    pub database: PathBuf,
    /// Where to write the fitted pigment set (JSON).
    #[arg(long, value_name = "SET.json")]
    pub out: PathBuf,
    /// Cure limit written into the set (total pigment mass fraction).
    #[arg(long, default_value_t = 0.05)]
    pub max_total: f64,
    /// Skip the joint refinement (stages only).
    #[arg(long)]
    pub no_joint: bool,
    /// Print one JSON document (the set, every sample's fit quality, the stages).
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &PigmentsArgs, _ctx: &Context) -> Result<()> {
    match &args.command {
        PigmentsCommand::Fit(a) => fit(a),
    }
}

/// The forward model the fitting commands use (the shipped Monte Carlo tables when present).
pub fn model() -> Result<Box<dyn tintlab_fit::forward::ForwardModel>> {
    tintlab_fit::forward::default_model(&crate::paths::shipped_data_dir())
        .context("loading the forward model's reflectance tables")
}

fn fit(a: &FitArgs) -> Result<()> {
    if !(a.max_total > 0.0 && a.max_total <= 1.0) {
        anyhow::bail!(
            "--max-total {} must be a mass fraction in (0, 1] (0.05 = 5 %)",
            a.max_total
        );
    }
    let db = Database::read(&a.database)?;
    let model = model()?;
    let opts = PigmentFitOptions {
        joint_refinement: !a.no_joint,
        max_total_fraction: a.max_total,
        ..PigmentFitOptions::default()
    };
    let fit = fit_pigments(model.as_ref(), &db, &opts)
        .with_context(|| format!("fitting pigments to {}", a.database.display()))?;
    let text = serde_json::to_string_pretty(&fit.set)? + "\n";
    std::fs::write(&a.out, text).with_context(|| format!("writing {}", a.out.display()))?;
    super::emit(a.json, &fit, || {
        let mut s = format!(
            "fitted {} pigments (and the base) to {} samples in {:.1} s with model {}; wrote {}\n",
            fit.set.pigment_names().len(),
            db.samples.len(),
            fit.seconds,
            fit.model,
            a.out.display()
        );
        s += "coefficients in 1/mm per unit mass fraction (bands blue, cyan, green, orange, red)\n";
        for (name, c) in &fit.set.pigments {
            let f = |v: &[f64]| {
                v.iter()
                    .map(|x| format!("{x:9.3}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            s += &format!(
                "  {name:<8} sigma_s {}\n  {:<8} sigma_a {}\n",
                f(&c.sigma_s),
                "",
                f(&c.sigma_a)
            );
        }
        if let Some(truth) = &db.truth {
            s += "relative difference from the database's ground truth (where the truth is > 1 /mm):\n";
            for (name, c) in &fit.set.pigments {
                if let Some(t) = truth.pigments.get(name) {
                    let rel = |f: &[f64], t: &[f64]| {
                        f.iter()
                            .zip(t)
                            .map(|(f, t)| {
                                if *t > 1.0 {
                                    format!("{:+7.1}%", 100.0 * (f - t) / t)
                                } else {
                                    "      -".into()
                                }
                            })
                            .collect::<Vec<_>>()
                            .join(" ")
                    };
                    s += &format!(
                        "  {name:<8} sigma_s {}   sigma_a {}\n",
                        rel(&c.sigma_s, &t.sigma_s),
                        rel(&c.sigma_a, &t.sigma_a)
                    );
                }
            }
        }
        s += "sample fit quality (eq. 7 with the fitted set, per band):\n";
        for q in &fit.samples {
            let d: Vec<String> = BANDS
                .iter()
                .map(|b| format!("{:.1e}", q.bands[b].distance))
                .collect();
            s += &format!("  {:<20} {}\n", q.name, d.join(" "));
        }
        s
    })
}

#[derive(Debug, Args)]
pub struct SimulateDatabaseArgs {
    /// Ground-truth pigment set (e.g. data/pigments/papas2013-table1.json).
    #[arg(long, value_name = "SET.json")]
    pub pigments: PathBuf,
    /// Where to write the database.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Concentrations per colour dilution set.
    #[arg(long, default_value_t = 5)]
    pub levels: usize,
    /// Monte Carlo photon packets per band and run (reflectance and profile).
    #[arg(long, default_value_t = 50_000)]
    pub photons: u64,
    /// Relative noise added to each reflectance (device noise), e.g. 0.001 = 0.1 %.
    #[arg(long, default_value_t = 0.001)]
    pub reflectance_noise: f64,
    /// Relative noise added to each profile value.
    #[arg(long, default_value_t = 0.01)]
    pub profile_noise: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// "Measure" with the forward model instead of Monte Carlo (fast, model-consistent).
    #[arg(long)]
    pub model_only: bool,
    #[arg(long)]
    pub json: bool,
}

pub fn simulate_database_cmd(a: &SimulateDatabaseArgs) -> Result<()> {
    if a.levels < 2 {
        anyhow::bail!(
            "--levels {}: a dilution set needs at least 2 concentrations",
            a.levels
        );
    }
    if a.photons == 0 {
        anyhow::bail!("--photons 0: simulate at least one photon packet");
    }
    let truth = PigmentSet::read(&a.pigments)?;
    let model = model()?;
    let spec = DilutionSpec {
        levels: a.levels,
        monte_carlo: !a.model_only,
        measure: MeasureSpec {
            reflectance_photons: a.photons,
            profile_photons: a.photons,
            reflectance_noise_rel: a.reflectance_noise,
            profile_noise_rel: a.profile_noise,
            seed: a.seed,
            ..MeasureSpec::default()
        },
        ..DilutionSpec::default()
    };
    let t = std::time::Instant::now();
    let db = simulate_database(model.as_ref(), &truth, &spec)?;
    db.write(&a.out)?;
    #[derive(serde::Serialize)]
    struct Out<'a> {
        out: String,
        samples: Vec<(
            &'a str,
            &'a str,
            &'a std::collections::BTreeMap<String, f64>,
            Option<f64>,
        )>,
        seconds: f64,
        notes: &'a [String],
    }
    let out = Out {
        out: a.out.display().to_string(),
        samples: db
            .samples
            .iter()
            .map(|s| {
                (
                    s.name.as_str(),
                    s.set.as_str(),
                    &s.fractions,
                    s.measurement.thickness_mm,
                )
            })
            .collect(),
        seconds: t.elapsed().as_secs_f64(),
        notes: &db.notes,
    };
    super::emit(a.json, &out, || {
        let mut s = format!(
            "wrote {} samples to {} in {:.1} s\n",
            db.samples.len(),
            a.out.display(),
            out.seconds
        );
        for smp in &db.samples {
            let f: Vec<String> = smp
                .fractions
                .iter()
                .map(|(k, v)| format!("{k} {:.5} %", v * 100.0))
                .collect();
            s += &format!(
                "  {:<22} set {:<7} {} , {} mm thick\n",
                smp.name,
                smp.set,
                f.join(" + "),
                smp.measurement.thickness_mm.unwrap_or(f64::INFINITY)
            );
        }
        s += &db.notes.join("\n");
        s
    })
}
