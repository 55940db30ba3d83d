//! The colour of a recipe (paper section 8.1, the mapping P_Lab(c, d)): pigment fractions ->
//! linear mix of the pigments' coefficients -> per band (albedo, sigma_t) -> reflectance from the
//! forward model at the part's thickness -> Lab and sRGB through the colour pipeline.

use std::collections::BTreeMap;

use serde::Serialize;
use tintlab_color::{ColorPipeline, Lab, Srgb};
use tintlab_fit::forward::{ForwardModel, SlabBand};
use tintlab_measure::ReflectanceConvention;
use tintlab_model::{PigmentSet, Recipe};

use crate::{EditError, Result};

/// What the editor shows for the current recipe.
#[derive(Debug, Clone, Serialize)]
pub struct CurrentColor {
    pub lab: Lab,
    pub srgb: Srgb,
}

/// P_Lab(c, d) for one pigment set, forward model, colour pipeline and thickness.
pub struct Appearance<'a> {
    pub set: &'a PigmentSet,
    pub model: &'a dyn ForwardModel,
    pub pipeline: &'a ColorPipeline,
    /// Thickness of the part, `None` for semi-infinite.
    pub thickness_mm: Option<f64>,
    /// The pigments (without base) in the order of every fraction vector.
    pub names: Vec<String>,
}

impl<'a> Appearance<'a> {
    pub fn new(
        set: &'a PigmentSet,
        model: &'a dyn ForwardModel,
        pipeline: &'a ColorPipeline,
        thickness_mm: Option<f64>,
    ) -> Result<Appearance<'a>> {
        set.validate()?;
        if !set.has_standard_bands() {
            return Err(EditError::Invalid(format!(
                "pigment set '{}' does not use the five standard bands (blue, cyan, green, orange, red); the colour pipeline needs them",
                set.name
            )));
        }
        if let Some(d) = thickness_mm {
            if !(d.is_finite() && d > 0.0) {
                return Err(EditError::Invalid(format!(
                    "thickness {d} mm must be a positive number (omit it for a semi-infinite part)"
                )));
            }
        }
        let names = set
            .pigment_names()
            .into_iter()
            .filter(|n| *n != PigmentSet::BASE)
            .map(String::from)
            .collect();
        Ok(Appearance {
            set,
            model,
            pipeline,
            thickness_mm,
            names,
        })
    }

    /// The recipe's fractions as a vector in [`Appearance::names`] order (absent pigments: 0).
    pub fn fraction_vector(&self, recipe: &Recipe) -> Result<Vec<f64>> {
        for name in recipe.fractions.keys() {
            if !self.names.iter().any(|n| n == name) {
                return Err(EditError::Invalid(format!(
                    "recipe '{}' uses pigment '{name}', which pigment set '{}' does not have (it has: {})",
                    recipe.name,
                    self.set.name,
                    self.names.join(", ")
                )));
            }
        }
        Ok(self
            .names
            .iter()
            .map(|n| recipe.fractions.get(n).copied().unwrap_or(0.0))
            .collect())
    }

    pub fn fraction_map(&self, c: &[f64]) -> BTreeMap<String, f64> {
        self.names.iter().cloned().zip(c.iter().copied()).collect()
    }

    /// Per-band slabs (reduced albedo, sigma_t) of the mixture `c`.
    pub fn slabs(&self, c: &[f64]) -> Result<Vec<SlabBand>> {
        let mix = self.set.mix(&self.fraction_map(c))?;
        Ok((0..self.set.bands.len())
            .map(|b| {
                SlabBand::from_coefficients(
                    mix.sigma_s[b],
                    mix.sigma_a[b],
                    self.thickness_mm,
                    self.set.eta,
                )
            })
            .collect())
    }

    /// Band reflectances (normal-incidence diffuse, specular excluded: what a spectrophotometer
    /// and the eye see of a flat part) of the mixture `c`.
    pub fn band_reflectance(&self, c: &[f64]) -> Result<[f64; 5]> {
        let slabs = self.slabs(c)?;
        let mut r = [0.0; 5];
        for (b, slab) in slabs.iter().enumerate() {
            r[b] = self
                .model
                .reflectance(slab, ReflectanceConvention::NormalDiffuseSce)?;
        }
        Ok(r)
    }

    /// P_Lab(c, d).
    pub fn lab(&self, c: &[f64]) -> Result<Lab> {
        Ok(self.pipeline.lab_from_bands(&self.band_reflectance(c)?)?)
    }

    pub fn color(&self, c: &[f64]) -> Result<CurrentColor> {
        let r = self.pipeline.color_from_bands(&self.band_reflectance(c)?)?;
        Ok(CurrentColor {
            lab: r.lab,
            srgb: r.srgb,
        })
    }

    /// Per-band reduced extinction sigma_t' (1/mm) of the mixture `c` (linear in c).
    pub fn sigma_t_per_mm(&self, c: &[f64]) -> Result<Vec<f64>> {
        Ok(self.slabs(c)?.iter().map(|s| s.sigma_t_per_mm).collect())
    }

    /// Per-band transport mean free path 1/sigma_t' (mm): the length scale of the profile.
    pub fn mean_free_path_mm(&self, c: &[f64]) -> Result<Vec<f64>> {
        Ok(self.sigma_t_per_mm(c)?.iter().map(|t| 1.0 / t).collect())
    }

    /// d<sigma_t'>/dc_i: the gradient of the band-averaged extinction, exact since the mix is
    /// linear in the fractions (pigment i replaces base).
    pub fn mean_sigma_t_gradient(&self) -> Vec<f64> {
        let base = &self.set.pigments[PigmentSet::BASE];
        let nb = self.set.bands.len() as f64;
        self.names
            .iter()
            .map(|n| {
                let p = &self.set.pigments[n];
                (0..self.set.bands.len())
                    .map(|b| (p.sigma_s[b] + p.sigma_a[b]) - (base.sigma_s[b] + base.sigma_a[b]))
                    .sum::<f64>()
                    / nb
            })
            .collect()
    }
}
