//! The appearance distance of one band (paper eq. 7 and 9):
//!
//!   F = E(R_d, R_d') + (rho - rho')^2,
//!   E = 1/(r1 - r0) int_{r0}^{r1} [ (R_d(r)/mu)^(1/3) - (R_d'(r)/mu')^(1/3) ]^2 dr      (eq. 9)
//!
//! with mu, mu' the mean values of the profiles over the fit range [r0, r1] (the light source's
//! intensity in a profile capture is unknown, so only shapes are compared), and the reflectance
//! in the measurement's own convention. The integral is the trapezoid rule over the measured radii
//! inside the fit range, written as a sum of squared residuals so that least-squares solvers
//! minimise exactly F: e_i = sqrt(w_i) [(R_i/mu)^(1/3) - t_i], plus one residual
//! sqrt(weight) (rho - rho').
//!
//! The solvers weight the reflectance residual by [`ReflectanceTerm`]: by default relative,
//! w0 ((rho - rho')/rho')^2, which the validation benchmark showed to predict far better than
//! eq. 7's absolute difference (see [`RELATIVE_REFLECTANCE_WEIGHT`]); `absolute` is the paper's.
//! The [`Distance`] reported to users stays eq. 7's F, so distances remain comparable with the
//! paper's.

use tintlab_measure::{BandMeasurement, ReflectanceConvention};

use crate::error::{FitError, Result};
use crate::forward::{ForwardModel, SlabBand};

/// One measured band, prepared for repeated comparisons with model predictions.
#[derive(Debug, Clone, PartialEq)]
pub struct BandTarget {
    /// Radii inside the fit range, mm.
    pub r_mm: Vec<f64>,
    /// Trapezoid weights over [r0, r1] divided by (r1 - r0): they sum to one.
    pub weights: Vec<f64>,
    /// The measured profile divided by its mean over the range, cube-rooted (eq. 9's second term).
    pub cube_roots: Vec<f64>,
    /// Measured reflectance, in `convention`.
    pub reflectance: f64,
    pub convention: ReflectanceConvention,
    /// Weight of the reflectance term in the residuals the solvers minimise:
    /// F_solver = E + weight (rho - rho')^2. Set from the fit's [`ReflectanceWeighting`] when the
    /// target is made (relative: weight = w0 / rho'^2).
    pub reflectance_weight: f64,
}

/// Eq. 7's weight of the reflectance term.
pub const PAPER_REFLECTANCE_WEIGHT: f64 = 1.0;

/// The weight w0 of the relative reflectance term, F = E + w0 ((rho - rho') / rho')^2.
///
/// Why relative: the device's reflectance noise is proportional to rho (0.1 % relative), so a
/// maximum-likelihood weighting of a dark sample's reflectance is 1/rho'^2 times a bright one's;
/// with eq. 7's absolute difference a dark dilution sample (rho' ~ 0.03) contributes almost
/// nothing beyond its profile, and the scattering of strongly absorbing pigments is left
/// undetermined (black's sigma_s off by -100 % to +70 % in the validation benchmark, within
/// 8 % with this term). w0 sets the balance against E: with N profile points of 1 % noise
/// (1/3 % on the cube roots) and 0.1 % on rho, noise alone gives w0 ~ 11 / N, 0.1-0.5 for our
/// fit ranges; the profile model's own (correlated) error makes E count less, so more.
///
/// Why 2: what is left of the pigment fit's error is the profiles' model error in the database
/// samples, and weighing the reflectances more counters it once they are quiet enough to be
/// trusted (the database's reflectances at
/// [`crate::dilution_db::DATABASE_REFLECTANCE_PHOTONS`]). A scan of w0 on the validation
/// benchmark chose it: larger values gain little and smaller ones let the profiles' model error
/// through (docs/validation.md). Pinned by the full validation benchmark's accuracy assertions
/// (`cargo test -p tintlab-fit --release --test mc_validation -- --ignored`) and by the
/// single-sample recovery grid of `tests/mc_sample_fit.rs`, which holds at this weight.
pub const RELATIVE_REFLECTANCE_WEIGHT: f64 = 2.0;

/// Below this the measured reflectance is treated as this for the relative term's weight (a
/// black sample's rho' of ~0 must not give an unbounded weight).
const RELATIVE_FLOOR: f64 = 1e-3;

/// How eq. 7's reflectance term is weighted in every fit (sample, pigment, recipe).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReflectanceTerm {
    /// The paper's eq. 7: (rho - rho')^2.
    Absolute,
    /// w0 ((rho - rho')/rho')^2 with [`RELATIVE_REFLECTANCE_WEIGHT`] (the default; see there).
    #[default]
    Relative,
}

