//! The shadow-edge response of one band (paper section 8.3 and Figures 7 and 9): a slab lit
//! uniformly on one side of a straight, sharp shadow edge glows into the shadow because light
//! entering on the lit side leaves the surface up to a few mean free paths away, according to
//! the radial profile R_d(r) of eq. 1.
//!
//! With the lit half-plane at x' < 0 and x the signed distance from the edge (positive into the
//! shadow), the exitance is the profile integrated over the lit half-plane:
//!
//!   E(x) = int_{x' < 0} R_d(|p - p'|) dA'.
//!
//! For x >= 0, a ring of radius r > x around p lies in the lit half-plane over an angle
//! 2 acos(x / r), so
//!
//!   E(x) = int_x^inf R_d(r) 2 r acos(x / r) dr,        E(-x) = rho_p - E(x),
//!
//! where rho_p = 2 pi int_0^inf R_d(r) r dr is the profile's total (the integral of eq. 2).
//! Substituting r = x cosh t removes the square-root singularity of acos at r = x and turns
//! the long tail into a uniform grid in t (acos(1 / cosh t) = atan(sinh t)):
//!
//!   E(x) = int_0^inf R_d(x cosh t) 2 x^2 cosh t sinh t atan(sinh t) dt.
//!
//! [`EdgeResponse::fraction`] is E(x) / rho_p: 1 deep in the light, 1/2 exactly on the edge,
//! 0 deep in the shadow. The profile itself comes from the forward model as a black box
//! (the QD shape of eq. 1 or any other [`ForwardModel`](tintlab_fit::forward::ForwardModel)),
//! tabulated once on a logarithmic radius grid and interpolated (Catmull-Rom in
//! (ln r, ln R_d)), so the edge costs a few hundred table look-ups per position.

use crate::{EditError, Result};

/// Radius samples per decade of the tabulated profile.
const PER_DECADE: usize = 48;
/// The grid starts this far below the mean free path (the profile is flat there).
const START_MFP: f64 = 1e-3;
/// ... and ends this far above it unless the profile has died out earlier.
const END_MFP: f64 = 1e6;
/// Tail cut: where R_d r^2 (the weight per ln r of the total) falls below this share of its peak.
const TAIL_CUT: f64 = 1e-13;
/// Step in t of the edge integral, about the table's step in ln r (the tests' worst error
/// against the closed form, 1.1e-6, is the same at 0.025, 0.05 and 0.1: the profile table,
/// not this step, limits it).
const T_STEP: f64 = 0.05;

/// The edge integral's t grid runs to here (cosh 40 = 1.2e17: any r_max / x the bisections ask).
const T_END: f64 = 40.0;

/// (ln cosh t, cosh t sinh t atan(sinh t)) at t = i T_STEP.
fn t_grid() -> &'static [(f64, f64)] {
    static GRID: std::sync::OnceLock<Vec<(f64, f64)>> = std::sync::OnceLock::new();
    GRID.get_or_init(|| {
        (0..=(T_END / T_STEP) as usize)
            .map(|i| {
                let t = i as f64 * T_STEP;
                let (sh, ch) = (t.sinh(), t.cosh());
                (ch.ln(), ch * sh * sh.atan())
            })
            .collect()
    })
}

/// One band's normalised radial profile, tabulated, and its shadow-edge response.
#[derive(Debug, Clone)]
pub struct EdgeResponse {
    ln_r0: f64,
    h: f64,
    /// ln R_d at r_i = exp(ln_r0 + i h), shape only (scaled so the total is 1).
    ln_profile: Vec<f64>,
    r_max_mm: f64,
    /// The profile's total 2 pi int R r dr before normalisation (the model's arbitrary scale).
    raw_total: f64,
}

