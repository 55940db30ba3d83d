//! Quantized diffusion (QD): the subsurface reflectance profile R_d(albedo, sigma_t, d; r) of the
//! paper's forward model (eq. 1, section 4), after d'Eon & Irving, "A quantized-diffusion model
//! for rendering translucent materials", SIGGRAPH 2011 (referred to below as [dEI]).
//!
//! Light from a pencil beam at normal incidence enters the medium at the origin. The first
//! scattering events are spread in depth with density a' sigma_t' exp(-sigma_t' z) (the
//! collimated beam's attenuation; [dEI] section 4, "extended source"); each emits a
//! time-resolved diffusion Green's function, a 3-D Gaussian of variance 2 D t attenuated by
//! exp(-sigma_a t). QD replaces the time integral by a sum of frozen Gaussians ([dEI] eq. 5-7):
//!
//!   R_d(r) = sum_i  wR(v_i) w_i G2(v_i, r),   G2(v, r) = exp(-r^2 / 2v) / (2 pi v)
//!
//! over a geometric ladder of times t_i (ratio 1.2). [dEI]'s bin weights (eq. 7) freeze each
//! Gaussian at the bin's mean variance, which biases totals by -2 % at their golden-ratio
//! ladder and profiles at s_tr r = 40 by +50 % even at ratio 1.2; the default here weights the
//! same Gaussians by the trapezoid rule in log-time instead, which converges exponentially and
//! stays within 0.01 % of the continuous-time limit everywhere tested ([`TimeQuadrature`]).
//!
//! The depth weight wR sums, over the sources and their mirror images, the Fresnel-weighted
//! exitance C_phi phi + C_E E ([dEI] eq. 8-12 and section 5): see `depth_weights`. Boundaries
//! are extrapolated to z_b = 2 A D; a slab of thickness d uses the multipole image series
//! (Donner & Jensen 2005; poles j = -N..N at m_r = 2j(d + 2 z_b), m_v = 2j(d + 2 z_b) - 2 z_b,
//! N chosen per time so that every image within 9 standard deviations counts: a fixed N = 5
//! overestimates the total of a' = 0.9999, sigma_t d = 1 by 36 %) early in time, and the
//! equivalent eigenmode series of the slab late in time, where the images cancel to rounding
//! noise.
//!
//! Since G2 integrates to one over the plane, the model's total diffuse reflectance is exactly
//! sum_i wR(v_i) w_i ([`QuantizedDiffusion::total`]).
//!
//! Normalisation, settled against adding-doubling (tests/qd_vs_adding_doubling.rs): the source
//! carries a single factor a' (all scattering orders, including the first, are diffused), and
//! the profile is per unit power *transmitted into* the medium (the paper's dPhi_t in eq. 1). The
//! reflectance per unit incident power is `total() * fresnel::transmittance(1, eta, 1)`; it is
//! within 3.8 % of adding-doubling for albedo >= 0.9 and optical thickness >= 1.
//!
//! Numerics: the depth integrals are products exp(.) * erfc(.) that overflow when written
//! naively; every such term is evaluated as erfcx(k) * exp(e) with e <= 0 (see `depth_weights`),
//! so no intermediate exceeds 1, and the model agrees with 250-digit arithmetic to 4e-14 for
//! albedo 0.01 to 0.99999, optical thickness 0.01 to semi-infinite and r up to 50 mm
//! (tests/qd_limits.rs, tests/qd_stability.rs).

use crate::error::{check_range, OpticsError};
use crate::fresnel::{BoundaryConstants, MomentMethod};
use crate::special::{erf, erfcx};
use std::cell::Cell;
use std::f64::consts::PI;

/// The silicone index the paper measured (section 4).
pub const DEFAULT_ETA: f64 = 1.41;

