//! End to end in a real terminal for the Measurements and Pigments screens: `tintlab demo` in
//! tmux, import a Measurement file through the path prompt, store it as a target, refit the
//! pigment set from the demo lab's dilution database, store the refit; then the database is
//! checked (the target is there, the newest pigment set is the refit, whose coefficients are
//! the ones the screen showed). Also: the terminal is given back (the shell prompt returns
//! after q). Needs tmux (`.ci/run` installs it); skipped locally without it, fails under CI.

mod support;
use support::tmux::{tmux_or_skip, Tmux};

/// The "  refit" rows of the Pigments screen's coefficient table: (pigment of the row above,
/// its ten numbers: sigma_s' then sigma_a per band).
fn refit_rows(screen: &str) -> Vec<(String, Vec<f64>)> {
    let mut out = Vec::new();
    let mut pigment = String::new();
    for line in screen.lines() {
        let Some(inner) = line.trim_start().strip_prefix('│') else {
            continue;
        };
        let inner = inner.trim_end().trim_end_matches('│');
        let words: Vec<&str> = inner.split_whitespace().collect();
        match words.first() {
            Some(&"refit") if inner.starts_with("  refit") => out.push((
                pigment.clone(),
                words[1..].iter().filter_map(|w| w.parse().ok()).collect(),
            )),
            Some(w) => pigment = w.to_string(),
            None => {}
        }
    }
    out
}

#[test]
fn import_store_refit_and_store_in_tmux() {
    if !tmux_or_skip() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let demo_db = dir.path().join("demo.sqlite");
    let example =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/examples/measurement.json");
    // After the app exits the shell prints a marker: the terminal came back usable.
    let cmd = format!(
        "TINTLAB_DATA_HOME={home} TINTLAB_DB={home}/real.sqlite {bin} demo --at {demo}; echo APP-EXITED-$?; sleep 5",
        home = dir.path().display(),
        bin = env!("CARGO_BIN_EXE_tintlab"),
        demo = demo_db.display()
    );
    let t = Tmux::start(format!("tintlab-lab-{}", std::process::id()), &cmd);
    t.wait_for("Open plans", 30);

    t.keys(&["3"]);
    t.wait_for("3 targets, 31 samples", 10);
    t.keys(&["i"]);
    t.wait_for("Import: path", 10);
    t.type_text(&example.display().to_string());
    t.keys(&["Enter"]);
    t.wait_for("new: example: white-ish", 30);
    t.wait_for("model fit: albedo", 30);
    t.keys(&["s"]);
    t.wait_for("Store the import as", 10);
    t.keys(&["Enter"]);
    t.wait_for("stored as the target", 10);

    t.keys(&["4"]);
    t.wait_for("samples, mean", 60);
    t.keys(&["f"]);
    let shown = t.wait_for_all(&["(not stored)", "  refit "], 120);
    let shown = refit_rows(&shown);
    assert_eq!(
        shown.len(),
        7,
        "a refit row per pigment and the base:\n{shown:?}"
    );
    t.keys(&["s"]);
    t.wait_for("made it the pigment set in use", 10);
    t.keys(&["q"]);
    t.wait_for("APP-EXITED-0", 10);

    let store = tintlab_store::Store::open(&demo_db).unwrap();
    assert!(store.target("example: white-ish silicone, 10 mm").is_ok());
    let newest = store.choose_pigment_set(None).unwrap();
    assert!(
        newest.info.name.starts_with("refit "),
        "{}",
        newest.info.name
    );
    assert_eq!(store.pigment_sets().unwrap().len(), 2);
    // The stored coefficients are the refit rows the screen showed, to the screen's precision
    // (one decimal from 10 /mm up, three below).
    let stored: tintlab_model::PigmentSet = serde_json::from_value(newest.set.clone()).unwrap();
    for (pigment, values) in &shown {
        let c = &stored.pigments[pigment];
        let want: Vec<f64> = c.sigma_s.iter().chain(&c.sigma_a).copied().collect();
        assert_eq!(values.len(), want.len(), "{pigment}");
        for (k, (s, w)) in values.iter().zip(&want).enumerate() {
            let tol = if w.abs() >= 10.0 { 0.05 } else { 0.0005 } + 1e-9;
            assert!(
                (s - w).abs() <= tol,
                "{pigment} coefficient {k}: the screen showed {s}, the store has {w}"
            );
        }
    }
    assert!(
        !dir.path().join("real.sqlite").exists(),
        "the demo must not create the real lab"
    );
}
