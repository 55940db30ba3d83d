//! `tintlab recipe`: the pigment recipe that reproduces a measured target (paper section 6.4,
//! eq. 14; `--method local` adds the local refinement of section 7, eq. 15-17); with `--save
//! NAME` it is stored in the lab as a recipe record (target, pigment set, method, model,
//! thickness, part mass, settings, predicted appearance, distance). `recipe list` and `recipe
//! show NAME` read the records back; `recipe correct` is in [`super::recipe_correct`].
//!
//! `recipe --json` prints the result with the recipe's `name` (and, with the lab, its
//! `pigment_set` and `target`), so the same document is a recipe file for `plan` and `edit`.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::{Args, Subcommand, ValueEnum};
use serde::Serialize;
use tintlab_fit::local::{local_recipe, LocalContext, LocalOptions, LocalWeights};
use tintlab_fit::recipe::{optimise_recipe, RecipeOptions, RecipeResult};
use tintlab_store::{RecipeMethod, RecipeRecord};

use super::Context;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// Global pigment parameters (section 6.4).
    Global,
    /// Local refinement around the recipe (section 7); needs the measurement database.
    Local,
}

impl Method {
    fn record(self) -> RecipeMethod {
        match self {
            Method::Global => RecipeMethod::Global,
            Method::Local => RecipeMethod::Local,
        }
    }
}

#[derive(Debug, Args)]
#[command(
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true,
    after_help = "`tintlab recipe TARGET ...` is short for `tintlab recipe compute TARGET ...`; a target \
named like a subcommand (compute, correct, list, show) is given as `tintlab recipe compute NAME`."
)]
pub struct RecipeArgs {
    #[command(subcommand)]
    pub command: Option<RecipeCommand>,
    #[command(flatten)]
    pub compute: ComputeArgs,
}

#[derive(Debug, Subcommand)]
pub enum RecipeCommand {
    /// The recipe for a target (the same as `tintlab recipe TARGET`).
    Compute(ComputeArgs),
    /// Correct the next recipe for a stored target from a measured replica: compare the replica
    /// with the target and with the model's prediction for its as-made composition, refit
    /// locally with the replica in the lab's database (eqs. 15-17), propose the next recipe.
    Correct(super::recipe_correct::CorrectArgs),
    /// The lab's recipe records: name, target, method, pigment set, distance, parent.
    List {
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// One recipe record in full (its JSON is also a recipe file for `plan` and `edit`).
    Show {
        /// The recipe's name in the lab.
        name: String,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Args)]
pub struct ComputeArgs {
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
    /// Store the recipe in the lab (--db LAB) under this name, as a record of how it was
    /// computed. The target must be stored in the lab and the pigment set be the lab's; a name
    /// that exists is refused.
    #[arg(long, value_name = "NAME")]
    pub save: Option<String>,
    /// With --save: the cured mass of one part, g (recorded with the recipe).
    #[arg(long, value_name = "GRAMS", requires = "save")]
    pub part_mass: Option<f64>,
    #[command(flatten)]
    pub model: super::pigments::ModelArgs,
    #[arg(long)]
    pub json: bool,
}

fn parse_local_weights(s: &str) -> std::result::Result<LocalWeights, String> {
    s.parse().map_err(|e: tintlab_fit::FitError| e.to_string())
}

pub fn run(a: &RecipeArgs, ctx: &Context) -> Result<()> {
    match &a.command {
        None => compute(&a.compute, ctx),
        Some(RecipeCommand::Compute(c)) => compute(c, ctx),
        Some(RecipeCommand::Correct(c)) => super::recipe_correct::run_correct(c, ctx),
        Some(RecipeCommand::List { json }) => list(*json, ctx),
        Some(RecipeCommand::Show { name, json }) => show(name, *json, ctx),
    }
}

/// What `recipe --json` prints: the result with the recipe's name (a recipe file as it is).
#[derive(Serialize)]
struct ComputeOut<'a> {
    name: String,
    target: String,
    method: RecipeMethod,
    /// The pigment set's name (recipes of another set are refused by `plan`).
    pigment_set: String,
    #[serde(flatten)]
    result: &'a RecipeResult,
    prediction: Option<crate::recipe_record::Prediction>,
    /// The name it was stored under in the lab (--save).
    saved: Option<String>,
}