impl ReflectanceTerm {
    pub fn as_str(self) -> &'static str {
        match self {
            ReflectanceTerm::Absolute => "absolute",
            ReflectanceTerm::Relative => "relative",
        }
    }

    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "absolute" => Ok(ReflectanceTerm::Absolute),
            "relative" => Ok(ReflectanceTerm::Relative),
            other => Err(FitError::Invalid(format!(
                "reflectance term '{other}': use 'relative' (default) or 'absolute' (the paper's eq. 7)"
            ))),
        }
    }

    /// The solver weight of a target with measured reflectance `rho`.
    pub fn weight(self, w0: f64, rho: f64) -> f64 {
        match self {
            ReflectanceTerm::Absolute => w0,
            ReflectanceTerm::Relative => w0 / rho.max(RELATIVE_FLOOR).powi(2),
        }
    }

    /// The default weight w0 of this term.
    pub fn default_w0(self) -> f64 {
        match self {
            ReflectanceTerm::Absolute => PAPER_REFLECTANCE_WEIGHT,
            ReflectanceTerm::Relative => RELATIVE_REFLECTANCE_WEIGHT,
        }
    }
}

impl std::fmt::Display for ReflectanceTerm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// How a fit weights the reflectance term: the term and its weight w0 (F_solver = E + w0 term).
/// A field of every fit's options (sample, pigment, recipe, poured-mix); recorded with results as
/// `reflectance_term` and `reflectance_weight`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReflectanceWeighting {
    #[serde(rename = "reflectance_term")]
    pub term: ReflectanceTerm,
    /// w0; the term's default is [`ReflectanceTerm::default_w0`].
    #[serde(rename = "reflectance_weight")]
    pub w0: f64,
}

impl Default for ReflectanceWeighting {
    fn default() -> Self {
        ReflectanceWeighting::for_term(ReflectanceTerm::default())
    }
}

impl ReflectanceWeighting {
    /// `term` with its default w0.
    pub fn for_term(term: ReflectanceTerm) -> Self {
        ReflectanceWeighting {
            term,
            w0: term.default_w0(),
        }
    }

    /// `term` with weight `w0` (its default when `None`); w0 must be finite and > 0.
    pub fn new(term: ReflectanceTerm, w0: Option<f64>) -> Result<Self> {
        let w = ReflectanceWeighting {
            term,
            w0: w0.unwrap_or_else(|| term.default_w0()),
        };
        w.check()?;
        Ok(w)
    }

    /// Refuse a weight that is not a finite number > 0.
    pub fn check(&self) -> Result<()> {
        if self.w0.is_finite() && self.w0 > 0.0 {
            Ok(())
        } else {
            Err(FitError::Invalid(format!(
                "reflectance weight {} must be a finite number > 0 (default {} for the {} term)",
                self.w0,
                self.term.default_w0(),
                self.term
            )))
        }
    }

    /// The solver weight of a target with measured reflectance `rho`.
    pub fn weight(&self, rho: f64) -> f64 {
        self.term.weight(self.w0, rho)
    }
}

/// Trapezoid weights over the (increasing) radii, normalised to sum to one.
pub fn trapezoid_weights(r: &[f64]) -> Vec<f64> {
    let n = r.len();
    let mut w = vec![0.0; n];
    for i in 0..n.saturating_sub(1) {
        let h = 0.5 * (r[i + 1] - r[i]);
        w[i] += h;
        w[i + 1] += h;
    }
    let total: f64 = w.iter().sum();
    w.iter().map(|x| x / total).collect()
}

/// Mean of `v` under normalised weights.
fn weighted_mean(v: &[f64], w: &[f64]) -> f64 {
    v.iter().zip(w).map(|(a, b)| a * b).sum()
}

impl BandTarget {
    /// From a measured band: the points of its fit range.
    pub fn from_band(
        band: &BandMeasurement,
        convention: ReflectanceConvention,
        weighting: ReflectanceWeighting,
    ) -> Result<BandTarget> {
        let (r, v) = band
            .profile
            .points_in(band.fit_range.r0_mm, band.fit_range.r1_mm);
        Self::new(r, v, band.reflectance, convention, weighting)
    }

