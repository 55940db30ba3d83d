//! Fresnel reflection at a smooth dielectric boundary (unpolarised light), its angular moments
//! and the diffusion boundary constants derived from them.
//!
//! `eta` is always the relative index n_incident / n_transmitted. For the moments and the
//! boundary constants it is n_medium / n_outside (light *inside* the scattering medium hitting
//! the boundary), so a silicone slab (n = 1.41) in air has eta = 1.41 and total internal
//! reflection above 45.2 degrees.
//!
//! Moments C_n(eta) = integral over mu in [0, 1] of F_r(eta, mu) mu^n dmu (d'Eon & Irving 2011,
//! section 5 and their appendix; the same fits as pbrt's `FresnelMoment1/2`). Two ways are
//! provided and a test holds them together:
//! - [`moment_fit`]: the published polynomial fits. Over eta in [1.2, 1.6] they are within
//!   0.25 % of exact for C1 but up to 1.8 % off for C2 (0.63 % at 1.41); the derived A, C_phi
//!   and C_E stay within 0.45 % (tests/fresnel_moments.rs);
//! - [`moment_exact`]: quadrature of the exact unpolarised Fresnel equations (error < 1e-12).
//!
//! The quantized-diffusion model uses the exact moments by default ([`MomentMethod::Exact`]):
//! they cost a few microseconds per model and remove the fits' 0.4 % error in C_E at eta = 1.41;
//! the fits stay available for comparison with implementations that use them.

/// Exact unpolarised Fresnel reflectance for light arriving with `cos_i` (cosine of the angle to
/// the normal, in [0, 1]) from a medium of index `n_i` onto one of index `n_t`.
/// Returns 1 under total internal reflection.
pub fn reflectance(n_i: f64, n_t: f64, cos_i: f64) -> f64 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin_i2 = (1.0 - cos_i * cos_i).max(0.0);
    let ratio = n_i / n_t;
    let sin_t2 = ratio * ratio * sin_i2;
    if sin_t2 >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin_t2).sqrt();
    let rs = (n_i * cos_i - n_t * cos_t) / (n_i * cos_i + n_t * cos_t);
    let rp = (n_t * cos_i - n_i * cos_t) / (n_t * cos_i + n_i * cos_t);
    0.5 * (rs * rs + rp * rp)
}

/// Unpolarised Fresnel transmittance 1 - R (0 under total internal reflection).
pub fn transmittance(n_i: f64, n_t: f64, cos_i: f64) -> f64 {
    1.0 - reflectance(n_i, n_t, cos_i)
}

/// Cosine of the critical angle for light going from `n_i` into `n_t`, or `None` when
/// n_i <= n_t (no total internal reflection).
pub fn critical_cos(n_i: f64, n_t: f64) -> Option<f64> {
    if n_i > n_t {
        let s = n_t / n_i;
        Some((1.0 - s * s).sqrt())
    } else {
        None
    }
}

/// The d'Eon & Irving (2011) polynomial fit of the Fresnel moment C_n(eta), n = 1 or 2
/// (pbrt's `FresnelMoment1`/`FresnelMoment2`). Panics for other orders, which have no fit.
pub fn moment_fit(n: u32, eta: f64) -> f64 {
    let e = eta;
    let (e2, e3, e4, e5) = (e * e, e * e * e, e * e * e * e, e * e * e * e * e);
    match (n, eta < 1.0) {
        (1, true) => {
            0.5 * (0.919317 - 3.4793 * e + 6.75335 * e2 - 7.80989 * e3 + 4.98554 * e4
                - 1.36881 * e5)
        }
        (1, false) => {
            0.5 * (-9.23372 + 22.2272 * e - 20.9292 * e2 + 10.2291 * e3 - 2.54396 * e4
                + 0.254913 * e5)
        }
        (2, true) => {
            (0.828421 - 2.62051 * e + 3.36231 * e2 - 1.95284 * e3 + 0.236494 * e4 + 0.145787 * e5)
                / 3.0
        }
        (2, false) => {
            let r = 1.0 / e;
            (-1641.1 + 135.926 * r * r * r - 656.175 * r * r + 1376.53 * r + 1213.67 * e
                - 568.556 * e2
                + 164.798 * e3
                - 27.0181 * e4
                + 1.91826 * e5)
                / 3.0
        }
        _ => panic!("moment_fit: no fit for order {n} (only 1 and 2)"),
    }
}

