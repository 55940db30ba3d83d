//! The device simulator: renders the capture folder the paper's contact device (section 5)
//! would give for a sample of known appearance, so every later stage gets realistic inputs.
//!
//! Input per band: the device reflectance rho (eq. 6 convention) and the radial profile of a
//! normal-incidence source, either a pencil beam (R_d(r) of eq. 1; e.g. quantized diffusion,
//! [`crate::simulate_qd`]) or already a disk of the device's fibre diameter (the Monte Carlo of
//! `tintlab-optics` with its disk source, [`crate::simulate_mc`]).
//!
//! The device's profile source is a fibre of finite diameter (1 mm, [`DeviceSim::fibre_diameter_mm`])
//! in contact with the sample, so the profile the camera sees is the pencil-beam profile
//! convolved with that disk: P(r) = 1/(pi a^2) int_disk R_d(|x - y|) dy. A pencil-beam input is
//! convolved here with the ring weights of [`tintlab_optics::fibre::FibreSource`] (the same
//! machinery the fitting side uses) on a radial grid finer than a pixel, and the pixels read
//! that grid ([`seen_profile`]); a disk input is rendered as it is. The manifest records the
//! diameter (`geometry.fibre_diameter_mm`; 0 = pencil beam).
//!
//! What is simulated: per band, a profile exposure stack (fibre side occluded up to the first
//! usable point), a reflectance stack of the sample and one of the grey calibration target,
//! both with four reference patches; a smooth illumination fall-off shared by both captures;
//! LED drift between the calibration and the sample capture (seen by the reference patches);
//! camera shot noise, read noise, black level, 16-bit quantisation and clipping. Dark current
//! and vignetting are not simulated (the paper found vignetting negligible).
//!
//! Radiances are in photo-electrons per second; the sample's reflectance capture has
//! rate = I (1 + drift) g(x) cos45 / pi * F_t(0) F_t(45) rho (eq. 4 with eq. 6's rho), the
//! calibration target's I g(x) cos45 / pi * rho_c, a reference patch I (1 + drift) g(x) cos45 / pi * rho_ref.

use std::collections::BTreeMap;
use std::path::Path;

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;
use serde::Serialize;
use tintlab_model::{Band, BANDS};

use crate::error::{MeasureError, Result};
use crate::hdr::{merge_stack, CameraSettings};
use crate::image::{write_exr, write_frame, Frame, Rect};
use crate::manifest::{
    BandCapture, Calibration, CaptureManifest, FrameSpec, Geometry, ImageSource, ScanDirection,
    ThicknessSpec, MANIFEST_VERSION,
};
use tintlab_optics::fibre::FibreSource;

/// A radial profile table, interpolated log-linearly between positive entries (linearly next to
/// zeros); its first value before its first radius. Beyond its last radius it is 0, or, with
/// `tail_slope_per_mm`, continues as eq. 8's asymptote R ~ exp(slope r) / r.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RadialTable {
    pub r_mm: Vec<f64>,
    pub value: Vec<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tail_slope_per_mm: Option<f64>,
}

impl RadialTable {
    pub fn new(r_mm: Vec<f64>, value: Vec<f64>) -> Result<RadialTable> {
        if r_mm.len() != value.len() || r_mm.len() < 2 {
            return Err(MeasureError::Invalid(
                "a radial table needs at least two (r, value) pairs".into(),
            ));
        }
        if r_mm.windows(2).any(|w| !(w[1] > w[0]))
            || r_mm.iter().chain(&value).any(|v| !v.is_finite())
            || value.iter().any(|v| *v < 0.0)
        {
            return Err(MeasureError::Invalid(
                "a radial table needs increasing finite radii and finite values >= 0".into(),
            ));
        }
        Ok(RadialTable {
            r_mm,
            value,
            tail_slope_per_mm: None,
        })
    }

