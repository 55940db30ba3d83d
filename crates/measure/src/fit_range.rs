//! The fit range [r0, r1] of a profile: where log(r R(r)) is a straight line within a tolerance
//! (paper section 6.2 and Figure 4). Far from the source eq. 8 gives
//! R(r) ~ k exp(-r sqrt(sigma_a / D)) / r, so log(r R) is linear in r; near the fibre
//! (r not >> 1/sigma_t) and in the noise floor or at a thin slab's far boundary it bends away.
//! The paper finds the range "by shrinking the interval until a line fits within a given
//! tolerance"; we shrink from whichever end fits worse, one point at a time.

use serde::{Deserialize, Serialize};

use crate::error::{MeasureError, Result};
use crate::measurement::Profile;

/// Whether a fit range was found by [`auto_fit_range`] or set by a person.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FitRangeSource {
    Auto,
    Manual,
}

/// The interval of r (mm) used for fitting, and how it was chosen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitRange {
    pub r0_mm: f64,
    pub r1_mm: f64,
    pub source: FitRangeSource,
    /// Tolerance (natural-log units) the automatic search used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    /// Slope of the line fitted to log(r R) over the range, 1/mm (eq. 8: -sqrt(sigma_a / D)).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slope_per_mm: Option<f64>,
    /// Largest |log(r R) - line| over the range (natural-log units).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_residual: Option<f64>,
}

impl FitRange {
    /// A person's choice; checked against the profile by [`FitRange::validate_for`].
    pub fn manual(r0_mm: f64, r1_mm: f64) -> FitRange {
        FitRange {
            r0_mm,
            r1_mm,
            source: FitRangeSource::Manual,
            tolerance: None,
            slope_per_mm: None,
            max_residual: None,
        }
    }

    /// The range must be ordered, lie inside the profile, and hold at least three positive points.
    pub fn validate_for(&self, profile: &Profile) -> Result<()> {
        let (lo, hi) = (profile.r_mm[0], profile.r_mm[profile.len() - 1]);
        if !(self.r0_mm.is_finite() && self.r1_mm.is_finite() && self.r0_mm < self.r1_mm) {
            return Err(MeasureError::Invalid(format!(
                "fit range [{}, {}] mm is not an interval; give r0 < r1",
                self.r0_mm, self.r1_mm
            )));
        }
        if self.r0_mm < lo - 1e-9 || self.r1_mm > hi + 1e-9 {
            return Err(MeasureError::Invalid(format!(
                "fit range [{}, {}] mm lies outside the profile ({lo} to {hi} mm); choose r0 and r1 inside it",
                self.r0_mm, self.r1_mm
            )));
        }
        let (_, v) = profile.points_in(self.r0_mm, self.r1_mm);
        if v.len() < Profile::MIN_POINTS {
            return Err(MeasureError::Invalid(format!(
                "fit range [{}, {}] mm holds {} profile point(s); widen it to at least {}",
                self.r0_mm,
                self.r1_mm,
                v.len(),
                Profile::MIN_POINTS
            )));
        }
        if v.iter().any(|x| *x <= 0.0) {
            return Err(MeasureError::Invalid(format!(
                "fit range [{}, {}] mm contains non-positive profile values (log undefined); end it before the noise floor",
                self.r0_mm, self.r1_mm
            )));
        }
        Ok(())
    }
}

#[derive(Debug, Clone)]
pub struct FitRangeOptions {
    /// Allowed |residual| of log(r R) around the line, natural-log units (0.05 = 5 %).
    pub tolerance: f64,
    /// Added allowance in standard errors of log(r R) where the profile carries them, so noise
    /// alone does not shrink the range.
    pub noise_sigmas: f64,
    /// The search stops shrinking at this many points.
    pub min_points: usize,
    /// Points whose relative standard error exceeds this are outside the range (the noise
    /// floor); 0.5 keeps every point measured at least twice its standard error.
    pub max_relative_se: f64,
}

