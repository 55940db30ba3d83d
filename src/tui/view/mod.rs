//! Drawing: every screen is a function of the [`App`] state (no I/O, no clocks), so a render
//! is deterministic and snapshot-testable. The frame: tab bar, the screen, a status line; the
//! help overlay on top; a plain message instead when the terminal is below 80x24.

mod bench;
mod big;
mod editor;
mod history;
mod inventory;
mod measurements;
mod other;
mod pigments;
mod plan;
mod today;

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Clear, Paragraph, Tabs, Wrap};
use ratatui::Frame;

use super::action::{Action, Screen};
use super::app::App;

pub const MIN_WIDTH: u16 = 80;
pub const MIN_HEIGHT: u16 = 24;

/// Colours: truecolor when the terminal says so (COLORTERM), else the nearest colours of the
/// xterm 256-colour palette.
#[derive(Debug, Clone, Copy)]
pub struct Theme {
    pub truecolor: bool,
}

/// The xterm 256-colour palette entry nearest to (r, g, b): the 6x6x6 colour cube (levels 0,
/// 95, 135, 175, 215, 255) or the 24-step grey ramp (8 + 10 k), whichever is closer.
pub fn nearest_256(r: u8, g: u8, b: u8) -> Color {
    const LEVELS: [i32; 6] = [0, 95, 135, 175, 215, 255];
    let near = |v: u8| {
        (0..6)
            .min_by_key(|i| (LEVELS[*i] - v as i32).abs())
            .unwrap_or(0)
    };
    let (ri, gi, bi) = (near(r), near(g), near(b));
    let d2 = |x: [i32; 3]| {
        (x[0] - r as i32).pow(2) + (x[1] - g as i32).pow(2) + (x[2] - b as i32).pow(2)
    };
    let cube = d2([LEVELS[ri], LEVELS[gi], LEVELS[bi]]);
    let mean = (r as f64 + g as f64 + b as f64) / 3.0;
    let k = ((mean - 8.0) / 10.0).round().clamp(0.0, 23.0) as i32;
    let grey = 8 + 10 * k;
    if d2([grey; 3]) < cube {
        Color::Indexed(232 + k as u8)
    } else {
        Color::Indexed(16 + 36 * ri as u8 + 6 * gi as u8 + bi as u8)
    }
}

impl Theme {
    /// (r, g, b) as is on truecolor terminals, else its nearest 256-colour entry.
    pub fn rgb(self, r: u8, g: u8, b: u8) -> Color {
        if self.truecolor {
            Color::Rgb(r, g, b)
        } else {
            nearest_256(r, g, b)
        }
    }
    pub fn good(self) -> Color {
        self.rgb(80, 200, 120)
    }
    pub fn warn(self) -> Color {
        self.rgb(230, 180, 60)
    }
    pub fn bad(self) -> Color {
        self.rgb(230, 80, 70)
    }
    pub fn accent(self) -> Color {
        self.rgb(110, 170, 240)
    }
    pub fn dim(self) -> Style {
        Style::default().fg(Color::DarkGray)
    }
    pub fn selected(self) -> Style {
        Style::default().add_modifier(Modifier::REVERSED)
    }
}

/// Whether the terminal renders 24-bit colour (the COLORTERM convention).
pub fn truecolor_from_env() -> bool {
    std::env::var("COLORTERM").is_ok_and(|v| v == "truecolor" || v == "24bit")
}

