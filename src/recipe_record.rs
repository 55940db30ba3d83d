//! A computed recipe as a lab record: what `tintlab recipe --save` and the app's Targets screen
//! store (the store's [`NewRecipeRecord`]) and what `recipe --json` prints. One home for the
//! predicted appearance a record keeps: per band the predicted reflectance (the fit's) and the
//! transport mean free path 1/σ_t' (mm) of the mix, and its CIELab under D65 and the CIE 1931
//! 2° observer, at the part's thickness. And the way back: a measured cured sample poured
//! from a plan's final mix of a recorded recipe is a replica of that recipe's target
//! ([`register_replica_from_lineage`]).

use anyhow::{Context as _, Result};
use serde::Serialize;
use tintlab_edit::tintlab_color::{ColorPipeline, Illuminant, Observer};
use tintlab_edit::Appearance;
use tintlab_fit::forward::ForwardModel;
use tintlab_fit::recipe::RecipeResult;
use tintlab_model::{PigmentSet, Recipe};
use tintlab_store::{NewRecipeRecord, RecipeMethod};

/// The viewing every record's CIELab is computed under.
pub const VIEWING: &str = "D65, CIE 1931 2°";

/// One band of the predicted appearance.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BandPrediction {
    /// Predicted total reflectance of the part (the recipe fit's).
    pub reflectance: f64,
    /// Transport mean free path 1/σ_t' of the mix, mm.
    pub mean_free_path_mm: f64,
}

/// The predicted appearance of a recipe's part.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Prediction {
    /// Per band (blue, cyan, green, orange, red).
    pub bands: std::collections::BTreeMap<String, BandPrediction>,
    /// CIELab [L*, a*, b*] under [`VIEWING`].
    pub cielab: [f64; 3],
    pub viewing: String,
    /// The thickness it is predicted at, mm (`None`: semi-infinite).
    pub thickness_mm: Option<f64>,
}

/// Predict the appearance of `result`'s recipe with `set` through `model`.
pub fn predict(
    set: &PigmentSet,
    model: &dyn ForwardModel,
    result: &RecipeResult,
) -> Result<Prediction> {
    let pipeline = ColorPipeline::with_defaults(Illuminant::D65, Observer::Cie1931TwoDegree)
        .context("loading the colour tables")?;
    let app = Appearance::new(set, model, &pipeline, result.thickness_mm)?;
    let c: Vec<f64> = app
        .names
        .iter()
        .map(|n| result.fractions.get(n).copied().unwrap_or(0.0))
        .collect();
    let lab = app.color(&c)?.lab;
    let mfp = app.mean_free_path_mm(&c)?;
    let bands = set
        .bands
        .iter()
        .zip(mfp)
        .map(|(b, m)| {
            let reflectance = result.predicted.get(b).map_or(f64::NAN, |p| p.reflectance);
            (
                b.name().to_string(),
                BandPrediction {
                    reflectance,
                    mean_free_path_mm: m,
                },
            )
        })
        .collect();
    Ok(Prediction {
        bands,
        cielab: [lab.l, lab.a, lab.b],
        viewing: VIEWING.to_string(),
        thickness_mm: result.thickness_mm,
    })
}

/// What a recipe was computed from, for its record.
pub struct Origin<'a> {
    pub target: &'a str,
    pub pigment_set: &'a str,
    pub method: RecipeMethod,
    pub parent: Option<&'a str>,
    pub part_mass_g: Option<f64>,
    /// The options that changed the result, beyond those the result carries.
    pub settings: serde_json::Value,
}

/// The Recipe (name, thickness, fractions with the zeros left out) of a result.
pub fn recipe_of(name: &str, result: &RecipeResult) -> Recipe {
    Recipe {
        name: name.to_string(),
        thickness_mm: result.thickness_mm,
        fractions: result
            .fractions
            .iter()
            .filter(|(_, f)| **f > 0.0)
            .map(|(p, f)| (p.clone(), *f))
            .collect(),
    }
}

/// The record to store for `result` under `name`.
pub fn new_record(
    name: &str,
    result: &RecipeResult,
    prediction: &Prediction,
    origin: &Origin<'_>,
) -> Result<NewRecipeRecord> {
    let mut settings = serde_json::json!({
        "max_total_fraction": result.max_total_fraction,
        "reflectance_term": result.reflectance.term,
        "reflectance_weight": result.reflectance.w0,
        "model": result.model,
    });
    if let (Some(s), Some(extra)) = (settings.as_object_mut(), origin.settings.as_object()) {
        for (k, v) in extra {
            s.insert(k.clone(), v.clone());
        }
    }
    let mut recipe = serde_json::to_value(recipe_of(name, result))?;
    recipe["pigment_set"] = serde_json::Value::String(origin.pigment_set.to_string());
    recipe["target"] = serde_json::Value::String(origin.target.to_string());
    Ok(NewRecipeRecord {
        recipe,
        target: origin.target.to_string(),
        pigment_set: origin.pigment_set.to_string(),
        parent: origin.parent.map(String::from),
        method: origin.method,
        profile_model: result.profile_model.as_str().to_string(),
        thickness_mm: result.thickness_mm,
        part_mass_g: origin.part_mass_g,
        distance: result.distance,
        prediction: serde_json::to_value(prediction)?,
        settings,
    })
}

/// Record the cured sample `label` as a replica of the target its recipe was computed for, the
/// same as `tintlab replica add`, when its lineage leads to a plan's final mix of a recorded
/// recipe (and it is not a replica yet). Returns the target's name when it recorded one.
pub fn register_replica_from_lineage(
    store: &mut tintlab_store::Store,
    label: &str,
    thickness_mm: Option<f64>,
) -> Result<Option<String>> {
    if store.replica(label).is_ok() {
        return Ok(None);
    }
    for (plan_id, step_id) in store.plan_steps_behind(label)? {
        let stored = store.plan(plan_id)?;
        let Ok(plan) = serde_json::from_value::<tintlab_dilution::Plan>(stored.plan) else {
            continue;
        };
        let Some(recipe) = plan
            .step(&step_id)
            .filter(|s| s.kind == tintlab_dilution::StepKind::FinalMix)
            .and_then(|s| s.recipe.clone())
        else {
            continue;
        };
        let Some(rec) = store.recipe_record(&recipe)? else {
            continue;
        };
        store
            .record_replica(&tintlab_store::NewReplica {
                sample: label.to_string(),
                target: rec.target.clone(),
                recipe: rec.recipe.clone(),
                recipe_name: Some(rec.name.clone()),
                plan_id: Some(plan_id),
                pigment_set: Some(rec.pigment_set.clone()),
                thickness_mm: thickness_mm.or(rec.thickness_mm),
            })
            .with_context(|| format!("cannot record '{label}' as a replica of '{}'", rec.target))?;
        return Ok(Some(rec.target));
    }
    Ok(None)
}