    pub fn eval(&self, r: f64) -> f64 {
        let n = self.r_mm.len();
        if r <= self.r_mm[0] {
            return self.value[0];
        }
        if r > self.r_mm[n - 1] {
            return match self.tail_slope_per_mm {
                Some(k) => {
                    self.value[n - 1] * self.r_mm[n - 1] / r * (k * (r - self.r_mm[n - 1])).exp()
                }
                None => 0.0,
            };
        }
        let i = self.r_mm.partition_point(|x| *x < r).max(1);
        let (r0, r1, v0, v1) = (
            self.r_mm[i - 1],
            self.r_mm[i],
            self.value[i - 1],
            self.value[i],
        );
        let t = (r - r0) / (r1 - r0);
        if v0 > 0.0 && v1 > 0.0 {
            (v0.ln() + t * (v1.ln() - v0.ln())).exp()
        } else {
            v0 + t * (v1 - v0)
        }
    }
}

/// Largest spacing of the radial grid a pencil-beam profile is convolved on, mm.
const SEEN_STEP_MAX_MM: f64 = 0.02;

/// The profile the device sees through a fibre disk of `fibre_diameter_mm` (> 0), from the
/// pencil-beam profile `pencil`: P(r) = 2/(pi a^2) int R(rho) rho theta(r, rho) d rho (the ring
/// weights of [`FibreSource`], see `tintlab_optics::fibre`), evaluated from `r_lo_mm` to
/// `r_hi_mm` every `step_mm` and interpolated log-linearly in between. Beyond `r_hi_mm` it
/// continues along the pencil profile's asymptote (the disk changes the scale of an
/// exp(k r) / r tail, not its slope). At 0.02 mm steps the interpolation adds < 1e-4 relative
/// beyond the fibre's edge (tests: against a direct 2-D quadrature over the disk).
pub fn seen_profile(
    pencil: &RadialTable,
    fibre_diameter_mm: f64,
    r_lo_mm: f64,
    r_hi_mm: f64,
    step_mm: f64,
) -> Result<RadialTable> {
    let grid_ok = r_lo_mm.is_finite()
        && r_lo_mm >= 0.0
        && r_hi_mm.is_finite()
        && r_hi_mm > r_lo_mm
        && step_mm.is_finite()
        && step_mm > 0.0;
    if !grid_ok {
        return Err(MeasureError::Invalid(format!(
            "the fibre convolution needs 0 <= r_lo < r_hi and a positive step (got {r_lo_mm} mm to {r_hi_mm} mm every {step_mm} mm)"
        )));
    }
    let n = ((r_hi_mm - r_lo_mm) / step_mm).ceil() as usize + 1;
    if n > 2_000_000 {
        return Err(MeasureError::Invalid(format!(
            "the fibre convolution grid would have {n} radii; use a coarser step"
        )));
    }
    let r: Vec<f64> = (0..n).map(|i| r_lo_mm + step_mm * i as f64).collect();
    let fibre = FibreSource::new(fibre_diameter_mm, &r)
        .map_err(|e| MeasureError::Invalid(format!("device fibre: {e}")))?;
    let value = fibre.convolve(|rho| pencil.eval(rho));
    let mut t = RadialTable::new(r, value)?;
    t.tail_slope_per_mm = pencil.tail_slope_per_mm;
    Ok(t)
}

fn same_diameter(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

fn check_diameter(what: &str, d: f64) -> Result<()> {
    if d.is_finite() && (0.0..=crate::manifest::MAX_FIBRE_DIAMETER_MM).contains(&d) {
        Ok(())
    } else {
        Err(MeasureError::Invalid(format!(
            "{what} = {d} mm; give a diameter in mm (the device's: {} mm; 0 = pencil beam, at most {} mm)",
            crate::manifest::DEVICE_FIBRE_DIAMETER_MM,
            crate::manifest::MAX_FIBRE_DIAMETER_MM
        )))
    }
}

/// How a sample's profiles become the device's, for one capture.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Rendering {
    /// The profiles are already for the device's source.
    AsIs,
    /// Pencil-beam profiles convolved with the fibre disk.
    Convolve,
}

