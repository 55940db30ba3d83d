//! Bench: the bench workflow machine's view, readable from two metres: what to do now in one
//! bold line, the live reading in big digits coloured by where it stands (below, inside, above
//! the tolerance band), a gauge towards the target, the step's additions with their recomputed
//! targets, the balance and the machine's notices. When a step's ratios cannot be restored the
//! reading gives way to the re-optimisation preview (new remaining amounts, predicted CIEDE2000
//! of the re-optimised and the declined part) with its accept and decline keys.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Cell, Gauge, Paragraph, Row, Table, Wrap};
use ratatui::Frame;

use super::big::big_lines;
use super::{panel, Theme};
use crate::tui::action::Action;
use crate::tui::app::App;
use tintlab_bench::{Band, Phase, Proposal, ProposalState, View};

fn key(app: &App, a: Action, fallback: &str) -> String {
    let mut k = app.keymap.keys_for(&a);
    k.sort();
    k.into_iter().next().unwrap_or_else(|| fallback.to_string())
}

pub fn render(f: &mut Frame, area: Rect, app: &App, theme: Theme) {
    let Some(entry) = app.bench_plan() else {
        f.render_widget(
            Paragraph::new("No open plan. Pick one on the Plan screen (7).").block(panel("Bench")),
            area,
        );
        return;
    };
    let Some(m) = app.bench.machine.as_ref() else {
        let text = app
            .bench
            .error
            .clone()
            .unwrap_or_else(|| "Loading the plan's progress...".into());
        f.render_widget(
            Paragraph::new(text)
                .style(Style::default().fg(theme.bad()))
                .wrap(Wrap { trim: true })
                .block(panel(format!("Bench: plan #{}", entry.summary.id))),
            area,
        );
        return;
    };
    let v = m.view();
    // The preview needs a line per remaining addition; the reading keeps its fixed height.
    let middle_rows = match (&v.phase, &v.proposal) {
        (Phase::Reoptimise { .. }, ProposalState::Ready { proposal }) => {
            let left = proposal
                .rows
                .iter()
                .filter(|r| r.weighed_g.is_none())
                .count() as u16;
            (left + 10).clamp(10, 18)
        }
        _ => 10,
    };
    let [head, middle, bottom] = Layout::vertical([
        Constraint::Length(5),
        Constraint::Length(middle_rows),
        Constraint::Min(6),
    ])
    .areas(area);

    // What to do now, in one bold line, then the addition and its target.
    let phase_colour = match &v.phase {
        Phase::Paused { .. } | Phase::Reoptimise { .. } => theme.bad(),
        Phase::Done => theme.good(),
        _ => theme.accent(),
    };
    let mut head_lines = vec![Line::styled(
        match &v.phase {
            Phase::Reoptimise { .. } => format!(
                "Decide: {} takes the re-optimised amounts, {} declines (best rescaling)",
                key(app, Action::AcceptProposal, "A"),
                key(app, Action::DeclineProposal, "D")
            ),
            _ => v.instruction.clone(),
        },
        Style::default()
            .fg(phase_colour)
            .add_modifier(Modifier::BOLD),
    )];
    match (&v.step_id, &v.source_name, v.target_g) {
        (Some(id), Some(what), Some(t)) => {
            head_lines.push(Line::from(format!(
                "Step {id} ({}), addition {} of {}: {what} into {}",
                v.step_index.map_or(0, |i| i + 1),
                v.addition_index.map_or(0, |i| i + 1),
                v.additions_in_step.unwrap_or(0),
                v.container_label.as_deref().unwrap_or("-")
            )));
            head_lines.push(Line::from(format!(
                "Target {t:.2} g ± {:.2} g",
                v.tolerance_g
            )));
        }
        _ => head_lines.push(Line::styled(
            "Every step is done.",
            Style::default().fg(theme.good()),
        )),
    }
    f.render_widget(
        Paragraph::new(head_lines).block(
            panel(format!(
                "Now — plan #{} {}: {}/{} steps done",
                entry.summary.id, entry.summary.name, v.done_steps, v.total_steps
            ))
            .border_style(Style::default().fg(phase_colour)),
        ),
        head,
    );

    match &v.phase {
        Phase::Reoptimise { reason, .. } => reoptimise(f, middle, app, &v, reason, theme),
        _ => reading(f, middle, app, &v, theme),
    }

    let [left, right] =
        Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(bottom);
    additions(f, left, &v, theme);
    balance(f, right, app, &v, theme);
}

fn band_colour(band: Option<Band>, theme: Theme) -> ratatui::style::Color {
    match band {
        Some(Band::Below) => theme.warn(),
        Some(Band::Inside) => theme.good(),
        Some(Band::Above) => theme.bad(),
        None => theme.accent(),
    }
}

