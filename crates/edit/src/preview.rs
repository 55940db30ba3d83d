//! The shadow-edge preview of a recipe (paper section 8.3, "renders a synthetically fabricated
//! recipe under step edge illumination", Figures 7 and 9): a column of pixels across a
//! horizontal shadow edge, lit above and shadowed below as behind the paper's horizontal
//! blocker. Each pixel's five band values are the band reflectance (eq. 2, the table's magnitude)
//! times that band's edge response ([`crate::edge`], the profile's shape of eq. 1); they become
//! a colour through the same pipeline as the recipe's colour (section 8.1: bands -> spectrum ->
//! XYZ -> sRGB). The image is uniform along the edge, so one colour per row describes it.

use serde::Serialize;
use tintlab_measure::ReflectanceConvention;

use crate::appearance::{Appearance, CurrentColor};
use crate::edge::EdgeResponse;
use crate::{EditError, Result};

/// The shadow level that defines the bleed: a quarter of the lit side, half its value on the
/// edge itself (where every profile gives exactly 1/2).
pub const BLEED_LEVEL: f64 = 0.25;
/// The level that sets the automatic field of view: 2 % of the lit side.
const FIELD_LEVEL: f64 = 0.02;

/// One band's contribution to the preview.
#[derive(Debug, Clone, Serialize)]
pub struct BandEdge {
    pub band: String,
    /// Diffuse reflectance of the part in this band (normal incidence, specular excluded).
    pub reflectance: f64,
    /// Transport mean free path 1 / sigma_t' (mm).
    pub mean_free_path_mm: f64,
    /// Distance into the shadow where this band falls to a quarter of its lit level (mm).
    pub bleed_mm: f64,
}

/// The per-band edge responses of one recipe: the expensive part, reused for any resolution.
#[derive(Debug, Clone)]
pub struct RecipeEdges {
    pub reflectance: [f64; 5],
    pub mean_free_path_mm: [f64; 5],
    pub edges: Vec<EdgeResponse>,
}

impl RecipeEdges {
    /// Profile and reflectance of every band of the mixture `c` from the forward model, which
    /// must give the material's pencil-beam profile R_d (eq. 1): under a broad light the
    /// exitance is R_d integrated over the lit area, with no measuring fibre in between.
    pub fn compute(app: &Appearance, c: &[f64]) -> Result<RecipeEdges> {
        let slabs = app.slabs(c)?;
        let mut reflectance = [0.0; 5];
        let mut mfp = [0.0; 5];
        let mut edges = Vec::with_capacity(5);
        for (b, slab) in slabs.iter().enumerate() {
            mfp[b] = 1.0 / slab.sigma_t_per_mm;
            let mut rho = 0.0;
            let edge = EdgeResponse::from_profile(mfp[b], |r| {
                let p = app
                    .model
                    .predict(slab, ReflectanceConvention::NormalDiffuseSce, r)?;
                rho = p.reflectance;
                Ok(p.profile)
            })
            .map_err(|e| EditError::Invalid(format!("band {}: {e}", app.set.bands[b].name())))?;
            reflectance[b] = rho;
            edges.push(edge);
        }
        Ok(RecipeEdges {
            reflectance,
            mean_free_path_mm: mfp,
            edges,
        })
    }

    /// The five band values at signed distance `x_mm` from the edge (negative: lit).
    pub fn bands_at(&self, x_mm: f64) -> [f64; 5] {
        let mut v = [0.0; 5];
        for (b, e) in self.edges.iter().enumerate() {
            v[b] = self.reflectance[b] * e.fraction(x_mm);
        }
        v
    }

    /// A field of view (mm) that shows the whole glow: the shadow half reaches 1.25 times the
    /// distance where the farthest-reaching band falls to 2 % of its lit level (two significant
    /// digits, so the number reads well).
    pub fn auto_field_mm(&self) -> Result<f64> {
        let mut far: f64 = 0.0;
        for e in &self.edges {
            far = far.max(e.shadow_distance_mm(FIELD_LEVEL)?);
        }
        Ok(two_digits((2.0 * 1.25 * far).clamp(0.5, 500.0)))
    }
}

/// `x` rounded up to two significant digits.
pub fn two_digits(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor() - 1.0);
    (x / p - 1e-9).ceil() * p
}

/// The smallest 1, 2 or 5 times a power of ten that is >= `x`.
pub fn nice_up(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    for m in [1.0, 2.0, 5.0, 10.0] {
        if m * p >= x * (1.0 - 1e-12) {
            return m * p;
        }
    }
    10.0 * p
}

/// The largest 1, 2 or 5 times a power of ten that is <= `x`.
pub fn nice_down(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    for m in [10.0, 5.0, 2.0, 1.0] {
        if m * p <= x * (1.0 + 1e-12) {
            return m * p;
        }
    }
    p
}

