//! `tintlab replica add` and `tintlab replica list`: record a cured sample
//! as a replica of a stored target, so that `tintlab recipe correct TARGET --replica SAMPLE` can
//! compare it with the target once it is measured, and list the lab's replicas.
//!
//! The store refuses what it cannot record (`Store::record_replica`); this module checks the
//! command line's own inputs first (the recipe file, the names it refers to) so every refusal
//! says which option was wrong and what to do, and the lab is never written on a refusal.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _, Result};
use chrono::{DateTime, Utc};
use clap::{Args, Subcommand};
use serde::Serialize;
use tintlab_model::PigmentSet;
use tintlab_store::{NewReplica, PlanId, Replica, Store};

use super::Context;

#[derive(Debug, Args)]
pub struct ReplicaArgs {
    #[command(subcommand)]
    pub command: ReplicaCommand,
}

#[derive(Debug, Subcommand)]
pub enum ReplicaCommand {
    /// Record a cured sample as a replica of a stored target (its weighings must be recorded:
    /// the as-made composition comes from them). Recording it again for the same target updates
    /// its recipe, plan, pigment set and thickness.
    Add(AddArgs),
    /// List the lab's replicas (of one target, or of all) with their recipe, as-made
    /// composition and whether they are measured.
    List(ListArgs),
}

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("recipe_source").required(true).args(["recipe", "recipe_file"])))]
pub struct AddArgs {
    /// The label of the cured-sample container poured for the replica.
    #[arg(value_name = "SAMPLE")]
    pub sample: String,
    /// The name of the stored target the replica reproduces.
    #[arg(long, value_name = "TARGET")]
    pub target: String,
    /// The recipe it was made to, by its name in the lab (e.g. one stored by
    /// `tintlab recipe correct ... --save-recipe NAME`).
    #[arg(long, value_name = "NAME")]
    pub recipe: Option<String>,
    /// The recipe it was made to, as a JSON file with "fractions": {pigment: mass fraction}
    /// (e.g. the output of `tintlab recipe TARGET --json`).
    #[arg(long, value_name = "FILE.json")]
    pub recipe_file: Option<PathBuf>,
    /// The id of the stored plan the bench followed for it (or its name, when one plan has it).
    #[arg(long, value_name = "PLAN")]
    pub plan: Option<String>,
    /// The lab's pigment set the recipe was computed with (`recipe correct` then corrects with
    /// it; default: none recorded, and `recipe correct` uses the lab's newest set).
    #[arg(long, value_name = "NAME")]
    pub pigment_set: Option<String>,
    /// The sample's thickness, mm (default: the recipe's "thickness_mm"; without either, the
    /// sample is taken as semi-infinite).
    #[arg(long, value_name = "MM", allow_negative_numbers = true)]
    pub thickness: Option<f64>,
    /// Print the recorded replica as one JSON document.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct ListArgs {
    /// Only the replicas of this stored target (default: every target's).
    #[arg(value_name = "TARGET")]
    pub target: Option<String>,
    /// Print the list as one JSON document.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &ReplicaArgs, ctx: &Context) -> Result<()> {
    match &a.command {
        ReplicaCommand::Add(args) => add(args, ctx),
        ReplicaCommand::List(args) => list(args, ctx),
    }
}

fn lab(ctx: &Context) -> Result<Store> {
    if !ctx.db_explicit {
        tracing::info!("replica: using the default lab {}", ctx.db.display());
    }
    super::db::open_existing(&ctx.db)
}

/// What `replica add --json` prints: the stored replica, plus its as-made pigments in percent.
#[derive(Serialize)]
struct AddOut<'a> {
    #[serde(flatten)]
    replica: &'a Replica,
    as_made_percent: BTreeMap<String, f64>,
}

