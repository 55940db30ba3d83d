//! The Editor screen: the lab's recipes on the left; on the right the
//! recipe's colour (Lab, swatch) and translucency (mean free path per band), its twelve
//! variations as swatches with CIEDE2000 and gamut status (blacked out when unreachable, as in
//! the paper), and the shadow-edge previews of the recipe and of the chosen variation side by
//! side in half-block characters (two pixel rows per cell), lit above, with a scale in mm.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{List, ListItem, ListState, Paragraph, Wrap};
use ratatui::Frame;
use tintlab_edit::EdgePreview;

use super::{panel, percent, Theme};
use crate::tui::action::Action;
use crate::tui::app::App;
use crate::tui::editor::{current_data, current_recipe, EditorData, VariationView};

/// The keys of this screen for the help overlay.
pub fn keys() -> Vec<(Action, &'static str)> {
    vec![
        (Action::Up, "previous recipe"),
        (Action::Down, "next recipe"),
        (Action::Left, "previous variation"),
        (Action::Right, "next variation"),
        (
            Action::Select,
            "apply the chosen variation: name it, Enter stores it as a new recipe",
        ),
        (
            Action::Undo,
            "back to the recipe the last variation came from",
        ),
    ]
}

pub fn render(f: &mut Frame, area: Rect, app: &App, theme: Theme) {
    let list_w = if area.width >= 110 { 32 } else { 24 };
    let [left, right] =
        Layout::horizontal([Constraint::Length(list_w), Constraint::Min(40)]).areas(area);
    let items: Vec<ListItem> = app
        .lab
        .recipes
        .iter()
        .map(|r| ListItem::new(r.name.clone()))
        .collect();
    let mut state =
        ListState::default().with_selected((!items.is_empty()).then_some(app.editor.selected));
    f.render_stateful_widget(
        List::new(items)
            .block(panel("Recipes"))
            .highlight_style(theme.selected()),
        left,
        &mut state,
    );
    let Some(recipe) = current_recipe(app) else {
        f.render_widget(
            Paragraph::new(
                "No recipes in this lab. Compute one on the Targets screen (r), or add recipe JSON files with the CLI.",
            )
            .wrap(Wrap { trim: true })
            .block(panel("Editor")),
            right,
        );
        return;
    };
    let data = current_data(app);
    let data = match data.map(|c| &c.result) {
        Some(Ok(d)) => d,
        Some(Err(e)) => {
            f.render_widget(
                Paragraph::new(format!("No variations for {}: {e}", recipe.name))
                    .wrap(Wrap { trim: true })
                    .block(panel("Editor")),
                right,
            );
            return;
        }
        None => {
            let m = if app.editor.computing.is_some() {
                format!(
                    "Computing the colour, translucency and variations of {} ...",
                    recipe.name
                )
            } else {
                format!(
                    "The variations of {} appear in a moment (computed in the background).",
                    recipe.name
                )
            };
            f.render_widget(
                Paragraph::new(m)
                    .wrap(Wrap { trim: true })
                    .block(panel("Editor")),
                right,
            );
            return;
        }
    };
    let compact = right.height < 30;
    let [top, vars, prev] = Layout::vertical([
        Constraint::Length(if compact { 5 } else { 6 }),
        Constraint::Length(if compact { 9 } else { 11 }),
        Constraint::Min(4),
    ])
    .areas(right);
    current_panel(f, top, app, recipe, data, theme, compact);
    variations_panel(f, vars, app, data, theme, compact);
    preview_panel(f, prev, app, data, theme);
}

fn swatch(theme: Theme, rgb: [u8; 3], width: usize) -> Span<'static> {
    Span::styled(
        " ".repeat(width),
        Style::default().bg(theme.rgb(rgb[0], rgb[1], rgb[2])),
    )
}

