//! The Measurements and Pigments screens driven through the app's action layer on a seeded demo
//! lab: import -> plot -> fit -> store (the fit checked against the truth of a model-made
//! measurement), bad files answered with a message, the fit range moved with the keys, the
//! quality of the set in use, refit -> new set stored and in use (the refit's own per-sample
//! distances checked against an independent evaluation, its coefficients against the truth the
//! database was simulated from), cancel, and snapshots of these screens' states.

use std::path::{Path, PathBuf};
use std::time::Duration;

use ratatui::backend::TestBackend;
use ratatui::Terminal;
use tintlab::demo;
use tintlab::tui::measurements::Origin;
use tintlab::tui::task::{Progress, TaskView};
use tintlab::tui::{view, Action, Screen, Session};
use tintlab_fit::forward::SlabBand;
use tintlab_model::{PigmentSet, BANDS};

const WAIT: Duration = Duration::from_secs(120);

mod support;
use support::cli::data_dir;
use support::tui::{demo_session, pin, type_text};

/// The demo lab (1000 photons per band, seed 3) opened today, times pinned.
fn session(dir: &tempfile::TempDir) -> (Session, PathBuf) {
    let (mut s, db) = demo_session(dir, 1000, 3, false, chrono::Local::now().date_naive());
    pin(&mut s);
    (s, db)
}

fn render(s: &Session) -> String {
    support::tui::render(s, 120, 40)
}

/// The frame with the temporary directory's random name masked (same width).
fn masked(text: &str, dir: &tempfile::TempDir) -> String {
    let p = dir.path().display().to_string();
    text.replace(&p, &format!("{:<w$}", "/tmp/<dir>", w = p.chars().count()))
}

/// Import `path` through the prompt and wait for the worker.
fn import(s: &mut Session, path: &Path) {
    s.dispatch(Action::Goto(Screen::Measurements));
    assert!(s.wait_lab(WAIT));
    s.dispatch(Action::ImportFile);
    assert!(tintlab::tui::labwork::typing(&s.app));
    type_text(s, &path.display().to_string());
    s.dispatch(Action::Select);
    assert!(s.wait_lab(WAIT), "the import did not finish");
}

/// Truth of the model-made measurement: per band (albedo, sigma_t 1/mm), 15 mm thick.
const TRUTH: [(f64, f64); 5] = [
    (0.995, 2.0),
    (0.99, 2.5),
    (0.98, 3.0),
    (0.97, 2.0),
    (0.95, 1.5),
];

/// The noise-free measurement of the TRUTH slabs (15 mm) made by `model`.
fn puck(
    name: &str,
    model: &dyn tintlab_fit::forward::ForwardModel,
) -> tintlab_measure::Measurement {
    let slabs: Vec<SlabBand> = TRUTH
        .iter()
        .map(|(a, st)| SlabBand {
            albedo: *a,
            sigma_t_per_mm: *st,
            thickness_mm: Some(15.0),
            eta: 1.41,
        })
        .collect();
    let spec = tintlab_fit::synth::MeasureSpec {
        reflectance_noise_rel: 0.0,
        profile_noise_rel: 0.0,
        r_max_mm: 20.0,
        ..Default::default()
    };
    tintlab_fit::synth::measure_by_model(name, &slabs, model, &spec).unwrap()
}

fn model_measurement(dir: &Path) -> PathBuf {
    let model = tintlab_fit::forward::default_model(&data_dir()).unwrap();
    let m = puck("model-made puck", model.as_ref());
    let path = dir.join("puck.json");
    m.write(&path).unwrap();
    path
}

