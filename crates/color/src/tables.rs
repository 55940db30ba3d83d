//! The CIE tables (colour matching functions of the 1931 2-degree and 1964 10-degree observers,
//! relative spectral power of illuminants D65, D50 and A), embedded from `data/color/` (see its
//! README for the sources), and the Planckian (blackbody) illuminant computed from Planck's law.

use crate::grid::{Spectrum, N_SAMPLES, START_NM, STEP_NM};
use crate::ColorError;
use serde::Deserialize;
use std::sync::OnceLock;

const CMFS_JSON: &str = include_str!("../../../data/color/cie_cmfs.json");
const ILLUMINANTS_JSON: &str = include_str!("../../../data/color/illuminants.json");

/// Second radiation constant c2 = 1.4388e-2 m K (ITS-90), as CIE 015:2018 prescribes for
/// Planckian radiators; expressed in nm K.
pub const PLANCK_C2_NM_K: f64 = 1.4388e7;

/// A CIE standard colorimetric observer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Observer {
    /// CIE 1931 2-degree standard observer.
    Cie1931TwoDegree,
    /// CIE 1964 10-degree supplementary standard observer.
    Cie1964TenDegree,
}

impl Observer {
    pub fn label(self) -> &'static str {
        match self {
            Observer::Cie1931TwoDegree => "CIE 1931 2°",
            Observer::Cie1964TenDegree => "CIE 1964 10°",
        }
    }
}

impl std::str::FromStr for Observer {
    type Err = ColorError;
    fn from_str(s: &str) -> Result<Observer, ColorError> {
        match s
            .trim()
            .to_ascii_lowercase()
            .trim_end_matches('°')
            .trim_end_matches("deg")
        {
            "2" | "cie1931" | "1931" | "cie1931_2" => Ok(Observer::Cie1931TwoDegree),
            "10" | "cie1964" | "1964" | "cie1964_10" => Ok(Observer::Cie1964TenDegree),
            _ => Err(ColorError::UnknownObserver(s.to_string())),
        }
    }
}

impl std::fmt::Display for Observer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.label())
    }
}

/// An illuminant the colour is computed under.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Illuminant {
    D65,
    D50,
    A,
    /// A Planckian radiator at this temperature (kelvin).
    Blackbody {
        kelvin: f64,
    },
}

impl Illuminant {
    /// A blackbody illuminant, refusing temperatures outside 500-25000 K.
    pub fn blackbody(kelvin: f64) -> Result<Illuminant, ColorError> {
        if !(500.0..=25000.0).contains(&kelvin) {
            return Err(ColorError::BlackbodyTemperature(kelvin));
        }
        Ok(Illuminant::Blackbody { kelvin })
    }

    /// Relative spectral power on the grid (arbitrary scale; the colorimeter normalises).
    pub fn spd(self) -> Spectrum {
        let t = tables();
        match self {
            Illuminant::D65 => t.d65,
            Illuminant::D50 => t.d50,
            Illuminant::A => t.a,
            Illuminant::Blackbody { kelvin } => planck_relative(kelvin),
        }
    }

    pub fn label(self) -> String {
        match self {
            Illuminant::D65 => "D65".into(),
            Illuminant::D50 => "D50".into(),
            Illuminant::A => "A".into(),
            Illuminant::Blackbody { kelvin } => format!("blackbody {kelvin} K"),
        }
    }
}

impl std::str::FromStr for Illuminant {
    type Err = ColorError;
    /// Accepts `D65`, `D50`, `A`, `4700K`, `4700 K`, `blackbody:4700` (case-insensitive).
    fn from_str(s: &str) -> Result<Illuminant, ColorError> {
        let t = s.trim().to_ascii_lowercase();
        match t.as_str() {
            "d65" => return Ok(Illuminant::D65),
            "d50" => return Ok(Illuminant::D50),
            "a" => return Ok(Illuminant::A),
            _ => {}
        }
        let num = t
            .strip_prefix("blackbody:")
            .or_else(|| t.strip_prefix("blackbody"))
            .unwrap_or(&t)
            .trim()
            .trim_end_matches('k')
            .trim();
        match num.parse::<f64>() {
            Ok(k) if k.is_finite() => Illuminant::blackbody(k),
            _ => Err(ColorError::UnknownIlluminant(s.to_string())),
        }
    }
}

impl std::fmt::Display for Illuminant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.label())
    }
}

/// Planck's law, spectral radiant exitance up to a constant: lambda^-5 / (exp(c2 / (lambda T)) - 1),
/// normalised to 100 at 560 nm as CIE 015:2018 does for illuminant A.
pub fn planck_relative(kelvin: f64) -> Spectrum {
    let m = |w_nm: f64| w_nm.powi(-5) / (PLANCK_C2_NM_K / (w_nm * kelvin)).exp_m1();
    let norm = 100.0 / m(560.0);
    Spectrum::from_fn(|w| m(w) * norm)
}

/// Colour matching functions x̄, ȳ, z̄ on the grid.
#[derive(Debug, Clone)]
pub struct Cmfs {
    pub x: [f64; N_SAMPLES],
    pub y: [f64; N_SAMPLES],
    pub z: [f64; N_SAMPLES],
}

