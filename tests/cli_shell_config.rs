//! What a command line user expects around the commands: `tintlab completions SHELL` (bash's
//! completion of `tintlab re<TAB>` checked by running the generated function in bash),
//! `tintlab man`, and the lab's configuration file with flags over it.

mod support;

use support::cli::{json, ok, tintlab};

#[test]
fn bash_completes_tintlab_re_to_the_commands_that_start_so() {
    let script = ok(&["completions", "bash"]);
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("tintlab.bash");
    std::fs::write(&file, script).unwrap();
    // What bash does on `tintlab re<TAB>`: set COMP_* and call the registered function.
    let driver = format!(
        r#"source '{}'
complete -p tintlab >/dev/null || exit 3
fn=$(complete -p tintlab | sed -E 's/.*-F ([^ ]+).*/\1/')
COMP_WORDS=(tintlab re); COMP_CWORD=1; COMP_LINE='tintlab re'; COMP_POINT=${{#COMP_LINE}}
"$fn" tintlab re tintlab
printf '%s\n' "${{COMPREPLY[@]}}""#,
        file.display()
    );
    let o = std::process::Command::new("bash")
        .args(["--norc", "-c", &driver])
        .output()
        .expect("run bash");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let words: Vec<String> = String::from_utf8(o.stdout)
        .unwrap()
        .split_whitespace()
        .map(str::to_string)
        .collect();
    let mut sorted = words.clone();
    sorted.sort();
    assert_eq!(sorted, ["recipe", "replica"], "{words:?}");
}

#[test]
fn the_man_page_is_roff_naming_the_commands() {
    let page = ok(&["man"]);
    assert!(
        page.contains(".TH tintlab"),
        "{}",
        &page[..page.len().min(300)]
    );
    for cmd in ["recipe", "plan", "completions"] {
        assert!(page.contains(cmd), "{cmd} missing from the man page");
    }
}

#[test]
fn a_flag_beats_the_configuration_file_which_beats_the_default() {
    let dir = tempfile::tempdir().unwrap();
    let lab = dir.path().join("lab.sqlite");
    ok(&["demo", "--seed-only", lab.to_str().unwrap()]);
    let config = dir.path().join("config.toml");
    let recipe = |extra: &[&str]| {
        let mut c = tintlab();
        c.args(["recipe", "data/examples/measurement.json", "--db"])
            .arg(&lab)
            .args(["--json"])
            .args(extra)
            .env("TINTLAB_CONFIG", &config);
        c.output().unwrap()
    };
    // The file names a set the lab does not have: the file is read, and its choice refused.
    std::fs::write(&config, "pigment_set = \"no-such-set\"\n").unwrap();
    let o = recipe(&[]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("no-such-set"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // The flag wins over the file.
    let o = recipe(&["--pigment-set", "papas2013-table1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Without the file's key, the built-in default (the lab's newest set) applies.
    std::fs::write(&config, "operator = \"ana\"\n").unwrap();
    let o = recipe(&[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // A key the file may not have is an error naming the file.
    std::fs::write(&config, "pigmentset = \"typo\"\n").unwrap();
    let o = recipe(&[]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("config.toml") && err.contains("pigmentset"),
        "{err}"
    );
}

#[test]
fn info_still_runs_without_a_configuration() {
    let v = json(&["info", "--json"]);
    assert!(v["version"].is_string());
}

/// Stored times are UTC; `stock show` prints them in the local zone (TZ) with its offset.
#[test]
fn stock_show_prints_local_time_with_its_offset() {
    let dir = tempfile::tempdir().unwrap();
    let lab = dir.path().join("lab.sqlite");
    ok(&["demo", "--seed-only", lab.to_str().unwrap()]);
    let list = support::cli::json_db(&lab, &["stock", "list", "--json"]);
    let label = list["containers"][0]["label"].as_str().unwrap().to_string();
    let show = |tz: &str| {
        let o = tintlab()
            .args(["stock", "show", &label, "--db"])
            .arg(&lab)
            .env("TZ", tz)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    // POSIX TZ strings: no zone database needed. "XYZ-5:30" is 5 h 30 min east of UTC.
    let utc = show("UTC0");
    let east = show("XYZ-5:30");
    let created = |text: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix("created "))
            .unwrap_or_else(|| panic!("no created line in {text}"))
            .to_string()
    };
    let (u, e) = (created(&utc), created(&east));
    assert!(u.contains("+00:00"), "{u}");
    assert!(e.contains("+05:30"), "{e}");
    // The same instant: the local clock reads 5 h 30 min later.
    let time = |s: &str| chrono::NaiveDateTime::parse_from_str(&s[..16], "%Y-%m-%d %H:%M").unwrap();
    assert_eq!(
        time(&e) - time(&u),
        chrono::Duration::minutes(330),
        "{u} / {e}"
    );
}
