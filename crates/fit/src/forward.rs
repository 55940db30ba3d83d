//! The forward appearance model (paper section 4) behind a trait, so the fitters never know which
//! model they invert: given one band's reduced albedo, reduced sigma_t, thickness and eta, predict
//! the reflectance in a stated convention and the radial profile at given radii.
//!
//! [`QdWithTable`] is the paper's model: the profile *shape* from quantized diffusion (eq. 1) and
//! the reflectance *magnitude* from a Monte Carlo table (eq. 2), reached through the
//! [`ReflectanceLookup`] trait. The Monte Carlo profile model ([`crate::mc_profile`]) is a
//! second [`ForwardModel`]; nothing else has to change.

use tintlab_measure::ReflectanceConvention;
use tintlab_optics::{QdOptions, QdParams, QuantizedDiffusion};

use crate::error::{FitError, Result};
use crate::source::ProfileSource;

/// One band of one homogeneous slab, reduced parameters (the paper drops the primes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlabBand {
    /// Reduced albedo a' = sigma_s' / sigma_t', in [0, 1].
    pub albedo: f64,
    /// Reduced extinction sigma_t', 1/mm.
    pub sigma_t_per_mm: f64,
    /// Thickness in mm, `None` for semi-infinite.
    pub thickness_mm: Option<f64>,
    /// Relative refractive index of the slab.
    pub eta: f64,
}

impl SlabBand {
    /// From reduced scattering and absorption coefficients (1/mm).
    pub fn from_coefficients(
        sigma_s_per_mm: f64,
        sigma_a_per_mm: f64,
        thickness_mm: Option<f64>,
        eta: f64,
    ) -> SlabBand {
        let t = sigma_s_per_mm + sigma_a_per_mm;
        let albedo = if t > 0.0 {
            (sigma_s_per_mm / t).clamp(0.0, 1.0)
        } else {
            0.0
        };
        SlabBand {
            albedo,
            sigma_t_per_mm: t,
            thickness_mm,
            eta,
        }
    }

    /// Optical thickness sigma_t' d, `None` for semi-infinite.
    pub fn optical_thickness(&self) -> Option<f64> {
        self.thickness_mm.map(|d| d * self.sigma_t_per_mm)
    }

    pub fn check(&self) -> Result<()> {
        if !(self.albedo.is_finite() && (0.0..=1.0).contains(&self.albedo)) {
            return Err(FitError::Model(format!(
                "albedo {} outside [0, 1]",
                self.albedo
            )));
        }
        if !(self.sigma_t_per_mm.is_finite() && self.sigma_t_per_mm > 0.0) {
            return Err(FitError::Model(format!(
                "sigma_t = {} /mm must be > 0",
                self.sigma_t_per_mm
            )));
        }
        // Only a physical check here: the model is also evaluated on slabs in scaled units (an
        // albedo inversion passes the optical thickness as the thickness of a slab of sigma_t
        // 1/mm, 0.02 for a thin dark target), so the "thinnest sample" rule for what a person
        // types belongs to the inputs (Measurement, Recipe, --thickness), not to the model.
        if let Some(d) = self.thickness_mm {
            if !(d.is_finite() && d > 0.0) {
                return Err(FitError::Invalid(format!(
                    "thickness {d} mm must be > 0 (or null for semi-infinite)"
                )));
            }
        }
        Ok(())
    }
}

/// What the model predicts for one band.
#[derive(Debug, Clone, PartialEq)]
pub struct BandPrediction {
    /// Reflectance in the requested convention (dimensionless).
    pub reflectance: f64,
    /// Profile at the requested radii (arbitrary but consistent scale; only the shape is compared).
    pub profile: Vec<f64>,
}

/// Which radial-profile shape a forward model uses, recorded in every result as
/// `profile_model`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ProfileModel {
    /// Quantized diffusion (paper eq. 1): the paper's model.
    Qd,
    /// The Monte Carlo profile table of the optics crate, scaled to the physical sigma_t.
    Mc,
}