/// C_n(eta) by quadrature of the exact unpolarised Fresnel reflectance, any order n >= 0.
///
/// For eta > 1 the range mu < mu_c (total internal reflection) is integrated in closed form, and
/// the rest is integrated over the transmitted cosine c (mu^2 = 1 - (1 - c^2)/eta^2), which
/// removes the square-root kink of F_r at the critical angle. The smooth remainder is integrated
/// by adaptive Simpson to an absolute error below 1e-13 (it resolves the narrow grazing-angle
/// structure that appears as eta approaches 1).
pub fn moment_exact(n: u32, eta: f64) -> f64 {
    if eta == 1.0 {
        return 0.0;
    }
    let np1 = f64::from(n + 1);
    if eta > 1.0 {
        let mu_c = critical_cos(eta, 1.0).unwrap_or(0.0);
        let tir = mu_c.powf(np1) / np1;
        let inv_eta2 = 1.0 / (eta * eta);
        let rest = adaptive_simpson(
            &|c: f64| {
                let mu = (1.0 - (1.0 - c * c) * inv_eta2).max(0.0).sqrt();
                // mu^n dmu = mu^(n-1) c dc / eta^2
                reflectance(eta, 1.0, mu) * mu.powi(n as i32 - 1) * c * inv_eta2
            },
            0.0,
            1.0,
            1e-13,
        );
        tir + rest
    } else {
        adaptive_simpson(
            &|mu: f64| reflectance(eta, 1.0, mu) * mu.powi(n as i32),
            0.0,
            1.0,
            1e-13,
        )
    }
}

/// Adaptive Simpson quadrature of a smooth integrand on [a, b] to absolute error `tol`.
fn adaptive_simpson(f: &dyn Fn(f64) -> f64, a: f64, b: f64, tol: f64) -> f64 {
    #[allow(clippy::too_many_arguments)] // the recursion carries its cached samples
    fn step(
        f: &dyn Fn(f64) -> f64,
        a: f64,
        b: f64,
        fa: f64,
        fm: f64,
        fb: f64,
        whole: f64,
        tol: f64,
        depth: u32,
    ) -> f64 {
        let m = 0.5 * (a + b);
        let (lm, rm) = (0.5 * (a + m), 0.5 * (m + b));
        let (flm, frm) = (f(lm), f(rm));
        let left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
        let right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
        let delta = left + right - whole;
        if depth == 0 || delta.abs() <= 15.0 * tol {
            left + right + delta / 15.0
        } else {
            step(f, a, m, fa, flm, fm, left, 0.5 * tol, depth - 1)
                + step(f, m, b, fm, frm, fb, right, 0.5 * tol, depth - 1)
        }
    }
    // Start from 16 panels so that a feature narrower than the interval cannot hide between
    // the first three samples.
    let panels = 16;
    let h = (b - a) / f64::from(panels);
    (0..panels)
        .map(|i| {
            let (x0, x1) = (a + h * f64::from(i), a + h * f64::from(i + 1));
            let (f0, fm, f1) = (f(x0), f(0.5 * (x0 + x1)), f(x1));
            step(
                f,
                x0,
                x1,
                f0,
                fm,
                f1,
                h / 6.0 * (f0 + 4.0 * fm + f1),
                tol / f64::from(panels),
                40,
            )
        })
        .sum()
}

/// How the boundary constants obtain their Fresnel moments.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MomentMethod {
    /// Quadrature of the exact Fresnel equations (the default).
    #[default]
    Exact,
    /// The d'Eon & Irving (2011) polynomial fits.
    Fit,
}

