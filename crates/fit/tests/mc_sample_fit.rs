//! The single-sample fit (paper section 6.2) with both profile models, each in its own world
//! (the measurement made by the same forward model through the device's 1 mm fibre, then the
//! measure crate's automatic fit range): every case of a grid over albedo 0.6-0.9999, sigma_t
//! 0.2-5 /mm and thickness 1.5 mm to semi-infinite must give back its parameters (noise-free
//! within 0.1 %; with the synthetic device's noise within the tolerances stated there).
//!
//! Also the cause of a former stall on bright semi-infinite samples, checked directly: eq. 7's distance along sigma_t at
//! the true albedo has a single minimum (the Monte Carlo table's node-to-node noise once made a
//! local minimum at every alignment of its wiggles with the measured radii).
//!
//! The default grid has 180 cases per model (a few seconds); a finer one, 1008 per model:
//! `cargo test -p tintlab-fit --release --test mc_sample_fit -- --ignored --nocapture`

use std::sync::OnceLock;

use tintlab_fit::distance::BandTarget;
use tintlab_fit::forward::{model_for, workspace_data_dir, ForwardModel, ProfileModel, SlabBand};
use tintlab_fit::sample_fit::{fit_band, BandFit};
use tintlab_fit::synth::{measure_by_model, MeasureSpec};
use tintlab_model::Band;

fn model(which: ProfileModel) -> &'static dyn ForwardModel {
    static QD: OnceLock<Box<dyn ForwardModel>> = OnceLock::new();
    static MC: OnceLock<Box<dyn ForwardModel>> = OnceLock::new();
    let cell = match which {
        ProfileModel::Qd => &QD,
        ProfileModel::Mc => &MC,
    };
    cell.get_or_init(|| model_for(which, Some(1.0), &workspace_data_dir()).unwrap())
        .as_ref()
}

const MODELS: [ProfileModel; 2] = [ProfileModel::Qd, ProfileModel::Mc];

fn quiet() -> MeasureSpec {
    MeasureSpec {
        reflectance_noise_rel: 0.0,
        profile_noise_rel: 0.0,
        ..MeasureSpec::default()
    }
}

struct Case {
    fit: BandFit,
    /// Relative errors of 1 - albedo and of sigma_t.
    err_absorption: f64,
    err_sigma_t: f64,
}

fn fit_case(which: ProfileModel, slab: SlabBand, spec: &MeasureSpec) -> Case {
    let m = model(which);
    let meas = measure_by_model("grid", &[slab; 5], m, spec).unwrap();
    let band = meas.band(Band::Green);
    let fit = fit_band(
        m,
        band,
        meas.reflectance_convention,
        meas.thickness_mm,
        meas.eta,
        tintlab_fit::distance::ReflectanceWeighting::default(),
    )
    .unwrap_or_else(|e| panic!("{which}: {slab:?}: {e}"));
    Case {
        err_absorption: (1.0 - fit.albedo) / (1.0 - slab.albedo) - 1.0,
        err_sigma_t: fit.sigma_t_per_mm / slab.sigma_t_per_mm - 1.0,
        fit,
    }
}

fn grid(albedo: &[f64], sigma_t: &[f64], thickness: &[Option<f64>]) -> Vec<SlabBand> {
    let mut out = Vec::new();
    for &a in albedo {
        for &s in sigma_t {
            for &d in thickness {
                out.push(SlabBand {
                    albedo: a,
                    sigma_t_per_mm: s,
                    thickness_mm: d,
                    eta: 1.41,
                });
            }
        }
    }
    out
}

/// Tolerances: 1 - albedo within `absorption_rel` relative or the albedo within `albedo_abs`
/// absolute, sigma_t within `sigma_t_rel` relative.
struct Tolerance {
    absorption_rel: f64,
    albedo_abs: f64,
    sigma_t_rel: f64,
}

/// Fit every slab with both models; print one line per case; return the failures.
fn run(slabs: &[SlabBand], spec: &MeasureSpec, tol: &Tolerance) -> Vec<String> {
    let mut failures = Vec::new();
    for which in MODELS {
        let mut worst: (f64, f64) = (0.0, 0.0);
        for &slab in slabs {
            let c = fit_case(which, slab, spec);
            worst = (
                worst.0.max(c.err_absorption.abs()),
                worst.1.max(c.err_sigma_t.abs()),
            );
            let line = format!(
                "{which}: a' {:<7} sigma_t {:<4} /mm d {:>9}: 1-a' {:+.2e}, sigma_t {:+.2e}, \
                 residual {:.1e}, {} evaluations",
                slab.albedo,
                slab.sigma_t_per_mm,
                slab.thickness_mm
                    .map_or("semi-inf".to_string(), |d| format!("{d} mm")),
                c.err_absorption,
                c.err_sigma_t,
                c.fit.residual,
                c.fit.evaluations
            );
            let albedo_ok = c.err_absorption.abs() <= tol.absorption_rel
                || (c.fit.albedo - slab.albedo).abs() <= tol.albedo_abs;
            if !albedo_ok || c.err_sigma_t.abs() > tol.sigma_t_rel {
                failures.push(line.clone());
            }
            println!("{line}");
        }
        println!(
            "{which}: worst relative error 1-a' {:.2e}, sigma_t {:.2e} over {} cases",
            worst.0,
            worst.1,
            slabs.len()
        );
    }
    failures
}

