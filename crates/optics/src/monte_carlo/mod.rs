//! Monte Carlo light transport in a slab (MCML grade): the reference the reflectance tables are
//! built from and the tests hold the diffusion model against.
//!
//! A slab of reduced albedo a' and reduced extinction sigma_t' (1/mm), thickness d (mm, or
//! semi-infinite), index n_slab between n_above (the lit side) and n_below. Scattering is
//! isotropic (reduced parameters). Two sources:
//! - [`Source::NormalPencil`]: a pencil beam at normal incidence (MCML's set-up). Its diffuse
//!   reflectance, specular excluded, is the `normal_diffuse_sce` convention.
//! - [`Source::Device45`]: the paper's reflectance capture (section 5): collimated light at 45
//!   degrees, radiance viewed at 0 degrees. Its output is the paper's rho (eq. 6),
//!   rho = pi f_r(45 -> 0) / (F_t(45) F_t(0)), the `device_45_0` convention, with f_r estimated by
//!   next-event estimation (see `transport::NextEvent` for the derivation), which has no binning
//!   bias.
//!
//! Outputs are per unit incident power, with standard errors from batch statistics. A run is
//! reproducible for a seed: photon k always gets the same random stream (see `rng`), whatever the
//! thread count.

mod rng;
mod stats;
mod transport;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{check_range, OpticsError};
use crate::fresnel;
pub(crate) use rng::mix64;
pub use stats::BatchTally;
use transport::{Binning, Kernel, NextEvent};

/// Bumped whenever a change alters the simulated numbers for a given seed (stored in tables).
pub const SIMULATOR_VERSION: u32 = 1;

/// Default index of refraction of the silicone (paper section 4).
pub const DEFAULT_N_SLAB: f64 = 1.41;

/// Incidence angle of the device's reflectance light, degrees from the normal (paper section 5).
pub const DEVICE_INCIDENCE_DEG: f64 = 45.0;

/// Batches a run is split into for its standard errors (fewer when there are fewer photons).
pub const DEFAULT_BATCHES: u64 = 256;

/// A homogeneous slab with reduced parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Slab {
    /// Reduced single-scattering albedo a' = sigma_s' / sigma_t', in [0, 1].
    pub albedo: f64,
    /// Reduced extinction coefficient sigma_t', 1/mm.
    pub sigma_t_per_mm: f64,
    /// Thickness in mm; `f64::INFINITY` for a semi-infinite slab.
    pub thickness_mm: f64,
    /// Index of refraction above the slab (the lit and viewed side).
    pub n_above: f64,
    /// Index of refraction of the slab.
    pub n_slab: f64,
    /// Index of refraction below the slab (its backing).
    pub n_below: f64,
}

impl Slab {
    /// A slab of silicone (n = 1.41) in air.
    pub fn new(albedo: f64, sigma_t_per_mm: f64, thickness_mm: f64) -> Self {
        Self {
            albedo,
            sigma_t_per_mm,
            thickness_mm,
            n_above: 1.0,
            n_slab: DEFAULT_N_SLAB,
            n_below: 1.0,
        }
    }

    /// The same slab with another index of refraction.
    pub fn with_n_slab(mut self, n_slab: f64) -> Self {
        self.n_slab = n_slab;
        self
    }

    /// Optical thickness sigma_t' d (infinite for a semi-infinite slab).
    pub fn optical_thickness(&self) -> f64 {
        self.sigma_t_per_mm * self.thickness_mm
    }

    /// Check every parameter, naming the first bad one.
    pub fn validate(&self) -> Result<(), OpticsError> {
        check_range(
            "albedo",
            self.albedo,
            0.0,
            1.0,
            "the reduced albedo must be a number in [0, 1]",
        )?;
        if !(self.sigma_t_per_mm.is_finite() && self.sigma_t_per_mm > 0.0) {
            return Err(OpticsError::InvalidParameter {
                name: "sigma_t_per_mm",
                value: self.sigma_t_per_mm,
                expected: "the reduced extinction coefficient must be a finite number > 0 (1/mm)",
            });
        }
        if self.thickness_mm.is_nan() || self.thickness_mm < 0.0 {
            return Err(OpticsError::InvalidParameter {
                name: "thickness_mm",
                value: self.thickness_mm,
                expected: "the thickness must be >= 0 mm, or infinite for a semi-infinite slab",
            });
        }
        for (name, n) in [
            ("n_above", self.n_above),
            ("n_slab", self.n_slab),
            ("n_below", self.n_below),
        ] {
            if !(n.is_finite() && n > 0.0) {
                return Err(OpticsError::InvalidParameter {
                    name,
                    value: n,
                    expected: "an index of refraction must be a finite number > 0 (silicone: 1.41)",
                });
            }
        }
        let tau = self.optical_thickness();
        if self.albedo >= 1.0 && tau > MAX_LOSSLESS_OPTICAL_THICKNESS {
            return Err(OpticsError::Other(format!(
                "albedo 1 with optical thickness {tau}: without absorption a packet's path in so thick a slab \
                 has no useful bound (semi-infinite: no finite mean); use albedo <= 0.99999 or an optical \
                 thickness <= {MAX_LOSSLESS_OPTICAL_THICKNESS}"
            )));
        }
        Ok(())
    }
}

