//! Reflectance tables rho(albedo, optical thickness) built by the Monte Carlo simulator (paper
//! section 4, eq. 2; section 6.2 uses them for the initial albedo guess), with smooth
//! interpolation and inversion (albedo from reflectance at a given optical thickness).
//!
//! Two conventions, from separate runs of the same simulator (slab of index n_slab in air):
//! - `device_45_0`: the paper's rho of eq. 6, pi f_r(45 -> 0) / (F_t(45) F_t(0)), what the
//!   contact device reports (collimated light at 45 degrees, camera at 0 degrees).
//! - `normal_diffuse_sce`: diffuse reflectance for a normal pencil beam, specular excluded (MCML
//!   Rd; an integrating-sphere spectrophotometer in SCE mode).
//!
//! Grid (see [`Grid`]): albedo uniform in s = sqrt(1 - albedo) (dense near albedo 1, where the
//! reflectance of a thick slab varies like 1 - c s), optical thickness uniform in ln(tau) with a
//! last node for the semi-infinite slab. Interpolation is tensor-product Catmull-Rom in (s, ln tau);
//! below the smallest optical thickness the scattered part goes linearly to 0 (single scattering
//! is proportional to tau) and the unscattered part (normal beam reflected by the bottom face,
//! which MCML's Rd and adding-doubling's UR1 - specular include) is exact; above the last finite node it blends into the semi-infinite column, which
//! it equals for tau beyond that node (the last finite node, tau = 1e4, is already more than 50
//! diffusion lengths at albedo 0.99999). Albedos above the top node (0.99999) extrapolate linearly
//! in s to albedo 1. The last albedo interval has extra nodes in the thick columns
//! ([`TopRefinement`]), interpolated by a non-uniform Hermite spline there.
//!
//! The file is versioned JSON (`format_version`); readers ignore fields they do not know, so
//! later versions can add per-cell data (radial profiles) without breaking this reader.

mod build;

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::error::OpticsError;
use crate::profile_table::ProfileTable;
pub use build::{
    build, check, rebuild_convention, refine_top, BuildSpec, CheckReport, CheckSample, FineRegion,
    TopSpec,
};

/// The `format` field of a table file.
pub const FORMAT_NAME: &str = "tintlab-reflectance-tables";
/// Version of the file layout this code writes and reads.
pub const FORMAT_VERSION: u32 = 1;
/// File name of the shipped tables inside `data/tables/`.
pub const SHIPPED_FILE_NAME: &str = "reflectance_tables.json";

/// Which reflectance a table holds (and a measurement reports).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Convention {
    /// The paper's rho (eq. 6): 45-degree light, 0-degree view, Fresnel transmissions divided out.
    #[serde(rename = "device_45_0")]
    Device45_0,
    /// Normal-incidence diffuse reflectance, specular excluded (MCML Rd, SCE).
    #[serde(rename = "normal_diffuse_sce")]
    NormalDiffuseSce,
}

impl Convention {
    pub const ALL: [Convention; 2] = [Convention::Device45_0, Convention::NormalDiffuseSce];

    pub fn as_str(self) -> &'static str {
        match self {
            Convention::Device45_0 => "device_45_0",
            Convention::NormalDiffuseSce => "normal_diffuse_sce",
        }
    }

    pub fn description(self) -> &'static str {
        match self {
            Convention::Device45_0 => {
                "paper eq. 6: rho = pi f_r(45 deg -> 0 deg) / (F_t(45 deg) F_t(0 deg)), f_r the slab's diffuse BRDF \
                 for collimated light at 45 degrees viewed at 0 degrees (next-event estimate), slab in air"
            }
            Convention::NormalDiffuseSce => {
                "diffuse reflectance for a normal pencil beam, specular reflection excluded (MCML Rd), slab in air"
            }
        }
    }
}

impl fmt::Display for Convention {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Convention {
    type Err = OpticsError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "device_45_0" => Ok(Convention::Device45_0),
            "normal_diffuse_sce" => Ok(Convention::NormalDiffuseSce),
            other => Err(OpticsError::Other(format!(
                "unknown reflectance convention {other:?}: use device_45_0 or normal_diffuse_sce"
            ))),
        }
    }
}

/// The table grid. Albedo node i (0-based, ascending albedo) sits at
/// s_i = 1 - (1 - s_min) i / (n_albedo - 1), albedo_i = 1 - s_i^2; optical-thickness node j at
/// tau_j = exp(ln_tau_min + j ln_tau_step) for j < n_tau - 1, and node n_tau - 1 is the
/// semi-infinite slab (placed at the next step in ln tau for the interpolation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    pub n_albedo: usize,
    pub s_min: f64,
    pub n_tau: usize,
    pub ln_tau_min: f64,
    pub ln_tau_step: f64,
    /// The albedo of every node (derived, for readers of the file).
    pub albedo: Vec<f64>,
    /// The optical thickness of every node; `null` = semi-infinite (derived).
    pub optical_thickness: Vec<Option<f64>>,
}