impl ProfileModel {
    pub fn as_str(self) -> &'static str {
        match self {
            ProfileModel::Qd => "qd",
            ProfileModel::Mc => "mc",
        }
    }
}

impl std::fmt::Display for ProfileModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for ProfileModel {
    type Err = FitError;
    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "qd" => Ok(ProfileModel::Qd),
            "mc" => Ok(ProfileModel::Mc),
            other => Err(FitError::Invalid(format!(
                "profile model '{other}': use 'qd' (quantized diffusion) or 'mc' (Monte Carlo table)"
            ))),
        }
    }
}

/// A forward appearance model, per band.
pub trait ForwardModel: Send + Sync {
    /// A short name recorded in results (`qd+table`, ...).
    fn name(&self) -> String;
    /// The profile shape it uses.
    fn profile_model(&self) -> ProfileModel;
    /// Reflectance of the slab in `convention`.
    fn reflectance(&self, slab: &SlabBand, convention: ReflectanceConvention) -> Result<f64>;
    /// Reflectance and the profile at `r_mm`.
    fn predict(
        &self,
        slab: &SlabBand,
        convention: ReflectanceConvention,
        r_mm: &[f64],
    ) -> Result<BandPrediction>;
    /// The albedo whose reflectance at optical thickness `tau` (None: semi-infinite) is `rho`;
    /// the first step of the paper's initial guess (section 6.2). Clamped to the model's range.
    fn invert_albedo(
        &self,
        rho: f64,
        tau: Option<f64>,
        eta: f64,
        convention: ReflectanceConvention,
    ) -> Result<f64> {
        // Reflectance grows monotonically with albedo at fixed optical thickness: bisect on
        // log(1 - a) so the bright end (a -> 1), where rho changes fastest, is resolved.
        let eval = |a: f64| {
            let slab = SlabBand {
                albedo: a,
                sigma_t_per_mm: 1.0,
                thickness_mm: tau,
                eta,
            };
            self.reflectance(&slab, convention)
        };
        let mut lo_x = (1e-6f64).ln(); // x = ln(1 - a): x = ln(1e-6) is a = 0.999999
        let mut hi_x = (0.99f64).ln(); // a = 0.01
        let r_bright = eval(1.0 - lo_x.exp())?;
        let r_dark = eval(1.0 - hi_x.exp())?;
        if rho >= r_bright {
            return Ok(1.0 - lo_x.exp());
        }
        if rho <= r_dark {
            return Ok(1.0 - hi_x.exp());
        }
        for _ in 0..50 {
            let mid = 0.5 * (lo_x + hi_x);
            if eval(1.0 - mid.exp())? > rho {
                lo_x = mid;
            } else {
                hi_x = mid;
            }
        }
        Ok(1.0 - (0.5 * (lo_x + hi_x)).exp())
    }
}

/// Reflectance of a slab from a table over (albedo, optical thickness) (paper eq. 2).
pub trait ReflectanceLookup: Send + Sync {
    fn name(&self) -> String;
    /// Reflectance in `convention` at reduced albedo `albedo` and optical thickness `tau`
    /// (`None`: semi-infinite), for relative index `eta`.
    fn reflectance(
        &self,
        albedo: f64,
        tau: Option<f64>,
        eta: f64,
        convention: ReflectanceConvention,
    ) -> Result<f64>;
}

/// The paper's forward model: QD profile shape, reflectance from a [`ReflectanceLookup`].
pub struct QdWithTable<L: ReflectanceLookup> {
    pub lookup: L,
    pub qd: QdOptions,
    /// The profile source: [`QdWithTable::new`] is a pencil beam; [`QdWithTable::with_source`]
    /// sets the device's fibre, so QD is compared with a capture like with like.
    pub source: ProfileSource,
}

impl<L: ReflectanceLookup> QdWithTable<L> {
    pub fn new(lookup: L) -> Self {
        // A coarser time grid than the optics default: fits evaluate the model thousands of times
        // and the profile shape changes by < 0.5 % (optics QdOptions docs).
        QdWithTable {
            lookup,
            qd: QdOptions {
                bin_ratio: 1.3,
                ..QdOptions::default()
            },
            source: ProfileSource::pencil(),
        }
    }

