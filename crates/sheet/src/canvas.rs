//! A page-by-page drawing surface in millimetres from the top-left corner (PDF's origin is the
//! bottom-left): text (left, right-aligned, centred), rules, boxes, arrows; page breaks that
//! keep a block whole; "page x of y" footers once the page count is known.

use printpdf::{
    Color, FontId, Line, LinePoint, Mm, Op, PaintMode, PdfDocument, PdfFontHandle, PdfPage,
    PdfSaveOptions, Point, Polygon, PolygonRing, Pt, Rgb, TextItem, WindingOrder, XObjectTransform,
};

use crate::error::Result;
use crate::font::Font;
use crate::logo::LogoImage;

/// Paper sizes the sheets support.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Paper {
    A4,
    Letter,
}

impl Paper {
    pub fn parse(name: &str) -> Result<Paper> {
        match name.trim().to_ascii_lowercase().as_str() {
            "a4" => Ok(Paper::A4),
            "letter" | "us-letter" | "usletter" => Ok(Paper::Letter),
            other => Err(crate::SheetError::UnknownPaper(other.to_string())),
        }
    }
    /// Portrait width and height, mm.
    pub fn size_mm(self) -> (f32, f32) {
        match self {
            Paper::A4 => (210.0, 297.0),
            Paper::Letter => (215.9, 279.4),
        }
    }
}

pub fn rgb(r: f32, g: f32, b: f32) -> Color {
    Color::Rgb(Rgb {
        r,
        g,
        b,
        icc_profile: None,
    })
}
pub fn black() -> Color {
    rgb(0.0, 0.0, 0.0)
}
pub fn grey(v: f32) -> Color {
    rgb(v, v, v)
}

struct PageBuf {
    width_mm: f32,
    height_mm: f32,
    ops: Vec<Op>,
}

/// The document being drawn. `y_mm` is the cursor for flowing content, from the page top.
pub struct Canvas<'f> {
    pub font: &'f Font,
    font_id: FontId,
    doc: PdfDocument,
    pages: Vec<PageBuf>,
    pub page_w_mm: f32,
    pub page_h_mm: f32,
    pub margin_mm: f32,
    /// Space kept free at the bottom for the footer, mm.
    pub footer_mm: f32,
    pub y_mm: f32,
}

