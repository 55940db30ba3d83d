//! The Pigments, Targets and Editor screens.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::Line;
use ratatui::widgets::{Paragraph, Row, Table, Wrap};
use ratatui::Frame;
use tintlab_model::BANDS;

use super::{panel, percent, Theme};
use crate::tui::app::App;

pub fn pigments(f: &mut Frame, area: Rect, app: &App, theme: Theme) {
    let Some(set) = app.lab.pigment_sets.first() else {
        f.render_widget(
            Paragraph::new("No pigment set in this lab.").block(panel("Pigments")),
            area,
        );
        return;
    };
    let [table_a, info_a] =
        Layout::vertical([Constraint::Min(8), Constraint::Length(6)]).areas(area);
    let mut header = vec!["pigment".to_string()];
    for b in BANDS {
        header.push(format!("σs' {}", b.name()));
    }
    for b in BANDS {
        header.push(format!("σa {}", b.name()));
    }
    let rows: Vec<Row> = set
        .pigments
        .iter()
        .enumerate()
        .map(|(i, (name, c))| {
            let mut cells = vec![name.clone()];
            cells.extend(c.sigma_s.iter().chain(&c.sigma_a).map(|v| coefficient(*v)));
            let row = Row::new(cells);
            if i == app.pigment_selected {
                row.style(theme.selected())
            } else {
                row
            }
        })
        .collect();
    let widths = std::iter::once(Constraint::Length(8))
        .chain(std::iter::repeat_n(Constraint::Length(11), 10))
        .collect::<Vec<_>>();
    f.render_widget(
        Table::new(rows, widths)
            .header(Row::new(header).style(Style::default().fg(theme.accent())))
            .block(panel(format!(
                "Pigment set {} (coefficients in {})",
                set.name, set.units
            ))),
        table_a,
    );
    let info = vec![
        Line::from(format!("refractive index η {:.2}   cure limit {} total pigment", set.eta, percent(set.max_total_fraction))),
        Line::from(set.source.clone().unwrap_or_default()),
        Line::styled(
            "Refitting from the lab's sample database is not wired into the app yet: use `tintlab` fit commands when they land.",
            theme.dim(),
        ),
    ];
    f.render_widget(
        Paragraph::new(info)
            .wrap(Wrap { trim: true })
            .block(panel("About")),
        info_a,
    );
}

/// A coefficient with three significant digits for the small ones (base silicone: 0.021).
fn coefficient(v: f64) -> String {
    if v == 0.0 || v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.3}")
    }
}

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
    f.render_widget(
        Paragraph::new(lines)
            .wrap(Wrap { trim: false })
            .block(panel("Target and recipe")),
        right,
    );
}

pub fn editor(f: &mut Frame, area: Rect, _app: &App, theme: Theme) {
    let lines = vec![
        Line::from("The appearance editor (colour and translucency variations, issue 10) is not in the app yet."),
        Line::from(""),
        Line::styled("Its colour pipeline lives in crates/color; the variations and previews are still being built.", theme.dim()),
    ];
    f.render_widget(
        Paragraph::new(lines)
            .wrap(Wrap { trim: true })
            .block(panel("Editor")),
        area,
    );
}