/// Material and geometry of a QD evaluation. Reduced parameters (the paper drops the primes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QdParams {
    /// Reduced single-scattering albedo a' = sigma_s' / sigma_t', in [0, 1].
    pub albedo: f64,
    /// Reduced extinction coefficient sigma_t' in 1/mm, > 0.
    pub sigma_t_per_mm: f64,
    /// Slab thickness in mm; `None` (or +infinity) for a semi-infinite medium.
    pub thickness_mm: Option<f64>,
    /// Relative index n_medium / n_outside, the same on both faces of a slab.
    pub eta: f64,
}

impl QdParams {
    pub fn semi_infinite(albedo: f64, sigma_t_per_mm: f64) -> Self {
        Self {
            albedo,
            sigma_t_per_mm,
            thickness_mm: None,
            eta: DEFAULT_ETA,
        }
    }

    pub fn slab(albedo: f64, sigma_t_per_mm: f64, thickness_mm: f64) -> Self {
        Self {
            albedo,
            sigma_t_per_mm,
            thickness_mm: Some(thickness_mm),
            eta: DEFAULT_ETA,
        }
    }

    pub fn with_eta(self, eta: f64) -> Self {
        Self { eta, ..self }
    }

    /// Check every field; returns the thickness as `None` for semi-infinite (also for +inf).
    fn validated_thickness(&self) -> Result<Option<f64>, OpticsError> {
        check_range(
            "albedo",
            self.albedo,
            0.0,
            1.0,
            "the reduced albedo must be within [0, 1]",
        )?;
        if !(self.sigma_t_per_mm.is_finite() && self.sigma_t_per_mm > 0.0) {
            return Err(OpticsError::InvalidParameter {
                name: "sigma_t_per_mm",
                value: self.sigma_t_per_mm,
                expected: "the reduced extinction coefficient must be a finite number > 0 (1/mm)",
            });
        }
        check_range(
            "eta",
            self.eta,
            0.5,
            3.0,
            "the relative refractive index n_medium / n_outside must be within [0.5, 3]",
        )?;
        match self.thickness_mm {
            None => Ok(None),
            Some(d) if d == f64::INFINITY => Ok(None),
            Some(d) if d.is_finite() && d > 0.0 => Ok(Some(d)),
            Some(d) => Err(OpticsError::InvalidParameter {
                name: "thickness_mm",
                value: d,
                expected: "the slab thickness must be > 0 mm (use None or infinity for a semi-infinite sample)",
            }),
        }
    }
}

/// How the time integral is discretised. Both sum frozen Gaussians at a geometric ladder of
/// times; they differ in the weight each Gaussian gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TimeQuadrature {
    /// Trapezoid rule in log-time: node t_k = t_1 Z^k with weight ln(Z) t_k exp(-sigma_a t_k),
    /// Gaussian variance 2 D t_k. The integrand is smooth in ln t, so this converges
    /// exponentially with the ladder's density; it stays within 0.01 % of the continuous-time
    /// limit out to s_tr r = 40 at Z = 1.2 (tests/qd_limits.rs). The default.
    #[default]
    LogTrapezoid,
    /// d'Eon & Irving's bins (their eq. 7): weight (exp(-sigma_a t_i) - exp(-sigma_a t_(i+1))) /
    /// sigma_a, variance D (t_i + t_(i+1)). Freezing the Gaussian at the bin's mean variance biases
    /// totals by -0.3 % (Z = 1.2; -1.9 % at their golden ratio) and profiles far out by more:
    /// +1.4 % at s_tr r = 6.5, +50 % at s_tr r = 40 (Z = 1.2). Kept for comparison.
    MidpointBins,
}

/// Discretisation of the model. The defaults are converged: with them the model is within 0.05 %
/// of its continuous-time limit (tests/qd_limits.rs, fixtures/qd_reference.json).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QdOptions {
    /// Ratio of consecutive times of the ladder t_(k+1) / t_k ([dEI] use the golden ratio 1.618).
    pub bin_ratio: f64,
    /// First time t_1 in mean free paths (1 / sigma_t'); [0, t_1] is one bin of its own.
    pub first_bin_mfp: f64,
    /// The weights of the time ladder.
    pub quadrature: TimeQuadrature,
    /// Where the Fresnel moments come from.
    pub moments: MomentMethod,
}

