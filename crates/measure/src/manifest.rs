//! The capture manifest: the small file (`capture.toml` or `capture.json`) in a device capture
//! folder that names, per band, the profile and reflectance images, the calibration capture,
//! the device geometry and the calibration target's reflectance. docs/guide.md ("Device
//! captures") documents it and docs/architecture.md ("Capture manifest") lists its fields; [`CaptureManifest::example_toml`] is that example and is
//! checked by a test. Image paths are relative to the manifest's folder.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Deserializer, Serialize};
use tintlab_model::{Band, BANDS};

use crate::error::{MeasureError, Result};
use crate::hdr::CameraSettings;
use crate::image::Rect;
use crate::measurement::band_list;

pub const MANIFEST_VERSION: u32 = 1;
/// The device id the tintlab simulator writes. Its captures from before `fibre_diameter_mm`
/// existed were rendered with a pencil beam at the fibre centre.
pub const SIMULATOR_DEVICE_ID: &str = "simulated-contact-device";
/// The paper's device's profile fibre, mm (section 5).
pub const DEVICE_FIBRE_DIAMETER_MM: f64 = tintlab_optics::fibre::DEFAULT_FIBRE_DIAMETER_MM;
/// Largest fibre diameter accepted, mm (a typo guard: the paper's is 1 mm).
pub const MAX_FIBRE_DIAMETER_MM: f64 = 20.0;
/// File names the importer looks for in a capture folder, in this order.
pub const MANIFEST_NAMES: [&str; 2] = ["capture.toml", "capture.json"];

/// Where one HDR image comes from: an OpenEXR file, or an exposure stack of 16-bit frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ImageSource {
    Exr(String),
    Stack { frames: Vec<FrameSpec> },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameSpec {
    pub file: String,
    pub exposure_s: f64,
}

impl ImageSource {
    /// The files this source reads, as written in the manifest.
    pub fn files(&self) -> Vec<&str> {
        match self {
            ImageSource::Exr(f) => vec![f.as_str()],
            ImageSource::Stack { frames } => frames.iter().map(|f| f.file.as_str()).collect(),
        }
    }
}

/// Which way the scanline runs from the fibre (the image column index grows with "+x").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ScanDirection {
    #[serde(rename = "+x")]
    PlusX,
    #[serde(rename = "-x")]
    MinusX,
}

fn default_direction() -> ScanDirection {
    ScanDirection::PlusX
}
fn default_width() -> usize {
    5
}
fn default_first_usable() -> f64 {
    0.9
}

/// Device geometry, in pixels of the camera image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
    /// Size of one pixel on the sample plane, mm.
    pub mm_per_px: f64,
    /// Centre of the profile fibre (x, y), pixels (may lie under the housing, but inside the frame).
    pub fibre_px: [f64; 2],
    /// Row of the scanline's centre; default: the fibre's row.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scanline_row: Option<usize>,
    /// Rows averaged around the scanline row (odd numbers centre exactly).
    #[serde(default = "default_width")]
    pub scanline_width_px: usize,
    #[serde(default = "default_direction")]
    pub scan_direction: ScanDirection,
    /// Distance from the fibre centre to the first usable point, mm (0.9 in the paper's device).
    #[serde(default = "default_first_usable")]
    pub first_usable_mm: f64,
    /// Ignore the profile beyond this distance, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_r_mm: Option<f64>,
    /// Diameter of the profile fibre's core in contact with the sample, mm: the profile is the
    /// pencil-beam profile convolved with this disk. 0 = an ideal pencil beam
    /// (simulated captures only). Absent: see [`ValidManifest::fibre_diameter_mm`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fibre_diameter_mm: Option<f64>,
    /// The ~1 cm^2 patch of the sample averaged for reflectance (paper section 5).
    pub sample_patch: Rect,
    /// The reflectance standards always in view (four in the paper), for LED drift.
    pub reference_patches: Vec<Rect>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub id: Option<String>,
    /// The grey target's reported 0/45 reflectance per band (eq. 5, rho_c).
    pub target_reflectance: BTreeMap<String, f64>,
    /// The target's reflectance capture per band.
    pub images: BTreeMap<String, ImageSource>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BandCapture {
    pub profile: ImageSource,
    pub reflectance: ImageSource,
    /// Manual fit range [r0, r1] in mm, overriding the automatic one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit_range_mm: Option<[f64; 2]>,
}

