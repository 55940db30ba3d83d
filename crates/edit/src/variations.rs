//! All variations of one recipe: the current colour, six colour steps and six translucency
//! steps, as `tintlab edit variations` prints them.

use serde::Serialize;
use tintlab_model::Recipe;

use crate::appearance::{Appearance, CurrentColor};
use crate::color_steps::{color_variations, ColorVariation};
use crate::jacobian::ColorJacobian;
use crate::translucency::{translucency_variations, TranslucencyVariation};
use crate::{EditError, Result};

/// Step sizes and the colour tolerance of translucency steps.
#[derive(Debug, Clone, Copy)]
pub struct EditOptions {
    /// Colour step, CIELab units (Delta E76 along one axis).
    pub step: f64,
    /// Translucency step: relative change of <sigma_t'> (T) or of |c| (S, R).
    pub translucency_step: f64,
    /// Largest Delta E00 a translucency step may move the colour.
    pub max_delta_e2000: f64,
    /// Smallest largest-band relative change of the mean free path (0.005 = 0.5 %) a
    /// translucency step must make to count as a variation; below it the step is reported as
    /// "no room" ([`crate::gamut::GamutLimit::NoRoom`]).
    pub min_mean_free_path_change: f64,
}

impl Default for EditOptions {
    fn default() -> Self {
        EditOptions {
            step: 2.0,
            translucency_step: 0.2,
            max_delta_e2000: 0.5,
            min_mean_free_path_change: 0.005,
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Variations {
    pub current: CurrentColor,
    pub color: Vec<ColorVariation>,
    pub translucency: Vec<TranslucencyVariation>,
}

pub fn variations(app: &Appearance, recipe: &Recipe, opts: &EditOptions) -> Result<Variations> {
    for (what, v) in [
        ("--step", opts.step),
        ("translucency step", opts.translucency_step),
        ("Delta E00 limit", opts.max_delta_e2000),
        (
            "smallest mean free path change",
            opts.min_mean_free_path_change,
        ),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(EditError::Invalid(format!(
                "{what} must be a positive number, got {v}"
            )));
        }
    }
    recipe.validate(app.set.max_total_fraction)?;
    let c0 = app.fraction_vector(recipe)?;
    let current = app.color(&c0)?;
    let jac = ColorJacobian::at(app, &c0)?;
    let color = color_variations(app, &c0, current.lab, &jac, opts.step)?;
    let translucency = translucency_variations(
        app,
        &c0,
        current.lab,
        &jac,
        opts.translucency_step,
        opts.max_delta_e2000,
        opts.min_mean_free_path_change,
    )?;
    Ok(Variations {
        current,
        color,
        translucency,
    })
}
