//! Hostile but realistic input to the real binary: every case that once lost data, crashed or
//! was silently accepted, each with its crafted input generated here (small, nothing shipped).
//! Every case checks the exit code and the message, and that no file the command does not own
//! changed. `replay_every_case` runs them all and prints one line per case (exit code, first
//! line of stderr): `tests/hostile/replay.sh` shows that table.

mod support;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use support::cli::{data_dir, root};

/// A `tintlab` command with a private data home and log, no lab inherited.
fn cmd(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tintlab"));
    c.current_dir(dir)
        .env("TINTLAB_DATA_HOME", dir.join("home"))
        .env("TINTLAB_LOG_FILE", dir.join("tintlab.log"))
        .env("TINTLAB_DATA", data_dir())
        .env("TINTLAB_OPERATOR", "tester")
        .env_remove("TINTLAB_DB")
        .stdin(Stdio::null());
    c
}

/// Run with a deadline: a hang is a failure, not a stuck test.
fn run_in(dir: &Path, args: &[&str]) -> Output {
    let mut child = cmd(dir)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start tintlab");
    let t0 = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return child.wait_with_output().expect("output");
        }
        if t0.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("tintlab {args:?} hung (killed after 120 s)");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn ok_in(dir: &Path, args: &[&str]) -> String {
    let o = run_in(dir, args);
    assert!(
        o.status.success(),
        "tintlab {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Every file under `dir` (but the log and the data home) with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            let t = e.file_type().unwrap();
            if p.file_name()
                .is_some_and(|n| n == "tintlab.log" || n == "home")
            {
                continue;
            }
            if t.is_dir() {
                stack.push(p);
            } else if t.is_file() {
                out.insert(p.clone(), std::fs::read(&p).unwrap());
            } else {
                out.insert(p.clone(), b"(not a regular file)".to_vec());
            }
        }
    }
    out
}

/// What one case did.
struct Outcome {
    code: i32,
    stderr: String,
}

/// One hostile case: make the input in `dir`, run, and say what the run must show.
struct Case {
    name: &'static str,
    /// The exit code it must end with (1: a refused command, 2: a refused argument, 0: done).
    code: i32,
    /// Text the message (stderr, or stdout when it succeeds) must contain.
    message: &'static str,
    /// Files the command may create or change (relative to the case's folder); every other
    /// file there must be byte-for-byte unchanged.
    owns: &'static [&'static str],
    setup: fn(&Path) -> Vec<String>,
}

fn run_case(c: &Case) -> Outcome {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let args = (c.setup)(d);
    let before = snapshot(d);
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = run_in(d, &refs);
    let code = o.status.code().unwrap_or(-1);
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        code != 101 && code != 134 && code != -1,
        "{}: crashed ({code}): {stderr}",
        c.name
    );
    assert!(!stderr.contains("panicked"), "{}: {stderr}", c.name);
    assert_eq!(code, c.code, "{}: exit code; stderr: {stderr}", c.name);
    let text = if code == 0 { &stdout } else { &stderr };
    assert!(
        text.contains(c.message),
        "{}: expected '{}' in: {text}",
        c.name,
        c.message
    );
    let after = snapshot(d);
    for (p, bytes) in &before {
        let rel = p.strip_prefix(d).unwrap().to_string_lossy().into_owned();
        if c.owns.iter().any(|o| rel == *o) {
            continue;
        }
        assert!(
            after.get(p) == Some(bytes),
            "{}: {rel} changed or vanished, though the command does not own it",
            c.name
        );
    }
    Outcome { code, stderr }
}

// ---- crafted inputs ---------------------------------------------------------------------------

fn s(p: impl AsRef<Path>) -> String {
    p.as_ref().display().to_string()
}

/// A small lab with a few materials (what a technician's real lab holds, in miniature).
fn small_lab(d: &Path, name: &str) -> PathBuf {
    let db = d.join(name);
    let db_s = s(&db);
    ok_in(d, &["--db", &db_s, "db", "init"]);
    for (m, kind) in [("white", "pigment"), ("partA", "base_a")] {
        ok_in(
            d,
            &["--db", &db_s, "stock", "add", "material", m, "--kind", kind],
        );
    }
    db
}

