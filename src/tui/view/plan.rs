//! Plan: the stored plans, the selected plan's merged dilution tree (the planner's own
//! drawing) and its step list with what is done; or the batch builder (recipes picked with
//! their part masses, the planned batch, whether it is saved, where its sheets were printed).

use ratatui::layout::{Constraint, Direction, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::Line;
use ratatui::widgets::{List, ListItem, ListState, Paragraph, Wrap};
use ratatui::Frame;
use tintlab_dilution::Plan;

use super::{panel, percent, Theme};
use crate::tui::app::App;
use crate::tui::plan::Printed;

pub fn render(f: &mut Frame, area: Rect, app: &App, theme: Theme) {
    if app.batch.building {
        return builder(f, area, app, theme);
    }
    let [top, bottom, foot] = Layout::vertical([
        Constraint::Length(5),
        Constraint::Min(5),
        Constraint::Length(1),
    ])
    .areas(area);
    let items: Vec<ListItem> = app
        .lab
        .plans
        .iter()
        .map(|p| {
            ListItem::new(format!(
                "#{} {}  [{}]  {}/{} steps done",
                p.summary.id,
                p.summary.name,
                p.summary.status,
                p.done_steps(),
                p.total_steps()
            ))
        })
        .collect();
    let mut state =
        ListState::default().with_selected((!items.is_empty()).then_some(app.plan_selected));
    f.render_stateful_widget(
        List::new(items)
            .block(panel(
                "Plans (Enter: weigh at the bench · n: new batch · P: print)",
            ))
            .highlight_style(theme.selected()),
        top,
        &mut state,
    );

    let Some(entry) = app.lab.plans.get(app.plan_selected) else {
        f.render_widget(Paragraph::new("No plans yet. Press n to build a batch from the lab's recipes; `tintlab plan RECIPES.json --out PLAN.json` makes one from the command line.").wrap(Wrap { trim: true }).block(panel("Plan")), bottom);
        return;
    };
    let Some(plan) = &entry.plan else {
        f.render_widget(
            Paragraph::new(entry.plan_error.clone().unwrap_or_default()).block(panel("Plan")),
            bottom,
        );
        return;
    };
    body(
        f,
        bottom,
        plan,
        &|id| entry.progress.is_done(id),
        app.step_selected,
        Direction::Horizontal,
        theme,
    );
    printed_line(
        f,
        foot,
        app.batch.printed_for(&entry.summary.name),
        "P prints the protocol and labels (PDF)",
        theme,
    );
}

fn printed_line(f: &mut Frame, area: Rect, p: Option<&Printed>, otherwise: &str, theme: Theme) {
    let line = match p {
        Some(p) => Line::from(format!(
            " printed: {}  {}{}",
            p.protocol.display(),
            p.labels.display(),
            if p.predicted {
                ""
            } else {
                " (no colour prediction: the lab has no pigment set)"
            }
        ))
        .style(Style::default().fg(theme.good())),
        None => Line::from(format!(" {otherwise}")).style(theme.dim()),
    };
    f.render_widget(Paragraph::new(line), area);
}

/// The batch builder: recipes to pick on the left, the planned batch on the right.
fn builder(f: &mut Frame, area: Rect, app: &App, theme: Theme) {
    let b = &app.batch;
    let [main, foot] = Layout::vertical([Constraint::Min(5), Constraint::Length(1)]).areas(area);
    let [left, right] =
        Layout::horizontal([Constraint::Length(44), Constraint::Min(20)]).areas(main);
    let items: Vec<ListItem> = app
        .lab
        .recipes
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let (mark, mass) = match b.picked.get(&i) {
                Some(m) => ("[x]", format!("{m:>5.0} g")),
                None => ("[ ]", "       ".to_string()),
            };
            let style = if b.picked.contains_key(&i) {
                Style::default().fg(theme.accent())
            } else {
                Style::default()
            };
            ListItem::new(format!("{mark} {mass}  {}", r.name)).style(style)
        })
        .collect();
    let mut state = ListState::default().with_selected((!items.is_empty()).then_some(b.cursor));
    let total_g: f64 = b.picked.values().sum();
    f.render_stateful_widget(
        List::new(items)
            .block(panel(format!(
                "New batch: {} picked, {:.0} g",
                b.picked.len(),
                total_g
            )))
            .highlight_style(theme.selected()),
        left,
        &mut state,
    );
    if b.planning {
        f.render_widget(
            Paragraph::new("Planning the batch in the background… (x cancels)")
                .block(panel("Planned batch")),
            right,
        );
    } else if let Some(built) = &b.built {
        body(
            f,
            right,
            &built.plan,
            &|_| false,
            b.step,
            Direction::Vertical,
            theme,
        );
    } else {
        let text = match &b.error {
            Some(e) => vec![
                Line::from("The planner refused the batch:").style(Style::default().fg(theme.bad())),
                Line::from(e.clone()),
            ],
            None => vec![Line::from(
                "Pick recipes with Enter and set each part's mass with + and -. g plans the batch with the dilution planner (it reuses the dilutions on the shelf); the merged tree and the steps then show here. s saves the plan to the lab for the bench, P prints the mixing protocol and the container labels as PDF. Esc or n goes back to the stored plans.",
            )],
        };
        f.render_widget(
            Paragraph::new(text)
                .wrap(Wrap { trim: true })
                .block(panel("Planned batch")),
            right,
        );
    }
    let status = match &b.built {
        Some(bp) => {
            let saved = match bp.saved_id {
                Some(id) => format!("saved as plan #{id}"),
                None => "not saved (s saves)".into(),
            };
            match b.printed_for(&bp.name) {
                Some(p) => {
                    return printed_line(f, foot, Some(p), "", theme);
                }
                None => format!(
                    " {}: {} steps, {} weighings, planned in {:.2} s; {saved}; P prints",
                    bp.name,
                    bp.plan.steps.len(),
                    bp.plan.weighings,
                    bp.seconds
                ),
            }
        }
        None => " g plans the picked recipes".into(),
    };
    f.render_widget(Paragraph::new(Line::from(status).style(theme.dim())), foot);
}

