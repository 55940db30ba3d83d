//! Filling the tables with the Monte Carlo simulator, and re-checking them.
//!
//! Every cell runs batches of photons until its standard error is below the target (relative to
//! the reflectance, or an absolute floor where the reflectance is near 0). Every cell at optical
//! thickness >= 10 has its own random stream, thinner columns one each ([`Seeding::Cell`]).
//! Older files shared one stream per optical-thickness column ([`Seeding::Column`]:
//! common random numbers, meant to keep each column monotone in albedo); that made a column's
//! error one offset common to all its albedos, which the pigment fit read as a bias of the model
//! (a synthetic dilution database sits at optical thickness 10-17, on three columns). Thick slabs
//! do not need it (their reflectance changes between neighbouring albedo nodes by far more than
//! the 0.05-0.3 % cell noise); thin ones near albedo 1 do, so they keep it.

use rayon::prelude::*;

use super::{
    BuildInfo, Convention, Grid, KeptFromBase, ReflectanceTables, Seeding, Table, TableOptics,
    FORMAT_NAME, FORMAT_VERSION,
};
use crate::error::OpticsError;
use crate::monte_carlo::{mix64, Estimate, Simulation, Slab, Source, SIMULATOR_VERSION};
use crate::profile_table::{LogRadii, ProfileTable};

/// What to build. The defaults are the shipped tables.
#[derive(Debug, Clone, PartialEq)]
pub struct BuildSpec {
    pub n_albedo: usize,
    pub albedo_max: f64,
    /// Optical-thickness nodes, the semi-infinite one included.
    pub n_tau: usize,
    pub tau_min: f64,
    pub tau_max_finite: f64,
    pub n_above: f64,
    pub n_slab: f64,
    pub n_below: f64,
    pub seed: u64,
    pub batch_photons: u64,
    pub min_batches: u64,
    pub max_batches: u64,
    pub target_relative_se: f64,
    pub absolute_se_floor: f64,
    /// Radii of the normal beam's radial profiles tallied in the `normal_diffuse_sce` runs; `None`
    /// builds totals only.
    pub profile_radii: Option<LogRadii>,
    /// Photons every `normal_diffuse_sce` cell runs at least when it tallies profiles. 0 (the
    /// shipped build): the totals' stopping rule alone, which gives bright thick cells as few as
    /// 32k photons (shipped table: median relative SE of the entries within 5 mfp 2-4.5 % per
    /// albedo row). Raising it is expensive exactly there (many scatterings per photon): 2^20
    /// costs well over 10x the build.
    pub profile_min_photons: u64,
    /// A lower standard-error target inside one region of the grid (where fits need the table
    /// most, e.g. the validation targets' cells); `None`: `target_relative_se` everywhere.
    pub fine: Option<FineRegion>,
    /// In a rebuild ([`rebuild_convention`]): copy every cell outside the fine region from the
    /// base file, whatever stopping rule built it (its value, standard error, photon count and,
    /// for the normal beam, its radial profile), and simulate only the fine region. Makes a
    /// region finer without re-running the rest of the grid.
    pub keep_outside_fine: bool,
}

/// A region of the grid built to a lower standard error than the rest. Dark and thin cells are
/// cheap (short photon walks); bright thick ones are expensive, so the region should stop at the
/// optical thicknesses and albedos actually needed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FineRegion {
    /// Albedo nodes in [albedo_min, albedo_max] ...
    pub albedo_min: f64,
    pub albedo_max: f64,
    /// ... and optical-thickness nodes in [tau_min, tau_max] (the semi-infinite node counts as
    /// infinite: inside only when tau_max is infinite).
    pub tau_min: f64,
    pub tau_max: f64,
    /// Relative standard error the region's cells stop at (below `target_relative_se`); the
    /// absolute floor scales down by the same ratio.
    pub target_relative_se: f64,
    /// Photons every normal-beam cell of the region runs at least when it tallies profiles
    /// (besides `BuildSpec::profile_min_photons`): the totals' stopping rule leaves bright thick
    /// cells at 32k photons, a 2-4.5 % standard error per profile entry; 0 = no minimum.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub profile_min_photons: u64,
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