impl Default for QdOptions {
    fn default() -> Self {
        Self {
            bin_ratio: 1.2,
            first_bin_mfp: 1e-4,
            quadrature: TimeQuadrature::LogTrapezoid,
            moments: MomentMethod::Exact,
        }
    }
}

/// One time bin, reduced to what the profile needs: R_d contribution = coef * exp(-r^2 * inv_two_v).
#[derive(Debug, Clone, Copy)]
struct Bin {
    /// wR(v_i) w_i / (2 pi v_i), in 1/mm^2.
    coef_per_mm2: f64,
    /// 1 / (2 v_i), in 1/mm^2.
    inv_two_v_per_mm2: f64,
    /// wR(v_i) w_i, dimensionless (its share of the total).
    weight: f64,
}

/// A precomputed QD model: construction does the depth integrals for every time bin, after which
/// each radius costs one exponential per bin.
#[derive(Debug, Clone)]
pub struct QuantizedDiffusion {
    params: QdParams,
    thickness_mm: Option<f64>,
    boundary: BoundaryConstants,
    sigma_a_per_mm: f64,
    diffusion_mm: f64,
    z_b_mm: f64,
    /// Sorted by increasing variance, so `inv_two_v` decreases along the vector.
    bins: Vec<Bin>,
    total: f64,
    /// Sum of the negative bin weights dropped as cancellation noise.
    discarded: f64,
}

/// The medium constants the depth integrals need.
#[derive(Debug, Clone, Copy)]
struct Medium {
    albedo: f64,
    sigma_t: f64,
    diffusion: f64,
}

/// Depth weights of one image source: the fluence and flux at the surface point above it,
/// integrated over source depths z in [z1, z2] with density a' sigma_t' exp(-sigma_t' z), the
/// image displaced by `m` (the Gaussian is G1(v, z + m)). [dEI] eq. 10-11:
///
///   w_phi = a' sigma_t' int exp(-sigma_t' z) G1(v, z + m) dz
///         = (a' sigma_t' / 2) exp(sigma_t' m + sigma_t'^2 v / 2) [erf(k2) - erf(k1)],
///           k_j = (z_j + m + sigma_t' v) / sqrt(2 v)
///   w_E   = a' sigma_t' D int exp(-sigma_t' z) (z + m)/v G1(v, z + m) dz
///         = D sigma_t' [ -w_phi + a' (exp(-sigma_t' z1) G1(v, z1 + m) - exp(-sigma_t' z2) G1(v, z2 + m)) ]
///           (integration by parts; the flux is signed: an image above the surface sends flux down)
///
/// The prefactor times erfc(k) equals erfcx(k) exp(e) with e = -sigma_t' z - (z + m)^2 / 2v <= 0,
/// which is how it is evaluated. `z2 = None` is the semi-infinite layer.
fn depth_weights(med: &Medium, v: f64, m: f64, z1: f64, z2: Option<f64>) -> (f64, f64) {
    let s = med.sigma_t;
    let sqrt_2v = (2.0 * v).sqrt();
    let norm = 1.0 / (2.0 * PI * v).sqrt();
    let k = |z: f64| (z + m + s * v) / sqrt_2v;
    let e = |z: f64| -s * z - (z + m) * (z + m) / (2.0 * v);
    let k1 = k(z1);
    let e1 = e(z1).exp();
    // prefactor * [erf(k2) - erf(k1)], and exp(-s z2) G1(v, z2 + m) / norm (0 at infinity).
    let (bracket, e2) = match z2 {
        None => {
            let b = if k1 >= 0.0 {
                erfcx(k1) * e1
            } else {
                // exp(s m + s^2 v / 2) <= exp(-s^2 v / 2) here (k1 < 0 means m < -s v - z1).
                (s * m + 0.5 * s * s * v).exp() * (1.0 + erf(-k1))
            };
            (b, 0.0)
        }
        Some(z2) => {
            let k2 = k(z2);
            let e2 = e(z2).exp();
            let b = if k1 >= 0.0 {
                erfcx(k1) * e1 - erfcx(k2) * e2
            } else if k2 <= 0.0 {
                // erf(k2) - erf(k1) = erfc(-k2) - erfc(-k1)
                erfcx(-k2) * e2 - erfcx(-k1) * e1
            } else {
                (s * m + 0.5 * s * s * v).exp() * (erf(k2) + erf(-k1))
            };
            (b, e2)
        }
    };
    let w_phi = 0.5 * med.albedo * s * bracket;
    let w_e = med.diffusion * s * (med.albedo * norm * (e1 - e2) - w_phi);
    (w_phi, w_e)
}