impl EdgeResponse {
    /// Tabulate the profile `profile(radii_mm)` (any positive scale) of a material whose length
    /// scale is `mean_free_path_mm` (1 / sigma_t').
    pub fn from_profile(
        mean_free_path_mm: f64,
        profile: impl FnOnce(&[f64]) -> Result<Vec<f64>>,
    ) -> Result<EdgeResponse> {
        if !(mean_free_path_mm.is_finite() && mean_free_path_mm > 0.0) {
            return Err(EditError::Invalid(format!(
                "mean free path {mean_free_path_mm} mm must be a positive number"
            )));
        }
        let h = std::f64::consts::LN_10 / PER_DECADE as f64;
        let ln_r0 = (START_MFP * mean_free_path_mm).ln();
        let n = ((END_MFP / START_MFP).log10() * PER_DECADE as f64).round() as usize + 1;
        let radii: Vec<f64> = (0..n).map(|i| (ln_r0 + i as f64 * h).exp()).collect();
        let values = profile(&radii)?;
        if values.len() != radii.len() {
            return Err(EditError::Invalid(format!(
                "the forward model returned {} profile values for {} radii",
                values.len(),
                radii.len()
            )));
        }
        if let Some((i, v)) = values
            .iter()
            .enumerate()
            .find(|(_, v)| !(v.is_finite() && **v >= 0.0))
        {
            return Err(EditError::Invalid(format!(
                "the forward model's profile is {v} at r = {:.3e} mm; a profile must be finite and >= 0",
                radii[i]
            )));
        }
        // Keep the grid up to where the profile's weight per ln r has died out.
        let weight: Vec<f64> = values.iter().zip(&radii).map(|(v, r)| v * r * r).collect();
        let peak = weight.iter().cloned().fold(0.0, f64::max);
        if peak <= 0.0 {
            return Err(EditError::Invalid(
                "the forward model's profile is zero everywhere: no light leaves the surface"
                    .into(),
            ));
        }
        let last = weight
            .iter()
            .rposition(|w| *w > TAIL_CUT * peak)
            .unwrap_or(0);
        // Two more nodes so the interpolation stencil at the end stays inside the table.
        let keep = (last + 3).min(n);
        let mut ln_profile: Vec<f64> = values[..keep]
            .iter()
            .map(|v| if *v > 0.0 { v.ln() } else { f64::NEG_INFINITY })
            .collect();
        // Holes (underflow to zero) inside the kept range would break the log interpolation.
        if ln_profile.iter().any(|v| !v.is_finite()) {
            let floor = (TAIL_CUT * peak / radii[keep - 1].powi(2)).ln() - 10.0;
            for v in &mut ln_profile {
                if !v.is_finite() {
                    *v = floor;
                }
            }
        }
        let mut e = EdgeResponse {
            ln_r0,
            h,
            ln_profile,
            r_max_mm: radii[keep - 1],
            raw_total: 1.0,
        };
        let total = e.total_of_table();
        e.raw_total = total;
        let shift = total.ln();
        for v in &mut e.ln_profile {
            *v -= shift;
        }
        Ok(e)
    }

    /// The model's own total of the profile (2 pi int R_d r dr, eq. 2's integral) in whatever
    /// scale the model returned.
    pub fn raw_total(&self) -> f64 {
        self.raw_total
    }

    /// Where the tabulated profile ends (beyond it, R_d is taken as zero).
    pub fn r_max_mm(&self) -> f64 {
        self.r_max_mm
    }

    /// The normalised profile (total 1) at `r_mm`, interpolated.
    pub fn profile(&self, r_mm: f64) -> f64 {
        if r_mm <= 0.0 {
            return self.ln_profile[0].exp();
        }
        self.profile_ln(r_mm.ln())
    }