/// Thickest slab (optical thickness) simulated without absorption: a packet's path grows like
/// the square of the optical thickness (about 1e4 interactions at 100).
pub const MAX_LOSSLESS_OPTICAL_THICKNESS: f64 = 100.0;

/// Where the light comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// Pencil beam at normal incidence (MCML).
    NormalPencil,
    /// The paper's device: collimated at 45 degrees, radiance viewed at 0 degrees.
    Device45,
}

/// Radial bins of R_d(r): `[i dr, (i + 1) dr)` for i < r_max / dr, r measured on the top face
/// from the point where the beam enters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ProfileGrid {
    pub dr_mm: f64,
    pub r_max_mm: f64,
}

/// Geometric radial bins of R_d(r): `n_radii` annuli centred (geometrically) on
/// r_k = r_min q^k, k = 0 .. n_radii - 1, q = (r_max / r_min)^(1 / (n_radii - 1)); annulus k is
/// `[r_k q^-1/2, r_k q^1/2)`. Escapes inside r_min q^-1/2 or beyond r_max q^1/2 are not tallied.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LogProfileGrid {
    pub n_radii: usize,
    pub r_min_mm: f64,
    pub r_max_mm: f64,
}

impl LogProfileGrid {
    /// Ratio q of consecutive radii (1 for a single annulus, whose width is then r_max / r_min).
    pub fn ratio(&self) -> f64 {
        if self.n_radii > 1 {
            (self.r_max_mm / self.r_min_mm).powf(1.0 / (self.n_radii - 1) as f64)
        } else {
            self.r_max_mm / self.r_min_mm
        }
    }

    /// The geometric centres r_k, mm.
    pub fn radii_mm(&self) -> Vec<f64> {
        let q = self.ratio();
        if self.n_radii == 1 {
            return vec![(self.r_min_mm * self.r_max_mm).sqrt()];
        }
        (0..self.n_radii)
            .map(|k| self.r_min_mm * q.powi(k as i32))
            .collect()
    }

    /// Annulus edges, mm (`n_radii + 1` of them).
    pub fn edges_mm(&self) -> Vec<f64> {
        if self.n_radii == 1 {
            return vec![self.r_min_mm, self.r_max_mm];
        }
        let q = self.ratio();
        let e0 = self.r_min_mm / q.sqrt();
        (0..=self.n_radii).map(|k| e0 * q.powi(k as i32)).collect()
    }

    fn validate(&self) -> Result<(), OpticsError> {
        let ok = self.n_radii >= 1
            && self.n_radii <= 100_000
            && self.r_min_mm.is_finite()
            && self.r_max_mm.is_finite()
            && self.r_min_mm > 0.0
            && self.r_max_mm > self.r_min_mm;
        if ok {
            Ok(())
        } else {
            Err(OpticsError::Other(format!(
                "log profile grid {} radii from {} mm to {} mm: need 1 to 100000 radii and 0 < r_min < r_max, finite                  (a single annulus spans r_min .. r_max)",
                self.n_radii, self.r_min_mm, self.r_max_mm
            )))
        }
    }
}

/// How much to simulate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Photon packets to launch (>= 1).
    pub photons: u64,
    pub seed: u64,
    /// Tally the radial profile (costs some speed: the lateral position is tracked).
    pub profile: Option<ProfileGrid>,
    /// Device source only: also estimate f_r by plain binning of the packets escaping within this
    /// half-angle (degrees, in air) of the normal. A check on the next-event estimator.
    pub cone_half_angle_deg: Option<f64>,
    /// Tally the radial profile in geometric annuli instead (at most one of the two profiles).
    pub log_profile: Option<LogProfileGrid>,
    /// Normal source only: spread the entry point uniformly over a disk of this diameter (mm)
    /// centred at the origin, like the device's fibre in contact; profiles are about the centre.
    pub source_disk_diameter_mm: Option<f64>,
}