fn current_panel(
    f: &mut Frame,
    area: Rect,
    app: &App,
    recipe: &tintlab_model::Recipe,
    d: &EditorData,
    theme: Theme,
    _compact: bool,
) {
    let thickness = recipe
        .thickness_mm
        .map_or("semi-infinite".to_string(), |t| format!("{t:.1} mm"));
    let fractions: Vec<String> = recipe
        .fractions
        .iter()
        .map(|(k, v)| format!("{k} {}", percent(*v)))
        .collect();
    let mfp: Vec<String> = d
        .band_names
        .iter()
        .zip(&d.mean_free_path_mm)
        .map(|(b, m)| format!("{b} {m:.3}"))
        .collect();
    let title = format!(
        "{} ({thickness}, set {}){}",
        recipe.name,
        d.set_name,
        if app.editor.history.is_empty() {
            String::new()
        } else {
            format!("  made from {}", app.editor.history.join(" > "))
        }
    );
    let block = panel(title);
    let inner = block.inner(area);
    f.render_widget(block, area);
    let [sw, text] = Layout::horizontal([Constraint::Length(8), Constraint::Min(10)]).areas(inner);
    let rgb = d.srgb;
    f.render_widget(
        Paragraph::new("").style(Style::default().bg(theme.rgb(rgb[0], rgb[1], rgb[2]))),
        Rect {
            width: sw.width.saturating_sub(2),
            ..sw
        },
    );
    let lines = vec![
        Line::from(format!(
            "L* {:.2}  a* {:.2}  b* {:.2}  sRGB #{:02x}{:02x}{:02x}  (D65, 2 deg)",
            d.lab.l, d.lab.a, d.lab.b, rgb[0], rgb[1], rgb[2]
        )),
        Line::from(format!("mean free path mm: {}", mfp.join(" "))),
        Line::from(format!(
            "shadow edge: 1/4 of the lit side {:.2} mm into the shadow",
            d.preview.bleed_mm
        )),
        Line::styled(format!("fractions: {}", fractions.join(", ")), theme.dim()),
    ];
    f.render_widget(Paragraph::new(lines).wrap(Wrap { trim: false }), text);
}

fn variations_panel(
    f: &mut Frame,
    area: Rect,
    app: &App,
    d: &EditorData,
    theme: Theme,
    compact: bool,
) {
    let inner_w = area.width.saturating_sub(2) as usize;
    let cell = (inner_w / 6).max(6);
    let mut lines = Vec::new();
    for row in [0usize, 1] {
        let vs = &d.variations[row * 6..row * 6 + 6];
        let mut head = Vec::new();
        let mut sw = Vec::new();
        let mut foot = Vec::new();
        for (k, v) in vs.iter().enumerate() {
            let selected = app.editor.variation == row * 6 + k;
            let label = format!("{}{}", if selected { ">" } else { " " }, v.label);
            let style = if selected {
                theme.selected()
            } else {
                Style::default()
            };
            head.push(Span::styled(format!("{label:<cell$}"), style));
            sw.push(variation_swatch(v, theme, cell - 1));
            sw.push(Span::raw(" "));
            foot.push(Span::styled(
                variation_note(v, d, cell),
                if v.reachable() {
                    Style::default()
                } else {
                    Style::default().fg(theme.bad())
                },
            ));
        }
        lines.push(Line::from(head));
        lines.push(Line::from(sw.clone()));
        if !compact {
            lines.push(Line::from(sw));
        }
        lines.push(Line::from(foot));
    }
    let v = &d.variations[app.editor.variation];
    match &app.editor.prompt {
        Some(text) => lines.push(Line::from(vec![
            Span::styled(
                format!("name of the new recipe ({}): ", v.label),
                Style::default().fg(theme.warn()),
            ),
            Span::styled(format!("{text}_"), theme.selected()),
            Span::styled("  Enter stores it, Esc cancels", theme.dim()),
        ])),
        None => lines.push(Line::from(vec![
            Span::styled(
                format!("{}: ", v.label),
                Style::default().fg(theme.accent()),
            ),
            Span::raw(variation_detail(v, d)),
        ])),
    }
    f.render_widget(
        Paragraph::new(lines).block(panel(
            "Variations: colour +-L +-a +-b, translucency T S R at constant colour",
        )),
        area,
    );
}

fn variation_swatch(v: &VariationView, theme: Theme, width: usize) -> Span<'static> {
    match (v.reachable(), v.srgb) {
        (true, Some(rgb)) => swatch(theme, rgb, width),
        // A translucency step the colour-neutral space cannot make: not a gamut edge.
        _ if v.limit.as_deref().is_some_and(|l| l.starts_with("no room")) => Span::styled(
            format!("{:^width$}", "no room"),
            Style::default().fg(Color::DarkGray),
        ),
        // Blacked out, as the paper does at the edge of the gamut.
        _ => Span::styled(
            format!("{:^width$}", "x out of gamut"),
            Style::default().bg(Color::Black).fg(Color::DarkGray),
        ),
    }
}

