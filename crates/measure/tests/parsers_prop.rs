//! Property tests: the manifest, CSV and Measurement readers never panic, whatever they are
//! given (random text, and random single-character edits of valid files).

use proptest::prelude::*;
use tintlab_measure::bands::BandSet;
use tintlab_measure::manifest::CaptureManifest;
use tintlab_measure::plain::{parse_profile_csv, parse_reflectance_csv};
use tintlab_measure::Measurement;

const CSV: &str = "# name = x\n# thickness_mm = 5\n# reflectance_convention = device_45_0\nr_mm,blue,cyan,green,orange,red\nreflectance,0.5,0.5,0.5,0.5,0.5\n0.9,1,1,1,1,1\n1.0,0.8,0.8,0.8,0.8,0.8\n1.1,0.6,0.6,0.6,0.6,0.6\n1.2,0.5,0.5,0.5,0.5,0.5\n";
const REFL: &str = "band,reflectance\nblue,0.5\ncyan,0.5\ngreen,0.5\norange,0.5\nred,0.5\n";
const SPEC: &str = "wavelength_nm,reflectance_percent\n400,40\n500,45\n600,50\n700,55\n";

fn mutate(base: &str, pos: usize, ch: char, delete: bool) -> String {
    let mut chars: Vec<char> = base.chars().collect();
    let i = pos % (chars.len() + 1);
    if delete && i < chars.len() {
        chars.remove(i);
    } else {
        chars.insert(i, ch);
    }
    chars.into_iter().collect()
}

fn measurement_json() -> String {
    let r: Vec<f64> = (0..12).map(|i| 0.9 + 0.2 * i as f64).collect();
    let v: Vec<f64> = r.iter().map(|r| (-r).exp() / r).collect();
    let p = serde_json::json!({"r_mm": r, "value": v});
    let b = serde_json::json!({"reflectance": 0.5, "profile": p});
    serde_json::json!({"name": "m", "thickness_mm": 3.0, "reflectance_convention": "device_45_0",
        "bands": {"blue": b, "cyan": b, "green": b, "orange": b, "red": b}})
    .to_string()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn manifest_reader_never_panics(text in "\\PC{0,400}", pos in 0usize..5000, ch in any::<char>(), del in any::<bool>()) {
        let _ = CaptureManifest::parse(&text, false);
        let _ = CaptureManifest::parse(&text, true);
        let edited = mutate(CaptureManifest::example_toml(), pos, ch, del);
        if let Ok(m) = CaptureManifest::parse(&edited, false) {
            let _ = m.validate(std::path::Path::new("capture.toml"));
        }
    }

    #[test]
    fn csv_readers_never_panic(text in "\\PC{0,300}", pos in 0usize..400, ch in any::<char>(), del in any::<bool>()) {
        let bands = BandSet::shipped();
        let _ = parse_profile_csv(&text);
        let _ = parse_reflectance_csv(&text, &bands);
        let _ = parse_profile_csv(&mutate(CSV, pos, ch, del));
        let _ = parse_reflectance_csv(&mutate(REFL, pos, ch, del), &bands);
        let _ = parse_reflectance_csv(&mutate(SPEC, pos, ch, del), &bands);
    }

    #[test]
    fn csv_lines_of_numbers_never_panic(rows in proptest::collection::vec(proptest::collection::vec(-1e3f64..1e3, 0..8), 0..20)) {
        let mut s = String::from("r_mm,blue,cyan,green,orange,red\n");
        for r in rows {
            s += &r.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(",");
            s += "\n";
        }
        let _ = parse_profile_csv(&s);
    }

    #[test]
    fn measurement_reader_never_panics(pos in 0usize..3000, ch in any::<char>(), del in any::<bool>()) {
        let _ = Measurement::from_json_str(&mutate(&measurement_json(), pos, ch, del));
    }
}