    /// The same model seen through another profile source (e.g. the device's fibre).
    pub fn with_source(mut self, source: ProfileSource) -> Self {
        self.source = source;
        self
    }

    fn qd(&self, slab: &SlabBand) -> Result<QuantizedDiffusion> {
        let params = QdParams {
            albedo: slab.albedo,
            sigma_t_per_mm: slab.sigma_t_per_mm,
            thickness_mm: slab.thickness_mm,
            eta: slab.eta,
        };
        Ok(QuantizedDiffusion::with_options(params, self.qd)?)
    }
}

impl<L: ReflectanceLookup> ForwardModel for QdWithTable<L> {
    fn name(&self) -> String {
        match self.source.diameter_mm() {
            None => format!("qd+{}", self.lookup.name()),
            Some(_) => format!("qd+{}, {}", self.lookup.name(), self.source.describe()),
        }
    }
    fn profile_model(&self) -> ProfileModel {
        ProfileModel::Qd
    }
    fn reflectance(&self, slab: &SlabBand, convention: ReflectanceConvention) -> Result<f64> {
        slab.check()?;
        self.lookup
            .reflectance(slab.albedo, slab.optical_thickness(), slab.eta, convention)
    }
    fn predict(
        &self,
        slab: &SlabBand,
        convention: ReflectanceConvention,
        r_mm: &[f64],
    ) -> Result<BandPrediction> {
        slab.check()?;
        let qd = self.qd(slab)?;
        let reflectance =
            self.lookup
                .reflectance(slab.albedo, slab.optical_thickness(), slab.eta, convention)?;
        Ok(BandPrediction {
            reflectance,
            profile: self.source.profile(r_mm, |r| qd.profile(r))?,
        })
    }
}

/// A stand-in reflectance "table" computed from the QD model's own total (used until the Monte
/// Carlo table of the optics crate is available, and in tests that need a model-consistent
/// world). `normal_diffuse_sce` is the QD total times the entry transmission F_t(0);
/// `device_45_0`, defined inside-to-inside like the paper's rho, is the QD total itself.
/// Diffusion overestimates reflectance at low albedo (docs/architecture.md, "Optical
/// conventions"), so this is *not* the paper's
/// model; results computed with it say so through [`ForwardModel::name`].
#[derive(Debug, Clone, Default)]
pub struct QdTotalReflectance {
    pub qd: QdOptions,
}

impl ReflectanceLookup for QdTotalReflectance {
    fn name(&self) -> String {
        "qd-total".into()
    }
    fn reflectance(
        &self,
        albedo: f64,
        tau: Option<f64>,
        eta: f64,
        convention: ReflectanceConvention,
    ) -> Result<f64> {
        // Reflectance depends on sigma_t and d only through tau: evaluate at sigma_t = 1 /mm.
        let params = QdParams {
            albedo,
            sigma_t_per_mm: 1.0,
            thickness_mm: tau,
            eta,
        };
        let total = QuantizedDiffusion::with_options(
            params,
            QdOptions {
                bin_ratio: 1.3,
                ..self.qd
            },
        )?
        .total();
        Ok(match convention {
            ReflectanceConvention::Device45_0 => total,
            ReflectanceConvention::NormalDiffuseSce => {
                total * tintlab_optics::fresnel::transmittance(1.0, eta, 1.0)
            }
        })
    }
}

/// The Monte Carlo reflectance tables of the optics crate (paper eq. 2), for the paper's model.
pub struct McTableReflectance {
    pub tables: std::sync::Arc<tintlab_optics::reflectance_table::ReflectanceTables>,
}

impl McTableReflectance {
    pub fn load(path: &std::path::Path) -> Result<Self> {
        let t = tintlab_optics::reflectance_table::ReflectanceTables::load(path)?;
        Ok(McTableReflectance {
            tables: std::sync::Arc::new(t),
        })
    }
}