impl Grid {
    pub fn new(
        n_albedo: usize,
        albedo_max: f64,
        n_tau: usize,
        tau_min: f64,
        tau_max_finite: f64,
    ) -> Result<Self, OpticsError> {
        if n_albedo < 4 || n_tau < 4 {
            return Err(OpticsError::Other(format!(
                "a table needs at least 4 nodes per axis (got {n_albedo} albedo x {n_tau} optical thickness)"
            )));
        }
        crate::error::check_range(
            "albedo_max",
            albedo_max,
            0.5,
            1.0 - 1e-12,
            "the top albedo node, in [0.5, 1)",
        )?;
        if !(tau_min > 0.0 && tau_max_finite > tau_min && tau_max_finite.is_finite()) {
            return Err(OpticsError::Other(format!(
                "optical thickness range {tau_min} .. {tau_max_finite}: need 0 < min < max < infinity"
            )));
        }
        let s_min = (1.0 - albedo_max).sqrt();
        let ln_tau_min = tau_min.ln();
        let ln_tau_step = (tau_max_finite.ln() - ln_tau_min) / (n_tau - 2) as f64;
        let mut g = Grid {
            n_albedo,
            s_min,
            n_tau,
            ln_tau_min,
            ln_tau_step,
            albedo: vec![],
            optical_thickness: vec![],
        };
        g.albedo = (0..n_albedo).map(|i| g.albedo_at(i)).collect();
        g.optical_thickness = (0..n_tau).map(|j| g.tau_at(j)).collect();
        Ok(g)
    }

    fn s_at(&self, i: usize) -> f64 {
        1.0 - (1.0 - self.s_min) * i as f64 / (self.n_albedo - 1) as f64
    }

    pub fn albedo_at(&self, i: usize) -> f64 {
        let s = self.s_at(i);
        (1.0 - s * s).max(0.0)
    }

    /// Optical thickness of node j, `None` for the semi-infinite node.
    pub fn tau_at(&self, j: usize) -> Option<f64> {
        (j + 1 < self.n_tau).then(|| (self.ln_tau_min + j as f64 * self.ln_tau_step).exp())
    }

    /// Fractional albedo index of an albedo (beyond n_albedo - 1 above the top node).
    pub(crate) fn albedo_coordinate(&self, albedo: f64) -> f64 {
        let s = (1.0 - albedo).max(0.0).sqrt();
        (1.0 - s) / (1.0 - self.s_min) * (self.n_albedo - 1) as f64
    }

    fn albedo_from_coordinate(&self, u: f64) -> f64 {
        let s = 1.0 - u * (1.0 - self.s_min) / (self.n_albedo - 1) as f64;
        (1.0 - s * s).clamp(0.0, 1.0)
    }
}

/// One convention's values on the grid, indexed `[albedo node][optical thickness node]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table {
    pub description: String,
    pub reflectance: Vec<Vec<f64>>,
    pub std_error: Vec<Vec<f64>>,
    pub photons: Vec<Vec<u64>>,
    /// Extra albedo nodes inside the last albedo interval for a range of thick columns (absent
    /// in files built without them). See [`TopRefinement`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub top_refinement: Option<TopRefinement>,
}

/// Extra albedo nodes between the grid's last two albedo nodes (0.99941 and 0.99999 in the
/// shipped grid), simulated for the optical-thickness columns `first_column ..
/// first_column + n_columns` only.
///
/// Why: a slab of optical thickness tau at albedo near 1 turns from the semi-infinite
/// behaviour (rho ~ 1 - c s, s = sqrt(1 - albedo)) to the conservative slab's (rho flat in s)
/// around s ~ 1 / tau, and from tau ~ 10 on that knee falls inside the last interval, 0.021 wide
/// in s. One Catmull-Rom segment there read up to 0.90 % below fresh Monte Carlo (tau 58.6,
/// albedo 0.99988; -0.41 % at tau 17, -0.66 % at tau 100, and the semi-infinite column +0.4 %
/// above: `tintlab mc` against `tintlab table lookup` at 1M photons, before the refinement), and the white
/// dilution set's brightest samples sit exactly there. With three extra nodes the shipped table
/// is within 0.07 % on average (mean absolute) of 15 fresh 2M-photon runs there
/// (`table_shipped.rs`). Thin columns need no extra nodes (their knee is at s > 0.06), and a thin
/// column shares one random stream over its albedos, which extra nodes with their own photon
/// counts would break.
///
/// Along albedo the refined columns are interpolated by a cubic Hermite spline on the merged,
/// non-uniform nodes with three-point tangents (which is Catmull-Rom wherever the spacing is
/// uniform); the other columns keep the uniform Catmull-Rom.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopRefinement {
    /// Albedo of each extra node, increasing, strictly inside the grid's last albedo interval.
    pub albedo: Vec<f64>,
    /// The first refined optical-thickness column (grid index) ...
    pub first_column: usize,
    /// ... and how many consecutive columns are refined (the semi-infinite one may be among them).
    pub n_columns: usize,
    /// Values, `[extra node][refined column - first_column]`.
    pub reflectance: Vec<Vec<f64>>,
    pub std_error: Vec<Vec<f64>>,
    pub photons: Vec<Vec<u64>>,
    /// How the extra nodes were simulated (`kept_from_base` describes the rest of the file).
    pub build: Box<BuildInfo>,
}