/// The import fits with the profile source the measurement records: a puck "measured" with a
/// pencil beam and saying so is fitted exactly (noise-free, same model), where the device's 1 mm
/// fibre would not fit it exactly.
#[test]
fn import_fits_with_the_recorded_fibre() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, _db) = session(&dir);
    let pencil = tintlab_fit::forward::default_model_with_fibre(&data_dir(), 0.0).unwrap();
    let mut m = puck("pencil puck", pencil.as_ref());
    m.provenance.fibre_diameter_mm = Some(0.0);
    let path = dir.path().join("pencil.json");
    m.write(&path).unwrap();
    import(&mut s, &path);
    let fit = &s.app.meas.fits["import"];
    let fibre = tintlab_fit::forward::default_model(&data_dir()).unwrap();
    for (b, band) in BANDS.iter().enumerate() {
        let f = fit.bands[band].as_ref().expect("band fitted");
        let (a, st) = TRUTH[b];
        assert!(
            (f.fit.albedo - a).abs() < 1e-6 && (f.fit.sigma_t_per_mm / st - 1.0).abs() < 1e-4,
            "{band}: albedo {} sigma_t {} vs ({a}, {st})",
            f.fit.albedo,
            f.fit.sigma_t_per_mm
        );
        // The control: the same measurement seen through the 1 mm fibre is not fitted exactly.
        let bm = m.band(*band);
        let with_fibre = tintlab_fit::sample_fit::fit_band(
            fibre.as_ref(),
            bm,
            m.reflectance_convention,
            Some(15.0),
            1.41,
            tintlab_fit::distance::ReflectanceWeighting::default(),
        );
        let g = with_fibre.expect("the 1 mm fibre fit runs");
        assert!(
            g.residual > 100.0 * f.fit.residual.max(1e-12),
            "{band}: the 1 mm fibre fits a pencil-beam profile as well ({} vs {})",
            g.residual,
            f.fit.residual
        );
    }
}

#[test]
fn import_plot_fit_and_store_as_target() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, db) = session(&dir);
    let path = model_measurement(dir.path());
    import(&mut s, &path);
    let imported = s.app.meas.imported.as_ref().expect("imported");
    assert_eq!(imported.measurement.name, "model-made puck");
    assert_eq!(imported.kind, "measurement");
    assert_eq!(s.app.meas_selected, 0, "the import is selected");
    // The fit recovers the parameters the measurement was made with (noise-free, same model).
    let fit = &s.app.meas.fits["import"];
    for (b, band) in BANDS.iter().enumerate() {
        let f = fit.bands[band].as_ref().expect("band fitted");
        let (a, st) = TRUTH[b];
        assert!(
            (f.fit.albedo - a).abs() < 2e-4,
            "{band}: albedo {} vs {a}",
            f.fit.albedo
        );
        assert!(
            (f.fit.sigma_t_per_mm / st - 1.0).abs() < 0.02,
            "{band}: sigma_t {} vs {st}",
            f.fit.sigma_t_per_mm
        );
        // The plotted model curve is the prediction scaled onto the measurement: noise-free,
        // they agree inside the fit range.
        let bm = imported.measurement.band(*band);
        for ((r, v), mv) in f.curve.iter().zip(&bm.profile.value) {
            if *r >= f.r0_mm && *r <= f.r1_mm {
                assert!(
                    (v / mv - 1.0).abs() < 0.03,
                    "{band} r {r}: model {v} vs {mv}"
                );
            }
        }
    }
    let text = render(&s);
    assert!(text.contains("new: model-made puck (not stored)"), "{text}");
    assert!(text.contains("model fit"), "{text}");
    insta::assert_snapshot!("measurements_imported_and_fitted", masked(&text, &dir));

    // Store it as a target: Enter alone takes the measurement's name.
    s.dispatch(Action::SaveResult);
    insta::assert_snapshot!("measurements_store_prompt", masked(&render(&s), &dir));
    s.dispatch(Action::Select);
    assert!(s.app.meas.imported.is_none());
    assert!(s
        .app
        .lab
        .targets
        .iter()
        .any(|t| t.name == "model-made puck"));
    let store = tintlab_store::Store::open(&db).unwrap();
    assert!(store.target("model-made puck").is_ok());
    // The stored entry is selected and keeps its fit.
    let key = tintlab::tui::labwork::selected_key(&s.app).unwrap();
    assert_eq!(key, "target:model-made puck");
    assert!(s.app.meas.fits.contains_key(&key));

    // Importing it again and storing it under the same name is refused, nothing is overwritten.
    import(&mut s, &path);
    s.dispatch(Action::SaveResult);
    s.dispatch(Action::Select);
    let msg = s.app.message.clone().unwrap_or_default();
    assert!(
        msg.contains("exists already") && msg.contains("NOT stored"),
        "{msg}"
    );
    assert!(
        s.app.meas.prompt.is_some(),
        "the prompt stays open for another answer"
    );
    type_text(&mut s, "target puck, second");
    s.dispatch(Action::Select);
    assert!(s.app.lab.targets.iter().any(|t| t.name == "puck, second"));
}

