//! Today: open plans and their progress, containers running low and lots expiring, the last
//! weighings, and what to do next.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::Line;
use ratatui::widgets::Paragraph;
use ratatui::Frame;

use super::{panel, Theme};
use crate::tui::app::App;

/// Below this an open container counts as running low, g.
pub const LOW_STOCK_G: f64 = 20.0;
/// Lots expiring within this many days are listed.
pub const EXPIRY_WARNING_DAYS: i64 = 30;

pub fn render(f: &mut Frame, area: Rect, app: &App, theme: Theme) {
    let [top, bottom] =
        Layout::vertical([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(area);
    let [plans_a, next_a] =
        Layout::horizontal([Constraint::Percentage(55), Constraint::Percentage(45)]).areas(top);
    let [stock_a, weigh_a] =
        Layout::horizontal([Constraint::Percentage(45), Constraint::Percentage(55)]).areas(bottom);

    let mut plans = vec![];
    for p in app.lab.plans.iter().filter(|p| p.is_open()) {
        let (done, total) = (p.done_steps(), p.total_steps());
        let width = 20usize;
        let filled = (done * width).checked_div(total).unwrap_or(0);
        plans.push(Line::from(format!(
            "#{} {}  [{}]",
            p.summary.id, p.summary.name, p.summary.status
        )));
        plans.push(Line::from(format!(
            "   {}{} {done}/{total} steps, {} weighings recorded",
            "█".repeat(filled),
            "░".repeat(width - filled),
            p.progress.weighings.len()
        )));
    }
    if plans.is_empty() {
        plans.push(Line::from(
            "No open plans. Build one on the Plan screen (7).",
        ));
    }
    f.render_widget(Paragraph::new(plans).block(panel("Open plans")), plans_a);

    let mut next = vec![];
    match (app.bench_plan(), app.next_addition()) {
        (Some(p), Some(n)) => {
            next.push(Line::from(format!(
                "Plan #{}: step {} of {}",
                p.summary.id,
                n.step_index + 1,
                p.total_steps()
            )));
            next.push(Line::from(format!("Add {:.2} g of {}", n.target_g, n.what)));
            next.push(Line::from(format!(
                "into {} ({})",
                n.container, n.container_kind
            )));
            next.push(Line::from(""));
            next.push(Line::styled(
                "Press 8 for the Bench screen.",
                Style::default().fg(theme.accent()),
            ));
        }
        (Some(_), None) => next.push(Line::from("Every step of the open plan is done.")),
        _ => next.push(Line::from("Nothing to weigh: no open plan.")),
    }
    f.render_widget(
        Paragraph::new(next)
            .wrap(ratatui::widgets::Wrap { trim: false })
            .block(panel("Next")),
        next_a,
    );

    let mut stock = vec![];
    for c in app.lab.open_containers().filter(|c| c.mass_g < LOW_STOCK_G) {
        stock.push(Line::styled(
            format!("low: {} ({}) {:.2} g left", c.label, c.kind, c.mass_g),
            Style::default().fg(theme.warn()),
        ));
    }
    for l in &app.lab.lots {
        if let Some(e) = l.expiry {
            let days = (e - app.lab.today).num_days();
            if days < 0 {
                stock.push(Line::styled(
                    format!("expired: {} lot {} on {e}", l.material, l.lot_number),
                    Style::default().fg(theme.bad()),
                ));
            } else if days <= EXPIRY_WARNING_DAYS {
                stock.push(Line::styled(
                    format!(
                        "expires in {days} d: {} lot {} ({e})",
                        l.material, l.lot_number
                    ),
                    Style::default().fg(theme.warn()),
                ));
            }
        }
    }
    if stock.is_empty() {
        stock.push(Line::from(format!(
            "Nothing below {LOW_STOCK_G:.0} g, nothing expiring within {EXPIRY_WARNING_DAYS} days."
        )));
    }
    f.render_widget(
        Paragraph::new(stock).block(panel("Stock to watch")),
        stock_a,
    );

    let mut ws = vec![];
    let n = (weigh_a.height as usize).saturating_sub(2);
    for w in app.lab.weighings.iter().rev().take(n) {
        ws.push(Line::from(format!(
            "#{:<3} {} {:>9.4} g {} -> {}{}",
            w.id,
            crate::clock::short(w.created),
            w.actual_g,
            w.source,
            w.target,
            w.target_g
                .map(|t| format!(" (target {t:.2} g)"))
                .unwrap_or_default()
        )));
    }
    if ws.is_empty() {
        ws.push(Line::from("No weighings yet."));
    }
    f.render_widget(Paragraph::new(ws).block(panel("Last weighings")), weigh_a);
}
