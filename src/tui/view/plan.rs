//! Plan: the stored plans, the selected plan's merged dilution tree (the planner's own
//! drawing) and its step list with what is done.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::Line;
use ratatui::widgets::{List, ListItem, ListState, Paragraph};
use ratatui::Frame;

use super::{panel, percent, Theme};
use crate::tui::app::App;

pub fn render(f: &mut Frame, area: Rect, app: &App, theme: Theme) {
    let [top, bottom] = Layout::vertical([Constraint::Length(5), Constraint::Min(5)]).areas(area);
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
            .block(panel("Plans (Enter: weigh at the bench)"))
            .highlight_style(theme.selected()),
        top,
        &mut state,
    );

    let Some(entry) = app.lab.plans.get(app.plan_selected) else {
        f.render_widget(Paragraph::new("No plans yet. `tintlab plan RECIPES.json --out PLAN.json` makes one; `tintlab demo` has one ready.").block(panel("Plan")), bottom);
        return;
    };
    let Some(plan) = &entry.plan else {
        f.render_widget(
            Paragraph::new(entry.plan_error.clone().unwrap_or_default()).block(panel("Plan")),
            bottom,
        );
        return;
    };
    let [tree_a, steps_a] =
        Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(bottom);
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
        let done = entry.progress.is_done(&s.id);
        let mark = if done { "✓" } else { " " };
        let what = match (&s.pigment, s.concentration_percent, &s.recipe) {
            (Some(p), Some(c), _) => format!("{p} {c:.4} %"),
            (_, _, Some(r)) => format!("part: {r}"),
            _ => String::new(),
        };
        let style = if i == app.step_selected {
            theme.selected()
        } else if done {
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
        if i == app.step_selected {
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
    let skip = app.step_selected.saturating_sub(h / 3);
    let lines: Vec<Line> = lines.into_iter().skip(skip).collect();
    f.render_widget(
        Paragraph::new(lines).block(panel("Steps in working order (←/→ select)")),
        steps_a,
    );
}