/// Diffusion boundary constants for a medium of relative index `eta` = n_medium / n_outside.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryConstants {
    pub eta: f64,
    /// First Fresnel moment C1 = integral F_r mu dmu.
    pub c1: f64,
    /// Second Fresnel moment C2 = integral F_r mu^2 dmu.
    pub c2: f64,
    /// Boundary mismatch A = (1 + 3 C2) / (1 - 2 C1): the extrapolation distance is 2 A D.
    pub a: f64,
    /// Weight of the fluence in the exitance, C_phi = (1 - 2 C1) / 4.
    pub c_phi: f64,
    /// Weight of the flux in the exitance, C_E = (1 - 3 C2) / 2.
    pub c_e: f64,
}

impl BoundaryConstants {
    pub fn new(eta: f64, method: MomentMethod) -> Self {
        let (c1, c2) = match method {
            MomentMethod::Exact => (moment_exact(1, eta), moment_exact(2, eta)),
            MomentMethod::Fit => (moment_fit(1, eta), moment_fit(2, eta)),
        };
        Self {
            eta,
            c1,
            c2,
            a: (1.0 + 3.0 * c2) / (1.0 - 2.0 * c1),
            c_phi: (1.0 - 2.0 * c1) / 4.0,
            c_e: (1.0 - 3.0 * c2) / 2.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_incidence_matches_closed_form() {
        for &(n1, n2) in &[(1.0f64, 1.41f64), (1.41, 1.0), (1.0, 1.5), (1.33, 1.0)] {
            let expected = ((n1 - n2) / (n1 + n2)).powi(2);
            assert!((reflectance(n1, n2, 1.0) - expected).abs() < 1e-15);
        }
        assert!((reflectance(1.0, 1.41, 1.0) - 0.028942339147053235).abs() < 1e-15);
    }

    #[test]
    fn total_internal_reflection_beyond_critical_angle() {
        let mu_c = critical_cos(1.41, 1.0).unwrap();
        assert!((mu_c - (1.0 - 1.0 / (1.41f64 * 1.41)).sqrt()).abs() < 1e-15);
        assert_eq!(reflectance(1.41, 1.0, mu_c * 0.999), 1.0);
        assert_eq!(transmittance(1.41, 1.0, 0.1), 0.0);
        assert!(reflectance(1.41, 1.0, mu_c * 1.001) < 1.0);
        assert!(critical_cos(1.0, 1.41).is_none());
    }

    #[test]
    fn brewster_angle_has_no_p_reflection() {
        // At Brewster's angle (tan theta = n_t / n_i) rp vanishes, so R = rs^2 / 2.
        let (n1, n2) = (1.0f64, 1.41f64);
        let theta = (n2 / n1).atan();
        let cos_i = theta.cos();
        let cos_t = (1.0 - (n1 / n2 * theta.sin()).powi(2)).sqrt();
        let rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
        assert!((reflectance(n1, n2, cos_i) - 0.5 * rs * rs).abs() < 1e-15);
    }

    #[test]
    fn reflectance_is_reciprocal() {
        // Stokes reciprocity: R(n1 -> n2, theta_i) = R(n2 -> n1, theta_t).
        for k in 0..=20 {
            let cos_i = 0.05 + 0.95 * k as f64 / 20.0;
            let sin_t = (1.0 - cos_i * cos_i).sqrt() / 1.41;
            let cos_t = (1.0 - sin_t * sin_t).sqrt();
            let a = reflectance(1.0, 1.41, cos_i);
            let b = reflectance(1.41, 1.0, cos_t);
            assert!((a - b).abs() < 1e-13, "cos_i = {cos_i}: {a} vs {b}");
        }
    }

    #[test]
    fn boundary_constants_at_index_one_are_trivial() {
        let b = BoundaryConstants::new(1.0, MomentMethod::Exact);
        assert_eq!((b.c1, b.c2, b.a), (0.0, 0.0, 1.0));
        assert_eq!((b.c_phi, b.c_e), (0.25, 0.5));
    }
}
