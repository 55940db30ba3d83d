//! The validation harness's experiment settings (`tests/mc_validation.rs`,
//! `tests/error_budget.rs`): read from `VALIDATION_*` variables here, in the test harness, and
//! passed to the library as options. An unparsable value stops the run with what to write.
//!
//! - `VALIDATION_REFLECTANCE_TERM=relative|absolute` and `VALIDATION_REFLECTANCE_WEIGHT=W0`: the
//!   reflectance term of the sample and pigment fits (default relative, w0 2);
//! - `VALIDATION_RECIPE_REFLECTANCE_WEIGHT=W0`: the recipes' w0 alone (default the fits' one);
//! - `VALIDATION_LOCAL_KREG=K`, `VALIDATION_LOCAL_FIXED=base,white` and
//!   `VALIDATION_LOCAL_WEIGHTS=paper|similarity`: the local method's k_reg, the coefficients it
//!   keeps at the global set's, and its eq. 16 weights.
#![allow(dead_code)]

use tintlab_fit::distance::{ReflectanceTerm, ReflectanceWeighting};
use tintlab_fit::local::{LocalOptions, LocalWeights};
use tintlab_fit::pigment_fit::PigmentFitOptions;
use tintlab_fit::recipe::RecipeOptions;

/// `name` parsed, or `None` when unset.
fn var<T>(name: &str, parse: impl FnOnce(&str) -> Option<T>, expected: &str) -> Option<T> {
    let v = std::env::var(name).ok()?;
    Some(parse(v.trim()).unwrap_or_else(|| panic!("{name}={v}: expected {expected}")))
}

fn positive(name: &str) -> Option<f64> {
    var(
        name,
        |v| v.parse::<f64>().ok().filter(|w| w.is_finite() && *w > 0.0),
        "a number > 0",
    )
}

/// The sample and pigment fits' reflectance term.
pub fn reflectance() -> ReflectanceWeighting {
    let term = var(
        "VALIDATION_REFLECTANCE_TERM",
        |v| ReflectanceTerm::parse(v).ok(),
        "relative or absolute",
    )
    .unwrap_or_default();
    ReflectanceWeighting::new(term, positive("VALIDATION_REFLECTANCE_WEIGHT")).unwrap()
}

/// The recipes' reflectance term: the fits' one with `VALIDATION_RECIPE_REFLECTANCE_WEIGHT`.
pub fn recipe_reflectance() -> ReflectanceWeighting {
    let mut w = reflectance();
    if let Some(w0) = positive("VALIDATION_RECIPE_REFLECTANCE_WEIGHT") {
        w.w0 = w0;
    }
    w
}

/// The pigment fit's options.
pub fn pigment_options() -> PigmentFitOptions {
    PigmentFitOptions {
        reflectance: reflectance(),
        ..PigmentFitOptions::default()
    }
}

/// The recipes' options (global method: `.recipe`; local: all of it).
pub fn harness_options() -> LocalOptions {
    let default = LocalOptions::default();
    LocalOptions {
        k_reg: var(
            "VALIDATION_LOCAL_KREG",
            |v| v.parse::<f64>().ok().filter(|k| k.is_finite() && *k >= 0.0),
            "a number >= 0",
        )
        .unwrap_or(default.k_reg),
        fixed: var(
            "VALIDATION_LOCAL_FIXED",
            |v| {
                Some(
                    v.split(',')
                        .filter(|x| !x.is_empty())
                        .map(str::to_string)
                        .collect(),
                )
            },
            "a comma-separated list of pigments",
        )
        .unwrap_or_default(),
        weights: var(
            "VALIDATION_LOCAL_WEIGHTS",
            |v| v.parse::<LocalWeights>().ok(),
            "paper or similarity",
        ),
        recipe: RecipeOptions {
            reflectance: recipe_reflectance(),
            ..RecipeOptions::default()
        },
        ..default
    }
}

/// A one-line account of the settings, for the harness's report.
pub fn describe() -> String {
    let o = harness_options();
    let f = reflectance();
    format!(
        "fits: reflectance term {} w0 {}; recipes: w0 {}; local: k_reg {}, fixed [{}], weights {}",
        f.term,
        f.w0,
        o.recipe.reflectance.w0,
        o.k_reg,
        o.fixed.join(","),
        o.weights.map_or("model default", |w| w.as_str())
    )
}