impl FineRegion {
    fn contains(&self, albedo: f64, tau: Option<f64>) -> bool {
        let t = tau.unwrap_or(f64::INFINITY);
        (self.albedo_min..=self.albedo_max).contains(&albedo)
            && t >= self.tau_min
            && t <= self.tau_max
    }

    fn validate(&self, global_se: f64) -> Result<(), OpticsError> {
        let ok = self.albedo_min <= self.albedo_max
            && self.albedo_min >= 0.0
            && self.tau_min <= self.tau_max
            && self.tau_min >= 0.0
            && self.target_relative_se > 0.0
            && self.target_relative_se <= global_se;
        if ok {
            Ok(())
        } else {
            Err(OpticsError::Other(format!(
                "table build: the fine region needs albedo_min <= albedo_max, tau_min <= tau_max (all >= 0) \
                 and a target SE in (0, {global_se}] (got {self:?})"
            )))
        }
    }
}

impl Default for BuildSpec {
    fn default() -> Self {
        Self {
            n_albedo: 48,
            albedo_max: 0.99999,
            n_tau: 40,
            tau_min: 0.05,
            tau_max_finite: 1e4,
            n_above: 1.0,
            n_slab: crate::monte_carlo::DEFAULT_N_SLAB,
            n_below: 1.0,
            seed: 2013,
            batch_photons: 2048,
            min_batches: 16,
            max_batches: 8192,
            target_relative_se: 0.003,
            absolute_se_floor: 2e-5,
            profile_radii: Some(LogRadii::default()),
            profile_min_photons: 0,
            fine: None,
            keep_outside_fine: false,
        }
    }
}

impl BuildSpec {
    pub fn grid(&self) -> Result<Grid, OpticsError> {
        Grid::new(
            self.n_albedo,
            self.albedo_max,
            self.n_tau,
            self.tau_min,
            self.tau_max_finite,
        )
    }

    fn slab(&self, albedo: f64, tau: Option<f64>) -> Slab {
        Slab {
            albedo,
            sigma_t_per_mm: 1.0,
            thickness_mm: tau.unwrap_or(f64::INFINITY),
            n_above: self.n_above,
            n_slab: self.n_slab,
            n_below: self.n_below,
        }
    }
}

fn source_of(c: Convention) -> Source {
    match c {
        Convention::Device45_0 => Source::Device45,
        Convention::NormalDiffuseSce => Source::NormalPencil,
    }
}

fn estimate_of(c: Convention, r: &crate::monte_carlo::McResult) -> Estimate {
    match c {
        Convention::Device45_0 => r.device.as_ref().expect("device source").reflectance,
        Convention::NormalDiffuseSce => r.diffuse_reflectance,
    }
}

/// The random stream of cell (i, j) under [`Seeding::Cell`]: one per column below
/// [`SHARED_STREAM_BELOW_TAU`] (the same as [`Seeding::Column`]'s), one per cell above.
fn cell_seed(seed: u64, c: Convention, i: usize, j: usize, tau: Option<f64>) -> u64 {
    let tag = match c {
        Convention::Device45_0 => 1u64,
        Convention::NormalDiffuseSce => 2u64,
    };
    if tau.is_some_and(|t| t < super::SHARED_STREAM_BELOW_TAU) {
        mix64(seed ^ mix64(tag << 32 | j as u64))
    } else {
        mix64(seed ^ mix64(tag << 48 | (i as u64) << 24 | j as u64))
    }
}

struct Cell {
    value: f64,
    std_error: f64,
    photons: u64,
    /// Annulus means and standard errors of the radial profile (normal source, if asked).
    profile: Option<(Vec<f64>, Vec<f64>)>,
}

