//! The Pigments screen: the pigment set in use (coefficients per band), its fit quality per
//! database sample (eq. 7 of the set's prediction against each sample's measurement, per band),
//! and the refit from the dilution database: live progress while it runs, then the refitted
//! coefficients and quality beside the set in use until the user stores or discards it.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Gauge, Paragraph, Row, Table, TableState, Wrap};
use ratatui::Frame;
use tintlab_model::{PigmentSet, BANDS};

use super::{panel, percent, Theme};
use crate::tui::app::App;
use crate::tui::pigments::SetQuality;

/// A sample is flagged when its worst band is this many times the database's median worst band.
pub const FLAG_FACTOR: f64 = 10.0;

pub fn render(f: &mut Frame, area: Rect, app: &App, theme: Theme) {
    let Some(set) = app.lab.pigment_set_in_use() else {
        f.render_widget(
            Paragraph::new("No pigment set in this lab. Store one with `tintlab pigments fit --db` or run `tintlab demo`.")
                .block(panel("Pigments")),
            area,
        );
        return;
    };
    let refit = app.pig.refit.as_ref();
    let coef_rows = set.pigments.len() as u16 * if refit.is_some() { 2 } else { 1 } + 3;
    let [coef_a, quality_a, refit_a] = Layout::vertical([
        Constraint::Length(coef_rows),
        Constraint::Min(6),
        Constraint::Length(if area.height < 30 { 4 } else { 6 }),
    ])
    .areas(area);
    coefficients(f, coef_a, set, refit.map(|r| &r.set), theme);
    quality_table(f, quality_a, app, set, theme);
    refit_panel(f, refit_a, app, set, theme);
}

/// A coefficient with three decimals for the small ones (base silicone: 0.021).
fn coefficient(v: f64) -> String {
    if v == 0.0 || v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.3}")
    }
}

