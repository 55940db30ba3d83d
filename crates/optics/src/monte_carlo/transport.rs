//! The photon-packet kernel (MCML style, Wang, Jacques & Zheng 1995): exponential free paths,
//! absorption by weight reduction (implicit capture), isotropic scattering, Russian roulette, and
//! Fresnel reflection or refraction, chosen at random, at both faces.
//!
//! Lengths inside the kernel are in mean free paths (sigma_t = 1); the caller converts radii to
//! mm. z grows downwards from the top face (z = 0) to the bottom face (z = tau, or infinity).

use super::rng::PhotonRng;
use super::stats::BatchTally;
use crate::fresnel;

/// Weight below which a packet plays Russian roulette (MCML's 1e-4, survival chance 1/10).
const ROULETTE_THRESHOLD: f64 = 1e-4;
const ROULETTE_SURVIVAL: f64 = 0.1;

/// Next-event estimation towards a camera looking straight down at the top face.
///
/// After an interaction at depth z with (post-absorption) weight w the packet scatters
/// isotropically, 1/(4 pi) per sr. The direction that leaves the top face at exactly 0 degrees is
/// straight up (mu = -1), reached directly (attenuation e^-z) or after reflections at normal
/// incidence from the bottom (R_b) and top (R_t) faces, a geometric series:
///
/// ```text
/// P(z) = [e^-z + R_b e^-(2 tau - z)] / (1 - R_t R_b e^-2tau)         (semi-infinite: e^-z)
/// ```
///
/// Crossing the top face it keeps the fraction T_t = 1 - R_t, and the solid angle widens by the
/// refraction Jacobian d(omega_out) = (n_slab/n_above)^2 cos(theta_in)/cos(theta_out) d(omega_in),
/// = n^2 at normal exit, so the power per sr outside falls by 1/n^2. The estimate of the radiant
/// intensity leaving at 0 degrees, per incident power, is therefore
///
/// ```text
/// I(0) = sum over interactions of  w * P(z) * T_t / (4 pi n^2),
/// ```
///
/// and for a beam of power 1 spread over the plane this is the BRDF f_r(45 -> 0) times cos(0):
/// the exitance over the whole plane into d(omega) at 0 degrees is L dA d(omega), and L / E
/// integrated over the area lit by unit power is I(0).
#[derive(Debug, Clone, Copy)]
pub(crate) struct NextEvent {
    scale: f64,
    r_bottom: f64,
    tau: f64,
}

impl NextEvent {
    pub(crate) fn new(tau: f64, n_above: f64, n_slab: f64, n_below: f64) -> Self {
        let r_top = fresnel::reflectance(n_slab, n_above, 1.0);
        let r_bottom = if tau.is_finite() {
            fresnel::reflectance(n_slab, n_below, 1.0)
        } else {
            0.0
        };
        let round_trip = if tau.is_finite() {
            r_top * r_bottom * (-2.0 * tau).exp()
        } else {
            0.0
        };
        let n_rel = n_slab / n_above;
        let scale =
            (1.0 - r_top) / (4.0 * std::f64::consts::PI * n_rel * n_rel) / (1.0 - round_trip);
        Self {
            scale,
            r_bottom,
            tau,
        }
    }

    #[inline]
    fn factor(&self, z: f64) -> f64 {
        if self.r_bottom > 0.0 {
            self.scale * ((-z).exp() + self.r_bottom * (z - 2.0 * self.tau).exp())
        } else {
            self.scale * (-z).exp()
        }
    }
}

/// Everything a photon needs, fixed for one run.
#[derive(Debug, Clone)]
pub(crate) struct Kernel {
    pub tau: f64,
    pub albedo: f64,
    pub n_above: f64,
    pub n_slab: f64,
    pub n_below: f64,
    /// Direction cosines of the refracted incident beam (in the x-z plane).
    pub launch_ux: f64,
    pub launch_uz: f64,
    /// Weight entering the slab (1 - specular).
    pub launch_weight: f64,
    pub next_event: Option<NextEvent>,
    /// Internal cosine above which an escaping packet lands in the camera cone.
    pub cone_min_cos_in: Option<f64>,
    /// How escape radii map to profile bins, and the number of bins (0 = no profile).
    pub binning: Binning,
    pub bins: usize,
    /// Radius (mean free paths) of the disk the entry point is spread over uniformly (0: pencil).
    pub disk_radius_mfp: f64,
}

/// Radial bins of the profile tally, in mean free paths.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Binning {
    /// `[i w, (i + 1) w)`.
    Uniform { width_mfp: f64 },
    /// `[e0 q^i, e0 q^(i+1))`: index floor((ln r - ln e0) / ln q); radii below e0 are not tallied.
    Geometric {
        ln_first_edge: f64,
        inv_ln_ratio: f64,
    },
}