/// An SQLite database of another application (no tintlab tables), made through SQLite itself.
fn other_app_sqlite(d: &Path) -> PathBuf {
    let scratch = tempfile::tempdir().unwrap();
    let store = tintlab_store::Store::open(scratch.path().join("scratch.sqlite")).unwrap();
    let other = d.join("notes.sqlite");
    store
        .connection()
        .execute_batch(&format!(
            "ATTACH DATABASE '{}' AS o; CREATE TABLE o.notes(id INTEGER PRIMARY KEY, text TEXT); INSERT INTO o.notes(text) VALUES ('my notes'); DETACH DATABASE o;",
            other.display()
        ))
        .unwrap();
    other
}

/// A plan of the paper's Table 2 recipes (the shipped recipe file), written by `plan --out`.
fn plan_file(d: &Path) -> PathBuf {
    let plan = d.join("plan.json");
    let recipes = s(data_dir().join("recipes/papas2013-table2.json"));
    ok_in(d, &["plan", &recipes, "--mass", "300", "--out", &s(&plan)]);
    plan
}

/// The shipped example profile CSV (and its reflectance side file) copied in, with `edit`
/// applied to the CSV's text.
fn profile_csv(d: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let ex = data_dir().join("examples");
    let text = std::fs::read_to_string(ex.join("profile.csv")).unwrap();
    std::fs::write(d.join("profile.csv"), edit(text)).unwrap();
    std::fs::copy(
        ex.join("profile.reflectance.csv"),
        d.join("profile.reflectance.csv"),
    )
    .unwrap();
    d.join("profile.csv")
}

/// A small simulated capture folder (OpenEXR images).
fn capture(d: &Path) -> PathBuf {
    let cap = d.join("cap");
    ok_in(
        d,
        &[
            "simulate",
            "capture",
            "--albedo",
            "0.99,0.98,0.97,0.96,0.95",
            "--sigma-t",
            "2",
            "--thickness",
            "inf",
            "--out",
            &s(&cap),
            "--size",
            "160x100",
            "--mm-per-px",
            "0.1",
            "--photons",
            "60000",
            "--format",
            "exr",
        ],
    );
    cap
}

/// The first OpenEXR file a capture manifest names.
fn first_exr(cap: &Path) -> PathBuf {
    let mut v: Vec<PathBuf> = std::fs::read_dir(cap)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "exr"))
        .collect();
    v.sort();
    v.into_iter().next().expect("an EXR in the capture")
}

/// Rewrite an OpenEXR file's data and display windows to claim `w` x `h` pixels (the pixel
/// data stays as small as it was).
fn claim_exr_size(path: &Path, w: i32, h: i32) {
    let mut b = std::fs::read(path).unwrap();
    for name in [&b"dataWindow\0box2i\0"[..], &b"displayWindow\0box2i\0"[..]] {
        let at = b
            .windows(name.len())
            .position(|x| x == name)
            .expect("window attribute")
            + name.len()
            + 4;
        for (i, v) in [0i32, 0, w - 1, h - 1].iter().enumerate() {
            b[at + 4 * i..at + 4 * i + 4].copy_from_slice(&v.to_le_bytes());
        }
    }
    std::fs::write(path, b).unwrap();
}

fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// A tiny real PNG whose header claims `w` x `h` pixels (CRC fixed, so decoders believe it).
pub fn png_claiming(w: u32, h: u32, grey16: bool) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, 2, 2);
        if grey16 {
            enc.set_color(png::ColorType::Grayscale);
            enc.set_depth(png::BitDepth::Sixteen);
        } else {
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
        }
        let mut wr = enc.write_header().unwrap();
        wr.write_image_data(&vec![200u8; if grey16 { 8 } else { 12 }])
            .unwrap();
    }
    // IHDR: 8-byte signature, length (4), "IHDR" (4), width, height, ...; CRC after 13 bytes.
    out[16..20].copy_from_slice(&w.to_be_bytes());
    out[20..24].copy_from_slice(&h.to_be_bytes());
    let crc = crc32(&out[12..29]);
    out[29..33].copy_from_slice(&crc.to_be_bytes());
    out
}

/// A protocol template (the shipped one) naming `logo.png` beside it, with `edit` applied.
fn template_with(d: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let t = std::fs::read_to_string(root().join("templates/protocol.toml")).unwrap();
    let p = d.join("protocol.toml");
    std::fs::write(&p, edit(t)).unwrap();
    p
}

/// The shipped example Measurement with its thickness replaced.
fn measurement_with_thickness(d: &Path, thickness: &str) -> PathBuf {
    let text = std::fs::read_to_string(data_dir().join("examples/measurement.json")).unwrap();
    let p = d.join("target.json");
    std::fs::write(
        &p,
        text.replacen(
            "\"thickness_mm\": 10.0",
            &format!("\"thickness_mm\": {thickness}"),
            1,
        ),
    )
    .unwrap();
    p
}

