//! An installed tintlab works away from its source tree: the binary is copied into an empty
//! directory and run with an empty HOME, from an empty working directory, and (when the test
//! runs as root with `unshare`) with the source tree hidden under an empty tmpfs in a private
//! mount namespace. It computes a recipe from a copied pigment set, seeds a demo lab and reports
//! every data file as built in. A second check reads the sources: no non-test code names
//! `env!("CARGO_MANIFEST_DIR")`, the build-time path that would tie the binary to the checkout.

mod support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// An installation: the copied binary, an empty HOME and an empty working directory, with the
/// inputs copied in.
struct Installed {
    _dir: tempfile::TempDir,
    bin: PathBuf,
    home: PathBuf,
    work: PathBuf,
}

fn install() -> Installed {
    let dir = tempfile::tempdir().unwrap();
    let (bin_dir, home, work) = (
        dir.path().join("bin"),
        dir.path().join("home"),
        dir.path().join("work"),
    );
    for d in [&bin_dir, &home, &work] {
        std::fs::create_dir_all(d).unwrap();
    }
    let bin = bin_dir.join("tintlab");
    std::fs::copy(env!("CARGO_BIN_EXE_tintlab"), &bin).unwrap();
    let data = support::cli::data_dir();
    std::fs::copy(
        data.join("pigments/papas2013-table1.json"),
        work.join("pigments.json"),
    )
    .unwrap();
    std::fs::copy(
        data.join("examples/measurement.json"),
        work.join("target.json"),
    )
    .unwrap();
    Installed {
        _dir: dir,
        bin,
        home,
        work,
    }
}

