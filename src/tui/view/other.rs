//! The Targets screen (Pigments: pigments.rs, Editor: editor.rs).

use ratatui::layout::Rect;
use ratatui::style::Style;
use ratatui::text::Line;
use ratatui::widgets::{Paragraph, Wrap};
use ratatui::Frame;
use tintlab_model::BANDS;

use super::{panel, percent, Theme};
use crate::tui::app::App;

pub fn targets(f: &mut Frame, area: Rect, app: &App, theme: Theme) {
    let right = super::target_list(
        f,
        area,
        app,
        app.target_selected,
        "Targets (r: recipe)",
        theme,
    );
    let Some(m) = app.lab.targets.get(app.target_selected) else {
        f.render_widget(
            Paragraph::new("No targets in this lab.").block(panel("Target")),
            right,
        );
        return;
    };
    let recipe = app.recipes.iter().find(|r| r.target == m.name);
    let mut lines = vec![Line::from(format!(
        "{}   thickness {}",
        m.name,
        m.thickness_mm
            .map(|t| format!("{t:.1} mm"))
            .unwrap_or_else(|| "semi-infinite".into())
    ))];
    for n in &m.provenance.notes {
        lines.push(Line::styled(n.clone(), theme.dim()));
    }
    lines.push(Line::from(""));
    lines.push(Line::styled(
        "band     measured reflectance   predicted (recipe)",
        Style::default().fg(theme.accent()),
    ));
    for b in BANDS {
        let pred = recipe
            .and_then(|r| r.result.as_ref().ok())
            .and_then(|r| r.predicted.get(&b))
            .map(|p| format!("{:.4}", p.reflectance))
            .unwrap_or_else(|| "-".into());
        lines.push(Line::from(format!(
            "{:<8} {:>10.4}             {:>8}",
            b.name(),
            m.band(b).reflectance,
            pred
        )));
    }
    lines.push(Line::from(""));
    match (recipe, &app.job) {
        (_, Some(job)) if job.name.ends_with(&m.name) => lines.push(Line::styled(
            format!("computing… {:.0} s (x cancels)", job.elapsed_s),
            Style::default().fg(theme.warn()),
        )),
        (None, _) => lines.push(Line::from(
            "No recipe yet: press r to compute one (global method).",
        )),
        (Some(r), _) => match &r.result {
            Err(e) => lines.push(Line::styled(
                format!("no recipe: {e}"),
                Style::default().fg(theme.bad()),
            )),
            Ok(res) => {
                let status = if res.in_gamut {
                    Line::styled("in gamut".to_string(), Style::default().fg(theme.good()))
                } else {
                    Line::styled(
                        format!(
                            "OUT OF GAMUT: bands short {}",
                            res.short_bands
                                .iter()
                                .map(|b| b.name())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                        Style::default().fg(theme.bad()),
                    )
                };
                lines.push(status);
                lines.push(Line::from(format!(
                    "distance {:.3e}, {} iterations, {:.1} s, model {}",
                    res.distance, res.iterations, res.seconds, res.model
                )));
                let part_g = crate::demo::PART_MASS_G;
                lines.push(Line::styled(
                    format!("pigment   fraction     in a {part_g:.0} g part"),
                    Style::default().fg(theme.accent()),
                ));
                for (p, x) in &res.fractions {
                    lines.push(Line::from(format!(
                        "{p:<9} {:>10}   {:>10.4} g",
                        percent(*x),
                        x * part_g
                    )));
                }
            }
        },
    }
    // The target's replicas, when it has any: history table and distance plot.
    let right = match app.lab.target_history.get(&m.name) {
        Some(rows) if !rows.is_empty() => {
            let [top, bottom] = ratatui::layout::Layout::vertical([
                ratatui::layout::Constraint::Min(8),
                ratatui::layout::Constraint::Length(super::history::wanted_height(rows)),
            ])
            .areas(right);
            super::history::history(f, bottom, &m.name, rows, theme);
            top
        }
        _ => right,
    };
    f.render_widget(
        Paragraph::new(lines)
            .wrap(Wrap { trim: false })
            .block(panel("Target and recipe")),
        right,
    );
}