impl<'f> Canvas<'f> {
    pub fn new(title: &str, font: &'f Font, paper: Paper, margin_mm: f32) -> Canvas<'f> {
        let mut doc = PdfDocument::new(title);
        let font_id = doc.add_font(&font.parsed);
        let (w, h) = paper.size_mm();
        let mut c = Canvas {
            font,
            font_id,
            doc,
            pages: Vec::new(),
            page_w_mm: w,
            page_h_mm: h,
            margin_mm,
            footer_mm: 10.0,
            y_mm: margin_mm,
        };
        c.new_page();
        c
    }

    /// Start a new portrait page; the cursor goes to the top margin.
    pub fn new_page(&mut self) {
        self.pages.push(PageBuf {
            width_mm: self.page_w_mm,
            height_mm: self.page_h_mm,
            ops: Vec::new(),
        });
        self.y_mm = self.margin_mm;
    }

    /// Start a landscape page (for wide drawings); returns to portrait on the next `new_page`.
    pub fn new_landscape_page(&mut self) {
        self.pages.push(PageBuf {
            width_mm: self.page_h_mm,
            height_mm: self.page_w_mm,
            ops: Vec::new(),
        });
        self.y_mm = self.margin_mm;
    }

    /// Width and height of the current page, mm.
    pub fn current_size_mm(&self) -> (f32, f32) {
        let p = self.pages.last().expect("a canvas always has a page");
        (p.width_mm, p.height_mm)
    }
    pub fn content_width_mm(&self) -> f32 {
        self.current_size_mm().0 - 2.0 * self.margin_mm
    }
    /// The lowest y content may reach on this page, mm from the top.
    pub fn bottom_mm(&self) -> f32 {
        self.current_size_mm().1 - self.margin_mm - self.footer_mm
    }
    /// Whether a block `height_mm` tall fits below the cursor.
    pub fn fits(&self, height_mm: f32) -> bool {
        self.y_mm + height_mm <= self.bottom_mm()
    }
    /// Break the page unless a block `height_mm` tall fits; returns whether it broke.
    pub fn keep(&mut self, height_mm: f32) -> bool {
        if self.fits(height_mm) {
            false
        } else {
            self.new_page();
            true
        }
    }

    fn ops(&mut self) -> &mut Vec<Op> {
        &mut self
            .pages
            .last_mut()
            .expect("a canvas always has a page")
            .ops
    }
    fn pt(&self, x_mm: f32, y_mm: f32) -> Point {
        let h = self.current_size_mm().1;
        Point::new(Mm(x_mm), Mm(h - y_mm))
    }

    /// Text with its baseline at `y_mm` starting at `x_mm`.
    pub fn text(&mut self, x_mm: f32, y_mm: f32, size_pt: f32, text: &str) {
        self.text_coloured(x_mm, y_mm, size_pt, text, black());
    }
    pub fn text_coloured(&mut self, x_mm: f32, y_mm: f32, size_pt: f32, text: &str, colour: Color) {
        if text.is_empty() {
            return;
        }
        let pos = self.pt(x_mm, y_mm);
        let font = PdfFontHandle::External(self.font_id.clone());
        self.ops().extend([
            Op::StartTextSection,
            Op::SetFillColor { col: colour },
            Op::SetFont {
                font,
                size: Pt(size_pt),
            },
            Op::SetTextCursor { pos },
            Op::ShowText {
                items: vec![TextItem::Text(text.to_string())],
            },
            Op::EndTextSection,
        ]);
    }
    /// Text whose right edge is at `x_right_mm` (numbers in a column).
    pub fn text_right(&mut self, x_right_mm: f32, y_mm: f32, size_pt: f32, text: &str) {
        let w = self.font.width_mm(text, size_pt);
        self.text(x_right_mm - w, y_mm, size_pt, text);
    }
    pub fn text_centre(&mut self, x_centre_mm: f32, y_mm: f32, size_pt: f32, text: &str) {
        let w = self.font.width_mm(text, size_pt);
        self.text(x_centre_mm - w / 2.0, y_mm, size_pt, text);
    }

    pub fn line(&mut self, x1: f32, y1: f32, x2: f32, y2: f32, thickness_pt: f32, colour: Color) {
        let a = self.pt(x1, y1);
        let b = self.pt(x2, y2);
        self.ops().extend([
            Op::SetOutlineColor { col: colour },
            Op::SetOutlineThickness {
                pt: Pt(thickness_pt),
            },
            Op::DrawLine {
                line: Line {
                    points: vec![
                        LinePoint {
                            p: a,
                            bezier: false,
                        },
                        LinePoint {
                            p: b,
                            bezier: false,
                        },
                    ],
                    is_closed: false,
                },
            },
        ]);
    }

    fn polygon(&mut self, pts: &[(f32, f32)], mode: PaintMode) {
        let points = pts
            .iter()
            .map(|&(x, y)| LinePoint {
                p: self.pt(x, y),
                bezier: false,
            })
            .collect();
        self.ops().push(Op::DrawPolygon {
            polygon: Polygon {
                rings: vec![PolygonRing { points }],
                mode,
                winding_order: WindingOrder::NonZero,
            },
        });
    }

    /// An outlined box with its top-left corner at (x, y).
    pub fn rect(&mut self, x: f32, y: f32, w: f32, h: f32, thickness_pt: f32, colour: Color) {
        self.ops().extend([
            Op::SetOutlineColor { col: colour },
            Op::SetOutlineThickness {
                pt: Pt(thickness_pt),
            },
        ]);
        self.polygon(
            &[(x, y), (x + w, y), (x + w, y + h), (x, y + h)],
            PaintMode::Stroke,
        );
    }
    pub fn fill_rect(&mut self, x: f32, y: f32, w: f32, h: f32, colour: Color) {
        self.ops().push(Op::SetFillColor { col: colour });
        self.polygon(
            &[(x, y), (x + w, y), (x + w, y + h), (x, y + h)],
            PaintMode::Fill,
        );
    }

    /// An image with its top-left corner at (x, y), `w_mm` wide; the height follows the
    /// image's aspect ratio. Returns the height, mm.
    pub fn image(&mut self, img: &LogoImage, x: f32, y: f32, w_mm: f32) -> f32 {
        let h_mm = w_mm / img.aspect();
        let id = self.doc.add_image(&img.raw());
        // printpdf scales an image to its pixel size at `dpi`: pick the dpi that makes it
        // exactly `w_mm` wide (and so `h_mm` high).
        let dpi = img.width_px as f32 * 25.4 / w_mm;
        let bottom_left = self.pt(x, y + h_mm);
        self.ops().push(Op::UseXobject {
            id,
            transform: XObjectTransform {
                translate_x: Some(bottom_left.x),
                translate_y: Some(bottom_left.y),
                dpi: Some(dpi),
                ..Default::default()
            },
        });
        h_mm
    }

    /// A line from (x1, y1) to (x2, y2) with a filled head at the second point.
    pub fn arrow(&mut self, x1: f32, y1: f32, x2: f32, y2: f32, thickness_pt: f32, colour: Color) {
        let (dx, dy) = (x2 - x1, y2 - y1);
        let len = (dx * dx + dy * dy).sqrt().max(1e-3);
        let (ux, uy) = (dx / len, dy / len);
        let head = 1.6_f32.min(len / 2.0);
        let (bx, by) = (x2 - ux * head, y2 - uy * head);
        self.line(x1, y1, bx, by, thickness_pt, colour.clone());
        self.ops().push(Op::SetFillColor { col: colour });
        let half = head * 0.45;
        self.polygon(
            &[
                (x2, y2),
                (bx - uy * half, by + ux * half),
                (bx + uy * half, by - ux * half),
            ],
            PaintMode::Fill,
        );
    }

    /// Finish: a footer on every page (left text, "page x of y" right) and the PDF bytes.
    pub fn finish(mut self, footer_left: &str, size_pt: f32) -> Vec<u8> {
        let n = self.pages.len();
        let margin = self.margin_mm;
        let font = self.font;
        let font_id = self.font_id.clone();
        let mut pages = Vec::with_capacity(n);
        for (i, mut p) in std::mem::take(&mut self.pages).into_iter().enumerate() {
            let y = p.height_mm - margin + 2.0;
            let base = p.height_mm - y;
            let right = format!("page {} of {}", i + 1, n);
            let rw = font.width_mm(&right, size_pt);
            // Label sheets have no margin and no footer.
            let footer = if size_pt > 0.5 {
                vec![
                    (margin, footer_left.to_string()),
                    (p.width_mm - margin - rw, right),
                ]
            } else {
                vec![]
            };
            for (x, t) in footer {
                p.ops.extend([
                    Op::StartTextSection,
                    Op::SetFillColor { col: black() },
                    Op::SetFont {
                        font: PdfFontHandle::External(font_id.clone()),
                        size: Pt(size_pt),
                    },
                    Op::SetTextCursor {
                        pos: Point::new(Mm(x), Mm(base)),
                    },
                    Op::ShowText {
                        items: vec![TextItem::Text(t)],
                    },
                    Op::EndTextSection,
                ]);
            }
            pages.push(PdfPage::new(Mm(p.width_mm), Mm(p.height_mm), p.ops));
        }
        let mut warnings = Vec::new();
        self.doc
            .with_pages(pages)
            .save(&PdfSaveOptions::default(), &mut warnings)
    }
}