    /// From explicit points (already restricted to the fit range).
    pub fn new(
        r_mm: Vec<f64>,
        value: Vec<f64>,
        reflectance: f64,
        convention: ReflectanceConvention,
        weighting: ReflectanceWeighting,
    ) -> Result<BandTarget> {
        weighting.check()?;
        if r_mm.len() < 3 || r_mm.len() != value.len() {
            return Err(FitError::Invalid(format!(
                "a profile fit range needs at least 3 points (got {}); widen the fit range",
                r_mm.len()
            )));
        }
        if value.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(FitError::Invalid(
                "the fit range contains non-positive profile values; end it before the noise floor"
                    .into(),
            ));
        }
        if !(reflectance.is_finite() && reflectance >= 0.0) {
            return Err(FitError::Invalid(format!(
                "reflectance {reflectance} must be a finite fraction >= 0"
            )));
        }
        let weights = trapezoid_weights(&r_mm);
        let mu = weighted_mean(&value, &weights);
        let cube_roots = value.iter().map(|v| (v / mu).cbrt()).collect();
        Ok(BandTarget {
            r_mm,
            weights,
            cube_roots,
            reflectance,
            convention,
            reflectance_weight: weighting.weight(reflectance),
        })
    }

    /// Number of residuals: one per radius and one for the reflectance.
    pub fn residual_len(&self) -> usize {
        self.r_mm.len() + 1
    }

    /// Write the residuals of a predicted (profile at `self.r_mm`, reflectance) into `out`.
    pub fn residuals_into(&self, profile: &[f64], reflectance: f64, out: &mut [f64]) {
        let mu = weighted_mean(profile, &self.weights);
        let n = self.r_mm.len();
        for i in 0..n {
            let p = if mu > 0.0 {
                (profile[i].max(0.0) / mu).cbrt()
            } else {
                0.0
            };
            out[i] = self.weights[i].sqrt() * (p - self.cube_roots[i]);
        }
        out[n] = self.reflectance_weight.sqrt() * (reflectance - self.reflectance);
    }

    /// The profile term E of eq. 9 and the reflectance term of eq. 7, for a prediction.
    pub fn distance_parts(&self, profile: &[f64], reflectance: f64) -> Distance {
        let mut r = vec![0.0; self.residual_len()];
        self.residuals_into(profile, reflectance, &mut r);
        let n = self.r_mm.len();
        let profile_e: f64 = r[..n].iter().map(|x| x * x).sum();
        let d = reflectance - self.reflectance;
        Distance {
            profile: profile_e,
            reflectance: d * d,
        }
    }

    /// What the solvers minimise for this target: E + weight (rho - rho')^2 (eq. 7's F when the
    /// term is absolute with weight 1).
    pub fn objective(&self, d: &Distance) -> f64 {
        d.profile + self.reflectance_weight * d.reflectance
    }

    /// Distance of the model's prediction for `slab`.
    pub fn distance_of(&self, model: &dyn ForwardModel, slab: &SlabBand) -> Result<Distance> {
        let p = model.predict(slab, self.convention, &self.r_mm)?;
        Ok(self.distance_parts(&p.profile, p.reflectance))
    }
}

/// The two terms of eq. 7 for one band.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Distance {
    /// E of eq. 9 (dimensionless).
    pub profile: f64,
    /// (rho - rho')^2.
    pub reflectance: f64,
}

impl Distance {
    /// F of eq. 7.
    pub fn total(&self) -> f64 {
        self.profile + self.reflectance
    }
}

/// The residuals of one band against a slab, and their derivatives with respect to albedo and
/// sigma_t by central differences (the forward model is smooth in both; steps relative to
/// 1 - albedo so a bright sample's steep rho(albedo) is resolved and albedo stays <= 1).
pub fn band_residuals_and_jacobian(
    model: &dyn ForwardModel,
    target: &BandTarget,
    slab: &SlabBand,
) -> Result<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let n = target.residual_len();
    let eval = |s: &SlabBand| -> Result<Vec<f64>> {
        let p = model.predict(s, target.convention, &target.r_mm)?;
        let mut out = vec![0.0; n];
        target.residuals_into(&p.profile, p.reflectance, &mut out);
        Ok(out)
    };
    let r0 = eval(slab)?;
    let one_minus = (1.0 - slab.albedo).max(1e-9);
    let ha = (1e-3 * one_minus).min(1e-4 * slab.albedo.max(1e-3));
    let d_a = {
        let up = SlabBand {
            albedo: (slab.albedo + ha).min(1.0),
            ..*slab
        };
        let dn = SlabBand {
            albedo: (slab.albedo - ha).max(0.0),
            ..*slab
        };
        let (ru, rd) = (eval(&up)?, eval(&dn)?);
        let h = up.albedo - dn.albedo;
        ru.iter().zip(&rd).map(|(u, d)| (u - d) / h).collect()
    };
    let hs = 1e-4 * slab.sigma_t_per_mm;
    let d_s = {
        let up = SlabBand {
            sigma_t_per_mm: slab.sigma_t_per_mm + hs,
            ..*slab
        };
        let dn = SlabBand {
            sigma_t_per_mm: slab.sigma_t_per_mm - hs,
            ..*slab
        };
        let (ru, rd) = (eval(&up)?, eval(&dn)?);
        ru.iter()
            .zip(&rd)
            .map(|(u, d)| (u - d) / (2.0 * hs))
            .collect()
    };
    Ok((r0, d_a, d_s))
}