/// Whether a private mount namespace can hide the source tree here (root with `unshare`).
fn can_hide_sources() -> bool {
    Command::new("unshare")
        .args(["-m", "true"])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Run the installed binary with `args`; the source tree hidden when `hide` is set.
fn run(inst: &Installed, hide: bool, args: &[&str]) -> Output {
    let mut c = if hide {
        // Mount an empty tmpfs over the checkout, then run the copy (which lives outside it).
        let root = support::cli::root();
        let mut c = Command::new("unshare");
        c.args([
            "-m",
            "sh",
            "-c",
            r#"mount -t tmpfs none "$1" && shift && exec "$@""#,
            "sh",
        ])
        .arg(&root)
        .arg(&inst.bin);
        c
    } else {
        Command::new(&inst.bin)
    };
    c.args(args)
        .current_dir(&inst.work)
        .env("HOME", &inst.home)
        .env_remove("XDG_DATA_HOME")
        .env_remove("XDG_CONFIG_HOME")
        .env_remove("TINTLAB_DATA")
        .env_remove("TINTLAB_DATA_HOME")
        .env_remove("TINTLAB_DB")
        .env_remove("TINTLAB_LOG_FILE")
        .env_remove("TINTLAB_CONFIG");
    // A copied binary can be "busy" for a moment: another test thread that forked while the
    // copy was open for writing holds it until its child execs. Retry briefly.
    for _ in 0..50 {
        match c.output() {
            Err(e) if e.kind() == std::io::ErrorKind::ExecutableFileBusy => {
                std::thread::sleep(std::time::Duration::from_millis(100))
            }
            other => return other.expect("run the installed tintlab"),
        }
    }
    c.output().expect("run the installed tintlab")
}

fn ok(inst: &Installed, hide: bool, args: &[&str]) -> String {
    let o = run(inst, hide, args);
    assert!(
        o.status.success(),
        "tintlab {args:?} failed:\nstdout: {}\nstderr: {}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

#[test]
fn the_installed_binary_needs_nothing_from_the_source_tree() {
    let inst = install();
    let hide = can_hide_sources();
    if hide {
        // The namespace really hides the checkout: its Cargo.toml is gone inside.
        let o = Command::new("unshare")
            .args([
                "-m",
                "sh",
                "-c",
                r#"mount -t tmpfs none "$1" && test ! -e "$1/Cargo.toml""#,
                "sh",
            ])
            .arg(support::cli::root())
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "the source tree is still visible in the namespace"
        );
    } else {
        eprintln!("note: no private mount namespace here; the source tree stays visible (the source check below still holds)");
    }

    let info: serde_json::Value =
        serde_json::from_str(&ok(&inst, hide, &["info", "--json"])).unwrap();
    let files = info["files"].as_array().unwrap();
    assert!(files.len() >= 5, "{info}");
    for f in files {
        assert_eq!(f["source"]["kind"], "embedded", "{f}");
    }
    // The lab's data directory is under the (empty) HOME, not in the checkout.
    let data_dir = info["data_dir"].as_str().unwrap();
    assert!(
        Path::new(data_dir).starts_with(&inst.home),
        "data dir {data_dir} is not under HOME {}",
        inst.home.display()
    );

    let recipe: serde_json::Value = serde_json::from_str(&ok(
        &inst,
        hide,
        &[
            "recipe",
            "target.json",
            "--pigments",
            "pigments.json",
            "--json",
        ],
    ))
    .unwrap();
    let total: f64 = recipe["fractions"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_f64().unwrap())
        .sum();
    assert!(total > 0.0 && total <= 0.05, "{recipe}");
    assert_eq!(recipe["reflectance_term"], "relative", "{recipe}");

    let lab = inst.work.join("demo.sqlite");
    let seeded: serde_json::Value = serde_json::from_str(&ok(
        &inst,
        hide,
        &["demo", "--seed-only", lab.to_str().unwrap(), "--json"],
    ))
    .unwrap();
    assert!(seeded["materials"].as_u64().unwrap() > 0, "{seeded}");
    assert!(seeded["weighings"].as_u64().unwrap() > 0, "{seeded}");
    assert!(lab.exists());
}

#[test]
fn a_lab_data_directory_replaces_a_built_in_file() {
    let inst = install();
    let lab_data = inst.work.join("lab-data");
    std::fs::create_dir_all(lab_data.join("pigments")).unwrap();
    std::fs::copy(
        inst.work.join("pigments.json"),
        lab_data.join("pigments/papas2013-table1.json"),
    )
    .unwrap();
    let v: serde_json::Value = serde_json::from_str(&ok(
        &inst,
        false,
        &["--data-dir", lab_data.to_str().unwrap(), "info", "--json"],
    ))
    .unwrap();
    let set = v["files"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["name"] == "pigments/papas2013-table1.json")
        .unwrap();
    assert_eq!(set["source"]["kind"], "lab", "{v}");
    assert_eq!(
        set["source"]["path"].as_str().unwrap(),
        lab_data
            .join("pigments/papas2013-table1.json")
            .display()
            .to_string()
    );
}

/// The sources' non-test code (each file up to its `#[cfg(test)]` module) never names the
/// build-time checkout path.
#[test]
fn no_runtime_code_names_the_build_tree() {
    let root = support::cli::root();
    let mut dirs = vec![root.join("src")];
    for e in std::fs::read_dir(root.join("crates")).unwrap() {
        dirs.push(e.unwrap().path().join("src"));
    }
    let mut offenders = Vec::new();
    while let Some(d) = dirs.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries {
            let p = e.unwrap().path();
            if p.is_dir() {
                // `src/bin` holds development tools (stress drivers), not the app.
                if p.file_name().is_some_and(|n| n != "bin") {
                    dirs.push(p);
                }
            } else if p.extension().is_some_and(|x| x == "rs") {
                let text = std::fs::read_to_string(&p).unwrap();
                // Test modules and the tests' `workspace-data` helpers close each file.
                let runtime = text
                    .split("#[cfg(test)]")
                    .next()
                    .unwrap()
                    .split("#[cfg(any(test, feature = \"workspace-data\"))]")
                    .next()
                    .unwrap();
                for (i, line) in runtime.lines().enumerate() {
                    if line.contains("env!(\"CARGO_MANIFEST_DIR\")")
                        && !line.trim_start().starts_with("//")
                    {
                        offenders.push(format!("{}:{}", p.display(), i + 1));
                    }
                }
            }
        }
    }
    assert!(
        offenders.is_empty(),
        "build-tree paths in runtime code: {offenders:?}"
    );
}

/// A missing input file: the cause ("No such file or directory") is said once, not once per
/// error level that wraps it.
#[test]
fn a_missing_file_is_reported_once() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-such-set.json");
    let o = support::cli::run(&[
        "recipe",
        "data/examples/measurement.json",
        "--pigments",
        missing.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no-such-set.json"), "{err}");
    assert_eq!(err.matches("os error 2").count(), 1, "{err}");
}

/// `table build` without --out writes into the working directory, not beside the binary or
/// into the checkout.
#[test]
fn a_table_build_writes_into_the_working_directory() {
    let inst = install();
    let v: serde_json::Value = serde_json::from_str(&ok(
        &inst,
        false,
        &[
            "table",
            "build",
            "--albedo-nodes",
            "5",
            "--tau-nodes",
            "4",
            "--albedo-max",
            "0.99",
            "--target-se",
            "0.05",
            "--json",
        ],
    ))
    .unwrap();
    // The reported path is the command's own: relative ones are relative to its directory.
    let file = inst.work.join(v["file"].as_str().unwrap());
    assert_eq!(
        std::fs::canonicalize(&file).unwrap(),
        std::fs::canonicalize(inst.work.join("reflectance_tables.json")).unwrap(),
        "{v}"
    );
}