impl Default for FitRangeOptions {
    fn default() -> Self {
        FitRangeOptions {
            tolerance: 0.05,
            noise_sigmas: 3.0,
            min_points: 8,
            max_relative_se: 0.5,
        }
    }
}

/// Result of the automatic search.
#[derive(Debug, Clone, PartialEq)]
pub struct FitRangeSearch {
    pub range: FitRange,
    /// False when even the shortest allowed interval did not fit within the tolerance.
    pub within_tolerance: bool,
    pub points: usize,
}

/// Weighted least-squares line y = a + b x; returns (a, b).
pub fn line_fit(x: &[f64], y: &[f64], w: &[f64]) -> (f64, f64) {
    let (mut sw, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..x.len() {
        sw += w[i];
        sx += w[i] * x[i];
        sy += w[i] * y[i];
        sxx += w[i] * x[i] * x[i];
        sxy += w[i] * x[i] * y[i];
    }
    let det = sw * sxx - sx * sx;
    if det.abs() < 1e-300 {
        return (sy / sw, 0.0);
    }
    let b = (sw * sxy - sx * sy) / det;
    ((sy - b * sx) / sw, b)
}

/// Find the fit range automatically: start from the longest run of positive points (and, with
/// standard errors, of points at least twice their noise), fit a line to log(r R), and drop one
/// point from the worse-fitting end until every residual is within `tolerance` plus
/// `noise_sigmas` standard errors.
pub fn auto_fit_range(profile: &Profile, opts: &FitRangeOptions) -> Result<FitRangeSearch> {
    let n = profile.len();
    let usable = |i: usize| {
        let v = profile.value[i];
        let snr_ok = profile
            .std_error
            .as_ref()
            .is_none_or(|se| se[i] < opts.max_relative_se * v);
        v > 0.0 && v.is_finite() && profile.r_mm[i] > 0.0 && snr_ok
    };
    // Longest contiguous run of usable points.
    let (mut best, mut start) = ((0usize, 0usize), None);
    for i in 0..=n {
        match (i < n && usable(i), start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                if i - s > best.1 - best.0 {
                    best = (s, i);
                }
                start = None;
            }
            _ => {}
        }
    }
    let (mut lo, mut hi) = best; // [lo, hi)
    if hi - lo < Profile::MIN_POINTS {
        return Err(MeasureError::Invalid(format!(
            "the profile has no run of {} or more positive points above its noise; cannot choose a fit range (set one by hand or re-measure)",
            Profile::MIN_POINTS
        )));
    }
    let x: Vec<f64> = profile.r_mm.clone();
    let y: Vec<f64> = (0..n)
        .map(|i| {
            if usable(i) {
                (profile.r_mm[i] * profile.value[i]).ln()
            } else {
                0.0
            }
        })
        .collect();
    let sigma_y: Vec<f64> = (0..n)
        .map(|i| {
            profile.std_error.as_ref().map_or(0.0, |se| {
                if usable(i) {
                    se[i] / profile.value[i]
                } else {
                    0.0
                }
            })
        })
        .collect();
    let allowed: Vec<f64> = sigma_y
        .iter()
        .map(|s| opts.tolerance + opts.noise_sigmas * s)
        .collect();
    // The tolerance also acts as a model-error floor in the weights, so the precise points near
    // the fibre do not dictate the line alone.
    let w: Vec<f64> = sigma_y
        .iter()
        .map(|s| 1.0 / (opts.tolerance * opts.tolerance + s * s))
        .collect();
    let min_points = opts.min_points.max(Profile::MIN_POINTS);
    let mut within = false;
    let (mut a, mut b);
    loop {
        (a, b) = line_fit(&x[lo..hi], &y[lo..hi], &w[lo..hi]);
        let score = |i: usize| (y[i] - a - b * x[i]).abs() / allowed[i];
        let worst = (lo..hi).map(score).fold(0.0, f64::max);
        if worst <= 1.0 {
            within = true;
            break;
        }
        if hi - lo <= min_points {
            break;
        }
        // Judge each end by a few of its points so one noisy point does not steer the search.
        let m = ((hi - lo) / 20).max(1);
        let s_lo: f64 = (lo..lo + m).map(score).sum::<f64>() / m as f64;
        let s_hi: f64 = (hi - m..hi).map(score).sum::<f64>() / m as f64;
        if s_lo > s_hi {
            lo += 1;
        } else {
            hi -= 1;
        }
    }
    let max_residual = (lo..hi)
        .map(|i| (y[i] - a - b * x[i]).abs())
        .fold(0.0, f64::max);
    Ok(FitRangeSearch {
        range: FitRange {
            r0_mm: x[lo],
            r1_mm: x[hi - 1],
            source: FitRangeSource::Auto,
            tolerance: Some(opts.tolerance),
            slope_per_mm: Some(b),
            max_residual: Some(max_residual),
        },
        within_tolerance: within,
        points: hi - lo,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profile(f: impl Fn(f64) -> f64, r0: f64, dr: f64, n: usize) -> Profile {
        let r: Vec<f64> = (0..n).map(|i| r0 + dr * i as f64).collect();
        let value = r.iter().map(|&r| f(r)).collect();
        Profile {
            r_mm: r,
            value,
            std_error: None,
        }
    }

    #[test]
    fn a_pure_asymptote_keeps_the_whole_profile() {
        // Eq. 8 exactly: log(r R) is a line of slope -1.3/mm everywhere.
        let p = profile(|r| 2.0 * (-1.3 * r).exp() / r, 0.9, 0.05, 200);
        let s = auto_fit_range(&p, &FitRangeOptions::default()).unwrap();
        assert!(s.within_tolerance);
        assert_eq!((s.range.r0_mm, s.range.r1_mm), (0.9, p.r_mm[199]));
        assert!((s.range.slope_per_mm.unwrap() + 1.3).abs() < 1e-9);
    }

    #[test]
    fn near_field_curvature_and_noise_floor_are_cut() {
        // A near-field excess decaying as exp(-3 r) (relative 0.5 at r = 0.9 mm, below 5 % from
        // about r = 1.6 mm) and a constant floor that dominates beyond r ~ 8 mm.
        let f = |r: f64| (-r).exp() / r * (1.0 + 7.4 * (-3.0 * r).exp()) + 2e-5;
        let p = profile(f, 0.9, 0.05, 260);
        let s = auto_fit_range(&p, &FitRangeOptions::default()).unwrap();
        assert!(s.within_tolerance);
        // Where the excess and the floor are each below 5 %: ln(1 + 7.4 e^{-3r}) < 0.05 at
        // r > 1.66; floor/signal < 0.05 at r < ~7.4.
        assert!(s.range.r0_mm > 1.2 && s.range.r0_mm < 2.2, "{:?}", s.range);
        assert!(s.range.r1_mm > 5.0 && s.range.r1_mm < 8.5, "{:?}", s.range);
        assert!(
            (s.range.slope_per_mm.unwrap() + 1.0).abs() < 0.05,
            "{:?}",
            s.range
        );
        s.range.validate_for(&p).unwrap();
    }

    #[test]
    fn manual_ranges_are_checked() {
        let p = profile(|r| (-r).exp(), 1.0, 0.1, 30);
        assert!(FitRange::manual(1.5, 3.0).validate_for(&p).is_ok());
        assert!(FitRange::manual(3.0, 1.5)
            .validate_for(&p)
            .unwrap_err()
            .to_string()
            .contains("r0 < r1"));
        assert!(FitRange::manual(0.2, 3.0)
            .validate_for(&p)
            .unwrap_err()
            .to_string()
            .contains("outside the profile"));
        assert!(FitRange::manual(1.5, 1.55)
            .validate_for(&p)
            .unwrap_err()
            .to_string()
            .contains("holds 1 profile point"));
    }
}
