//! `tintlab recipe ... --db LAB` and `tintlab recipe correct TARGET --replica SAMPLE`:
//! the lab database as the source of pigment sets, targets and the fitting database, and the
//! correction of the next recipe by a measured replica (local method, paper section 7,
//! eqs. 15-17; see `tintlab_fit::correct`).

use std::path::Path;

use anyhow::{bail, Context as _, Result};
use clap::Args;
use serde::Serialize;
use tintlab_fit::correct::{correct_recipe, Correction, CorrectionOptions, ReplicaInput};
use tintlab_fit::database::{Database, DatabaseSample};
use tintlab_fit::local::LocalOptions;
use tintlab_fit::recipe::RecipeOptions;
use tintlab_measure::Measurement;
use tintlab_model::PigmentSet;
use tintlab_store::Store;

use super::Context;

#[derive(Debug, Args)]
pub struct CorrectArgs {
    /// The target: its name in the lab (or a Measurement JSON file of a stored target).
    pub target: String,
    /// The replica: the label of the measured cured-sample container recorded as its replica.
    #[arg(long, value_name = "SAMPLE")]
    pub replica: String,
    /// The pigment set to correct with (default: the one the replica's recipe came from, else
    /// the lab's newest).
    #[arg(long, value_name = "NAME")]
    pub pigment_set: Option<String>,
    /// Thickness of the next part, mm (default: the target's thickness).
    #[arg(long, value_name = "MM")]
    pub thickness: Option<f64>,
    /// Cure limit: the largest total pigment mass fraction (default: the pigment set's).
    #[arg(long, value_name = "FRACTION")]
    pub max_total: Option<f64>,
    /// Weight of the lab's other samples relative to this target's replicas in the local fit
    /// (eq. 16; 1 = the paper's weights, under which one replica barely moves the fit).
    #[arg(long, value_name = "W", default_value_t = 0.02)]
    pub database_weight: f64,
    /// Store the proposed recipe in the lab under this name (for the next replica to link to).
    #[arg(long, value_name = "NAME")]
    pub save_recipe: Option<String>,
    #[command(flatten)]
    pub model: super::pigments::ModelArgs,
    #[arg(long)]
    pub json: bool,
}

/// The lab database named by `--db`, which must exist.
fn lab(ctx: &Context) -> Result<Store> {
    super::db::open_existing(&ctx.db)
}

fn parse_set(value: serde_json::Value, name: &str) -> Result<PigmentSet> {
    let set: PigmentSet = serde_json::from_value(value)
        .with_context(|| format!("the lab's pigment set '{name}' is not a readable pigment set"))?;
    set.validate()
        .with_context(|| format!("the lab's pigment set '{name}'"))?;
    Ok(set)
}

/// The pigment set for `recipe`: the file given, or the lab's (`name`, default the newest).
pub fn pigment_set(file: Option<&Path>, name: Option<&str>, ctx: &Context) -> Result<PigmentSet> {
    match file {
        Some(p) => Ok(PigmentSet::read(p)?),
        None if ctx.db_explicit => {
            let store = lab(ctx)?;
            let stored = store.choose_pigment_set(name)?;
            parse_set(stored.set, &stored.info.name)
        }
        None => bail!("give the pigment set: --pigments SET.json, or a lab with --db LAB"),
    }
}

/// The target for `recipe`: a Measurement file, or (with `--db`) the name of a stored target.
pub fn target(arg: Option<&Path>, ctx: &Context) -> Result<Measurement> {
    let Some(arg) = arg else {
        bail!("give the target: a Measurement JSON file, or with --db LAB the name of a stored target");
    };
    if arg.exists() || !ctx.db_explicit {
        return Ok(Measurement::read(arg)?);
    }
    let store = lab(ctx)?;
    stored_target(&store, &arg.to_string_lossy())
}

fn stored_target(store: &Store, name: &str) -> Result<Measurement> {
    let names = store.target_names()?;
    if !names.iter().any(|n| n == name) {
        bail!(
            "no file '{name}' and no target named '{name}' in the lab {}; stored targets: {}",
            store.path().display(),
            if names.is_empty() {
                "none".to_string()
            } else {
                names.join(", ")
            }
        );
    }
    let v = store.target(name)?;
    Measurement::from_json_str(&v.to_string())
        .with_context(|| format!("the lab's target '{name}' is not a readable measurement"))
}

/// The lab's fitting database (every measured sample with a known composition) restricted to
/// the pigments of `set`: what the local method re-weights.
pub fn lab_samples(store: &Store, set: &PigmentSet) -> Result<Vec<DatabaseSample>> {
    let mut out = Vec::new();
    for s in store.fitting_samples()?.samples {
        if s.fractions.keys().any(|p| !set.pigments.contains_key(p)) {
            tracing::info!(
                "sample {} left out of the fitting database: a pigment outside '{}'",
                s.label,
                set.name
            );
            continue;
        }
        let m = Measurement::from_json_str(&s.measurement.to_string())
            .with_context(|| format!("the measurement of sample '{}' in the lab", s.label))?;
        out.push(DatabaseSample {
            name: s.label,
            set: s.set,
            fractions: s.fractions,
            measurement: m,
        });
    }
    Ok(out)
}

/// The database for `recipe --method local`: the file given, or the lab's samples.
pub fn local_database(file: Option<&Path>, set: &PigmentSet, ctx: &Context) -> Result<Database> {
    match file {
        Some(p) => Ok(Database::read(p)?),
        None if ctx.db_explicit => {
            let samples = lab_samples(&lab(ctx)?, set)?;
            if samples.is_empty() {
                bail!("the lab {} has no measured samples of known composition for the local method; add --database DB.json", ctx.db.display());
            }
            Ok(Database::new("lab samples", samples))
        }
        None => bail!(
            "--method local needs the measurement database: add --database DB.json (or --db LAB)"
        ),
    }
}