fn mkfifo(p: &Path) {
    let st = Command::new("mkfifo").arg(p).status().unwrap();
    assert!(st.success());
}

// ---- the cases ------------------------------------------------------------------------------

const CASES: &[Case] = &[
    // 1. Data lost: demo --seed-only over a copy of a real lab.
    Case {
        name: "01 demo --seed-only over a real lab keeps it",
        code: 0,
        message: "the file that was there is kept as",
        owns: &["copy.sqlite", "copy.sqlite-wal", "copy.sqlite-shm"],
        setup: |d| {
            let db = small_lab(d, "copy.sqlite");
            vec!["demo".into(), "--seed-only".into(), s(db)]
        },
    },
    // 2. balance simulate --link over a file that is not its link.
    Case {
        name: "02 balance simulate --link over a file",
        code: 1,
        message: "already exists and is not a simulator's link",
        owns: &[],
        setup: |d| {
            std::fs::write(d.join("ttyUSB0"), "precious").unwrap();
            ["balance", "simulate", "--protocol", "mt-sics", "--link"]
                .map(String::from)
                .into_iter()
                .chain([s(d.join("ttyUSB0"))])
                .collect()
        },
    },
    // 3a. --out that is the command's own input (the capture manifest).
    Case {
        name: "03a measure import DIR --out DIR/capture.toml",
        code: 1,
        message: "is one of this command's inputs",
        owns: &[],
        setup: |d| {
            let cap = capture(d);
            vec![
                "measure".into(),
                "import".into(),
                s(&cap),
                "--out".into(),
                s(cap.join("capture.toml")),
                "--force".into(),
            ]
        },
    },
    // 3b. an existing --out without --force.
    Case {
        name: "03b plan --out over an existing file",
        code: 1,
        message: "already exists; pass --force to replace it",
        owns: &[],
        setup: |d| {
            std::fs::write(d.join("plan.json"), "my notes").unwrap();
            vec![
                "plan".into(),
                s(data_dir().join("recipes/papas2013-table2.json")),
                "--out".into(),
                s(d.join("plan.json")),
            ]
        },
    },
    // 3c. --force replaces, atomically (the old file is the command's to replace then).
    Case {
        name: "03c plan --out --force replaces",
        code: 0,
        message: "Plan written to",
        owns: &["plan.json"],
        setup: |d| {
            std::fs::write(d.join("plan.json"), "old plan").unwrap();
            vec![
                "plan".into(),
                s(data_dir().join("recipes/papas2013-table2.json")),
                "--out".into(),
                s(d.join("plan.json")),
                "--force".into(),
            ]
        },
    },
    // 4a. a read-only command on a 0-byte file.
    Case {
        name: "04a stock list on a 0-byte file",
        code: 1,
        message: "is not a tintlab lab (it is an empty file)",
        owns: &[],
        setup: |d| {
            std::fs::write(d.join("empty.sqlite"), "").unwrap();
            vec![
                "--db".into(),
                s(d.join("empty.sqlite")),
                "stock".into(),
                "list".into(),
            ]
        },
    },
    // 4b. a read-only command on another application's SQLite file.
    Case {
        name: "04b stock list on another application's SQLite",
        code: 1,
        message: "is an SQLite database of another application",
        owns: &[],
        setup: |d| {
            let other = other_app_sqlite(d);
            vec!["--db".into(), s(other), "stock".into(), "list".into()]
        },
    },
    // 4c. db init refuses it too.
    Case {
        name: "04c db init on another application's SQLite",
        code: 1,
        message: "is not a tintlab lab",
        owns: &[],
        setup: |d| {
            let other = other_app_sqlite(d);
            vec!["--db".into(), s(other), "db".into(), "init".into()]
        },
    },
    // 4d. a text file as the lab.
    Case {
        name: "04d stock list on a text file",
        code: 1,
        message: "it is not an SQLite database file",
        owns: &[],
        setup: |d| {
            std::fs::write(d.join("lab.sqlite"), "label,mass\nW1,12\n".repeat(100)).unwrap();
            vec![
                "--db".into(),
                s(d.join("lab.sqlite")),
                "stock".into(),
                "list".into(),
            ]
        },
    },
    // 5. a database URL.
    Case {
        name: "05 --db postgresql://host/lab",
        code: 1,
        message: "PostgreSQL is not available yet",
        owns: &[],
        setup: |_| {
            ["--db", "postgresql://host/lab", "db", "init"]
                .map(String::from)
                .to_vec()
        },
    },
    // 6. an OpenEXR header claiming 100000 x 100000 pixels.
    Case {
        name: "06 EXR claiming 100000 x 100000 pixels",
        code: 1,
        message: "over tintlab's limit of 64000000 pixels per image",
        owns: &["cap/hdr"],
        setup: |d| {
            let cap = capture(d);
            claim_exr_size(&first_exr(&cap), 100_000, 100_000);
            vec!["measure".into(), "import".into(), s(cap)]
        },
    },
    // 7a. a PNG logo claiming 40000 x 40000 (a decompression bomb) in sheet protocol.
    Case {
        name: "07a sheet protocol with a PNG logo claiming 40000 x 40000",
        code: 1,
        message: "over tintlab's logo limit",
        owns: &[],
        setup: |d| {
            let plan = plan_file(d);
            std::fs::write(d.join("logo.png"), png_claiming(40_000, 40_000, false)).unwrap();
            let t = template_with(d, |t| {
                t.replace("# logo = \"logo.png\"", "logo = \"logo.png\"")
            });
            vec![
                "sheet".into(),
                "protocol".into(),
                s(plan),
                "--template".into(),
                s(t),
                "--out".into(),
                s(d.join("p.pdf")),
            ]
        },
    },
    // 8a. a measurement 0.001 mm thick (1 mm typed in metres).
    Case {
        name: "08a measure fit on a 0.001 mm thick measurement",
        code: 1,
        message: "below the thinnest sample tintlab models (0.05 mm)",
        owns: &[],
        setup: |d| {
            let m = measurement_with_thickness(d, "0.001");
            vec!["measure".into(), "fit".into(), s(m)]
        },
    },
    // 8b. --fibre-mm far beyond the manifest's cap.
    Case {
        name: "08b measure fit --fibre-mm 1000",
        code: 1,
        message: "at most 20 mm",
        owns: &[],
        setup: |d| {
            let m = measurement_with_thickness(d, "10.0");
            vec![
                "measure".into(),
                "fit".into(),
                s(m),
                "--fibre-mm".into(),
                "1000".into(),
            ]
        },
    },
    // 8c. recipe on the 0.001 mm target.
    Case {
        name: "08c recipe for a 0.001 mm thick target",
        code: 1,
        message: "below the thinnest sample tintlab models",
        owns: &[],
        setup: |d| {
            let m = measurement_with_thickness(d, "0.001");
            vec![
                "recipe".into(),
                s(m),
                "--pigments".into(),
                s(data_dir().join("pigments/papas2013-table1.json")),
            ]
        },
    },
    // 9. the app with no terminal creates nothing.
    Case {
        name: "09 tintlab with no terminal",
        code: 1,
        message: "needs a terminal",
        owns: &[],
        setup: |d| vec!["--db".into(), s(d.join("lab.sqlite"))],
    },
    // 10a. a CSV with '# thickness_mm' twice.
    Case {
        name: "10a profile CSV with # thickness_mm twice",
        code: 1,
        message: "'# thickness_mm' is given twice",
        owns: &[],
        setup: |d| {
            let csv = profile_csv(d, |t| {
                t.replacen(
                    "# thickness_mm = 10",
                    "# thickness_mm = 10\n# thickness_mm = 2",
                    1,
                )
            });
            vec!["measure".into(), "import".into(), s(csv)]
        },
    },
    // 10b. a reflectance above the stated range.
    Case {
        name: "10b reflectance side file with 1.9",
        code: 1,
        message: "is outside 0 to 1.5",
        owns: &[],
        setup: |d| {
            let csv = profile_csv(d, |t| t);
            std::fs::write(
                d.join("profile.reflectance.csv"),
                "band,reflectance\nblue,1.9\ncyan,0.5\ngreen,0.5\norange,0.5\nred,0.5\n",
            )
            .unwrap();
            vec!["measure".into(), "import".into(), s(csv)]
        },
    },
    // 10c. --date that is no date.
    Case {
        name: "10c sheet --date 2026-99-99",
        code: 1,
        message: "--date 2026-99-99: not a calendar date",
        owns: &[],
        setup: |d| {
            let plan = plan_file(d);
            vec![
                "sheet".into(),
                "protocol".into(),
                s(plan),
                "--date".into(),
                "2026-99-99".into(),
                "--out".into(),
                s(d.join("p.pdf")),
            ]
        },
    },
    // 10d. --baud 0.
    Case {
        name: "10d balance read --baud 0",
        code: 2,
        message: "'0' is not a standard baud rate",
        owns: &[],
        setup: |d| {
            vec![
                "balance".into(),
                "read".into(),
                "--port".into(),
                s(d.join("nothing")),
                "--baud".into(),
                "0".into(),
            ]
        },
    },
    // 10e. negative template margins.
    Case {
        name: "10e protocol template with margin_mm = -10",
        code: 1,
        message: "margin_mm = -10; a length on paper must be 0 or a positive number of mm",
        owns: &[],
        setup: |d| {
            let plan = plan_file(d);
            let t = template_with(d, |t| t.replace("margin_mm = 14.0", "margin_mm = -10.0"));
            vec![
                "sheet".into(),
                "protocol".into(),
                s(plan),
                "--template".into(),
                s(t),
                "--out".into(),
                s(d.join("p.pdf")),
            ]
        },
    },
    // 10f. a label that could never be a source.
    Case {
        name: "10f container label lot:white:W-1",
        code: 1,
        message: "may not start with 'lot:'",
        owns: &["lab.sqlite", "lab.sqlite-wal", "lab.sqlite-shm"],
        setup: |d| {
            let db = small_lab(d, "lab.sqlite");
            [
                "stock",
                "add",
                "container",
                "lot:white:W-1",
                "--kind",
                "dilution",
                "--mass-g",
                "5",
                "--composition",
                "white=0.01;partA=0.99",
            ]
            .map(String::from)
            .into_iter()
            .chain(["--db".into(), s(db)])
            .collect()
        },
    },
    // 10g. a FIFO given as an input (would block forever).
    Case {
        name: "10g a FIFO as the profile CSV",
        code: 1,
        message: "is a FIFO (named pipe), not a regular file",
        owns: &[],
        setup: |d| {
            mkfifo(&d.join("profile.csv"));
            vec!["measure".into(), "import".into(), s(d.join("profile.csv"))]
        },
    },
    // 10h. a manifest whose image leaves the capture folder through a symlink.
    Case {
        name: "10h capture manifest image symlinked outside the folder",
        code: 1,
        message: "leads outside the capture folder",
        owns: &["cap/hdr"],
        setup: |d| {
            let cap = capture(d);
            let exr = first_exr(&cap);
            let outside = d.join("outside.exr");
            std::fs::rename(&exr, &outside).unwrap();
            std::os::unix::fs::symlink(&outside, &exr).unwrap();
            vec!["measure".into(), "import".into(), s(cap)]
        },
    },
    // 10i. a manifest naming an absolute path.
    Case {
        name: "10i capture manifest with an absolute image path",
        code: 1,
        message: "is not inside the capture folder",
        owns: &[],
        setup: |d| {
            let cap = capture(d);
            let exr = first_exr(&cap);
            let name = exr.file_name().unwrap().to_string_lossy().into_owned();
            let m = cap.join("capture.toml");
            let text = std::fs::read_to_string(&m).unwrap();
            assert!(text.contains(&format!("\"{name}\"")));
            std::fs::write(
                &m,
                text.replacen(&format!("\"{name}\""), &format!("\"{}\"", exr.display()), 1),
            )
            .unwrap();
            vec!["measure".into(), "import".into(), s(cap)]
        },
    },
    // 11a. a part too small for any plan: no "NaN g".
    Case {
        name: "11a plan --mass 0.01",
        code: 1,
        message: "is too small",
        owns: &[],
        setup: |_| {
            vec![
                "plan".into(),
                s(data_dir().join("recipes/papas2013-table2.json")),
                "--mass".into(),
                "0.01".into(),
            ]
        },
    },
    // 11b. the lot CSV with a date that is no date.
    Case {
        name: "11b stock import of a lot CSV with a bad date",
        code: 1,
        message: "column 'received'",
        owns: &["lab.sqlite", "lab.sqlite-wal", "lab.sqlite-shm"],
        setup: |d| {
            let db = small_lab(d, "lab.sqlite");
            std::fs::write(
                d.join("lots.csv"),
                "material,kind,supplier,colour_ref,mix_ratio_a_per_b,lot_number,received,expiry\nwhite,pigment,,,,W-2,01/03/2026,\n",
            )
            .unwrap();
            vec![
                "--db".into(),
                s(db),
                "stock".into(),
                "import".into(),
                "--lots".into(),
                s(d.join("lots.csv")),
            ]
        },
    },
];