impl Settings {
    pub fn new(photons: u64, seed: u64) -> Self {
        Self {
            photons,
            seed,
            profile: None,
            cone_half_angle_deg: None,
            log_profile: None,
            source_disk_diameter_mm: None,
        }
    }
}

/// A Monte Carlo estimate and its standard error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    pub value: f64,
    pub std_error: f64,
}

/// The device geometry's results (paper eq. 6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeviceResult {
    /// Diffuse BRDF f_r(45 -> 0) of the slab, 1/sr (next-event estimate).
    pub brdf_per_sr: Estimate,
    /// rho = pi f_r(45 -> 0) / (F_t(45) F_t(0)), eq. 6.
    pub reflectance: Estimate,
    /// F_t(45) F_t(0), the Fresnel transmissions divided out.
    pub fresnel_transmission_product: f64,
    /// The same f_r and rho from binning escaping packets in a cone (if asked).
    pub binned: Option<BinnedDevice>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BinnedDevice {
    pub half_angle_deg: f64,
    pub brdf_per_sr: Estimate,
    pub reflectance: Estimate,
}

/// R_d(r): escaping weight per unit area (1/mm^2) per unit incident power, at bin centres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RadialProfile {
    pub r_mm: Vec<f64>,
    pub value_per_mm2: Vec<f64>,
    pub std_error_per_mm2: Vec<f64>,
    pub dr_mm: f64,
}

impl RadialProfile {
    /// Integral of the profile over the plane within r_max (sum of 2 pi r dr R(r), exact per
    /// annulus): the diffuse reflectance that escaped within r_max.
    pub fn integral(&self) -> f64 {
        self.r_mm
            .iter()
            .zip(&self.value_per_mm2)
            .map(|(r, v)| 2.0 * std::f64::consts::PI * r * self.dr_mm * v)
            .sum()
    }
}

/// R_d(r) in geometric annuli: the mean over each annulus (1/mm^2), per unit incident power.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogRadialProfile {
    pub grid: LogProfileGrid,
    /// Geometric centres of the annuli, mm.
    pub r_mm: Vec<f64>,
    /// Annulus edges, mm (one more than the radii).
    pub edges_mm: Vec<f64>,
    pub value_per_mm2: Vec<f64>,
    pub std_error_per_mm2: Vec<f64>,
}

/// Everything a run estimates, per unit incident power.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct McResult {
    pub source: Source,
    pub photons: u64,
    pub seed: u64,
    /// Specular reflection at the first face (exact, no noise).
    pub specular: f64,
    /// Weight leaving through the top face, specular excluded.
    pub diffuse_reflectance: Estimate,
    /// Weight leaving through the bottom face (unscattered beam included).
    pub transmittance: Estimate,
    pub absorbed: Estimate,
    pub device: Option<DeviceResult>,
    pub profile: Option<RadialProfile>,
    pub log_profile: Option<LogRadialProfile>,
}

/// Launch geometry and exact specular part of a source.
fn launch(slab: &Slab, source: Source) -> (f64, f64, f64) {
    let cos_i = match source {
        Source::NormalPencil => 1.0,
        Source::Device45 => DEVICE_INCIDENCE_DEG.to_radians().cos(),
    };
    let specular = fresnel::reflectance(slab.n_above, slab.n_slab, cos_i);
    let sin_i = (1.0 - cos_i * cos_i).max(0.0).sqrt();
    let sin_t = sin_i * slab.n_above / slab.n_slab;
    let cos_t = (1.0 - sin_t * sin_t).max(0.0).sqrt();
    (specular, sin_t, cos_t)
}

/// A validated simulation set-up: run batches of it and summarise them.
#[derive(Debug, Clone)]
pub struct Simulation {
    slab: Slab,
    source: Source,
    specular: f64,
    profile: Option<ProfileGrid>,
    log_profile: Option<LogProfileGrid>,
    cone_half_angle_deg: Option<f64>,
    kernel: Kernel,
}

