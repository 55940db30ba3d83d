//! Error functions for the diffusion weights: erf, erfc and the scaled complementary error
//! function erfcx(x) = exp(x^2) erfc(x).
//!
//! Rust's std has none of them. We use the `puruspe` crate: its `erfcx` is a port of libcerf's
//! (Chebyshev interpolants for moderate x, the asymptotic expansion for large x), which
//! stays accurate where exp(x^2) * erfc(x) computed naively overflows (x > 26) or loses every
//! digit to underflow. `tests/special_erfcx.rs` checks all three against 40-digit mpmath values
//! (`tests/fixtures/erfcx_mpmath.json`) from x = -5 to 1e6.
//!
//! The quantized-diffusion depth integrals (d'Eon & Irving 2011, eq. 8 and its flux counterpart)
//! need erfc(k) exp(k^2 + e) with e <= 0; written as erfcx(k) exp(e) it cannot overflow for any k.

/// The error function.
#[inline]
pub fn erf(x: f64) -> f64 {
    // puruspe asserts on NaN (its Chebyshev branch takes it for a negative argument); a NaN
    // in is a NaN out here, never a panic.
    if x.is_nan() {
        return f64::NAN;
    }
    puruspe::erf(x)
}

/// The complementary error function 1 - erf(x), accurate in the far tail (no cancellation).
#[inline]
pub fn erfc(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    puruspe::erfc(x)
}

/// The scaled complementary error function exp(x^2) erfc(x).
///
/// Finite and accurate for every x >= -26 (it grows like 2 exp(x^2) for negative x and overflows
/// below about -26.6); for x >= 0 it lies in (0, 1] and behaves like 1 / (x sqrt(pi)) for large x.
#[inline]
pub fn erfcx(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    puruspe::erfcx(x)
}

#[cfg(test)]
mod tests {
    #[test]
    fn nan_in_is_nan_out_never_a_panic() {
        for f in [super::erf, super::erfc, super::erfcx] {
            assert!(f(f64::NAN).is_nan());
        }
        assert_eq!(super::erfc(f64::INFINITY), 0.0);
        assert_eq!(super::erf(f64::NEG_INFINITY), -1.0);
    }

    use super::*;

    #[test]
    fn erfcx_is_erfc_scaled_where_both_are_representable() {
        for &x in &[0.0f64, 0.3, 1.0, 2.5, 5.0] {
            let direct = (x * x).exp() * erfc(x);
            assert!((erfcx(x) - direct).abs() <= 1e-14 * direct, "x = {x}");
        }
    }

    #[test]
    fn erfcx_large_argument_follows_asymptote() {
        // erfcx(x) = 1/(x sqrt(pi)) (1 - 1/(2x^2) + 3/(4x^4) - ...).
        for &x in &[50.0, 1e3, 1e6, 1e12] {
            let r = 1.0 / (x * x);
            let asym = (1.0 - 0.5 * r + 0.75 * r * r) / (x * std::f64::consts::PI.sqrt());
            assert!((erfcx(x) / asym - 1.0).abs() < 1e-9, "x = {x}");
        }
    }
}
