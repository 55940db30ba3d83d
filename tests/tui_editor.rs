//! The Editor screen driven through the app's action layer on a seeded demo lab: the recipe's
//! colour against an independent evaluation of the colour pipeline, the previews drawn in
//! half-block cells with the preview's own colours, apply a variation -> name it -> stored in
//! the lab with the variation's fractions -> the editor moves to it and predicts the
//! variation's colour for it -> undo goes back; name clashes and out-of-gamut variations are
//! refused with a message; snapshots of the screen.

use std::time::Duration;

use ratatui::style::Color;
use tintlab::tui::editor::{self, current_data, current_recipe};
use tintlab::tui::{Action, Screen, Session};
use tintlab_edit::tintlab_color::{delta_e2000, ColorPipeline, Illuminant, Observer};
use tintlab_edit::Appearance;
use tintlab_model::Recipe;

const WAIT: Duration = Duration::from_secs(60);

mod support;
use support::cli::data_dir;
use support::tui::{demo_session, pin, render, terminal, type_text};

/// The demo lab (1000 photons per band, seed 5) opened today, times pinned.
fn session(dir: &tempfile::TempDir, truecolor: bool) -> Session {
    let (mut s, _) = demo_session(dir, 1000, 5, truecolor, chrono::Local::now().date_naive());
    pin(&mut s);
    s
}

/// Wait until the selected recipe's variations are in.
fn computed(s: &mut Session) {
    let end = std::time::Instant::now() + WAIT;
    while current_data(&s.app).is_none() {
        assert!(
            std::time::Instant::now() < end,
            "no variations after {WAIT:?}"
        );
        editor::poll(s, Some(Duration::from_millis(200)));
    }
}

/// The colour the screen shows is the colour pipeline's for that recipe, computed here again
/// without the editor; the lit half of the current preview is that colour.
#[test]
fn shows_the_recipes_colour_and_previews() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = session(&dir, true);
    s.dispatch(Action::Goto(Screen::Editor));
    s.dispatch(Action::Down);
    computed(&mut s);
    let recipe = current_recipe(&s.app).unwrap().clone();
    let d = current_data(&s.app).unwrap().result.clone().unwrap();
    let set = s.app.lab.pigment_set_in_use().unwrap().clone();
    let model = tintlab_fit::forward::default_model(&data_dir()).unwrap();
    let pipe = ColorPipeline::with_defaults(Illuminant::D65, Observer::Cie1931TwoDegree).unwrap();
    let app = Appearance::new(&set, model.as_ref(), &pipe, recipe.thickness_mm).unwrap();
    let c = app.color(&app.fraction_vector(&recipe).unwrap()).unwrap();
    assert!(
        delta_e2000(c.lab, d.lab) < 1e-9,
        "{:?} vs {:?}",
        c.lab,
        d.lab
    );
    assert_eq!(d.variations.len(), 12);
    let labels: Vec<&str> = d.variations.iter().map(|v| v.label.as_str()).collect();
    assert_eq!(
        labels,
        ["L+", "L-", "a+", "a-", "b+", "b-", "T+", "T-", "S+", "S-", "R+", "R-"]
    );
    for v in &d.variations[..6] {
        if v.reachable() {
            let de = v.delta_e2000.unwrap();
            assert!(de > 0.3 && de < 6.0, "{} dE00 {de}", v.label);
            assert!(v.preview.is_some());
        }
    }
    for v in &d.variations[6..] {
        if v.reachable() {
            assert!(v.delta_e2000.unwrap() <= 0.5, "{}", v.label);
        }
    }
    // The previews in the terminal: find the first half-block cell; its upper pixel is the lit
    // colour, and the column's last cell is darker (the shadow).
    let t = terminal(&s, 120, 40);
    let buf = t.backend().buffer();
    let mut first = None;
    for y in 0..40 {
        for x in 0..120 {
            if buf[(x, y)].symbol() == "\u{2580}" {
                first = Some((x, y));
                break;
            }
        }
        if first.is_some() {
            break;
        }
    }
    let (x, y) = first.expect("no half-block preview drawn");
    let lit = d.preview.rows[0];
    assert_eq!(buf[(x, y)].fg, Color::Rgb(lit[0], lit[1], lit[2]));
    let mut last = y;
    while last + 1 < 40 && buf[(x, last + 1)].symbol() == "\u{2580}" {
        last += 1;
    }
    assert!(last > y + 4, "preview only {} rows", last - y + 1);
    let Color::Rgb(r, g, b) = buf[(x, last)].bg else {
        panic!("not truecolor")
    };
    assert!(
        (r as u32 + g as u32 + b as u32) < (lit[0] as u32 + lit[1] as u32 + lit[2] as u32) / 2,
        "shadow ({r},{g},{b}) not darker than lit {lit:?}"
    );
    // Without truecolor the same screen degrades to the 256-colour palette.
    s.app.truecolor = false;
    let t = terminal(&s, 120, 40);
    assert!(matches!(t.backend().buffer()[(x, y)].fg, Color::Indexed(_)));
}

