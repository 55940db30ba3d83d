//! The planner's errors: each says what is wrong with which input and what to change.

use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum PlanError {
    #[error("nothing to plan: the batch has no recipes")]
    EmptyBatch,
    #[error("invalid rules: {0}")]
    InvalidRules(String),
    #[error("recipe '{recipe}': {message}")]
    InvalidRecipe { recipe: String, message: String },
    #[error("recipe '{recipe}': unknown pigment '{pigment}'; known pigments are {known}")]
    UnknownPigment {
        recipe: String,
        pigment: String,
        known: String,
    },
    #[error(
        "recipe '{recipe}': a part of {part_mass_g} g is too small: {reason}; {}",
        needed_advice(*.needed_part_mass_g)
    )]
    PartTooSmall {
        recipe: String,
        part_mass_g: f64,
        /// The smallest part that plans, g; NaN when none up to the largest container does.
        needed_part_mass_g: f64,
        reason: String,
    },
    #[error(
        "recipe '{recipe}': a part of {part_mass_g} g does not fit the largest container of {max_container_g} g; raise max_container_g or make smaller parts"
    )]
    PartTooLarge {
        recipe: String,
        part_mass_g: f64,
        max_container_g: f64,
    },
    #[error("shelf stock '{label}': {message}")]
    InvalidStock { label: String, message: String },
    #[error("date '{0}' is not an ISO date (YYYY-MM-DD)")]
    InvalidDate(String),
    #[error("pigment '{pigment}': {message}")]
    Infeasible { pigment: String, message: String },
}

/// What to say about the smallest part that would plan.
fn needed_advice(needed_g: f64) -> String {
    if needed_g.is_finite() {
        format!("a part of at least {needed_g:.1} g would work")
    } else {
        "no part size up to the largest container plans either: raise max_container_g in the rules, or lower the recipe's smallest pigment fraction".into()
    }
}