/// Residuals only.
pub fn band_residuals(
    model: &dyn ForwardModel,
    target: &BandTarget,
    slab: &SlabBand,
) -> Result<Vec<f64>> {
    let p = model.predict(slab, target.convention, &target.r_mm)?;
    let mut out = vec![0.0; target.residual_len()];
    target.residuals_into(&p.profile, p.reflectance, &mut out);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn target(r: &[f64], v: &[f64]) -> BandTarget {
        BandTarget::new(
            r.to_vec(),
            v.to_vec(),
            0.5,
            ReflectanceConvention::Device45_0,
            ReflectanceWeighting::default(),
        )
        .unwrap()
    }

    #[test]
    fn identical_shapes_at_any_scale_have_zero_profile_distance() {
        let r: Vec<f64> = (0..40).map(|i| 1.0 + 0.25 * i as f64).collect();
        let v: Vec<f64> = r.iter().map(|r| (-0.8 * r).exp() / r).collect();
        let t = target(&r, &v);
        let scaled: Vec<f64> = v.iter().map(|x| x * 123.4).collect();
        let d = t.distance_parts(&scaled, 0.5);
        assert!(d.profile < 1e-28 && d.reflectance == 0.0, "{d:?}");
        assert!((t.distance_parts(&scaled, 0.52).reflectance - 0.02f64.powi(2)).abs() < 1e-15);
    }

    #[test]
    fn profile_distance_matches_the_closed_form_of_eq9() {
        // R = exp(-k r) and R' = exp(-k' r) on [0, L]: with the trapezoid rule on a fine grid the
        // sum must equal the integral of eq. 9, computed here in closed form.
        let (k, k2, l) = (0.9f64, 1.2f64, 6.0f64);
        let r: Vec<f64> = (0..=6000).map(|i| l * i as f64 / 6000.0).collect();
        let a: Vec<f64> = r.iter().map(|r| (-k * r).exp()).collect();
        let b: Vec<f64> = r.iter().map(|r| (-k2 * r).exp()).collect();
        let t = target(&r, &b);
        let mean = |k: f64| (1.0 - (-k * l).exp()) / (k * l);
        let (mu, mu2) = (mean(k), mean(k2));
        // (a/mu)^(1/3) = exp(-k r / 3) mu^(-1/3); expand the square and integrate exactly.
        let int = |c: f64| (1.0 - (-c * l).exp()) / c;
        let e = (mu.powf(-2.0 / 3.0) * int(2.0 * k / 3.0)
            + mu2.powf(-2.0 / 3.0) * int(2.0 * k2 / 3.0)
            - 2.0 * (mu * mu2).powf(-1.0 / 3.0) * int((k + k2) / 3.0))
            / l;
        let d = t.distance_parts(&a, 0.5).profile;
        assert!((d - e).abs() < 1e-6 * e, "trapezoid {d} vs closed form {e}");
    }

    #[test]
    fn the_relative_term_weighs_the_reflectance_error_by_its_size() {
        let r: Vec<f64> = (0..40).map(|i| 1.0 + 0.25 * i as f64).collect();
        let v: Vec<f64> = r.iter().map(|r| (-0.8 * r).exp() / r).collect();
        for rho in [0.5, 0.03] {
            let mut t = BandTarget::new(
                r.clone(),
                v.clone(),
                rho,
                ReflectanceConvention::Device45_0,
                ReflectanceWeighting::default(),
            )
            .unwrap();
            t.reflectance_weight = ReflectanceTerm::Relative.weight(0.5, rho);
            let mut out = vec![0.0; t.residual_len()];
            // 1 % too bright: the residual is sqrt(w0) * 0.01 whatever rho' is.
            t.residuals_into(&v, 1.01 * rho, &mut out);
            assert!(
                (out[r.len()] - 0.5f64.sqrt() * 0.01).abs() < 1e-12,
                "{rho}: {out:?}"
            );
            // The reported distance stays eq. 7's absolute one.
            let d = t.distance_parts(&v, 1.01 * rho);
            assert!((d.reflectance - (0.01 * rho).powi(2)).abs() < 1e-15);
            assert!((t.objective(&d) - 0.5 * 1e-4).abs() < 1e-12);
        }
        assert_eq!(ReflectanceTerm::Absolute.weight(1.0, 0.03), 1.0);
        // A black sample's rho' ~ 0 gets a large but finite weight.
        assert!(ReflectanceTerm::Relative.weight(0.5, 0.0).is_finite());
        assert!(ReflectanceTerm::parse("bogus").is_err());
    }

    #[test]
    fn weights_sum_to_one_on_uneven_grids() {
        let w = trapezoid_weights(&[1.0, 1.1, 1.5, 3.0]);
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!((w[0] - 0.05 / 2.0).abs() < 1e-15);
    }
}
