//! Plain-file measurements, for a lab without the contact device or with other instruments:
//!
//! * a profile CSV: `r_mm` plus one column per band, an optional `reflectance` row, and
//!   `# key = value` comment lines for the metadata (name, thickness_mm, eta,
//!   reflectance_convention, sample_id, target_id, operator, date, device_id);
//! * a reflectance side file: five band values (`band,reflectance`) or a spectrum
//!   (`wavelength_nm,reflectance`) integrated against the LED bands of `data/bands.json`;
//!   `reflectance_percent` instead of `reflectance` for values in %. Side files default to the
//!   `normal_diffuse_sce` convention (a spectrophotometer, specular excluded).
//!
//! docs/guide.md ("Plain files") and docs/architecture.md ("Profile CSV") describe them; `data/examples/` has small ones.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use tintlab_model::{Band, BANDS};

use crate::bands::BandSet;
use crate::error::{MeasureError, Result};
use crate::fit_range::{auto_fit_range, FitRange, FitRangeOptions};
use crate::measurement::{
    band_list, BandMeasurement, Measurement, Profile, Provenance, Quality, ReflectanceConvention,
    SourceFile, DEFAULT_ETA, FORMAT_VERSION,
};

/// `# key = value` (or `# key: value`) comment lines; a key given twice is refused (which of
/// the two was meant cannot be known).
fn metadata(text: &str) -> Result<BTreeMap<String, String>> {
    let mut out = BTreeMap::new();
    let mut first_line = BTreeMap::new();
    for (n, line) in text.lines().enumerate() {
        let Some(rest) = line.trim_start().strip_prefix('#') else {
            continue;
        };
        let split = rest.find(['=', ':']);
        if let Some(i) = split {
            let (k, v) = (rest[..i].trim(), rest[i + 1..].trim());
            if !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                let key = k.to_ascii_lowercase();
                if let Some(first) = first_line.insert(key.clone(), n + 1) {
                    return Err(MeasureError::Invalid(format!(
                        "line {}: '# {key}' is given twice (first on line {first}); keep the one that is right and delete the other",
                        n + 1
                    )));
                }
                out.insert(key, v.to_string());
            }
        }
    }
    Ok(out)
}

fn csv_reader(text: &str) -> csv::Reader<&[u8]> {
    csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(text.as_bytes())
}

fn number(field: &str, line: u64, column: &str) -> Result<f64> {
    let v: f64 = field.parse().map_err(|_| {
        MeasureError::Invalid(format!(
            "line {line}, column {column}: '{field}' is not a number"
        ))
    })?;
    if !v.is_finite() {
        return Err(MeasureError::Invalid(format!(
            "line {line}, column {column}: {field} is not a finite number"
        )));
    }
    Ok(v)
}

/// A parsed profile CSV.
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileCsv {
    pub metadata: BTreeMap<String, String>,
    pub profiles: BTreeMap<Band, Profile>,
    /// The `reflectance` row, if the file has one.
    pub reflectance: Option<BTreeMap<Band, f64>>,
}