fn table_convention(c: ReflectanceConvention) -> tintlab_optics::reflectance_table::Convention {
    use tintlab_optics::reflectance_table::Convention;
    match c {
        ReflectanceConvention::Device45_0 => Convention::Device45_0,
        ReflectanceConvention::NormalDiffuseSce => Convention::NormalDiffuseSce,
    }
}

impl ReflectanceLookup for McTableReflectance {
    fn name(&self) -> String {
        "mc-table".into()
    }
    fn reflectance(
        &self,
        albedo: f64,
        tau: Option<f64>,
        eta: f64,
        convention: ReflectanceConvention,
    ) -> Result<f64> {
        let n = self.tables.optics.n_slab;
        if (eta - n).abs() > 1e-6 {
            return Err(FitError::Invalid(format!(
                "the reflectance tables were simulated for eta = {n}, the material has eta = {eta}; build tables for this index"
            )));
        }
        Ok(self.tables.lookup(
            table_convention(convention),
            albedo,
            tau.unwrap_or(f64::INFINITY),
        )?)
    }
}

impl<L: ReflectanceLookup> QdWithTable<L> {
    /// Albedo inversion through the lookup (faster than bisection on the full model).
    pub fn lookup(&self) -> &L {
        &self.lookup
    }
}

/// Where the shipped reflectance tables live, relative to the workspace's `data/` directory.
pub const SHIPPED_TABLE: &str = "tables/reflectance_tables.json";

/// An optional separate table file for the radial profiles (same format), relative to `data/`.
pub const PROFILE_TABLE: &str = "tables/profile_tables.json";

/// The default forward model ([`DEFAULT_PROFILE_MODEL`] through the device's 1 mm fibre) with the
/// reflectance tables of `data_dir` (see [`tables_in`]: the lab's file there, else the embedded
/// copy).
pub fn default_model(data_dir: &std::path::Path) -> Result<Box<dyn ForwardModel>> {
    default_model_with_fibre(data_dir, crate::source::DEFAULT_FIBRE_DIAMETER_MM)
}

/// [`default_model`] seen through a fibre of `fibre_diameter_mm` (0: pencil beam), e.g. the one a
/// measurement records (`provenance.fibre_diameter_mm`).
pub fn default_model_with_fibre(
    data_dir: &std::path::Path,
    fibre_diameter_mm: f64,
) -> Result<Box<dyn ForwardModel>> {
    let fibre = (fibre_diameter_mm > 0.0).then_some(fibre_diameter_mm);
    // Tables without radial profiles (`table build --no-profiles`, older files) cannot carry
    // the Monte Carlo profile model: fall back to QD rather than fail every command (the
    // model's name, recorded in results, says which one ran).
    let has_profiles =
        data_dir.join(PROFILE_TABLE).exists() || tables_in(data_dir)?.profiles().is_ok();
    let model = match DEFAULT_PROFILE_MODEL {
        ProfileModel::Mc if !has_profiles => ProfileModel::Qd,
        m => m,
    };
    model_for(model, fibre, data_dir)
}

/// The profile model the commands use unless told otherwise: `Mc`, because the validation
/// benchmark (docs/validation.md) shows it better than `Qd` for recipes on every
/// target group, most of all on dark and thin ones, and its single-sample fit recovers every
/// case of the grid test (`tests/mc_sample_fit.rs`). [`default_model`] falls back to `Qd` for
/// tables without radial profiles.
pub const DEFAULT_PROFILE_MODEL: ProfileModel = ProfileModel::Mc;

