//! The shadow-edge preview as a picture: panels side by side (one per recipe, same scale),
//! each uniform along the edge, with a physical scale bar and its length written in the shadow,
//! saved as an 8-bit sRGB PNG whose pHYs chunk carries the real size (pixels per metre of the
//! slab), so any viewer that reads it can measure in mm.

use std::path::Path;

use crate::preview::EdgePreview;
use crate::{EditError, Result};

/// An 8-bit RGB raster, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Raster {
    pub width_px: usize,
    pub height_px: usize,
    pub mm_per_px: f64,
    pub pixels: Vec<[u8; 3]>,
}

impl Raster {
    pub fn get(&self, x: usize, y: usize) -> [u8; 3] {
        self.pixels[y * self.width_px + x]
    }
    fn set(&mut self, x: usize, y: usize, c: [u8; 3]) {
        if x < self.width_px && y < self.height_px {
            self.pixels[y * self.width_px + x] = c;
        }
    }
    fn fill(&mut self, x0: usize, y0: usize, w: usize, h: usize, c: [u8; 3]) {
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                self.set(x, y, c);
            }
        }
    }
}

const GAP_PX: usize = 2;
const GAP: [u8; 3] = [0, 0, 0];
const BAR_BG: [u8; 3] = [24, 24, 24];
const BAR_FG: [u8; 3] = [235, 235, 235];

/// Panels of `panel_width_px` each, separated by a black gap; the scale bar in the first one.
pub fn raster(previews: &[&EdgePreview], panel_width_px: usize) -> Result<Raster> {
    let Some(first) = previews.first() else {
        return Err(EditError::Invalid("nothing to draw: no preview".into()));
    };
    if panel_width_px < 8 {
        return Err(EditError::Invalid(format!(
            "a preview panel needs at least 8 pixels of width, got {panel_width_px}"
        )));
    }
    for p in previews {
        if p.rows_px != first.rows_px || (p.mm_per_px - first.mm_per_px).abs() > 1e-12 {
            return Err(EditError::Invalid(
                "previews drawn side by side must share their field of view and resolution".into(),
            ));
        }
    }
    let n = previews.len();
    let width = n * panel_width_px + (n - 1) * GAP_PX;
    let height = first.rows_px;
    let mut r = Raster {
        width_px: width,
        height_px: height,
        mm_per_px: first.mm_per_px,
        pixels: vec![GAP; width * height],
    };
    for (k, p) in previews.iter().enumerate() {
        let x0 = k * (panel_width_px + GAP_PX);
        for (y, c) in p.rows.iter().enumerate() {
            r.fill(x0, y, panel_width_px, 1, *c);
        }
    }
    draw_scale_bar(&mut r, first.scale_bar_mm, panel_width_px);
    Ok(r)
}

/// The bar at the bottom left, in the shadow, with "<length> mm" after it.
fn draw_scale_bar(r: &mut Raster, bar_mm: f64, panel_width_px: usize) {
    let bar_px = (bar_mm / r.mm_per_px).round() as usize;
    let k = (r.height_px / 120).max(1);
    let margin = (r.height_px / 30).max(3);
    let thick = (2 * k).max(2);
    let label = format!("{} mm", format_mm(bar_mm));
    let text_w = text_width(&label) * k;
    let text_h = 5 * k;
    let box_w = bar_px + 3 * k + text_w + 2 * margin;
    let box_h = text_h.max(thick) + 2 * margin;
    if box_w > panel_width_px || box_h * 3 > r.height_px {
        return; // too small to carry a legible bar: the PNG's pHYs and the JSON still give the scale
    }
    let y0 = r.height_px - box_h - margin;
    r.fill(margin, y0, box_w, box_h, BAR_BG);
    let cy = y0 + box_h / 2;
    r.fill(2 * margin, cy - thick / 2, bar_px, thick, BAR_FG);
    // End ticks, so the bar reads as a length, not a line.
    r.fill(2 * margin, cy - 2 * thick, (k).max(1), 4 * thick, BAR_FG);
    r.fill(
        2 * margin + bar_px - k.max(1),
        cy - 2 * thick,
        k.max(1),
        4 * thick,
        BAR_FG,
    );
    draw_text(r, 2 * margin + bar_px + 3 * k, cy - text_h / 2, k, &label);
}