/// Parse a profile CSV (never panics, whatever the input).
pub fn parse_profile_csv(text: &str) -> Result<ProfileCsv> {
    let mut rdr = csv_reader(text);
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| MeasureError::Invalid(format!("cannot read the CSV header: {e}")))?
        .iter()
        .map(|s| s.to_ascii_lowercase())
        .collect();
    if header.first().map(String::as_str) != Some("r_mm") {
        return Err(MeasureError::Invalid(format!(
            "the first column must be r_mm (radius from the source in mm), then one column per band ({}); found {:?}",
            band_list(),
            header.first().map(String::as_str).unwrap_or("")
        )));
    }
    let mut cols: Vec<Band> = Vec::new();
    for name in &header[1..] {
        let b = Band::parse(name).ok_or_else(|| {
            MeasureError::Invalid(format!(
                "unknown column '{name}'; the band columns are {}",
                band_list()
            ))
        })?;
        if cols.contains(&b) {
            return Err(MeasureError::Invalid(format!("column {b} appears twice")));
        }
        cols.push(b);
    }
    let missing: Vec<&str> = BANDS
        .iter()
        .filter(|b| !cols.contains(b))
        .map(|b| b.name())
        .collect();
    if !missing.is_empty() {
        return Err(MeasureError::Invalid(format!(
            "missing band column(s) {}; a profile CSV needs r_mm and all five bands",
            missing.join(", ")
        )));
    }
    let mut r_mm = Vec::new();
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); cols.len()];
    let mut reflectance = None;
    for rec in rdr.records() {
        let rec = rec.map_err(|e| MeasureError::Invalid(format!("CSV is malformed: {e}")))?;
        let line = rec.position().map_or(0, |p| p.line());
        if rec.len() != header.len() {
            return Err(MeasureError::Invalid(format!(
                "line {line} has {} fields but the header has {}",
                rec.len(),
                header.len()
            )));
        }
        let first = &rec[0];
        if first.eq_ignore_ascii_case("reflectance") {
            if reflectance.is_some() {
                return Err(MeasureError::Invalid(format!(
                    "line {line}: a second reflectance row; give one"
                )));
            }
            let mut row = BTreeMap::new();
            for (j, b) in cols.iter().enumerate() {
                row.insert(*b, number(&rec[j + 1], line, b.name())?);
            }
            reflectance = Some(row);
            continue;
        }
        r_mm.push(number(first, line, "r_mm")?);
        for (j, b) in cols.iter().enumerate() {
            values[j].push(number(&rec[j + 1], line, b.name())?);
        }
    }
    let mut profiles = BTreeMap::new();
    for (j, b) in cols.iter().enumerate() {
        let p = Profile {
            r_mm: r_mm.clone(),
            value: std::mem::take(&mut values[j]),
            std_error: None,
        };
        p.validate()
            .map_err(|e| MeasureError::Invalid(format!("band {b}: {e}")))?;
        profiles.insert(*b, p);
    }
    Ok(ProfileCsv {
        metadata: metadata(text)?,
        profiles,
        reflectance,
    })
}

/// A parsed reflectance side file.
#[derive(Debug, Clone, PartialEq)]
pub struct ReflectanceFile {
    pub convention: ReflectanceConvention,
    pub values: BTreeMap<Band, f64>,
    /// True when the values were integrated from a spectrum.
    pub from_spectrum: bool,
}

/// The largest reflectance a side file may give (a white sample reads slightly above 1).
pub const SIDE_FILE_MAX_REFLECTANCE: f64 = 1.5;

/// Parse a reflectance file: `band,reflectance` rows or a `wavelength_nm,reflectance` spectrum
/// (never panics, whatever the input).
pub fn parse_reflectance_csv(text: &str, bands: &BandSet) -> Result<ReflectanceFile> {
    let meta = metadata(text)?;
    let convention = match meta.get("reflectance_convention") {
        Some(c) => ReflectanceConvention::parse(c)?,
        None => ReflectanceConvention::NormalDiffuseSce,
    };
    let mut rdr = csv_reader(text);
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| MeasureError::Invalid(format!("cannot read the CSV header: {e}")))?
        .iter()
        .map(|s| s.to_ascii_lowercase())
        .collect();
    let scale = match header.get(1).map(String::as_str) {
        Some("reflectance") => 1.0,
        Some("reflectance_percent") => 0.01,
        _ => {
            return Err(MeasureError::Invalid(
                "the second column must be reflectance (a fraction) or reflectance_percent; the header is band,reflectance or wavelength_nm,reflectance".into(),
            ))
        }
    };
    if header.len() != 2 {
        return Err(MeasureError::Invalid(format!(
            "a reflectance file has two columns; found {}",
            header.len()
        )));
    }
    let rows: Vec<csv::StringRecord> = rdr
        .records()
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| MeasureError::Invalid(format!("CSV is malformed: {e}")))?;
    let check = |v: f64, line: u64| -> Result<f64> {
        let v = v * scale;
        if !(0.0..=SIDE_FILE_MAX_REFLECTANCE).contains(&v) {
            return Err(MeasureError::Invalid(format!(
                "line {line}: reflectance {v} is outside 0 to {SIDE_FILE_MAX_REFLECTANCE} (a fraction: 0.61, not 61; use the reflectance_percent header for values in %)"
            )));
        }
        Ok(v)
    };
    match header[0].as_str() {
        "band" => {
            let mut values = BTreeMap::new();
            for rec in &rows {
                let line = rec.position().map_or(0, |p| p.line());
                if rec.len() != 2 {
                    return Err(MeasureError::Invalid(format!(
                        "line {line} has {} fields; expected band,reflectance",
                        rec.len()
                    )));
                }
                let b = Band::parse(&rec[0].to_ascii_lowercase()).ok_or_else(|| {
                    MeasureError::Invalid(format!("line {line}: unknown band '{}'; the bands are {}", &rec[0], band_list()))
                })?;
                if values.insert(b, check(number(&rec[1], line, "reflectance")?, line)?).is_some() {
                    return Err(MeasureError::Invalid(format!("line {line}: band {b} is listed twice")));
                }
            }
            let missing: Vec<&str> = BANDS.iter().filter(|b| !values.contains_key(b)).map(|b| b.name()).collect();
            if !missing.is_empty() {
                return Err(MeasureError::Invalid(format!(
                    "missing band(s) {}; list all five bands",
                    missing.join(", ")
                )));
            }
            Ok(ReflectanceFile {
                convention,
                values,
                from_spectrum: false,
            })
        }
        "wavelength_nm" => {
            let (mut wl, mut r) = (Vec::new(), Vec::new());
            for rec in &rows {
                let line = rec.position().map_or(0, |p| p.line());
                if rec.len() != 2 {
                    return Err(MeasureError::Invalid(format!(
                        "line {line} has {} fields; expected wavelength_nm,reflectance",
                        rec.len()
                    )));
                }
                wl.push(number(&rec[0], line, "wavelength_nm")?);
                r.push(check(number(&rec[1], line, "reflectance")?, line)?);
            }
            let v = bands.integrate(&wl, &r)?;
            Ok(ReflectanceFile {
                convention,
                values: BANDS.iter().map(|b| (*b, v[b.index()])).collect(),
                from_spectrum: true,
            })
        }
        other => Err(MeasureError::Invalid(format!(
            "the first column is '{other}'; a reflectance file starts with band (five band values) or wavelength_nm (a spectrum)"
        ))),
    }
}