/// What one band of the simulated sample looks like.
#[derive(Debug, Clone, Serialize)]
pub struct BandTruth {
    /// Device reflectance rho (device_45_0 convention).
    pub reflectance: f64,
    /// Standard error of `reflectance` where it comes from a Monte Carlo run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reflectance_std_error: Option<f64>,
    /// Pencil-beam radial profile R_d(r), any scale.
    pub profile: RadialTable,
    /// Optical parameters, when known (reduced albedo, reduced sigma_t in 1/mm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub albedo: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_t_per_mm: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct SampleTruth {
    pub name: String,
    pub thickness_mm: Option<f64>,
    pub eta: f64,
    pub bands: BTreeMap<Band, BandTruth>,
    /// The source the band profiles are for: 0 = a pencil beam (R_d of eq. 1, convolved with
    /// the device's fibre when rendered), > 0 = a disk of this diameter, mm (rendered as it is;
    /// it must then be the device's fibre).
    pub profile_source_diameter_mm: f64,
    /// How the truth was made (e.g. the Monte Carlo settings).
    pub source: String,
}

/// The device's layout and fixed reflectances.
#[derive(Debug, Clone)]
pub struct DeviceSim {
    pub width_px: usize,
    pub height_px: usize,
    pub geometry: Geometry,
    /// Reflectance of the reference standards (paper section 5, "four small patches").
    pub reference_reflectance: f64,
    /// The grey calibration target's reported reflectance, per band in BANDS order.
    pub calibration_reflectance: [f64; 5],
    /// Relative illumination change across the image width (the 45-degree light falls off).
    pub illumination_gradient: f64,
    /// Diameter of the profile fibre in contact with the sample, mm (0 = an ideal pencil beam).
    pub fibre_diameter_mm: f64,
}

impl DeviceSim {
    /// A device whose camera has `width` x `height` pixels of `mm_per_px` on the sample: fibre
    /// near the left edge on the middle row, a square sample patch in the middle (at most
    /// 10 mm wide, as the paper's ~1 cm^2), four reference patches in the corners.
    pub fn new(width: usize, height: usize, mm_per_px: f64) -> Result<DeviceSim> {
        if width < 40 || height < 30 || !(mm_per_px.is_finite() && mm_per_px > 0.0) {
            return Err(MeasureError::Invalid(format!(
                "a simulated camera needs at least 40x30 px and a positive pixel size (got {width}x{height} px, {mm_per_px} mm/px)"
            )));
        }
        let fx = (0.5 / mm_per_px).round().max(1.0);
        let fy = (height / 2) as f64;
        let side = ((10.0 / mm_per_px) as usize)
            .min(height / 2)
            .min(width / 2)
            .max(4);
        let rp = (height / 10).max(2);
        let m = (height / 30).max(1);
        let corners = [
            (m, m),
            (width - rp - m, m),
            (m, height - rp - m),
            (width - rp - m, height - rp - m),
        ];
        Ok(DeviceSim {
            width_px: width,
            height_px: height,
            geometry: Geometry {
                mm_per_px,
                fibre_px: [fx, fy],
                scanline_row: Some(fy as usize),
                scanline_width_px: 5,
                scan_direction: ScanDirection::PlusX,
                first_usable_mm: 0.9,
                max_r_mm: None,
                // Written at render time from `fibre_diameter_mm`.
                fibre_diameter_mm: None,
                sample_patch: Rect {
                    x: (width - side) / 2,
                    y: (height - side) / 2,
                    width: side,
                    height: side,
                },
                reference_patches: corners
                    .iter()
                    .map(|&(x, y)| Rect {
                        x,
                        y,
                        width: rp,
                        height: rp,
                    })
                    .collect(),
            },
            reference_reflectance: 0.9,
            calibration_reflectance: [0.5; 5],
            illumination_gradient: 0.1,
            fibre_diameter_mm: crate::manifest::DEVICE_FIBRE_DIAMETER_MM,
        })
    }
}