/// Lengths as people write them: 5, 0.5, 20 (no trailing zeros).
pub fn format_mm(v: f64) -> String {
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// A 5-row bitmap font for the scale-bar label: digits, '.', 'm' and space (each row's bits,
/// most significant = leftmost, `w` columns wide).
fn glyph(c: char) -> (usize, [u8; 5]) {
    match c {
        '0' => (3, [0b111, 0b101, 0b101, 0b101, 0b111]),
        '1' => (3, [0b010, 0b110, 0b010, 0b010, 0b111]),
        '2' => (3, [0b111, 0b001, 0b111, 0b100, 0b111]),
        '3' => (3, [0b111, 0b001, 0b111, 0b001, 0b111]),
        '4' => (3, [0b101, 0b101, 0b111, 0b001, 0b001]),
        '5' => (3, [0b111, 0b100, 0b111, 0b001, 0b111]),
        '6' => (3, [0b111, 0b100, 0b111, 0b101, 0b111]),
        '7' => (3, [0b111, 0b001, 0b001, 0b001, 0b001]),
        '8' => (3, [0b111, 0b101, 0b111, 0b101, 0b111]),
        '9' => (3, [0b111, 0b101, 0b111, 0b001, 0b111]),
        '.' => (1, [0, 0, 0, 0, 1]),
        'm' => (5, [0, 0b11110, 0b10101, 0b10101, 0b10101]),
        _ => (2, [0; 5]),
    }
}

fn text_width(s: &str) -> usize {
    s.chars()
        .map(|c| glyph(c).0 + 1)
        .sum::<usize>()
        .saturating_sub(1)
}

fn draw_text(r: &mut Raster, x0: usize, y0: usize, k: usize, s: &str) {
    let mut x = x0;
    for c in s.chars() {
        let (w, rows) = glyph(c);
        for (gy, bits) in rows.iter().enumerate() {
            for gx in 0..w {
                if bits >> (w - 1 - gx) & 1 == 1 {
                    r.fill(x + gx * k, y0 + gy * k, k, k, BAR_FG);
                }
            }
        }
        x += (w + 1) * k;
    }
}

/// Save as an 8-bit sRGB PNG; pHYs = the slab's pixels per metre; the title and the scale as
/// text chunks.
pub fn write_png(r: &Raster, path: &Path, title: &str) -> Result<()> {
    let bytes = encode_png(r, title)?;
    std::fs::write(path, bytes).map_err(|e| {
        EditError::Invalid(format!(
            "cannot write the preview to {}: {e}",
            path.display()
        ))
    })
}

/// The PNG file [`write_png`] writes, in memory (for writers that place it themselves).
pub fn encode_png(r: &Raster, title: &str) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, r.width_px as u32, r.height_px as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    let ppm = (1000.0 / r.mm_per_px).round().clamp(1.0, u32::MAX as f64) as u32;
    enc.set_pixel_dims(Some(png::PixelDimensions {
        xppu: ppm,
        yppu: ppm,
        unit: png::Unit::Meter,
    }));
    let err = |e: png::EncodingError| EditError::Invalid(format!("cannot encode the preview: {e}"));
    enc.add_text_chunk("Title".into(), title.into())
        .map_err(err)?;
    enc.add_text_chunk(
        "Comment".into(),
        format!(
            "tintlab shadow-edge preview, lit above, shadow below; {:.6} mm per pixel",
            r.mm_per_px
        ),
    )
    .map_err(err)?;
    let mut w = enc.write_header().map_err(err)?;
    let bytes: Vec<u8> = r.pixels.iter().flatten().copied().collect();
    w.write_image_data(&bytes).map_err(err)?;
    w.finish().map_err(err)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels() {
        assert_eq!(format_mm(5.0), "5");
        assert_eq!(format_mm(0.5), "0.5");
        assert_eq!(format_mm(20.0), "20");
        assert_eq!(text_width("5 mm"), 3 + 1 + 2 + 1 + 5 + 1 + 5);
    }
}