#[test]
fn import_onto_a_sample_and_csv_profiles() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, db) = session(&dir);
    import(&mut s, &data_dir().join("examples/profile.csv"));
    let kind = s.app.meas.imported.as_ref().map(|i| i.kind.clone());
    assert_eq!(
        kind.as_deref(),
        Some("csv"),
        "{:?}",
        s.app.meas.import_error
    );
    let label = demo::dilution::sample_label("white-0.0500%");
    let before = tintlab_store::Store::open(&db)
        .unwrap()
        .measurements_in_set("white")
        .unwrap()
        .len();
    s.dispatch(Action::SaveResult);
    type_text(&mut s, &label);
    s.dispatch(Action::Select);
    assert!(
        s.app
            .message
            .as_deref()
            .unwrap_or("")
            .contains("stored on the sample"),
        "{:?}",
        s.app.message
    );
    let after = tintlab_store::Store::open(&db)
        .unwrap()
        .measurements_in_set("white")
        .unwrap()
        .len();
    assert_eq!(after, before + 1);
    // Not a sample: refused with the reason.
    import(&mut s, &data_dir().join("examples/profile.csv"));
    s.dispatch(Action::SaveResult);
    type_text(&mut s, "MB-white");
    s.dispatch(Action::Select);
    let msg = s.app.message.clone().unwrap_or_default();
    assert!(
        msg.contains("master_batch") && msg.contains("cured samples"),
        "{msg}"
    );
}

#[test]
fn bad_files_get_a_message_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, _) = session(&dir);
    let garbage = dir.path().join("garbage.json");
    std::fs::write(&garbage, "{ this is not json").unwrap();
    let text_file = dir.path().join("notes.txt");
    std::fs::write(&text_file, "hello").unwrap();
    let bad_csv = dir.path().join("bad.csv");
    std::fs::write(&bad_csv, "r_mm,blue\n1,2,3\nx,y\n").unwrap();
    for (path, expect) in [
        (dir.path().join("missing.json"), "does not exist"),
        (garbage.clone(), "garbage.json"),
        (text_file, "is not something tintlab imports"),
        (bad_csv, "bad.csv"),
    ] {
        import(&mut s, &path);
        let err = s.app.meas.import_error.clone().unwrap_or_default();
        assert!(err.contains(expect), "{}: {err}", path.display());
        assert!(s.app.meas.imported.is_none());
        let text = render(&s);
        assert!(text.contains("Import failed"), "{text}");
    }
    import(&mut s, &garbage);
    insta::assert_snapshot!("measurements_import_error", masked(&render(&s), &dir));
    // An empty path keeps the prompt open with a hint.
    s.dispatch(Action::ImportFile);
    s.dispatch(Action::Select);
    assert!(s.app.meas.prompt.is_some());
    assert!(s
        .app
        .message
        .as_deref()
        .unwrap_or("")
        .contains("type the path"));
    s.dispatch(Action::Back);
    assert!(s.app.meas.prompt.is_none());
}