fn add(a: &AddArgs, ctx: &Context) -> Result<()> {
    let mut store = lab(ctx)?;
    require_target(&store, &a.target)?;
    let (recipe, recipe_name) = match (&a.recipe, &a.recipe_file) {
        (Some(name), _) => (stored_recipe(&store, name)?, Some(name.clone())),
        (None, Some(file)) => (recipe_file(file)?, None),
        (None, None) => {
            bail!("give the recipe: --recipe NAME (stored in the lab) or --recipe-file FILE.json")
        }
    };
    let fractions =
        recipe_fractions(&recipe).with_context(|| match (&recipe_name, &a.recipe_file) {
            (Some(n), _) => format!("the lab's recipe '{n}'"),
            (None, Some(f)) => format!("the recipe file {}", f.display()),
            (None, None) => "the recipe".into(),
        })?;
    if let Some(set) = &a.pigment_set {
        check_pigments_in_set(&store, set, &fractions)?;
    }
    let thickness_mm = match a.thickness {
        Some(t) => {
            check_thickness(t).context("--thickness")?;
            Some(t)
        }
        None => match recipe.get("thickness_mm") {
            None | Some(serde_json::Value::Null) => None,
            Some(v) => {
                let t = v.as_f64().filter(|t| t.is_finite() && *t > 0.0).ok_or_else(|| {
                    anyhow::anyhow!(
                        "the recipe's \"thickness_mm\" is {v}, not a thickness > 0 mm; give the sample's thickness with --thickness MM"
                    )
                })?;
                Some(t)
            }
        },
    };
    let plan_id = a
        .plan
        .as_deref()
        .map(|p| resolve_plan(&store, p))
        .transpose()?;
    if let Ok(existing) = store.replica(&a.sample) {
        if existing.target != a.target {
            bail!(
                "'{}' is already recorded as a replica of target '{}', not '{}': a sample reproduces one target. Pour a new cured sample for '{}' (or give --target '{}' to update its record)",
                a.sample, existing.target, a.target, a.target, existing.target
            );
        }
    }
    let new = NewReplica {
        sample: a.sample.clone(),
        target: a.target.clone(),
        recipe,
        recipe_name,
        plan_id,
        pigment_set: a.pigment_set.clone(),
        thickness_mm,
    };
    let replica = store.record_replica(&new).with_context(|| {
        format!(
            "cannot record '{}' as a replica of '{}' (the lab is unchanged)",
            a.sample, a.target
        )
    })?;
    let out = AddOut {
        as_made_percent: percent(&replica.as_made),
        replica: &replica,
    };
    super::emit(a.json, &out, || {
        let mut s = format!(
            "recorded '{}' as a replica of target '{}'\n",
            replica.sample, replica.target
        );
        s += &describe(&replica, "  ");
        let correct = format!(
            "`tintlab recipe correct '{}' --replica '{}'{}`",
            replica.target,
            replica.sample,
            if ctx.db_explicit {
                format!(" --db '{}'", ctx.db.display())
            } else {
                String::new()
            }
        );
        s += &if replica.measurement.is_some() {
            format!("\nnext: {correct} proposes the next recipe")
        } else {
            format!(
                "\nnext: measure '{}', import the measurement for sample '{}' into the lab, then {correct}",
                replica.sample, replica.sample
            )
        };
        s
    })
}

/// One line of `replica list --json` (the newest measurement itself is left out; `measured` and
/// `measurements` say whether there is one).
#[derive(Serialize)]
struct ListEntry {
    sample: String,
    target: String,
    recipe_name: Option<String>,
    recipe_fractions: BTreeMap<String, f64>,
    plan_id: Option<PlanId>,
    pigment_set: Option<String>,
    thickness_mm: Option<f64>,
    created: DateTime<Utc>,
    as_made: BTreeMap<String, f64>,
    as_made_percent: BTreeMap<String, f64>,
    made_mass_g: f64,
    measured: bool,
    measurements: usize,
}

#[derive(Serialize)]
struct ListOut {
    target: Option<String>,
    replicas: Vec<ListEntry>,
}

fn list(a: &ListArgs, ctx: &Context) -> Result<()> {
    let store = super::db::open_read_only(&ctx.db)?;
    let targets = match &a.target {
        Some(t) => {
            require_target(&store, t)?;
            vec![t.clone()]
        }
        None => store.target_names()?,
    };
    let mut replicas = Vec::new();
    for t in &targets {
        replicas.extend(store.replicas_of(t)?);
    }
    let entries: Vec<ListEntry> = replicas
        .iter()
        .map(|r| ListEntry {
            sample: r.sample.clone(),
            target: r.target.clone(),
            recipe_name: r.recipe_name.clone(),
            // Recorded recipes were checked on the way in; an unreadable one lists as empty.
            recipe_fractions: recipe_fractions(&r.recipe).unwrap_or_default(),
            plan_id: r.plan_id,
            pigment_set: r.pigment_set.clone(),
            thickness_mm: r.thickness_mm,
            created: r.created,
            as_made: r.as_made.clone(),
            as_made_percent: percent(&r.as_made),
            made_mass_g: r.made_mass_g,
            measured: r.measurement.is_some(),
            measurements: r.measurements,
        })
        .collect();
    let out = ListOut {
        target: a.target.clone(),
        replicas: entries,
    };
    super::emit(a.json, &out, || {
        if replicas.is_empty() {
            return match &a.target {
                Some(t) => format!("no replicas of target '{t}' recorded yet; record one with `tintlab replica add SAMPLE --target '{t}' --recipe NAME`"),
                None => "no replicas recorded yet; record one with `tintlab replica add SAMPLE --target TARGET --recipe NAME`".into(),
            };
        }
        let mut s = String::new();
        for r in &replicas {
            s += &format!("{} (replica of '{}')\n", r.sample, r.target);
            s += &describe(r, "  ");
            s += "\n";
        }
        s.pop();
        s
    })
}

