//! A recipe: mass fractions of the final cured part (catalyst included), per pigment.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::ModelError;

/// `{"name": ..., "thickness_mm": ..., "fractions": {"white": 0.0020, ...}}`.
/// Fractions are mass fractions (0.002 = 0.2 %) of the cured part; the base silicone makes up the
/// rest and is not listed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Recipe {
    pub name: String,
    /// Thickness of the part in mm; `null` for a semi-infinite (very thick) part.
    #[serde(default)]
    pub thickness_mm: Option<f64>,
    pub fractions: BTreeMap<String, f64>,
}

impl Recipe {
    /// Total pigment load (mass fraction).
    pub fn total_fraction(&self) -> f64 {
        self.fractions.values().sum()
    }

    /// Refuse NaN, negative or >1 fractions, a total above `max_total`, and a non-positive
    /// thickness. `max_total` is the cure limit (5 % by default).
    pub fn validate(&self, max_total: f64) -> Result<(), ModelError> {
        for (pigment, &f) in &self.fractions {
            if !f.is_finite() || f < 0.0 {
                return Err(ModelError::Invalid(format!(
                    "recipe '{}': fraction of {pigment} is {f}; fractions must be finite and >= 0 (mass fraction, 0.002 = 0.2 %)",
                    self.name
                )));
            }
        }
        let total = self.total_fraction();
        if total > max_total * (1.0 + 1e-12) {
            return Err(ModelError::Invalid(format!(
                "recipe '{}': pigment fractions sum to {:.5} % which exceeds the cure limit of {:.3} %; lower the pigment load",
                self.name,
                total * 100.0,
                max_total * 100.0
            )));
        }
        if let Some(d) = self.thickness_mm {
            crate::check_thickness_mm(d).map_err(|e| {
                ModelError::Invalid(format!("recipe '{}': thickness_mm: {e}", self.name))
            })?;
        }
        Ok(())
    }

    /// Read a recipe file: one recipe, or a JSON list of them.
    pub fn read_many(path: &std::path::Path) -> Result<Vec<Recipe>, ModelError> {
        let one_or_many: OneOrMany = crate::read_json(path, ONE_OR_MANY)?;
        Ok(one_or_many.into_vec())
    }

    /// Parse one recipe or a JSON list of them, from text that came from `origin`.
    pub fn many_from_json_str(text: &str, origin: &str) -> Result<Vec<Recipe>, ModelError> {
        let one_or_many: OneOrMany = crate::parse_json(text, origin, ONE_OR_MANY)?;
        Ok(one_or_many.into_vec())
    }
}

const ONE_OR_MANY: &str = "recipe (or list of recipes)";

/// A recipe file's content: one recipe, or a list.
#[derive(Deserialize)]
#[serde(untagged)]
enum OneOrMany {
    One(Recipe),
    Many(Vec<Recipe>),
}

impl OneOrMany {
    fn into_vec(self) -> Vec<Recipe> {
        match self {
            OneOrMany::One(r) => vec![r],
            OneOrMany::Many(v) => v,
        }
    }
}