fn case(name_prefix: &str) -> &'static Case {
    CASES
        .iter()
        .find(|c| c.name.starts_with(name_prefix))
        .expect("a case of that name")
}

#[test]
fn demo_seed_only_keeps_a_real_lab() {
    let c = case("01");
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let args = (c.setup)(d);
    let before = support::lab::row_counts(&d.join("copy.sqlite"));
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = ok_in(d, &refs);
    assert!(out.contains(c.message), "{out}");
    let backup: Vec<PathBuf> = std::fs::read_dir(d)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.to_string_lossy().ends_with(".bak"))
        .collect();
    assert_eq!(backup.len(), 1, "{backup:?}");
    assert_eq!(support::lab::row_counts(&backup[0]), before);
    // Seeding again over the demo lab it made replaces it without another backup.
    ok_in(d, &refs);
    let baks = std::fs::read_dir(d)
        .unwrap()
        .flatten()
        .filter(|e| e.path().to_string_lossy().ends_with(".bak"))
        .count();
    assert_eq!(baks, 1);
}

#[test]
fn measure_import_refuses_its_manifest_as_out() {
    run_case(case("03a"));
}

#[test]
fn existing_out_needs_force_and_force_replaces() {
    run_case(case("03b"));
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let args = (case("03c").setup)(d);
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    ok_in(d, &refs);
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("plan.json")).unwrap()).unwrap();
    assert!(plan["steps"].as_array().is_some_and(|s| !s.is_empty()));
    // Nothing but the plan: no temporary file left beside it.
    let names: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n != "tintlab.log" && n != "home")
        .collect();
    assert_eq!(names, ["plan.json"]);
}