/// The forward model `profile_model` with the shipped tables of `data_dir`, seen through a fibre
/// of `fibre_diameter_mm` (`None`: pencil beam). Both models take the reflectance from the Monte
/// Carlo table; the Monte Carlo profile model needs the table's radial profiles.
pub fn model_for(
    profile_model: ProfileModel,
    fibre_diameter_mm: Option<f64>,
    data_dir: &std::path::Path,
) -> Result<Box<dyn ForwardModel>> {
    let source = ProfileSource::fibre(fibre_diameter_mm)?;
    let tables = tables_in(data_dir)?;
    Ok(match profile_model {
        ProfileModel::Qd => {
            Box::new(QdWithTable::new(McTableReflectance { tables }).with_source(source))
        }
        ProfileModel::Mc => {
            // A separate profile table file, when present, takes the profiles' place (tables
            // built with more photons for the profiles than the reflectance needs, or the other
            // way round).
            let profile_path = data_dir.join(PROFILE_TABLE);
            let m = if profile_path.exists() {
                let p = load_tables(&profile_path)?;
                crate::mc_profile::McProfileWithTable::from_parts(p, tables)?
            } else {
                crate::mc_profile::McProfileWithTable::new(tables)?
            };
            Box::new(m.with_source(source))
        }
    })
}

/// The reflectance tables of a data directory: `data_dir/`[`SHIPPED_TABLE`] when the lab keeps
/// its own file there (tables it built with `tintlab table build`), else the copy embedded in the
/// binary ([`tintlab_optics::reflectance_table::shipped`]). The model's name and the tables'
/// metadata, recorded with results, say which tables ran.
pub fn tables_in(
    data_dir: &std::path::Path,
) -> Result<std::sync::Arc<tintlab_optics::reflectance_table::ReflectanceTables>> {
    let path = data_dir.join(SHIPPED_TABLE);
    if path.exists() {
        return load_tables(&path);
    }
    embedded_tables()
}

/// The embedded tables, shared like the loaded ones.
fn embedded_tables() -> Result<std::sync::Arc<tintlab_optics::reflectance_table::ReflectanceTables>>
{
    use std::sync::{Arc, OnceLock};
    type Tables = tintlab_optics::reflectance_table::ReflectanceTables;
    static EMBEDDED: OnceLock<Arc<Tables>> = OnceLock::new();
    if let Some(t) = EMBEDDED.get() {
        return Ok(t.clone());
    }
    let t = Arc::new(tintlab_optics::reflectance_table::shipped()?.clone());
    Ok(EMBEDDED.get_or_init(|| t).clone())
}

/// A table file, loaded once per process and shared: loading and preparing the shipped tables
/// (parsing 2 MB of JSON, smoothing the profiles) takes 5-30 ms, and the TUI builds a model for
/// every lab action. Keyed by path, modification time and length, so a rebuilt file is read again.
fn load_tables(
    path: &std::path::Path,
) -> Result<std::sync::Arc<tintlab_optics::reflectance_table::ReflectanceTables>> {
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex, OnceLock};
    type Key = (std::path::PathBuf, Option<std::time::SystemTime>, u64);
    type Tables = tintlab_optics::reflectance_table::ReflectanceTables;
    static CACHE: OnceLock<Mutex<HashMap<Key, Arc<Tables>>>> = OnceLock::new();
    let meta = std::fs::metadata(path).ok();
    let key: Key = (
        path.canonicalize().unwrap_or_else(|_| path.to_path_buf()),
        meta.as_ref().and_then(|m| m.modified().ok()),
        meta.as_ref().map_or(0, |m| m.len()),
    );
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(t) = cache.lock().unwrap_or_else(|e| e.into_inner()).get(&key) {
        return Ok(t.clone());
    }
    // Loaded outside the lock: two threads may both load a cold file, which is harmless.
    let t = Arc::new(Tables::load(path)?);
    let mut c = cache.lock().unwrap_or_else(|e| e.into_inner());
    // Files are few (shipped tables, a test's rebuilt ones); drop stale versions of this path.
    c.retain(|k, _| k.0 != key.0);
    c.insert(key, t.clone());
    Ok(t)
}

/// The workspace's `data/` directory in the source tree (for tests and benches only: the
/// `workspace-data` feature, which the crates' dev-dependencies turn on; the app never reads the
/// source tree).
#[cfg(any(test, feature = "workspace-data"))]
pub fn workspace_data_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data")
}
