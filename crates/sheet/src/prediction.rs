//! The predicted appearance of each final part, printed beside its recipe on the protocol: the
//! plan's predicted composition through the forward model at the part's thickness, to CIELab
//! and an sRGB swatch (the editor's P_Lab(c, d), paper section 8.1), and its translucency as
//! the transport mean free path 1/σ_t' per band (the length scale of the diffusion profile,
//! eq. 1). Computed here, printed by `protocol.rs`; the renderer itself stays plain data.

use std::collections::BTreeMap;

use tintlab_dilution::Plan;
use tintlab_edit::tintlab_color::ColorPipeline;
use tintlab_edit::Appearance;
use tintlab_fit::forward::ForwardModel;
use tintlab_model::PigmentSet;

use crate::error::{Result, SheetError};

/// What the sheet prints for one final part.
#[derive(Debug, Clone, PartialEq)]
pub struct PartPrediction {
    /// CIELab (L*, a*, b*) under the pipeline's illuminant and observer.
    pub lab: [f64; 3],
    /// The swatch colour: 8-bit sRGB after clipping to the gamut.
    pub srgb_u8: [u8; 3],
    /// Whether the colour lies inside the sRGB gamut (else the swatch shows the clipped colour).
    pub in_srgb_gamut: bool,
    /// Transport mean free path 1/σ_t' per band (band name, mm), in wavelength order.
    pub mean_free_path_mm: Vec<(String, f64)>,
    /// The thickness the prediction is for (`None`: semi-infinite).
    pub thickness_mm: Option<f64>,
}

/// Predictions for every final part plus what they were computed with.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Predictions {
    /// Per final-mix step id (`Part::step`).
    pub parts: BTreeMap<String, PartPrediction>,
    /// "pigment set NAME, D65, CIE 1931 2°": printed once above the parts.
    pub source: String,
}

/// Predict every final part of `plan` from the composition the plan delivers (`Part::fractions`,
/// dropped pigments left out) at the recipe's thickness.
pub fn predict_parts(
    plan: &Plan,
    set: &PigmentSet,
    model: &dyn ForwardModel,
    pipeline: &ColorPipeline,
    viewing: &str,
) -> Result<Predictions> {
    let mut parts = BTreeMap::new();
    for part in &plan.parts {
        let app = Appearance::new(set, model, pipeline, part.thickness_mm)
            .map_err(|e| SheetError::Prediction(format!("part {}: {e}", part.recipe)))?;
        let c: Vec<f64> = app
            .names
            .iter()
            .map(|n| part.fractions.get(n).copied().unwrap_or(0.0))
            .collect();
        if let Some(missing) = part.fractions.keys().find(|p| !app.names.contains(p)) {
            return Err(SheetError::Prediction(format!(
                "part {} uses pigment '{missing}', which pigment set '{}' does not have (it has: {})",
                part.recipe,
                set.name,
                app.names.join(", ")
            )));
        }
        let colour = app
            .color(&c)
            .map_err(|e| SheetError::Prediction(format!("part {}: {e}", part.recipe)))?;
        let mfp = app
            .mean_free_path_mm(&c)
            .map_err(|e| SheetError::Prediction(format!("part {}: {e}", part.recipe)))?;
        parts.insert(
            part.step.clone(),
            PartPrediction {
                lab: [colour.lab.l, colour.lab.a, colour.lab.b],
                srgb_u8: colour.srgb.to_u8(),
                in_srgb_gamut: colour.srgb.in_gamut,
                mean_free_path_mm: set
                    .bands
                    .iter()
                    .map(|b| b.name().to_string())
                    .zip(mfp)
                    .collect(),
                thickness_mm: part.thickness_mm,
            },
        );
    }
    Ok(Predictions {
        parts,
        source: format!("pigment set {}, {viewing}", set.name),
    })
}
