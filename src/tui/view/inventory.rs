//! Inventory: the searchable container list, and for the selected container its composition,
//! its lineage tree (where its contents came from), what was made from it and its history.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::Line;
use ratatui::widgets::{List, ListItem, ListState, Paragraph, Wrap};
use ratatui::Frame;

use super::{panel, percent, Theme};
use crate::tui::app::App;

pub fn render(f: &mut Frame, area: Rect, app: &App, theme: Theme) {
    let [left, right] =
        Layout::horizontal([Constraint::Length(44), Constraint::Min(30)]).areas(area);
    let [search_a, list_a] =
        Layout::vertical([Constraint::Length(3), Constraint::Min(1)]).areas(left);
    let search = if app.inv_searching {
        format!("{}█", app.inv_search)
    } else if app.inv_search.is_empty() {
        "press / to search".into()
    } else {
        app.inv_search.clone()
    };
    let style = if app.inv_searching {
        Style::default().fg(theme.accent())
    } else {
        theme.dim()
    };
    f.render_widget(
        Paragraph::new(search).style(style).block(panel("Search")),
        search_a,
    );

    let matches = app.inventory_matches();
    let items: Vec<ListItem> = matches
        .iter()
        .map(|c| {
            ListItem::new(format!(
                "{:<17} {:<9} {:>6.1} g {}",
                fit_width(&c.label, 17),
                short_kind(c.kind),
                c.mass_g,
                short_state(c)
            ))
        })
        .collect();
    let mut state =
        ListState::default().with_selected((!matches.is_empty()).then_some(app.inv_selected));
    f.render_stateful_widget(
        List::new(items)
            .block(panel(format!(
                "Containers ({} of {})",
                matches.len(),
                app.lab.containers.len()
            )))
            .highlight_style(theme.selected()),
        list_a,
        &mut state,
    );

    let Some(c) = matches.get(app.inv_selected) else {
        f.render_widget(
            Paragraph::new("No container matches.").block(panel("Details")),
            right,
        );
        return;
    };
    let mut lines = vec![
        Line::from(format!("{}  ({}, {})", c.label, c.kind, c.state)),
        Line::from(format!(
            "mass {:.4} g   location {}   made by {}   created {}",
            c.mass_g,
            c.location.as_deref().unwrap_or("-"),
            c.made_by.as_deref().unwrap_or("-"),
            crate::clock::local(c.created).format("%Y-%m-%d")
        )),
    ];
    if let Some(n) = &c.note {
        lines.push(Line::styled(n.clone(), theme.dim()));
    }
    lines.push(Line::from(""));
    lines.push(Line::styled(
        "Composition",
        Style::default().fg(theme.accent()),
    ));
    for m in &c.components {
        lines.push(Line::from(format!(
            "  {:<18} {:>12.6} g  {:>12}  ({})",
            m.material,
            m.mass_g,
            percent(m.fraction),
            m.kind
        )));
    }
    if let Some(d) = app.lab.details.get(&c.label) {
        lines.push(Line::from(""));
        lines.push(Line::styled(
            "Lineage (where the contents came from)",
            Style::default().fg(theme.accent()),
        ));
        lines.push(Line::from(format!("  {}", c.label)));
        if d.ancestry.is_empty() {
            lines.push(Line::from("  (registered with opening contents)"));
        }
        for a in &d.ancestry {
            lines.push(Line::from(format!(
                "  {}└─ {} ({:.4} g)",
                "   ".repeat(a.depth - 1),
                a.source,
                a.taken_g
            )));
        }
        if !d.children.is_empty() {
            lines.push(Line::from(""));
            lines.push(Line::styled(
                "Made from it",
                Style::default().fg(theme.accent()),
            ));
            for ch in &d.children {
                lines.push(Line::from(format!(
                    "  -> {} ({:.4} g)",
                    ch.source, ch.taken_g
                )));
            }
        }
        lines.push(Line::from(""));
        lines.push(Line::styled("History", Style::default().fg(theme.accent())));
        for h in &d.history {
            lines.push(Line::from(format!(
                "  {} {:<8} {:>+12.4} g {}",
                crate::clock::short(h.created),
                h.kind,
                h.delta_g,
                h.counterpart
                    .as_deref()
                    .map(|c| format!("with {c}"))
                    .unwrap_or_default()
            )));
        }
    }
    f.render_widget(
        Paragraph::new(lines)
            .wrap(Wrap { trim: false })
            .block(panel("Details")),
        right,
    );
}

/// `s` cut to `n` characters, an ellipsis marking the cut.
fn fit_width(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        let mut t: String = s.chars().take(n - 1).collect();
        t.push('…');
        t
    }
}

/// Container kinds in the list's narrow column.
fn short_kind(k: tintlab_store::ContainerKind) -> &'static str {
    use tintlab_store::ContainerKind::*;
    match k {
        MasterBatch => "master",
        Dilution => "dilution",
        BaseStock => "base",
        FinalMix => "final mix",
        CuredSample => "sample",
    }
}

/// The state when it is not the kind's usual one (open stock, a cured sample).
fn short_state(c: &tintlab_store::Container) -> &'static str {
    use tintlab_store::{ContainerKind, ContainerState};
    match (c.kind, c.state) {
        (_, ContainerState::Open) | (ContainerKind::CuredSample, ContainerState::Cured) => "",
        (_, ContainerState::Cured) => "cured",
        (_, ContainerState::UsedUp) => "used",
        (_, ContainerState::Discarded) => "gone",
    }
}