impl TopRefinement {
    fn validate(&self, grid: &Grid, convention: Convention) -> Result<(), OpticsError> {
        let n = grid.n_albedo;
        let (lo, hi) = (grid.albedo[n - 2], grid.albedo[n - 1]);
        let inside = !self.albedo.is_empty()
            && self.albedo.windows(2).all(|w| w[0] < w[1])
            && self.albedo[0] > lo
            && self.albedo[self.albedo.len() - 1] < hi;
        let columns = self.n_columns > 0 && self.first_column + self.n_columns <= grid.n_tau;
        let k = self.albedo.len();
        fn shaped<T>(rows: &[Vec<T>], k: usize, cols: usize) -> bool {
            rows.len() == k && rows.iter().all(|r| r.len() == cols)
        }
        let shape = shaped(&self.reflectance, k, self.n_columns)
            && shaped(&self.std_error, k, self.n_columns)
            && shaped(&self.photons, k, self.n_columns);
        let values = self
            .reflectance
            .iter()
            .flatten()
            .all(|v| v.is_finite() && *v >= 0.0);
        if inside && columns && shape && values {
            Ok(())
        } else {
            Err(OpticsError::Other(format!(
                "the {convention} table's top refinement is malformed: it needs increasing albedos strictly between \
                 {lo} and {hi}, columns inside the grid's {} and {} x {} finite non-negative entries",
                grid.n_tau, k, self.n_columns
            )))
        }
    }
}

/// How a table file was made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BuildInfo {
    pub seed: u64,
    pub batch_photons: u64,
    pub min_batches: u64,
    pub max_batches: u64,
    /// Target standard error relative to the reflectance (each cell stops once below it) ...
    pub target_relative_se: f64,
    /// ... or below this absolute standard error (cells of reflectance near 0).
    pub absolute_se_floor: f64,
    pub threads: usize,
    pub seconds: f64,
    /// When the build ran (UTC, as given by the caller), if known.
    pub created: Option<String>,
    /// The region built to a lower standard error, if any (absent in older files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fine: Option<FineRegion>,
    /// What a partial rebuild kept from its base file (absent for full builds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kept_from_base: Option<KeptFromBase>,
    /// How the cells' random streams were seeded; files without the field used
    /// [`Seeding::Column`].
    #[serde(default)]
    pub seeding: Seeding,
}

/// How a build seeds its cells' random streams.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Seeding {
    /// One stream per optical-thickness column, shared by its albedos (older files): the
    /// column's error is one common offset at every albedo, so a fit over samples at nearby
    /// optical thickness sees it as a bias (+0.08 % at the synthetic database's tau 10-17).
    #[default]
    Column,
    /// An independent stream per cell at optical thickness >= [`SHARED_STREAM_BELOW_TAU`] (the
    /// finite columns above it and the semi-infinite one), so errors average out across samples;
    /// thinner columns keep one stream each. There a thin slab's reflectance changes with albedo
    /// near 1 by less than a per cell noise would add (0.5 % between the top nodes at optical
    /// thickness 0.3), and independent noise made the table bumpy in albedo: single-sample fits of
    /// bright thin slabs stalled (1 - a' off by up to 35x, `mc_sample_fit`).
    #[serde(rename = "cell_from_tau_10")]
    Cell,
    /// An independent stream in every cell, thin columns included (the earlier build
    /// steps the shipped file's record nests).
    #[serde(rename = "cell")]
    EveryCell,
}

/// Columns of smaller optical thickness share one random stream per column ([`Seeding::Cell`]).
pub const SHARED_STREAM_BELOW_TAU: f64 = 10.0;