#[test]
fn fit_range_keys_move_the_range_the_fit_uses() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, _) = session(&dir);
    s.dispatch(Action::Goto(Screen::Measurements));
    s.pump();
    assert!(s.wait_lab(WAIT));
    let key = tintlab::tui::labwork::selected_key(&s.app).unwrap();
    let auto = s.app.meas.fits[&key].bands[&BANDS[0]].clone().unwrap();
    for _ in 0..3 {
        s.dispatch(Action::FitStartRight);
    }
    s.dispatch(Action::FitEndLeft);
    let entries = tintlab::tui::measurements::entries(&s.app);
    let r = entries[s.app.meas_selected]
        .measurement
        .band(BANDS[0])
        .profile
        .r_mm
        .clone();
    let i0 = r
        .iter()
        .position(|x| (*x - auto.r0_mm).abs() < 1e-9)
        .unwrap();
    let i1 = r
        .iter()
        .position(|x| (*x - auto.r1_mm).abs() < 1e-9)
        .unwrap();
    let text = render(&s);
    assert!(text.contains("f refits"), "{text}");
    s.dispatch(Action::Fit);
    assert!(s.wait_lab(WAIT));
    let moved = s.app.meas.fits[&key].bands[&BANDS[0]].clone().unwrap();
    assert!(
        (moved.r0_mm - r[i0 + 3]).abs() < 1e-9,
        "{} vs {}",
        moved.r0_mm,
        r[i0 + 3]
    );
    assert!((moved.r1_mm - r[i1 - 1]).abs() < 1e-9);
    insta::assert_snapshot!("measurements_fit_range_moved", render(&s));
    // Sample measurements are listed too.
    let n_samples = tintlab::tui::measurements::entries(&s.app)
        .iter()
        .filter(|e| matches!(e.origin, Origin::Sample { .. }))
        .count();
    assert_eq!(n_samples, 31);
}

fn truth() -> PigmentSet {
    PigmentSet::read(&data_dir().join("pigments/papas2013-table1.json")).unwrap()
}

#[test]
fn refit_then_store_makes_the_new_set_the_one_in_use() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, db) = session(&dir);
    s.dispatch(Action::Goto(Screen::Pigments));
    s.pump();
    assert!(s.wait_lab(WAIT));
    let in_use = s.app.lab.pigment_set_in_use().unwrap().name.clone();
    let q = s
        .app
        .pig
        .quality_of(&in_use)
        .expect("quality of the set in use")
        .clone();
    assert_eq!(q.rows.len(), 31);
    insta::assert_snapshot!("pigments_quality", render(&s));

    s.dispatch(Action::Fit);
    assert!(s.app.task.is_some());
    assert!(s.wait_lab(WAIT));
    let refit = s.app.pig.refit.clone().expect("a refit");
    // Its per-sample distances, reported by the fit, against an independent evaluation of the
    // refitted set's predictions.
    let model = tintlab_fit::forward::default_model(&data_dir()).unwrap();
    let store = tintlab_store::Store::open(&db).unwrap();
    let database = tintlab::tui::pigments::load_database(&store).unwrap();
    let check = tintlab::tui::pigments::quality(
        model.as_ref(),
        &refit.set,
        &database,
        &Progress::default(),
    )
    .unwrap();
    for (a, b) in refit.quality.rows.iter().zip(&check.rows) {
        assert_eq!(a.name, b.name);
        for k in 0..5 {
            assert!(
                (a.distance[k] - b.distance[k]).abs() <= 1e-9 + 1e-6 * b.distance[k],
                "{} band {k}: {} vs {}",
                a.name,
                a.distance[k],
                b.distance[k]
            );
        }
    }
    // The database was simulated from Table 1: absorption is recovered where it is large enough
    // to be seen (a recovery study on such databases: 0.3-4.7 %).
    let t = truth();
    for (p, c) in &t.pigments {
        for b in 0..5 {
            let (want, got) = (c.sigma_a[b], refit.set.pigments[p].sigma_a[b]);
            if p != "base" && want > 0.5 {
                assert!(
                    (got / want - 1.0).abs() < 0.10,
                    "{p} band {b}: sigma_a {got} vs {want}"
                );
            }
        }
    }
    println!(
        "refit: {} model evaluations, {:.2} s",
        refit.evaluations, refit.quality.seconds
    );
    // Times and evaluation counts vary from run to run: masked, same width.
    let msg = s.app.message.take().unwrap_or_default();
    assert!(msg.starts_with("refit done in"), "{msg}");
    let varying = format!(
        "{:.1} s, {} model evaluations",
        refit.quality.seconds, refit.evaluations
    );
    let text = render(&s).replace(&refit.set.name, "refit <time>").replace(
        &varying,
        &format!("{:<w$}", "<time, evaluations>", w = varying.chars().count()),
    );
    insta::assert_snapshot!("pigments_refit_result", text);

    s.dispatch(Action::SaveResult);
    assert_eq!(s.app.lab.pigment_set_in_use().unwrap().name, refit.set.name);
    assert!(s.app.pig.refit.is_none());
    assert_eq!(s.app.pig.quality.as_ref().unwrap().set_name, refit.set.name);
    let newest = tintlab_store::Store::open(&db)
        .unwrap()
        .choose_pigment_set(None)
        .unwrap();
    assert_eq!(newest.info.name, refit.set.name);
    let stored: PigmentSet = serde_json::from_value(newest.set).unwrap();
    assert_eq!(stored.pigments, refit.set.pigments);
}