pub fn render(f: &mut Frame, app: &App) {
    let area = f.area();
    if area.width < MIN_WIDTH || area.height < MIN_HEIGHT {
        let msg = format!(
            "tintlab needs a terminal of at least {MIN_WIDTH}x{MIN_HEIGHT}; this one is {}x{}.\nEnlarge the window (or reduce the font size). q quits.",
            area.width, area.height
        );
        f.render_widget(Paragraph::new(msg).wrap(Wrap { trim: true }), area);
        return;
    }
    let theme = Theme {
        truecolor: app.truecolor,
    };
    let [tabs, body, status] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Min(1),
        Constraint::Length(1),
    ])
    .areas(area);
    let titles: Vec<Line> = Screen::ALL
        .iter()
        .enumerate()
        .map(|(i, s)| Line::from(format!("{} {}", i + 1, s.tab_title(area.width))))
        .collect();
    f.render_widget(
        Tabs::new(titles)
            .select(app.screen.index())
            .highlight_style(
                Style::default()
                    .fg(theme.accent())
                    .add_modifier(Modifier::BOLD | Modifier::REVERSED),
            )
            .divider("|"),
        tabs,
    );
    match app.screen {
        Screen::Today => today::render(f, body, app, theme),
        Screen::Inventory => inventory::render(f, body, app, theme),
        Screen::Measurements => measurements::render(f, body, app, theme),
        Screen::Pigments => pigments::render(f, body, app, theme),
        Screen::Targets => other::targets(f, body, app, theme),
        Screen::Editor => editor::render(f, body, app, theme),
        Screen::Plan => plan::render(f, body, app, theme),
        Screen::Bench => bench::render(f, body, app, theme),
    }
    render_status(f, status, app, theme);
    if app.help {
        render_help(f, area, app);
    }
}

fn render_status(f: &mut Frame, area: Rect, app: &App, theme: Theme) {
    let hints = " ? help  Tab/1-8 screens  q quit ";
    let [left, right] = Layout::horizontal([
        Constraint::Min(10),
        Constraint::Length(hints.chars().count() as u16),
    ])
    .areas(area);
    let mut spans = vec![];
    if let Some(t) = &app.task {
        spans.push(Span::styled(
            format!(
                " working: {} ({}, {:.1} s, x cancels) ",
                t.name,
                t.count_text(),
                t.elapsed_s
            ),
            Style::default().fg(theme.warn()),
        ));
    }
    if let Some(job) = &app.job {
        spans.push(Span::styled(
            format!(
                " working: {} ({:.0} s, x cancels) ",
                job.name, job.elapsed_s
            ),
            Style::default().fg(theme.warn()),
        ));
    }
    if let Some(m) = &app.message {
        spans.push(Span::raw(format!(" {m} ")));
    }
    if spans.is_empty() {
        spans.push(Span::styled(format!(" lab: {} ", app.lab.db), theme.dim()));
    }
    f.render_widget(Paragraph::new(Line::from(spans)), left);
    f.render_widget(Paragraph::new(hints).style(theme.dim()), right);
}

/// The keys of the current screen: (action, what it does).
pub fn screen_keys(screen: Screen) -> Vec<(Action, &'static str)> {
    let mut keys = match screen {
        Screen::Today => vec![],
        Screen::Inventory => vec![
            (Action::Up, "previous container"),
            (Action::Down, "next container"),
            (
                Action::Search,
                "search (label, kind, location, material); Enter keeps, Esc clears",
            ),
        ],
        Screen::Measurements => vec![
            (Action::Up, "previous measurement"),
            (Action::Down, "next measurement"),
            (Action::Left, "previous band"),
            (Action::Right, "next band"),
            (Action::FitStartLeft, "fit range start one point left"),
            (Action::FitStartRight, "fit range start one point right"),
            (Action::FitEndLeft, "fit range end one point left"),
            (Action::FitEndRight, "fit range end one point right"),
            (Action::Fit, "fit the model over the (moved) fit range"),
            (
                Action::ImportFile,
                "import a capture folder, capture.toml, profile .csv or .json",
            ),
            (
                Action::SaveResult,
                "store the import (as a target or on a sample)",
            ),
            (Action::CancelJob, "cancel the running import or fit"),
            (Action::Back, "close the prompt"),
        ],
        Screen::Pigments => vec![
            (Action::Up, "previous database sample"),
            (Action::Down, "next database sample"),
            (
                Action::Fit,
                "refit the pigment set from the dilution database",
            ),
            (Action::CancelJob, "cancel the running refit"),
            (Action::SaveResult, "store the refitted set and use it"),
            (Action::Back, "discard the refitted set"),
        ],
        Screen::Targets => vec![
            (Action::Up, "previous target"),
            (Action::Down, "next target"),
            (
                Action::ComputeRecipe,
                "compute a recipe (global method, runs in the background)",
            ),
            (Action::CancelJob, "cancel the running computation"),
            (
                Action::SaveResult,
                "store the computed recipe in the lab (named after the target, versioned)",
            ),
        ],
        Screen::Editor => editor::keys(),
        Screen::Plan => crate::tui::plan::keys(),
        Screen::Bench => vec![
            (Action::Tare, "tare the balance"),
            (Action::SimPour, "simulated balance: pour the target amount"),
            (
                Action::Confirm,
                "record the reading (stable, inside tolerance)",
            ),
            (
                Action::ConfirmOverride,
                "record it although outside tolerance (flagged)",
            ),
            (
                Action::AcceptProposal,
                "stuck step: take the re-optimised remaining amounts",
            ),
            (
                Action::DeclineProposal,
                "stuck step: decline, go on with the best rescaling",
            ),
        ],
    };
    keys.extend([
        (Action::NextScreen, "next screen"),
        (Action::ToggleHelp, "this help"),
        (Action::Reload, "reload the lab database"),
        (Action::Quit, "quit"),
    ]);
    keys
}