/// The human description of a replica: recipe, as made, set, thickness, plan, measurement.
fn describe(r: &Replica, indent: &str) -> String {
    // Pigments the recipe gives 0 were not used: leave them out, as `as_made` does.
    let recipe: BTreeMap<String, f64> = recipe_fractions(&r.recipe)
        .unwrap_or_default()
        .into_iter()
        .filter(|(_, f)| *f > 0.0)
        .collect();
    let mut s = format!(
        "{indent}recipe: {} ({})\n",
        r.recipe_name
            .as_deref()
            .unwrap_or("from a file, not stored by name"),
        percent_text(&recipe)
    );
    s += &format!(
        "{indent}as made: {} of {:.3} g (from {} weighing(s))\n",
        percent_text(&r.as_made),
        r.made_mass_g,
        r.weighings.len()
    );
    s += &format!(
        "{indent}pigment set: {}; thickness: {}; plan: {}\n",
        r.pigment_set
            .as_deref()
            .unwrap_or("none recorded (the lab's newest)"),
        r.thickness_mm
            .map(|t| format!("{t} mm"))
            .unwrap_or_else(|| "semi-infinite".into()),
        r.plan_id
            .map(|p| p.to_string())
            .unwrap_or_else(|| "none".into())
    );
    s += &format!(
        "{indent}measured: {}",
        match r.measurements {
            0 => "no".to_string(),
            n => format!("yes ({n} measurement(s))"),
        }
    );
    s
}

fn percent(f: &BTreeMap<String, f64>) -> BTreeMap<String, f64> {
    f.iter().map(|(k, v)| (k.clone(), v * 100.0)).collect()
}

fn percent_text(f: &BTreeMap<String, f64>) -> String {
    if f.is_empty() {
        return "no pigment".into();
    }
    f.iter()
        .map(|(k, v)| format!("{k} {:.4} %", v * 100.0))
        .collect::<Vec<_>>()
        .join(", ")
}

fn require_target(store: &Store, name: &str) -> Result<()> {
    let names = store.target_names()?;
    if !names.iter().any(|n| n == name) {
        bail!(
            "no target named '{name}' in the lab {}; stored targets: {}",
            store.path().display(),
            if names.is_empty() {
                "none (store the target's measurement first)".to_string()
            } else {
                names.join(", ")
            }
        );
    }
    Ok(())
}

fn stored_recipe(store: &Store, name: &str) -> Result<serde_json::Value> {
    store.recipe(name).map_err(|_| {
        anyhow::anyhow!(
            "no recipe named '{name}' in the lab {}; give the recipe's file with --recipe-file FILE.json instead (or store it, e.g. `tintlab recipe correct ... --save-recipe '{name}'`)",
            store.path().display()
        )
    })
}

fn recipe_file(path: &Path) -> Result<serde_json::Value> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the recipe file {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| {
        format!(
            "the recipe file {} is not JSON; give a recipe JSON such as the output of `tintlab recipe TARGET --json`",
            path.display()
        )
    })
}

/// The recipe's pigment mass fractions, checked: each finite and >= 0, together at most 1.
fn recipe_fractions(recipe: &serde_json::Value) -> Result<BTreeMap<String, f64>> {
    let Some(obj) = recipe.get("fractions").and_then(|f| f.as_object()) else {
        bail!("it has no \"fractions\": {{pigment: mass fraction, ...}} object");
    };
    let mut out = BTreeMap::new();
    for (pigment, v) in obj {
        match v.as_f64() {
            Some(x) if x.is_finite() && x >= 0.0 => {
                out.insert(pigment.clone(), x);
            }
            _ => bail!("the fraction of '{pigment}' is {v}; a mass fraction is a number >= 0"),
        }
    }
    let total: f64 = out.values().sum();
    if total > 1.0 {
        bail!(
            "its fractions add up to {total} (more than the whole part); fractions are mass fractions (0.002 = 0.2 %), not percent"
        );
    }
    Ok(out)
}

fn check_thickness(t: f64) -> Result<()> {
    if !(t.is_finite() && t > 0.0) {
        bail!("thickness {t} mm is not valid; give the sample's thickness in mm, > 0");
    }
    Ok(())
}