#[test]
fn read_only_commands_never_change_a_file_that_is_not_a_lab() {
    for n in ["04a", "04b", "04c", "04d"] {
        run_case(case(n));
    }
}

#[test]
fn read_only_commands_open_the_lab_read_only() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let db = small_lab(d, "lab.sqlite");
    // Checkpointed and closed: the lab is one file now.
    let before = std::fs::read(&db).unwrap();
    let db_s = s(&db);
    for args in [
        vec!["--db", &db_s, "stock", "list"],
        vec!["--db", &db_s, "db", "check"],
    ] {
        ok_in(d, &args);
    }
    assert_eq!(std::fs::read(&db).unwrap(), before);
}

#[test]
fn a_database_url_is_refused_and_creates_nothing() {
    run_case(case("05"));
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &["--db", "postgres://u@h:5432/lab", "stock", "list"],
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("this build stores labs in SQLite files only")
    );
    assert!(!dir.path().join("postgres:").exists());
}

#[test]
fn an_exr_claiming_ten_gigapixels_is_refused_from_its_header() {
    run_case(case("06"));
}

#[test]
fn a_png_logo_bomb_is_refused_from_its_header() {
    run_case(case("07a"));
}

#[test]
fn special_functions_get_no_out_of_range_input() {
    for n in ["08a", "08b", "08c"] {
        run_case(case(n));
    }
}