impl Simulation {
    pub fn new(
        slab: Slab,
        source: Source,
        profile: Option<ProfileGrid>,
        cone_half_angle_deg: Option<f64>,
    ) -> Result<Self, OpticsError> {
        slab.validate()?;
        let tau = slab.optical_thickness();
        let (binning, bins) = match profile {
            None => (Binning::Uniform { width_mfp: 1.0 }, 0),
            Some(g) => {
                if !(g.dr_mm.is_finite() && g.dr_mm > 0.0) {
                    return Err(OpticsError::InvalidParameter {
                        name: "dr_mm",
                        value: g.dr_mm,
                        expected: "the profile bin width must be a finite number > 0 mm",
                    });
                }
                if !(g.r_max_mm.is_finite() && g.r_max_mm >= g.dr_mm) {
                    return Err(OpticsError::InvalidParameter {
                        name: "r_max_mm",
                        value: g.r_max_mm,
                        expected:
                            "the profile's largest radius must be finite and at least one bin width",
                    });
                }
                let bins = (g.r_max_mm / g.dr_mm).round();
                if bins > 1.0e6 {
                    return Err(OpticsError::Other(format!(
                        "{bins} profile bins (r_max {} mm / dr {} mm) is too many: use at most 1e6",
                        g.r_max_mm, g.dr_mm
                    )));
                }
                (
                    Binning::Uniform {
                        width_mfp: g.dr_mm * slab.sigma_t_per_mm,
                    },
                    bins as usize,
                )
            }
        };
        let cone_min_cos_in = match (source, cone_half_angle_deg) {
            (_, None) => None,
            (Source::NormalPencil, Some(_)) => {
                return Err(OpticsError::Other(
                    "the camera cone is defined for the device source only".into(),
                ))
            }
            (Source::Device45, Some(deg)) => {
                check_range(
                    "cone_half_angle_deg",
                    deg,
                    1e-3,
                    89.0,
                    "a half-angle in degrees, in (0, 89]",
                )?;
                // Escaping at theta_out <= theta_c in air means sin(theta_in) <= sin(theta_c) n_above / n_slab.
                let sin_in = deg.to_radians().sin() * slab.n_above / slab.n_slab;
                Some((1.0 - sin_in * sin_in).max(0.0).sqrt())
            }
        };
        let (specular, launch_ux, launch_uz) = launch(&slab, source);
        let next_event = match source {
            Source::NormalPencil => None,
            Source::Device45 => Some(NextEvent::new(tau, slab.n_above, slab.n_slab, slab.n_below)),
        };
        let kernel = Kernel {
            tau,
            albedo: slab.albedo,
            n_above: slab.n_above,
            n_slab: slab.n_slab,
            n_below: slab.n_below,
            launch_ux,
            launch_uz,
            launch_weight: 1.0 - specular,
            next_event,
            cone_min_cos_in,
            binning,
            bins,
            disk_radius_mfp: 0.0,
        };
        Ok(Self {
            slab,
            source,
            specular,
            profile,
            log_profile: None,
            cone_half_angle_deg,
            kernel,
        })
    }

    pub fn slab(&self) -> &Slab {
        &self.slab
    }

    /// Tally the profile in geometric annuli (replaces no uniform profile: ask for one or the other).
    pub fn with_log_profile(mut self, grid: LogProfileGrid) -> Result<Self, OpticsError> {
        grid.validate()?;
        if self.profile.is_some() {
            return Err(OpticsError::Other(
                "ask for either the uniform-bin profile or the geometric-annulus profile, not both"
                    .into(),
            ));
        }
        let edges = grid.edges_mm();
        let s = self.slab.sigma_t_per_mm;
        let ratio = edges[1] / edges[0];
        self.kernel.binning = Binning::Geometric {
            ln_first_edge: (edges[0] * s).ln(),
            inv_ln_ratio: 1.0 / ratio.ln(),
        };
        self.kernel.bins = grid.n_radii;
        self.log_profile = Some(grid);
        Ok(self)
    }

    /// Spread the entry point of the normal beam uniformly over a disk of `diameter_mm`.
    pub fn with_source_disk(mut self, diameter_mm: f64) -> Result<Self, OpticsError> {
        if self.source != Source::NormalPencil {
            return Err(OpticsError::Other(
                "the source disk is defined for the normal source only (the fibre in contact)"
                    .into(),
            ));
        }
        if !(diameter_mm.is_finite() && diameter_mm > 0.0) {
            return Err(OpticsError::InvalidParameter {
                name: "source_disk_diameter_mm",
                value: diameter_mm,
                expected: "the fibre diameter must be a finite number > 0 mm (the device's: 1 mm)",
            });
        }
        self.kernel.disk_radius_mfp = 0.5 * diameter_mm * self.slab.sigma_t_per_mm;
        Ok(self)
    }

    /// Photons `first .. first + count` of the run keyed by `seed`, on the calling thread.
    pub fn batch(&self, seed: u64, first: u64, count: u64) -> BatchTally {
        self.kernel.batch(seed, first, count)
    }

    /// Run `photons` split into fixed batches, in parallel (rayon), combined in order.
    pub fn run(&self, photons: u64, seed: u64) -> Result<McResult, OpticsError> {
        if photons == 0 {
            return Err(OpticsError::Other(
                "photons = 0: simulate at least one photon packet".into(),
            ));
        }
        let batches = photons.min(DEFAULT_BATCHES);
        let tallies: Vec<BatchTally> = (0..batches)
            .into_par_iter()
            .map(|b| {
                let first = b * photons / batches;
                let last = (b + 1) * photons / batches;
                self.batch(seed, first, last - first)
            })
            .collect();
        Ok(self.summarize(&tallies, seed))
    }

