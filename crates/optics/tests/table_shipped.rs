//! The shipped reflectance tables (data/tables/reflectance_tables.json): layout and precision as
//! the table format requires, interpolation against independent references (adding-doubling, and fresh Monte
//! Carlo runs between the nodes), monotonicity and inversion.

use std::sync::OnceLock;

use serde::Deserialize;
use tintlab_optics::monte_carlo::{simulate, Settings, Slab, Source};
use tintlab_optics::reflectance_table::{Convention, ReflectanceTables};

fn tables() -> &'static ReflectanceTables {
    static T: OnceLock<ReflectanceTables> = OnceLock::new();
    T.get_or_init(|| {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../data/tables/reflectance_tables.json");
        ReflectanceTables::load(&path).expect("shipped tables load")
    })
}

#[test]
fn layout_metadata_and_precision() {
    let t = tables();
    let g = &t.grid;
    assert!(
        g.n_albedo >= 32 && g.n_tau >= 32,
        "{} x {}",
        g.n_albedo,
        g.n_tau
    );
    assert_eq!(
        g.optical_thickness.last(),
        Some(&None),
        "last column is the semi-infinite slab"
    );
    assert_eq!(
        t.simulator_version,
        tintlab_optics::monte_carlo::SIMULATOR_VERSION
    );
    assert_eq!(t.optics.n_slab, 1.41);
    for c in Convention::ALL {
        let tab = t.table(c);
        let mut worst: f64 = 0.0;
        for i in 0..g.n_albedo {
            for j in 0..g.n_tau {
                let (r, se) = (tab.reflectance[i][j], tab.std_error[i][j]);
                assert!(tab.photons[i][j] > 0);
                // 0.5 % relative, except where the reflectance is so small that the absolute floor
                // of the build (2e-5) applies.
                if se > t.build.absolute_se_floor * 1.0001 {
                    worst = worst.max(se / r);
                    assert!(
                        se <= 0.005 * r,
                        "{c} albedo {} tau {:?}: {r} +- {se}",
                        g.albedo[i],
                        g.optical_thickness[j]
                    );
                }
            }
        }
        eprintln!("{c}: worst relative standard error {worst:.4}");
    }
}

#[test]
fn lookup_reproduces_nodes() {
    let t = tables();
    let g = &t.grid;
    for c in Convention::ALL {
        for i in (0..g.n_albedo).step_by(5) {
            for j in (0..g.n_tau).step_by(3) {
                let tau = g.optical_thickness[j].unwrap_or(f64::INFINITY);
                let v = t.lookup(c, g.albedo[i], tau).unwrap();
                assert!(
                    (v - t.table(c).reflectance[i][j]).abs() < 1e-9 * (1.0 + v),
                    "{c} {i} {j}"
                );
            }
        }
    }
}

#[derive(Deserialize)]
struct Fixture {
    points: Vec<Point>,
}
#[derive(Deserialize)]
struct Point {
    albedo: f64,
    optical_thickness: Option<f64>,
    rd: f64,
}

/// The normal-incidence table, interpolated at the adding-doubling fixture points (most between
/// nodes), against adding-doubling: within 0.3 % absolute or 1 % relative (table noise 0.3 %
/// relative plus interpolation).
#[test]
fn normal_table_matches_adding_doubling_between_nodes() {
    let fx: Fixture = serde_json::from_str(include_str!("fixtures/adding_doubling.json")).unwrap();
    let t = tables();
    let mut worst: f64 = 0.0;
    for p in &fx.points {
        let tau = p.optical_thickness.unwrap_or(f64::INFINITY);
        let v = t
            .lookup(Convention::NormalDiffuseSce, p.albedo, tau)
            .unwrap();
        let tol = 0.003f64.max(0.01 * p.rd);
        worst = worst.max((v - p.rd).abs() / tol);
        assert!(
            (v - p.rd).abs() <= tol,
            "albedo {} tau {tau}: table {v:.5} vs AD {:.5}",
            p.albedo,
            p.rd
        );
    }
    eprintln!("largest |table - AD| / tolerance = {worst:.2}");
}

