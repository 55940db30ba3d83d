//! The target-history panel of the Targets screen: a table of the target's replicas
//! (distance to the target, recipe as made) and a plot of the distance per replica on a log
//! scale, so the technician sees the loop converge.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::symbols::Marker;
use ratatui::text::Line;
use ratatui::widgets::{Axis, Chart, Dataset, GraphType, Paragraph, Row, Table};
use ratatui::Frame;

use super::{panel, percent, Theme};
use crate::tui::history::HistoryRow;

/// Rows the panel wants: borders, header, one per replica; at least 10 so the plot reads.
pub fn wanted_height(rows: &[HistoryRow]) -> u16 {
    (rows.len() as u16 + 3).clamp(10, 14)
}

fn recipe_text(f: &std::collections::BTreeMap<String, f64>) -> String {
    let mut v: Vec<(&String, &f64)> = f.iter().filter(|(_, x)| **x > 0.0).collect();
    v.sort_by(|a, b| b.1.total_cmp(a.1));
    v.iter()
        .map(|(p, x)| format!("{p} {}", percent(**x)))
        .collect::<Vec<_>>()
        .join(", ")
}

pub fn history(f: &mut Frame, area: Rect, target: &str, rows: &[HistoryRow], theme: Theme) {
    if rows.is_empty() {
        f.render_widget(
            Paragraph::new(format!(
                "No replicas of {target} yet. Make one, measure it, then `tintlab recipe correct {target} --replica SAMPLE` proposes the next recipe."
            ))
            .style(theme.dim())
            .block(panel("History")),
            area,
        );
        return;
    }
    let [table_a, plot_a] =
        Layout::horizontal([Constraint::Min(40), Constraint::Length(26)]).areas(area);
    let first = rows.iter().find_map(|r| r.distance);
    let body: Vec<Row> = rows
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let (d, rel) = match (r.distance, first) {
                (Some(d), Some(f0)) if f0 > 0.0 => {
                    (format!("{d:.2e}"), format!("{:.0} %", 100.0 * d / f0))
                }
                (Some(d), _) => (format!("{d:.2e}"), "-".into()),
                (None, _) if r.note.as_deref() == Some("not measured yet") => {
                    ("unmeasured".into(), "-".into())
                }
                (None, _) => ("unreadable".into(), "-".into()),
            };
            Row::new(vec![
                format!("{}", i + 1),
                r.sample.clone(),
                d,
                rel,
                recipe_text(&r.as_made),
            ])
        })
        .collect();
    let widths = [
        Constraint::Length(2),
        Constraint::Length(9),
        Constraint::Length(10),
        Constraint::Length(6),
        Constraint::Min(10),
    ];
    f.render_widget(
        Table::new(body, widths)
            .header(
                Row::new(vec!["#", "replica", "distance", "of #1", "as made"])
                    .style(Style::default().fg(theme.accent())),
            )
            .block(panel(format!("Replicas of {target}: distance (eq. 7)"))),
        table_a,
    );
    let points: Vec<(f64, f64)> = rows
        .iter()
        .enumerate()
        .filter_map(|(i, r)| {
            r.distance
                .filter(|d| *d > 0.0)
                .map(|d| ((i + 1) as f64, d.log10()))
        })
        .collect();
    if points.is_empty() {
        f.render_widget(
            Paragraph::new(Line::styled("no measured replica yet", theme.dim()))
                .block(panel("log10 distance")),
            plot_a,
        );
        return;
    }
    let lo = points
        .iter()
        .map(|p| p.1)
        .fold(f64::INFINITY, f64::min)
        .floor();
    let hi = points
        .iter()
        .map(|p| p.1)
        .fold(f64::NEG_INFINITY, f64::max)
        .ceil()
        .max(lo + 1.0);
    let n = rows.len().max(2) as f64;
    let data = Dataset::default()
        .marker(Marker::Braille)
        .graph_type(GraphType::Line)
        .style(Style::default().fg(theme.good()))
        .data(&points);
    let chart = Chart::new(vec![data])
        .block(panel("log10 distance"))
        .x_axis(
            Axis::default()
                .bounds([1.0, n])
                .labels(vec![Line::from("1"), Line::from(format!("{}", rows.len()))]),
        )
        .y_axis(Axis::default().bounds([lo, hi]).labels(vec![
            Line::from(format!("{lo:.0}")),
            Line::from(format!("{hi:.0}")),
        ]));
    f.render_widget(chart, plot_a);
}