fn simulate_cell(
    spec: &BuildSpec,
    c: Convention,
    slab: Slab,
    tau: Option<f64>,
    seed: u64,
) -> Result<Cell, OpticsError> {
    let (rel_goal, floor, profile_min_photons) = match spec.fine {
        Some(f) if f.contains(slab.albedo, tau) => (
            f.target_relative_se,
            spec.absolute_se_floor * f.target_relative_se / spec.target_relative_se,
            spec.profile_min_photons.max(f.profile_min_photons),
        ),
        _ => (
            spec.target_relative_se,
            spec.absolute_se_floor,
            spec.profile_min_photons,
        ),
    };
    let mut sim = Simulation::new(slab, source_of(c), None, None)?;
    let mut min_batches = spec.min_batches.max(2);
    if let (Convention::NormalDiffuseSce, Some(radii)) = (c, spec.profile_radii) {
        sim = sim.with_log_profile(radii.mc_grid())?;
        min_batches = min_batches
            .max(profile_min_photons.div_ceil(spec.batch_photons))
            .min(spec.max_batches);
    }
    let mut tallies = Vec::new();
    let mut target_batches = min_batches;
    loop {
        while (tallies.len() as u64) < target_batches {
            let b = tallies.len() as u64;
            tallies.push(sim.batch(seed, b * spec.batch_photons, spec.batch_photons));
        }
        let summary = sim.summarize(&tallies, seed);
        let e = estimate_of(c, &summary);
        let goal = (rel_goal * e.value).max(floor);
        let have = tallies.len() as u64;
        if e.std_error <= goal || have >= spec.max_batches {
            return Ok(Cell {
                value: e.value,
                std_error: e.std_error,
                photons: have * spec.batch_photons,
                profile: summary
                    .log_profile
                    .map(|p| (p.value_per_mm2, p.std_error_per_mm2)),
            });
        }
        // Predict the batches that reach the goal (error ~ 1/sqrt(n)), with a margin, and grow at
        // most fourfold per round since the error estimate itself is noisy.
        let ratio = e.std_error / goal;
        let predicted = (have as f64 * ratio * ratio * 1.1).ceil() as u64;
        target_batches = predicted.clamp(have + 2, 4 * have).min(spec.max_batches);
    }
}

/// Cell (i, j) of `base`'s `c` table, with its radial profile when the rebuild tallies them.
fn copied_cell(
    base: &ReflectanceTables,
    c: Convention,
    i: usize,
    j: usize,
    profiled: bool,
) -> Cell {
    let t = base.table(c);
    Cell {
        value: t.reflectance[i][j],
        std_error: t.std_error[i][j],
        photons: t.photons[i][j],
        profile: base.profiles.as_ref().filter(|_| profiled).map(|p| {
            (
                p.annulus_mean_per_mfp2[i][j].clone(),
                p.std_error_per_mfp2[i][j].clone(),
            )
        }),
    }
}

