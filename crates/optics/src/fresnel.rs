//! Fresnel reflection at a smooth dielectric boundary (unpolarised light).
//!
//! `eta` is always the relative index n_incident / n_transmitted. Moments, the diffusion boundary
//! constants (A, C_phi, C_E) and their tests live here too.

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