fn variation_note(v: &VariationView, d: &EditorData, width: usize) -> String {
    let text = match (&v.limit, v.delta_e2000) {
        (None, Some(de)) if v.colour => format!("dE00 {de:.2}"),
        // Translucency steps barely move the colour: what changes is the mean free path.
        (None, Some(de)) => {
            let chg = largest_change(v, d);
            if width >= 13 {
                format!("{de:.3} {chg:+.0}%")
            } else {
                format!("mfp {chg:+.0}%")
            }
        }
        (Some(l), _) => {
            if l.contains("negative") {
                "needs < 0".into()
            } else if l.contains("cure") {
                "cure limit".into()
            } else if l.starts_with("no room") {
                "no room".into()
            } else {
                "not reached".into()
            }
        }
        _ => "-".into(),
    };
    let w = width.saturating_sub(1);
    let text: String = text.chars().take(w).collect();
    format!("{text:<w$} ")
}

/// The largest relative change of a band's mean free path against the recipe's, in %.
fn largest_change(v: &VariationView, d: &EditorData) -> f64 {
    v.mean_free_path_mm.as_ref().map_or(0.0, |m| {
        m.iter()
            .zip(&d.mean_free_path_mm)
            .map(|(a, b)| (a / b - 1.0) * 100.0)
            .fold(0.0f64, |acc, x| if x.abs() > acc.abs() { x } else { acc })
    })
}

fn variation_detail(v: &VariationView, d: &EditorData) -> String {
    if let Some(l) = &v.limit {
        if l.starts_with("no room") {
            return format!("{}: {l}", v.label);
        }
        return format!("out of gamut: {l}");
    }
    let de = v.delta_e2000.unwrap_or(0.0);
    if v.colour {
        format!("dE00 {de:.2} from the recipe; Enter applies it")
    } else {
        format!(
            "dE00 {de:.3}, mean free path {:+.1} % (largest band change); Enter applies it",
            largest_change(v, d)
        )
    }
}

fn preview_panel(f: &mut Frame, area: Rect, app: &App, d: &EditorData, theme: Theme) {
    let v = &d.variations[app.editor.variation];
    let p = &d.preview;
    let block = panel(format!(
        "Shadow edge, lit above: current | {}   {:.1} mm high",
        v.label, p.field_mm,
    ));
    let inner = block.inner(area);
    f.render_widget(block, area);
    if inner.height < 2 || inner.width < 20 {
        return;
    }
    let ruler_w = 9u16;
    let col_w = (inner.width - ruler_w - 1) / 2;
    let rows = inner.height as usize;
    let mut lines = Vec::with_capacity(rows);
    let ruler = ruler_column(p, rows);
    for (j, ruler_text) in ruler.iter().enumerate().take(rows) {
        let mut spans = vec![Span::styled(
            format!("{ruler_text:>w$}", w = ruler_w as usize),
            theme.dim(),
        )];
        spans.push(half_block(p, j, rows, col_w as usize, theme));
        spans.push(Span::raw(" "));
        match &v.preview {
            Some(vp) => spans.push(half_block(vp, j, rows, col_w as usize, theme)),
            None => spans.push(Span::styled(
                format!(
                    "{:^w$}",
                    if j == rows / 2 { "out of gamut" } else { "" },
                    w = col_w as usize
                ),
                Style::default().bg(Color::Black).fg(Color::DarkGray),
            )),
        }
        lines.push(Line::from(spans));
    }
    f.render_widget(Paragraph::new(lines), inner);
}

/// One cell row of a preview: the upper pixel as the foreground of an upper half block, the
/// lower as its background; the preview's rows are resampled to 2 `rows` pixels.
fn half_block(p: &EdgePreview, j: usize, rows: usize, width: usize, theme: Theme) -> Span<'static> {
    let n = p.rows.len();
    let at = |k: usize| p.rows[((k as f64 + 0.5) * n as f64 / (2 * rows) as f64) as usize % n];
    let (top, bottom) = (at(2 * j), at(2 * j + 1));
    Span::styled(
        "\u{2580}".repeat(width),
        Style::default()
            .fg(theme.rgb(top[0], top[1], top[2]))
            .bg(theme.rgb(bottom[0], bottom[1], bottom[2]))
            .add_modifier(Modifier::empty()),
    )
}

/// The text left of the previews: the edge marked, and a bar of the scale-bar length hanging
/// from it into the shadow.
fn ruler_column(p: &EdgePreview, rows: usize) -> Vec<String> {
    let mm_per_row = p.field_mm / rows as f64;
    let edge = rows / 2;
    let bar_rows = ((p.scale_bar_mm / mm_per_row).round() as usize).max(1);
    let mut out = vec![String::new(); rows];
    out[edge.saturating_sub(1)] = "edge -".into();
    for (k, line) in out.iter_mut().enumerate().skip(edge).take(bar_rows) {
        *line = if k == edge + bar_rows / 2 {
            format!("{} mm |", tintlab_edit::image::format_mm(p.scale_bar_mm))
        } else {
            "|".into()
        };
    }
    out
}