/// Between nodes, both conventions against fresh simulations: the interpolation error budget is
/// 0.5 % relative on top of 3 standard errors of the check run.
#[test]
fn interpolation_matches_fresh_simulation_between_nodes() {
    let t = tables();
    let g = &t.grid;
    let points = [
        (0.99995, f64::INFINITY),
        (0.9985, 7.3),
        (0.97, 0.33),
        (0.8, 2.7),
        (0.45, 0.07),
        (0.93, 41.0),
        (0.9999, 300.0),
    ];
    for (albedo, tau) in points {
        // Halfway between nodes in both coordinates is the worst case; these points are not on nodes.
        assert!(!g.albedo.iter().any(|a| (a - albedo).abs() < 1e-9));
        for c in Convention::ALL {
            let source = if c == Convention::Device45_0 {
                Source::Device45
            } else {
                Source::NormalPencil
            };
            let r = simulate(
                &Slab::new(albedo, 1.0, tau),
                source,
                &Settings::new(150_000, 77),
            )
            .unwrap();
            let e = if c == Convention::Device45_0 {
                r.device.unwrap().reflectance
            } else {
                r.diffuse_reflectance
            };
            let v = t.lookup(c, albedo, tau).unwrap();
            let tol = 3.0 * e.std_error + 0.005 * e.value;
            eprintln!(
                "{c} albedo {albedo} tau {tau}: table {v:.5} vs MC {:.5} +- {:.5}",
                e.value, e.std_error
            );
            assert!(
                (v - e.value).abs() <= tol,
                "{c} albedo {albedo} tau {tau}: table {v} vs MC {} +- {}",
                e.value,
                e.std_error
            );
        }
    }
}