/// Simulate every cell of both conventions in parallel. `progress(done, total)` is called as
/// cells finish (from worker threads).
pub fn build(
    spec: &BuildSpec,
    created: Option<String>,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<ReflectanceTables, OpticsError> {
    build_conventions(spec, &Convention::ALL, None, created, progress)
}

/// Rebuild only `convention` by Monte Carlo and keep the other convention and the radial
/// profiles of `base` (which must have the same grid and indices of refraction), e.g. a
/// device_45_0 table with a finer standard error where fits need it, without re-simulating the
/// expensive normal-beam profiles. `progress(done, total)` counts the rebuilt cells.
pub fn rebuild_convention(
    base: &ReflectanceTables,
    convention: Convention,
    spec: &BuildSpec,
    created: Option<String>,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<ReflectanceTables, OpticsError> {
    base.validate()?;
    let grid = spec.grid()?;
    let o = base.optics;
    let same_grid = grid.n_albedo == base.grid.n_albedo
        && grid.n_tau == base.grid.n_tau
        && (grid.s_min - base.grid.s_min).abs() <= 1e-12 * base.grid.s_min
        && (grid.ln_tau_min - base.grid.ln_tau_min).abs() <= 1e-12
        && (grid.ln_tau_step - base.grid.ln_tau_step).abs() <= 1e-12;
    if !same_grid {
        return Err(OpticsError::Other(
            "table rebuild: the build spec's grid differs from the base file's; use the base's \
             --albedo-nodes, --tau-nodes and --albedo-max"
                .into(),
        ));
    }
    if (o.n_above, o.n_slab, o.n_below) != (spec.n_above, spec.n_slab, spec.n_below) {
        return Err(OpticsError::Other(format!(
            "table rebuild: the base file was simulated with indices {} / {} / {}, the spec has {} / {} / {}",
            o.n_above, o.n_slab, o.n_below, spec.n_above, spec.n_slab, spec.n_below
        )));
    }
    build_conventions(spec, &[convention], Some(base), created, progress)
}

fn build_conventions(
    spec: &BuildSpec,
    conventions: &[Convention],
    base: Option<&ReflectanceTables>,
    created: Option<String>,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<ReflectanceTables, OpticsError> {
    let grid = spec.grid()?;
    if let Some(f) = &spec.fine {
        f.validate(spec.target_relative_se)?;
    }
    if spec.batch_photons == 0 || spec.min_batches == 0 || spec.max_batches < spec.min_batches {
        return Err(OpticsError::Other(
            "table build: batch_photons and min_batches must be > 0, max_batches >= min_batches"
                .into(),
        ));
    }
    if !(spec.target_relative_se > 0.0 && spec.absolute_se_floor >= 0.0) {
        return Err(OpticsError::Other(
            "table build: the target standard error must be > 0".into(),
        ));
    }
    spec.slab(0.5, Some(1.0)).validate()?;
    if let Some(r) = &spec.profile_radii {
        r.validate()?;
    }
    if spec.keep_outside_fine {
        let Some(b) = base else {
            return Err(OpticsError::Other(
                "table build: keeping the cells outside the fine region needs a base file (a rebuild)".into(),
            ));
        };
        if spec.fine.is_none() {
            return Err(OpticsError::Other(
                "table build: keeping the cells outside the fine region needs a fine region".into(),
            ));
        }
        let profiled =
            conventions.contains(&Convention::NormalDiffuseSce) && spec.profile_radii.is_some();
        if profiled && b.profiles.as_ref().map(|p| p.radii) != spec.profile_radii {
            return Err(OpticsError::Other(
                "table build: the base file's radial profiles are missing or on other radii; rebuild the whole convention"
                    .into(),
            ));
        }
    }
    let started = std::time::Instant::now();
    // Expensive cells (thick, high albedo) first, so the parallel tail is short.
    let mut cells: Vec<(Convention, usize, usize)> = conventions
        .iter()
        .flat_map(|&c| {
            (0..grid.n_albedo).flat_map(move |i| (0..grid.n_tau).map(move |j| (c, i, j)))
        })
        .collect();
    cells.sort_by_key(|&(_, i, j)| std::cmp::Reverse(i * grid.n_tau + j));
    let total = cells.len();
    // A cell outside the fine region of a rebuild whose base was built by this simulator with the
    // same seed and stopping rule would come out bit for bit the same (the run is deterministic):
    // copy it instead of re-simulating (the expensive bright thick cells are mostly outside).
    let reusable = base.filter(|b| {
        let o = &b.build;
        b.simulator_version == SIMULATOR_VERSION
            && o.seeding == Seeding::Cell
            && o.fine.is_none()
            && o.seed == spec.seed
            && o.batch_photons == spec.batch_photons
            && o.min_batches == spec.min_batches
            && o.max_batches == spec.max_batches
            && o.target_relative_se == spec.target_relative_se
            && o.absolute_se_floor == spec.absolute_se_floor
    });
    let reused = std::sync::atomic::AtomicUsize::new(0);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<Result<Cell, OpticsError>> = cells
        .par_iter()
        .with_max_len(1)
        .map(|&(c, i, j)| {
            let slab = spec.slab(grid.albedo_at(i), grid.tau_at(j));
            let in_fine = spec
                .fine
                .is_some_and(|f| f.contains(slab.albedo, grid.tau_at(j)));
            let profiled = c == Convention::NormalDiffuseSce && spec.profile_radii.is_some();
            // Copied from the base: every cell outside the fine region when asked to keep them,
            // else those a re-simulation would reproduce bit for bit (never a profiled one then).
            let copy_from = match (base, reusable) {
                (Some(b), _) if spec.keep_outside_fine && !in_fine => Some(b),
                (_, Some(b)) if !in_fine && !profiled => Some(b),
                _ => None,
            };
            let r = match copy_from {
                Some(b) => {
                    reused.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    Ok(copied_cell(b, c, i, j, profiled))
                }
                None => simulate_cell(
                    spec,
                    c,
                    slab,
                    grid.tau_at(j),
                    cell_seed(spec.seed, c, i, j, grid.tau_at(j)),
                ),
            };
            progress(
                done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                total,
            );
            r
        })
        .collect();
    let mut tables = std::collections::BTreeMap::new();
    for c in conventions.iter().copied() {
        tables.insert(
            c,
            Table {
                description: c.description().to_string(),
                reflectance: vec![vec![0.0; grid.n_tau]; grid.n_albedo],
                std_error: vec![vec![0.0; grid.n_tau]; grid.n_albedo],
                photons: vec![vec![0; grid.n_tau]; grid.n_albedo],
                top_refinement: None,
            },
        );
    }
    let n_r = spec.profile_radii.map(|r| r.n_radii).unwrap_or(0);
    let mut profile_mean = vec![vec![vec![0.0; n_r]; grid.n_tau]; grid.n_albedo];
    let mut profile_se = profile_mean.clone();
    // A rebuilt convention keeps the base's extra top nodes: they are independent runs of the
    // same slabs, simulated to their own standard error.
    if let Some(b) = base {
        for c in conventions {
            if let Some(t) = tables.get_mut(c) {
                t.top_refinement = b.table(*c).top_refinement.clone();
            }
        }
    }
    for (&(c, i, j), r) in cells.iter().zip(results) {
        let cell = r?;
        if let Some((mean, se)) = cell.profile {
            profile_mean[i][j] = mean;
            profile_se[i][j] = se;
        }
        let t = tables.get_mut(&c).expect("both conventions");
        t.reflectance[i][j] = cell.value;
        t.std_error[i][j] = cell.std_error;
        t.photons[i][j] = cell.photons;
    }
    let simulated_profiles =
        spec.profile_radii.is_some() && conventions.contains(&Convention::NormalDiffuseSce);
    let profiles = match (simulated_profiles, base) {
        (true, _) => spec
            .profile_radii
            .map(|radii| ProfileTable::from_cells(radii, profile_mean, profile_se)),
        (false, Some(b)) => b.profiles.clone(),
        (false, None) => None,
    };
    let mut kept = Vec::new();
    if let Some(b) = base {
        for c in Convention::ALL {
            if !conventions.contains(&c) {
                tables.insert(c, b.table(c).clone());
                kept.push(c);
            }
        }
    }
    let kept_from_base = base.map(|b| KeptFromBase {
        conventions: kept,
        outside_fine: spec.keep_outside_fine,
        reused_cells: reused.into_inner(),
        profiles: !simulated_profiles && b.profiles.is_some(),
        base_build: Box::new(b.build.clone()),
    });
    let t = ReflectanceTables {
        format: FORMAT_NAME.to_string(),
        format_version: FORMAT_VERSION,
        simulator_version: SIMULATOR_VERSION,
        crate_version: env!("CARGO_PKG_VERSION").to_string(),
        optics: TableOptics {
            n_above: spec.n_above,
            n_slab: spec.n_slab,
            n_below: spec.n_below,
        },
        grid,
        build: BuildInfo {
            kept_from_base,
            ..record_of(spec, started, created)
        },
        tables,
        profiles,
        scaled_cache: Default::default(),
    };
    t.validate()?;
    Ok(t)
}

/// Extra albedo nodes for one convention of a table file ([`super::TopRefinement`]).
#[derive(Debug, Clone, PartialEq)]
pub struct TopSpec {
    /// The last albedo interval is split into this many parts, uniform in sqrt(1 - albedo)
    /// (`sub_intervals - 1` extra nodes).
    pub sub_intervals: usize,
    /// The optical-thickness columns refined: every node in [tau_min, tau_max] (the semi-infinite
    /// one when tau_max is infinite). tau_min >= [`super::SHARED_STREAM_BELOW_TAU`].
    pub tau_min: f64,
    pub tau_max: f64,
    /// Relative standard error the extra cells stop at.
    pub target_relative_se: f64,
    /// Seed, batches and absolute floor of the runs (the grid and indices come from the base).
    pub seed: u64,
    pub batch_photons: u64,
    pub min_batches: u64,
    pub max_batches: u64,
    pub absolute_se_floor: f64,
}

impl Default for TopSpec {
    /// The shipped file's refinement.
    fn default() -> Self {
        let b = BuildSpec::default();
        Self {
            sub_intervals: 4,
            tau_min: 10.0,
            tau_max: 300.0,
            target_relative_se: 0.001,
            seed: b.seed,
            batch_photons: b.batch_photons,
            min_batches: b.min_batches,
            max_batches: b.max_batches,
            absolute_se_floor: b.absolute_se_floor,
        }
    }
}

/// Add extra albedo nodes inside the last albedo interval of `base`'s `convention` table, for
/// the columns `spec` names, by Monte Carlo; everything else is copied from `base` (an existing
/// refinement of that convention is replaced). `progress(done, total)` counts the new cells.
pub fn refine_top(
    base: &ReflectanceTables,
    convention: Convention,
    spec: &TopSpec,
    created: Option<String>,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<ReflectanceTables, OpticsError> {
    base.validate()?;
    let g = &base.grid;
    if !(2..=64).contains(&spec.sub_intervals) {
        return Err(OpticsError::Other(format!(
            "table refinement: split the last albedo interval into 2 to 64 parts (got {})",
            spec.sub_intervals
        )));
    }
    if !(spec.tau_min >= super::SHARED_STREAM_BELOW_TAU && spec.tau_max >= spec.tau_min) {
        return Err(OpticsError::Other(format!(
            "table refinement: refine optical thickness {} .. {} only from {} up (thinner columns share one random \
             stream over their albedos, and their reflectance has no knee near albedo 1), with tau_max >= tau_min",
            spec.tau_min,
            spec.tau_max,
            super::SHARED_STREAM_BELOW_TAU
        )));
    }
    if !(spec.target_relative_se > 0.0 && spec.absolute_se_floor >= 0.0)
        || spec.batch_photons == 0
        || spec.min_batches == 0
        || spec.max_batches < spec.min_batches
    {
        return Err(OpticsError::Other(
            "table refinement: the target standard error must be > 0, batch_photons and min_batches > 0, \
             max_batches >= min_batches"
                .into(),
        ));
    }
    let columns: Vec<usize> = (0..g.n_tau)
        .filter(|&j| {
            let t = g.tau_at(j).unwrap_or(f64::INFINITY);
            t >= spec.tau_min && t <= spec.tau_max
        })
        .collect();
    let (Some(&first_column), Some(&last_column)) = (columns.first(), columns.last()) else {
        return Err(OpticsError::Other(format!(
            "table refinement: no optical-thickness node lies in {} .. {}",
            spec.tau_min, spec.tau_max
        )));
    };
    let n = g.n_albedo;
    let (s_lo, s_hi) = (
        (1.0 - g.albedo[n - 2]).sqrt(),
        (1.0 - g.albedo[n - 1]).sqrt(),
    );
    let albedo: Vec<f64> = (1..spec.sub_intervals)
        .map(|k| {
            let s = s_lo + (s_hi - s_lo) * k as f64 / spec.sub_intervals as f64;
            1.0 - s * s
        })
        .collect();
    let cell_spec = BuildSpec {
        n_above: base.optics.n_above,
        n_slab: base.optics.n_slab,
        n_below: base.optics.n_below,
        seed: spec.seed,
        batch_photons: spec.batch_photons,
        min_batches: spec.min_batches,
        max_batches: spec.max_batches,
        target_relative_se: spec.target_relative_se,
        absolute_se_floor: spec.absolute_se_floor,
        profile_radii: None,
        fine: None,
        ..BuildSpec::default()
    };
    cell_spec.slab(0.5, Some(1.0)).validate()?;
    let started = std::time::Instant::now();
    let mut cells: Vec<(usize, usize)> = (0..albedo.len())
        .flat_map(|k| (first_column..=last_column).map(move |j| (k, j)))
        .collect();
    // Thick columns (the expensive ones) first, so the parallel tail is short.
    cells.sort_by_key(|&(k, j)| std::cmp::Reverse(j * albedo.len() + k));
    let total = cells.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<Result<Cell, OpticsError>> = cells
        .par_iter()
        .with_max_len(1)
        .map(|&(k, j)| {
            let tau = g.tau_at(j);
            // Albedo index n + k: a stream no grid cell uses (every refined column is thick
            // enough to have a stream per cell).
            let seed = cell_seed(spec.seed, convention, n + k, j, tau);
            let r = simulate_cell(
                &cell_spec,
                convention,
                cell_spec.slab(albedo[k], tau),
                tau,
                seed,
            );
            progress(
                done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                total,
            );
            r
        })
        .collect();
    let n_columns = last_column + 1 - first_column;
    let mut reflectance = vec![vec![0.0; n_columns]; albedo.len()];
    let mut std_error = reflectance.clone();
    let mut photons = vec![vec![0u64; n_columns]; albedo.len()];
    for (&(k, j), r) in cells.iter().zip(results) {
        let cell = r?;
        reflectance[k][j - first_column] = cell.value;
        std_error[k][j - first_column] = cell.std_error;
        photons[k][j - first_column] = cell.photons;
    }
    let mut out = base.clone();
    out.scaled_cache = Default::default();
    out.simulator_version = SIMULATOR_VERSION;
    out.crate_version = env!("CARGO_PKG_VERSION").to_string();
    let record = record_of(&cell_spec, started, created);
    out.tables
        .get_mut(&convention)
        .expect("a validated file has both conventions")
        .top_refinement = Some(super::TopRefinement {
        albedo,
        first_column,
        n_columns,
        reflectance,
        std_error,
        photons,
        build: Box::new(record),
    });
    out.validate()?;
    Ok(out)
}

/// The build record of a run of `spec` that started at `started` (no base file).
fn record_of(spec: &BuildSpec, started: std::time::Instant, created: Option<String>) -> BuildInfo {
    BuildInfo {
        seed: spec.seed,
        batch_photons: spec.batch_photons,
        min_batches: spec.min_batches,
        max_batches: spec.max_batches,
        target_relative_se: spec.target_relative_se,
        absolute_se_floor: spec.absolute_se_floor,
        threads: rayon::current_num_threads(),
        seconds: started.elapsed().as_secs_f64(),
        created,
        fine: spec.fine,
        kept_from_base: None,
        seeding: Seeding::Cell,
    }
}

/// One re-simulated table entry.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CheckSample {
    pub convention: Convention,
    pub albedo: f64,
    /// `None` = semi-infinite.
    pub optical_thickness: Option<f64>,
    pub stored: f64,
    pub stored_std_error: f64,
    pub simulated: f64,
    pub simulated_std_error: f64,
    /// (simulated - stored) / sqrt(se_stored^2 + se_simulated^2).
    pub deviation_se: f64,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CheckReport {
    pub samples: Vec<CheckSample>,
    /// Largest |deviation| in combined standard errors, and the sample it came from.
    pub max_abs_deviation_se: f64,
    pub worst: Option<usize>,
}

/// Re-simulate `samples` entries chosen at random (from `seed`) with independent random streams
/// and as many photons as the stored entry used, and compare.
pub fn check(
    tables: &ReflectanceTables,
    samples: usize,
    seed: u64,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<CheckReport, OpticsError> {
    if samples == 0 {
        return Err(OpticsError::Other(
            "check at least one table entry (--samples >= 1)".into(),
        ));
    }
    let g = &tables.grid;
    let o = tables.optics;
    let picks: Vec<(Convention, usize, usize)> = (0..samples as u64)
        .map(|k| {
            let h = mix64(seed ^ mix64(k + 1));
            let c = Convention::ALL[(h & 1) as usize];
            let i = ((h >> 1) % g.n_albedo as u64) as usize;
            let j = ((h >> 20) % g.n_tau as u64) as usize;
            (c, i, j)
        })
        .collect();
    let mut out = Vec::with_capacity(samples);
    for (k, &(c, i, j)) in picks.iter().enumerate() {
        let t = tables.table(c);
        let slab = Slab {
            albedo: g.albedo_at(i),
            sigma_t_per_mm: 1.0,
            thickness_mm: g.tau_at(j).unwrap_or(f64::INFINITY),
            n_above: o.n_above,
            n_slab: o.n_slab,
            n_below: o.n_below,
        };
        let photons = t.photons[i][j].max(1);
        // A stream the build never used: different seed mixing than cell_seed.
        let run_seed = mix64(seed.wrapping_add(0x5eed_c4ec) ^ mix64((k as u64) << 8 | 0xc4));
        let r = Simulation::new(slab, source_of(c), None, None)?.run(photons, run_seed)?;
        let e = estimate_of(c, &r);
        let (stored, stored_se) = (t.reflectance[i][j], t.std_error[i][j]);
        let se = stored_se.hypot(e.std_error);
        let deviation_se = if se > 0.0 {
            (e.value - stored) / se
        } else if e.value == stored {
            0.0
        } else {
            f64::INFINITY
        };
        out.push(CheckSample {
            convention: c,
            albedo: g.albedo_at(i),
            optical_thickness: g.tau_at(j),
            stored,
            stored_std_error: stored_se,
            simulated: e.value,
            simulated_std_error: e.std_error,
            deviation_se,
        });
        progress(k + 1, samples);
    }
    let worst = out
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.deviation_se.abs().total_cmp(&b.1.deviation_se.abs()))
        .map(|(k, _)| k);
    let max_abs_deviation_se = worst.map(|k| out[k].deviation_se.abs()).unwrap_or(0.0);
    Ok(CheckReport {
        samples: out,
        max_abs_deviation_se,
        worst,
    })
}

#[cfg(test)]
mod seeding_tests {
    use super::*;

    #[test]
    fn thin_columns_share_a_stream_thick_cells_have_their_own() {
        let c = Convention::Device45_0;
        // Below optical thickness 10: every albedo of the column gets the same stream.
        assert_eq!(
            cell_seed(7, c, 3, 5, Some(2.0)),
            cell_seed(7, c, 40, 5, Some(2.0))
        );
        // From 10 on, and at the semi-infinite node, each cell its own.
        assert_ne!(
            cell_seed(7, c, 3, 20, Some(30.0)),
            cell_seed(7, c, 4, 20, Some(30.0))
        );
        assert_ne!(cell_seed(7, c, 3, 39, None), cell_seed(7, c, 4, 39, None));
        // The conventions never share a stream.
        let n = Convention::NormalDiffuseSce;
        assert_ne!(
            cell_seed(7, c, 3, 5, Some(2.0)),
            cell_seed(7, n, 3, 5, Some(2.0))
        );
        assert_ne!(
            cell_seed(7, c, 3, 20, Some(30.0)),
            cell_seed(7, n, 3, 20, Some(30.0))
        );
    }
}