impl QuantizedDiffusion {
    /// Build the model with the default discretisation.
    pub fn new(params: QdParams) -> Result<Self, OpticsError> {
        Self::with_options(params, QdOptions::default())
    }

    pub fn with_options(params: QdParams, options: QdOptions) -> Result<Self, OpticsError> {
        let thickness = params.validated_thickness()?;
        if !(options.bin_ratio.is_finite() && options.bin_ratio > 1.0 && options.bin_ratio <= 4.0) {
            return Err(OpticsError::InvalidParameter {
                name: "bin_ratio",
                value: options.bin_ratio,
                expected: "the time-bin ratio must be within (1, 4]",
            });
        }
        if !(options.first_bin_mfp.is_finite()
            && options.first_bin_mfp > 0.0
            && options.first_bin_mfp <= 1.0)
        {
            return Err(OpticsError::InvalidParameter {
                name: "first_bin_mfp",
                value: options.first_bin_mfp,
                expected: "the first time-bin edge must be within (0, 1] mean free paths",
            });
        }
        let boundary = boundary_constants(params.eta, options.moments);
        let s = params.sigma_t_per_mm;
        let a = params.albedo;
        let sigma_a = s * (1.0 - a);
        // Grosjean's diffusion coefficient, [dEI] section 4 (exact for both albedo limits).
        let diffusion = (2.0 * sigma_a + a * s) / (3.0 * s * s);
        let z_b = 2.0 * boundary.a * diffusion;
        let med = Medium {
            albedo: a,
            sigma_t: s,
            diffusion,
        };

        // Time horizon. Absorption decays as exp(-sigma_a t); a slab also leaks through both
        // faces, its slowest mode decaying as exp(-D pi^2 t / L^2), L = d + 2 z_b: together
        // exp(-lambda t). At radius r the time integrand peaks near lambda t = s_eff r / 2
        // (s_eff = sqrt(lambda / D)), and the profile there is about exp(-s_eff r), which
        // underflows a double past s_eff r = 745. A horizon of lambda t = 420 therefore
        // holds every representable radius's peak with a margin of exp(-45) (a horizon of 45
        // alone would be exact for the total but lose 1 % of the profile at s_eff r = 60).
        // The cap only binds for a' = 1 semi-infinite, whose flux tail falls like t^(-3/2)
        // (truncation error < 1e-5).
        let period = thickness.map(|d| d + 2.0 * z_b);
        let lambda = sigma_a + period.map_or(0.0, |l| diffusion * PI * PI / (l * l));
        let t_end = if lambda > 0.0 {
            (420.0 / lambda).min(1e12 / s)
        } else {
            1e12 / s
        };

        // The ladder t_1, t_1 Z, ... up to the first time past the horizon.
        let mut ladder = Vec::new();
        let mut t = options.first_bin_mfp / s;
        while t < t_end * options.bin_ratio {
            ladder.push(t);
            t *= options.bin_ratio;
        }
        let absorbed_integral = |t0: f64, t1: f64| {
            // int_t0^t1 exp(-sigma_a t) dt without cancellation for small sigma_a.
            if sigma_a > 0.0 {
                (-sigma_a * t0).exp() * -(-sigma_a * (t1 - t0)).exp_m1() / sigma_a
            } else {
                t1 - t0
            }
        };
        // (time weight, Gaussian variance) of every node.
        let mut nodes: Vec<(f64, f64)> = Vec::with_capacity(ladder.len() + 1);
        let t_1 = ladder[0];
        match options.quadrature {
            TimeQuadrature::LogTrapezoid => {
                // [0, t_1] as one bin. Its flux weight grows like t^(-1/2) as t -> 0, whose
                // integral over the bin equals t_1 times the value at t_1 / 4: freezing the
                // Gaussian there (v = 2 D t_1 / 4) integrates that singularity exactly.
                nodes.push((absorbed_integral(0.0, t_1), 0.5 * diffusion * t_1));
                let h = options.bin_ratio.ln();
                for (k, &t) in ladder.iter().enumerate() {
                    let end = if k == 0 { 0.5 } else { 1.0 };
                    nodes.push((end * h * t * (-sigma_a * t).exp(), 2.0 * diffusion * t));
                }
            }
            TimeQuadrature::MidpointBins => {
                let mut t0 = 0.0;
                for &t1 in &ladder {
                    nodes.push((absorbed_integral(t0, t1), diffusion * (t0 + t1)));
                    t0 = t1;
                }
            }
        }

        let mut bins = Vec::with_capacity(nodes.len());
        let mut total = 0.0;
        let mut discarded = 0.0;
        for (w, v) in nodes {
            let w_r = match (thickness, period) {
                (Some(d), Some(l)) => slab_weight(&med, &boundary, v, d, l, z_b),
                _ => {
                    let (phi_r, e_r) = depth_weights(&med, v, 0.0, 0.0, None);
                    let (phi_v, e_v) = depth_weights(&med, v, 2.0 * z_b, 0.0, None);
                    boundary.c_phi * (phi_r - phi_v) + boundary.c_e * (e_r + e_v)
                }
            };
            // The exact surface fluence and flux of every bin are >= 0; a negative value can only
            // be cancellation noise between image terms, so it is dropped (and its size kept:
            // the tests check that it stays below 1e-12 of the total).
            let weight = w_r * w;
            if weight < 0.0 {
                discarded -= weight;
                continue;
            }
            total += weight;
            bins.push(Bin {
                coef_per_mm2: weight / (2.0 * PI * v),
                inv_two_v_per_mm2: 0.5 / v,
                weight,
            });
        }
        Ok(Self {
            params,
            thickness_mm: thickness,
            boundary,
            sigma_a_per_mm: sigma_a,
            diffusion_mm: diffusion,
            z_b_mm: z_b,
            bins,
            total,
            discarded,
        })
    }

