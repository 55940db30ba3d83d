//! Running the real `tintlab` binary from a test: the command with a private log file and no
//! lab or data directory inherited from the environment, and the runners that assert success
//! (`ok`, `json`) or failure (`fails`, `fails_with`). The `*_db` forms add `--db LAB`, log next to
//! the lab and name the operator.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The package root (the tests' working directory; shipped data lives under `data/`).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The shipped data directory.
pub fn data_dir() -> PathBuf {
    root().join("data")
}

/// A `tintlab` command run from the package root, logging to a per-process file in the temp
/// directory, with `TINTLAB_DB` and `TINTLAB_DATA` removed so a developer's lab cannot leak in.
pub fn tintlab() -> Command {
    let log = std::env::temp_dir().join(format!("tintlab-test-{}.log", std::process::id()));
    let mut c = Command::new(env!("CARGO_BIN_EXE_tintlab"));
    c.current_dir(root())
        .env("TINTLAB_LOG_FILE", log)
        .env_remove("TINTLAB_DB")
        .env_remove("TINTLAB_DATA");
    c
}

/// Run `tintlab ARGS`.
pub fn run(args: &[&str]) -> Output {
    tintlab().args(args).output().expect("run tintlab")
}

/// Run `tintlab ARGS --db DB` (log next to the lab, operator "tester").
pub fn run_db(db: &Path, args: &[&str]) -> Output {
    tintlab()
        .args(args)
        .arg("--db")
        .arg(db)
        .env("TINTLAB_LOG_FILE", db.with_extension("log"))
        .env("TINTLAB_OPERATOR", "tester")
        .output()
        .expect("run tintlab")
}

/// The stdout of a run that must succeed.
pub fn succeeded(args: &[&str], o: Output) -> String {
    assert!(
        o.status.success(),
        "tintlab {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).expect("stdout is UTF-8")
}

/// The stderr of a run that must fail, cleanly (an error message, no panic).
pub fn failed(args: &[&str], o: Output) -> String {
    assert!(
        !o.status.success(),
        "tintlab {args:?} should fail: {}",
        String::from_utf8_lossy(&o.stdout)
    );
    let err = String::from_utf8(o.stderr).expect("stderr is UTF-8");
    assert!(
        !err.contains("panicked"),
        "tintlab {args:?} panicked: {err}"
    );
    err
}

pub fn ok(args: &[&str]) -> String {
    succeeded(args, run(args))
}

/// One JSON document on stdout.
pub fn json(args: &[&str]) -> serde_json::Value {
    serde_json::from_str(&ok(args)).expect("one JSON document on stdout")
}

/// `simulate database --model-only` from Table 1 into `out` with `levels` per colour set and
/// `extra` options; returns the written database document.
#[allow(dead_code)]
pub fn model_only_database(out: &str, levels: &str, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "simulate",
        "database",
        "--pigments",
        "data/pigments/papas2013-table1.json",
        "--out",
        out,
        "--model-only",
        "--levels",
        levels,
        "--json",
    ];
    args.extend_from_slice(extra);
    json(&args);
    serde_json::from_str(&std::fs::read_to_string(out).expect("the database was written"))
        .expect("the database is JSON")
}

pub fn fails(args: &[&str]) -> String {
    failed(args, run(args))
}

/// Fails with an error containing `needle` and prints no JSON document.
pub fn fails_with(args: &[&str], needle: &str) {
    let o = run(args);
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    let err = failed(args, o);
    assert!(
        err.contains(needle),
        "tintlab {args:?}: {err:?} lacks {needle:?}"
    );
    assert!(!out.contains('{'), "tintlab {args:?} printed JSON: {out}");
}

pub fn ok_db(db: &Path, args: &[&str]) -> String {
    succeeded(args, run_db(db, args))
}

pub fn json_db(db: &Path, args: &[&str]) -> serde_json::Value {
    serde_json::from_str(&ok_db(db, args)).expect("one JSON document on stdout")
}

pub fn fails_db(db: &Path, args: &[&str]) -> String {
    failed(args, run_db(db, args))
}

/// `base` with each `--flag value` pair of `changes` replacing the base's value of that flag,
/// or appended when the base has no such flag: one command line per table row.
pub fn with_options<'a>(base: &[&'a str], changes: &[&'a str]) -> Vec<&'a str> {
    assert!(
        changes.len().is_multiple_of(2),
        "changes come in --flag value pairs: {changes:?}"
    );
    let mut args = base.to_vec();
    for pair in changes.chunks(2) {
        match args.iter().position(|a| *a == pair[0]) {
            Some(i) => args[i + 1] = pair[1],
            None => args.extend(pair),
        }
    }
    args
}
