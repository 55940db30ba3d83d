//! The `tintlab balance` commands end to end: `simulate` in a child process, `read`, `tare`,
//! `identify` against it through its pseudo-terminal, with the documented JSON keys.

use std::io::{BufRead, BufReader};
use std::process::{Child, Stdio};
use std::sync::Mutex;

mod support;
use support::cli::{failed, fails, json, run, tintlab};

static PTY: Mutex<()> = Mutex::new(());

struct Sim {
    child: Child,
    path: String,
}

impl Drop for Sim {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn simulate(protocol: &str, dir: &std::path::Path, script: Option<&str>) -> Sim {
    let link = dir.join(format!("{protocol}-port"));
    let mut cmd = tintlab();
    cmd.args([
        "balance",
        "simulate",
        "--protocol",
        protocol,
        "--settle-ms",
        "200",
        "--json",
        "--link",
    ])
    .arg(&link);
    if let Some(s) = script {
        let f = dir.join(format!("{protocol}.script"));
        std::fs::write(&f, s).unwrap();
        cmd.arg("--script").arg(f);
    }
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut out = String::new();
    let mut r = BufReader::new(child.stdout.take().unwrap());
    // The JSON document ends with a closing brace on its own line.
    loop {
        let mut l = String::new();
        if r.read_line(&mut l).unwrap() == 0 {
            break;
        }
        out.push_str(&l);
        if l.trim_end() == "}" {
            break;
        }
    }
    let v: serde_json::Value =
        serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out:?}"));
    assert_eq!(v["protocol"], protocol);
    let path = v["path"].as_str().unwrap().to_string();
    assert_eq!(path, link.to_str().unwrap());
    Sim { child, path }
}

#[test]
fn read_tare_identify_each_protocol_with_auto_detection() {
    let _g = PTY.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    for protocol in ["mt-sics", "sbi", "ohaus", "and"] {
        let sim = simulate(protocol, dir.path(), Some("add 12.34g\n"));
        let v = json(&[
            "balance",
            "read",
            "--port",
            &sim.path,
            "--stable",
            "--window-ms",
            "300",
            "--json",
        ]);
        for key in ["grams", "stable", "balance_stable", "protocol", "raw"] {
            assert!(v.get(key).is_some(), "{protocol}: no {key:?} in {v}");
        }
        assert_eq!(v["protocol"], protocol);
        assert!(
            (v["grams"].as_f64().unwrap() - 12.34).abs() <= 0.011,
            "{protocol}: {v}"
        );
        assert_eq!(v["stable"], true);
        assert_eq!(v["balance_stable"], true);
        json(&[
            "balance",
            "tare",
            "--port",
            &sim.path,
            "--protocol",
            protocol,
            "--json",
        ]);
        let v = json(&[
            "balance",
            "read",
            "--port",
            &sim.path,
            "--protocol",
            protocol,
            "--stable",
            "--window-ms",
            "300",
            "--json",
        ]);
        assert!(
            v["grams"].as_f64().unwrap().abs() <= 0.011,
            "{protocol} after tare: {v}"
        );
        let id = json(&[
            "balance",
            "identify",
            "--port",
            &sim.path,
            "--protocol",
            protocol,
            "--json",
        ]);
        assert_eq!(id["protocol"], protocol);
    }
}

#[test]
fn faults_are_errors_with_a_message() {
    let _g = PTY.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let sim = simulate("mt-sics", dir.path(), Some("add 5g\nunit ct\n"));
    let args = [
        "balance",
        "read",
        "--port",
        &sim.path,
        "--protocol",
        "mt-sics",
        "--json",
    ];
    let out = run(&args);
    let stdout_empty = out.stdout.is_empty();
    let err = failed(&args, out);
    assert!(
        err.contains("\"ct\", not grams") && err.contains("switch"),
        "{err}"
    );
    assert!(stdout_empty, "no weight is printed");

    let err = fails(&[
        "balance",
        "read",
        "--port",
        "/nonexistent/tty",
        "--protocol",
        "sbi",
    ]);
    assert!(err.contains("/nonexistent/tty"), "{err}");
}

#[test]
fn a_bad_script_is_refused_with_its_line_number() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("bad.script");
    std::fs::write(&f, "wait 1s\npour 12g\n").unwrap();
    let err = fails(&[
        "balance",
        "simulate",
        "--protocol",
        "sbi",
        "--script",
        f.to_str().unwrap(),
    ]);
    assert!(err.contains("line 2") && err.contains("pour"), "{err}");
}

#[test]
fn list_prints_json() {
    let v = json(&["balance", "list", "--json"]);
    assert!(v["ports"].is_array());
}
