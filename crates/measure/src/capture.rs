//! Import of a device capture folder (paper section 5): load or merge the HDR images, check
//! them against the geometry, compute each band's reflectance by eq. 6 with the reference-patch
//! LED-drift correction, extract the profile along the scanline, choose the fit range, and
//! flag what looks wrong. The profile fibre's diameter (`geometry.fibre_diameter_mm`)
//! goes into the provenance, so fits see the profile through the same disk.
//!
//! Coordinates: pixel (i, j) is column i, row j, and its centre is at (i, j) in the units of
//! `geometry.fibre_px`.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::Serialize;
use sha2::{Digest, Sha256};
use tintlab_model::{Band, BANDS};

use crate::error::{MeasureError, Result};
use crate::fit_range::{auto_fit_range, FitRange, FitRangeOptions};
use crate::hdr::merge_stack;
use crate::image::{read_exr, read_frame, write_exr, Image, Rect};
use crate::manifest::{CaptureManifest, Geometry, ImageSource, ScanDirection, ValidManifest};
use crate::measurement::{
    BandMeasurement, Measurement, Profile, Provenance, Quality, ReflectanceConvention, SourceFile,
    FORMAT_VERSION,
};

/// Choices of an import that are not part of the capture itself.
#[derive(Debug, Clone)]
pub struct ImportOptions {
    /// Where merged exposure stacks are saved as OpenEXR (`None`: not saved).
    pub hdr_dir: Option<PathBuf>,
    pub fit: FitRangeOptions,
    /// Manual fit ranges [r0, r1] in mm; they override the manifest's and the automatic ones.
    pub fit_overrides: BTreeMap<Band, [f64; 2]>,
    /// The profile ends where its value falls below this many standard errors (the noise floor).
    pub noise_floor_snr: f64,
    /// Hash the source files (SHA-256) into the provenance.
    pub hash_sources: bool,
}

impl Default for ImportOptions {
    fn default() -> Self {
        ImportOptions {
            hdr_dir: None,
            fit: FitRangeOptions::default(),
            fit_overrides: BTreeMap::new(),
            noise_floor_snr: 3.0,
            hash_sources: true,
        }
    }
}

/// What the import saw in one band, beyond the Measurement itself.
#[derive(Debug, Clone, Serialize)]
pub struct BandDiagnostics {
    /// Mean HDR radiance of the sample patch and of the calibration target (relative units).
    pub sample_radiance: f64,
    pub calibration_radiance: f64,
    /// Mean ratio of the reference patches, sample capture / calibration capture (1 = no drift).
    pub led_drift: f64,
    /// (max - min) / mean of the reference-patch ratios.
    pub reference_spread: f64,
    /// Profile columns dropped because they were clipped in every frame.
    pub profile_saturated_columns: usize,
    /// Where the profile was cut at its noise floor, mm (None: it reached the image edge).
    pub profile_noise_floor_mm: Option<f64>,
    /// Whether the automatic fit range met its tolerance (None for manual ranges).
    pub fit_within_tolerance: Option<bool>,
}

/// One OpenEXR or merged stack, with the files it came from.
struct Loaded {
    image: Image,
    files: Vec<PathBuf>,
    label: String,
}

fn load_source(
    m: &ValidManifest,
    src: &ImageSource,
    label: &str,
    opts: &ImportOptions,
) -> Result<Loaded> {
    match src {
        ImageSource::Exr(f) => {
            let path = m.resolve(f)?;
            Ok(Loaded {
                image: read_exr(&path)?,
                files: vec![path],
                label: label.to_string(),
            })
        }
        ImageSource::Stack { frames } => {
            let mut loaded = Vec::with_capacity(frames.len());
            let mut files = Vec::new();
            for f in frames {
                let path = m.resolve(&f.file)?;
                loaded.push((read_frame(&path)?, f.exposure_s));
                files.push(path);
            }
            let image =
                merge_stack(&loaded, &m.manifest.camera).map_err(|e| e.in_file(&files[0]))?;
            if let Some(dir) = &opts.hdr_dir {
                std::fs::create_dir_all(dir).map_err(|e| MeasureError::io(dir, e))?;
                write_exr(&dir.join(format!("{label}.exr")), &image)?;
            }
            Ok(Loaded {
                image,
                files,
                label: label.to_string(),
            })
        }
    }
}