/// Options of a plain-file import.
#[derive(Debug, Clone)]
pub struct PlainOptions {
    /// A reflectance side file; default: `<stem>.reflectance.csv` beside the profile CSV if it exists.
    pub reflectance_file: Option<PathBuf>,
    /// Overrides the CSV's `# thickness_mm` (outer None: use the file's; Some(None): semi-infinite).
    pub thickness_mm: Option<Option<f64>>,
    pub bands: BandSet,
    pub fit: FitRangeOptions,
    pub fit_overrides: BTreeMap<Band, [f64; 2]>,
}

impl Default for PlainOptions {
    fn default() -> Self {
        PlainOptions {
            reflectance_file: None,
            thickness_mm: None,
            bands: BandSet::shipped(),
            fit: FitRangeOptions::default(),
            fit_overrides: BTreeMap::new(),
        }
    }
}

fn parse_thickness(s: &str) -> Result<Option<f64>> {
    let t = s.trim().to_ascii_lowercase();
    if ["semi-infinite", "inf", "infinite", "null"].contains(&t.as_str()) {
        return Ok(None);
    }
    match t.parse::<f64>() {
        Ok(d) if d.is_finite() && d > 0.0 => Ok(Some(d)),
        _ => Err(MeasureError::Invalid(format!(
            "thickness_mm = {s}; give the thickness as a positive number of mm, or semi-infinite"
        ))),
    }
}

/// The side file looked for beside `profile.csv`: `profile.reflectance.csv`.
pub fn default_side_file(csv: &Path) -> PathBuf {
    let stem = csv
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("profile");
    csv.with_file_name(format!("{stem}.reflectance.csv"))
}

