//! Every screen of the terminal app rendered on ratatui's TestBackend from a seeded demo lab,
//! compared with committed insta snapshots. Times are pinned and the Monte Carlo is seeded, so
//! the renders are deterministic.

use tintlab::tui::action::LiveReading;
use tintlab::tui::{Action, Screen, Session};

mod support;
use support::tui::{demo_session, pin, render};

/// A session on a fresh demo lab (2000 photons per band, seed 7) with pinned times, no balance.
fn session(dir: &tempfile::TempDir) -> Session {
    let (mut s, _) = demo_session(dir, 2000, 7, false, chrono::Local::now().date_naive());
    pin(&mut s);
    s
}

#[test]
fn every_screen_renders() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = session(&dir);
    for screen in Screen::ALL {
        s.dispatch(Action::Goto(screen));
        // Measurements fits the selected measurement and Pigments checks the set in use on a
        // worker when they open: let that finish.
        s.pump();
        assert!(s.wait_lab(std::time::Duration::from_secs(120)));
        let name = format!("screen_{}", screen.title().to_lowercase());
        insta::assert_snapshot!(name, render(&s, 120, 40));
    }
}

#[test]
fn inventory_search_and_lineage() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = session(&dir);
    s.dispatch(Action::Goto(Screen::Inventory));
    s.dispatch(Action::Search);
    for c in "white".chars() {
        s.dispatch(Action::Type(c));
    }
    s.dispatch(Action::Select);
    s.dispatch(Action::Down);
    let text = render(&s, 120, 40);
    // The 1.25 % dilution's lineage goes back through the master batch to the pigment lot.
    assert!(text.contains("D-white-1.25"), "{text}");
    assert!(text.contains("white lot WHITE-0412"), "{text}");
    insta::assert_snapshot!("inventory_search_white", text);
}

#[test]
fn bench_with_a_reading_and_help_overlay() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = session(&dir);
    s.app.balance.name = Some("test balance".into());
    s.dispatch(Action::Goto(Screen::Bench));
    s.dispatch(Action::Tare);
    s.dispatch(Action::Reading(LiveReading {
        grams: 9.98,
        stable: true,
        raw: "S S      9.98 g".into(),
    }));
    insta::assert_snapshot!("bench_inside_tolerance", render(&s, 120, 40));
    s.dispatch(Action::Reading(LiveReading {
        grams: 10.31,
        stable: false,
        raw: "S D     10.31 g".into(),
    }));
    insta::assert_snapshot!("bench_over_pour", render(&s, 120, 40));
    s.dispatch(Action::ToggleHelp);
    insta::assert_snapshot!("bench_help", render(&s, 120, 40));
}

#[test]
fn small_terminal_gets_a_message_and_80x24_works() {
    let dir = tempfile::tempdir().unwrap();
    let s = session(&dir);
    let small = render(&s, 79, 24);
    assert!(small.contains("at least 80x24"), "{small}");
    insta::assert_snapshot!("too_small", small);
    let ok = render(&s, 80, 24);
    assert!(
        ok.contains("Today") && !ok.contains("at least 80x24"),
        "{ok}"
    );
    insta::assert_snapshot!("today_80x24", ok);
}

#[test]
fn mouse_clicks_on_the_tab_bar_hit_the_drawn_tabs() {
    let dir = tempfile::tempdir().unwrap();
    let s = session(&dir);
    for (w, h) in [(120u16, 40u16), (80, 24)] {
        let text = render(&s, w, h);
        let bar: Vec<char> = text
            .lines()
            .next()
            .unwrap()
            .trim_matches('"')
            .chars()
            .collect();
        for screen in Screen::ALL {
            let label: Vec<char> = format!("{} {}", screen.index() + 1, screen.tab_title(w))
                .chars()
                .collect();
            let col = bar
                .windows(label.len())
                .position(|win| win == label.as_slice())
                .unwrap_or_else(|| panic!("{label:?} not in the bar at {w}"));
            assert_eq!(
                tintlab::tui::tab_at(col as u16, w),
                Some(screen),
                "click at column {col}, width {w}"
            );
        }
    }
}