    /// The profile at r = exp(`ln_r`); zero from the table's end on.
    fn profile_ln(&self, ln_r: f64) -> f64 {
        let n = self.ln_profile.len();
        let u = ((ln_r - self.ln_r0) / self.h).max(0.0);
        if u >= (n - 1) as f64 {
            return 0.0;
        }
        let i = (u as usize).min(n - 2);
        let s = u - i as f64;
        let at = |k: isize| self.ln_profile[k.clamp(0, n as isize - 1) as usize];
        let (p0, p1, p2, p3) = (
            at(i as isize - 1),
            at(i as isize),
            at(i as isize + 1),
            at(i as isize + 2),
        );
        // Catmull-Rom in (ln r, ln R): the profile is smooth in both.
        let ln_v = p1
            + 0.5
                * s
                * (p2 - p0
                    + s * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3 + s * (3.0 * (p1 - p2) + p3 - p0)));
        ln_v.exp()
    }

    /// 2 pi int R r dr on the table (Simpson in ln r) plus the flat disc inside its first radius.
    fn total_of_table(&self) -> f64 {
        let n = self.ln_profile.len();
        let f = |i: usize| {
            let r = (self.ln_r0 + i as f64 * self.h).exp();
            self.ln_profile[i].exp() * r * r
        };
        let mut sum = 0.0;
        let m = if (n - 1).is_multiple_of(2) {
            n - 1
        } else {
            n - 2
        };
        for i in 0..=m {
            let w = if i == 0 || i == m {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            sum += w * f(i);
        }
        let mut total = sum * self.h / 3.0;
        if m < n - 1 {
            total += 0.5 * self.h * (f(m) + f(n - 1));
        }
        let r0 = self.ln_r0.exp();
        2.0 * std::f64::consts::PI * (total + 0.5 * self.ln_profile[0].exp() * r0 * r0)
    }

    /// E(x) / rho_p: the share of the lit level at signed distance `x_mm` from the edge
    /// (negative: lit side, positive: shadow side).
    pub fn fraction(&self, x_mm: f64) -> f64 {
        if x_mm < 0.0 {
            return 1.0 - self.shadow_fraction(-x_mm);
        }
        self.shadow_fraction(x_mm)
    }

    /// E(x) / rho_p for x >= 0 by the t-substitution in the module docs, Simpson's rule on a
    /// fixed grid in t (shared by every x, so its transcendental functions are tabulated once;
    /// beyond the table's end, where r > r_max, the profile is zero).
    fn shadow_fraction(&self, x_mm: f64) -> f64 {
        if x_mm == 0.0 {
            return 0.5;
        }
        if x_mm >= self.r_max_mm {
            return 0.0;
        }
        let grid = t_grid();
        let t_max = (self.r_max_mm / x_mm).acosh();
        let mut n = (t_max / T_STEP).ceil() as usize;
        n += n % 2;
        let n = n.clamp(8, grid.len() - 1 - (grid.len() - 1) % 2);
        let ln_x = x_mm.ln();
        let g = |i: usize| {
            let (ln_cosh, weight) = grid[i];
            self.profile_ln(ln_x + ln_cosh) * weight
        };
        let mut sum = g(0) + g(n);
        for i in 1..n {
            sum += if i % 2 == 1 { 4.0 } else { 2.0 } * g(i);
        }
        (2.0 * x_mm * x_mm * sum * T_STEP / 3.0).clamp(0.0, 0.5)
    }

    /// The distance into the shadow (mm) where the light has fallen to `level` of the lit side
    /// (0 < level < 1/2); e.g. 0.25, half the value on the edge.
    pub fn shadow_distance_mm(&self, level: f64) -> Result<f64> {
        if !(level > 0.0 && level < 0.5) {
            return Err(EditError::Invalid(format!(
                "shadow level {level} must lie strictly between 0 and 0.5 of the lit side"
            )));
        }
        let (mut lo, mut hi) = (0.0, self.r_max_mm);
        // Bisection in ln x below the table's end: E decreases monotonically into the shadow.
        for _ in 0..60 {
            let mid = if lo == 0.0 {
                hi * 1e-6
            } else {
                (lo * hi).sqrt()
            };
            if self.shadow_fraction(mid) > level {
                lo = mid;
            } else {
                hi = mid;
            }
            // 1e-6 relative: far below a pixel of any preview.
            if hi - lo < 1e-6 * hi {
                break;
            }
        }
        Ok(0.5 * (lo + hi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2-D Gaussian of variance s^2 has the edge response erfc(x / (s sqrt 2)) / 2; checked
    /// here at a few points against values of erfc computed independently (Abramowitz-Stegun
    /// table 7.1: erfc(0.5) = 0.4795001222, erfc(1) = 0.1572992071, erfc(2) = 0.004677734981).
    #[test]
    fn gaussian_edge_matches_erfc_table() {
        let s = 0.7;
        let e = EdgeResponse::from_profile(0.1, |r| {
            Ok(r.iter().map(|r| (-r * r / (2.0 * s * s)).exp()).collect())
        })
        .unwrap();
        for (z, erfc) in [
            (0.5, 0.4795001222),
            (1.0, 0.1572992071),
            (2.0, 0.004677734981),
        ] {
            let x = z * s * std::f64::consts::SQRT_2;
            let got = e.fraction(x);
            assert!(
                (got - 0.5 * erfc).abs() < 2e-6,
                "x {x}: {got} vs {}",
                0.5 * erfc
            );
            assert!((e.fraction(-x) - (1.0 - 0.5 * erfc)).abs() < 2e-6);
        }
        assert_eq!(e.fraction(0.0), 0.5);
    }

    #[test]
    fn bad_profiles_are_refused() {
        assert!(EdgeResponse::from_profile(1.0, |r| Ok(vec![0.0; r.len()])).is_err());
        assert!(EdgeResponse::from_profile(1.0, |r| Ok(vec![f64::NAN; r.len()])).is_err());
        assert!(EdgeResponse::from_profile(1.0, |_| Ok(vec![1.0])).is_err());
        assert!(EdgeResponse::from_profile(-1.0, |r| Ok(vec![1.0; r.len()])).is_err());
    }
}
