//! Bench: the next addition of the open plan, the live balance reading in big digits, the
//! target and its tolerance, a gauge, stability and what confirming does. This is a view of
//! the plan's steps with the live reading (the bench workflow crate of issue 8 is not wired in
//! yet); over-pours are flagged and can only be recorded with an override.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Gauge, Paragraph};
use ratatui::Frame;

use super::big::big_lines;
use super::{panel, Theme};
use crate::tui::app::App;
use crate::tui::bench::{band, Band};

pub fn render(f: &mut Frame, area: Rect, app: &App, theme: Theme) {
    let [head, big_a, gauge_a, info_a] = Layout::vertical([
        Constraint::Length(5),
        Constraint::Length(7),
        Constraint::Length(3),
        Constraint::Min(3),
    ])
    .areas(area);
    let Some(entry) = app.bench_plan() else {
        f.render_widget(
            Paragraph::new("No open plan. Pick one on the Plan screen (7).").block(panel("Bench")),
            area,
        );
        return;
    };
    let next = app.next_addition();
    let mut head_lines = vec![Line::from(format!(
        "Plan #{} {}: {}/{} steps done",
        entry.summary.id,
        entry.summary.name,
        entry.done_steps(),
        entry.total_steps()
    ))];
    match &next {
        Some(n) => {
            head_lines.push(Line::styled(
                format!(
                    "Step {} ({}): add {} into {}",
                    n.step_id,
                    n.step_index + 1,
                    n.what,
                    n.container
                ),
                Style::default().add_modifier(Modifier::BOLD),
            ));
            head_lines.push(Line::from(format!(
                "Target {:.2} g ± {:.2} g   (addition {} of the step{})",
                n.target_g,
                n.tolerance_g,
                n.input_index + 1,
                if n.completes_step { ", the last" } else { "" }
            )));
        }
        None => head_lines.push(Line::styled(
            "Every step is done.",
            Style::default().fg(theme.good()),
        )),
    }
    f.render_widget(Paragraph::new(head_lines).block(panel("Next step")), head);

    let reading = app.balance.reading.as_ref();
    let (text, colour) = match (reading, &next) {
        (Some(r), Some(n)) => {
            let c = match band(r.grams, n.target_g, n.tolerance_g) {
                Band::Below => theme.warn(),
                Band::Inside => theme.good(),
                Band::Above => theme.bad(),
            };
            (format!("{:.2} g", r.grams), c)
        }
        (Some(r), None) => (format!("{:.2} g", r.grams), theme.accent()),
        (None, _) => ("---- g".into(), theme.dim().fg.unwrap_or_default()),
    };
    let big: Vec<Line> = big_lines(&text.replace(' ', ""))
        .into_iter()
        .map(Line::from)
        .collect();
    let stable = match reading {
        Some(r) if r.stable => "stable",
        Some(_) => "settling...",
        None => "waiting for the balance",
    };
    f.render_widget(
        Paragraph::new(big)
            .style(Style::default().fg(colour))
            .centered()
            .block(panel(format!("Reading ({stable})"))),
        big_a,
    );

    if let (Some(n), Some(r)) = (&next, reading) {
        let ratio = if n.target_g > 0.0 {
            (r.grams / n.target_g).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let state = match band(r.grams, n.target_g, n.tolerance_g) {
            Band::Below => format!("{:.2} g to go", n.target_g - r.grams),
            Band::Inside => "inside tolerance: c records it".into(),
            Band::Above => format!(
                "over by {:.2} g: take it off, or O records it flagged",
                r.grams - n.target_g
            ),
        };
        f.render_widget(
            Gauge::default()
                .ratio(ratio)
                .label(format!("{:.2} g of {:.2} g — {state}", r.grams, n.target_g))
                .gauge_style(Style::default().fg(colour))
                .block(panel("Tolerance")),
            gauge_a,
        );
    } else {
        f.render_widget(Paragraph::new("").block(panel("Tolerance")), gauge_a);
    }

    let mut info = vec![];
    match (&app.balance.name, &app.balance.fault) {
        (_, Some(fault)) => info.push(Line::styled(
            format!("Balance paused: {fault}"),
            Style::default().fg(theme.bad()),
        )),
        (Some(name), None) => info.push(Line::from(format!("Balance: {name}"))),
        (None, None) => info.push(Line::styled(
            "No balance connected: `tintlab demo` wires a simulated one.",
            Style::default().fg(theme.warn()),
        )),
    }
    info.push(Line::from(if app.balance.simulated {
        "t tare   p pour (simulated)   c confirm   O confirm outside tolerance   ? help"
    } else {
        "t tare   c confirm   O confirm outside tolerance   ? help"
    }));
    info.push(Line::styled(
        "Confirming records the weighing in the lab database at once, then tares for the next addition.",
        theme.dim(),
    ));
    if let Some(w) = entry.progress.last_weighing() {
        info.push(Line::from(format!(
            "Last confirmed: {:.4} g of {} into {} (step {})",
            w.actual_g,
            w.source,
            w.target,
            w.step_id.as_deref().unwrap_or("-")
        )));
    }
    f.render_widget(Paragraph::new(info).block(panel("Balance")), info_a);
}
