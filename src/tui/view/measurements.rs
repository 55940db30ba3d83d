//! Measurements: the list (a new import, the targets, the samples' measurements) and, per
//! band, the radial profile on a log plot with its fit range (moved with the keys), the
//! single-sample model fit over it (section 6.2), the reflectance and the quality flags; the
//! import prompt and its errors.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{
    Axis, Chart, Dataset, GraphType, List, ListItem, ListState, Paragraph, Wrap,
};
use ratatui::Frame;
use tintlab_model::BANDS;

use super::{panel, Theme};
use crate::tui::app::App;
use crate::tui::measurements::{entries, fit_indices, Origin, PromptKind};

pub fn render(f: &mut Frame, area: Rect, app: &App, theme: Theme) {
    let prompt_h = match app.meas.prompt.as_ref().map(|p| &p.kind) {
        Some(PromptKind::StoreAs) => 5,
        Some(PromptKind::ImportPath) => 4,
        None => 0,
    };
    let [main, prompt_a] =
        Layout::vertical([Constraint::Min(10), Constraint::Length(prompt_h)]).areas(area);
    let [left, right] = Layout::horizontal([
        Constraint::Length(list_width(area.width)),
        Constraint::Min(30),
    ])
    .areas(main);
    let list = entries(app);
    let n_targets = list.iter().filter(|e| e.origin == Origin::Target).count();
    let n_samples = list.len() - n_targets - usize::from(app.meas.imported.is_some());
    let items: Vec<ListItem> = list
        .iter()
        .map(|e| match &e.origin {
            Origin::Imported => ListItem::new(Line::styled(
                format!("new: {} (not stored)", e.measurement.name),
                Style::default().fg(theme.warn()),
            )),
            Origin::Target => ListItem::new(e.measurement.name.clone()),
            Origin::Sample {
                label,
                dilution_set,
            } => ListItem::new(Line::from(vec![
                Span::raw(label.clone()),
                Span::styled(
                    dilution_set
                        .as_ref()
                        .map(|s| format!(" [{s}]"))
                        .unwrap_or_default(),
                    theme.dim(),
                ),
            ])),
        })
        .collect();
    let mut state =
        ListState::default().with_selected((!items.is_empty()).then_some(app.meas_selected));
    f.render_stateful_widget(
        List::new(items)
            .block(panel(format!(
                "{n_targets} targets, {n_samples} samples · i import"
            )))
            .highlight_style(theme.selected()),
        left,
        &mut state,
    );
    if let Some(p) = &app.meas.prompt {
        render_prompt(f, prompt_a, app, p, theme);
    }
    let Some(entry) = list.get(app.meas_selected) else {
        let mut lines = vec![Line::from(
            "No measurements in this lab. Press i to import a capture folder, capture.toml, profile .csv or Measurement .json.",
        )];
        if let Some(e) = &app.meas.import_error {
            lines.push(Line::styled(
                format!("import failed: {e}"),
                Style::default().fg(theme.bad()),
            ));
        }
        f.render_widget(
            Paragraph::new(lines)
                .wrap(Wrap { trim: true })
                .block(panel("Profile")),
            right,
        );
        return;
    };
    let m = entry.measurement;
    let band = BANDS[app.meas_band];
    let bm = m.band(band);
    let shift = app
        .meas
        .shift
        .get(&(entry.key.clone(), app.meas_band))
        .copied()
        .unwrap_or((0, 0));
    let (i0, i1) = fit_indices(
        &bm.profile.r_mm,
        bm.fit_range.r0_mm,
        bm.fit_range.r1_mm,
        shift,
    );
    let r_at = |i: usize| bm.profile.r_mm.get(i).copied().unwrap_or(0.0);
    let fit = app
        .meas
        .fits
        .get(&entry.key)
        .and_then(|fv| fv.bands.get(&band));
    let error_h = if app.meas.import_error.is_some() {
        4
    } else {
        0
    };
    let [chart_a, info_a, error_a] = Layout::vertical([
        Constraint::Min(8),
        Constraint::Length(8),
        Constraint::Length(error_h),
    ])
    .areas(right);

    let log_pts = |it: &mut dyn Iterator<Item = (usize, f64, f64)>| -> Vec<(f64, f64)> {
        it.filter(|(_, _, v)| *v > 0.0)
            .map(|(_, r, v)| (r, v.log10()))
            .collect()
    };
    let all = || {
        bm.profile
            .r_mm
            .iter()
            .zip(&bm.profile.value)
            .enumerate()
            .map(|(i, (r, v))| (i, *r, *v))
    };
    let pts = log_pts(&mut all().filter(|(i, _, _)| *i < i0 || *i > i1));
    let in_range = log_pts(&mut all().filter(|(i, _, _)| *i >= i0 && *i <= i1));
    let model: Vec<(f64, f64)> = fit
        .and_then(|b| b.as_ref().ok())
        .map(|b| {
            b.curve
                .iter()
                .filter(|(_, v)| *v > 0.0)
                .map(|(r, v)| (*r, v.log10()))
                .collect()
        })
        .unwrap_or_default();
    let (ymin, ymax) = pts
        .iter()
        .chain(&in_range)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
    let (ymin, ymax) = if ymin.is_finite() {
        (ymin.floor(), ymax.ceil().max(ymin.floor() + 1.0))
    } else {
        (-6.0, 0.0)
    };
    // The model can dive below the measured floor far out: keep it inside the axes.
    let model: Vec<(f64, f64)> = model
        .into_iter()
        .filter(|p| p.1 >= ymin && p.1 <= ymax)
        .collect();
    let xmax = bm.profile.r_mm.last().copied().unwrap_or(1.0);
    let edge = |r: f64| vec![(r, ymin), (r, ymax)];
    let (start, end) = (edge(r_at(i0)), edge(r_at(i1)));
    let mut datasets = vec![
        Dataset::default()
            .name("fit range")
            .graph_type(GraphType::Line)
            .style(Style::default().fg(theme.good()))
            .data(&start),
        Dataset::default()
            .graph_type(GraphType::Line)
            .style(Style::default().fg(theme.good()))
            .data(&end),
        Dataset::default()
            .name("measured")
            .marker(Marker::Braille)
            .graph_type(GraphType::Scatter)
            .style(theme.dim())
            .data(&pts),
        Dataset::default()
            .name("in the fit")
            .marker(Marker::Braille)
            .graph_type(GraphType::Scatter)
            .style(Style::default().fg(theme.accent()))
            .data(&in_range),
    ];
    if !model.is_empty() {
        datasets.push(
            Dataset::default()
                .name("model")
                .marker(Marker::Braille)
                .graph_type(GraphType::Line)
                .style(Style::default().fg(theme.warn()))
                .data(&model),
        );
    }
    let ylabels: Vec<String> = [ymin, (ymin + ymax) / 2.0, ymax]
        .iter()
        .map(|e| format!("1e{e:.0}"))
        .collect();
    let chart = Chart::new(datasets)
        .block(panel(format!(
            "{}: {} band · R(r), relative units, log scale · ←/→ band",
            m.name,
            band.name()
        )))
        .x_axis(Axis::default().title("r (mm)").bounds([0.0, xmax]).labels([
            String::from("0"),
            format!("{:.1}", xmax / 2.0),
            format!("{xmax:.1}"),
        ]))
        .y_axis(Axis::default().bounds([ymin, ymax]).labels(ylabels));
    f.render_widget(chart, chart_a);

    let moved = if shift != (0, 0) {
        " (moved, not saved; f refits)"
    } else {
        " ([ ] move the start, { } the end)"
    };
    let mut info = vec![
        Line::from(format!(
            "reflectance {:.4}{} ({} convention)   thickness {}",
            bm.reflectance,
            bm.reflectance_std_error
                .map(|s| format!(" ± {s:.4}"))
                .unwrap_or_default(),
            m.reflectance_convention.name(),
            m.thickness_mm
                .map(|t| format!("{t:.1} mm"))
                .unwrap_or_else(|| "semi-infinite".into())
        )),
        Line::from(format!(
            "fit range {:.2} mm to {:.2} mm, {} points{moved}",
            r_at(i0),
            r_at(i1),
            i1 + 1 - i0
        )),
    ];
    let flag_style = match bm.quality.flag {
        tintlab_measure::QualityFlag::Ok => Style::default().fg(theme.good()),
        _ => Style::default()
            .fg(theme.warn())
            .add_modifier(Modifier::BOLD),
    };
    info.push(Line::from(vec![
        Span::raw(format!(
            "slope of log(r R) {}   quality ",
            bm.fit_range
                .slope_per_mm
                .map(|s| format!("{s:.3} 1/mm"))
                .unwrap_or_else(|| "-".into()),
        )),
        Span::styled(format!("{:?}", bm.quality.flag).to_lowercase(), flag_style),
        Span::styled(
            bm.quality
                .notes
                .first()
                .map(|n| format!(": {n}"))
                .unwrap_or_default(),
            theme.dim(),
        ),
    ]));
    info.push(match fit {
        None if app
            .task
            .as_ref()
            .is_some_and(|t| t.name.starts_with("fit of")) =>
        {
            Line::styled("model fit: fitting…", Style::default().fg(theme.warn()))
        }
        None => Line::from("model fit: none yet (f fits)"),
        Some(Err(e)) => Line::styled(
            format!("model fit failed: {e}"),
            Style::default().fg(theme.bad()),
        ),
        Some(Ok(b)) => {
            let f = &b.fit;
            let stale = (b.r0_mm - r_at(i0)).abs() > 1e-9 || (b.r1_mm - r_at(i1)).abs() > 1e-9;
            Line::from(vec![
                Span::styled("model fit: ", Style::default().fg(theme.warn())),
                Span::raw(format!(
                    "albedo {:.5} σt {} σs' {} σa {} (1/mm) F {:.1e}",
                    f.albedo,
                    sig3(f.sigma_t_per_mm),
                    sig3(f.sigma_s_per_mm()),
                    sig3(f.sigma_a_per_mm()),
                    f.residual
                )),
                Span::styled(
                    if stale {
                        format!("  (over {:.2}-{:.2} mm: f refits)", b.r0_mm, b.r1_mm)
                    } else {
                        String::new()
                    },
                    Style::default().fg(theme.warn()),
                ),
            ])
        }
    });
    let per_band: Vec<String> = BANDS
        .iter()
        .map(|b| format!("{} {:.3}", b.name(), m.band(*b).reflectance))
        .collect();
    info.push(Line::from(format!("all bands: {}", per_band.join("  "))));
    match &entry.origin {
        Origin::Imported => {
            if let Some(i) = &app.meas.imported {
                info.push(Line::styled(
                    format!("{} import of {} · s stores it", i.kind, i.source),
                    Style::default().fg(theme.warn()),
                ));
            }
        }
        Origin::Sample { label, .. } => info.push(Line::styled(
            format!("measurement of the sample {label}"),
            theme.dim(),
        )),
        Origin::Target => {
            if let Some(n) = m.provenance.notes.first() {
                info.push(Line::styled(n.clone(), theme.dim()));
            }
        }
    }
    if let Some(e) = &app.meas.import_error {
        f.render_widget(
            Paragraph::new(Line::styled(e.clone(), Style::default().fg(theme.bad())))
                .wrap(Wrap { trim: false })
                .block(panel("Import failed (i tries again)")),
            error_a,
        );
    }
    f.render_widget(
        Paragraph::new(info)
            .wrap(Wrap { trim: false })
            .block(panel("Band")),
        info_a,
    );
}