#[test]
fn refit_cancel_stops_it_and_stores_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, db) = session(&dir);
    s.dispatch(Action::Goto(Screen::Pigments));
    s.pump();
    assert!(s.wait_lab(WAIT));
    s.dispatch(Action::Fit);
    s.dispatch(Action::CancelJob);
    assert!(s.wait_lab(WAIT));
    assert_eq!(s.app.message.as_deref(), Some("refit cancelled"));
    assert!(s.app.pig.refit.is_none());
    let sets = tintlab_store::Store::open(&db)
        .unwrap()
        .pigment_sets()
        .unwrap();
    assert_eq!(sets.len(), 1);
    // Nothing to store, and Esc without a refit leaves the set alone.
    s.dispatch(Action::SaveResult);
    assert!(s
        .app
        .message
        .as_deref()
        .unwrap_or("")
        .contains("nothing to store"));
}

#[test]
fn refit_progress_renders() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, _) = session(&dir);
    s.dispatch(Action::Goto(Screen::Pigments));
    s.pump();
    assert!(s.wait_lab(WAIT));
    // A frozen progress view (the live one changes every frame).
    s.app.task = Some(TaskView {
        name: "refit of papas2013-table1".into(),
        phase: "refit from 31 samples: individual fits, then eq. 13 per band".into(),
        done: 0,
        total: 0,
        evaluations: 12_000,
        elapsed_s: 0.4,
    });
    let text = render(&s);
    assert!(text.contains("12000 model evaluations"), "{text}");
    insta::assert_snapshot!("pigments_refit_running", text);
}

/// The key event a terminal delivers for a key as the help names it ("q", "ctrl-r", "F1", "esc").
fn key_event(name: &str) -> ratatui::crossterm::event::KeyEvent {
    use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
    let (mods, base) = match name.strip_prefix("ctrl-") {
        Some(b) => (KeyModifiers::CONTROL, b),
        None => (KeyModifiers::NONE, name),
    };
    let code = match base {
        "enter" => KeyCode::Enter,
        "esc" => KeyCode::Esc,
        "tab" => KeyCode::Tab,
        "backtab" => KeyCode::BackTab,
        "up" => KeyCode::Up,
        "down" => KeyCode::Down,
        "left" => KeyCode::Left,
        "right" => KeyCode::Right,
        "backspace" => KeyCode::Backspace,
        f if f.starts_with('F') && f.len() > 1 => KeyCode::F(f[1..].parse().unwrap()),
        c if c.chars().count() == 1 => KeyCode::Char(c.chars().next().unwrap()),
        other => panic!("the help names a key '{other}' no terminal sends"),
    };
    KeyEvent::new(code, mods)
}

