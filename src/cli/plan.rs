//! `tintlab plan`: a merged dilution plan for a batch of recipes. Reads the recipe
//! files, the shelf stock (a JSON file, or the open dilutions of the lab database), optional
//! rules and pigment set, runs the planner and prints the plan or writes it as JSON.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _, Result};
use clap::Args;
use tintlab_dilution::{render, BatchItem, Plan, PlanRequest, Rules, ShelfStock};
use tintlab_model::{PigmentSet, Recipe};

use super::{emit, Context};

#[derive(Debug, Args)]
#[command(
    after_help = "With the global --db LAB, the open dilution containers of that lab database are the shelf stock; \
with --stock FILE, a JSON list of {\"label\", \"fractions\", \"mass_g\", \"expiry\"} is. Use one or the other."
)]
pub struct PlanArgs {
    /// Recipe files: each one recipe JSON or a list of them.
    #[arg(required = true, value_name = "RECIPES.json")]
    pub recipes: Vec<PathBuf>,
    /// Cured mass of each part, g (catalyst included).
    #[arg(long, default_value_t = 300.0, value_name = "GRAMS")]
    pub mass: f64,
    /// Parts to make of every recipe.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub count: u32,
    /// Shelf stock to reuse (JSON list of containers), instead of the lab database.
    #[arg(long, value_name = "FILE")]
    pub stock: Option<PathBuf>,
    /// Mixing rules (JSON object with any of the rule fields; defaults from the paper).
    #[arg(long, value_name = "FILE")]
    pub rules: Option<PathBuf>,
    /// Pigment set JSON: recipes may only name its pigments, and its cure limit applies.
    #[arg(long, value_name = "FILE")]
    pub pigments: Option<PathBuf>,
    /// Day for the stock expiry check, YYYY-MM-DD (default: today, local date: the
    /// rule the app and the store use for lot expiry).
    #[arg(long, value_name = "DATE")]
    pub today: Option<String>,
    /// Write the plan JSON to this file (for `tintlab bench run` and `tintlab sheet`).
    #[arg(long, value_name = "PLAN.json")]
    pub out: Option<PathBuf>,
    /// Replace --out if it exists.
    #[arg(long)]
    pub force: bool,
    /// Print the plan as one JSON document instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &PlanArgs, ctx: &Context) -> Result<()> {
    let mut recipes: Vec<Recipe> = Vec::new();
    let mut sets: Vec<(String, String)> = Vec::new();
    for path in &args.recipes {
        recipes.extend(Recipe::read_many(path)?);
        sets.extend(recipe_pigment_sets(path)?);
    }
    let mut rules = match &args.rules {
        Some(path) => tintlab_model::read_json::<Rules>(path, "rules file")?,
        None => Rules::default(),
    };
    let known_pigments = match &args.pigments {
        Some(path) => {
            let set = PigmentSet::read(path)?;
            rules.max_total_fraction = set.max_total_fraction;
            Some(
                set.pigment_names()
                    .into_iter()
                    .map(String::from)
                    .collect::<BTreeSet<_>>(),
            )
        }
        None => None,
    };
    check_pigment_sets(&sets, args.pigments.as_deref(), ctx)?;
    let stock = match (&args.stock, ctx.db_explicit) {
        (Some(_), true) => {
            bail!("give either --db LAB or --stock FILE as the shelf stock, not both")
        }
        (Some(path), false) => read_stock(path)?,
        (None, true) => stock_from_db(&ctx.db)?,
        (None, false) => Vec::new(),
    };
    let today = args
        .today
        .clone()
        .unwrap_or_else(|| crate::clock::today().to_string());
    let req = PlanRequest {
        items: recipes
            .into_iter()
            .map(|recipe| BatchItem {
                recipe,
                part_mass_g: args.mass,
                count: args.count,
            })
            .collect(),
        stock,
        rules,
        known_pigments,
        today: Some(today),
    };
    let plan = tintlab_dilution::plan(&req).context("cannot plan this batch")?;
    if let Some(out) = &args.out {
        write_plan(
            out,
            args,
            ctx.db_explicit.then_some(ctx.db.as_path()),
            &plan,
        )?;
    }
    emit(args.json, &plan, || {
        let mut text = render::render_text(&plan);
        if let Some(out) = &args.out {
            text.push_str(&format!("\nPlan written to {}", out.display()));
        }
        text
    })
}

