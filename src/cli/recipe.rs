//! `tintlab recipe`: the pigment recipe that reproduces a measured target (paper section 6.4,
//! eq. 14; `--method local` adds the local refinement of section 7, eq. 15-17).

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, ValueEnum};
use tintlab_fit::local::{local_recipe, LocalContext, LocalOptions, LocalWeights};
use tintlab_fit::recipe::{optimise_recipe, RecipeOptions};

use super::Context;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// Global pigment parameters (section 6.4).
    Global,
    /// Local refinement around the recipe (section 7); needs the measurement database.
    Local,
}

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct RecipeArgs {
    /// `correct`: the next recipe from a measured replica (see `tintlab recipe correct --help`).
    #[command(subcommand)]
    pub command: Option<super::recipe_correct::RecipeCommand>,
    /// The target's Measurement JSON, or with --db LAB the name of a target stored in the lab.
    #[arg(required = true, value_name = "TARGET")]
    pub target: Option<PathBuf>,
    /// The pigment set (e.g. from `tintlab pigments fit`). Without it, the lab given by --db.
    #[arg(long, value_name = "SET.json")]
    pub pigments: Option<PathBuf>,
    /// With --db and no --pigments: the lab's pigment set of this name (default: the newest).
    #[arg(long, value_name = "NAME", conflicts_with = "pigments")]
    pub pigment_set: Option<String>,
    #[arg(long, value_enum, default_value_t = Method::Global)]
    pub method: Method,
    /// Thickness of the part to make, mm (default: the target's thickness).
    #[arg(long, value_name = "MM")]
    pub thickness: Option<f64>,
    /// Cure limit: the largest total pigment mass fraction (default: the pigment set's, 0.05 = 5 %).
    #[arg(long, value_name = "FRACTION")]
    pub max_total: Option<f64>,
    /// The measurement database the local method re-weights (a `tintlab-database` file;
    /// default with --db LAB: the lab's measured samples and replicas).
    #[arg(long, value_name = "DB.json")]
    pub database: Option<PathBuf>,
    /// The local method's weights: `paper` (z D of eq. 16) or `similarity` (D alone). Default:
    /// `similarity` with the `mc` profile model, `paper` with `qd` (docs/guide.md, "Recipes").
    #[arg(long, value_name = "paper|similarity", value_parser = parse_local_weights)]
    pub local_weights: Option<LocalWeights>,
    #[command(flatten)]
    pub model: super::pigments::ModelArgs,
    #[arg(long)]
    pub json: bool,
}

fn parse_local_weights(s: &str) -> std::result::Result<LocalWeights, String> {
    s.parse().map_err(|e: tintlab_fit::FitError| e.to_string())
}

pub fn run(a: &RecipeArgs, ctx: &Context) -> Result<()> {
    if let Some(cmd) = &a.command {
        return super::recipe_correct::run(cmd, ctx);
    }
    if a.local_weights.is_some() && a.method != Method::Local {
        anyhow::bail!(
            "--local-weights applies to the local method: add --method local (or drop it)"
        );
    }
    let set = super::recipe_correct::pigment_set(
        a.pigments.as_deref(),
        crate::config::pick(a.pigment_set.as_deref(), ctx.config.pigment_set.as_deref()).as_deref(),
        ctx,
    )?;
    let target = super::recipe_correct::target(a.target.as_deref(), ctx)?;
    // The target's profile was seen through the fibre its measurement records (unless
    // --fibre-mm says otherwise), so the prediction must see the recipe through the same one.
    let (model_args, _) = super::measure::model_args_for(&a.model, &target);
    let model = super::pigments::model_from(&model_args)?;
    let opts = RecipeOptions {
        thickness_mm: a.thickness,
        max_total_fraction: a.max_total,
        reflectance: model_args.weighting()?,
        ..RecipeOptions::default()
    };
    let result = match a.method {
        Method::Global => optimise_recipe(model.as_ref(), &set, &target, &opts)?,
        Method::Local => {
            let db = super::recipe_correct::local_database(a.database.as_deref(), &set, ctx)?;
            let lctx = LocalContext::new(model.as_ref(), &db, opts.reflectance)?;
            local_recipe(
                model.as_ref(),
                &set,
                &lctx,
                &target,
                &LocalOptions {
                    recipe: opts,
                    weights: a.local_weights,
                    ..LocalOptions::default()
                },
            )?
        }
    };
    super::emit(a.json, &result, || {
        let mut s = format!(
            "recipe for '{}' ({} method, {}{}):\n",
            target.name,
            match a.method {
                Method::Global => "global",
                Method::Local => "local",
            },
            result
                .thickness_mm
                .map_or("semi-infinite".to_string(), |d| format!("{d} mm thick")),
            if result.total_cap_active {
                format!(
                    ", at the {:.2} % cure limit",
                    result.max_total_fraction * 100.0
                )
            } else {
                String::new()
            }
        );
        for (p, f) in &result.fractions {
            s += &format!("  {p:<8} {:>9.5} % (mass fraction {:.7})\n", f * 100.0, f);
        }
        s += &format!(
            "distance (eq. 14) {:.3e}; {} iteration(s); {:.2} s\n",
            result.distance, result.iterations, result.seconds
        );
        if !result.iteration_distances.is_empty() {
            s += &format!(
                "local rounds' distances: {}\n",
                result
                    .iteration_distances
                    .iter()
                    .map(|d| format!("{d:.3e}"))
                    .collect::<Vec<_>>()
                    .join(" -> ")
            );
        }
        for (b, g) in &result.bands {
            s += &format!(
                "  {b:<7} reflectance {:.4} (target {:.4}), profile E {:.2e}{}\n",
                g.predicted_reflectance,
                g.target_reflectance,
                g.distance.profile,
                g.shortfall
                    .as_ref()
                    .map_or(String::new(), |x| format!("  SHORT: {x}"))
            );
        }
        s += if result.in_gamut {
            "in gamut: every band is reproduced within tolerance"
        } else {
            "OUT OF GAMUT: this is the best recipe the pigments allow"
        };
        s
    })
}