#[test]
fn help_lists_the_keys_of_every_screen() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, _) = session(&dir);
    for screen in Screen::ALL {
        s.dispatch(Action::Goto(screen));
        s.dispatch(Action::ToggleHelp);
        let text = render(&s);
        assert!(
            text.contains(&format!("Keys on {}", screen.title())),
            "{text}"
        );
        // Every line inside the help box between its title and its closing hint: "KEYS  what".
        let lines: Vec<Vec<char>> = text.lines().map(|l| l.chars().collect()).collect();
        let top = lines
            .iter()
            .position(|l| l.iter().collect::<String>().contains("┌ Help"))
            .unwrap_or_else(|| panic!("{screen:?}: no help box\n{text}"));
        let left = lines[top].iter().position(|c| *c == '┌').unwrap();
        let right = left + lines[top][left..].iter().position(|c| *c == '┐').unwrap();
        let rows: Vec<String> = lines[top + 1..]
            .iter()
            .map(|l| l[left + 1..right].iter().collect::<String>())
            .skip_while(|l| !l.contains("Keys on"))
            .skip(1)
            .take_while(|l| !l.contains("Rebind keys"))
            .map(|l| l.trim().to_string())
            .filter(|l| !l.is_empty())
            .collect();
        let keys = view::screen_keys(screen);
        assert_eq!(rows.len(), keys.len(), "{screen:?}: help rows\n{text}");
        for ((action, what), row) in keys.iter().zip(&rows) {
            let (shown, described) = row
                .split_once("  ")
                .unwrap_or_else(|| panic!("{screen:?}: help row '{row}' has no description"));
            assert_eq!(described.trim(), *what, "{screen:?}: {action:?}");
            let shown: Vec<&str> = shown.split_whitespace().collect();
            assert!(!shown.is_empty(), "{screen:?}: {action:?} has no key");
            let mut bound = s.app.keymap.keys_for(action);
            bound.sort();
            let mut listed: Vec<String> = shown.iter().map(|k| k.to_string()).collect();
            listed.sort();
            assert_eq!(listed, bound, "{screen:?}: keys shown for '{what}'");
            // Each key shown, pressed as the terminal delivers it, does what the help says.
            for k in shown {
                assert_eq!(
                    s.app.keymap.action(&key_event(k)).as_ref(),
                    Some(action),
                    "{screen:?}: key '{k}' shown for '{what}'"
                );
            }
        }
        s.dispatch(Action::ToggleHelp);
    }
    s.dispatch(Action::Goto(Screen::Pigments));
    s.dispatch(Action::ToggleHelp);
    insta::assert_snapshot!("pigments_help", render(&s));
}