impl Binning {
    /// Bin of an escape at radius `r_mfp`, `usize::MAX` when below the first edge.
    #[inline]
    fn index(&self, r_mfp: f64) -> usize {
        match *self {
            Binning::Uniform { width_mfp } => (r_mfp / width_mfp) as usize,
            Binning::Geometric {
                ln_first_edge,
                inv_ln_ratio,
            } => {
                let x = (r_mfp.ln() - ln_first_edge) * inv_ln_ratio;
                if x >= 0.0 {
                    x as usize
                } else {
                    usize::MAX
                }
            }
        }
    }
}

impl Kernel {
    /// Run photons `first .. first + count` of the run keyed by `seed`.
    pub(crate) fn batch(&self, seed: u64, first: u64, count: u64) -> BatchTally {
        let mut tally = BatchTally::with_bins(self.bins);
        tally.photons = count;
        if self.bins > 0 {
            for k in first..first + count {
                self.photon::<true>(seed, k, &mut tally);
            }
        } else {
            for k in first..first + count {
                self.photon::<false>(seed, k, &mut tally);
            }
        }
        tally
    }

    /// One packet. `XY` tracks the lateral position (only the radial profile needs it; with
    /// isotropic scattering the depth walk alone needs just the z cosine).
    #[inline]
    fn photon<const XY: bool>(&self, seed: u64, index: u64, t: &mut BatchTally) {
        let mut rng = PhotonRng::new(super::rng::photon_key(seed, index));
        let tau = self.tau;
        let mut w = self.launch_weight;
        let (mut x, mut y, mut z) = (0.0f64, 0.0f64, 0.0f64);
        if XY && self.disk_radius_mfp > 0.0 {
            // Entry point uniform over the disk: radius sqrt(u) a (area-uniform), angle by
            // rejection from the square (no trigonometry).
            loop {
                let a = 2.0 * rng.uniform() - 1.0;
                let b = 2.0 * rng.uniform() - 1.0;
                if a * a + b * b < 1.0 {
                    x = a * self.disk_radius_mfp;
                    y = b * self.disk_radius_mfp;
                    break;
                }
            }
        }
        let (mut ux, mut uy, mut uz) = (self.launch_ux, 0.0f64, self.launch_uz);
        let absorb = 1.0 - self.albedo;
        loop {
            let step = -rng.uniform_open0().ln();
            let to_face = if uz > 0.0 {
                (tau - z) / uz
            } else if uz < 0.0 {
                -z / uz
            } else {
                f64::INFINITY
            };
            if step >= to_face {
                if XY {
                    x += to_face * ux;
                    y += to_face * uy;
                }
                let top = uz < 0.0;
                z = if top { 0.0 } else { tau };
                let n_out = if top { self.n_above } else { self.n_below };
                let r = fresnel::reflectance(self.n_slab, n_out, uz.abs());
                // The draw is taken whenever r > 0, independent of the weight, so the path stream
                // is the same for every albedo.
                if r >= 1.0 || (r > 0.0 && rng.uniform() < r) {
                    uz = -uz;
                    continue;
                }
                if top {
                    t.diffuse += w;
                    if let Some(c) = self.cone_min_cos_in {
                        if -uz >= c {
                            t.cone += w;
                        }
                    }
                    if XY {
                        let r_mfp = (x * x + y * y).sqrt();
                        let bin = self.binning.index(r_mfp);
                        if bin < self.bins {
                            t.profile[bin] += w;
                        }
                    }
                } else {
                    t.transmitted += w;
                }
                return;
            }
            z += step * uz;
            if XY {
                x += step * ux;
                y += step * uy;
            }
            let dw = w * absorb;
            t.absorbed += dw;
            w -= dw;
            if w <= 0.0 {
                return;
            }
            if let Some(ne) = &self.next_event {
                t.nee_intensity_per_sr += w * ne.factor(z);
            }
            if XY {
                // Marsaglia (1972): a uniform point on the sphere without trigonometry.
                loop {
                    let a = 2.0 * rng.uniform() - 1.0;
                    let b = 2.0 * rng.uniform() - 1.0;
                    let s = a * a + b * b;
                    if s < 1.0 {
                        let f = 2.0 * (1.0 - s).sqrt();
                        ux = a * f;
                        uy = b * f;
                        uz = 1.0 - 2.0 * s;
                        break;
                    }
                }
            } else {
                uz = 2.0 * rng.uniform() - 1.0;
            }
            if w < ROULETTE_THRESHOLD {
                if rng.roulette() < ROULETTE_SURVIVAL {
                    w /= ROULETTE_SURVIVAL;
                } else {
                    return;
                }
            }
        }
    }
}
