//! `tintlab edit variations`: the JSON document keeps its documented keys, and a missing pigment
//! source is a clear error.

mod support;
use support::cli::{fails, json as json_of};

#[test]
fn variations_json_has_the_documented_keys() {
    let v = json_of(&[
        "edit",
        "variations",
        "data/recipes/papas2013-table2/white-chocolate.json",
        "--pigments",
        "data/pigments/papas2013-table1.json",
        "--step",
        "2.0",
        "--illuminant",
        "D65",
        "--json",
    ]);
    assert!(v["current"]["lab"]["L"].as_f64().unwrap() > 0.0);
    assert!(v["current"]["srgb"].is_object());
    let color = v["color"].as_array().unwrap();
    assert_eq!(color.len(), 6);
    for c in color {
        for k in ["axis", "sign", "fractions", "lab", "delta_e", "reachable"] {
            assert!(c.get(k).is_some(), "colour variation lacks {k}: {c}");
        }
        if c["reachable"].as_bool().unwrap() {
            let de = c["delta_e"].as_f64().unwrap();
            assert!((de - 2.0).abs() < 0.2, "{c}");
        }
    }
    let t = v["translucency"].as_array().unwrap();
    assert_eq!(t.len(), 6);
    assert!(t.iter().any(|x| x["axis"] == "T" && x["reachable"] == true));
}

#[test]
fn db_source_is_a_clear_error() {
    let e = fails(&[
        "--db",
        "/nonexistent/lab.db",
        "edit",
        "variations",
        "data/recipes/papas2013-table2/white-chocolate.json",
    ]);
    assert!(e.contains("--pigments"), "{e}");
}

#[test]
fn bad_illuminant_is_a_clear_error() {
    let e = fails(&[
        "edit",
        "variations",
        "data/recipes/papas2013-table2/white-chocolate.json",
        "--pigments",
        "data/pigments/papas2013-table1.json",
        "--illuminant",
        "F99",
    ]);
    assert!(e.contains("D65"), "{e}");
}

const MILK: &str = "data/recipes/papas2013-table2/low-fat-milk.json";
const TABLE1: &str = "data/pigments/papas2013-table1.json";

/// A lab database holding `sets` (pigment set files), oldest first.
fn lab_with_sets(dir: &std::path::Path, sets: &[(&str, &str)]) -> std::path::PathBuf {
    let db = dir.join("lab.sqlite");
    let mut store = tintlab_store::Store::open(&db).unwrap();
    for (file, name) in sets {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(file).unwrap()).unwrap();
        v["name"] = serde_json::Value::String(name.to_string());
        store.save_pigment_set(&v, "test").unwrap();
    }
    db
}

/// `--db LAB` predicts exactly what `--pigments` does with the same set; the newest set is the
/// default and `--pigment-set` picks another; an empty lab says how to get a set.
#[test]
fn db_is_a_pigment_source() {
    let dir = tempfile::tempdir().unwrap();
    // An edited copy of Table 1 as the older set, Table 1 itself as the newest.
    let mut other: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(TABLE1).unwrap()).unwrap();
    other["pigments"]["white"]["sigma_s"] = serde_json::json!([400.0, 400.0, 400.0, 400.0, 400.0]);
    let other_file = dir.path().join("other.json");
    std::fs::write(&other_file, other.to_string()).unwrap();
    let other_path = other_file.display().to_string();
    let db = lab_with_sets(
        dir.path(),
        &[(&other_path, "weak white"), (TABLE1, "table 1")],
    );
    let db = db.display().to_string();
    let from_file = json_of(&["edit", "variations", MILK, "--pigments", TABLE1, "--json"]);
    let from_db = json_of(&["--db", &db, "edit", "variations", MILK, "--json"]);
    assert_eq!(from_file, from_db);
    let chosen = json_of(&[
        "--db",
        &db,
        "edit",
        "variations",
        MILK,
        "--pigment-set",
        "weak white",
        "--json",
    ]);
    let other_file_json = json_of(&[
        "edit",
        "variations",
        MILK,
        "--pigments",
        &other_path,
        "--json",
    ]);
    assert_eq!(chosen, other_file_json);
    assert_ne!(chosen["current"], from_db["current"]);
    // The preview too.
    let png = dir.path().join("p.png").display().to_string();
    let p = json_of(&[
        "--db", &db, "edit", "preview", MILK, "--out", &png, "--json",
    ]);
    assert!(p["bleed_mm"].as_f64().unwrap() > 0.0);
    // Unknown set name, empty lab, --pigment-set with --pigments.
    let empty = dir.path().join("empty.sqlite");
    tintlab_store::Store::open(&empty).unwrap();
    let empty = empty.display().to_string();
    let cases: [(Vec<&str>, &[&str]); 3] = [
        (
            vec![
                "--db",
                &db,
                "edit",
                "variations",
                MILK,
                "--pigment-set",
                "nope",
            ],
            &["no pigment set named 'nope'", "'table 1'"],
        ),
        (
            vec!["--db", &empty, "edit", "preview", MILK, "--out", &png],
            &["no pigment sets yet", "--pigments"],
        ),
        (
            vec![
                "edit",
                "variations",
                MILK,
                "--pigments",
                TABLE1,
                "--pigment-set",
                "x",
            ],
            &["cannot be combined"],
        ),
    ];
    for (args, needles) in cases {
        let e = fails(&args);
        for n in needles {
            assert!(e.contains(n), "{args:?}: {n:?} missing from {e}");
        }
    }
}

/// `edit preview` writes the PNG it describes: size, physical scale, lit side on top.
#[test]
fn preview_writes_the_png_it_describes() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("milk.png");
    let v = json_of(&[
        "edit",
        "preview",
        MILK,
        "--pigments",
        TABLE1,
        "--out",
        &png.display().to_string(),
        "--width-px",
        "200",
        "--height-px",
        "300",
        "--json",
    ]);
    for k in [
        "recipe",
        "out",
        "field_mm",
        "mm_per_px",
        "scale_bar_mm",
        "bleed_mm",
        "lit",
        "bands",
        "rows",
        "width_px",
        "height_px",
        "model",
    ] {
        assert!(v.get(k).is_some(), "preview JSON lacks {k}");
    }
    assert_eq!(v["bands"].as_array().unwrap().len(), 5);
    assert_eq!(v["rows"].as_array().unwrap().len(), 300);
    let mm_per_px = v["mm_per_px"].as_f64().unwrap();
    assert!((mm_per_px * 300.0 - v["field_mm"].as_f64().unwrap()).abs() < 1e-9);
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).unwrap()));
    let mut r = dec.read_info().unwrap();
    let ppm = r.info().pixel_dims.unwrap().xppu;
    assert_eq!(ppm, (1000.0 / mm_per_px).round() as u32);
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (200, 300));
    let top = &buf[(10 * 200 + 150) * 3..][..3];
    let bottom = &buf[(290 * 200 + 150) * 3..][..3];
    assert!(
        top.iter().map(|x| *x as u32).sum::<u32>()
            > 3 * bottom.iter().map(|x| *x as u32).sum::<u32>()
    );
    // The first row is the JSON's first row.
    let row0: Vec<u8> = v["rows"][0]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as u8)
        .collect();
    assert_eq!(&buf[150 * 3..150 * 3 + 3], &row0[..]);
    // Bad sizes and a bad field are refused.
    let png = png.display().to_string();
    for bad in [["--width-px", "0"], ["--field-mm", "-2"]] {
        let args = ["edit", "preview", MILK, "--pigments", TABLE1, "--out", &png];
        fails(&[&args[..], &bad[..]].concat());
    }
}
