//! What the planner is asked: the batch (recipes, part masses, counts), the shelf stock, the
//! rules and the known pigments; and the checks that refuse bad input before planning.

use std::collections::{BTreeMap, BTreeSet};

use serde::{Deserialize, Serialize};
use tintlab_model::Recipe;

use crate::{PlanError, Rules};

/// One recipe of the batch: `count` parts of `part_mass_g` each (cured mass, catalyst included).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BatchItem {
    pub recipe: Recipe,
    pub part_mass_g: f64,
    #[serde(default = "one")]
    pub count: u32,
}

fn one() -> u32 {
    1
}

/// A container on the shelf: what is in it (pigment mass fractions, the rest is base silicone
/// part A), how much, and until when it may be used (ISO date, inclusive).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShelfStock {
    pub label: String,
    pub fractions: BTreeMap<String, f64>,
    pub mass_g: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub expiry: Option<String>,
}

/// Everything the planner needs. `known_pigments` (e.g. the names of a pigment set) overrides the
/// rules' list of master batches for the unknown-pigment check; `today` (ISO date) decides which
/// shelf stock has expired (without it, expiry dates are not checked).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanRequest {
    pub items: Vec<BatchItem>,
    #[serde(default)]
    pub stock: Vec<ShelfStock>,
    #[serde(default)]
    pub rules: Rules,
    #[serde(default)]
    pub known_pigments: Option<BTreeSet<String>>,
    #[serde(default)]
    pub today: Option<String>,
}

impl PlanRequest {
    /// A batch of `count` parts of `part_mass_g` for every recipe, default rules, no stock.
    pub fn new(recipes: &[Recipe], part_mass_g: f64, count: u32) -> Self {
        PlanRequest {
            items: recipes
                .iter()
                .map(|r| BatchItem {
                    recipe: r.clone(),
                    part_mass_g,
                    count,
                })
                .collect(),
            stock: Vec::new(),
            rules: Rules::default(),
            known_pigments: None,
            today: None,
        }
    }

    pub(crate) fn known(&self) -> BTreeSet<String> {
        match &self.known_pigments {
            Some(k) => k.clone(),
            None => self.rules.master_batches.iter().cloned().collect(),
        }
    }

    /// Refuse bad recipes, masses, stock and dates with a message naming the culprit.
    pub fn validate(&self) -> Result<(), PlanError> {
        let rules = &self.rules;
        rules.validate()?;
        if self.items.is_empty() {
            return Err(PlanError::EmptyBatch);
        }
        let known = self.known();
        let known_list = known.iter().cloned().collect::<Vec<_>>().join(", ");
        for item in &self.items {
            let r = &item.recipe;
            let invalid = |message: String| PlanError::InvalidRecipe {
                recipe: r.name.clone(),
                message,
            };
            r.validate(rules.max_total_fraction)
                .map_err(|e| invalid(strip_recipe_prefix(&e.to_string(), &r.name)))?;
            if !item.part_mass_g.is_finite() || item.part_mass_g <= 0.0 {
                return Err(invalid(format!(
                    "part mass is {} g; it must be a positive number of grams",
                    item.part_mass_g
                )));
            }
            if item.count == 0 {
                return Err(invalid("count is 0; plan at least one part".into()));
            }
            for pigment in r.fractions.keys() {
                if !known.contains(pigment) {
                    return Err(PlanError::UnknownPigment {
                        recipe: r.name.clone(),
                        pigment: pigment.clone(),
                        known: known_list.clone(),
                    });
                }
            }
            // Part A carries the cured part's pigment times (1 + catalyst ratio), and no part A
            // can be richer than the master batches it is diluted from.
            let part_a_total = r.total_fraction() * (1.0 + rules.catalyst_ratio);
            if part_a_total > rules.master_fraction * (1.0 + 1e-12) {
                return Err(invalid(format!(
                    "pigments sum to {:.4} % of the cured part, so part A needs {:.4} % pigment, more than the {:.2} % master batches hold; lower the pigment load below {:.4} %",
                    r.total_fraction() * 100.0,
                    part_a_total * 100.0,
                    rules.master_fraction * 100.0,
                    rules.master_fraction / (1.0 + rules.catalyst_ratio) * 100.0
                )));
            }
            if item.part_mass_g > rules.max_container_g {
                return Err(PlanError::PartTooLarge {
                    recipe: r.name.clone(),
                    part_mass_g: item.part_mass_g,
                    max_container_g: rules.max_container_g,
                });
            }
        }
        let mut labels = BTreeSet::new();
        for s in &self.stock {
            let invalid = |message: String| PlanError::InvalidStock {
                label: s.label.clone(),
                message,
            };
            if s.label.trim().is_empty() {
                return Err(invalid(
                    "the label is empty; every container needs its label".into(),
                ));
            }
            if !labels.insert(s.label.as_str()) {
                return Err(invalid(
                    "the label appears twice; labels must be unique".into(),
                ));
            }
            if !s.mass_g.is_finite() || s.mass_g < 0.0 {
                return Err(invalid(format!(
                    "mass is {} g; it must be >= 0 g",
                    s.mass_g
                )));
            }
            for (p, &f) in &s.fractions {
                if !f.is_finite() || !(0.0..=1.0).contains(&f) {
                    return Err(invalid(format!(
                        "fraction of {p} is {f}; it must be a mass fraction in [0, 1]"
                    )));
                }
            }
            if let Some(d) = &s.expiry {
                check_date(d)?;
            }
        }
        if let Some(d) = &self.today {
            check_date(d)?;
        }
        Ok(())
    }
}

/// The model's recipe errors already name the recipe; ours add it again.
fn strip_recipe_prefix(message: &str, name: &str) -> String {
    message
        .strip_prefix(&format!("recipe '{name}': "))
        .unwrap_or(message)
        .to_string()
}

/// ISO dates compare correctly as strings once their shape is checked.
fn check_date(d: &str) -> Result<(), PlanError> {
    let b = d.as_bytes();
    let digits = |r: std::ops::Range<usize>| b[r].iter().all(u8::is_ascii_digit);
    let ok = b.len() == 10
        && b[4] == b'-'
        && b[7] == b'-'
        && digits(0..4)
        && digits(5..7)
        && digits(8..10)
        && {
            let month: u32 = d[5..7].parse().unwrap_or(0);
            let day: u32 = d[8..10].parse().unwrap_or(0);
            (1..=12).contains(&month) && (1..=31).contains(&day)
        };
    if ok {
        Ok(())
    } else {
        Err(PlanError::InvalidDate(d.to_string()))
    }
}