#[test]
fn both_models_recover_their_own_parameters_on_a_grid() {
    let slabs = grid(
        &[0.6, 0.7, 0.8, 0.9, 0.97, 0.99, 0.995, 0.999, 0.9999],
        &[0.2, 0.5, 1.0, 2.0, 5.0],
        &[Some(1.5), Some(3.0), Some(10.0), None],
    );
    let failures = run(&slabs, &quiet(), &EXACT);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Noise-free: 0.1 % on sigma_t and on 1 - a' (or 1e-6 on a', where a thin slab of a' 0.9999
/// makes eq. 7 nearly flat in 1 - a' and LM's tolerances stop it within 0.6 %): only LM's
/// tolerances and the interpolation are left.
const EXACT: Tolerance = Tolerance {
    absorption_rel: 1e-3,
    albedo_abs: 1e-6,
    sigma_t_rel: 1e-3,
};

#[test]
fn both_models_recover_their_own_parameters_with_device_noise() {
    // The synthetic device's noise (0.1 % on rho, 1 % per profile value, fixed seed): sigma_t
    // within 2 %, 1 - a' within 5 %, except that a 3 mm slab of a' 0.9999 absorbs too little
    // for 0.1 % reflectance noise to pin 1 - a' (both models land within 2e-4 in albedo there,
    // 1 - a' off by up to 150 %).
    let slabs = grid(&[0.8, 0.995, 0.9999], &[0.5, 2.0], &[Some(3.0), None]);
    let tol = Tolerance {
        absorption_rel: 0.05,
        albedo_abs: 2e-4,
        sigma_t_rel: 0.02,
    };
    let failures = run(&slabs, &MeasureSpec::default(), &tol);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
#[ignore]
fn both_models_recover_their_own_parameters_on_a_fine_grid() {
    let slabs = grid(
        &[
            0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9, 0.93, 0.96, 0.98, 0.99, 0.995, 0.998, 0.999,
            0.9995, 0.9999,
        ],
        &[0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0, 5.0],
        &[
            Some(1.5),
            Some(2.0),
            Some(3.0),
            Some(5.0),
            Some(10.0),
            Some(30.0),
            None,
        ],
    );
    let failures = run(&slabs, &quiet(), &EXACT);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn the_distance_has_a_single_minimum_along_sigma_t() {
    // The case that once stalled (a' 0.995, sigma_t 1 /mm, semi-infinite), and a bright thick and
    // a dark thin slab: at the true albedo, eq. 7's distance falls monotonically towards the
    // true sigma_t from both sides over a factor 2 either way (41 points).
    for which in MODELS {
        let m = model(which);
        for (a, s, d) in [
            (0.995, 1.0, None),
            (0.999, 2.0, Some(20.0)),
            (0.8, 1.5, Some(2.0)),
        ] {
            let slab = SlabBand {
                albedo: a,
                sigma_t_per_mm: s,
                thickness_mm: d,
                eta: 1.41,
            };
            let meas = measure_by_model("t", &[slab; 5], m, &quiet()).unwrap();
            let target = BandTarget::from_band(
                meas.band(Band::Green),
                meas.reflectance_convention,
                tintlab_fit::distance::ReflectanceWeighting::default(),
            )
            .unwrap();
            let f: Vec<(f64, f64)> = (-20..=20)
                .map(|i| {
                    let st = s * 2f64.powf(i as f64 / 20.0);
                    let slab = SlabBand {
                        sigma_t_per_mm: st,
                        ..slab
                    };
                    (st, target.distance_of(m, &slab).unwrap().total())
                })
                .collect();
            for k in 0..20 {
                assert!(
                    f[k].1 > f[k + 1].1 && f[40 - k].1 > f[39 - k].1,
                    "{which} ({a}, {s}, {d:?}): distance not monotone towards the truth near \
                     sigma_t {:.3} / {:.3}: {:?}",
                    f[k].0,
                    f[40 - k].0,
                    f
                );
            }
        }
    }
}

/// The demo lab's dilution database (31 Monte Carlo samples through the 1 mm fibre, 20-27 mm
/// thick, with device noise; its ground-truth pigment set gives every band's true slab).
fn demo_database() -> tintlab_fit::database::Database {
    use std::io::Read;
    let path = workspace_data_dir().join("demo/dilution-database.json.gz");
    let mut text = String::new();
    flate2::read::GzDecoder::new(std::fs::File::open(&path).unwrap())
        .read_to_string(&mut text)
        .unwrap();
    let dir = std::env::temp_dir().join(format!("tintlab-mc-sample-fit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("demo.json");
    std::fs::write(&file, text).unwrap();
    let db = tintlab_fit::database::Database::read(&file).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    db
}

/// How far above the best known point a converged fit's residual may be (relative).
const CONVERGED_REL: f64 = 0.01;

#[test]
fn every_demo_sample_converges_with_both_models() {
    // Real-world-like captures (Monte Carlo, not either model): a fit has converged when no
    // other point is better; the checks are the true slab of the sample (known from the
    // database's ground truth) and the other model's optimum. Also printed: each model's
    // residuals and parameter errors against the truth.
    let db = demo_database();
    let truth = db
        .truth
        .clone()
        .expect("the demo database records its truth");
    let mut lines = Vec::new();
    let mut failures = Vec::new();
    #[allow(clippy::type_complexity)]
    let mut stats: Vec<(ProfileModel, Vec<f64>, Vec<f64>, Vec<f64>)> = Vec::new();
    let fits: Vec<_> = MODELS
        .iter()
        .map(|&w| {
            db.samples
                .iter()
                .map(|s| {
                    tintlab_fit::sample_fit::fit_measurement(
                        model(w),
                        &s.measurement,
                        tintlab_fit::distance::ReflectanceWeighting::default(),
                    )
                })
                .collect::<Vec<_>>()
        })
        .collect();
    for (wi, &which) in MODELS.iter().enumerate() {
        let m = model(which);
        let (mut res, mut err_s, mut err_a) = (Vec::new(), Vec::new(), Vec::new());
        let mut gap: f64 = f64::NEG_INFINITY;
        for (si, sample) in db.samples.iter().enumerate() {
            let meas = &sample.measurement;
            let fit = match &fits[wi][si] {
                Ok(f) => f,
                Err(e) => {
                    failures.push(format!("{which} {}: {e}", sample.name));
                    continue;
                }
            };
            let slabs = tintlab_fit::synth::slabs_of(
                &truth.mix(&sample.fractions).unwrap(),
                meas.thickness_mm,
                meas.eta,
            );
            for (b, band) in tintlab_model::BANDS.iter().enumerate() {
                let f = &fit[band];
                let target = BandTarget::from_band(
                    meas.band(*band),
                    meas.reflectance_convention,
                    tintlab_fit::distance::ReflectanceWeighting::default(),
                )
                .unwrap();
                let at_truth = target.distance_of(m, &slabs[b]).unwrap().total();
                let other = &fits[1 - wi][si].as_ref().ok().map(|o| o[band]);
                let at_other = other.map_or(f64::INFINITY, |o| {
                    let s = SlabBand {
                        albedo: o.albedo,
                        sigma_t_per_mm: o.sigma_t_per_mm,
                        thickness_mm: meas.thickness_mm,
                        eta: meas.eta,
                    };
                    target.distance_of(m, &s).unwrap().total()
                });
                let best_other = at_truth.min(at_other);
                // 1 %: a bright white's valley is so flat that LM (on a finite-difference
                // Jacobian) stops 0.1 % above the other model's point 13 % away in sigma_t; a
                // stall in another basin is several times worse (a stalled fit: 1.8e-3 against
                // 1e-12).
                gap = gap.max(f.residual / best_other - 1.0);
                if f.residual > best_other * (1.0 + CONVERGED_REL) + 1e-12 {
                    failures.push(format!(
                        "{which} {} {band}: residual {:.3e} but {:.3e} at the truth, {:.3e} at \
                         the other model's optimum",
                        sample.name, f.residual, at_truth, at_other
                    ));
                }
                res.push(f.residual);
                err_s.push((f.sigma_t_per_mm / slabs[b].sigma_t_per_mm - 1.0).abs());
                err_a.push(((1.0 - f.albedo) / (1.0 - slabs[b].albedo) - 1.0).abs());
                lines.push(format!(
                    "{which} {:<16} {band:<6}: residual {:.2e} (at truth {:.2e}), sigma_t {:+.2}%, 1-a' {:+.2}%",
                    sample.name,
                    f.residual,
                    at_truth,
                    100.0 * (f.sigma_t_per_mm / slabs[b].sigma_t_per_mm - 1.0),
                    100.0 * ((1.0 - f.albedo) / (1.0 - slabs[b].albedo) - 1.0)
                ));
            }
        }
        println!("{which}: largest residual above the better of truth and the other model's optimum: {:+.2e} (relative)", gap);
        stats.push((which, res, err_s, err_a));
    }
    for l in &lines {
        println!("{l}");
    }
    for (which, res, err_s, err_a) in &mut stats {
        let med = |v: &mut Vec<f64>| {
            v.sort_by(|a, b| a.total_cmp(b));
            (
                v[v.len() / 2],
                v[v.len() - 1],
                v.iter().sum::<f64>() / v.len() as f64,
            )
        };
        let (r, s, a) = (med(res), med(err_s), med(err_a));
        println!(
            "{which}: {} bands; residual median {:.2e} mean {:.2e} max {:.2e}; |sigma_t error| \
             median {:.2}% mean {:.2}% max {:.2}%; |1-a' error| median {:.2}% mean {:.2}% max {:.2}%",
            res.len(),
            r.0,
            r.2,
            r.1,
            100.0 * s.0,
            100.0 * s.2,
            100.0 * s.1,
            100.0 * a.0,
            100.0 * a.2,
            100.0 * a.1
        );
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