fn coefficients(
    f: &mut Frame,
    area: Rect,
    set: &PigmentSet,
    refit: Option<&PigmentSet>,
    theme: Theme,
) {
    let mut header = vec!["pigment".to_string()];
    header.extend(BANDS.iter().map(|b| format!("σs' {}", b.name())));
    header.extend(BANDS.iter().map(|b| format!("σa {}", b.name())));
    let mut rows = Vec::new();
    for (name, c) in &set.pigments {
        let mut cells = vec![name.clone()];
        cells.extend(c.sigma_s.iter().chain(&c.sigma_a).map(|v| coefficient(*v)));
        rows.push(Row::new(cells));
        if let Some(r) = refit {
            let mut cells = vec!["  refit".to_string()];
            match r.pigments.get(name) {
                Some(rc) => cells.extend(
                    rc.sigma_s
                        .iter()
                        .chain(&rc.sigma_a)
                        .map(|v| coefficient(*v)),
                ),
                None => cells.push("(not in the refit)".into()),
            }
            rows.push(Row::new(cells).style(Style::default().fg(theme.warn())));
        }
    }
    let widths = std::iter::once(Constraint::Length(8))
        .chain(std::iter::repeat_n(Constraint::Length(10), 10))
        .collect::<Vec<_>>();
    f.render_widget(
        Table::new(rows, widths)
            .header(Row::new(header).style(Style::default().fg(theme.accent())))
            .block(panel(format!(
                "In use: {} ({}, η {:.2}, cure limit {})",
                set.name,
                set.units,
                set.eta,
                percent(set.max_total_fraction)
            ))),
        area,
    );
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn quality_table(f: &mut Frame, area: Rect, app: &App, set: &PigmentSet, theme: Theme) {
    let title = "Fit quality per database sample (eq. 7 distance F of the set's prediction)";
    let Some(q) = app.pig.quality_of(&set.name) else {
        let text = match (&app.pig.error, &app.task) {
            (Some(e), _) => Line::styled(e.clone(), Style::default().fg(theme.bad())),
            (None, Some(t)) => Line::from(format!("computing… {}", t.progress_text())),
            (None, None) => Line::from("computing…"),
        };
        f.render_widget(
            Paragraph::new(text)
                .wrap(Wrap { trim: true })
                .block(panel(title)),
            area,
        );
        return;
    };
    let refit = app.pig.refit.as_ref().map(|r| &r.quality);
    let flag_at = FLAG_FACTOR * median(q.rows.iter().map(|r| r.worst()).collect());
    let mut header = vec!["sample".to_string(), "set".to_string()];
    header.extend(BANDS.iter().map(|b| b.name().to_string()));
    header.push("worst".into());
    if refit.is_some() {
        header.push("refit worst".into());
        header.push("refit z min".into());
    }
    let rows: Vec<Row> = q
        .rows
        .iter()
        .map(|r| {
            let mut cells = vec![r.name.clone(), r.set.clone()];
            cells.extend(r.distance.iter().map(|d| format!("{d:.2e}")));
            let flagged = r.worst() > flag_at && flag_at > 0.0;
            cells.push(format!(
                "{:.2e}{}",
                r.worst(),
                if flagged { " !" } else { "" }
            ));
            if let Some(rq) = refit {
                match rq.rows.iter().find(|x| x.name == r.name) {
                    Some(x) => {
                        cells.push(format!("{:.2e}", x.worst()));
                        cells.push(
                            x.confidence
                                .map(|z| format!("{:.2}", z.iter().cloned().fold(1.0, f64::min)))
                                .unwrap_or_else(|| "-".into()),
                        );
                    }
                    None => cells.push("-".into()),
                }
            }
            let row = Row::new(cells);
            if flagged {
                row.style(Style::default().fg(theme.warn()))
            } else {
                row
            }
        })
        .collect();
    let mut widths = vec![Constraint::Length(16), Constraint::Length(6)];
    widths.extend(std::iter::repeat_n(Constraint::Length(8), 5));
    widths.push(Constraint::Length(9));
    if refit.is_some() {
        widths.push(Constraint::Length(11));
        widths.push(Constraint::Length(11));
    }
    let mut state = TableState::default()
        .with_selected(Some(app.pig.selected.min(q.rows.len().saturating_sub(1))));
    f.render_stateful_widget(
        Table::new(rows, widths)
            .header(Row::new(header).style(Style::default().fg(theme.accent())))
            .row_highlight_style(theme.selected())
            .block(panel(format!(
                "{title}: {} samples, mean {:.2e}, ! > {FLAG_FACTOR:.0}x median",
                q.rows.len(),
                q.mean_distance()
            ))),
        area,
        &mut state,
    );
}

fn summary(q: &SetQuality) -> String {
    format!(
        "mean F {:.3e} over {} samples x 5 bands",
        q.mean_distance(),
        q.rows.len()
    )
}

fn refit_panel(f: &mut Frame, area: Rect, app: &App, set: &PigmentSet, theme: Theme) {
    let block = panel("Refit from the dilution database (paper section 6.3, eq. 13)");
    if let Some(t) = app.task.as_ref().filter(|t| t.name.starts_with("refit")) {
        let inner = block.inner(area);
        f.render_widget(block, area);
        let [line_a, gauge_a] =
            Layout::vertical([Constraint::Length(1), Constraint::Length(1)]).areas(inner);
        f.render_widget(
            Paragraph::new(format!(
                "{} — {:.1} s, {} model evaluations; x cancels",
                t.phase, t.elapsed_s, t.evaluations
            )),
            line_a,
        );
        // The fit does not know its own length: the bar shows evaluations against the demo
        // database's typical count, never full before the result arrives.
        let ratio = t
            .fraction()
            .unwrap_or_else(|| (t.evaluations as f64 / TYPICAL_REFIT_EVALUATIONS as f64).min(0.99));
        f.render_widget(
            Gauge::default()
                .gauge_style(Style::default().fg(theme.warn()))
                .ratio(ratio)
                .label(format!("{:.0} % (estimated)", ratio * 100.0)),
            gauge_a,
        );
        return;
    }
    let mut lines = Vec::new();
    match &app.pig.refit {
        Some(r) => {
            lines.push(Line::from(vec![
                Span::styled(
                    format!("Refitted set '{}' (not stored): ", r.set.name),
                    Style::default()
                        .fg(theme.warn())
                        .add_modifier(Modifier::BOLD),
                ),
                Span::raw(summary(&r.quality)),
            ]));
            lines.push(Line::styled(
                format!(
                    "{:.1} s, {} model evaluations",
                    r.quality.seconds, r.evaluations
                ),
                theme.dim(),
            ));
            if let Some(q) = app.pig.quality_of(&set.name) {
                lines.push(Line::from(format!("in use '{}': {}", set.name, summary(q))));
            }
            lines.push(Line::styled(
                "s stores it and makes it the set in use · Esc discards it",
                Style::default().fg(theme.accent()),
            ));
        }
        None => {
            lines.push(Line::styled(
                "f refits from the lab's dilution database (in the background; x cancels)",
                Style::default().fg(theme.accent()),
            ));
            lines.push(Line::styled(
                format!(
                    "source: {}",
                    set.source.as_deref().unwrap_or("(no provenance recorded)")
                ),
                theme.dim(),
            ));
            if let Some(e) = app
                .pig
                .error
                .as_ref()
                .filter(|_| app.pig.quality_of(&set.name).is_some())
            {
                lines.push(Line::styled(e.clone(), Style::default().fg(theme.bad())));
            }
        }
    }
    f.render_widget(Paragraph::new(lines).block(block), area);
}

/// Forward-model evaluations of a refit of the demo database (31 samples), for the progress
/// bar's estimate; measured with `tests/tui_lab.rs` (`refit_evaluations` prints it).
pub const TYPICAL_REFIT_EVALUATIONS: usize = 14_000;