fn check_pigments_in_set(
    store: &Store,
    name: &str,
    fractions: &BTreeMap<String, f64>,
) -> Result<()> {
    let stored = store.choose_pigment_set(Some(name))?;
    let set: PigmentSet = serde_json::from_value(stored.set)
        .with_context(|| format!("the lab's pigment set '{name}' is not a readable pigment set"))?;
    let outside: Vec<&str> = fractions
        .keys()
        .filter(|p| !set.pigments.contains_key(*p))
        .map(String::as_str)
        .collect();
    if !outside.is_empty() {
        bail!(
            "the recipe uses {} not in pigment set '{name}' ({}); give the pigment set the recipe was computed with",
            outside.iter().map(|p| format!("'{p}'")).collect::<Vec<_>>().join(", "),
            set.pigment_names().join(", ")
        );
    }
    Ok(())
}

/// `--plan`: a stored plan's id, or the name of exactly one stored plan.
fn resolve_plan(store: &Store, arg: &str) -> Result<PlanId> {
    let plans = store.plans()?;
    if let Ok(id) = arg.parse::<PlanId>() {
        if plans.iter().any(|p| p.id == id) {
            return Ok(id);
        }
    }
    let named: Vec<_> = plans.iter().filter(|p| p.name == arg).collect();
    match named.as_slice() {
        [one] => Ok(one.id),
        [] => bail!(
            "no plan '{arg}' in the lab (by id or name); stored plans: {}",
            if plans.is_empty() {
                "none".to_string()
            } else {
                plans
                    .iter()
                    .map(|p| format!("{} '{}'", p.id, p.name))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        ),
        many => bail!(
            "{} plans are named '{arg}' (ids {}); give the id of the one the bench followed",
            many.len(),
            many.iter()
                .map(|p| p.id.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// One fraction as a recipe file might hold it: a mass fraction, or something that is not.
    #[derive(Debug, Clone)]
    enum Entry {
        Fraction(f64),
        Negative(f64),
        Text(String),
        Null,
        Flag(bool),
    }

    fn entry() -> impl Strategy<Value = Entry> {
        prop_oneof![
            4 => (0.0f64..0.4).prop_map(Entry::Fraction),
            1 => (-1.0f64..-1e-9).prop_map(Entry::Negative),
            1 => "[0-9. %]{0,6}".prop_map(Entry::Text),
            1 => Just(Entry::Null),
            1 => any::<bool>().prop_map(Entry::Flag),
        ]
    }

    proptest! {
        /// A recipe is accepted exactly when every fraction is a number >= 0 and they sum to at
        /// most 1, and then its fractions are the file's.
        #[test]
        fn recipe_fractions_accept_exactly_mass_fractions(
            entries in proptest::collection::btree_map("[a-z]{1,6}", entry(), 0..6),
            with_fractions in proptest::bool::weighted(0.9),
        ) {
            let mut obj = serde_json::Map::new();
            for (k, e) in &entries {
                let v = match e {
                    Entry::Fraction(x) | Entry::Negative(x) => serde_json::json!(x),
                    Entry::Text(t) => serde_json::json!(t),
                    Entry::Null => serde_json::Value::Null,
                    Entry::Flag(b) => serde_json::json!(b),
                };
                obj.insert(k.clone(), v);
            }
            let recipe = if with_fractions {
                serde_json::json!({"name": "r", "fractions": obj})
            } else {
                serde_json::json!({"name": "r", "fraction": obj})
            };
            let all_fractions = entries.values().all(|e| matches!(e, Entry::Fraction(_)));
            let sum: f64 = entries
                .values()
                .map(|e| if let Entry::Fraction(x) = e { *x } else { 0.0 })
                .sum();
            let got = recipe_fractions(&recipe);
            if with_fractions && all_fractions && sum <= 1.0 {
                let f = got.unwrap();
                prop_assert_eq!(f.len(), entries.len());
                for (k, e) in &entries {
                    if let Entry::Fraction(x) = e {
                        prop_assert_eq!(f[k], *x);
                    }
                }
            } else {
                let e = got.unwrap_err().to_string();
                prop_assert!(
                    e.contains("fractions") || e.contains("fraction of"),
                    "unclear error: {}", e
                );
            }
        }

        /// Whatever bytes a recipe file holds, reading it gives a recipe or an error naming the
        /// file, never a panic.
        #[test]
        fn any_recipe_file_is_read_or_refused_by_name(bytes in proptest::collection::vec(any::<u8>(), 0..64)) {
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("recipe.json");
            std::fs::write(&path, &bytes).unwrap();
            match recipe_file(&path) {
                Ok(v) => {
                    let _ = recipe_fractions(&v);
                }
                Err(e) => prop_assert!(format!("{e:#}").contains("recipe.json"), "{:#}", e),
            }
        }
    }

    #[test]
    fn a_thickness_must_be_positive_and_finite() {
        assert!(check_thickness(0.5).is_ok());
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = check_thickness(bad).unwrap_err().to_string();
            assert!(e.contains("is not valid") && e.contains("> 0"), "{e}");
        }
    }
}