    /// R_d(r): diffuse exitance at distance `r_mm` from the entry point, per unit transmitted
    /// power, in 1/mm^2 (the paper's eq. 1). Depends on r only through r^2; NaN gives NaN.
    pub fn profile(&self, r_mm: f64) -> f64 {
        let r2 = r_mm * r_mm;
        // exp(x) underflows to zero below -745: skip the narrow early bins that cannot reach r.
        let first = self
            .bins
            .partition_point(|b| r2 * b.inv_two_v_per_mm2 > 745.0);
        self.bins[first..]
            .iter()
            .map(|b| b.coef_per_mm2 * (-r2 * b.inv_two_v_per_mm2).exp())
            .sum()
    }

    /// [`Self::profile`] at every radius.
    pub fn profile_many(&self, r_mm: &[f64]) -> Vec<f64> {
        r_mm.iter().map(|&r| self.profile(r)).collect()
    }

    /// The model's total diffuse reflectance: the exact integral of [`Self::profile`] over the
    /// plane (2 pi int R_d(r) r dr), per unit transmitted power.
    pub fn total(&self) -> f64 {
        self.total
    }

    pub fn params(&self) -> &QdParams {
        &self.params
    }

    /// Thickness in mm, `None` for semi-infinite.
    pub fn thickness_mm(&self) -> Option<f64> {
        self.thickness_mm
    }