#[derive(Serialize)]
struct CorrectOut<'a> {
    #[serde(flatten)]
    correction: &'a Correction,
    target: String,
    replica: String,
    pigment_set: String,
    saved_recipe: Option<String>,
}

pub fn run_correct(a: &CorrectArgs, ctx: &Context) -> Result<()> {
    if !ctx.db_explicit {
        bail!("`recipe correct` reads the replica from the lab: give --db LAB");
    }
    let mut store = lab(ctx)?;
    let target_name = {
        let p = Path::new(&a.target);
        if p.exists() {
            Measurement::read(p)?.name
        } else {
            a.target.clone()
        }
    };
    let target = stored_target(&store, &target_name)?;
    let replica = store.replica(&a.replica)?;
    if replica.target != target_name {
        let own: Vec<String> = store
            .replicas_of(&target_name)?
            .into_iter()
            .map(|r| r.sample)
            .collect();
        bail!(
            "'{}' is a replica of target '{}', not '{}'; give a replica of '{}' ({})",
            a.replica,
            replica.target,
            target_name,
            target_name,
            if own.is_empty() {
                "it has none recorded yet".to_string()
            } else {
                format!("its replicas: {}", own.join(", "))
            }
        );
    }
    let Some(measurement) = replica.measurement.clone() else {
        bail!(
            "replica '{}' has no measurement yet; measure it and import the measurement into the lab for sample '{}' first",
            a.replica, a.replica
        );
    };
    let measurement = Measurement::from_json_str(&measurement.to_string())
        .with_context(|| format!("the measurement of replica '{}'", a.replica))?;
    let set_name = match (&a.pigment_set, &replica.pigment_set) {
        (Some(given), Some(own)) if given != own => bail!(
            "replica '{}' was made to a recipe from pigment set '{own}', not '{given}': its prediction and correction belong to '{own}' (drop --pigment-set)",
            a.replica
        ),
        (Some(given), _) => Some(given.clone()),
        (None, own) => own.clone(),
    };
    let stored = store.choose_pigment_set(set_name.as_deref())?;
    let set = parse_set(stored.set, &stored.info.name)?;
    let others = lab_samples(&store, &set)?;
    let model = super::pigments::model_from(&a.model)?;
    let opts = CorrectionOptions {
        local: LocalOptions {
            recipe: RecipeOptions {
                thickness_mm: a.thickness,
                max_total_fraction: a.max_total,
                reflectance: a.model.weighting()?,
                ..RecipeOptions::default()
            },
            ..LocalOptions::default()
        },
        database_weight: a.database_weight,
        ..CorrectionOptions::default()
    };
    let earlier: Vec<String> = store
        .replicas_of(&target_name)?
        .into_iter()
        .map(|r| r.sample)
        .collect();
    let input = ReplicaInput {
        name: replica.sample.clone(),
        fractions: replica.as_made.clone(),
        measurement,
    };
    let c = correct_recipe(
        model.as_ref(),
        &set,
        &others,
        &earlier,
        &target,
        &input,
        &opts,
    )?;
    if let Some(name) = &a.save_recipe {
        // The next recipe is a lab record: its target, set, parent (the recipe the replica was
        // made to, when it was a stored one) and prediction.
        let prediction = crate::recipe_record::predict(&set, model.as_ref(), &c.recipe)?;
        let parent = replica.recipe_name.as_deref().filter(|n| {
            store
                .recipe_names()
                .is_ok_and(|all| all.iter().any(|x| x == n))
        });
        let origin = crate::recipe_record::Origin {
            target: &target_name,
            pigment_set: &set.name,
            method: tintlab_store::RecipeMethod::Correction,
            parent,
            part_mass_g: None,
            settings: serde_json::json!({
                "replica": a.replica,
                "database_weight": a.database_weight,
                "thickness_mm": a.thickness,
            }),
        };
        let rec = crate::recipe_record::new_record(name, &c.recipe, &prediction, &origin)?;
        store
            .save_recipe_record(&rec)
            .map_err(|e| anyhow::anyhow!("the next recipe was NOT stored: {e}"))?;
    }
    let out = CorrectOut {
        correction: &c,
        target: target_name.clone(),
        replica: a.replica.clone(),
        pigment_set: set.name.clone(),
        saved_recipe: a.save_recipe.clone(),
    };
    super::emit(a.json, &out, || human(&out))
}

fn human(o: &CorrectOut<'_>) -> String {
    let c = o.correction;
    let mut s = format!(
        "correction for '{}' from replica '{}' (pigment set '{}'):\n",
        o.target, o.replica, o.pigment_set
    );
    s += "  as made (from the weighings):";
    for (p, f) in &c.as_made_fractions {
        s += &format!(" {p} {:.5} %", f * 100.0);
    }
    s += "\n";
    s += &format!(
        "  replica vs target: distance {:.3e} (the model predicted {:.3e} for it as made)\n",
        c.replica_distance, c.predicted_replica_distance
    );
    s += &format!(
        "  model error at the replica: {:.3e} (eq. 7 summed over bands)\n",
        c.model_error_at_replica
    );
    s += &c.diagnosis_text;
    s += "\nnext recipe (local refit with the replica in the database):\n";
    for (p, f) in &c.fractions {
        s += &format!("  {p:<8} {:>9.5} % (mass fraction {:.7})\n", f * 100.0, f);
    }
    s += &format!(
        "predicted distance {:.3e}; {} local round(s); {} database sample(s)",
        c.predicted_distance, c.iterations, c.database_samples
    );
    if let Some(n) = &o.saved_recipe {
        s += &format!("\nstored in the lab as recipe '{n}'");
    }
    s
}
