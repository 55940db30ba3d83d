//! What a re-optimisation needs that the plan does not carry, found in the lab's records: the
//! recipe (by the name the final mix step carries) for the part's thickness, the newest stored
//! pigment set that has every pigment of the part, and the measured target of the recipe when
//! the lab has one (a target named like the recipe, or `target: <recipe>`). The headless runner
//! reads them from the store, the TUI from its snapshot; both then call [`propose`].

use std::path::Path;

use anyhow::{Context as _, Result};
use tintlab_bench::{Context, Proposal, ReoptimiseRequest};
use tintlab_edit::tintlab_color::{ColorPipeline, Illuminant, Observer};
use tintlab_measure::Measurement;
use tintlab_model::{PigmentSet, Recipe};
use tintlab_store::Store;

/// The lab's records a re-optimisation may draw on.
#[derive(Debug, Clone, Default)]
pub struct LabRecords {
    /// Oldest first.
    pub pigment_sets: Vec<PigmentSet>,
    pub recipes: Vec<Recipe>,
    pub targets: Vec<Measurement>,
}

/// Read a records table's JSON column, skipping rows this version cannot read.
fn rows<T>(store: &Store, sql: &str, parse: impl Fn(&str) -> Option<T>) -> Result<Vec<T>> {
    let mut st = store.connection().prepare(sql)?;
    let texts = st.query_map([], |r| r.get::<_, String>(0))?;
    let mut out = Vec::new();
    for t in texts {
        if let Some(v) = parse(&t?) {
            out.push(v);
        }
    }
    Ok(out)
}

impl LabRecords {
    pub fn from_store(store: &Store) -> Result<LabRecords> {
        Ok(LabRecords {
            pigment_sets: rows(
                store,
                "SELECT pigment_set_json FROM pigment_sets ORDER BY id",
                |t| serde_json::from_str(t).ok(),
            )
            .context("cannot read the pigment sets")?,
            recipes: rows(store, "SELECT recipe_json FROM recipes ORDER BY id", |t| {
                serde_json::from_str(t).ok()
            })
            .context("cannot read the recipes")?,
            targets: rows(
                store,
                "SELECT measurement_json FROM targets ORDER BY name",
                |t| Measurement::from_json_str(t).ok(),
            )
            .context("cannot read the targets")?,
        })
    }
}

/// Look up the recipe, set and target of the request and re-optimise. Errors say what is missing
/// and that declining is the way on.
pub fn propose(
    data_dir: &Path,
    lab: &LabRecords,
    req: &ReoptimiseRequest,
) -> std::result::Result<Proposal, String> {
    // A dilution or a part with its catalyst in cannot be re-optimised: say so first.
    tintlab_bench::reoptimise::poured_mix(req).map_err(|e| e.to_string())?;
    let name = req.recipe.clone().unwrap_or_default();
    let recipe = lab.recipes.iter().find(|r| r.name == name);
    let pigments: Vec<&String> = req
        .planned_fractions
        .keys()
        .chain(req.inputs.iter().flat_map(|x| x.fractions.keys()))
        .collect();
    let set = lab
        .pigment_sets
        .iter()
        .rev()
        .find(|s| pigments.iter().all(|p| s.pigments.contains_key(p.as_str())));
    let Some(set) = set else {
        return Err(if lab.pigment_sets.is_empty() {
            "the lab database has no pigment set to predict the part's colour with (store one, e.g. `tintlab pigments fit ... --db`); decline to go on".into()
        } else {
            "no stored pigment set has every pigment of this part; decline to go on".into()
        });
    };
    let Some(recipe) = recipe else {
        return Err(format!(
            "the recipe '{name}' is not in the lab database, so its part thickness is unknown; decline to go on"
        ));
    };
    let target = lab
        .targets
        .iter()
        .find(|t| t.name == name || t.name == format!("target: {name}"));
    let model = tintlab_fit::forward::default_model(data_dir).map_err(|e| e.to_string())?;
    let pipeline = ColorPipeline::with_defaults(Illuminant::D65, Observer::Cie1931TwoDegree)
        .map_err(|e| format!("cannot load the colour tables: {e}"))?;
    let ctx = Context {
        model: model.as_ref(),
        set,
        pipeline: &pipeline,
        thickness_mm: recipe.thickness_mm,
        target,
    };
    tintlab_bench::propose(req, &ctx).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use tintlab_bench::{Effect, Event, Key, Machine};

    /// Table 2 made exactly up to s46, then green 5 g over after blue: the stuck request.
    fn stuck() -> ReoptimiseRequest {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
        let text =
            std::fs::read_to_string(dir.join("crates/bench/tests/data/table2-300g-plan.json"))
                .unwrap();
        let plan: tintlab_dilution::Plan = serde_json::from_str(&text).unwrap();
        let s46 = plan.steps.iter().position(|s| s.id == "s46").unwrap();
        let before: Vec<(String, f64)> = plan.steps[..s46]
            .iter()
            .flat_map(|s| s.inputs.iter().map(move |x| (s.id.clone(), x.grams)))
            .collect();
        let mut m = Machine::resume(plan, &before).unwrap();
        for extra in [0.0, 5.0] {
            m.handle(Event::Key(Key::Tare));
            let t = m.target_g().unwrap() + extra;
            m.handle(Event::Reading {
                grams: t,
                stable: true,
            });
            m.handle(Event::Key(Key::Override));
            if let Effect::Reoptimise(r) = m.handle(Event::Committed) {
                return *r;
            }
        }
        panic!("s46 did not get stuck")
    }

    #[test]
    fn lookups_say_what_is_missing_and_find_what_is_there() {
        let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
        let req = stuck();
        let e = propose(&data, &LabRecords::default(), &req).unwrap_err();
        assert!(e.contains("no pigment set"), "{e}");
        let set = PigmentSet::read(&data.join("pigments/papas2013-table1.json")).unwrap();
        let mut lab = LabRecords {
            pigment_sets: vec![set],
            ..Default::default()
        };
        let e = propose(&data, &lab, &req).unwrap_err();
        assert!(
            e.contains("silicone mixture 1") && e.contains("not in the lab"),
            "{e}"
        );
        lab.recipes = Recipe::read_many(&data.join("recipes/papas2013-table2.json")).unwrap();
        let p = propose(&data, &lab, &req).unwrap();
        assert_eq!(p.recipe, "silicone mixture 1");
        assert!(p.target.is_none());
        let mut dilution = req.clone();
        dilution.recipe = None;
        let e = propose(&data, &lab, &dilution).unwrap_err();
        assert!(e.contains("dilution"), "{e}");
    }
}