/// A thickness in mm, or semi-infinite.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ThicknessSpec {
    Mm(f64),
    Text(String),
}

impl ThicknessSpec {
    /// `None` = semi-infinite.
    pub fn to_mm(&self) -> Result<Option<f64>> {
        match self {
            ThicknessSpec::Mm(d) if d.is_finite() && *d > 0.0 => Ok(Some(*d)),
            ThicknessSpec::Mm(d) => Err(MeasureError::Invalid(format!(
                "thickness_mm = {d}; give the sample thickness as a positive number of mm, or \"semi-infinite\""
            ))),
            ThicknessSpec::Text(t) if ["semi-infinite", "inf", "infinite"].contains(&t.trim().to_ascii_lowercase().as_str()) => Ok(None),
            ThicknessSpec::Text(t) => Err(MeasureError::Invalid(format!(
                "thickness_mm = \"{t}\"; give a positive number of mm, or \"semi-infinite\""
            ))),
        }
    }
}

fn present<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    d: D,
) -> std::result::Result<Option<Option<T>>, D::Error> {
    Option::<T>::deserialize(d).map(Some)
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaptureManifest {
    #[serde(default = "default_version")]
    pub format_version: u32,
    pub name: String,
    /// Required; JSON null or "semi-infinite" for a very thick sample.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub thickness_mm: Option<Option<ThicknessSpec>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eta: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_id: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_id: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub date: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub operator: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub device_id: Option<String>,
    #[serde(default)]
    pub camera: CameraSettings,
    pub geometry: Geometry,
    pub calibration: Calibration,
    pub bands: BTreeMap<String, BandCapture>,
}

fn default_version() -> u32 {
    MANIFEST_VERSION
}

/// A manifest checked as far as it can be without opening its images.
#[derive(Debug, Clone)]
pub struct ValidManifest {
    pub manifest: CaptureManifest,
    /// The manifest file itself.
    pub path: PathBuf,
    pub thickness_mm: Option<f64>,
    pub eta: f64,
    pub bands: BTreeMap<Band, BandCapture>,
    pub calibration_images: BTreeMap<Band, ImageSource>,
    pub calibration_reflectance: BTreeMap<Band, f64>,
    /// The profile source, mm (0 = pencil beam), with the manifest's default applied.
    pub fibre_diameter_mm: f64,
    /// Why the diameter was not read from the manifest, when it was not.
    pub fibre_note: Option<String>,
}

impl ValidManifest {
    /// The directory image paths are relative to.
    pub fn dir(&self) -> PathBuf {
        self.path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default()
    }
    /// The path of an image the manifest names. Names are relative to the capture folder and
    /// may not leave it: no absolute paths or `..` (refused when the manifest is validated), and
    /// no symlinks pointing outside the folder (refused here, when the file is opened).
    pub fn resolve(&self, file: &str) -> Result<PathBuf> {
        let dir = self.dir();
        let path = dir.join(file);
        let base = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir.as_path()
        };
        if let (Ok(real), Ok(real_dir)) = (path.canonicalize(), base.canonicalize()) {
            if !real.starts_with(&real_dir) {
                return Err(MeasureError::file(
                    &self.path,
                    format!(
                        "image \"{file}\" leads outside the capture folder (to {}); a capture names only files inside its own folder: copy the image into it",
                        real.display()
                    ),
                ));
            }
        }
        Ok(path)
    }
}