#[test]
fn monotone_in_albedo_and_inversion_round_trips() {
    let t = tables();
    for c in Convention::ALL {
        for tau in [
            0.02,
            0.05,
            0.1,
            0.5,
            1.0,
            3.3,
            10.0,
            100.0,
            5000.0,
            f64::INFINITY,
        ] {
            let mut prev = -1.0;
            for k in 0..=2000 {
                // Dense in sqrt(1 - a), like the grid.
                let s = 1.0 - k as f64 / 2000.0;
                let a = 1.0 - s * s;
                let v = t.lookup(c, a, tau).unwrap();
                assert!(
                    v >= prev,
                    "{c} tau {tau}: not monotone at albedo {a} ({v} < {prev})"
                );
                prev = v;
                if k % 50 == 25 && v > 1e-3 {
                    let back = t.invert(c, v, tau).unwrap();
                    let v_back = t.lookup(c, back, tau).unwrap();
                    assert!(
                        (v_back - v).abs() < 1e-9,
                        "{c} tau {tau}: invert({v}) = {back} gives {v_back}"
                    );
                    if a < 0.999 {
                        assert!(
                            (back - a).abs() < 1e-6,
                            "{c} tau {tau}: albedo {a} -> {v} -> {back}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn bad_inputs_give_clear_errors() {
    let t = tables();
    let c = Convention::Device45_0;
    assert!(t
        .lookup(c, 1.5, 1.0)
        .unwrap_err()
        .to_string()
        .contains("albedo"));
    assert!(t.lookup(c, f64::NAN, 1.0).is_err());
    assert!(t
        .lookup(c, 0.5, -1.0)
        .unwrap_err()
        .to_string()
        .contains("optical_thickness"));
    assert!(t.lookup(c, 0.5, f64::NAN).is_err());
    let e = t.invert(c, 1.5, f64::INFINITY).unwrap_err().to_string();
    assert!(e.contains("outside"), "{e}");
    // A thin slab cannot reflect 0.5 whatever its albedo.
    assert!(t
        .invert(Convention::NormalDiffuseSce, 0.5, 0.2)
        .unwrap_err()
        .to_string()
        .contains("outside"));
    assert!(t.invert(c, -0.1, 1.0).is_err());
    assert!(t.invert(c, f64::NAN, 1.0).is_err());
    assert_eq!(t.invert(c, 0.0, 1.0).unwrap(), 0.0);
}

/// Thinner than the first node: the unscattered part is exact (bare slab at tau = 0: the beam
/// reflected by the bottom face) and the scattered part vanishes like tau.
#[test]
fn thin_slabs_below_the_first_node() {
    let t = tables();
    for tau in [0.0, 0.01] {
        let r = simulate(
            &Slab::new(0.6, 1.0, tau),
            Source::NormalPencil,
            &Settings::new(400_000, 9),
        )
        .unwrap();
        let v = t.lookup(Convention::NormalDiffuseSce, 0.6, tau).unwrap();
        let e = r.diffuse_reflectance;
        assert!(
            (v - e.value).abs() <= 3.0 * e.std_error + 0.005 * e.value,
            "tau {tau}: table {v} vs MC {e:?}"
        );
    }
    assert_eq!(t.lookup(Convention::Device45_0, 0.6, 0.0).unwrap(), 0.0);
    let thin = t.lookup(Convention::Device45_0, 0.6, 0.001).unwrap();
    assert!(thin > 0.0 && thin < 0.001);
    assert!(t
        .invert(Convention::Device45_0, 0.01, 0.0)
        .unwrap_err()
        .to_string()
        .contains("optical thickness 0"));
}

#[derive(Deserialize)]
struct McFixture {
    points: Vec<McPoint>,
}
#[derive(Deserialize)]
struct McPoint {
    albedo: f64,
    optical_thickness: Option<f64>,
    device_reflectance: f64,
    std_error: f64,
}

/// The device table in its last albedo interval (0.99941-0.99999), where a thick slab turns from
/// the semi-infinite behaviour to the conservative slab's, against fresh 2M-photon runs at 15
/// points between the extra nodes (fixture from `make_last_albedo_interval_mc.py`, 0.065 % SE
/// each): the mean and the mean absolute relative difference within 0.1 %, every point within
/// 0.35 % (the table's extra entries have 0.1 % SE). The same file without its extra nodes is
/// off by 0.35 % in the mean absolute difference: the check can tell.
#[test]
fn device_table_matches_fresh_simulation_in_its_last_albedo_interval() {
    let fx: McFixture =
        serde_json::from_str(include_str!("fixtures/last_albedo_interval_mc.json")).unwrap();
    let t = tables();
    let c = Convention::Device45_0;
    let mut v: serde_json::Value = serde_json::from_str(&t.to_json()).unwrap();
    v["tables"]["device_45_0"]
        .as_object_mut()
        .unwrap()
        .remove("top_refinement")
        .expect("the shipped device table has extra top nodes");
    let unrefined = ReflectanceTables::from_json(&v.to_string()).unwrap();
    let (mut mean, mut mean_abs, mut mean_abs_unrefined, mut worst) = (0.0, 0.0, 0.0, 0.0f64);
    let n = fx.points.len() as f64;
    for p in &fx.points {
        let tau = p.optical_thickness.unwrap_or(f64::INFINITY);
        let rel = t.lookup(c, p.albedo, tau).unwrap() / p.device_reflectance - 1.0;
        let rel_unrefined =
            unrefined.lookup(c, p.albedo, tau).unwrap() / p.device_reflectance - 1.0;
        eprintln!(
            "albedo {} tau {tau}: table {:+.3} % (without the extra nodes {:+.3} %), MC +- {:.3} %",
            p.albedo,
            100.0 * rel,
            100.0 * rel_unrefined,
            100.0 * p.std_error / p.device_reflectance
        );
        mean += rel / n;
        mean_abs += rel.abs() / n;
        mean_abs_unrefined += rel_unrefined.abs() / n;
        worst = worst.max(rel.abs());
    }
    eprintln!(
        "mean {:+.3} %, mean absolute {:.3} % (without the extra nodes {:.3} %), worst {:.3} %",
        100.0 * mean,
        100.0 * mean_abs,
        100.0 * mean_abs_unrefined,
        100.0 * worst
    );
    assert!(mean.abs() <= 0.001, "mean {mean}");
    assert!(mean_abs <= 0.001, "mean absolute {mean_abs}");
    assert!(worst <= 0.0035, "worst {worst}");
    assert!(
        mean_abs_unrefined >= 0.003,
        "without the extra nodes: {mean_abs_unrefined}"
    );
}

/// The copy compiled into the library is the shipped file.
#[test]
fn embedded_copy_is_the_shipped_file() {
    let embedded = tintlab_optics::reflectance_table::shipped().unwrap();
    assert_eq!(embedded, tables());
}
