//! The layouts a lab edits without rebuilding: `templates/protocol.toml` (lab name, logo mark,
//! header fields, the columns of the weighing table, curing text) and `templates/labels*.toml`
//! (label sheet geometry and the fields on each label). Field names are checked against the
//! known ones, and a mistake is reported with the file and line.

use std::path::Path;

use serde::Deserialize;
use toml::Spanned;

use crate::canvas::Paper;
use crate::error::{Result, SheetError};
use crate::logo::LogoImage;

/// Built-in copies of the repository's templates, used when no template file is given.
pub const DEFAULT_PROTOCOL: &str = include_str!("../../../templates/protocol.toml");
pub const DEFAULT_LABELS_A4: &str = include_str!("../../../templates/labels-a4.toml");
pub const DEFAULT_LABELS_LETTER: &str = include_str!("../../../templates/labels-letter.toml");

/// Fields the protocol header may show.
pub const HEADER_FIELDS: &[&str] = &[
    "batch",
    "plan_date",
    "printed",
    "weighings",
    "parts",
    "waste",
    "balance",
];
/// Columns the weighing table may have.
pub const COLUMN_FIELDS: &[&str] = &[
    "step",
    "container",
    "add",
    "target_g",
    "tolerance_g",
    "actual_g",
    "initials",
    "time",
    "operator",
    "deviation",
];
/// Fields a container label may show.
pub const LABEL_FIELDS: &[&str] = &[
    "label_id",
    "contents",
    "concentration",
    "mass",
    "date",
    "maker",
    "batch",
    "step",
];

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lab {
    pub name: String,
    #[serde(default)]
    pub address: String,
    /// A short mark printed in a box at the top left (the lab's logo as text); used when no
    /// `logo` image is given.
    #[serde(default)]
    pub logo_text: String,
    /// The lab's logo, a PNG or JPEG file, relative to the template file.
    #[serde(default)]
    pub logo: Option<Spanned<String>>,
    /// Height of the printed logo, mm (its width follows the image's aspect ratio, at most
    /// `logo_max_width_mm`).
    #[serde(default = "default_logo_height")]
    pub logo_height_mm: f32,
    #[serde(default = "default_logo_max_width")]
    pub logo_max_width_mm: f32,
    /// The decoded `logo`, filled in when the template loads.
    #[serde(skip)]
    pub logo_image: Option<std::sync::Arc<LogoImage>>,
}

