//! Reads a lab's spectrophotometer export (CSV) into spectra on the 5 nm grid, to train its
//! own [`ReflectanceBasis`](crate::ReflectanceBasis).
//!
//! Layout: one sample per row. The header's first cell names the sample column (any text);
//! the other header cells are wavelengths in nm, optionally with a prefix or unit such as
//! `380`, `380nm`, `R380` or `nm380`. Lines starting with `#` are comments. Values are
//! reflectance factors (0-1) or percent, as the caller states. Samples must cover at least
//! 400-700 nm; they are resampled linearly and held constant beyond their ends
//! ([`Spectrum::resample`]).

use crate::grid::Spectrum;
use crate::ColorError;

/// How the file states reflectance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReflectanceScale {
    /// 0-1.
    Fraction,
    /// 0-100.
    Percent,
}

/// One sample of the file.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedSpectrum {
    pub name: String,
    pub spectrum: Spectrum,
}

fn parse_wavelength(cell: &str) -> Option<f64> {
    let t = cell.trim();
    let start = t.find(|c: char| c.is_ascii_digit())?;
    let digits: String = t[start..]
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.')
        .collect();
    let rest = t[start + digits.len()..].trim().to_ascii_lowercase();
    if !(rest.is_empty() || rest == "nm") {
        return None;
    }
    digits.parse().ok()
}

