//! The Measurement: what every importer produces and every fitter reads (docs/architecture.md,
//! "Measurement JSON"). Per band a reflectance in a stated convention, a radial profile
//! (r in mm, arbitrary-scale value), the fit range [r0, r1] and a quality flag; the sample
//! thickness (or semi-infinite), eta and the provenance of the numbers. Files are validated on
//! load so that a bad file is refused with a message naming the file and what to fix.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Deserializer, Serialize};
use tintlab_model::{Band, BANDS};

use crate::error::{MeasureError, Result};
use crate::fit_range::{auto_fit_range, FitRange, FitRangeOptions};

/// The newest Measurement file format this crate writes and reads.
pub const FORMAT_VERSION: u32 = 1;
/// Silicone's refractive index (paper section 4), used when a file gives none.
pub const DEFAULT_ETA: f64 = 1.41;

/// Which reflectance a number is (docs/architecture.md, "Measurement JSON").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ReflectanceConvention {
    /// The paper's rho of eq. 6: 45-degree light, 0-degree view, Fresnel transmissions divided out.
    #[serde(rename = "device_45_0")]
    Device45_0,
    /// Normal-incidence diffuse reflectance, specular excluded (MC "Rd", a sphere spectrophotometer's SCE).
    #[serde(rename = "normal_diffuse_sce")]
    NormalDiffuseSce,
}

impl ReflectanceConvention {
    pub fn name(self) -> &'static str {
        match self {
            ReflectanceConvention::Device45_0 => "device_45_0",
            ReflectanceConvention::NormalDiffuseSce => "normal_diffuse_sce",
        }
    }
    pub fn parse(s: &str) -> Result<Self> {
        match s.trim() {
            "device_45_0" => Ok(Self::Device45_0),
            "normal_diffuse_sce" => Ok(Self::NormalDiffuseSce),
            other => Err(MeasureError::Invalid(format!(
                "unknown reflectance convention '{other}'; use device_45_0 (the contact device, eq. 6) or normal_diffuse_sce (a spectrophotometer, specular excluded)"
            ))),
        }
    }
}

/// A radial profile: r from the fibre centre in mm (strictly increasing) and the measured value
/// (arbitrary scale: only the shape is fitted). `std_error` is the standard error of each value
/// when the importer could estimate it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Profile {
    pub r_mm: Vec<f64>,
    pub value: Vec<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub std_error: Option<Vec<f64>>,
}

/// r0 <= r <= r1, with a tolerance for radii written out in decimal.
fn in_range(r: f64, r0_mm: f64, r1_mm: f64) -> bool {
    r >= r0_mm - 1e-12 && r <= r1_mm + 1e-12
}

impl Profile {
    pub fn len(&self) -> usize {
        self.r_mm.len()
    }
    pub fn is_empty(&self) -> bool {
        self.r_mm.is_empty()
    }

    /// The points with r0 <= r <= r1 (r, value), e.g. those inside the fit range.
    pub fn points_in(&self, r0_mm: f64, r1_mm: f64) -> (Vec<f64>, Vec<f64>) {
        self.r_mm
            .iter()
            .zip(&self.value)
            .filter(|(r, _)| in_range(**r, r0_mm, r1_mm))
            .map(|(r, v)| (*r, *v))
            .unzip()
    }

    /// The standard errors of the points [`Profile::points_in`] returns; `None` when the
    /// profile has none.
    pub fn std_errors_in(&self, r0_mm: f64, r1_mm: f64) -> Option<Vec<f64>> {
        let se = self.std_error.as_ref()?;
        Some(
            self.r_mm
                .iter()
                .zip(se)
                .filter(|(r, _)| in_range(**r, r0_mm, r1_mm))
                .map(|(_, s)| *s)
                .collect(),
        )
    }

    /// Minimum number of points a profile must have (a line fit needs a few to mean anything).
    pub const MIN_POINTS: usize = 3;