fn sha256_file(path: &Path) -> Result<String> {
    let mut f = std::fs::File::open(path).map_err(|e| MeasureError::io(path, e))?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = f.read(&mut buf).map_err(|e| MeasureError::io(path, e))?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// Import the capture folder (or manifest file) at `path`.
pub fn import_capture_path(
    path: &Path,
    opts: &ImportOptions,
) -> Result<(Measurement, BTreeMap<Band, BandDiagnostics>)> {
    let manifest_path = if path.is_dir() {
        CaptureManifest::find_in(path)?
    } else {
        path.to_path_buf()
    };
    let m = CaptureManifest::read(&manifest_path)?;
    import_capture(&m, opts)
}

/// Run the whole pipeline on a validated manifest.
pub fn import_capture(
    m: &ValidManifest,
    opts: &ImportOptions,
) -> Result<(Measurement, BTreeMap<Band, BandDiagnostics>)> {
    // Load the 15 images in parallel; the import is dominated by reading them.
    let jobs: Vec<(Band, usize)> = BANDS
        .iter()
        .flat_map(|b| (0..3).map(move |k| (*b, k)))
        .collect();
    let loaded: Vec<Result<Loaded>> = jobs
        .par_iter()
        .map(|(b, k)| match k {
            0 => load_source(m, &m.bands[b].profile, &format!("{b}_profile"), opts),
            1 => load_source(
                m,
                &m.bands[b].reflectance,
                &format!("{b}_reflectance"),
                opts,
            ),
            _ => load_source(
                m,
                &m.calibration_images[b],
                &format!("calibration_{b}_reflectance"),
                opts,
            ),
        })
        .collect();
    let mut images: BTreeMap<(Band, usize), Loaded> = BTreeMap::new();
    for (job, l) in jobs.iter().zip(loaded) {
        images.insert(*job, l?);
    }
    // Every image must have the camera's size.
    let first = &images[&(Band::Blue, 0)];
    let (w, h) = (first.image.width, first.image.height);
    for l in images.values() {
        if (l.image.width, l.image.height) != (w, h) {
            return Err(MeasureError::file(
                &l.files[0],
                format!(
                    "is {}x{} px but {} is {w}x{h} px; all images of a capture must have the same size (same camera, same binning)",
                    l.image.width,
                    l.image.height,
                    first.files[0].display()
                ),
            ));
        }
    }
    let g = &m.manifest.geometry;
    check_geometry(g, w, h).map_err(|e| e.in_file(&m.path))?;

    let ft0 = 1.0 - tintlab_optics::fresnel::reflectance(1.0, m.eta, 1.0);
    let ft45 =
        1.0 - tintlab_optics::fresnel::reflectance(1.0, m.eta, std::f64::consts::FRAC_1_SQRT_2);

    let per_band: Vec<Result<(Band, BandMeasurement, BandDiagnostics)>> = BANDS
        .par_iter()
        .map(|&band| {
            let prof = &images[&(band, 0)];
            let refl = &images[&(band, 1)];
            let cal = &images[&(band, 2)];
            let mut quality = Quality::default();

            // ---- reflectance, eq. 6 with the drift correction --------------------------------
            let ls = patch(refl, &g.sample_patch, "sample patch")?;
            let lc = patch(cal, &g.sample_patch, "sample patch")?;
            let mut ratios = Vec::new();
            for (k, r) in g.reference_patches.iter().enumerate() {
                let what = format!("reference patch {k}");
                let ps = patch(refl, r, &what)?;
                let pc = patch(cal, r, &what)?;
                if !(ps.mean > 0.0 && pc.mean > 0.0) {
                    return Err(MeasureError::file(
                        &refl.files[0],
                        format!("{what} is dark in the sample or calibration capture; check the patch rectangles and the LED"),
                    ));
                }
                ratios.push(ps.mean / pc.mean);
            }
            if !(lc.mean > 0.0) {
                return Err(MeasureError::file(&cal.files[0], "the calibration target's patch is dark; re-capture the calibration with the LED on"));
            }
            let k = ratios.len() as f64;
            let drift = ratios.iter().sum::<f64>() / k;
            let spread = (ratios.iter().cloned().fold(f64::MIN, f64::max) - ratios.iter().cloned().fold(f64::MAX, f64::min)) / drift;
            let drift_se = if ratios.len() > 1 {
                (ratios.iter().map(|r| (r - drift).powi(2)).sum::<f64>() / (k - 1.0) / k).sqrt()
            } else {
                0.0
            };
            let rho_c = m.calibration_reflectance[&band];
            // Eq. 6: rho = rho_c / (F_t(0) F_t(45)) * L_s / L_c, with I_t scaled by the drift.
            let reflectance = rho_c / (ft0 * ft45) * (ls.mean / lc.mean) / drift;
            let rel_se = ((ls.std_error / ls.mean).powi(2) + (lc.std_error / lc.mean).powi(2) + (drift_se / drift).powi(2)).sqrt();
            if (drift - 1.0).abs() > 0.10 {
                quality.warn(format!("LED drift of {:+.1} % since the calibration; recalibrate if it persists", (drift - 1.0) * 100.0));
            }
            if spread > 0.02 {
                quality.warn(format!("reference patches disagree by {:.1} %; check them for dust or shadows", spread * 100.0));
            }
            if reflectance > 1.0 {
                quality.warn(format!("reflectance {reflectance:.4} exceeds 1; check the calibration target's reflectance and patches"));
            }
            if rel_se > 0.005 {
                quality.warn(format!("reflectance standard error {:.2} % (more than 0.5 %); the patch is noisy or uneven", rel_se * 100.0));
            }

            // ---- profile --------------------------------------------------------------------
            let ex = extract_profile(&prof.image, g, opts.noise_floor_snr).map_err(|e| e.in_file(&prof.files[0]))?;
            if ex.saturated_columns > 0 {
                quality.warn(format!(
                    "{} profile column(s) near the fibre were clipped in every frame and dropped; add a shorter exposure",
                    ex.saturated_columns
                ));
            }
            let profile = ex.profile;
            let extent = profile.r_mm[profile.len() - 1] - profile.r_mm[0];
            if extent < 3.0 {
                quality.warn(format!("the measurable profile is only {extent:.2} mm long (less than 3 mm)"));
            }
            let manual = opts.fit_overrides.get(&band).copied().or(m.bands[&band].fit_range_mm);
            let (fit_range, within) = match manual {
                Some([r0, r1]) => {
                    let f = FitRange::manual(r0, r1);
                    f.validate_for(&profile)
                        .map_err(|e| MeasureError::file(&m.path, format!("band {band}: manual {e}")))?;
                    (f, None)
                }
                None => {
                    let s = auto_fit_range(&profile, &opts.fit).map_err(|e| MeasureError::file(&prof.files[0], format!("band {band}: {e}")))?;
                    if !s.within_tolerance {
                        quality.poor(format!(
                            "no part of log(r R) is straight within {:.3} (natural log); set the fit range by hand after looking at the profile",
                            opts.fit.tolerance
                        ));
                    }
                    (s.range, Some(s.within_tolerance))
                }
            };
            if fit_range.r1_mm - fit_range.r0_mm < 2.0 {
                quality.warn(format!("the fit range is only {:.2} mm long", fit_range.r1_mm - fit_range.r0_mm));
            }
            let diag = BandDiagnostics {
                sample_radiance: ls.mean,
                calibration_radiance: lc.mean,
                led_drift: drift,
                reference_spread: spread,
                profile_saturated_columns: ex.saturated_columns,
                profile_noise_floor_mm: ex.noise_floor_mm,
                fit_within_tolerance: within,
            };
            let bm = BandMeasurement { reflectance, reflectance_std_error: Some(reflectance * rel_se), profile, fit_range, quality };
            Ok((band, bm, diag))
        })
        .collect();

    let mut bands = BTreeMap::new();
    let mut diags = BTreeMap::new();
    for r in per_band {
        let (b, bm, d) = r?;
        bands.insert(b, bm);
        diags.insert(b, d);
    }

    let mut files: Vec<PathBuf> = vec![m.path.clone()];
    for l in images.values() {
        files.extend(l.files.iter().cloned());
    }
    files.dedup();
    let source_files: Vec<SourceFile> = if opts.hash_sources {
        files
            .par_iter()
            .map(|p| {
                Ok(SourceFile {
                    path: p.display().to_string(),
                    sha256: sha256_file(p)?,
                })
            })
            .collect::<Result<Vec<_>>>()?
    } else {
        Vec::new()
    };
    let mut notes = Vec::new();
    if let Some(dir) = &opts.hdr_dir {
        let merged: Vec<&str> = images
            .values()
            .filter(|l| l.files.len() > 1 || crate::image::extension(&l.files[0]) != "exr")
            .map(|l| l.label.as_str())
            .collect();
        if !merged.is_empty() {
            notes.push(format!(
                "exposure stacks merged to OpenEXR in {}",
                dir.display()
            ));
        }
    }
    // The profile stays the disk's (a deconvolution would amplify noise); fitters convolve
    // their pencil-beam models with the same disk instead (tintlab_optics::fibre).
    notes.push(if m.fibre_diameter_mm > 0.0 {
        format!(
            "profile source: a fibre of {} mm diameter in contact (the profile is seen through its disk, not deconvolved)",
            m.fibre_diameter_mm
        )
    } else {
        "profile source: a pencil beam at the fibre centre".into()
    });
    notes.extend(m.fibre_note.clone());
    let mf = &m.manifest;
    let measurement = Measurement {
        format_version: FORMAT_VERSION,
        name: mf.name.clone(),
        thickness_mm: m.thickness_mm,
        eta: m.eta,
        reflectance_convention: ReflectanceConvention::Device45_0,
        bands,
        provenance: Provenance {
            sample_id: mf.sample_id.clone(),
            target_id: mf.target_id.clone(),
            date: mf.date.clone(),
            operator: mf.operator.clone(),
            device_id: mf.device_id.clone(),
            calibration_id: mf.calibration.id.clone(),
            importer: Some(format!(
                "tintlab-measure {} capture import",
                env!("CARGO_PKG_VERSION")
            )),
            source_files,
            notes,
            fibre_diameter_mm: Some(m.fibre_diameter_mm),
        },
    };
    measurement.validate().map_err(|e| e.in_file(&m.path))?;
    Ok((measurement, diags))
}

fn patch(l: &Loaded, r: &Rect, what: &str) -> Result<crate::image::RegionStats> {
    l.image
        .check_region(r, what)
        .map_err(|e| e.in_file(&l.files[0]))?;
    let sat = l.image.saturated_in(r);
    if sat > 0 {
        return Err(MeasureError::file(
            &l.files[0],
            format!("{sat} pixel(s) of the {what} are clipped in every frame of the exposure stack; add a shorter exposure"),
        ));
    }
    Ok(l.image.region_stats(r))
}

/// Rows averaged for the scanline: `width` rows centred on `row` (an even width takes one
/// more row below).
fn scan_rows(g: &Geometry) -> (i64, i64) {
    let row = g
        .scanline_row
        .map(|r| r as i64)
        .unwrap_or(g.fibre_px[1].round() as i64);
    let w = g.scanline_width_px as i64;
    let lo = row - (w - 1) / 2;
    (lo, lo + w - 1)
}

fn check_geometry(g: &Geometry, w: usize, h: usize) -> Result<()> {
    let [fx, fy] = g.fibre_px;
    if !(fx >= -0.5 && fx <= w as f64 - 0.5 && fy >= -0.5 && fy <= h as f64 - 0.5) {
        return Err(MeasureError::Invalid(format!(
            "geometry.fibre_px = [{fx}, {fy}] lies outside the {w}x{h} px image; give the fibre centre in image pixels (column, row)"
        )));
    }
    let (lo, hi) = scan_rows(g);
    if lo < 0 || hi >= h as i64 {
        return Err(MeasureError::Invalid(format!(
            "the scanline (rows {lo} to {hi}) leaves the {h}-px-high image; fix geometry.scanline_row or scanline_width_px"
        )));
    }
    for (what, r) in std::iter::once(("sample_patch".to_string(), &g.sample_patch)).chain(
        g.reference_patches
            .iter()
            .enumerate()
            .map(|(k, r)| (format!("reference_patches[{k}]"), r)),
    ) {
        if !r.fits(w, h) {
            return Err(MeasureError::Invalid(format!(
                "geometry.{what} (x {}, y {}, {}x{} px) does not fit in the {w}x{h} px image",
                r.x, r.y, r.width, r.height
            )));
        }
    }
    Ok(())
}

/// The profile read off an HDR image along the scanline.
#[derive(Debug, Clone)]
pub struct ExtractedProfile {
    pub profile: Profile,
    pub saturated_columns: usize,
    pub noise_floor_mm: Option<f64>,
}

/// The scanline averaged over its width, per column, from `first_usable_mm` outwards; r is the
/// mean distance of the averaged pixels from the fibre centre. The profile ends at the image
/// edge, at `max_r_mm`, or where the signal falls below `noise_floor_snr` standard errors for
/// four columns in a row.
pub fn extract_profile(
    img: &Image,
    g: &Geometry,
    noise_floor_snr: f64,
) -> Result<ExtractedProfile> {
    check_geometry(g, img.width, img.height)?;
    let (lo, hi) = scan_rows(g);
    let [fx, fy] = g.fibre_px;
    let sign = match g.scan_direction {
        ScanDirection::PlusX => 1.0,
        ScanDirection::MinusX => -1.0,
    };
    let saturated: std::collections::HashSet<usize> = img.saturated.iter().copied().collect();
    let nrows = (hi - lo + 1) as usize;
    let (mut r_mm, mut value, mut se): (Vec<f64>, Vec<f64>, Vec<f64>) =
        (Vec::new(), Vec::new(), Vec::new());
    let mut saturated_columns = 0;
    for c in 0..img.width {
        let dx = (c as f64 - fx) * sign;
        if dx * g.mm_per_px < g.first_usable_mm - 1e-9 {
            continue;
        }
        let mut r_sum = 0.0;
        let (mut s, mut s2) = (0.0, 0.0);
        let mut clipped = false;
        for y in lo..=hi {
            let y = y as usize;
            let v = img.at(c, y) as f64;
            if !v.is_finite() || v < 0.0 {
                return Err(MeasureError::Invalid(format!(
                    "pixel ({c}, {y}) on the profile scanline is {v}; radiance must be a finite number >= 0: re-export the HDR image"
                )));
            }
            clipped |= saturated.contains(&(y * img.width + c));
            let dy = y as f64 - fy;
            r_sum += (dx * dx + dy * dy).sqrt() * g.mm_per_px;
            s += v;
            s2 += v * v;
        }
        let r = r_sum / nrows as f64;
        if g.max_r_mm.is_some_and(|m| r > m) {
            continue;
        }
        if clipped {
            saturated_columns += 1;
            continue;
        }
        let n = nrows as f64;
        let mean = s / n;
        r_mm.push(r);
        value.push(mean);
        se.push(if nrows > 1 {
            (((s2 - s * mean) / (n - 1.0)).max(0.0) / n).sqrt()
        } else {
            0.0
        });
    }
    // Columns run away from the fibre, so r increases; for -x we walked towards it.
    if sign < 0.0 {
        r_mm.reverse();
        value.reverse();
        se.reverse();
    }
    let has_se = nrows > 1;
    let below = |i: usize| value[i] <= 0.0 || (has_se && value[i] <= noise_floor_snr * se[i]);
    let mut cut = None;
    for i in 0..value.len() {
        if (i..(i + 4).min(value.len())).all(below) {
            cut = Some(i);
            break;
        }
    }
    let noise_floor_mm = cut.map(|i| r_mm[i]);
    if let Some(i) = cut {
        r_mm.truncate(i);
        value.truncate(i);
        se.truncate(i);
    }
    // Isolated points at or below zero (noise around the floor) carry no shape information
    // and have no logarithm: drop them.
    let keep: Vec<bool> = value.iter().map(|v| *v > 0.0).collect();
    let filt = |v: Vec<f64>| {
        v.into_iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(x, _)| x)
            .collect::<Vec<f64>>()
    };
    let (r_mm, value, se) = (filt(r_mm), filt(value), filt(se));
    if r_mm.len() < Profile::MIN_POINTS {
        return Err(MeasureError::Invalid(format!(
            "the profile has {} usable point(s) beyond {} mm from the fibre (image edge, clipping or noise floor); check geometry.fibre_px, scan_direction and the exposures",
            r_mm.len(),
            g.first_usable_mm
        )));
    }
    let profile = Profile {
        r_mm,
        value,
        std_error: if has_se { Some(se) } else { None },
    };
    profile.validate()?;
    Ok(ExtractedProfile {
        profile,
        saturated_columns,
        noise_floor_mm,
    })
}
