//! tintlab's printed sheets: the mixing protocol a technician works from at the bench,
//! the completed record filed with the batch, and container labels with a QR code of the label
//! id, as PDF (printpdf with an embedded DejaVu Sans so Greek, subscripts, ± and µ print).
//! Layouts come from TOML templates (`templates/` at the repository root) a lab edits without
//! rebuilding.
//!
//! Rendering takes the plan and everything else to print (lot numbers, batch id, dates, the
//! parts' predicted appearance from [`predict_parts`]) as data; no database, UI or serial
//! dependencies.

mod canvas;
mod error;
mod font;
mod labels;
mod logo;
mod prediction;
mod protocol;
mod record;
mod template;
mod tree;

pub use canvas::Paper;
pub use error::{Result, SheetError};
pub use font::{Font, DEJAVU_SANS_TTF};
pub use labels::{label_id, render_labels};
pub use logo::LogoImage;
pub use prediction::{predict_parts, PartPrediction, Predictions};
pub use protocol::{render_protocol, render_record, tolerance_g};
pub use record::{parse_recorded, RecordedWeighing};
pub use template::{
    LabelTemplate, ProtocolTemplate, COLUMN_FIELDS, DEFAULT_PROTOCOL, HEADER_FIELDS, LABEL_FIELDS,
};
pub use tree::MIN_FONT_PT;

use std::collections::BTreeMap;

/// What a sheet prints besides the plan.
#[derive(Debug, Clone, Default)]
pub struct SheetInfo {
    /// Batch id, printed in the header and in every label id.
    pub batch: String,
    /// Date the plan was made (e.g. 2026-12-13).
    pub plan_date: String,
    /// Date printed (labels' date, the header's "printed").
    pub printed: String,
    /// Who made the containers (labels' maker); blank line when empty.
    pub maker: String,
    /// Lot numbers (or shelf container labels) per plan material id (`base`, `catalyst`,
    /// `master:<pigment>`); empty when no lab database was given.
    pub lots: BTreeMap<String, Vec<String>>,
    /// Why lot fields are blank, printed under the materials (e.g. "no --db given").
    pub lots_note: Option<String>,
    /// Overrides the template's paper.
    pub paper: Option<Paper>,
    /// The parts' predicted appearance (swatch, CIELab, mean free paths); `None` prints why
    /// there is none (`prediction_note`).
    pub predictions: Option<Predictions>,
    /// Why no prediction is printed (e.g. "no pigment set given: pass --pigments SET.json").
    pub prediction_note: Option<String>,
}
