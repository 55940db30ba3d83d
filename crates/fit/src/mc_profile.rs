//! The Monte Carlo profile model: the profile *shape* from the Monte Carlo profile table of the
//! optics crate instead of quantized diffusion, the reflectance from the Monte Carlo reflectance
//! table (paper eq. 2) as in the paper's model.
//!
//! The table holds the normal pencil beam's R_opt(r') in optical units (r' = r sigma_t, per
//! mfp^2) per (albedo, optical thickness); a physical slab's profile follows by scaling,
//!   R(r) = sigma_t^2 R_opt(r sigma_t)                       (as pbrt's tabulated BSSRDF),
//! and the device sees it through its fibre ([`ProfileSource`]). Diffusion's error for dark and
//! optically thin slabs (the paper's "silicone mixture 2", section 10.1) is absent by
//! construction; what remains is the table's interpolation and Monte Carlo noise. Towards the
//! table's last radius (50 mean free paths) the profile blends into the QD far field, which
//! continues it beyond.

use std::sync::Arc;

use tintlab_measure::ReflectanceConvention;
use tintlab_optics::reflectance_table::ReflectanceTables;
use tintlab_optics::{QdOptions, QdParams, QuantizedDiffusion};

use crate::error::{FitError, Result};
use crate::forward::{
    BandPrediction, ForwardModel, McTableReflectance, ProfileModel, ReflectanceLookup, SlabBand,
};
use crate::source::ProfileSource;

/// Where the blend from the table to the QD far field starts, as a fraction of the table's last
/// radius (50 mfp): 30 mfp, about four table nodes.
const BLEND_START: f64 = 0.6;

/// The Monte Carlo profile table's shape with the Monte Carlo reflectance table.
pub struct McProfileWithTable {
    tables: Arc<ReflectanceTables>,
    reflectance: McTableReflectance,
    pub source: ProfileSource,
}

impl McProfileWithTable {
    /// From tables that carry radial profiles (a clear error otherwise), pencil-beam source.
    pub fn new(tables: Arc<ReflectanceTables>) -> Result<Self> {
        tables.profiles().map_err(|e| {
            FitError::Invalid(format!(
                "the Monte Carlo profile model needs a table with radial profiles: {e} (or use --profile-model qd)"
            ))
        })?;
        Ok(McProfileWithTable {
            reflectance: McTableReflectance {
                tables: tables.clone(),
            },
            tables,
            source: ProfileSource::pencil(),
        })
    }

    /// Profiles from `profiles`, reflectance from another table file (e.g. a finer reflectance
    /// build than the profile build).
    pub fn from_parts(
        profiles: Arc<ReflectanceTables>,
        reflectance: Arc<ReflectanceTables>,
    ) -> Result<Self> {
        let mut m = Self::new(profiles)?;
        m.reflectance = McTableReflectance {
            tables: reflectance,
        };
        Ok(m)
    }

    pub fn load(path: &std::path::Path) -> Result<Self> {
        Self::new(Arc::new(ReflectanceTables::load(path)?))
    }

    /// The same model seen through another profile source (e.g. the device's fibre).
    pub fn with_source(mut self, source: ProfileSource) -> Self {
        self.source = source;
        self
    }

    /// The pencil-beam profile of `slab` at `r_mm`, 1/mm^2 per unit incident power.
    pub fn pencil_profile(&self, slab: &SlabBand, r_mm: &[f64]) -> Result<Vec<f64>> {
        slab.check()?;
        let tau = slab.optical_thickness().unwrap_or(f64::INFINITY);
        let s = self.tables.profiles()?.slice(slab.albedo, tau)?;
        Ok(s.values_per_mm2(r_mm, slab.sigma_t_per_mm))
    }
}

impl ForwardModel for McProfileWithTable {
    fn name(&self) -> String {
        format!("mc-profile+mc-table, {}", self.source.describe())
    }
    fn profile_model(&self) -> ProfileModel {
        ProfileModel::Mc
    }
    fn reflectance(&self, slab: &SlabBand, convention: ReflectanceConvention) -> Result<f64> {
        slab.check()?;
        self.reflectance
            .reflectance(slab.albedo, slab.optical_thickness(), slab.eta, convention)
    }
    fn predict(
        &self,
        slab: &SlabBand,
        convention: ReflectanceConvention,
        r_mm: &[f64],
    ) -> Result<BandPrediction> {
        // The eta check lives in the reflectance lookup: do it before touching the profiles.
        let reflectance = self.reflectance(slab, convention)?;
        let tau = slab.optical_thickness().unwrap_or(f64::INFINITY);
        let table = self.tables.profiles()?;
        let s = table.slice(slab.albedo, tau)?;
        let sigma_t = slab.sigma_t_per_mm;
        // Beyond the table's last radius (50 mfp) the profile is diffusion's far field, where
        // diffusion is accurate (many scattering orders): continue with the QD shape. (A
        // log-log extrapolation of the last two nodes is a power law, not the exponential
        // tail: bright thick samples are fitted out to 100-200 mfp.) The two are blended in
        // ln R over [BLEND_START, 1] x 50 mfp with a smoothstep in ln r, QD shifted to meet the
        // table where the blend starts: ln R and its slope stay continuous, so eq. 9's distance
        // stays smooth in sigma_t when a fit range's end crosses the join (a hard switch at
        // 50 mfp left a kink there and a local minimum beside it).
        let join_mm = table.radii().r_max_mfp / sigma_t;
        let blend_mm = BLEND_START * join_mm;
        let reach_mm = r_mm.iter().copied().fold(0.0, f64::max)
            + 0.5 * self.source.diameter_mm().unwrap_or(0.0);
        let tail = if reach_mm > blend_mm {
            let qd = QuantizedDiffusion::with_options(
                QdParams {
                    albedo: slab.albedo,
                    sigma_t_per_mm: sigma_t,
                    thickness_mm: slab.thickness_mm,
                    eta: slab.eta,
                },
                QdOptions {
                    bin_ratio: 1.3,
                    ..QdOptions::default()
                },
            )?;
            let (t0, q0) = (s.value_per_mm2(blend_mm, sigma_t), qd.profile(blend_mm));
            let shift = if t0 > 0.0 && q0 > 0.0 {
                Some(t0.ln() - q0.ln())
            } else {
                None
            };
            shift.map(|c| (qd, c))
        } else {
            None
        };
        let ln_span = 1.0 / (join_mm / blend_mm).ln();
        let pencil = |r: f64| match &tail {
            Some((qd, shift)) if r > blend_mm => {
                let q = qd.profile(r);
                if q <= 0.0 {
                    return 0.0;
                }
                let ln_q = q.ln() + shift;
                if r >= join_mm {
                    return ln_q.exp();
                }
                let x = (r / blend_mm).ln() * ln_span;
                let w = x * x * (3.0 - 2.0 * x);
                let t = s.value_per_mm2(r, sigma_t);
                if t <= 0.0 {
                    return ln_q.exp();
                }
                ((1.0 - w) * t.ln() + w * ln_q).exp()
            }
            _ => s.value_per_mm2(r, sigma_t),
        };
        let profile = self.source.profile(r_mm, pencil)?;
        Ok(BandPrediction {
            reflectance,
            profile,
        })
    }
}