fn render_prompt(
    f: &mut Frame,
    area: Rect,
    app: &App,
    p: &crate::tui::measurements::Prompt,
    theme: Theme,
) {
    let (title, hint) = match p.kind {
        PromptKind::ImportPath => (
            "Import: path of a capture folder, capture.toml, profile .csv or Measurement .json",
            "Enter imports · Esc cancels".to_string(),
        ),
        PromptKind::StoreAs => (
            "Store the import as",
            format!(
                "Enter alone: the target '{}' · `target NAME`: a target named NAME · a cured sample's label: on that sample · Esc cancels",
                app.meas
                    .imported
                    .as_ref()
                    .map(|i| i.measurement.name.as_str())
                    .unwrap_or("")
            ),
        ),
    };
    let lines = vec![
        Line::from(vec![
            Span::styled("> ", Style::default().fg(theme.accent())),
            Span::raw(p.text.clone()),
            Span::styled("█", Style::default().fg(theme.accent())),
        ]),
        Line::styled(hint, theme.dim()),
    ];
    f.render_widget(
        Paragraph::new(lines)
            .wrap(Wrap { trim: false })
            .block(panel(title)),
        area,
    );
}

/// Three significant digits (absorption spans 1e-4 to 10 1/mm).
fn sig3(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (2 - v.abs().log10().floor() as i32).clamp(0, 8) as usize;
    format!("{v:.digits$}")
}

/// The list's width: narrower on small terminals so the plot keeps room.
fn list_width(width: u16) -> u16 {
    if width < 100 {
        26
    } else {
        38
    }
}