/// The part of a table file a partial rebuild ([`rebuild_convention`]) copied from its base.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KeptFromBase {
    /// Conventions copied unchanged.
    pub conventions: Vec<Convention>,
    /// Whether the radial profiles were copied.
    pub profiles: bool,
    /// Cells of the rebuilt convention outside the fine region copied from the base (identical
    /// to a re-simulation: same simulator, seed and stopping rule; or, with `outside_fine`,
    /// whatever built them).
    #[serde(default)]
    pub reused_cells: usize,
    /// Every cell outside the fine region was copied from the base, its profile included
    /// (`BuildSpec::keep_outside_fine`): only the fine region was simulated.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub outside_fine: bool,
    /// The base file's own build record.
    pub base_build: Box<BuildInfo>,
}

/// Indices of refraction the tables were simulated with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TableOptics {
    pub n_above: f64,
    pub n_slab: f64,
    pub n_below: f64,
}

/// A table file: both conventions on one grid, with the metadata to reproduce them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReflectanceTables {
    pub format: String,
    pub format_version: u32,
    /// `monte_carlo::SIMULATOR_VERSION` of the simulator that filled the tables.
    pub simulator_version: u32,
    /// Version of the tintlab-optics crate that built them.
    pub crate_version: String,
    pub optics: TableOptics,
    pub grid: Grid,
    pub build: BuildInfo,
    pub tables: BTreeMap<Convention, Table>,
    /// The normal pencil beam's radial profiles per cell, from the same runs as
    /// `normal_diffuse_sce`; absent in files built before them. See [`Self::profiles`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    profiles: Option<ProfileTable>,
    /// Per convention, the interpolated quantity at every node (derived on first use).
    #[serde(skip)]
    scaled_cache: ScaledCache,
}

/// Derived data, not part of a table's identity (equal whether or not it has been computed).
#[derive(Debug, Clone, Default)]
struct ScaledCache([std::sync::OnceLock<Scaled>; 2]);

/// One convention's interpolated quantity (see [`ReflectanceTables::scaled_node`]) at every node.
#[derive(Debug, Clone)]
struct Scaled {
    /// `[albedo node][optical-thickness node]` on the grid.
    rows: Vec<Vec<f64>>,
    top: Option<ScaledTop>,
}

/// The extra nodes of a [`TopRefinement`], scaled like the grid's.
#[derive(Debug, Clone)]
struct ScaledTop {
    /// Albedo coordinate (fractional grid index) of every node of a refined column: the grid's
    /// nodes up to the second last, the extra nodes, the last.
    coords: Vec<f64>,
    first_column: usize,
    n_columns: usize,
    /// `[extra node][refined column - first_column]`.
    rows: Vec<Vec<f64>>,
}

impl Scaled {
    /// The interpolated quantity at albedo coordinate `u` and optical-thickness coordinate `v`.
    fn value(&self, u: f64, v: f64) -> f64 {
        // Below albedo node n - 3 the refined columns' spline is the uniform one (its segments
        // there use tangents at nodes up to n - 3, which the extra nodes do not change).
        let n = self.rows.len();
        match &self.top {
            Some(_) if u >= (n - 3) as f64 => {
                // Along albedo first, column by column, since the refined columns have more nodes.
                catmull_rom(self.rows[0].len(), v, |j| self.column(j, u))
            }
            _ => catmull_rom(n, u, |i| eval_1d(&self.rows[i], v)),
        }
    }

    /// Column `j` interpolated along albedo at coordinate `u`.
    fn column(&self, j: usize, u: f64) -> f64 {
        match &self.top {
            Some(t) if (t.first_column..t.first_column + t.n_columns).contains(&j) => {
                let n = self.rows.len();
                let k = t.rows.len();
                hermite(&t.coords, u, |m| {
                    if m + 1 < n {
                        self.rows[m][j]
                    } else if m + 1 < n + k {
                        t.rows[m + 1 - n][j - t.first_column]
                    } else {
                        self.rows[n - 1][j]
                    }
                })
            }
            _ => catmull_rom(self.rows.len(), u, |i| self.rows[i][j]),
        }
    }

    /// Albedo coordinates of every node any column has (the bracketing knots of an inversion).
    fn knots(&self) -> Vec<f64> {
        match &self.top {
            Some(t) => t.coords.clone(),
            None => (0..self.rows.len()).map(|i| i as f64).collect(),
        }
    }
}

impl PartialEq for ScaledCache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// The text of `data/tables/reflectance_tables.json`, embedded at compile time: the binary
/// carries its tables and never reads them from the source tree.
pub const SHIPPED_JSON: &str = include_str!("../../../data/tables/reflectance_tables.json");