/// Parse a spectra CSV. `source_name` names the file in errors.
pub fn read_spectra_csv<R: std::io::Read>(
    reader: R,
    source_name: &str,
    scale: ReflectanceScale,
) -> Result<Vec<NamedSpectrum>, ColorError> {
    let err = |line: u64, message: String| ColorError::Csv {
        source_name: source_name.to_string(),
        line,
        message,
    };
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(reader);
    let mut records = rdr.records();
    let header = match records.next() {
        None => {
            return Err(err(
                1,
                "the file is empty; expected a header row `name,380,385,...`".into(),
            ))
        }
        Some(r) => r.map_err(|e| {
            err(
                e.position().map_or(1, |p| p.line()),
                format!("cannot read the header: {e}"),
            )
        })?,
    };
    let header_line = header.position().map_or(1, |p| p.line());
    if header.len() < 3 {
        return Err(err(
            header_line,
            "the header needs a name column and at least two wavelength columns".into(),
        ));
    }
    let mut wavelengths = Vec::with_capacity(header.len() - 1);
    for cell in header.iter().skip(1) {
        let w = parse_wavelength(cell).ok_or_else(|| {
            err(
                header_line,
                format!("header cell {cell:?} is not a wavelength in nm (e.g. 380 or 380nm)"),
            )
        })?;
        wavelengths.push(w);
    }
    if wavelengths
        .windows(2)
        .any(|w| w[1] <= w[0] || w[1].is_nan())
    {
        return Err(err(
            header_line,
            "the wavelengths in the header must increase from left to right".into(),
        ));
    }
    let (first, last) = (wavelengths[0], *wavelengths.last().unwrap());
    if first > 400.0 || last < 700.0 {
        return Err(err(
            header_line,
            format!("the spectra cover {first}-{last} nm; at least 400-700 nm is needed to compute a colour"),
        ));
    }
    let factor = match scale {
        ReflectanceScale::Fraction => 1.0,
        ReflectanceScale::Percent => 0.01,
    };
    let mut out = Vec::new();
    for rec in records {
        let rec = rec.map_err(|e| {
            err(
                e.position().map_or(0, |p| p.line()),
                format!("unreadable row: {e}"),
            )
        })?;
        let line = rec.position().map_or(0, |p| p.line());
        if rec.iter().all(|c| c.is_empty()) {
            continue;
        }
        if rec.len() != wavelengths.len() + 1 {
            return Err(err(
                line,
                format!(
                    "{} cells, but the header has {}",
                    rec.len(),
                    wavelengths.len() + 1
                ),
            ));
        }
        let name = rec[0].to_string();
        let mut values = Vec::with_capacity(wavelengths.len());
        for (cell, w) in rec.iter().skip(1).zip(&wavelengths) {
            let v: f64 = cell
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| {
                    err(
                        line,
                        format!("sample {name:?} at {w} nm: {cell:?} is not a number"),
                    )
                })?;
            values.push(v * factor);
        }
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if scale == ReflectanceScale::Fraction && max > 2.0 {
            return Err(err(
                line,
                format!("sample {name:?} reaches {max}: the values look like percent; read them as percent"),
            ));
        }
        if values.iter().any(|v| *v < -0.05) {
            return Err(err(
                line,
                format!("sample {name:?} has a reflectance below -0.05; check the export"),
            ));
        }
        let spectrum =
            Spectrum::resample(&wavelengths, &values).map_err(|e| err(line, e.to_string()))?;
        out.push(NamedSpectrum { name, spectrum });
    }
    if out.is_empty() {
        return Err(err(header_line, "no sample rows after the header".into()));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn reads_percent_with_prefixed_wavelengths() {
        let text = "# export\nsample,R400nm,R500nm,R600nm,R700nm\nbeige, 40, 50, 60, 70\n\nred,5,5,50,80\n";
        let s = read_spectra_csv(text.as_bytes(), "t.csv", ReflectanceScale::Percent).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].name, "beige");
        // 450 nm halfway between 0.40 and 0.50; 380 nm held at 0.40; 780 nm held at 0.70.
        assert!((s[0].spectrum.0[14] - 0.45).abs() < 1e-12);
        assert!((s[0].spectrum.0[0] - 0.40).abs() < 1e-12);
        assert!((s[0].spectrum.0[80] - 0.70).abs() < 1e-12);
    }

    #[test]
    fn errors_name_the_line_and_the_fix() {
        let short = "name,450,500,550\na,0.1,0.2,0.3\n";
        let e = read_spectra_csv(short.as_bytes(), "s.csv", ReflectanceScale::Fraction)
            .unwrap_err()
            .to_string();
        assert!(e.contains("400-700"), "{e}");
        let percentish = "name,400,700\na,40,70\n";
        let e = read_spectra_csv(percentish.as_bytes(), "p.csv", ReflectanceScale::Fraction)
            .unwrap_err()
            .to_string();
        assert!(e.contains("percent") && e.contains("line 2"), "{e}");
        let ragged = "name,400,700\na,0.4\n";
        let e = read_spectra_csv(ragged.as_bytes(), "r.csv", ReflectanceScale::Fraction)
            .unwrap_err()
            .to_string();
        assert!(e.contains("2 cells"), "{e}");
        let word = "name,400,700\na,0.4,abc\n";
        assert!(read_spectra_csv(word.as_bytes(), "w.csv", ReflectanceScale::Fraction).is_err());
        assert!(read_spectra_csv("".as_bytes(), "e.csv", ReflectanceScale::Fraction).is_err());
    }

    proptest! {
        // Arbitrary bytes never panic: they parse or give an error.
        #[test]
        fn never_panics_on_arbitrary_input(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
            let _ = read_spectra_csv(bytes.as_slice(), "fuzz.csv", ReflectanceScale::Fraction);
        }

        // Well-formed files round-trip: values written on the grid come back exactly.
        #[test]
        fn grid_values_round_trip(values in proptest::collection::vec(0.0f64..1.0, 81), name in "[a-z]{1,8}") {
            let header: Vec<String> = (0..81).map(|i| format!("{}", 380 + 5 * i)).collect();
            let row: Vec<String> = values.iter().map(|v| format!("{v}")).collect();
            let text = format!("name,{}\n{name},{}\n", header.join(","), row.join(","));
            let s = read_spectra_csv(text.as_bytes(), "g.csv", ReflectanceScale::Fraction).unwrap();
            prop_assert_eq!(&s[0].name, &name);
            for (a, b) in s[0].spectrum.0.iter().zip(&values) {
                prop_assert!((a - b).abs() < 1e-15);
            }
        }
    }
}