fn default_logo_height() -> f32 {
    14.0
}
fn default_logo_max_width() -> f32 {
    45.0
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PageSpec {
    pub paper: Spanned<String>,
    pub margin_mm: f32,
    pub font_size_pt: f32,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Column {
    pub field: Spanned<String>,
    pub title: String,
    pub width_mm: f32,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table {
    pub title: String,
    pub columns: Vec<Column>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Header {
    pub fields: Vec<Spanned<String>>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Curing {
    /// When and how the catalyst goes in (the amount comes from the plan).
    pub catalyst: String,
    /// Cure schedule, e.g. "24 h at 23 °C".
    pub time: String,
}

/// `templates/protocol.toml`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProtocolTemplate {
    pub lab: Lab,
    pub page: PageSpec,
    pub header: Header,
    pub protocol: Table,
    pub record: Table,
    pub curing: Curing,
    #[serde(skip)]
    pub file: String,
    #[serde(skip)]
    pub paper: Option<Paper>,
}

/// `templates/labels-*.toml`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabelTemplate {
    /// What the sheet is, e.g. "A4, 2 x 7 labels 99.1 x 38.1 mm".
    pub name: String,
    pub paper: Spanned<String>,
    pub columns: u32,
    pub rows: u32,
    pub label_width_mm: f32,
    pub label_height_mm: f32,
    pub left_mm: f32,
    pub top_mm: f32,
    pub gap_x_mm: f32,
    pub gap_y_mm: f32,
    pub qr_size_mm: f32,
    pub font_size_pt: f32,
    /// Print a thin outline of every label (helps on plain paper; off for pre-cut sheets).
    #[serde(default)]
    pub outline: bool,
    pub fields: Vec<Spanned<String>>,
    #[serde(skip)]
    pub file: String,
    #[serde(skip)]
    pub paper_size: Option<Paper>,
}

fn line_of(src: &str, offset: usize) -> usize {
    src[..offset.min(src.len())]
        .bytes()
        .filter(|&b| b == b'\n')
        .count()
        + 1
}

fn parse_toml<T: for<'de> Deserialize<'de>>(src: &str, file: &str) -> Result<T> {
    toml::from_str(src).map_err(|e| SheetError::Template {
        file: file.to_string(),
        line: e.span().map(|s| line_of(src, s.start)).unwrap_or(1),
        message: e.message().to_string(),
    })
}

fn check_fields<'a>(
    src: &str,
    file: &str,
    section: &str,
    fields: impl IntoIterator<Item = &'a Spanned<String>>,
    known: &[&str],
) -> Result<()> {
    for f in fields {
        if !known.contains(&f.get_ref().as_str()) {
            return Err(SheetError::UnknownField {
                file: file.to_string(),
                line: line_of(src, f.span().start),
                section: section.to_string(),
                field: f.get_ref().clone(),
                known: known.join(", "),
            });
        }
    }
    Ok(())
}

fn check_paper(src: &str, file: &str, paper: &Spanned<String>) -> Result<Paper> {
    Paper::parse(paper.get_ref()).map_err(|e| SheetError::Template {
        file: file.to_string(),
        line: line_of(src, paper.span().start),
        message: e.to_string(),
    })
}

/// The line of the first `key` in the template (1 when absent).
fn key_line(src: &str, key: &str) -> usize {
    src.find(key).map(|o| line_of(src, o)).unwrap_or(1)
}

/// A length in mm must be finite and not negative (`positive`: above 0).
fn check_length(src: &str, file: &str, key: &str, v: f32, positive: bool) -> Result<()> {
    let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 };
    if ok {
        return Ok(());
    }
    Err(SheetError::Template {
        file: file.to_string(),
        line: key_line(src, key),
        message: format!(
            "{key} = {v}; a length on paper must be {} mm",
            if positive {
                "a positive number of"
            } else {
                "0 or a positive number of"
            }
        ),
    })
}

impl ProtocolTemplate {
    /// Parse and check a protocol template; `file` names it in errors, and a `logo` path is
    /// read relative to `file`'s directory.
    pub fn parse(src: &str, file: &str) -> Result<ProtocolTemplate> {
        let mut t: ProtocolTemplate = parse_toml(src, file)?;
        t.file = file.to_string();
        t.paper = Some(check_paper(src, file, &t.page.paper)?);
        // Notes and cell details print 1.5 pt below the base size; keep them readable.
        let min_base = crate::tree::MIN_FONT_PT + 1.5;
        if !(t.page.font_size_pt >= min_base && t.page.font_size_pt <= 14.0) {
            return Err(SheetError::Template {
                file: file.to_string(),
                line: src
                    .find("font_size_pt")
                    .map(|o| line_of(src, o))
                    .unwrap_or(1),
                message: format!(
                    "font_size_pt {} is outside {min_base}..=14 pt (the smallest text on the sheet is 1.5 pt below it and must stay at or above {} pt)",
                    t.page.font_size_pt,
                    crate::tree::MIN_FONT_PT
                ),
            });
        }
        check_length(src, file, "margin_mm", t.page.margin_mm, false)?;
        let (w, h) = t.paper.unwrap_or(Paper::A4).size_mm();
        if 2.0 * t.page.margin_mm >= w.min(h) / 2.0 {
            return Err(SheetError::Template {
                file: file.to_string(),
                line: key_line(src, "margin_mm"),
                message: format!(
                    "margin_mm {} leaves less than half the {w} mm x {h} mm paper to print on; use a margin of a few mm (10 to 20 is usual)",
                    t.page.margin_mm
                ),
            });
        }
        for c in t.protocol.columns.iter().chain(&t.record.columns) {
            check_length(src, file, "width_mm", c.width_mm, true)?;
        }
        if let Some(logo) = &t.lab.logo {
            let line = line_of(src, logo.span().start);
            let dir = Path::new(file).parent().unwrap_or(Path::new(""));
            let path = dir.join(logo.get_ref());
            let img = LogoImage::read(&path).map_err(|message| SheetError::Template {
                file: file.to_string(),
                line,
                message: format!("logo: {message}"),
            })?;
            if !(t.lab.logo_height_mm > 0.0 && t.lab.logo_max_width_mm > 0.0) {
                return Err(SheetError::Template {
                    file: file.to_string(),
                    line,
                    message: "logo_height_mm and logo_max_width_mm must be positive".into(),
                });
            }
            t.lab.logo_image = Some(std::sync::Arc::new(img));
        }
        check_fields(
            src,
            file,
            "[header] fields",
            &t.header.fields,
            HEADER_FIELDS,
        )?;
        check_fields(
            src,
            file,
            "[protocol] columns",
            t.protocol.columns.iter().map(|c| &c.field),
            COLUMN_FIELDS,
        )?;
        check_fields(
            src,
            file,
            "[record] columns",
            t.record.columns.iter().map(|c| &c.field),
            COLUMN_FIELDS,
        )?;
        Ok(t)
    }
    pub fn builtin() -> ProtocolTemplate {
        ProtocolTemplate::parse(DEFAULT_PROTOCOL, "templates/protocol.toml")
            .expect("the built-in protocol template is valid")
    }
    pub fn load(path: &Path) -> Result<ProtocolTemplate> {
        let src = std::fs::read_to_string(path).map_err(|source| SheetError::TemplateIo {
            path: path.to_path_buf(),
            source,
        })?;
        ProtocolTemplate::parse(&src, &path.display().to_string())
    }
    pub fn paper(&self) -> Paper {
        self.paper.unwrap_or(Paper::A4)
    }
}

impl LabelTemplate {
    pub fn parse(src: &str, file: &str) -> Result<LabelTemplate> {
        let mut t: LabelTemplate = parse_toml(src, file)?;
        t.file = file.to_string();
        t.paper_size = Some(check_paper(src, file, &t.paper)?);
        check_fields(src, file, "fields", &t.fields, LABEL_FIELDS)?;
        if t.columns == 0 || t.rows == 0 {
            return Err(SheetError::Template {
                file: file.into(),
                line: 1,
                message: "columns and rows must be at least 1".into(),
            });
        }
        for (key, v, positive) in [
            ("label_width_mm", t.label_width_mm, true),
            ("label_height_mm", t.label_height_mm, true),
            ("qr_size_mm", t.qr_size_mm, true),
            ("left_mm", t.left_mm, false),
            ("top_mm", t.top_mm, false),
            ("gap_x_mm", t.gap_x_mm, false),
            ("gap_y_mm", t.gap_y_mm, false),
        ] {
            check_length(src, file, key, v, positive)?;
        }
        let (w, h) = t.paper().size_mm();
        let right =
            t.left_mm + t.columns as f32 * t.label_width_mm + (t.columns - 1) as f32 * t.gap_x_mm;
        let bottom =
            t.top_mm + t.rows as f32 * t.label_height_mm + (t.rows - 1) as f32 * t.gap_y_mm;
        if right > w + 0.5 || bottom > h + 0.5 {
            return Err(SheetError::Template {
                file: file.into(),
                line: 1,
                message: format!("the labels reach {right:.1} mm x {bottom:.1} mm, beyond the {w} mm x {h} mm paper"),
            });
        }
        Ok(t)
    }
    pub fn builtin(paper: Paper) -> LabelTemplate {
        match paper {
            Paper::A4 => LabelTemplate::parse(DEFAULT_LABELS_A4, "templates/labels-a4.toml"),
            Paper::Letter => {
                LabelTemplate::parse(DEFAULT_LABELS_LETTER, "templates/labels-letter.toml")
            }
        }
        .expect("the built-in label templates are valid")
    }
    pub fn load(path: &Path) -> Result<LabelTemplate> {
        let src = std::fs::read_to_string(path).map_err(|source| SheetError::TemplateIo {
            path: path.to_path_buf(),
            source,
        })?;
        LabelTemplate::parse(&src, &path.display().to_string())
    }
    pub fn paper(&self) -> Paper {
        self.paper_size.unwrap_or(Paper::A4)
    }
}