fn compute(a: &ComputeArgs, ctx: &Context) -> Result<()> {
    if a.save.is_some() && !ctx.db_explicit {
        bail!("--save stores the recipe in the lab: give the lab with --db LAB");
    }
    if let Some(m) = a.part_mass {
        if !(m.is_finite() && m > 0.0) {
            bail!("--part-mass {m}: give the cured mass of one part in g (> 0)");
        }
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
    let prediction = if a.save.is_some() || a.json {
        Some(crate::recipe_record::predict(
            &set,
            model.as_ref(),
            &result,
        )?)
    } else {
        None
    };
    let saved = match &a.save {
        None => None,
        Some(name) => {
            let mut store = super::db::open_existing(&ctx.db)?;
            let origin = crate::recipe_record::Origin {
                target: &target.name,
                pigment_set: &set.name,
                method: a.method.record(),
                parent: None,
                part_mass_g: a.part_mass,
                settings: serde_json::json!({
                    "method": a.method.record(),
                    "local_weights": a.local_weights,
                    "database": match (&a.database, a.method) {
                        (_, Method::Global) => None,
                        (Some(p), _) => Some(p.display().to_string()),
                        (None, _) => Some("the lab's samples".to_string()),
                    },
                    "thickness_mm": a.thickness,
                }),
            };
            let rec = crate::recipe_record::new_record(
                name,
                &result,
                prediction.as_ref().expect("predicted for --save"),
                &origin,
            )?;
            store
                .save_recipe_record(&rec)
                .map_err(|e| anyhow::anyhow!("the recipe was NOT stored: {e}"))?;
            Some(name.clone())
        }
    };
    let out = ComputeOut {
        name: a.save.clone().unwrap_or_else(|| target.name.clone()),
        target: target.name.clone(),
        method: a.method.record(),
        pigment_set: set.name.clone(),
        result: &result,
        prediction,
        saved: saved.clone(),
    };
    super::emit(a.json, &out, || {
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
        if let Some(n) = &saved {
            s += &format!("\nstored in the lab as recipe '{n}' (`tintlab recipe show '{n}'`)");
        }
        s
    })
}

/// A record as `recipe show --json` prints it: the record with the recipe's `fractions` and
/// `thickness_mm` at the top level, so the document is also a recipe file.
#[derive(Serialize)]
struct ShowOut<'a> {
    #[serde(flatten)]
    record: &'a RecipeRecord,
    fractions: serde_json::Value,
}

fn show_out(r: &RecipeRecord) -> ShowOut<'_> {
    ShowOut {
        record: r,
        fractions: r.recipe.get("fractions").cloned().unwrap_or_default(),
    }
}

fn list(json: bool, ctx: &Context) -> Result<()> {
    let store = super::db::open_existing(&ctx.db)?;
    let records = store.recipe_records()?;
    let out: Vec<ShowOut<'_>> = records.iter().map(show_out).collect();
    super::emit(json, &out, || {
        if records.is_empty() {
            return format!(
                "the lab {} has no recipe records yet (store one with `tintlab recipe TARGET --db LAB --save NAME`)",
                ctx.db.display()
            );
        }
        let mut s = format!(
            "{:<24} {:<20} {:<10} {:<16} {:>10}  {}\n",
            "recipe", "target", "method", "pigment set", "distance", "from"
        );
        for r in &records {
            s += &format!(
                "{:<24} {:<20} {:<10} {:<16} {:>10.3e}  {}\n",
                r.name,
                r.target,
                r.method.as_str(),
                r.pigment_set,
                r.distance,
                r.parent.as_deref().unwrap_or("-")
            );
        }
        s.trim_end().to_string()
    })
}

fn show(name: &str, json: bool, ctx: &Context) -> Result<()> {
    let store = super::db::open_existing(&ctx.db)?;
    let Some(r) = store.recipe_record(name)? else {
        let names: Vec<String> = store
            .recipe_records()?
            .into_iter()
            .map(|r| r.name)
            .collect();
        bail!(
            "the lab {} has no recipe record named '{name}'; its records: {}",
            ctx.db.display(),
            if names.is_empty() {
                "none".to_string()
            } else {
                names.join(", ")
            }
        );
    };
    super::emit(json, &show_out(&r), || {
        let mut s = format!(
            "recipe '{}' for target '{}' ({} method, pigment set '{}', profile model {})\n",
            r.name,
            r.target,
            r.method.as_str(),
            r.pigment_set,
            r.profile_model
        );
        if let Some(p) = &r.parent {
            s += &format!("  from recipe '{p}'\n");
        }
        s += &format!(
            "  thickness {}; part mass {}\n",
            r.thickness_mm
                .map_or("semi-infinite".to_string(), |d| format!("{d} mm")),
            r.part_mass_g
                .map_or("not given".to_string(), |m| format!("{m} g"))
        );
        if let Some(fr) = r.recipe.get("fractions").and_then(|f| f.as_object()) {
            for (p, f) in fr {
                let f = f.as_f64().unwrap_or(f64::NAN);
                s += &format!("  {p:<8} {:>9.5} % (mass fraction {:.7})\n", f * 100.0, f);
            }
        }
        s += &format!("  distance (eq. 14) {:.3e}\n", r.distance);
        if let Some(lab) = r.prediction.get("cielab").and_then(|v| v.as_array()) {
            let v: Vec<f64> = lab.iter().filter_map(|x| x.as_f64()).collect();
            if v.len() == 3 {
                s += &format!(
                    "  predicted CIELab L* {:.2} a* {:.2} b* {:.2} ({})\n",
                    v[0],
                    v[1],
                    v[2],
                    r.prediction
                        .get("viewing")
                        .and_then(|x| x.as_str())
                        .unwrap_or("")
                );
            }
        }
        if let Some(bands) = r.prediction.get("bands").and_then(|b| b.as_object()) {
            for (b, p) in bands {
                s += &format!(
                    "  {b:<7} reflectance {:.4}, mean free path {:.3} mm\n",
                    p.get("reflectance")
                        .and_then(|x| x.as_f64())
                        .unwrap_or(f64::NAN),
                    p.get("mean_free_path_mm")
                        .and_then(|x| x.as_f64())
                        .unwrap_or(f64::NAN)
                );
            }
        }
        s += &format!(
            "  stored {}",
            r.created
                .with_timezone(&chrono::Local)
                .format("%Y-%m-%d %H:%M %Z")
        );
        s
    })
}
