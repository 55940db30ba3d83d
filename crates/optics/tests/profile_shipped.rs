//! The shipped table's radial profiles against fresh Monte Carlo runs at random
//! off-grid (albedo, optical thickness, radius) points, their integral against the table's own
//! totals, and table x fibre against the simulator's own disk source.
//!
//! The full 50-point check is `#[ignore]`d (a few minutes on two cores):
//! `cargo test -p tintlab-optics --test profile_shipped -- --ignored --nocapture`
//! (the optics crate is optimised in the test profile too).

use std::sync::OnceLock;

use tintlab_optics::fibre::FibreSource;
use tintlab_optics::monte_carlo::{simulate, LogProfileGrid, ProfileGrid, Settings, Slab, Source};
use tintlab_optics::reflectance_table::{Convention, ReflectanceTables};

fn tables() -> &'static ReflectanceTables {
    static T: OnceLock<ReflectanceTables> = OnceLock::new();
    T.get_or_init(|| {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../data/tables/reflectance_tables.json");
        ReflectanceTables::load(&path).expect("shipped tables load")
    })
}

/// SplitMix64: the test's own seeded uniforms in [0, 1).
struct Uniform(u64);
impl Uniform {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[derive(Debug)]
struct Outcome {
    albedo: f64,
    tau: f64,
    r_mfp: f64,
    table: f64,
    table_se: f64,
    fresh: f64,
    fresh_se: f64,
    /// Value of one packet of unit weight in the fresh run's annulus: the run's resolution.
    resolution: f64,
    verdict: &'static str,
}

/// Fresh point estimate of R_opt at r: three adjacent annuli of width 0.04 in ln r centred on r;
/// the middle one's mean, corrected to a point value with the slope seen by the outer two (a
/// 0.4 % correction at a log-log slope of -10, so the slope's own noise hardly matters).
fn fresh_point(albedo: f64, tau: f64, r: f64, photons: u64, seed: u64) -> (f64, f64, f64) {
    let h: f64 = 0.04;
    let mut s = Settings::new(photons, seed);
    s.log_profile = Some(LogProfileGrid {
        n_radii: 3,
        r_min_mm: r * (-h).exp(),
        r_max_mm: r * h.exp(),
    });
    let res = simulate(&Slab::new(albedo, 1.0, tau), Source::NormalPencil, &s).unwrap();
    let p = res.log_profile.unwrap();
    let (lo, mid, hi) = (p.value_per_mm2[0], p.value_per_mm2[1], p.value_per_mm2[2]);
    let slope = if lo > 0.0 && hi > 0.0 {
        (hi / lo).ln() / (2.0 * h)
    } else {
        0.0
    };
    // Area-weighted mean of r^slope over [r e^-h/2, r e^h/2] relative to r^slope.
    let t = slope + 2.0;
    let factor = if (t * h).abs() < 1e-6 {
        h / h.sinh()
    } else {
        2.0 * (0.5 * t * h).sinh() / (t * h.sinh())
    };
    let area = std::f64::consts::PI * (p.edges_mm[2].powi(2) - p.edges_mm[1].powi(2));
    (
        mid / factor,
        p.std_error_per_mm2[1] / factor,
        1.0 / (photons as f64 * area),
    )
}

fn off_grid(points: usize, photons: u64, seed: u64) -> Vec<Outcome> {
    let t = tables();
    let p = t.profiles().expect("the shipped table has profiles");
    let mut u = Uniform(seed);
    let s_lo = (1.0f64 - 0.999).sqrt();
    let s_hi = (1.0f64 - 0.2).sqrt();
    let mut out = Vec::with_capacity(points);
    for k in 0..points {
        // Albedo uniform in sqrt(1 - a) over [0.2, 0.999] (the table's own spacing, so dark
        // and bright slabs both get points), thickness log-uniform over [0.05, 100] or (one
        // in seven) semi-infinite, radius log-uniform over the tabulated [0.01, 50] mfp.
        let s = s_lo + (s_hi - s_lo) * u.next();
        let albedo = 1.0 - s * s;
        let tau = if u.next() < 1.0 / 7.0 {
            f64::INFINITY
        } else {
            (0.05f64.ln() + (100.0f64.ln() - 0.05f64.ln()) * u.next()).exp()
        };
        let r_mfp = (0.01f64.ln() + (50.0f64.ln() - 0.01f64.ln()) * u.next()).exp();
        let slice = p.slice(albedo, tau).unwrap();
        let (table, table_se) = (slice.value_per_mfp2(r_mfp), slice.std_error_per_mfp2(r_mfp));
        let (fresh, fresh_se, resolution) =
            fresh_point(albedo, tau, r_mfp, photons, seed ^ (k as u64 + 1) << 20);
        let diff = (table - fresh).abs();
        let verdict = if diff <= 0.02 * fresh {
            "2 %"
        } else if diff <= 3.0 * table_se.hypot(fresh_se) {
            "3 SE"
        } else if table.max(fresh) <= 3.0 * resolution {
            "below resolution"
        } else {
            "FAIL"
        };
        out.push(Outcome {
            albedo,
            tau,
            r_mfp,
            table,
            table_se,
            fresh,
            fresh_se,
            resolution,
            verdict,
        });
    }
    out
}

fn report(outcomes: &[Outcome]) {
    eprintln!(
        "albedo     tau        r (mfp)    table        +-SE       fresh MC     +-SE       diff %   verdict"
    );
    for o in outcomes {
        eprintln!(
            "{:<10.6} {:<10.4} {:<10.4} {:<12.5e} {:<10.2e} {:<12.5e} {:<10.2e} {:<+8.2} {} (1 packet: {:.1e})",
            o.albedo,
            o.tau,
            o.r_mfp,
            o.table,
            o.table_se,
            o.fresh,
            o.fresh_se,
            100.0 * (o.table / o.fresh - 1.0),
            o.verdict,
            o.resolution
        );
    }
    let count = |v: &str| outcomes.iter().filter(|o| o.verdict == v).count();
    eprintln!(
        "within 2 %: {}, within 3 SE: {}, both below the fresh run's resolution: {}, failed: {}",
        count("2 %"),
        count("3 SE"),
        count("below resolution"),
        count("FAIL")
    );
}

fn assert_all_pass(outcomes: &[Outcome]) {
    report(outcomes);
    let failed: Vec<&Outcome> = outcomes.iter().filter(|o| o.verdict == "FAIL").collect();
    assert!(failed.is_empty(), "{failed:#?}");
}

#[test]
fn off_grid_profiles_match_fresh_monte_carlo_fast_subset() {
    assert_all_pass(&off_grid(10, 400_000, 2026));
}

/// The full check: 50 points (same generator as the fast subset, which is its first 10).
#[test]
#[ignore]
fn off_grid_profiles_match_fresh_monte_carlo_50_points() {
    assert_all_pass(&off_grid(50, 1_000_000, 2026));
}

#[test]
fn profiles_integrate_to_the_tables_totals() {
    // The annuli see 0.0093 .. 53.5 mfp, so their integral never exceeds the table's scattered
    // total (same runs). What they miss is mostly the light escaping within 0.0093 mfp of the
    // entry point (single scattering near the surface goes like 1/r there, so that share is of
    // order 0.01 mfp / (mean depth of the escaping light): a few % for thick dark slabs, up to
    // ~30 % when tau = 0.05), plus, above albedo 0.99, the far field beyond 53 mfp. Checked
    // here: never above the total, and within 6 % of it for tau >= 1 and albedo <= 0.99.
    let t = tables();
    let p = t.profiles().unwrap();
    let g = &t.grid;
    let edges = p.radii().mc_grid().edges_mm();
    let tab = t.table(Convention::NormalDiffuseSce);
    let (mut worst, mut best) = (0.0f64, 1.0f64);
    for i in 1..g.n_albedo {
        for j in 0..g.n_tau {
            let tau = g.optical_thickness[j].unwrap_or(f64::INFINITY);
            let sum: f64 = (0..edges.len() - 1)
                .map(|k| {
                    p.annulus_mean_per_mfp2[i][j][k]
                        * std::f64::consts::PI
                        * (edges[k + 1].powi(2) - edges[k].powi(2))
                })
                .sum();
            let scattered = tab.reflectance[i][j]
                - t.unscattered_reflectance(Convention::NormalDiffuseSce, tau);
            let tol = 1e-4 * scattered + 3.0 * tab.std_error[i][j];
            assert!(sum <= scattered + tol, "{i} {j}: {sum} > {scattered}");
            if g.albedo[i] <= 0.99 && tau >= 1.0 {
                let gap = 1.0 - sum / scattered;
                worst = worst.max(gap);
                best = best.min(gap);
                assert!(
                    gap <= 0.06,
                    "albedo {} tau {tau}: profile integral {sum} vs total {scattered}",
                    g.albedo[i]
                );
            }
        }
    }
    eprintln!("missing share for tau >= 1, albedo <= 0.99: {best:.4} .. {worst:.4}");
}

#[test]
fn table_through_the_fibre_matches_the_disk_source_simulation() {
    // The device's view: the table's pencil profile (scaled to sigma_t = 3 /mm) convolved with a
    // 1 mm disk, against the simulator launching photons uniformly over that disk.
    let p = tables().profiles().unwrap();
    for &(albedo, d_mm) in &[(0.8, 1.2), (0.97, f64::INFINITY)] {
        let sigma_t = 3.0;
        let slab = Slab::new(albedo, sigma_t, d_mm);
        let mut s = Settings::new(300_000, 11);
        s.source_disk_diameter_mm = Some(1.0);
        s.profile = Some(ProfileGrid {
            dr_mm: 0.1,
            r_max_mm: 4.0,
        });
        let mc = simulate(&slab, Source::NormalPencil, &s)
            .unwrap()
            .profile
            .unwrap();
        let bins = [6usize, 8, 10, 15, 20, 30];
        let centres: Vec<f64> = bins.iter().map(|&b| mc.r_mm[b]).collect();
        let slice = p.slice(albedo, sigma_t * d_mm).unwrap();
        let seen = FibreSource::new(1.0, &centres)
            .unwrap()
            .convolve(|r| slice.value_per_mm2(r, sigma_t));
        for (k, &b) in bins.iter().enumerate() {
            let (v, se) = (mc.value_per_mm2[b], mc.std_error_per_mm2[b]);
            // Bin means of width 0.1 mm against point values: < 0.3 % for these fall-offs.
            assert!(
                (seen[k] - v).abs() <= 0.02 * v + 3.0 * se,
                "albedo {albedo} d {d_mm} mm at r {} mm: table x fibre {} vs disk MC {v} +- {se}",
                centres[k],
                seen[k]
            );
        }
    }
}