/// The tables shipped in `data/tables/reflectance_tables.json` ([`SHIPPED_JSON`]), parsed on
/// first use (a few milliseconds), so no caller ever waits for a simulation or a file.
pub fn shipped() -> Result<&'static ReflectanceTables, OpticsError> {
    static SHIPPED: std::sync::OnceLock<Result<ReflectanceTables, OpticsError>> =
        std::sync::OnceLock::new();
    SHIPPED
        .get_or_init(|| ReflectanceTables::from_json(SHIPPED_JSON))
        .as_ref()
        .map_err(Clone::clone)
}

impl ReflectanceTables {
    /// Parse and validate a table file's text.
    pub fn from_json(text: &str) -> Result<Self, OpticsError> {
        let t: ReflectanceTables = serde_json::from_str(text).map_err(|e| {
            OpticsError::Other(format!("reflectance table file does not parse: {e}"))
        })?;
        t.validate()?;
        Ok(t)
    }

    /// Load a table file (e.g. `data/tables/reflectance_tables.json`).
    pub fn load(path: &Path) -> Result<Self, OpticsError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            OpticsError::Other(format!(
                "cannot read reflectance tables {}: {e}",
                path.display()
            ))
        })?;
        Self::from_json(&text).map_err(|e| OpticsError::Other(format!("{}: {e}", path.display())))
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("tables serialise")
    }

    /// Check the layout: format, version, sizes, finite values.
    pub fn validate(&self) -> Result<(), OpticsError> {
        if self.format != FORMAT_NAME {
            return Err(OpticsError::Other(format!(
                "not a reflectance table file (format {:?})",
                self.format
            )));
        }
        if self.format_version != FORMAT_VERSION {
            return Err(OpticsError::Other(format!(
                "reflectance table format version {} is not supported (this tintlab reads {FORMAT_VERSION}); rebuild with `tintlab table build`",
                self.format_version
            )));
        }
        let g = &self.grid;
        let params_ok = g.n_albedo >= 4
            && g.n_tau >= 4
            && g.s_min > 0.0
            && g.s_min < 1.0
            && g.ln_tau_min.is_finite()
            && g.ln_tau_step.is_finite()
            && g.ln_tau_step > 0.0;
        if !params_ok || g.albedo.len() != g.n_albedo || g.optical_thickness.len() != g.n_tau {
            return Err(OpticsError::Other(
                "reflectance table grid is malformed (counts, s_min or ln tau step)".into(),
            ));
        }
        for c in Convention::ALL {
            let t = self.tables.get(&c).ok_or_else(|| {
                OpticsError::Other(format!("reflectance tables lack the {c} table"))
            })?;
            let rows_ok = |n: usize, mut lens: std::vec::IntoIter<usize>| {
                n == g.n_albedo && lens.all(|l| l == g.n_tau)
            };
            if !rows_ok(
                t.reflectance.len(),
                t.reflectance
                    .iter()
                    .map(Vec::len)
                    .collect::<Vec<_>>()
                    .into_iter(),
            ) || !rows_ok(
                t.std_error.len(),
                t.std_error
                    .iter()
                    .map(Vec::len)
                    .collect::<Vec<_>>()
                    .into_iter(),
            ) || !rows_ok(
                t.photons.len(),
                t.photons
                    .iter()
                    .map(Vec::len)
                    .collect::<Vec<_>>()
                    .into_iter(),
            ) {
                return Err(OpticsError::Other(format!(
                    "the {c} table does not have {} x {} entries",
                    g.n_albedo, g.n_tau
                )));
            }
            if t.reflectance
                .iter()
                .flatten()
                .any(|v| !v.is_finite() || *v < 0.0)
            {
                return Err(OpticsError::Other(format!(
                    "the {c} table holds a negative or non-finite reflectance"
                )));
            }
            if let Some(r) = &t.top_refinement {
                r.validate(g, c)?;
            }
        }
        if let Some(p) = &self.profiles {
            p.validate(g)?;
        }
        Ok(())
    }

    /// The radial profiles of the normal pencil beam (optical units), ready to interpolate.
    pub fn profiles(&self) -> Result<&ProfileTable, OpticsError> {
        self.profiles
            .as_ref()
            .map(|p| p.prepare(&self.grid))
            .ok_or_else(|| {
                OpticsError::Other(
                    "this reflectance table file has no radial profiles (built before tables carried profiles):                      rebuild it with `tintlab table build`"
                        .into(),
                )
            })
    }

    /// Whether the file carries radial profiles.
    pub fn has_profiles(&self) -> bool {
        self.profiles.is_some()
    }

    pub fn table(&self, convention: Convention) -> &Table {
        &self.tables[&convention]
    }

    /// The interpolated quantity of every node (see [`Self::scaled_node`]), computed once.
    fn scaled(&self, convention: Convention) -> &Scaled {
        let cache = match convention {
            Convention::Device45_0 => &self.scaled_cache.0[0],
            Convention::NormalDiffuseSce => &self.scaled_cache.0[1],
        };
        cache.get_or_init(|| {
            let t = self.table(convention);
            let tau = |j: usize| self.grid.tau_at(j).unwrap_or(f64::INFINITY);
            let rows = t
                .reflectance
                .iter()
                .map(|row| {
                    row.iter()
                        .enumerate()
                        .map(|(j, &r)| self.scaled_node(convention, r, tau(j)))
                        .collect()
                })
                .collect();
            let top = t.top_refinement.as_ref().map(|r| {
                let n = self.grid.n_albedo;
                let coords = (0..n - 1)
                    .map(|i| i as f64)
                    .chain(r.albedo.iter().map(|&a| self.grid.albedo_coordinate(a)))
                    .chain([(n - 1) as f64])
                    .collect();
                ScaledTop {
                    coords,
                    first_column: r.first_column,
                    n_columns: r.n_columns,
                    rows: r
                        .reflectance
                        .iter()
                        .map(|row| {
                            row.iter()
                                .enumerate()
                                .map(|(jj, &v)| {
                                    self.scaled_node(convention, v, tau(r.first_column + jj))
                                })
                                .collect()
                        })
                        .collect(),
                }
            });
            Scaled { rows, top }
        })
    }

    /// What the interpolation runs on: q = (R - U(tau)) / (1 - e^-tau), the scattered reflectance
    /// per unit of the slab's interaction probability. q is nearly constant for thin slabs (where R
    /// itself is proportional to tau and Catmull-Rom in ln tau would bend it), tends to R for thick
    /// ones, and keeps R's monotonicity in albedo (U does not depend on albedo).
    fn scaled_node(&self, convention: Convention, r: f64, tau: f64) -> f64 {
        (r - self.unscattered_reflectance(convention, tau)) / interaction_probability(tau)
    }

    /// Interpolated reflectance at (albedo, optical thickness); `f64::INFINITY` = semi-infinite.
    pub fn lookup(
        &self,
        convention: Convention,
        albedo: f64,
        optical_thickness: f64,
    ) -> Result<f64, OpticsError> {
        crate::error::check_range(
            "albedo",
            albedo,
            0.0,
            1.0,
            "the reduced albedo must be a number in [0, 1]",
        )?;
        check_tau(optical_thickness)?;
        let v = self.tau_coordinate(optical_thickness);
        let u = self.grid.albedo_coordinate(albedo);
        let q = self.scaled(convention).value(u, v);
        Ok(self.unscattered_reflectance(convention, optical_thickness)
            + interaction_probability(optical_thickness) * q)
    }

    /// The albedo whose interpolated reflectance at `optical_thickness` is `reflectance`.
    pub fn invert(
        &self,
        convention: Convention,
        reflectance: f64,
        optical_thickness: f64,
    ) -> Result<f64, OpticsError> {
        if !reflectance.is_finite() {
            return Err(OpticsError::InvalidParameter {
                name: "reflectance",
                value: reflectance,
                expected: "a finite reflectance",
            });
        }
        check_tau(optical_thickness)?;
        let tau_text = if optical_thickness.is_finite() {
            format!("{optical_thickness}")
        } else {
            "infinite".to_string()
        };
        let p = interaction_probability(optical_thickness);
        if p <= 0.0 {
            return Err(OpticsError::Other(
                "at optical thickness 0 the reflectance does not depend on the albedo: nothing to invert".into(),
            ));
        }
        let unscattered = self.unscattered_reflectance(convention, optical_thickness);
        let target = (reflectance - unscattered) / p;
        let v = self.tau_coordinate(optical_thickness);
        let scaled = self.scaled(convention);
        // Without extra nodes the column is one uniform spline: evaluate its nodes once.
        let uniform: Option<Vec<f64>> = scaled
            .top
            .is_none()
            .then(|| scaled.rows.iter().map(|row| eval_1d(row, v)).collect());
        let f = |u: f64| match &uniform {
            Some(column) => eval_1d(column, u),
            None => scaled.value(u, v),
        };
        let u_top = self.grid.albedo_coordinate(1.0);
        let (lo, hi) = (f(0.0), f(u_top));
        if target < lo || target > hi {
            return Err(OpticsError::Other(format!(
                "reflectance {reflectance} is outside what a slab of optical thickness {tau_text} can show in the {convention} \
                 convention ({:.5} at albedo 0 to {:.5} at albedo 1): check the measurement, its convention and thickness",
                unscattered + p * lo,
                unscattered + p * hi
            )));
        }
        // Nodes, then the extrapolated stretch to albedo 1: the first bracketing segment.
        let mut knots = scaled.knots();
        knots.push(u_top);
        for w in knots.windows(2) {
            let (mut a, mut b) = (w[0], w[1]);
            let (mut fa, fb) = (f(a) - target, f(b) - target);
            if fa * fb <= 0.0 {
                for _ in 0..60 {
                    let m = 0.5 * (a + b);
                    let fm = f(m) - target;
                    if fm * fa <= 0.0 {
                        b = m;
                    } else {
                        a = m;
                        fa = fm;
                    }
                }
                return Ok(self.grid.albedo_from_coordinate(0.5 * (a + b)));
            }
        }
        // Unreachable for a continuous interpolant with lo <= target <= hi; say so rather than guess.
        Err(OpticsError::Other(format!(
            "no albedo found for reflectance {reflectance} at optical thickness {tau_text}"
        )))
    }

    /// The part of a convention's reflectance that never scattered: for the normal beam, light
    /// reflected by the bottom face (and bounced between the faces) leaves through the top, and
    /// MCML's Rd counts it; the device camera at 0 degrees never sees the 45-degree beam.
    pub fn unscattered_reflectance(&self, convention: Convention, tau: f64) -> f64 {
        match convention {
            Convention::Device45_0 => 0.0,
            Convention::NormalDiffuseSce => {
                let o = self.optics;
                let entry = 1.0 - crate::fresnel::reflectance(o.n_above, o.n_slab, 1.0);
                let r_top = crate::fresnel::reflectance(o.n_slab, o.n_above, 1.0);
                let r_bottom = crate::fresnel::reflectance(o.n_slab, o.n_below, 1.0);
                let e = (-2.0 * tau).exp();
                entry * r_bottom * e * (1.0 - r_top) / (1.0 - r_top * r_bottom * e)
            }
        }
    }

    /// Fractional node index on the optical-thickness axis: clamped to the first node below it
    /// (q is constant there) and to the semi-infinite node above the last finite one.
    fn tau_coordinate(&self, tau: f64) -> f64 {
        let g = &self.grid;
        if tau.is_finite() && tau > 0.0 {
            ((tau.ln() - g.ln_tau_min) / g.ln_tau_step).clamp(0.0, (g.n_tau - 1) as f64)
        } else if tau > 0.0 {
            (g.n_tau - 1) as f64
        } else {
            0.0
        }
    }
}