impl CaptureManifest {
    /// Find the manifest in a capture folder.
    pub fn find_in(dir: &Path) -> Result<PathBuf> {
        MANIFEST_NAMES
            .iter()
            .map(|n| dir.join(n))
            .find(|p| p.is_file())
            .ok_or_else(|| {
                MeasureError::file(
                    dir,
                    format!(
                        "no capture manifest in this folder; add {} (see docs/guide.md, Device captures)",
                        MANIFEST_NAMES.join(" or ")
                    ),
                )
            })
    }

    /// Read, parse (TOML or JSON by extension) and validate a manifest file.
    pub fn read(path: &Path) -> Result<ValidManifest> {
        let text = crate::error::read_to_string(path)?;
        let json = crate::image::extension(path) == "json";
        Self::parse(&text, json)
            .and_then(|m| m.validate(path))
            .map_err(|e| e.in_file(path))
    }

    /// Parse manifest text; never panics, whatever the input.
    pub fn parse(text: &str, json: bool) -> Result<CaptureManifest> {
        if json {
            serde_json::from_str(text).map_err(|e| {
                MeasureError::Invalid(format!("not a valid capture manifest (JSON): {e}"))
            })
        } else {
            toml::from_str(text).map_err(|e| {
                MeasureError::Invalid(format!("not a valid capture manifest (TOML): {e}"))
            })
        }
    }