#[test]
fn the_app_without_a_terminal_creates_nothing() {
    let c = case("09");
    let dir = tempfile::tempdir().unwrap();
    let args = (c.setup)(dir.path());
    run_case(c);
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    run_in(dir.path(), &refs);
    assert!(!dir.path().join("lab.sqlite").exists());
    // Nor the default lab in the data home.
    run_in(dir.path(), &[]);
    assert!(!dir.path().join("home/lab.sqlite").exists());
}

#[test]
fn silently_accepted_input_is_refused_with_a_reason() {
    for n in [
        "10a", "10b", "10c", "10d", "10e", "10f", "10g", "10h", "10i",
    ] {
        run_case(case(n));
    }
}

#[test]
fn unclear_messages_say_what_to_do() {
    let o = run_case(case("11a"));
    assert!(!o.stderr.contains("NaN"), "{}", o.stderr);
    let o = run_case(case("11b"));
    assert!(o.stderr.contains("YYYY-MM-DD"), "{}", o.stderr);
}

#[test]
fn balance_simulate_keeps_a_file_at_its_link_path() {
    run_case(case("02"));
}

/// Every case, one line each: the replay (`tests/hostile/replay.sh` runs this with
/// `--nocapture` to print the table).
#[test]
fn replay_every_case() {
    let mut lines = Vec::new();
    for c in CASES {
        let o = run_case(c);
        let first = o.stderr.lines().next().unwrap_or("").to_string();
        lines.push(format!("{:<58} exit {:>3}  {}", c.name, o.code, first));
    }
    println!("{}", lines.join("\n"));
}