/// The preview as data: one sRGB colour per pixel row, top (lit) to bottom (shadow), the edge
/// exactly half-way, plus the physical scale.
#[derive(Debug, Clone, Serialize)]
pub struct EdgePreview {
    /// Height of the field of view across the edge (mm); the edge sits at its middle.
    pub field_mm: f64,
    pub mm_per_px: f64,
    pub rows_px: usize,
    /// A 1-2-5 length of about a quarter of the field, for the scale bar (mm).
    pub scale_bar_mm: f64,
    /// The colour deep on the lit side (the recipe's colour).
    pub lit: CurrentColor,
    /// Distance into the shadow where the luminance Y falls to a quarter of the lit side's (mm).
    pub bleed_mm: f64,
    pub bands: Vec<BandEdge>,
    /// 8-bit sRGB per row (gamut-clipped), top to bottom.
    pub rows: Vec<[u8; 3]>,
}

impl EdgePreview {
    /// Render `rows_px` rows over `field_mm` (mm across the edge).
    pub fn render(
        app: &Appearance,
        edges: &RecipeEdges,
        field_mm: f64,
        rows_px: usize,
    ) -> Result<EdgePreview> {
        if !(field_mm.is_finite() && field_mm > 0.0) {
            return Err(EditError::Invalid(format!(
                "the preview's field of view {field_mm} mm must be a positive number"
            )));
        }
        if !(2..=20_000).contains(&rows_px) {
            return Err(EditError::Invalid(format!(
                "the preview needs 2 to 20000 pixel rows, got {rows_px}"
            )));
        }
        let mm_per_px = field_mm / rows_px as f64;
        let mut rows = Vec::with_capacity(rows_px);
        for i in 0..rows_px {
            let x = (i as f64 + 0.5) * mm_per_px - 0.5 * field_mm;
            rows.push(app.pipeline.srgb_from_bands(&edges.bands_at(x))?.to_u8());
        }
        let lit_result = app.pipeline.color_from_bands(&edges.reflectance)?;
        let bleed_mm = luminance_bleed_mm(app, edges, lit_result.xyz.y)?;
        let mut bands = Vec::with_capacity(5);
        for (b, e) in edges.edges.iter().enumerate() {
            bands.push(BandEdge {
                band: app.set.bands[b].name().to_string(),
                reflectance: edges.reflectance[b],
                mean_free_path_mm: edges.mean_free_path_mm[b],
                bleed_mm: e.shadow_distance_mm(BLEED_LEVEL)?,
            });
        }
        Ok(EdgePreview {
            field_mm,
            mm_per_px,
            rows_px,
            scale_bar_mm: nice_down(field_mm / 4.0),
            lit: CurrentColor {
                lab: lit_result.lab,
                srgb: lit_result.srgb,
            },
            bleed_mm,
            bands,
            rows,
        })
    }

    /// The signed distance from the edge (mm, negative: lit) at the centre of row `i`.
    pub fn row_position_mm(&self, i: usize) -> f64 {
        (i as f64 + 0.5) * self.mm_per_px - 0.5 * self.field_mm
    }
}

/// Bisection for Y(x) = BLEED_LEVEL * Y_lit on the shadow side.
fn luminance_bleed_mm(app: &Appearance, edges: &RecipeEdges, y_lit: f64) -> Result<f64> {
    let target = BLEED_LEVEL * y_lit;
    let mut hi = edges.edges.iter().map(|e| e.r_max_mm()).fold(0.0, f64::max);
    let mut lo = 0.0;
    for _ in 0..60 {
        let mid = if lo == 0.0 {
            hi * 1e-6
        } else {
            (lo * hi).sqrt()
        };
        if app.pipeline.xyz_from_bands(&edges.bands_at(mid))?.y > target {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-6 * hi {
            break;
        }
    }
    Ok(0.5 * (lo + hi))
}

/// Preview a recipe's fractions `c` with an automatic field of view (`field_mm: None`).
pub fn preview(
    app: &Appearance,
    c: &[f64],
    field_mm: Option<f64>,
    rows_px: usize,
) -> Result<EdgePreview> {
    let edges = RecipeEdges::compute(app, c)?;
    let field = match field_mm {
        Some(f) => f,
        None => edges.auto_field_mm()?,
    };
    EdgePreview::render(app, &edges, field, rows_px)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_numbers() {
        assert_eq!(nice_up(3.2), 5.0);
        assert_eq!(nice_up(5.0), 5.0);
        assert_eq!(nice_up(0.013), 0.02);
        assert_eq!(nice_up(7.5), 10.0);
        assert_eq!(nice_down(3.2), 2.0);
        assert_eq!(nice_down(12.0), 10.0);
        assert_eq!(nice_down(0.6), 0.5);
        assert!((two_digits(27.19) - 28.0).abs() < 1e-12);
        assert!((two_digits(0.5) - 0.5).abs() < 1e-12);
        assert!((two_digits(10.0) - 10.0).abs() < 1e-12);
    }
}