/// Import a profile CSV (with its reflectance row or side file) as a Measurement.
pub fn import_profile_csv(path: &Path, opts: &PlainOptions) -> Result<Measurement> {
    let text = crate::error::read_to_string(path)?;
    let csv = parse_profile_csv(&text).map_err(|e| e.in_file(path))?;
    let meta = &csv.metadata;
    let side = match &opts.reflectance_file {
        Some(p) => Some(p.clone()),
        None => Some(default_side_file(path)).filter(|p| p.is_file()),
    };
    let mut sources = vec![path.to_path_buf()];
    let mut notes = Vec::new();
    let (convention, reflectance) = match (&side, &csv.reflectance) {
        (Some(side_path), row) => {
            if row.is_some() && opts.reflectance_file.is_none() {
                return Err(MeasureError::file(
                    path,
                    format!("has a reflectance row and {} exists too; keep one of them", side_path.display()),
                ));
            }
            if row.is_some() {
                notes.push(format!("reflectance row of {} replaced by {}", path.display(), side_path.display()));
            }
            let t = crate::error::read_to_string(side_path)?;
            let f = parse_reflectance_csv(&t, &opts.bands).map_err(|e| e.in_file(side_path))?;
            if f.from_spectrum {
                notes.push("reflectance integrated from a spectrum against the LED bands of data/bands.json".into());
            }
            sources.push(side_path.clone());
            (f.convention, f.values)
        }
        (None, Some(row)) => {
            let c = meta.get("reflectance_convention").ok_or_else(|| {
                MeasureError::file(
                    path,
                    "has a reflectance row but no '# reflectance_convention = device_45_0' (or normal_diffuse_sce) line; say which reflectance it is",
                )
            })?;
            (ReflectanceConvention::parse(c).map_err(|e| e.in_file(path))?, row.clone())
        }
        (None, None) => {
            return Err(MeasureError::file(
                path,
                format!(
                    "gives no reflectance: add a 'reflectance' row, or a side file {} (band,reflectance or wavelength_nm,reflectance)",
                    default_side_file(path).display()
                ),
            ))
        }
    };
    let thickness_mm = match (opts.thickness_mm, meta.get("thickness_mm")) {
        (Some(t), _) => t,
        (None, Some(s)) => parse_thickness(s).map_err(|e| e.in_file(path))?,
        (None, None) => {
            return Err(MeasureError::file(
                path,
                "thickness missing: add '# thickness_mm = 10' (or semi-infinite) to the CSV, or pass --thickness",
            ))
        }
    };
    let eta = match meta.get("eta") {
        Some(s) => s
            .parse::<f64>()
            .map_err(|_| MeasureError::file(path, format!("eta = {s} is not a number")))?,
        None => DEFAULT_ETA,
    };
    let mut bands = BTreeMap::new();
    for (b, profile) in csv.profiles {
        let mut quality = Quality::default();
        let fit_range = match opts.fit_overrides.get(&b) {
            Some([r0, r1]) => {
                let f = FitRange::manual(*r0, *r1);
                f.validate_for(&profile)
                    .map_err(|e| MeasureError::file(path, format!("band {b}: manual {e}")))?;
                f
            }
            None => {
                let s = auto_fit_range(&profile, &opts.fit)
                    .map_err(|e| MeasureError::file(path, format!("band {b}: {e}")))?;
                if !s.within_tolerance {
                    quality.poor("no part of log(r R) is straight within the tolerance; set the fit range by hand");
                }
                s.range
            }
        };
        bands.insert(
            b,
            BandMeasurement {
                reflectance: reflectance[&b],
                reflectance_std_error: None,
                profile,
                fit_range,
                quality,
            },
        );
    }
    let source_files = sources
        .iter()
        .map(|p| {
            let bytes = std::fs::read(p).map_err(|e| MeasureError::io(p, e))?;
            use sha2::Digest;
            let h = sha2::Sha256::digest(&bytes);
            Ok(SourceFile {
                path: p.display().to_string(),
                sha256: h.iter().map(|b| format!("{b:02x}")).collect(),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let m = Measurement {
        format_version: FORMAT_VERSION,
        name: meta.get("name").cloned().unwrap_or_else(|| {
            path.file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("profile")
                .to_string()
        }),
        thickness_mm,
        eta,
        reflectance_convention: convention,
        bands,
        provenance: Provenance {
            sample_id: meta.get("sample_id").cloned(),
            target_id: meta.get("target_id").cloned(),
            date: meta.get("date").cloned(),
            operator: meta.get("operator").cloned(),
            device_id: meta.get("device_id").cloned(),
            calibration_id: meta.get("calibration_id").cloned(),
            importer: Some(format!(
                "tintlab-measure {} CSV import",
                env!("CARGO_PKG_VERSION")
            )),
            source_files,
            notes,
            fibre_diameter_mm: None,
        },
    };
    m.validate().map_err(|e| e.in_file(path))?;
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn csv_text(with_row: bool) -> String {
        let mut s = String::from(
            "# name = test milk\n# thickness_mm = 12.5\n# reflectance_convention = device_45_0\nr_mm,blue,cyan,green,orange,red\n",
        );
        if with_row {
            s += "reflectance,0.61,0.6,0.59,0.58,0.57\n";
        }
        for i in 0..40 {
            let r = 0.9 + 0.1 * i as f64;
            let v: Vec<String> = (1..=5)
                .map(|k| format!("{:e}", (-(k as f64) * 0.3 * r).exp() / r))
                .collect();
            s += &format!("{r},{}\n", v.join(","));
        }
        s
    }

    #[test]
    fn profile_csv_with_row() {
        let p = parse_profile_csv(&csv_text(true)).unwrap();
        assert_eq!(p.reflectance.as_ref().unwrap()[&Band::Blue], 0.61);
        assert_eq!(p.profiles[&Band::Red].len(), 40);
        assert_eq!(p.metadata["thickness_mm"], "12.5");
    }

    #[test]
    fn profile_csv_errors() {
        let t = csv_text(true);
        let e = |s: &str| parse_profile_csv(s).unwrap_err().to_string();
        assert!(e(&t.replace(",red\n", "\n")).contains("missing band column(s) red"));
        let short_row = t.replacen("\n1.9,", "\n1.9,1,", 1);
        assert!(
            e(&short_row).contains("fields but the header has 6"),
            "{}",
            e(&short_row)
        );
        assert!(e(&t.replace("r_mm,blue", "radius,blue")).contains("first column must be r_mm"));
        assert!(e(&t.replace("orange,red", "orange,rouge")).contains("unknown column 'rouge'"));
        assert!(e(&t.replace("1.9,", "x,")).contains("'x' is not a number"));
        assert!(e(&t.replace("1.9,", "0.5,")).contains("not increasing"));
        assert!(e("r_mm,blue,cyan,green,orange,red\n").contains("profile is empty"));
    }

    #[test]
    fn band_values_and_spectrum_files() {
        let bands = BandSet::shipped();
        let f = parse_reflectance_csv(
            "band,reflectance_percent\nblue,50\ncyan,51\ngreen,52\norange,53\nred,54\n",
            &bands,
        )
        .unwrap();
        assert_eq!(f.convention, ReflectanceConvention::NormalDiffuseSce);
        assert!((f.values[&Band::Red] - 0.54).abs() < 1e-12);
        let mut spec = String::from(
            "# reflectance_convention = normal_diffuse_sce\nwavelength_nm,reflectance\n",
        );
        for l in (400..=700).step_by(10) {
            spec += &format!("{l},0.3\n");
        }
        let f = parse_reflectance_csv(&spec, &bands).unwrap();
        assert!(f.from_spectrum && (f.values[&Band::Green] - 0.3).abs() < 1e-12);
        let e = parse_reflectance_csv("band,reflectance\nblue,0.5\n", &bands)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("missing band(s) cyan, green, orange, red"),
            "{e}"
        );
        let e = parse_reflectance_csv("band,reflectance\nblue,50\n", &bands)
            .unwrap_err()
            .to_string();
        assert!(e.contains("reflectance_percent"), "{e}");
    }

    #[test]
    fn import_with_side_file_and_missing_thickness() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("milk.csv");
        std::fs::write(&p, csv_text(false)).unwrap();
        let err = import_profile_csv(&p, &PlainOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("milk.csv") && err.contains("gives no reflectance"),
            "{err}"
        );
        std::fs::write(
            default_side_file(&p),
            "band,reflectance\nblue,0.5\ncyan,0.5\ngreen,0.5\norange,0.5\nred,0.5\n",
        )
        .unwrap();
        let m = import_profile_csv(&p, &PlainOptions::default()).unwrap();
        assert_eq!(
            m.reflectance_convention,
            ReflectanceConvention::NormalDiffuseSce
        );
        assert_eq!(m.thickness_mm, Some(12.5));
        assert_eq!(m.provenance.source_files.len(), 2);
        std::fs::write(&p, csv_text(false).replace("# thickness_mm = 12.5\n", "")).unwrap();
        let err = import_profile_csv(&p, &PlainOptions::default())
            .unwrap_err()
            .to_string();
        assert!(err.contains("thickness missing"), "{err}");
        let m = import_profile_csv(
            &p,
            &PlainOptions {
                thickness_mm: Some(None),
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(m.thickness_mm, None);
    }
}