/// A plan's merged tree and its steps, side by side or stacked.
fn body(
    f: &mut Frame,
    area: Rect,
    plan: &Plan,
    done: &dyn Fn(&str) -> bool,
    step_selected: usize,
    direction: Direction,
    theme: Theme,
) {
    let [tree_a, steps_a] = Layout::default()
        .direction(direction)
        .constraints([Constraint::Percentage(50), Constraint::Percentage(50)])
        .areas(area);
    let tree: Vec<Line> = tintlab_dilution::render::render_tree(plan)
        .lines()
        .map(|l| Line::from(l.to_string()))
        .collect();
    f.render_widget(
        Paragraph::new(tree).block(panel(format!(
            "Dilution tree ({} weighings, {:.1} g waste)",
            plan.weighings, plan.waste_grams
        ))),
        tree_a,
    );

    let mut lines = vec![];
    for (i, s) in plan.steps.iter().enumerate() {
        let is_done = done(&s.id);
        let mark = if is_done { "✓" } else { " " };
        let what = match (&s.pigment, s.concentration_percent, &s.recipe) {
            (Some(p), Some(c), _) => format!("{p} {c:.4} %"),
            (_, _, Some(r)) => format!("part: {r}"),
            _ => String::new(),
        };
        let style = if i == step_selected {
            theme.selected()
        } else if is_done {
            theme.dim()
        } else {
            Style::default()
        };
        lines.push(Line::styled(
            format!(
                "{mark} {:<4} {:<16} {:<26} {:>8.2} g",
                s.id, s.label, what, s.total_grams
            ),
            style,
        ));
        if i == step_selected {
            for x in &s.inputs {
                lines.push(Line::from(format!(
                    "      + {:>9.4} g  {}",
                    x.grams,
                    plan.source_name(x)
                )));
            }
            for (pig, e) in &s.relative_error {
                lines.push(Line::styled(
                    format!(
                        "      {pig}: {} (predicted error ±{})",
                        percent(*s.fractions.get(pig).unwrap_or(&0.0)),
                        percent(*e)
                    ),
                    theme.dim(),
                ));
            }
        }
    }
    // Keep the selected step in view.
    let h = steps_a.height.saturating_sub(2) as usize;
    let skip = step_selected.saturating_sub(h / 3);
    let lines: Vec<Line> = lines.into_iter().skip(skip).collect();
    f.render_widget(
        Paragraph::new(lines).block(panel("Steps in working order (←/→ select)")),
        steps_a,
    );
}