pub fn cmfs(observer: Observer) -> &'static Cmfs {
    let t = tables();
    match observer {
        Observer::Cie1931TwoDegree => &t.cie1931,
        Observer::Cie1964TenDegree => &t.cie1964,
    }
}

struct Tables {
    cie1931: Cmfs,
    cie1964: Cmfs,
    d65: Spectrum,
    d50: Spectrum,
    a: Spectrum,
}

#[derive(Deserialize)]
struct GridHeader {
    start_nm: f64,
    step_nm: f64,
    count: usize,
}

#[derive(Deserialize)]
struct CmfsFile {
    #[serde(flatten)]
    grid: GridHeader,
    observers: std::collections::BTreeMap<String, CmfsEntry>,
}

#[derive(Deserialize)]
struct CmfsEntry {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
}

#[derive(Deserialize)]
struct IlluminantsFile {
    #[serde(flatten)]
    grid: GridHeader,
    illuminants: std::collections::BTreeMap<String, Vec<f64>>,
}

/// Check that a data file was written for this crate's grid.
pub(crate) fn check_grid(
    start_nm: f64,
    step_nm: f64,
    count: usize,
    what: &str,
) -> Result<(), ColorError> {
    if start_nm != START_NM || step_nm != STEP_NM || count != N_SAMPLES {
        return Err(ColorError::Invalid(format!(
            "{what} is sampled {start_nm} nm + {step_nm} nm x {count}; tintlab needs 380 nm + 5 nm x 81 (380-780 nm)"
        )));
    }
    Ok(())
}

fn parse_tables() -> Result<Tables, ColorError> {
    let c: CmfsFile = serde_json::from_str(CMFS_JSON).map_err(|source| ColorError::Json {
        what: "data/color/cie_cmfs.json".into(),
        source,
    })?;
    check_grid(
        c.grid.start_nm,
        c.grid.step_nm,
        c.grid.count,
        "data/color/cie_cmfs.json",
    )?;
    let obs = |key: &str| -> Result<Cmfs, ColorError> {
        let e = c
            .observers
            .get(key)
            .ok_or_else(|| ColorError::Invalid(format!("cie_cmfs.json lacks {key}")))?;
        Ok(Cmfs {
            x: Spectrum::from_slice(&e.x, key)?.0,
            y: Spectrum::from_slice(&e.y, key)?.0,
            z: Spectrum::from_slice(&e.z, key)?.0,
        })
    };
    let i: IlluminantsFile =
        serde_json::from_str(ILLUMINANTS_JSON).map_err(|source| ColorError::Json {
            what: "data/color/illuminants.json".into(),
            source,
        })?;
    check_grid(
        i.grid.start_nm,
        i.grid.step_nm,
        i.grid.count,
        "data/color/illuminants.json",
    )?;
    let ill = |key: &str| -> Result<Spectrum, ColorError> {
        let v = i
            .illuminants
            .get(key)
            .ok_or_else(|| ColorError::Invalid(format!("illuminants.json lacks {key}")))?;
        Spectrum::from_slice(v, key)
    };
    Ok(Tables {
        cie1931: obs("cie1931_2deg")?,
        cie1964: obs("cie1964_10deg")?,
        d65: ill("D65")?,
        d50: ill("D50")?,
        a: ill("A")?,
    })
}

fn tables() -> &'static Tables {
    static TABLES: OnceLock<Tables> = OnceLock::new();
    // The tables are compiled in and checked by the tests: a failure here is a build defect,
    // not a user error.
    TABLES.get_or_init(|| parse_tables().expect("embedded CIE tables in data/color/ are malformed"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::wavelength_nm;

    #[test]
    fn embedded_tables_parse() {
        parse_tables().unwrap();
        // CIE 015 tables: ȳ(555 nm) = 1.0 for the 2-degree observer.
        let i555 = ((555.0 - START_NM) / STEP_NM) as usize;
        assert_eq!(wavelength_nm(i555), 555.0);
        assert!((cmfs(Observer::Cie1931TwoDegree).y[i555] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn parses_illuminant_names() {
        assert_eq!("d65".parse::<Illuminant>().unwrap(), Illuminant::D65);
        assert_eq!("A".parse::<Illuminant>().unwrap(), Illuminant::A);
        assert_eq!(
            "4700K".parse::<Illuminant>().unwrap(),
            Illuminant::Blackbody { kelvin: 4700.0 }
        );
        assert_eq!(
            "blackbody:4700".parse::<Illuminant>().unwrap(),
            Illuminant::Blackbody { kelvin: 4700.0 }
        );
        assert!("F2".parse::<Illuminant>().is_err());
        assert!("100K".parse::<Illuminant>().is_err());
        assert_eq!(
            "10".parse::<Observer>().unwrap(),
            Observer::Cie1964TenDegree
        );
        assert_eq!(
            "2deg".parse::<Observer>().unwrap(),
            Observer::Cie1931TwoDegree
        );
    }
}