    pub fn boundary(&self) -> &BoundaryConstants {
        &self.boundary
    }

    pub fn sigma_a_per_mm(&self) -> f64 {
        self.sigma_a_per_mm
    }

    /// Diffusion coefficient D = (2 sigma_a + sigma_s') / (3 sigma_t'^2), in mm.
    pub fn diffusion_mm(&self) -> f64 {
        self.diffusion_mm
    }

    /// Extrapolation distance z_b = 2 A D, in mm.
    pub fn extrapolation_distance_mm(&self) -> f64 {
        self.z_b_mm
    }

    /// sqrt(sigma_a / D) in 1/mm: minus the asymptotic slope of log(r R_d(r)) of a thick sample
    /// (the paper's eq. 8).
    pub fn effective_transport_per_mm(&self) -> f64 {
        (self.sigma_a_per_mm / self.diffusion_mm).sqrt()
    }

    /// Total weight of the bins whose computed weight came out negative (cancellation noise
    /// between image terms, dropped): a diagnostic that should be negligible next to `total()`.
    pub fn discarded_weight(&self) -> f64 {
        self.discarded
    }

    /// Number of time bins (the cost of one profile evaluation, in exponentials).
    pub fn bin_count(&self) -> usize {
        self.bins.len()
    }

    /// Each bin's (variance in mm^2, share of the total): for diagnostics and tests.
    pub fn bin_weights(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.bins
            .iter()
            .map(|b| (0.5 / b.inv_two_v_per_mm2, b.weight))
    }
}

/// The boundary constants for `eta`, remembered per thread for the last index asked for: their
/// quadrature costs more than the rest of a model's set-up (37 us of about 60 us), and a fit
/// rebuilds the model for many materials at one index.
fn boundary_constants(eta: f64, method: MomentMethod) -> BoundaryConstants {
    thread_local! {
        static LAST: Cell<Option<(u64, MomentMethod, BoundaryConstants)>> = const { Cell::new(None) };
    }
    LAST.with(|last| match last.get() {
        Some((bits, m, b)) if bits == eta.to_bits() && m == method => b,
        _ => {
            let b = BoundaryConstants::new(eta, method);
            last.set(Some((eta.to_bits(), method, b)));
            b
        }
    })
}

/// wR(v) of a slab between extrapolated boundaries z = -z_b and z = d + z_b (width L = d + 2 z_b).
///
/// Two exact representations of the same Green's function, each used where it converges fast:
/// - v <= L^2: the multipole image sum (Donner & Jensen 2005; docs/architecture.md, "Optical conventions") over poles j = -N..N,
///   sum_j C_phi [w_phi(0, d, m_r) - w_phi(0, d, -m_v)] + C_E [w_E(0, d, m_r) + w_E(0, d, -m_v)];
/// - v > L^2: its Poisson-summed form, the slab's eigenmodes sin(k_n (z + z_b)), k_n = n pi / L,
///   each decaying as exp(-k_n^2 v / 2). Late in time the images cancel each other to many digits
///   (the slab's fluence falls exponentially while each image's Gaussian only falls like v^-1/2),
///   so the image sum would return rounding noise there; the modes are all positive-leading and
///   lose nothing.
fn slab_weight(med: &Medium, b: &BoundaryConstants, v: f64, d: f64, l: f64, z_b: f64) -> f64 {
    if v > l * l {
        return slab_weight_modes(med, b, v, d, l, z_b);
    }
    slab_weight_images(med, b, v, d, l, z_b)
}