/// A monochrome camera (numbers like the paper's cooled Retiga-2000R, stored in 16 bits).
#[derive(Debug, Clone)]
pub struct CameraSim {
    pub gain_e_per_dn: f64,
    pub read_noise_e: f64,
    pub full_well_e: f64,
    pub black_level_dn: f64,
    /// Multiplies the shot and read noise (0 = noiseless; 1 = the camera as specified).
    pub noise_scale: f64,
}

impl Default for CameraSim {
    fn default() -> Self {
        CameraSim {
            gain_e_per_dn: 0.6,
            read_noise_e: 8.0,
            full_well_e: 40000.0,
            black_level_dn: 100.0,
            noise_scale: 1.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputFormat {
    /// 16-bit PNG exposure stacks.
    Png,
    /// 16-bit TIFF exposure stacks.
    Tiff,
    /// Merged HDR OpenEXR (as camera software that merges itself would write).
    Exr,
}

#[derive(Debug, Clone)]
pub struct SimOptions {
    pub device: DeviceSim,
    pub camera: CameraSim,
    pub format: OutputFormat,
    pub profile_frames: usize,
    pub reflectance_frames: usize,
    /// Exposure ratio between successive frames.
    pub exposure_ratio: f64,
    /// LED drift between calibration and sample capture: uniform in +-this (relative).
    pub led_drift: f64,
    pub seed: u64,
    pub sample_id: Option<String>,
    pub date: Option<String>,
}

impl SimOptions {
    pub fn new(device: DeviceSim) -> SimOptions {
        SimOptions {
            device,
            camera: CameraSim::default(),
            format: OutputFormat::Png,
            profile_frames: 5,
            reflectance_frames: 3,
            exposure_ratio: 4.0,
            led_drift: 0.03,
            seed: 1,
            sample_id: None,
            date: None,
        }
    }
}

/// What the simulator did, written to `truth.json` beside the manifest.
#[derive(Debug, Clone, Serialize)]
pub struct SimRecord {
    pub sample: SampleTruth,
    /// The device's profile fibre, mm (0 = pencil beam), and how its profile was rendered.
    pub fibre_diameter_mm: f64,
    pub profile_rendering: String,
    /// Sample-capture LED intensity relative to the calibration capture, per band.
    pub led_drift: BTreeMap<Band, f64>,
    pub seed: u64,
    pub noise_scale: f64,
    pub note: String,
}

fn normal(rng: &mut Xoshiro256PlusPlus) -> f64 {
    // Box-Muller; one of the pair is enough here.
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Expose a radiance map (electrons per second) as a stack of frames.
fn expose(
    rate: &[f64],
    w: usize,
    h: usize,
    frames: usize,
    ratio: f64,
    cam: &CameraSim,
    rng: &mut Xoshiro256PlusPlus,
) -> Vec<(Frame, f64)> {
    let max_rate = rate.iter().cloned().fold(0.0, f64::max).max(1e-30);
    // The shortest exposure puts the brightest pixel at 70 % of full well.
    let t0 = 0.7 * cam.full_well_e / max_rate;
    (0..frames)
        .map(|k| {
            let t = t0 * ratio.powi(k as i32);
            let data = rate
                .iter()
                .map(|&r| {
                    let e = r * t;
                    let e = (e + cam.noise_scale * e.sqrt() * normal(rng))
                        .max(0.0)
                        .min(cam.full_well_e);
                    let dn = e / cam.gain_e_per_dn
                        + cam.black_level_dn
                        + cam.noise_scale * cam.read_noise_e / cam.gain_e_per_dn * normal(rng);
                    dn.round().clamp(0.0, 65535.0) as u16
                })
                .collect();
            (
                Frame {
                    width: w,
                    height: h,
                    data,
                },
                t,
            )
        })
        .collect()
}

/// Write a stack (or its merged EXR) and return the manifest's image source.
fn store(
    stack: Vec<(Frame, f64)>,
    out: &Path,
    rel: &str,
    opts: &SimOptions,
    camera: &CameraSettings,
) -> Result<ImageSource> {
    match opts.format {
        OutputFormat::Exr => {
            let img = merge_stack(&stack, camera)?;
            let name = format!("{rel}.exr");
            write_exr(&out.join(&name), &img)?;
            Ok(ImageSource::Exr(name))
        }
        fmt => {
            let ext = if fmt == OutputFormat::Png {
                "png"
            } else {
                "tif"
            };
            let mut frames = Vec::new();
            for (k, (f, t)) in stack.iter().enumerate() {
                let name = format!("{rel}_{k}.{ext}");
                write_frame(&out.join(&name), f)?;
                frames.push(FrameSpec {
                    file: name,
                    exposure_s: *t,
                });
            }
            Ok(ImageSource::Stack { frames })
        }
    }
}

/// Render the capture folder for `sample` into `out` (created if needed): images, a
/// `capture.toml` manifest and a `truth.json` with what was simulated.
pub fn render_capture(sample: &SampleTruth, opts: &SimOptions, out: &Path) -> Result<SimRecord> {
    for b in BANDS {
        let t = sample.bands.get(&b).ok_or_else(|| {
            MeasureError::Invalid(format!("the simulated sample has no band {b}"))
        })?;
        if !(t.reflectance.is_finite() && t.reflectance >= 0.0) {
            return Err(MeasureError::Invalid(format!(
                "band {b}: reflectance {} is not a valid reflectance",
                t.reflectance
            )));
        }
    }
    if !(opts.camera.noise_scale.is_finite() && opts.camera.noise_scale >= 0.0) {
        return Err(MeasureError::Invalid(format!(
            "noise scale {} must be >= 0",
            opts.camera.noise_scale
        )));
    }
    if !(opts.led_drift.is_finite() && (0.0..0.5).contains(&opts.led_drift)) {
        return Err(MeasureError::Invalid(format!(
            "LED drift {} must be in [0, 0.5)",
            opts.led_drift
        )));
    }
    if opts.profile_frames == 0 || opts.reflectance_frames == 0 || !(opts.exposure_ratio >= 1.0) {
        return Err(MeasureError::Invalid(
            "a stack needs at least one frame and an exposure ratio >= 1".into(),
        ));
    }
    let d = &opts.device;
    check_diameter("the device's fibre_diameter_mm", d.fibre_diameter_mm)?;
    check_diameter(
        "the sample's profile_source_diameter_mm",
        sample.profile_source_diameter_mm,
    )?;
    let rendering = if same_diameter(sample.profile_source_diameter_mm, d.fibre_diameter_mm) {
        Rendering::AsIs
    } else if sample.profile_source_diameter_mm == 0.0 {
        Rendering::Convolve
    } else {
        return Err(MeasureError::Invalid(format!(
            "the sample's profiles are for a {} mm disk source but the device's fibre is {} mm; simulate the sample with the device's fibre (or a pencil beam, which the simulator convolves)",
            sample.profile_source_diameter_mm, d.fibre_diameter_mm
        )));
    };
    std::fs::create_dir_all(out.join("calibration")).map_err(|e| MeasureError::io(out, e))?;
    let g = &d.geometry;
    let (w, h) = (d.width_px, d.height_px);
    // The convolution grid: from the first usable point to the farthest pixel, finer than a pixel.
    let step_mm = g.mm_per_px.min(SEEN_STEP_MAX_MM);
    let r_lo_mm = (g.first_usable_mm - step_mm).max(0.0);
    let r_hi_mm = (w as f64).hypot(h as f64) * g.mm_per_px + step_mm;
    let camera = CameraSettings {
        black_level_dn: opts.camera.black_level_dn,
        saturation_dn: 65535.0,
    };
    let eta = sample.eta;
    let ft0 = 1.0 - tintlab_optics::fresnel::reflectance(1.0, eta, 1.0);
    let ft45 =
        1.0 - tintlab_optics::fresnel::reflectance(1.0, eta, std::f64::consts::FRAC_1_SQRT_2);
    let cos45 = std::f64::consts::FRAC_1_SQRT_2;
    let pi = std::f64::consts::PI;

    let results: Vec<Result<(Band, BandCapture, ImageSource, f64)>> = BANDS
        .par_iter()
        .map(|&band| {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(
                opts.seed ^ (0x9E37_79B9_7F4A_7C15u64.wrapping_mul(band.index() as u64 + 1)),
            );
            let truth = &sample.bands[&band];
            let drift = 1.0 + opts.led_drift * (2.0 * rng.random::<f64>() - 1.0);
            // LED intensities in electrons per second at the brightest point; arbitrary but
            // different per band, as real LEDs are.
            let i_refl = 2.0e6 * (0.7 + 0.6 * rng.random::<f64>());
            let i_prof = 5.0e6 * (0.7 + 0.6 * rng.random::<f64>());
            let illum = |x: usize| 1.0 + d.illumination_gradient * (0.5 - x as f64 / w as f64);
            let in_ref = |x: usize, y: usize| {
                g.reference_patches
                    .iter()
                    .any(|r| x >= r.x && x < r.x + r.width && y >= r.y && y < r.y + r.height)
            };
            let rho_c = d.calibration_reflectance[band.index()];
            let mut sample_rate = vec![0.0; w * h];
            let mut cal_rate = vec![0.0; w * h];
            for y in 0..h {
                for x in 0..w {
                    let base = i_refl * illum(x) * cos45 / pi;
                    let (s, c) = if in_ref(x, y) {
                        (
                            base * drift * d.reference_reflectance,
                            base * d.reference_reflectance,
                        )
                    } else {
                        (base * drift * ft0 * ft45 * truth.reflectance, base * rho_c)
                    };
                    sample_rate[y * w + x] = s;
                    cal_rate[y * w + x] = c;
                }
            }
            // Profile: the housing hides everything closer to the fibre than the first usable
            // point along the scan direction, and the fibre's own side.
            let [fx, fy] = g.fibre_px;
            let convolved;
            let seen = match rendering {
                Rendering::AsIs => &truth.profile,
                Rendering::Convolve => {
                    convolved = seen_profile(
                        &truth.profile,
                        d.fibre_diameter_mm,
                        r_lo_mm,
                        r_hi_mm,
                        step_mm,
                    )?;
                    &convolved
                }
            };
            let r_first = seen.eval(g.first_usable_mm).max(1e-300);
            let mut prof_rate = vec![0.0; w * h];
            for y in 0..h {
                for x in 0..w {
                    let dx = x as f64 - fx;
                    if dx * g.mm_per_px < g.first_usable_mm - 1e-9 {
                        continue;
                    }
                    let dy = y as f64 - fy;
                    let r = (dx * dx + dy * dy).sqrt() * g.mm_per_px;
                    prof_rate[y * w + x] = i_prof * seen.eval(r) / r_first;
                }
            }
            let cam = &opts.camera;
            let p = store(
                expose(
                    &prof_rate,
                    w,
                    h,
                    opts.profile_frames,
                    opts.exposure_ratio,
                    cam,
                    &mut rng,
                ),
                out,
                &format!("{band}_profile"),
                opts,
                &camera,
            )?;
            let r = store(
                expose(
                    &sample_rate,
                    w,
                    h,
                    opts.reflectance_frames,
                    opts.exposure_ratio.min(2.0),
                    cam,
                    &mut rng,
                ),
                out,
                &format!("{band}_reflectance"),
                opts,
                &camera,
            )?;
            let c = store(
                expose(
                    &cal_rate,
                    w,
                    h,
                    opts.reflectance_frames,
                    opts.exposure_ratio.min(2.0),
                    cam,
                    &mut rng,
                ),
                out,
                &format!("calibration/{band}_reflectance"),
                opts,
                &camera,
            )?;
            Ok((
                band,
                BandCapture {
                    profile: p,
                    reflectance: r,
                    fit_range_mm: None,
                },
                c,
                drift,
            ))
        })
        .collect();
    let mut bands = BTreeMap::new();
    let mut cal_images = BTreeMap::new();
    let mut drifts = BTreeMap::new();
    for r in results {
        let (b, cap, cal, drift) = r?;
        bands.insert(b.name().to_string(), cap);
        cal_images.insert(b.name().to_string(), cal);
        drifts.insert(b, drift);
    }
    let manifest = CaptureManifest {
        format_version: MANIFEST_VERSION,
        name: sample.name.clone(),
        thickness_mm: Some(Some(match sample.thickness_mm {
            Some(d) => ThicknessSpec::Mm(d),
            None => ThicknessSpec::Text("semi-infinite".into()),
        })),
        eta: Some(eta),
        sample_id: opts.sample_id.clone(),
        target_id: None,
        date: opts.date.clone(),
        operator: Some("tintlab device simulator".into()),
        device_id: Some("simulated-contact-device".into()),
        camera,
        geometry: Geometry {
            fibre_diameter_mm: Some(d.fibre_diameter_mm),
            ..g.clone()
        },
        calibration: Calibration {
            id: Some(format!("simulated-calibration-seed-{}", opts.seed)),
            target_reflectance: BANDS
                .iter()
                .map(|b| (b.name().to_string(), d.calibration_reflectance[b.index()]))
                .collect(),
            images: cal_images,
        },
        bands,
    };
    let text = toml::to_string(&manifest)
        .map_err(|e| MeasureError::Invalid(format!("cannot write the manifest: {e}")))?;
    let header = "# Capture rendered by the tintlab device simulator (tintlab simulate capture).\n# truth.json beside this file holds what was simulated.\n";
    let mpath = out.join("capture.toml");
    write_owned(&mpath, format!("{header}{text}").as_bytes())?;
    let profile_rendering = match (rendering, d.fibre_diameter_mm > 0.0) {
        (_, false) => "pencil beam at the fibre centre (no disk)".to_string(),
        (Rendering::AsIs, true) => format!(
            "the sample's profiles are already for the {} mm disk source (rendered as they are)",
            d.fibre_diameter_mm
        ),
        (Rendering::Convolve, true) => format!(
            "pencil-beam profiles convolved with the {} mm fibre disk (ring weights, {step_mm} mm grid)",
            d.fibre_diameter_mm
        ),
    };
    let record = SimRecord {
        sample: sample.clone(),
        fibre_diameter_mm: d.fibre_diameter_mm,
        profile_rendering,
        led_drift: drifts,
        seed: opts.seed,
        noise_scale: opts.camera.noise_scale,
        note: "the profile is what the device sees through its fibre (geometry.fibre_diameter_mm in capture.toml)".into(),
    };
    let tpath = out.join("truth.json");
    write_owned(
        &tpath,
        (serde_json::to_string_pretty(&record).expect("serialisable") + "\n").as_bytes(),
    )?;
    Ok(record)
}

/// A file of the capture folder this command owns (checked empty or `--force` by the caller),
/// written atomically.
fn write_owned(path: &Path, bytes: &[u8]) -> Result<()> {
    let out = tintlab_files::Output::new(path, tintlab_files::Overwrite::Replace);
    Ok(tintlab_files::write_output_bytes(&out, bytes)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radial_table_interpolates_exponentials_exactly() {
        let r: Vec<f64> = (0..20).map(|i| 0.5 * i as f64).collect();
        let v: Vec<f64> = r.iter().map(|r| (-0.8f64 * r).exp()).collect();
        let t = RadialTable::new(r, v).unwrap();
        for x in [0.3, 1.7, 4.2, 9.4] {
            assert!((t.eval(x) / (-0.8f64 * x).exp() - 1.0).abs() < 1e-12, "{x}");
        }
        assert_eq!(t.eval(50.0), 0.0);
    }
}