/// Probability that light crossing the slab once at normal incidence interacts: 1 - e^-tau.
fn interaction_probability(tau: f64) -> f64 {
    -(-tau).exp_m1()
}

fn check_tau(tau: f64) -> Result<(), OpticsError> {
    if tau.is_nan() || tau < 0.0 {
        return Err(OpticsError::InvalidParameter {
            name: "optical_thickness",
            value: tau,
            expected: "sigma_t * d must be >= 0, or infinite for a semi-infinite slab",
        });
    }
    Ok(())
}

/// Uniform Catmull-Rom through `p` at fractional index `u`.
fn eval_1d(p: &[f64], u: f64) -> f64 {
    catmull_rom(p.len(), u, |i| p[i])
}

/// Uniform Catmull-Rom through the `n` values `get(0..n)` at fractional index `u`, evaluating
/// only the (at most four) values it needs. Ghost nodes extend the ends linearly
/// (p[-1] = 2 p[0] - p[1]), so the end tangents are one-sided differences; beyond the last node
/// the curve continues as that tangent line, before the first node it is clamped to the node.
fn catmull_rom(n: usize, u: f64, get: impl Fn(usize) -> f64) -> f64 {
    let last = (n - 1) as f64;
    if u <= 0.0 {
        return get(0);
    }
    if u >= last {
        let (a, b) = (get(n - 2), get(n - 1));
        return b + (u - last) * (b - a);
    }
    let k = (u.floor() as usize).min(n - 2);
    let t = u - k as f64;
    let p1 = get(k);
    let p2 = get(k + 1);
    let p0 = if k == 0 { 2.0 * p1 - p2 } else { get(k - 1) };
    let p3 = if k + 2 >= n {
        2.0 * p2 - p1
    } else {
        get(k + 2)
    };
    catmull_rom_segment(p0, p1, p2, p3, t)
}