    pub fn validate(&self) -> Result<()> {
        if self.r_mm.len() != self.value.len() {
            return Err(MeasureError::Invalid(format!(
                "profile has {} r_mm values but {} values; give one value per radius",
                self.r_mm.len(),
                self.value.len()
            )));
        }
        crate::limits::check_profile_points(self.r_mm.len(), "the profile")?;
        if self.is_empty() {
            return Err(MeasureError::Invalid(
                "profile is empty; a measurement needs the radial profile (r_mm, value) of every band".into(),
            ));
        }
        if self.len() < Self::MIN_POINTS {
            return Err(MeasureError::Invalid(format!(
                "profile has only {} point(s); at least {} are needed",
                self.len(),
                Self::MIN_POINTS
            )));
        }
        if let Some(se) = &self.std_error {
            if se.len() != self.len() {
                return Err(MeasureError::Invalid(format!(
                    "profile std_error has {} entries for {} points",
                    se.len(),
                    self.len()
                )));
            }
            if let Some((i, x)) = se
                .iter()
                .enumerate()
                .find(|(_, x)| !x.is_finite() || **x < 0.0)
            {
                return Err(MeasureError::Invalid(format!(
                    "profile std_error[{i}] = {x}; standard errors must be finite and >= 0"
                )));
            }
        }
        for (i, r) in self.r_mm.iter().enumerate() {
            if !r.is_finite() || *r < 0.0 {
                return Err(MeasureError::Invalid(format!(
                    "profile r_mm[{i}] = {r}; radii must be finite and >= 0 mm"
                )));
            }
            if i > 0 && *r <= self.r_mm[i - 1] {
                return Err(MeasureError::Invalid(format!(
                    "profile r_mm is not increasing at index {i} ({} mm then {r} mm); list the radii in strictly increasing order without repeats",
                    self.r_mm[i - 1]
                )));
            }
        }
        if let Some((i, v)) = self.value.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(MeasureError::Invalid(format!(
                "profile value[{i}] at r = {} mm is {v}; values must be finite numbers",
                self.r_mm[i]
            )));
        }
        if !self.value.iter().any(|v| *v > 0.0) {
            return Err(MeasureError::Invalid(
                "profile has no positive value; check the capture (LED off? wrong image?)".into(),
            ));
        }
        Ok(())
    }
}

/// How good a band's measurement looks, with the reasons.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum QualityFlag {
    /// Nothing noticed.
    Ok,
    /// Usable, but look at the notes (LED drift, short fit range, clipped points dropped...).
    Warning,
    /// Probably not usable for fitting as it is (no straight part found, too few points...).
    Poor,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Quality {
    pub flag: QualityFlag,
    #[serde(default)]
    pub notes: Vec<String>,
}

impl Default for Quality {
    fn default() -> Self {
        Quality {
            flag: QualityFlag::Ok,
            notes: Vec::new(),
        }
    }
}

impl Quality {
    pub fn warn(&mut self, note: impl Into<String>) {
        if self.flag == QualityFlag::Ok {
            self.flag = QualityFlag::Warning;
        }
        self.notes.push(note.into());
    }
    pub fn poor(&mut self, note: impl Into<String>) {
        self.flag = QualityFlag::Poor;
        self.notes.push(note.into());
    }
}

/// One band of a measurement.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BandMeasurement {
    /// Reflectance in the measurement's convention (dimensionless, 0..1).
    pub reflectance: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reflectance_std_error: Option<f64>,
    pub profile: Profile,
    /// The interval of r over which the diffusion model is fitted (paper Figure 4, eq. 9).
    pub fit_range: FitRange,
    pub quality: Quality,
}

/// A source file the measurement was computed from, with its SHA-256 (hex).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SourceFile {
    pub path: String,
    pub sha256: String,
}

/// Where the numbers come from.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_id: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_id: Option<String>,
    /// Date (and time) of the measurement, ISO 8601 as given by the source.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub date: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub operator: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub device_id: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration_id: Option<String>,
    /// What produced this file (e.g. "tintlab-measure 0.1.0 capture import").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub importer: Option<String>,
    #[serde(default)]
    pub source_files: Vec<SourceFile>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
    /// Diameter of the fibre that lit the profile, mm (0 = a pencil beam at the fibre centre, as
    /// simulators may use); the profile is the pencil-beam profile convolved with that disk.
    /// Absent = not recorded (older files, CSV imports): a fit then uses its
    /// `--fibre-mm`, by default the device's 1 mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fibre_diameter_mm: Option<f64>,
}