#[test]
fn colours_degrade_to_the_256_colour_palette() {
    use ratatui::style::Color;
    use tintlab::tui::view::nearest_256;
    // Cube corners and the grey ramp.
    assert_eq!(nearest_256(0, 0, 0), Color::Indexed(16));
    assert_eq!(nearest_256(255, 255, 255), Color::Indexed(231));
    assert_eq!(nearest_256(255, 0, 0), Color::Indexed(196));
    assert_eq!(nearest_256(0, 0, 255), Color::Indexed(21));
    assert_eq!(nearest_256(128, 128, 128), Color::Indexed(244));
    // The nearest entry, checked by brute force over the palette's documented RGB values.
    let cube = [0, 95, 135, 175, 215, 255];
    let palette: Vec<(u8, [i32; 3])> = (16u8..=231)
        .map(|i| {
            let k = (i - 16) as usize;
            (i, [cube[k / 36], cube[(k / 6) % 6], cube[k % 6]])
        })
        .chain((232u8..=255).map(|i| (i, [8 + 10 * (i as i32 - 232); 3])))
        .collect();
    for (r, g, b) in [
        (80u8, 200u8, 120u8),
        (230, 180, 60),
        (230, 80, 70),
        (110, 170, 240),
        (20, 21, 19),
        (240, 238, 236),
    ] {
        let d = |c: [i32; 3]| {
            (c[0] - r as i32).pow(2) + (c[1] - g as i32).pow(2) + (c[2] - b as i32).pow(2)
        };
        let best = palette.iter().map(|(_, c)| d(*c)).min().unwrap();
        let Color::Indexed(got) = nearest_256(r, g, b) else {
            panic!()
        };
        let got_d = d(palette.iter().find(|(i, _)| *i == got).unwrap().1);
        assert_eq!(got_d, best, "({r},{g},{b}) -> {got}");
    }
}

mod props {
    use proptest::prelude::*;
    use tintlab::tui::measurements::{fit_indices, parse_store_as, prompt_path, StoreAs};

    proptest! {
        /// Whatever the keys did, the moved fit range stays inside the profile, ordered, and
        /// holds at least three points when the profile has them.
        #[test]
        fn moved_fit_range_is_always_usable(
            n in 0usize..200,
            r0 in -5.0f64..40.0,
            len in 0.0f64..40.0,
            s0 in -500i32..500,
            s1 in -500i32..500,
        ) {
            let r: Vec<f64> = (0..n).map(|i| 0.75 + 0.25 * i as f64).collect();
            let (i0, i1) = fit_indices(&r, r0, r0 + len, (s0, s1));
            if n >= 3 {
                prop_assert!(i0 < i1 && i1 < n && i1 - i0 >= 2, "{i0} {i1} {n}");
            } else if n > 0 {
                prop_assert!(i0 <= i1 && i1 < n);
            }
        }

        /// The store-as prompt: empty or `target` means the measurement's own name, `target X`
        /// the name X, anything else a sample label (trimmed, never empty).
        #[test]
        fn store_as_prompt_never_loses_the_answer(text in "\\PC{0,40}", name in "[a-z ]{1,20}") {
            match parse_store_as(&text, &name) {
                StoreAs::Target(t) => {
                    let tt = text.trim();
                    prop_assert!(tt.is_empty() || tt.eq_ignore_ascii_case("target") || tt.starts_with("target "));
                    if tt.is_empty() || tt.eq_ignore_ascii_case("target") {
                        prop_assert_eq!(t, name);
                    }
                }
                StoreAs::Sample(l) => {
                    prop_assert!(!l.is_empty());
                    prop_assert_eq!(l.as_str(), text.trim());
                }
            }
            // A path prompt never panics; empty input is refused with a hint.
            let p = prompt_path(&text);
            if text.trim().trim_matches(|c| c == '\'' || c == '"').is_empty() {
                prop_assert!(p.is_err());
            }
        }
    }
}

#[test]
fn measurements_and_pigments_at_80x24() {
    let dir = tempfile::tempdir().unwrap();
    let (mut s, _) = session(&dir);
    s.dispatch(Action::Resize(80, 24));
    for screen in [Screen::Measurements, Screen::Pigments] {
        s.dispatch(Action::Goto(screen));
        s.pump();
        assert!(s.wait_lab(WAIT));
        let mut t = Terminal::new(TestBackend::new(80, 24)).unwrap();
        t.draw(|f| view::render(f, &s.app)).unwrap();
        let text = t.backend().to_string();
        assert!(!text.contains("at least 80x24"), "{text}");
        insta::assert_snapshot!(format!("{}_80x24", screen.title().to_lowercase()), text);
    }
}