/// The uniform Catmull-Rom segment between `p1` and `p2` at `t` in [0, 1] (`p0`, `p3` the
/// neighbours); shared with the profile table, which treats the ends differently.
#[inline]
pub(crate) fn catmull_rom_segment(p0: f64, p1: f64, p2: f64, p3: f64, t: f64) -> f64 {
    let t2 = t * t;
    let t3 = t2 * t;
    0.5 * ((2.0 * p1)
        + (p2 - p0) * t
        + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * t2
        + (3.0 * p1 - p0 - 3.0 * p2 + p3) * t3)
}

/// Cubic Hermite interpolation through the values `get(0..x.len())` at the increasing nodes `x`,
/// at `u`, with three-point tangents (the derivative of the parabola through a node and its
/// neighbours): on uniform nodes this is exactly [`catmull_rom`], ends included (one-sided end
/// tangents, clamped before the first node, the last segment's slope beyond the last).
fn hermite(x: &[f64], u: f64, get: impl Fn(usize) -> f64) -> f64 {
    let n = x.len();
    if u <= x[0] {
        return get(0);
    }
    if u >= x[n - 1] {
        let (a, b) = (get(n - 2), get(n - 1));
        return b + (u - x[n - 1]) * (b - a) / (x[n - 1] - x[n - 2]);
    }
    let k = (x.partition_point(|&xi| xi <= u) - 1).min(n - 2);
    let h = x[k + 1] - x[k];
    let (p1, p2) = (get(k), get(k + 1));
    let slope = (p2 - p1) / h;
    let tangent = |xl: f64, xm: f64, xr: f64, pl: f64, pm: f64, pr: f64| {
        let (hl, hr) = (xm - xl, xr - xm);
        (hr * (pm - pl) / hl + hl * (pr - pm) / hr) / (hl + hr)
    };
    let m1 = if k == 0 {
        slope
    } else {
        tangent(x[k - 1], x[k], x[k + 1], get(k - 1), p1, p2)
    };
    let m2 = if k + 2 >= n {
        slope
    } else {
        tangent(x[k], x[k + 1], x[k + 2], p1, p2, get(k + 2))
    };
    let t = (u - x[k]) / h;
    let (t2, t3) = (t * t, t * t * t);
    (2.0 * t3 - 3.0 * t2 + 1.0) * p1
        + (t3 - 2.0 * t2 + t) * h * m1
        + (-2.0 * t3 + 3.0 * t2) * p2
        + (t3 - t2) * h * m2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hermite_is_catmull_rom_on_uniform_nodes_and_exact_for_quadratics_on_any() {
        let p: Vec<f64> = (0..8).map(|i| ((i as f64) * 0.7).sin()).collect();
        let x: Vec<f64> = (0..8).map(|i| i as f64).collect();
        for k in 0..=90 {
            let u = -0.5 + k as f64 * 0.09;
            let (a, b) = (hermite(&x, u, |i| p[i]), eval_1d(&p, u));
            assert!((a - b).abs() < 1e-12, "u {u}: {a} vs {b}");
        }
        // Three-point tangents are exact for a parabola at interior nodes, so the spline is too
        // (between interior nodes), however uneven the spacing.
        let x = [0.0, 1.0, 2.0, 2.3, 2.5, 2.9, 4.0];
        let q = |u: f64| 0.3 * u * u - u + 2.0;
        for k in 0..=100 {
            let u = 1.0 + k as f64 * 0.019;
            let v = hermite(&x, u, |i| q(x[i]));
            assert!((v - q(u)).abs() < 1e-12, "u {u}: {v} vs {}", q(u));
        }
        // Through every node.
        for (i, &xi) in x.iter().enumerate() {
            assert!((hermite(&x, xi, |m| q(x[m])) - q(x[i])).abs() < 1e-12);
        }
    }

    #[test]
    fn catmull_rom_passes_through_nodes_and_reproduces_cubics_inside() {
        let p: Vec<f64> = (0..8).map(|i| (i as f64).powi(2)).collect();
        for (i, v) in p.iter().enumerate() {
            assert!((eval_1d(&p, i as f64) - v).abs() < 1e-12);
        }
        // Catmull-Rom reproduces quadratics exactly away from the ends.
        assert!((eval_1d(&p, 3.5) - 12.25).abs() < 1e-12);
        // Beyond the last node: the one-sided tangent line.
        assert!((eval_1d(&p, 7.5) - (49.0 + 0.5 * 13.0)).abs() < 1e-12);
    }

    #[test]
    fn grid_nodes() {
        let g = Grid::new(48, 0.99999, 40, 0.05, 1e4).unwrap();
        assert_eq!(g.albedo[0], 0.0);
        assert!((g.albedo[47] - 0.99999).abs() < 1e-12);
        assert!((g.optical_thickness[0].unwrap() - 0.05).abs() < 1e-12);
        assert!((g.optical_thickness[38].unwrap() - 1e4).abs() < 1e-6);
        assert_eq!(g.optical_thickness[39], None);
        for i in 0..48 {
            assert!((g.albedo_coordinate(g.albedo[i]) - i as f64).abs() < 1e-9);
        }
        assert!("device_45_0".parse::<Convention>().unwrap() == Convention::Device45_0);
        assert!("sce".parse::<Convention>().is_err());
    }
}