/// A measured sample or target (docs/architecture.md, "Measurement JSON").
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Measurement {
    pub format_version: u32,
    pub name: String,
    /// Thickness in mm; `None` (JSON null) = semi-infinite.
    pub thickness_mm: Option<f64>,
    /// Refractive index of the material (JSON may omit it: silicone's 1.41).
    pub eta: f64,
    pub reflectance_convention: ReflectanceConvention,
    /// All five bands, always.
    pub bands: BTreeMap<Band, BandMeasurement>,
    #[serde(default)]
    pub provenance: Provenance,
}

// ---- reading ---------------------------------------------------------------------------------

/// Distinguishes a missing key (outer None) from JSON null (Some(None)).
fn present<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    d: D,
) -> std::result::Result<Option<Option<T>>, D::Error> {
    Option::<T>::deserialize(d).map(Some)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMeasurement {
    #[serde(default)]
    format_version: Option<u32>,
    name: String,
    #[serde(default, deserialize_with = "present")]
    thickness_mm: Option<Option<f64>>,
    #[serde(default)]
    eta: Option<f64>,
    reflectance_convention: String,
    bands: BTreeMap<String, RawBand>,
    #[serde(default)]
    provenance: Provenance,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBand {
    reflectance: f64,
    #[serde(default)]
    reflectance_std_error: Option<f64>,
    profile: Profile,
    #[serde(default)]
    fit_range: Option<FitRange>,
    #[serde(default)]
    quality: Option<Quality>,
}

impl Measurement {
    /// Read and validate a Measurement JSON file.
    pub fn read(path: &Path) -> Result<Measurement> {
        let text = crate::error::read_to_string(path)?;
        Self::from_json_str(&text).map_err(|e| e.in_file(path))
    }

    /// Parse and validate Measurement JSON. Bands without a stored fit range get the automatic
    /// one; errors carry no file name (see [`MeasureError::in_file`]).
    pub fn from_json_str(text: &str) -> Result<Measurement> {
        let raw: RawMeasurement = serde_json::from_str(text).map_err(|e| {
            MeasureError::Invalid(format!("not a valid Measurement JSON document: {e}"))
        })?;
        let version = raw.format_version.unwrap_or(FORMAT_VERSION);
        if version == 0 || version > FORMAT_VERSION {
            return Err(MeasureError::Invalid(format!(
                "format_version {version} is not supported (this tintlab reads version 1 to {FORMAT_VERSION}); update tintlab"
            )));
        }
        let thickness_mm = match raw.thickness_mm {
            None => {
                return Err(MeasureError::Invalid(
                    "\"thickness_mm\" is missing; give the sample thickness in mm, or null for a semi-infinite (very thick) sample".into(),
                ))
            }
            Some(t) => t,
        };
        let reflectance_convention = ReflectanceConvention::parse(&raw.reflectance_convention)?;
        let mut bands = BTreeMap::new();
        for (name, b) in raw.bands {
            let band = Band::parse(&name).ok_or_else(|| {
                MeasureError::Invalid(format!(
                    "unknown band '{name}'; the bands are {}",
                    band_list()
                ))
            })?;
            b.profile
                .validate()
                .map_err(|e| MeasureError::Invalid(format!("band {band}: {e}")))?;
            let fit_range = match b.fit_range {
                Some(f) => f,
                None => {
                    auto_fit_range(&b.profile, &FitRangeOptions::default())
                        .map_err(|e| MeasureError::Invalid(format!("band {band}: {e}")))?
                        .range
                }
            };
            bands.insert(
                band,
                BandMeasurement {
                    reflectance: b.reflectance,
                    reflectance_std_error: b.reflectance_std_error,
                    profile: b.profile,
                    fit_range,
                    quality: b.quality.unwrap_or_default(),
                },
            );
        }
        let mut provenance = raw.provenance;
        // Imports of the tintlab simulator's captures from before it modelled the fibre (no
        // recorded fibre, the simulator's device id): those profiles are a pencil beam's, as the
        // manifest rule says (crate::manifest::ValidManifest::fibre_diameter_mm).
        if provenance.fibre_diameter_mm.is_none()
            && provenance.device_id.as_deref() == Some(crate::manifest::SIMULATOR_DEVICE_ID)
            && provenance
                .importer
                .as_deref()
                .is_some_and(|i| i.contains("capture import"))
        {
            provenance.fibre_diameter_mm = Some(0.0);
            provenance.notes.push(format!(
                "no fibre_diameter_mm recorded for a capture of \"{}\": a tintlab simulator capture from before it modelled the fibre, taken as a pencil beam (0 mm)",
                crate::manifest::SIMULATOR_DEVICE_ID
            ));
        }
        let m = Measurement {
            format_version: version,
            name: raw.name,
            thickness_mm,
            eta: raw.eta.unwrap_or(DEFAULT_ETA),
            reflectance_convention,
            bands,
            provenance,
        };
        m.validate()?;
        Ok(m)
    }

    /// Check everything a fitter relies on. Import paths call this before writing a file.
    pub fn validate(&self) -> Result<()> {
        if self.name.trim().is_empty() {
            return Err(MeasureError::Invalid(
                "\"name\" is empty; name the sample or target".into(),
            ));
        }
        if let Some(d) = self.thickness_mm {
            tintlab_model::check_thickness_mm(d)
                .map_err(|e| MeasureError::Invalid(format!("thickness_mm: {e}")))?;
        }
        if !(self.eta.is_finite() && (1.0..3.0).contains(&self.eta)) {
            return Err(MeasureError::Invalid(format!(
                "eta = {}; a refractive index between 1 and 3 is expected (silicone: 1.41)",
                self.eta
            )));
        }
        if let Some(d) = self.provenance.fibre_diameter_mm {
            if !(d.is_finite() && (0.0..=crate::manifest::MAX_FIBRE_DIAMETER_MM).contains(&d)) {
                return Err(MeasureError::Invalid(format!(
                    "provenance.fibre_diameter_mm = {d}; give the profile fibre's diameter in mm (the device's: {} mm; 0 = pencil beam, at most {} mm), or leave it out",
                    crate::manifest::DEVICE_FIBRE_DIAMETER_MM,
                    crate::manifest::MAX_FIBRE_DIAMETER_MM
                )));
            }
        }
        let missing: Vec<&str> = BANDS
            .iter()
            .filter(|b| !self.bands.contains_key(b))
            .map(|b| b.name())
            .collect();
        if !missing.is_empty() {
            return Err(MeasureError::Invalid(format!(
                "missing band(s) {}; a measurement needs all five bands ({})",
                missing.join(", "),
                band_list()
            )));
        }
        for (band, b) in &self.bands {
            if !(b.reflectance.is_finite() && (0.0..=MAX_REFLECTANCE).contains(&b.reflectance)) {
                return Err(MeasureError::Invalid(format!(
                    "band {band}: reflectance = {}; expected a fraction (0.61, not 61 %) between 0 and {MAX_REFLECTANCE} (a white, thick sample reads slightly above 1 against the grey standard)",
                    b.reflectance
                )));
            }
            b.profile
                .validate()
                .map_err(|e| MeasureError::Invalid(format!("band {band}: {e}")))?;
            b.fit_range
                .validate_for(&b.profile)
                .map_err(|e| MeasureError::Invalid(format!("band {band}: {e}")))?;
        }
        Ok(())
    }

    pub fn band(&self, band: Band) -> &BandMeasurement {
        // validate() guarantees all five bands; construct only through it.
        &self.bands[&band]
    }

    pub fn to_json_string(&self) -> String {
        serde_json::to_string_pretty(self).expect("a Measurement always serialises")
    }

    /// Validate, then write pretty JSON.
    pub fn write(&self, path: &Path) -> Result<()> {
        self.validate().map_err(|e| e.in_file(path))?;
        let out = tintlab_files::Output::new(path, tintlab_files::Overwrite::Replace);
        let text = self.to_json_string() + "\n";
        Ok(tintlab_files::write_output_bytes(&out, text.as_bytes())?)
    }
}

/// The largest reflectance a Measurement may record: relative to the calibration target, a
/// white and thick translucent sample reads a few percent above 1; twice the standard is no
/// measurement.
pub const MAX_REFLECTANCE: f64 = 2.0;

pub(crate) fn band_list() -> String {
    BANDS
        .iter()
        .map(|b| b.name())
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profile_json() -> String {
        let r: Vec<f64> = (0..60).map(|i| 0.9 + 0.1 * i as f64).collect();
        let v: Vec<f64> = r.iter().map(|r| (-1.2 * r).exp() / r).collect();
        serde_json::json!({"r_mm": r, "value": v}).to_string()
    }

    fn doc(thickness: &str, convention: &str, bands: &[&str]) -> String {
        let p = profile_json();
        let bands: Vec<String> = bands
            .iter()
            .map(|b| format!("\"{b}\": {{\"reflectance\": 0.5, \"profile\": {p}}}"))
            .collect();
        format!(
            "{{\"name\": \"t\", {thickness} \"reflectance_convention\": \"{convention}\", \"bands\": {{{}}}}}",
            bands.join(",")
        )
    }

    const ALL: [&str; 5] = ["blue", "cyan", "green", "orange", "red"];

    #[test]
    fn architecture_example_shape_parses_and_round_trips() {
        let m = Measurement::from_json_str(&doc("\"thickness_mm\": 10.0,", "device_45_0", &ALL))
            .unwrap();
        assert_eq!(m.thickness_mm, Some(10.0));
        assert_eq!(m.eta, DEFAULT_ETA);
        let again = Measurement::from_json_str(&m.to_json_string()).unwrap();
        assert_eq!(m, again);
        let semi =
            Measurement::from_json_str(&doc("\"thickness_mm\": null,", "normal_diffuse_sce", &ALL))
                .unwrap();
        assert_eq!(semi.thickness_mm, None);
        assert!(semi.to_json_string().contains("\"thickness_mm\": null"));
    }

    #[test]
    fn bad_documents_say_what_is_wrong() {
        let cases = [
            (doc("", "device_45_0", &ALL), "\"thickness_mm\" is missing"),
            (
                doc("\"thickness_mm\": 0,", "device_45_0", &ALL),
                "the thickness must be > 0 mm",
            ),
            (
                doc("\"thickness_mm\": -2,", "device_45_0", &ALL),
                "the thickness must be > 0 mm",
            ),
            (
                doc("\"thickness_mm\": 5,", "device_0_45", &ALL),
                "unknown reflectance convention 'device_0_45'",
            ),
            (
                doc("\"thickness_mm\": 5,", "device_45_0", &ALL[..4]),
                "missing band(s) red",
            ),
            (
                doc(
                    "\"thickness_mm\": 5,",
                    "device_45_0",
                    &["blue", "cyan", "green", "orange", "rouge"],
                ),
                "unknown band 'rouge'",
            ),
        ];
        for (text, want) in cases {
            let err = Measurement::from_json_str(&text).unwrap_err().to_string();
            assert!(err.contains(want), "expected '{want}' in: {err}");
        }
    }

    #[test]
    fn profile_errors() {
        let p = |r: Vec<f64>, v: Vec<f64>| {
            Profile {
                r_mm: r,
                value: v,
                std_error: None,
            }
            .validate()
            .unwrap_err()
            .to_string()
        };
        assert!(p(vec![], vec![]).contains("profile is empty"));
        assert!(p(vec![1.0, 2.0, 2.0], vec![1.0, 0.5, 0.2]).contains("not increasing at index 2"));
        assert!(p(vec![1.0, 0.5, 2.0], vec![1.0, 0.5, 0.2]).contains("not increasing at index 1"));
        assert!(p(vec![1.0, 2.0, 3.0], vec![1.0, f64::NAN, 0.2]).contains("value[1]"));
        assert!(p(vec![1.0, 2.0, 3.0], vec![1.0, 0.5]).contains("3 r_mm values but 2 values"));
    }
}