#[test]
fn apply_a_variation_store_it_and_undo() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("demo.sqlite");
    let mut s = session(&dir, false);
    s.dispatch(Action::Goto(Screen::Editor));
    computed(&mut s);
    let start = current_recipe(&s.app).unwrap().clone();
    let n_recipes = s.app.lab.recipes.len();
    insta::assert_snapshot!("editor_computed", render(&s, 120, 40));
    insta::assert_snapshot!("editor_computed_80x24", render(&s, 80, 24));

    // Choose a reachable colour variation: a+ is the third.
    s.dispatch(Action::Right);
    s.dispatch(Action::Right);
    assert_eq!(s.app.editor.variation, 2);
    let data = current_data(&s.app).unwrap().result.clone().unwrap();
    let var = data.variations[2].clone();
    assert!(var.reachable(), "a+ of {} is not reachable", start.name);

    // Enter opens the name prompt with a suggested name; keys now type, 'q' does not quit.
    s.dispatch(Action::Select);
    assert!(editor::typing(&s.app));
    assert_eq!(
        s.app.editor.prompt.as_deref(),
        Some(format!("{} a+", start.name).as_str())
    );
    for _ in 0..3 {
        s.dispatch(Action::Backspace);
    }
    type_text(&mut s, " redder q");
    assert!(!s.app.quit);
    insta::assert_snapshot!("editor_prompt", render(&s, 120, 40));
    // A name the lab already has is refused, nothing stored.
    let taken = s.app.lab.recipes[1].name.clone();
    s.app.editor.prompt = Some(taken.clone());
    s.dispatch(Action::Select);
    assert!(s.app.message.as_deref().unwrap().contains("already has"));
    assert_eq!(s.app.lab.recipes.len(), n_recipes);
    let new_name = format!("{} redder", start.name);
    s.app.editor.prompt = Some(new_name.clone());
    s.dispatch(Action::Select);
    assert!(!editor::typing(&s.app));
    assert_eq!(
        s.app.lab.recipes.len(),
        n_recipes + 1,
        "{:?}",
        s.app.message
    );

    // Stored in the lab database with the variation's fractions (zeros left out).
    let stored = tintlab_store::Store::open(&db)
        .unwrap()
        .recipe(&new_name)
        .unwrap();
    let stored: Recipe = serde_json::from_value(stored).unwrap();
    assert_eq!(stored.thickness_mm, start.thickness_mm);
    for (k, v) in &var.fractions {
        match stored.fractions.get(k) {
            Some(x) => assert_eq!(x, v),
            None => assert_eq!(*v, 0.0, "{k} dropped"),
        }
    }
    // The editor is on the new recipe and, computed afresh, predicts the variation's colour.
    assert_eq!(current_recipe(&s.app).unwrap().name, new_name);
    computed(&mut s);
    let now = current_data(&s.app).unwrap().result.clone().unwrap();
    let de = delta_e2000(now.lab, var.lab.unwrap());
    assert!(
        de < 1e-9,
        "new recipe's colour is {de} dE00 from the variation's"
    );
    assert!(delta_e2000(now.lab, data.lab) > 0.5);

    // Undo goes back to where the variation came from; the new recipe stays in the lab.
    s.dispatch(Action::Undo);
    assert_eq!(current_recipe(&s.app).unwrap().name, start.name);
    assert!(s
        .app
        .message
        .as_deref()
        .unwrap()
        .contains("stays in the lab"));
    s.dispatch(Action::Undo);
    assert!(s
        .app
        .message
        .as_deref()
        .unwrap()
        .contains("nothing to undo"));
    assert_eq!(s.app.lab.recipes.len(), n_recipes + 1);
}

/// An unreachable variation is blacked out and cannot be applied; Esc cancels a prompt.
#[test]
fn out_of_gamut_variations_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = session(&dir, false);
    s.dispatch(Action::Goto(Screen::Editor));
    let mut found = false;
    for _ in 0..s.app.lab.recipes.len() {
        computed(&mut s);
        let d = current_data(&s.app).unwrap().result.clone().unwrap();
        if let Some(i) = d.variations.iter().position(|v| !v.reachable()) {
            s.app.editor.variation = i;
            s.dispatch(Action::Select);
            assert!(!editor::typing(&s.app));
            let m = s.app.message.clone().unwrap();
            assert!(m.contains("outside the pigments' gamut"), "{m}");
            assert!(render(&s, 120, 40).contains("out of gamut"));
            found = true;
            break;
        }
        s.dispatch(Action::Down);
    }
    assert!(
        found,
        "no recipe of the demo lab has an unreachable variation"
    );
    // Esc on the prompt stores nothing.
    let n = s.app.lab.recipes.len();
    let d = current_data(&s.app).unwrap().result.clone().unwrap();
    s.app.editor.variation = d.variations.iter().position(|v| v.reachable()).unwrap();
    s.dispatch(Action::Select);
    assert!(editor::typing(&s.app));
    s.dispatch(Action::Back);
    assert!(!editor::typing(&s.app));
    assert_eq!(s.app.lab.recipes.len(), n);
}

#[test]
fn help_lists_the_editor_keys() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = session(&dir, false);
    s.dispatch(Action::Goto(Screen::Editor));
    s.dispatch(Action::ToggleHelp);
    let text = render(&s, 120, 40);
    assert!(text.contains("apply the chosen variation"), "{text}");
    assert!(text.contains("back to the recipe the last variation came from"));
}