/// The big reading and the gauge.
fn reading(f: &mut Frame, area: Rect, app: &App, v: &View, theme: Theme) {
    let [big_a, gauge_a] =
        Layout::vertical([Constraint::Length(7), Constraint::Length(3)]).areas(area);
    let paused = matches!(v.phase, Phase::Paused { .. });
    let (text, colour) = match (v.live_g, paused) {
        (_, true) => ("PAUSED".to_string(), theme.bad()),
        (Some(g), _) => (format!("{g:.2} g"), band_colour(v.band, theme)),
        (None, _) => ("---- g".into(), theme.dim().fg.unwrap_or_default()),
    };
    let big: Vec<Line> = if paused {
        vec![
            Line::from(""),
            Line::styled(
                "PAUSED",
                Style::default()
                    .fg(theme.bad())
                    .add_modifier(Modifier::BOLD),
            ),
            Line::from(""),
            Line::from(match &v.phase {
                Phase::Paused { message, .. } => message.clone(),
                _ => String::new(),
            }),
            Line::from("The addition resumes as soon as the balance reads again."),
        ]
    } else {
        big_lines(&text.replace(' ', ""))
            .into_iter()
            .map(Line::from)
            .collect()
    };
    let stable = match (v.live_g, v.live_stable) {
        _ if paused => "balance fault",
        (Some(_), true) => "stable",
        (Some(_), false) => "settling...",
        (None, _) if v.phase == Phase::Tare => "tare first",
        (None, _) => "waiting for the balance",
    };
    f.render_widget(
        Paragraph::new(big)
            .style(Style::default().fg(colour))
            .centered()
            .block(panel(format!("Reading ({stable})"))),
        big_a,
    );
    let confirm = key(app, Action::Confirm, "c");
    let over = key(app, Action::ConfirmOverride, "O");
    match (v.live_g, v.target_g, v.phase == Phase::Pour) {
        (Some(g), Some(t), true) => {
            let ratio = if t > 0.0 {
                (g / t).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let state = match v.band {
                Some(Band::Below) => format!("{:.2} g to go", t - g),
                Some(Band::Inside) if v.live_stable => {
                    format!("inside tolerance: {confirm} records it")
                }
                Some(Band::Inside) => "inside tolerance, settling...".into(),
                _ => format!(
                    "over by {:.2} g: take it off, or {over} records it flagged",
                    g - t
                ),
            };
            f.render_widget(
                Gauge::default()
                    .ratio(ratio)
                    .label(format!("{g:.2} g of {t:.2} g — {state}"))
                    .gauge_style(Style::default().fg(band_colour(v.band, theme)))
                    .block(panel("Tolerance")),
                gauge_a,
            );
        }
        _ => {
            let tare = key(app, Action::Tare, "t");
            let text = match v.phase {
                Phase::Tare => format!("place the container, then {tare} tares"),
                _ => String::new(),
            };
            f.render_widget(Paragraph::new(text).block(panel("Tolerance")), gauge_a);
        }
    }
}

/// The re-optimisation preview.
fn reoptimise(f: &mut Frame, area: Rect, app: &App, v: &View, reason: &str, theme: Theme) {
    let accept = key(app, Action::AcceptProposal, "A");
    let decline = key(app, Action::DeclineProposal, "D");
    let block = panel("The recipe's ratios cannot be restored: re-optimise?")
        .border_style(Style::default().fg(theme.bad()));
    let p: &Proposal = match &v.proposal {
        ProposalState::Ready { proposal } => proposal,
        other => {
            let text = match other {
                ProposalState::Unavailable { reason: why } => vec![
                    Line::from(format!("Why: {reason}.")),
                    Line::styled(
                        format!("No re-optimisation: {why}"),
                        Style::default().fg(theme.warn()),
                    ),
                    Line::from(format!(
                        "{decline} declines: the step goes on with the best rescaling (the deviation is recorded)."
                    )),
                ],
                _ => vec![
                    Line::from(format!("Why: {reason}.")),
                    Line::from(
                        "Re-optimising the recipe with the poured amounts fixed (eq. 14)...",
                    ),
                    Line::from(format!("{decline} declines without waiting.")),
                ],
            };
            f.render_widget(
                Paragraph::new(text).wrap(Wrap { trim: true }).block(block),
                area,
            );
            return;
        }
    };
    let [why_a, table_a, delta_a] = Layout::vertical([
        Constraint::Length(2),
        Constraint::Min(3),
        Constraint::Length(3),
    ])
    .areas(block.inner(area));
    f.render_widget(block, area);
    f.render_widget(
        Paragraph::new(format!("Why: {reason}.")).wrap(Wrap { trim: true }),
        why_a,
    );
    let rows: Vec<Row> = p
        .rows
        .iter()
        .filter(|r| r.weighed_g.is_none())
        .map(|r| {
            Row::new(vec![
                Cell::from(r.name.clone()),
                Cell::from(format!("{:.2} g", r.planned_g)),
                Cell::from(format!("{:.2} g", r.declined_g)),
                Cell::from(format!("{:.2} g", r.proposed_g))
                    .style(Style::default().add_modifier(Modifier::BOLD)),
            ])
        })
        .chain(std::iter::once(Row::new(vec![
            Cell::from("whole part"),
            Cell::from(format!("{:.2} g", p.total_planned_g)),
            Cell::from(format!("{:.2} g", p.total_declined_g)),
            Cell::from(format!("{:.2} g", p.total_proposed_g))
                .style(Style::default().add_modifier(Modifier::BOLD)),
        ])))
        .collect();
    f.render_widget(
        Table::new(
            rows,
            [
                Constraint::Min(26),
                Constraint::Length(12),
                Constraint::Length(14),
                Constraint::Length(16),
            ],
        )
        .header(
            Row::new(vec![
                "still to add",
                "planned",
                "if declined",
                "re-optimised",
            ])
            .style(theme.dim()),
        ),
        table_a,
    );
    let d = p.delta_e00_vs_plan;
    // A re-optimisation that gains nothing over the rescaling says so on the same line, rather
    // than offering two equal numbers as a choice.
    let verdict = if p.no_better_than_rescaling() {
        format!(
            ": no better than rescaling (gain {:.2})",
            p.gain_over_rescaling()
        )
    } else {
        String::new()
    };
    let mut lines = vec![Line::styled(
        format!(
            "Predicted ΔE00 against the planned part: re-optimised {:.2}, declined {:.2}{verdict}",
            d.proposed, d.declined
        ),
        Style::default().add_modifier(Modifier::BOLD),
    )];
    match (&p.delta_e00_vs_target, &p.target) {
        (Some(t), Some(name)) => lines.push(Line::from(format!(
            "ΔE00 against the measured {name}: planned {:.2}, re-optimised {:.2}, declined {:.2}",
            t.planned, t.proposed, t.declined
        ))),
        _ => lines.push(Line::styled(
            "No measured target for this recipe in the lab: compared with the planned part only.",
            theme.dim(),
        )),
    }
    lines.push(Line::from(format!(
        "{accept} accepts the re-optimised amounts, {decline} declines (the step goes on with the best rescaling)"
    )));
    f.render_widget(Paragraph::new(lines), delta_a);
}

/// The step's additions with their (recomputed) targets.
fn additions(f: &mut Frame, area: Rect, v: &View, theme: Theme) {
    let rows: Vec<Row> = v
        .additions
        .iter()
        .map(|a| {
            let changed = (a.target_g - a.planned_g).abs() > v.tolerance_g;
            let style = if a.current {
                Style::default().add_modifier(Modifier::BOLD)
            } else if a.weighed_g.is_some() {
                theme.dim()
            } else {
                Style::default()
            };
            Row::new(vec![
                Cell::from(if a.current { "▶" } else { " " }),
                Cell::from(a.name.clone()),
                Cell::from(format!("{:.2} g", a.planned_g)),
                Cell::from(format!("{:.2} g", a.target_g)).style(if changed {
                    Style::default().fg(theme.warn())
                } else {
                    Style::default()
                }),
                Cell::from(a.weighed_g.map_or("-".into(), |g| format!("{g:.2} g"))),
            ])
            .style(style)
        })
        .collect();
    f.render_widget(
        Table::new(
            rows,
            [
                Constraint::Length(1),
                Constraint::Min(18),
                Constraint::Length(10),
                Constraint::Length(10),
                Constraint::Length(10),
            ],
        )
        .header(Row::new(vec!["", "addition", "planned", "target", "weighed"]).style(theme.dim()))
        .block(panel("This step (targets recomputed after every addition)")),
        area,
    );
}

/// The balance, the keys, the last confirmed weighing and the machine's notices.
fn balance(f: &mut Frame, area: Rect, app: &App, v: &View, theme: Theme) {
    let mut info = vec![];
    match (&app.balance.name, &app.balance.fault) {
        (_, Some(fault)) => info.push(Line::styled(
            format!("Balance paused: {fault}"),
            Style::default().fg(theme.bad()),
        )),
        (Some(name), None) => info.push(Line::from(format!("Balance: {name}"))),
        (None, None) => info.push(Line::styled(
            "No balance connected: `tintlab bench run PLAN --port PATH` attaches one (--simulate: a simulated one).",
            Style::default().fg(theme.warn()),
        )),
    }
    let (t, c, o) = (
        key(app, Action::Tare, "t"),
        key(app, Action::Confirm, "c"),
        key(app, Action::ConfirmOverride, "O"),
    );
    let keys = if app.balance.simulated {
        format!(
            "{t} tare   {} pour (simulated)   {c} confirm   {o} confirm outside tolerance   ? help",
            key(app, Action::SimPour, "p")
        )
    } else {
        format!("{t} tare   {c} confirm   {o} confirm outside tolerance   ? help")
    };
    info.push(Line::from(keys));
    info.push(Line::styled(
        "Confirming records the weighing in the lab database at once.",
        theme.dim(),
    ));
    if let Some(w) = &v.last_confirmed {
        info.push(Line::from(format!(
            "Last confirmed: {:.2} g of {} into {} (step {}){}",
            w.actual_g,
            w.from,
            w.container_label,
            w.step_id,
            if w.overridden { ", flagged" } else { "" }
        )));
    }
    for n in v.notices.iter().rev().take(4).rev() {
        info.push(Line::styled(n.clone(), Style::default().fg(theme.warn())));
    }
    f.render_widget(
        Paragraph::new(info)
            .wrap(Wrap { trim: true })
            .block(panel("Balance and notices")),
        area,
    );
}