    pub fn validate(self, path: &Path) -> Result<ValidManifest> {
        let inv = |m: String| MeasureError::Invalid(m);
        if self.format_version == 0 || self.format_version > MANIFEST_VERSION {
            return Err(inv(format!(
                "format_version {} is not supported (this tintlab reads 1 to {MANIFEST_VERSION})",
                self.format_version
            )));
        }
        if self.name.trim().is_empty() {
            return Err(inv("\"name\" is empty; name the sample or target".into()));
        }
        let thickness_mm =
            match &self.thickness_mm {
                None => return Err(inv(
                    "thickness_mm is missing; give the sample thickness in mm, or thickness_mm = \"semi-infinite\" for a very thick sample"
                        .into(),
                )),
                Some(None) => None,
                Some(Some(t)) => t.to_mm()?,
            };
        let eta = self.eta.unwrap_or(crate::measurement::DEFAULT_ETA);
        if !(eta.is_finite() && (1.0..3.0).contains(&eta)) {
            return Err(inv(format!(
                "eta = {eta}; a refractive index between 1 and 3 is expected (silicone: 1.41)"
            )));
        }
        self.camera.validate()?;
        let g = &self.geometry;
        if !(g.mm_per_px.is_finite() && g.mm_per_px > 0.0) {
            return Err(inv(format!(
                "geometry.mm_per_px = {}; give the pixel size on the sample in mm (> 0)",
                g.mm_per_px
            )));
        }
        if !(g.fibre_px.iter().all(|v| v.is_finite())) {
            return Err(inv(
                "geometry.fibre_px must be two finite pixel coordinates [x, y]".into(),
            ));
        }
        if g.scanline_width_px == 0 {
            return Err(inv(
                "geometry.scanline_width_px = 0; average at least one row".into(),
            ));
        }
        if !(g.first_usable_mm.is_finite() && g.first_usable_mm >= 0.0) {
            return Err(inv(format!(
                "geometry.first_usable_mm = {}; must be >= 0 mm",
                g.first_usable_mm
            )));
        }
        if let Some(m) = g.max_r_mm {
            if !(m.is_finite() && m > g.first_usable_mm) {
                return Err(inv(format!(
                    "geometry.max_r_mm = {m}; must exceed first_usable_mm ({} mm)",
                    g.first_usable_mm
                )));
            }
        }
        if let Some(d) = g.fibre_diameter_mm {
            if !(d.is_finite() && (0.0..=MAX_FIBRE_DIAMETER_MM).contains(&d)) {
                return Err(inv(format!(
                    "geometry.fibre_diameter_mm = {d}; give the profile fibre's diameter in mm (the paper's device: {DEVICE_FIBRE_DIAMETER_MM} mm; 0 = pencil beam, at most {MAX_FIBRE_DIAMETER_MM} mm)"
                )));
            }
        }
        let (fibre_diameter_mm, fibre_note) = match g.fibre_diameter_mm {
            Some(d) => (d, None),
            // tintlab's simulator writes the field since it renders the fibre disk; before, it
            // rendered a pencil beam and wrote no field.
            None if self.device_id.as_deref() == Some(SIMULATOR_DEVICE_ID) => (
                0.0,
                Some(format!(
                    "geometry.fibre_diameter_mm is absent and device_id is \"{SIMULATOR_DEVICE_ID}\": a capture of the tintlab simulator from before it modelled the fibre, taken as a pencil beam (0 mm)"
                )),
            ),
            None => (
                DEVICE_FIBRE_DIAMETER_MM,
                Some(format!(
                    "geometry.fibre_diameter_mm is absent: taken as the device's {DEVICE_FIBRE_DIAMETER_MM} mm fibre"
                )),
            ),
        };
        if g.reference_patches.is_empty() {
            return Err(inv(
                "geometry.reference_patches is empty; list the reflectance standards in view (the paper's device has four)".into(),
            ));
        }
        let bands = per_band(self.bands.clone(), "bands")?;
        let calibration_images = per_band(self.calibration.images.clone(), "calibration.images")?;
        let calibration_reflectance = per_band(
            self.calibration.target_reflectance.clone(),
            "calibration.target_reflectance",
        )?;
        for (b, r) in &calibration_reflectance {
            if !(r.is_finite() && *r > 0.0 && *r <= 1.0) {
                return Err(inv(format!(
                    "calibration.target_reflectance.{b} = {r}; give the grey target's reported reflectance as a fraction in (0, 1]"
                )));
            }
        }
        for (b, c) in &bands {
            if let Some([r0, r1]) = c.fit_range_mm {
                if !(r0.is_finite() && r1.is_finite() && r0 < r1) {
                    return Err(inv(format!(
                        "bands.{b}.fit_range_mm = [{r0}, {r1}]; give [r0, r1] in mm with r0 < r1"
                    )));
                }
            }
            for src in [&c.profile, &c.reflectance] {
                check_source(src, &format!("bands.{b}"))?;
            }
        }
        for (b, src) in &calibration_images {
            check_source(src, &format!("calibration.images.{b}"))?;
        }
        let images: usize = bands
            .values()
            .flat_map(|c| [&c.profile, &c.reflectance])
            .chain(calibration_images.values())
            .map(|src| match src {
                ImageSource::Exr(_) => 1,
                ImageSource::Stack { frames } => frames.len(),
            })
            .sum();
        if images > crate::limits::MAX_IMAGES_PER_CAPTURE {
            return Err(inv(format!(
                "the manifest names {images} images, over tintlab's limit of {} images per capture",
                crate::limits::MAX_IMAGES_PER_CAPTURE
            )));
        }
        Ok(ValidManifest {
            path: path.to_path_buf(),
            thickness_mm,
            eta,
            bands,
            calibration_images,
            calibration_reflectance,
            fibre_diameter_mm,
            fibre_note,
            manifest: self,
        })
    }

    /// The documented example manifest (`data/examples/capture.toml`, which the docs link to).
    pub fn example_toml() -> &'static str {
        include_str!("../../../data/examples/capture.toml")
    }
}

/// An image name must stay inside the capture folder: relative, without `..`.
fn check_name(file: &str, at: &str) -> Result<()> {
    use std::path::Component;
    let p = Path::new(file);
    let escapes = p.components().any(|c| {
        matches!(
            c,
            Component::ParentDir | Component::RootDir | Component::Prefix(_)
        )
    });
    if escapes {
        return Err(MeasureError::Invalid(format!(
            "{at}: image \"{file}\" is not inside the capture folder; name images relative to the folder, without .. or a leading /"
        )));
    }
    Ok(())
}