    /// Means and standard errors over batches.
    pub fn summarize(&self, tallies: &[BatchTally], seed: u64) -> McResult {
        let photons: u64 = tallies.iter().map(|t| t.photons).sum();
        let est = |f: &dyn Fn(&BatchTally) -> f64| {
            let (value, std_error) = stats::mean_and_se(tallies.iter().map(|t| (t.photons, f(t))));
            Estimate { value, std_error }
        };
        let diffuse_reflectance = est(&|t| t.diffuse);
        let transmittance = est(&|t| t.transmitted);
        let absorbed = est(&|t| t.absorbed);
        let device = match self.source {
            Source::NormalPencil => None,
            Source::Device45 => {
                let ft45 = 1.0 - self.specular;
                let ft0 = 1.0 - fresnel::reflectance(self.slab.n_above, self.slab.n_slab, 1.0);
                let product = ft45 * ft0;
                let to_rho = |e: Estimate| Estimate {
                    value: std::f64::consts::PI * e.value / product,
                    std_error: std::f64::consts::PI * e.std_error / product,
                };
                let brdf = est(&|t| t.nee_intensity_per_sr);
                let binned = self.cone_half_angle_deg.map(|deg| {
                    // Radiance = power / (d(omega) cos): the cone's projected solid angle is pi sin^2.
                    let projected = std::f64::consts::PI * deg.to_radians().sin().powi(2);
                    let b = est(&|t| t.cone);
                    let brdf = Estimate {
                        value: b.value / projected,
                        std_error: b.std_error / projected,
                    };
                    BinnedDevice {
                        half_angle_deg: deg,
                        brdf_per_sr: brdf,
                        reflectance: to_rho(brdf),
                    }
                });
                Some(DeviceResult {
                    brdf_per_sr: brdf,
                    reflectance: to_rho(brdf),
                    fresnel_transmission_product: product,
                    binned,
                })
            }
        };
        let profile = self.profile.map(|g| {
            let bins = self.kernel.bins;
            let mut r_mm = Vec::with_capacity(bins);
            let mut value = Vec::with_capacity(bins);
            let mut se = Vec::with_capacity(bins);
            for i in 0..bins {
                let area_mm2 = std::f64::consts::PI * g.dr_mm * g.dr_mm * (2 * i + 1) as f64;
                let e = est(&|t| t.profile[i]);
                r_mm.push((i as f64 + 0.5) * g.dr_mm);
                value.push(e.value / area_mm2);
                se.push(e.std_error / area_mm2);
            }
            RadialProfile {
                r_mm,
                value_per_mm2: value,
                std_error_per_mm2: se,
                dr_mm: g.dr_mm,
            }
        });
        let log_profile = self.log_profile.map(|g| {
            let edges_mm = g.edges_mm();
            let mut value = Vec::with_capacity(g.n_radii);
            let mut se = Vec::with_capacity(g.n_radii);
            for i in 0..g.n_radii {
                let area_mm2 =
                    std::f64::consts::PI * (edges_mm[i + 1].powi(2) - edges_mm[i].powi(2));
                let e = est(&|t| t.profile[i]);
                value.push(e.value / area_mm2);
                se.push(e.std_error / area_mm2);
            }
            LogRadialProfile {
                grid: g,
                r_mm: g.radii_mm(),
                edges_mm,
                value_per_mm2: value,
                std_error_per_mm2: se,
            }
        });
        McResult {
            log_profile,
            source: self.source,
            photons,
            seed,
            specular: self.specular,
            diffuse_reflectance,
            transmittance,
            absorbed,
            device,
            profile,
        }
    }
}

/// Validate, simulate in parallel, summarise.
pub fn simulate(slab: &Slab, source: Source, settings: &Settings) -> Result<McResult, OpticsError> {
    if settings.photons == 0 {
        return Err(OpticsError::Other(
            "photons = 0: simulate at least one photon packet".into(),
        ));
    }
    let mut sim = Simulation::new(
        *slab,
        source,
        settings.profile,
        settings.cone_half_angle_deg,
    )?;
    if let Some(g) = settings.log_profile {
        sim = sim.with_log_profile(g)?;
    }
    if let Some(d) = settings.source_disk_diameter_mm {
        sim = sim.with_source_disk(d)?;
    }
    sim.run(settings.photons, settings.seed)
}