/// The pigment set each recipe of the file names (`"pigment_set"`, as `recipe --json` and
/// `recipe show --json` write it), by recipe name; recipes without one are left out.
fn recipe_pigment_sets(path: &Path) -> Result<Vec<(String, String)>> {
    let v: serde_json::Value = tintlab_model::read_json(path, "recipe (or list of recipes)")?;
    let list = match v {
        serde_json::Value::Array(a) => a,
        one => vec![one],
    };
    Ok(list
        .iter()
        .filter_map(|r| {
            Some((
                r.get("name")?.as_str()?.to_string(),
                r.get("pigment_set")?.as_str()?.to_string(),
            ))
        })
        .collect())
}

/// A recipe computed with one pigment set is not planned with another: with `--pigments` the
/// set must be the recipe's; with the lab (`--db`), the lab must hold the recipe's set.
fn check_pigment_sets(
    sets: &[(String, String)],
    pigments: Option<&Path>,
    ctx: &Context,
) -> Result<()> {
    if sets.is_empty() {
        return Ok(());
    }
    if let Some(path) = pigments {
        let set = PigmentSet::read(path)?;
        if let Some((r, s)) = sets.iter().find(|(_, s)| *s != set.name) {
            bail!(
                "recipe '{r}' was computed with pigment set '{s}', not '{}' ({}): plan it with its own set, or compute it again with this one",
                set.name,
                path.display()
            );
        }
    } else if ctx.db_explicit && ctx.db.exists() {
        let store = tintlab_store::Store::open(&ctx.db)
            .with_context(|| format!("cannot open the lab database {}", ctx.db.display()))?;
        let known: Vec<String> = store.pigment_sets()?.into_iter().map(|i| i.name).collect();
        if let Some((r, s)) = sets.iter().find(|(_, s)| !known.contains(s)) {
            bail!(
                "recipe '{r}' was computed with pigment set '{s}', which the lab {} does not have ({}): plan it for the lab it was computed in, or compute it again here",
                ctx.db.display(),
                if known.is_empty() {
                    "it has none".to_string()
                } else {
                    format!("it has {}", known.join(", "))
                }
            );
        }
    }
    Ok(())
}

fn read_stock(path: &Path) -> Result<Vec<ShelfStock>> {
    Ok(tintlab_model::read_json::<Vec<ShelfStock>>(
        path,
        "shelf stock list",
    )?)
}

/// The lab's open dilution containers as shelf stock. The inventory keeps no expiry per
/// container, so none is checked.
fn stock_from_db(db: &Path) -> Result<Vec<ShelfStock>> {
    let store = super::db::open_read_only(db)?;
    let containers = store
        .containers()
        .context("cannot list the lab's containers")?;
    Ok(containers
        .into_iter()
        .filter(|c| {
            c.state == tintlab_store::ContainerState::Open
                && c.kind == tintlab_store::ContainerKind::Dilution
        })
        .map(|c| ShelfStock {
            label: c.label.clone(),
            fractions: c.pigment_fractions(),
            mass_g: c.mass_g,
            expiry: None,
        })
        .collect())
}

fn write_plan(path: &Path, args: &PlanArgs, db: Option<&Path>, plan: &Plan) -> Result<()> {
    let text = serde_json::to_string_pretty(plan)? + "\n";
    let mut inputs: Vec<&Path> = args.recipes.iter().map(|p| p.as_path()).collect();
    inputs.extend(args.stock.as_deref());
    inputs.extend(args.rules.as_deref());
    inputs.extend(args.pigments.as_deref());
    inputs.extend(db);
    super::write_out(path, args.force, &inputs, text.as_bytes())
}