fn check_source(src: &ImageSource, at: &str) -> Result<()> {
    match src {
        ImageSource::Exr(f) => check_name(f, at)?,
        ImageSource::Stack { frames } => {
            for f in frames {
                check_name(&f.file, at)?;
            }
        }
    }
    match src {
        ImageSource::Exr(f) if f.trim().is_empty() => Err(MeasureError::Invalid(format!(
            "{at}: empty image file name"
        ))),
        ImageSource::Stack { frames } if frames.is_empty() => Err(MeasureError::Invalid(format!(
            "{at}: the exposure stack lists no frames"
        ))),
        ImageSource::Stack { frames } => {
            for f in frames {
                if !(f.exposure_s.is_finite() && f.exposure_s > 0.0) {
                    return Err(MeasureError::Invalid(format!(
                        "{at}: frame {} has exposure_s = {}; give the exposure time in seconds (> 0)",
                        f.file, f.exposure_s
                    )));
                }
            }
            Ok(())
        }
        _ => Ok(()),
    }
}

/// Turn a map keyed by band name into one keyed by Band, requiring all five and no others.
fn per_band<T>(map: BTreeMap<String, T>, what: &str) -> Result<BTreeMap<Band, T>> {
    let mut out = BTreeMap::new();
    for (name, v) in map {
        let b = Band::parse(&name).ok_or_else(|| {
            MeasureError::Invalid(format!(
                "{what}: unknown band '{name}'; the bands are {}",
                band_list()
            ))
        })?;
        out.insert(b, v);
    }
    let missing: Vec<&str> = BANDS
        .iter()
        .filter(|b| !out.contains_key(b))
        .map(|b| b.name())
        .collect();
    if !missing.is_empty() {
        return Err(MeasureError::Invalid(format!(
            "{what}: missing band(s) {}; a capture needs all five bands ({})",
            missing.join(", "),
            band_list()
        )));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_documented_example_is_valid() {
        let m = CaptureManifest::parse(CaptureManifest::example_toml(), false).unwrap();
        let v = m.validate(Path::new("capture.toml")).unwrap();
        assert_eq!(v.thickness_mm, Some(10.0));
        assert_eq!((v.fibre_diameter_mm, v.fibre_note.is_none()), (1.0, true));
        assert!(matches!(
            v.bands[&Band::Blue].reflectance,
            ImageSource::Stack { .. }
        ));
        assert!(matches!(v.bands[&Band::Blue].profile, ImageSource::Exr(_)));
        // JSON spelling of the same manifest parses to the same value.
        let json = serde_json::to_string(&v.manifest).unwrap();
        assert_eq!(CaptureManifest::parse(&json, true).unwrap(), v.manifest);
    }

    #[test]
    fn missing_pieces_are_named() {
        let base = CaptureManifest::example_toml();
        let cases = [
            (
                base.replace("thickness_mm = 10.0", "# no thickness"),
                "thickness_mm is missing",
            ),
            (
                base.replace("thickness_mm = 10.0", "thickness_mm = -1.0"),
                "positive number of mm",
            ),
            (
                base.replace("[bands.red]", "[bands.rouge]"),
                "unknown band 'rouge'",
            ),
            (
                base.replace(", red = 0.5", ""),
                "calibration.target_reflectance: missing band(s) red",
            ),
            (
                base.replace("mm_per_px = 0.05", "mm_per_px = 0"),
                "mm_per_px = 0",
            ),
            (
                base.replace("mm_per_px", "mm_per_pixel"),
                "unknown field `mm_per_pixel`",
            ),
            (
                base.replace("fibre_diameter_mm = 1.0", "fibre_diameter_mm = -1.0"),
                "geometry.fibre_diameter_mm = -1",
            ),
        ];
        for (text, want) in cases {
            let err = CaptureManifest::parse(&text, false)
                .and_then(|m| m.validate(Path::new("c.toml")))
                .unwrap_err()
                .to_string();
            assert!(err.contains(want), "expected '{want}' in: {err}");
        }
        let semi = base.replace("thickness_mm = 10.0", "thickness_mm = \"semi-infinite\"");
        assert_eq!(
            CaptureManifest::parse(&semi, false)
                .unwrap()
                .validate(Path::new("c"))
                .unwrap()
                .thickness_mm,
            None
        );
    }
}
