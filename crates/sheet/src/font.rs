//! The embedded font (DejaVu Sans, data/fonts, with its licence): Greek letters, sub- and
//! superscripts and the units' symbols (±, µ, °) render on every machine, and its advance widths
//! let columns of numbers be right-aligned.

use std::collections::BTreeMap;

use printpdf::ParsedFont;

use crate::error::{Result, SheetError};

/// DejaVu Sans 2.37 (Bitstream Vera licence, see data/fonts/LICENSE-DejaVu.txt).
pub const DEJAVU_SANS_TTF: &[u8] = include_bytes!("../../../data/fonts/DejaVuSans.ttf");

/// Points per millimetre.
pub const PT_PER_MM: f32 = 72.0 / 25.4;

/// The parsed face plus the advance widths the layout needs.
pub struct Font {
    pub parsed: ParsedFont,
    advance_per_em: BTreeMap<char, f32>,
    fallback_per_em: f32,
}

impl Font {
    pub fn embedded() -> Result<Font> {
        let mut warnings = Vec::new();
        let parsed =
            ParsedFont::from_bytes(DEJAVU_SANS_TTF, 0, &mut warnings).ok_or_else(|| {
                SheetError::Font(format!("DejaVuSans.ttf did not parse: {warnings:?}"))
            })?;
        let units = parsed.pdf_font_metrics.units_per_em.max(1) as f32;
        let mut advance_per_em = BTreeMap::new();
        for c in (' '..='~').chain("±µ°·×→←≤≥ΔσλμαβγδεΣΛ₀₁₂₃₄₅₆₇₈₉⁰¹²³⁻–—…✓✗□éèàüöäß".chars())
        {
            if let Some(w) = parsed
                .lookup_glyph_index(c as u32)
                .and_then(|g| parsed.get_glyph_width(g))
            {
                advance_per_em.insert(c, w as f32 / units);
            }
        }
        let fallback_per_em = advance_per_em.get(&'0').copied().unwrap_or(0.6);
        Ok(Font {
            parsed,
            advance_per_em,
            fallback_per_em,
        })
    }

    /// Width of `text` set at `size_pt`, mm.
    pub fn width_mm(&self, text: &str, size_pt: f32) -> f32 {
        let em: f32 = text
            .chars()
            .map(|c| {
                self.advance_per_em.get(&c).copied().unwrap_or_else(|| {
                    self.parsed
                        .lookup_glyph_index(c as u32)
                        .and_then(|g| self.parsed.get_glyph_width(g))
                        .map(|w| w as f32 / self.parsed.pdf_font_metrics.units_per_em.max(1) as f32)
                        .unwrap_or(self.fallback_per_em)
                })
            })
            .sum();
        em * size_pt / PT_PER_MM
    }

    /// The longest prefix of `text` (with an ellipsis) that fits in `width_mm`.
    pub fn fit(&self, text: &str, size_pt: f32, width_mm: f32) -> String {
        if self.width_mm(text, size_pt) <= width_mm {
            return text.to_string();
        }
        let mut out: String = text.to_string();
        while !out.is_empty() {
            out.pop();
            let candidate = format!("{out}…");
            if self.width_mm(&candidate, size_pt) <= width_mm {
                return candidate;
            }
        }
        String::new()
    }

    /// Split `text` at spaces into lines no wider than `width_mm`.
    pub fn wrap(&self, text: &str, size_pt: f32, width_mm: f32) -> Vec<String> {
        let mut lines = Vec::new();
        let mut line = String::new();
        for word in text.split_whitespace() {
            let candidate = if line.is_empty() {
                word.to_string()
            } else {
                format!("{line} {word}")
            };
            if self.width_mm(&candidate, size_pt) <= width_mm || line.is_empty() {
                line = candidate;
            } else {
                lines.push(std::mem::take(&mut line));
                line = word.to_string();
            }
        }
        if !line.is_empty() {
            lines.push(line);
        }
        lines
    }
}
