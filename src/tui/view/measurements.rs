//! Measurements: per band, the radial profile on a log plot with its fit range (movable with
//! the keys), the reflectance, and the quality flags. The profile is the target files' (the
//! demo's are Monte Carlo "measurements").

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::symbols::Marker;
use ratatui::text::Line;
use ratatui::widgets::{Axis, Chart, Dataset, GraphType, Paragraph};
use ratatui::Frame;
use tintlab_model::BANDS;

use super::{panel, Theme};
use crate::tui::app::App;

/// The fit range after the key adjustments, as indices into the profile.
pub fn fit_indices(r_mm: &[f64], r0: f64, r1: f64, shift: (i32, i32)) -> (usize, usize) {
    let n = r_mm.len();
    if n == 0 {
        return (0, 0);
    }
    let i0 = r_mm.iter().position(|r| *r >= r0).unwrap_or(0) as i64 + shift.0 as i64;
    let i1 = r_mm.iter().rposition(|r| *r <= r1).unwrap_or(n - 1) as i64 + shift.1 as i64;
    let i1 = i1.clamp(1, n as i64 - 1);
    let i0 = i0.clamp(0, i1 - 1);
    (i0 as usize, i1 as usize)
}

pub fn render(f: &mut Frame, area: Rect, app: &App, theme: Theme) {
    let right = super::target_list(f, area, app, app.meas_selected, "Measurements", theme);
    let Some(m) = app.lab.targets.get(app.meas_selected) else {
        f.render_widget(
            Paragraph::new("No measurements in this lab.").block(panel("Profile")),
            right,
        );
        return;
    };
    let band = BANDS[app.meas_band];
    let bm = m.band(band);
    let shift = app
        .fit_shift
        .get(&(app.meas_selected, app.meas_band))
        .copied()
        .unwrap_or((0, 0));
    let (i0, i1) = fit_indices(
        &bm.profile.r_mm,
        bm.fit_range.r0_mm,
        bm.fit_range.r1_mm,
        shift,
    );
    let r_at = |i: usize| bm.profile.r_mm.get(i).copied().unwrap_or(0.0);
    let [chart_a, info_a] =
        Layout::vertical([Constraint::Min(8), Constraint::Length(7)]).areas(right);

    let pts: Vec<(f64, f64)> = bm
        .profile
        .r_mm
        .iter()
        .zip(&bm.profile.value)
        .filter(|(_, v)| **v > 0.0)
        .map(|(r, v)| (*r, v.log10()))
        .collect();
    let in_range: Vec<(f64, f64)> = bm
        .profile
        .r_mm
        .iter()
        .zip(&bm.profile.value)
        .enumerate()
        .filter(|(i, (_, v))| *i >= i0 && *i <= i1 && **v > 0.0)
        .map(|(_, (r, v))| (*r, v.log10()))
        .collect();
    let (ymin, ymax) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
    let (ymin, ymax) = if ymin.is_finite() {
        (ymin.floor(), ymax.ceil())
    } else {
        (-6.0, 0.0)
    };
    let xmax = bm.profile.r_mm.last().copied().unwrap_or(1.0);
    let edge = |r: f64| vec![(r, ymin), (r, ymax)];
    let (start, end) = (edge(r_at(i0)), edge(r_at(i1)));
    let datasets = vec![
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
            .name("profile")
            .marker(Marker::Braille)
            .graph_type(GraphType::Scatter)
            .style(Style::default().fg(theme.accent()))
            .data(&pts),
        Dataset::default()
            .name("in the fit")
            .marker(Marker::Braille)
            .graph_type(GraphType::Scatter)
            .style(Style::default().fg(theme.good()))
            .data(&in_range),
    ];
    let ylabels: Vec<String> = [ymin, (ymin + ymax) / 2.0, ymax]
        .iter()
        .map(|e| format!("1e{e:.0}"))
        .collect();
    let chart = Chart::new(datasets)
        .block(panel(format!(
            "{} band: profile R(r), relative units, log scale (←/→ band)",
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
        " (moved with [ ] { }; not saved)"
    } else {
        ""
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
        Line::from(format!(
            "slope of log(r R) {}   quality {:?}",
            bm.fit_range
                .slope_per_mm
                .map(|s| format!("{s:.3} 1/mm"))
                .unwrap_or_else(|| "-".into()),
            bm.quality.flag
        )),
    ];
    for n in bm.quality.notes.iter().take(2) {
        info.push(Line::styled(format!("  {n}"), theme.dim()));
    }
    let per_band: Vec<String> = BANDS
        .iter()
        .map(|b| format!("{} {:.3}", b.name(), m.band(*b).reflectance))
        .collect();
    info.push(Line::from(format!("all bands: {}", per_band.join("  "))));
    f.render_widget(Paragraph::new(info).block(panel("Band")), info_a);
}
