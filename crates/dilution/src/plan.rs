//! The Plan: the planner's output and the document the bench and the printed sheets work from.
//! A DAG of mixing steps in working order (every input names a material, a shelf container or an
//! earlier step), the final parts with their predicted composition and error, and the summary.
//!
//! Units: every mass is in grams (`_g`/`grams`), every composition a mass fraction (0.01 = 1 %),
//! `_percent` fields are percent. `fractions` of a dilution are of its uncured part-A mix; those
//! of a final mix are of the cured part (catalyst included), like the recipe's.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::Rules;

/// Version of the Plan JSON layout; raised when a field changes meaning.
pub const PLAN_FORMAT_VERSION: u32 = 1;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub version: u32,
    /// Steps in working order: dilutions from the least to the most dilute, then final mixes.
    pub steps: Vec<Step>,
    /// One entry per final mix (a recipe's parts may need several mixes when large).
    pub parts: Vec<Part>,
    /// Number of additions weighed (all inputs of all steps, catalyst included).
    pub weighings: usize,
    /// Silicone made in intermediates beyond what later steps draw (the loss allowance included), g.
    pub waste_grams: f64,
    /// Pigments left out because they are below the drop thresholds.
    pub dropped: Vec<Dropped>,
    /// Materials to fetch (base, catalyst, master batches) and how much of each, g.
    pub materials: Vec<Material>,
    /// What each intermediate keeps after its consumers have drawn (upper bound: the allowance
    /// for cup and spatula losses is included), for the shelf.
    pub leftovers: Vec<Leftover>,
    /// Shelf containers drawn from instead of making them again.
    pub stock_used: Vec<StockUse>,
    /// Shelf containers that were not usable, and why.
    pub stock_skipped: Vec<StockSkip>,
    /// The rules the plan follows.
    pub rules: Rules,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepKind {
    /// One rung of the ladder: the parent dilution plus (dilution_factor - 1) times its mass of base.
    Dilution,
    /// An exact-ratio dilution to a concentration one final mix needs (used when a part is too
    /// small for the ladder's shares).
    ExactDilution,
    /// A final part: one dilution per pigment, base, then the catalyst last.
    FinalMix,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SourceKind {
    /// A material from `Plan::materials` (base, catalyst, master batch).
    Material,
    /// A shelf container (`from` is its label; see `Plan::stock_used`).
    Stock,
    /// The container an earlier step made (`from` is the step id).
    Step,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Step {
    /// `s1`, `s2`, ... in working order.
    pub id: String,
    /// What to write on the new container.
    pub label: String,
    pub kind: StepKind,
    /// The pigment of a dilution; `None` for a final mix.
    pub pigment: Option<String>,
    /// The pigment concentration of a dilution, percent of its mass.
    pub concentration_percent: Option<f64>,
    /// Additions in the order to weigh them.
    pub inputs: Vec<Input>,
    /// Composition of the result (mass fractions).
    pub fractions: BTreeMap<String, f64>,
    /// Mass of the result, g (the sum of the inputs).
    pub total_grams: f64,
    /// Predicted relative error bound of each pigment's fraction (0.01 = 1 %), see `accuracy`.
    pub relative_error: BTreeMap<String, f64>,
    /// Steps that draw from this container.
    pub feeds: Vec<String>,
    /// How much later steps draw from it, g.
    pub drawn_grams: f64,
    /// For a final mix: the recipe it realises.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recipe: Option<String>,
}

impl Step {
    /// The id of this step's container in batch `batch` (`BATCH-STEP`): printed on its label and
    /// encoded in the label's QR code.
    pub fn label_id(&self, batch: &str) -> String {
        format!("{batch}-{}", self.id)
    }

    /// The label of the container this step makes in batch `batch`: its id, then what is in it
    /// (`B7-s3 blue 2.5 %`). Every plan run makes its own containers, so two plans making the
    /// same level make two containers; the label sheet prints this label.
    pub fn container_label(&self, batch: &str) -> String {
        format!("{} {}", self.label_id(batch), self.label)
    }
}

/// The batch id of a plan stored under `plan_name` (a plan file's name, or the name the app
/// saved it under): the name without a `.json` ending, as the label sheets print it.
pub fn batch_id(plan_name: &str) -> String {
    let name = plan_name.trim();
    let stem = name
        .strip_suffix(".json")
        .or_else(|| name.strip_suffix(".JSON"))
        .unwrap_or(name);
    if stem.is_empty() {
        "batch".to_string()
    } else {
        stem.to_string()
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Input {
    /// Material id (`base`, `catalyst`, `master:<pigment>`), shelf label, or step id.
    pub from: String,
    pub source: SourceKind,
    /// Target mass of this addition, g.
    pub grams: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Part {
    pub recipe: String,
    /// Label of the final mix container.
    pub label: String,
    /// Id of the final-mix step.
    pub step: String,
    /// Parts poured from this mix, each `part_mass_g`.
    pub count: u32,
    pub part_mass_g: f64,
    /// Predicted composition of the cured part, recomputed from the steps.
    pub fractions: BTreeMap<String, f64>,
    /// Predicted relative error bound of each pigment's fraction (0.01 = 1 %).
    pub relative_error: BTreeMap<String, f64>,
    /// The recipe's fractions (dropped pigments included), for comparison.
    pub target_fractions: BTreeMap<String, f64>,
    /// The recipe's part thickness, mm (`None`: semi-infinite or not given); the sheets
    /// predict the part's appearance at it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thickness_mm: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Dropped {
    pub recipe: String,
    pub pigment: String,
    /// Mass fraction in the recipe.
    pub fraction: f64,
    /// Pigment mass one part would hold, g.
    pub grams: f64,
    pub reason: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MaterialKind {
    Base,
    Catalyst,
    MasterBatch,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Id used in `Input::from`.
    pub id: String,
    pub name: String,
    pub kind: MaterialKind,
    pub fractions: BTreeMap<String, f64>,
    /// Total drawn by this plan, g.
    pub grams: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Leftover {
    pub step: String,
    pub label: String,
    pub fractions: BTreeMap<String, f64>,
    pub grams: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StockUse {
    pub label: String,
    pub fractions: BTreeMap<String, f64>,
    /// Mass in the container before this plan, g.
    pub grams_before: f64,
    /// Mass the plan draws from it, g (never more than `grams_before`).
    pub grams_taken: f64,
    pub grams_left: f64,
    pub feeds: Vec<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StockSkip {
    pub label: String,
    pub reason: String,
}

impl Plan {
    /// The plan as the bench works it in batch `batch`: every container a step makes carries its
    /// own label ([`Step::container_label`]), in the steps, the parts and the leftovers alike, so
    /// the bench creates a new container per step of this run and never adds to another run's.
    pub fn for_batch(&self, batch: &str) -> Plan {
        let mut plan = self.clone();
        for step in &mut plan.steps {
            step.label = step.container_label(batch);
        }
        let label_of = |id: &str, old: &str| {
            plan.step(id)
                .map(|s| s.label.clone())
                .unwrap_or_else(|| old.to_string())
        };
        let parts: Vec<String> = plan
            .parts
            .iter()
            .map(|p| label_of(&p.step, &p.label))
            .collect();
        let leftovers: Vec<String> = plan
            .leftovers
            .iter()
            .map(|l| label_of(&l.step, &l.label))
            .collect();
        for (p, label) in plan.parts.iter_mut().zip(parts) {
            p.label = label;
        }
        for (l, label) in plan.leftovers.iter_mut().zip(leftovers) {
            l.label = label;
        }
        plan
    }

    pub fn step(&self, id: &str) -> Option<&Step> {
        self.steps.iter().find(|s| s.id == id)
    }

    /// Composition of any source an input may name.
    pub fn source_fractions(&self, input: &Input) -> Option<&BTreeMap<String, f64>> {
        match input.source {
            SourceKind::Material => self
                .materials
                .iter()
                .find(|m| m.id == input.from)
                .map(|m| &m.fractions),
            SourceKind::Stock => self
                .stock_used
                .iter()
                .find(|s| s.label == input.from)
                .map(|s| &s.fractions),
            SourceKind::Step => self.step(&input.from).map(|s| &s.fractions),
        }
    }

    /// A readable name for an input's source.
    pub fn source_name(&self, input: &Input) -> String {
        match input.source {
            SourceKind::Material => self
                .materials
                .iter()
                .find(|m| m.id == input.from)
                .map(|m| m.name.clone())
                .unwrap_or_else(|| input.from.clone()),
            SourceKind::Stock => format!("shelf container {}", input.from),
            SourceKind::Step => match self.step(&input.from) {
                Some(s) => format!("{} ({})", s.label, s.id),
                None => input.from.clone(),
            },
        }
    }
}
