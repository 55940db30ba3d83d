//! HDR from an exposure stack, as the paper does it (section 5): "sum up the unclipped pixels
//! from each image and divide by the total exposure time". Per pixel,
//!
//! ```text
//! L = sum_f (DN_f - black) / sum_f t_f      over the frames f where DN_f < saturation,
//! ```
//!
//! which weights each frame by its exposure time, so the short, noisy exposures count little.
//! A pixel clipped in every frame keeps the lower bound (saturation - black) / t_shortest and is
//! listed in `Image::saturated`.

use serde::{Deserialize, Serialize};

use crate::error::{MeasureError, Result};
use crate::image::{Frame, Image};

/// What the importer must know about the camera's raw numbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSettings {
    /// Raw value of a dark pixel (subtracted before merging), DN.
    #[serde(default)]
    pub black_level_dn: f64,
    /// A pixel at or above this raw value is clipped, DN (65535 for a full 16-bit range; a
    /// 12-bit camera stored in 16 bits clips at 4095 or 65520 depending on its packing).
    #[serde(default = "default_saturation")]
    pub saturation_dn: f64,
}

fn default_saturation() -> f64 {
    65535.0
}

impl Default for CameraSettings {
    fn default() -> Self {
        CameraSettings {
            black_level_dn: 0.0,
            saturation_dn: default_saturation(),
        }
    }
}

impl CameraSettings {
    pub fn validate(&self) -> Result<()> {
        if !(self.black_level_dn.is_finite()
            && self.saturation_dn.is_finite()
            && self.black_level_dn >= 0.0
            && self.saturation_dn > self.black_level_dn
            && self.saturation_dn <= 65535.0)
        {
            return Err(MeasureError::Invalid(format!(
                "camera black_level_dn = {} and saturation_dn = {} are inconsistent; need 0 <= black < saturation <= 65535",
                self.black_level_dn, self.saturation_dn
            )));
        }
        Ok(())
    }
}

/// Merge frames (with their exposure times in seconds) into an HDR image in DN per second.
/// Errors name no file; the caller attaches the stack's first frame (see `MeasureError::in_file`).
pub fn merge_stack(frames: &[(Frame, f64)], camera: &CameraSettings) -> Result<Image> {
    camera.validate()?;
    let Some((first, _)) = frames.first() else {
        return Err(MeasureError::Invalid(
            "the exposure stack has no frames; list at least one frame with its exposure_s".into(),
        ));
    };
    let (w, h) = (first.width, first.height);
    for (i, (f, t)) in frames.iter().enumerate() {
        if f.width != w || f.height != h {
            return Err(MeasureError::Invalid(format!(
                "frame {i} is {}x{} px but frame 0 is {w}x{h} px; all frames of a stack must come from the same camera setting",
                f.width, f.height
            )));
        }
        if !(t.is_finite() && *t > 0.0) {
            return Err(MeasureError::Invalid(format!(
                "frame {i} has exposure_s = {t}; give its exposure time in seconds (> 0)"
            )));
        }
    }
    let t_min = frames.iter().map(|(_, t)| *t).fold(f64::INFINITY, f64::min);
    let sat = camera.saturation_dn;
    let black = camera.black_level_dn;
    let n = w * h;
    let mut data = vec![0f32; n];
    let mut saturated = Vec::new();
    for (p, out) in data.iter_mut().enumerate() {
        let (mut sum, mut time) = (0.0f64, 0.0f64);
        for (f, t) in frames {
            let dn = f.data[p] as f64;
            if dn < sat {
                sum += dn - black;
                time += t;
            }
        }
        *out = if time > 0.0 {
            (sum / time).max(0.0) as f32
        } else {
            saturated.push(p);
            ((sat - black) / t_min) as f32
        };
    }
    if saturated.len() == n {
        return Err(MeasureError::Invalid(format!(
            "every pixel is clipped in every frame (raw values >= saturation_dn {sat}); the stack is fully clipped: capture shorter exposures"
        )));
    }
    Ok(Image {
        width: w,
        height: h,
        data,
        saturated,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merge_is_sum_of_unclipped_over_their_time() {
        let cam = CameraSettings {
            black_level_dn: 10.0,
            saturation_dn: 1000.0,
        };
        // Pixel 0: 100 DN/s true; frames at 1 s and 4 s give 110 and 410: (100 + 400) / 5 = 100.
        // Pixel 1: 300 DN/s; the 4 s frame clips (1000): only the 1 s frame counts: 300.
        let f1 = Frame {
            width: 2,
            height: 1,
            data: vec![110, 310],
        };
        let f4 = Frame {
            width: 2,
            height: 1,
            data: vec![410, 1000],
        };
        let img = merge_stack(&[(f1, 1.0), (f4, 4.0)], &cam).unwrap();
        assert_eq!(img.data, vec![100.0, 300.0]);
        assert!(img.saturated.is_empty());
    }

    #[test]
    fn clipped_everywhere_is_flagged_and_a_fully_clipped_stack_refused() {
        let cam = CameraSettings {
            black_level_dn: 0.0,
            saturation_dn: 1000.0,
        };
        let f = |a: u16, b: u16| Frame {
            width: 2,
            height: 1,
            data: vec![a, b],
        };
        let img = merge_stack(&[(f(1000, 50), 0.5), (f(1000, 100), 1.0)], &cam).unwrap();
        assert_eq!(img.saturated, vec![0]);
        assert_eq!(img.data[0], 2000.0); // lower bound: saturation / shortest exposure
        let err = merge_stack(&[(f(1000, 1000), 0.5), (f(1000, 1000), 1.0)], &cam)
            .unwrap_err()
            .to_string();
        assert!(err.contains("fully clipped"), "{err}");
        let err = merge_stack(
            &[
                (f(1, 2), 0.5),
                (
                    Frame {
                        width: 1,
                        height: 1,
                        data: vec![0],
                    },
                    1.0,
                ),
            ],
            &cam,
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("frame 1 is 1x1 px"), "{err}");
        let err = merge_stack(&[(f(1, 2), 0.0)], &cam)
            .unwrap_err()
            .to_string();
        assert!(err.contains("exposure_s = 0"), "{err}");
    }
}
