//! The lab's mixing rules (paper section 9, "Hierarchical Dilution"), each configurable, with the
//! paper's values as defaults. A rules file may list any subset of the fields.

use serde::{Deserialize, Serialize};

use crate::PlanError;

/// The pigments the paper keeps 5 % master batches of (section 9, "Silicone and Pigments").
pub const PAPER_PIGMENTS: [&str; 6] = ["black", "blue", "green", "red", "white", "yellow"];

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Rules {
    /// Pigment mass fraction of every master batch in part A (0.05 = 5 %, the most that still cures).
    pub master_fraction: f64,
    /// Pigments with a master batch on the shelf; recipes naming others are refused.
    pub master_batches: Vec<String>,
    /// Concentration ratio of one ladder step: 2 = halve with an equal mass of base.
    pub dilution_factor: f64,
    /// Smallest mass weighed in any addition, g (dilution, base and catalyst alike).
    pub min_addition_g: f64,
    /// Balance accuracy, +- g, the error of every weighing in the error propagation.
    pub balance_accuracy_g: f64,
    /// Catalyst (part B) mass per unit mass of part A (0.1 = 1:10), added last.
    pub catalyst_ratio: f64,
    /// Cure limit: largest total pigment mass fraction of the cured part (0.05 = 5 %).
    pub max_total_fraction: f64,
    /// Pigments with a mass fraction of the part below this are dropped (1e-8).
    pub drop_below_fraction: f64,
    /// Pigments with less than this mass in one part are dropped, g (3e-6 g = 3 micrograms).
    pub drop_below_g: f64,
    /// Extra mass made of every intermediate, as a fraction of what its consumers draw.
    pub loss_allowance_fraction: f64,
    /// Extra mass made of every intermediate, g per container (what sticks to cup and spatula).
    pub loss_allowance_g: f64,
    /// Largest mix one container holds, g.
    pub max_container_g: f64,
    /// Relative tolerance for a shelf container's concentration to count as a ladder level.
    pub concentration_match_tolerance: f64,
}

impl Default for Rules {
    fn default() -> Self {
        Rules {
            master_fraction: 0.05,
            master_batches: PAPER_PIGMENTS.iter().map(|s| s.to_string()).collect(),
            dilution_factor: 2.0,
            min_addition_g: 10.0,
            balance_accuracy_g: 0.05,
            catalyst_ratio: 0.1,
            max_total_fraction: 0.05,
            drop_below_fraction: 1e-8,
            drop_below_g: 3e-6,
            loss_allowance_fraction: 0.05,
            loss_allowance_g: 2.0,
            max_container_g: 1000.0,
            concentration_match_tolerance: 1e-3,
        }
    }
}

impl Rules {
    /// Refuse rules no plan can follow, naming the field.
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |field: &str, value: f64, want: &str| {
            Err(PlanError::InvalidRules(format!(
                "{field} is {value}; it must be {want}"
            )))
        };
        let checks: [(&str, f64, bool, &str); 12] = [
            (
                "master_fraction",
                self.master_fraction,
                self.master_fraction > 0.0 && self.master_fraction <= 1.0,
                "in (0, 1] (mass fraction)",
            ),
            (
                "dilution_factor",
                self.dilution_factor,
                self.dilution_factor > 1.0 && self.dilution_factor <= 100.0,
                "in (1, 100]",
            ),
            (
                "min_addition_g",
                self.min_addition_g,
                self.min_addition_g > 0.0,
                "> 0 g",
            ),
            (
                "balance_accuracy_g",
                self.balance_accuracy_g,
                self.balance_accuracy_g >= 0.0,
                ">= 0 g",
            ),
            (
                "catalyst_ratio",
                self.catalyst_ratio,
                self.catalyst_ratio >= 0.0 && self.catalyst_ratio <= 10.0,
                "in [0, 10]",
            ),
            (
                "max_total_fraction",
                self.max_total_fraction,
                self.max_total_fraction > 0.0 && self.max_total_fraction <= 1.0,
                "in (0, 1]",
            ),
            (
                "drop_below_fraction",
                self.drop_below_fraction,
                self.drop_below_fraction >= 0.0 && self.drop_below_fraction < 1.0,
                "in [0, 1)",
            ),
            (
                "drop_below_g",
                self.drop_below_g,
                self.drop_below_g >= 0.0,
                ">= 0 g",
            ),
            (
                "loss_allowance_fraction",
                self.loss_allowance_fraction,
                self.loss_allowance_fraction >= 0.0 && self.loss_allowance_fraction <= 1.0,
                "in [0, 1]",
            ),
            (
                "loss_allowance_g",
                self.loss_allowance_g,
                self.loss_allowance_g >= 0.0,
                ">= 0 g",
            ),
            (
                "max_container_g",
                self.max_container_g,
                self.max_container_g > 0.0,
                "> 0 g",
            ),
            (
                "concentration_match_tolerance",
                self.concentration_match_tolerance,
                self.concentration_match_tolerance >= 0.0
                    && self.concentration_match_tolerance < 0.5,
                "in [0, 0.5)",
            ),
        ];
        for (field, value, ok, want) in checks {
            if !value.is_finite() || !ok {
                return bad(field, value, want);
            }
        }
        let smallest_step = self.min_step_total_g();
        if smallest_step > self.max_container_g {
            return Err(PlanError::InvalidRules(format!(
                "max_container_g is {} g but one dilution step needs at least {smallest_step} g \
                 (min_addition_g and dilution_factor); use a larger container",
                self.max_container_g
            )));
        }
        Ok(())
    }

    /// Smallest total mass of one ladder step: both the parent dilution and the base added must
    /// weigh at least `min_addition_g`.
    pub fn min_step_total_g(&self) -> f64 {
        let f = self.dilution_factor;
        f * self.min_addition_g * 1f64.max(1.0 / (f - 1.0))
    }

    /// Mass to make of an intermediate whose consumers draw `drawn_g` in total.
    pub fn with_allowance_g(&self, drawn_g: f64) -> f64 {
        drawn_g * (1.0 + self.loss_allowance_fraction) + self.loss_allowance_g
    }

    /// Largest total draw one container of `capacity_g` can serve, allowance included.
    pub fn servable_g(&self, capacity_g: f64) -> f64 {
        ((capacity_g - self.loss_allowance_g) / (1.0 + self.loss_allowance_fraction)).max(0.0)
    }
}