fn slab_weight_images(
    med: &Medium,
    b: &BoundaryConstants,
    v: f64,
    d: f64,
    l: f64,
    z_b: f64,
) -> f64 {
    // Pole j's nearest approach to the layer is (2|j| - 1) L: include it while that is within
    // 9 standard deviations (G1 < 3e-18 of its peak beyond).
    let n = ((9.0 * v.sqrt() / l + 1.0) / 2.0).ceil().max(1.0) as i64;
    let mut sum = 0.0;
    for j in -n..=n {
        let m_r = 2.0 * j as f64 * l;
        let m_v = m_r - 2.0 * z_b;
        let (phi_r, e_r) = depth_weights(med, v, m_r, 0.0, Some(d));
        let (phi_v, e_v) = depth_weights(med, v, -m_v, 0.0, Some(d));
        sum += b.c_phi * (phi_r - phi_v) + b.c_e * (e_r + e_v);
    }
    sum
}

/// The eigenmode form: G(0, z'; v) = (2/L) sum_n sin(k_n z_b) sin(k_n (z' + z_b)) exp(-k_n^2 v / 2)
/// for the fluence and D dG/dz at z = 0 (factor k_n cos(k_n z_b)) for the flux, integrated in
/// closed form over the source density a' sigma_t' exp(-sigma_t' z'), z' in [0, d].
fn slab_weight_modes(med: &Medium, b: &BoundaryConstants, v: f64, d: f64, l: f64, z_b: f64) -> f64 {
    let s = med.sigma_t;
    let decay_d = (-s * d).exp();
    // Terms past exp(-k_n^2 v / 2) < exp(-41) of the first are dropped; v > L^2 keeps this <= 4.
    let n_max = (1.0 + 83.0 * l * l / (PI * PI * v)).sqrt().ceil() as u32;
    let mut sum = 0.0;
    for n in 1..=n_max {
        let k = f64::from(n) * PI / l;
        let phase = k * z_b;
        let (sin0, cos0) = phase.sin_cos();
        let (sin_d, cos_d) = (k * d + phase).sin_cos();
        // int_0^d exp(-s z) sin(k z + phase) dz
        let source = ((s * sin0 + k * cos0) - decay_d * (s * sin_d + k * cos_d)) / (s * s + k * k);
        let mode = 2.0 / l * med.albedo * s * source * (-0.5 * k * k * v).exp();
        sum += mode * (b.c_phi * sin0 + b.c_e * med.diffusion * k * cos0);
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Images and modes are the same function (Poisson summation); check them against each other
    /// on both sides of the switch at v = L^2, for a thin and a thick slab.
    #[test]
    fn image_sum_and_eigenmodes_agree() {
        for &(albedo, s, d) in &[
            (0.9, 1.0, 0.3),
            (0.99, 2.0, 5.0),
            (0.3, 10.0, 0.05),
            (0.99999, 0.1, 1.0),
            (0.01, 10.0, 0.01),
        ] {
            let b = BoundaryConstants::new(1.41, MomentMethod::Exact);
            let sigma_a = s * (1.0 - albedo);
            let diffusion = (2.0 * sigma_a + albedo * s) / (3.0 * s * s);
            let z_b = 2.0 * b.a * diffusion;
            let l = d + 2.0 * z_b;
            let med = Medium {
                albedo,
                sigma_t: s,
                diffusion,
            };
            for &f in &[0.3, 0.6, 1.0, 1.5, 3.0] {
                let v = f * l * l;
                let a = slab_weight_images(&med, &b, v, d, l, z_b);
                let m = slab_weight_modes(&med, &b, v, d, l, z_b);
                // Past v = L^2 the image sum itself loses digits to cancellation (the reason for
                // the switch): at 3 L^2 about 9 of its 16.
                let tol = if f > 2.0 { 1e-7 } else { 1e-10 };
                assert!(
                    (a / m - 1.0).abs() < tol,
                    "a {albedo} s {s} d {d} v/L^2 {f}: images {a:e} vs modes {m:e}"
                );
            }
        }
    }
}