fn render_help(f: &mut Frame, area: Rect, app: &App) {
    let keys = screen_keys(app.screen);
    let mut lines = vec![
        Line::from(format!(
            "Keys on {} (1-8 jump to a screen)",
            app.screen.title()
        ))
        .style(Style::default().add_modifier(Modifier::BOLD)),
        Line::from(""),
    ];
    for (action, what) in keys {
        let names = app.keymap.keys_for(&action).join(" ");
        lines.push(Line::from(format!("{names:>14}  {what}")));
    }
    lines.push(Line::from(""));
    lines.push(Line::from(
        "Rebind keys in keys.toml in the data directory (or TINTLAB_KEYS). Esc or ? closes.",
    ));
    let h = (lines.len() as u16 + 2).min(area.height);
    // As wide as its longest line (keys and descriptions are never cut on a wide terminal).
    let widest = lines.iter().map(|l| l.width()).max().unwrap_or(0) as u16;
    let w = (widest + 2).max(84).min(area.width);
    let r = Rect {
        x: area.x + (area.width - w) / 2,
        y: area.y + (area.height - h) / 2,
        width: w,
        height: h,
    };
    f.render_widget(Clear, r);
    f.render_widget(
        Paragraph::new(lines).block(Block::default().borders(Borders::ALL).title(" Help ")),
        r,
    );
}

/// The targets list on the left of the Measurements and Targets screens, with the selected row
/// highlighted. Returns the area to its right for the details.
pub fn target_list(
    f: &mut ratatui::Frame,
    area: ratatui::layout::Rect,
    app: &crate::tui::app::App,
    selected: usize,
    title: &str,
    theme: Theme,
) -> ratatui::layout::Rect {
    use ratatui::layout::{Constraint, Layout};
    use ratatui::widgets::{List, ListItem, ListState};
    let [left, right] =
        Layout::horizontal([Constraint::Length(38), Constraint::Min(30)]).areas(area);
    let items: Vec<ListItem> = app
        .lab
        .targets
        .iter()
        .map(|m| ListItem::new(m.name.clone()))
        .collect();
    let mut state = ListState::default().with_selected((!items.is_empty()).then_some(selected));
    f.render_stateful_widget(
        List::new(items)
            .block(panel(title))
            .highlight_style(theme.selected()),
        left,
        &mut state,
    );
    right
}

/// A bordered block with a title.
pub fn panel<'a>(title: impl AsRef<str>) -> Block<'a> {
    Block::default()
        .borders(Borders::ALL)
        .title(format!(" {} ", title.as_ref()))
}

/// Percent with enough digits for tiny pigment fractions.
pub fn percent(fraction: f64) -> String {
    let p = fraction * 100.0;
    if p == 0.0 {
        "0 %".into()
    } else if p.abs() >= 1.0 {
        format!("{p:.2} %")
    } else if p.abs() >= 0.01 {
        format!("{p:.4} %")
    } else {
        format!("{p:.2e} %")
    }
}
