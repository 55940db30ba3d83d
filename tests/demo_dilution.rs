//! The demo lab's shipped dilution database (data/demo/dilution-database.json.gz): it must be
//! the section 6.1 design of the shipped pigment set (checked against the dilution planner run
//! afresh, which uses only the forward model, not the Monte Carlo), its measurements must be
//! the Monte Carlo of those compositions (checked against a fresh low-photon Monte Carlo of one
//! sample), and seeding must put every sample into the store as a cured sample with its
//! measurement in its dilution set.

use std::path::PathBuf;

use tintlab::demo::{self, dilution, DemoOptions};
use tintlab_model::PigmentSet;

fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data")
}

fn truth() -> PigmentSet {
    PigmentSet::read(&data_dir().join("pigments/papas2013-table1.json")).unwrap()
}

/// Regenerate the shipped file (about 30 s of CPU in release):
/// `cargo test --release -p tintlab --test demo_dilution -- --ignored regenerate`
#[test]
#[ignore]
fn regenerate() {
    let db = dilution::generate(&data_dir(), &truth()).unwrap();
    dilution::write_compact(&db, &data_dir().join(dilution::DATABASE_FILE)).unwrap();
}

#[test]
fn shipped_database_is_the_section_6_1_design_of_the_shipped_set() {
    // Checked without the forward model (whose version may differ from the one the file was
    // designed with): the set structure, the geometric ladders, the 0.05 % white, and each
    // sample's thickness from its composition, max(20 mm, ceil(10 / smallest sigma_t)).
    let db = dilution::read_compact(&data_dir().join(dilution::DATABASE_FILE)).unwrap();
    let set = truth();
    assert_eq!(db.truth.as_ref().map(|t| &t.pigments), Some(&set.pigments));
    let colours: Vec<&str> = set
        .pigment_names()
        .into_iter()
        .filter(|p| *p != "base")
        .collect();
    let spec = dilution::spec();
    for p in &colours {
        let samples: Vec<_> = db.samples.iter().filter(|s| s.set == *p).collect();
        let levels = if *p == "white" {
            spec.levels + 1
        } else {
            spec.levels
        };
        assert_eq!(samples.len(), levels, "set {p}");
        let c: Vec<f64> = samples.iter().map(|s| s.fractions[*p]).collect();
        // Geometric spacing (the design rounds to 1e-7, i.e. 2 % at the smallest levels).
        let ratio = (c[levels - 1] / c[0]).powf(1.0 / (levels - 1) as f64);
        for (i, ci) in c.iter().enumerate() {
            let want = c[0] * ratio.powi(i as i32);
            assert!(
                (ci / want - 1.0).abs() < 0.03,
                "{p} level {i}: {ci} vs {want}"
            );
        }
        for s in &samples {
            if *p != "white" {
                assert_eq!(s.fractions.len(), 2, "{}", s.name);
                assert!(
                    (s.fractions["white"] - spec.white_fraction).abs() < 1e-12,
                    "{}",
                    s.name
                );
            }
            assert!(s.fractions.values().sum::<f64>() <= set.max_total_fraction);
            let mix = set.mix(&s.fractions).unwrap();
            let min_t = (0..5).map(|b| mix.sigma_t(b)).fold(f64::INFINITY, f64::min);
            let d = spec
                .min_thickness_mm
                .max((spec.min_optical_thickness / min_t).ceil());
            assert_eq!(s.measurement.thickness_mm, Some(d), "{}", s.name);
        }
    }
    assert_eq!(
        db.samples.len(),
        spec.levels + 1 + spec.levels * (colours.len() - 1)
    );
}

#[test]
fn shipped_measurements_agree_with_a_fresh_monte_carlo() {
    // One sample per set, reflectance in the blue and red bands: the shipped value (50k photons +
    // 0.1 % device noise, both in its standard error) against a fresh 20k-photon run of the same
    // composition. Tolerance: 4 combined standard errors.
    let db = dilution::read_compact(&data_dir().join(dilution::DATABASE_FILE)).unwrap();
    let set = truth();
    let spec = tintlab_fit::synth::MeasureSpec {
        reflectance_photons: 20_000,
        reflectance_noise_rel: 0.0,
        profile_noise_rel: 0.0,
        seed: 99,
        ..Default::default()
    };
    let mut checked = 0;
    let mut seen = std::collections::BTreeSet::new();
    for s in &db.samples {
        if !seen.insert(s.set.clone()) {
            continue;
        }
        let slabs = tintlab_fit::synth::slabs_of(
            &set.mix(&s.fractions).unwrap(),
            s.measurement.thickness_mm,
            set.eta,
        );
        for (b, band) in [
            (0usize, tintlab_model::Band::Blue),
            (4, tintlab_model::Band::Red),
        ] {
            let fresh =
                tintlab_fit::synth::mc_band(&slabs[b], &spec, 99 + b as u64, false).unwrap();
            let shipped = s.measurement.band(band);
            let se_shipped = shipped.reflectance_std_error.unwrap_or(0.0);
            let tol = 4.0 * (fresh.reflectance_std_error.powi(2) + se_shipped.powi(2)).sqrt();
            assert!(
                (fresh.reflectance - shipped.reflectance).abs() <= tol,
                "{} {band}: fresh {} vs shipped {} (tol {tol})",
                s.name,
                fresh.reflectance,
                shipped.reflectance
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 12);
}

#[test]
#[ignore = "about 25 s of Monte Carlo on 2 cores: run with --ignored after regenerating the shipped database"]
fn every_shipped_sample_and_band_agrees_with_a_fresh_monte_carlo_profile() {
    // Every sample, every band: the shipped reflectance and radial profile (out to 8 mm, where
    // the profile carries most of the fit's weight) against a fresh 5000-photon Monte Carlo of
    // the same composition through the same fibre, with other random numbers. The statistic is
    // the mean of z^2 over a band's points, z = difference / combined standard error (about 1
    // for a file that is what the code measures today; a stale profile, e.g. one made with
    // another source or another thickness, is many standard errors off near the source).
    let db = dilution::read_compact(&data_dir().join(dilution::DATABASE_FILE)).unwrap();
    let set = truth();
    let spec = tintlab_fit::synth::MeasureSpec {
        reflectance_photons: 5_000,
        profile_photons: 5_000,
        reflectance_noise_rel: 0.0,
        profile_noise_rel: 0.0,
        seed: 7,
        ..dilution::spec().measure
    };
    let jobs: Vec<(usize, usize)> = (0..db.samples.len())
        .flat_map(|i| (0..tintlab_model::BANDS.len()).map(move |b| (i, b)))
        .collect();
    let results: Vec<(String, f64, f64)> = std::thread::scope(|scope| {
        let chunks: Vec<_> = jobs
            .chunks(jobs.len().div_ceil(2))
            .map(|chunk| {
                let (db, set) = (&db, &set);
                scope.spawn(move || {
                    chunk
                        .iter()
                        .map(|&(i, b)| {
                            let s = &db.samples[i];
                            let band = tintlab_model::BANDS[b];
                            let slabs = tintlab_fit::synth::slabs_of(
                                &set.mix(&s.fractions).unwrap(),
                                s.measurement.thickness_mm,
                                set.eta,
                            );
                            let fresh = tintlab_fit::synth::mc_band(
                                &slabs[b],
                                &spec,
                                7 + 10 * i as u64 + b as u64,
                                true,
                            )
                            .unwrap();
                            let shipped = s.measurement.band(band);
                            let se_r = (fresh.reflectance_std_error.powi(2)
                                + shipped.reflectance_std_error.unwrap_or(0.0).powi(2))
                            .sqrt();
                            let z_rho = (fresh.reflectance - shipped.reflectance) / se_r;
                            let p = &shipped.profile;
                            let se = p.std_error.as_ref().expect("shipped profile errors");
                            let mut z2 = Vec::new();
                            for (k, r) in fresh.r_mm.iter().enumerate() {
                                if *r > 8.0 {
                                    break;
                                }
                                let j = p
                                    .r_mm
                                    .iter()
                                    .position(|x| (x - r).abs() < 1e-6)
                                    .unwrap_or_else(|| panic!("{} {band}: no radius {r}", s.name));
                                // Radii no photon reached in either run carry no information.
                                let var = fresh.std_error[k].powi(2) + se[j].powi(2);
                                if var > 0.0 {
                                    let d = fresh.value[k] - p.value[j];
                                    z2.push(d * d / var);
                                }
                            }
                            assert!(z2.len() >= 5, "{} {band}: {} points", s.name, z2.len());
                            let mean_z2 = z2.iter().sum::<f64>() / z2.len() as f64;
                            (format!("{} {band}", s.name), z_rho, mean_z2)
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        chunks.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(results.len(), db.samples.len() * 5);
    let mut worst = (String::new(), 0.0f64);
    for (what, z_rho, mean_z2) in &results {
        assert!(
            z_rho.abs() < 4.5,
            "{what}: reflectance {z_rho:.1} standard errors off"
        );
        assert!(*mean_z2 < 3.0, "{what}: profile mean z^2 {mean_z2:.2}");
        if *mean_z2 > worst.1 {
            worst = (what.clone(), *mean_z2);
        }
    }
    let overall = results.iter().map(|r| r.2).sum::<f64>() / results.len() as f64;
    println!("profile mean z^2 over all samples and bands {overall:.2}, worst {worst:?}");
    assert!(overall < 1.5, "profile mean z^2 {overall:.2}");
}

#[test]
fn seeding_stores_every_sample_in_its_dilution_set() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("demo.sqlite");
    let summary = demo::seed(
        &path,
        &data_dir(),
        &DemoOptions {
            photons_per_band: 500,
            seed: 1,
        },
    )
    .unwrap();
    let db = dilution::read_compact(&data_dir().join(dilution::DATABASE_FILE)).unwrap();
    assert_eq!(summary.database_samples, db.samples.len());
    let store = tintlab_store::Store::open(&path).unwrap();
    let mut total = 0;
    for set in ["white", "black", "blue", "green", "red", "yellow"] {
        let ms = store.measurements_in_set(set).unwrap();
        let expected = db.samples.iter().filter(|s| s.set == set).count();
        assert_eq!(ms.len(), expected, "set {set}");
        total += ms.len();
    }
    assert_eq!(total, db.samples.len());
    // The container's composition (computed by the store) is the sample's.
    let s = &db.samples[7];
    let c = store.container(&dilution::sample_label(&s.name)).unwrap();
    assert_eq!(c.kind, tintlab_store::ContainerKind::CuredSample);
    assert_eq!(c.state, tintlab_store::ContainerState::Cured);
    for (p, f) in &s.fractions {
        assert!((c.pigment_fractions()[p] - f).abs() < 1e-9, "{p}");
    }
}

fn recipes() -> Vec<tintlab_model::Recipe> {
    tintlab_model::Recipe::read_many(&data_dir().join("recipes/papas2013-table2.json")).unwrap()
}

/// Regenerate the shipped demo targets (a second):
/// `cargo test -p tintlab --test demo_dilution -- --ignored regenerate_targets`
#[test]
#[ignore]
fn regenerate_targets() {
    let opts = DemoOptions::default();
    let targets = demo::simulate_targets(&truth(), &recipes(), &opts).unwrap();
    let file = demo::ShippedTargets {
        photons_per_band: opts.photons_per_band,
        seed: opts.seed,
        targets: targets
            .iter()
            .map(|m| serde_json::to_value(m).unwrap())
            .collect(),
    };
    std::fs::write(
        data_dir().join(demo::TARGETS_FILE),
        serde_json::to_string(&file).unwrap() + "\n",
    )
    .unwrap();
}

#[test]
fn shipped_targets_are_exactly_a_fresh_monte_carlo_with_the_default_options() {
    let opts = DemoOptions::default();
    let fresh = demo::simulate_targets(&truth(), &recipes(), &opts).unwrap();
    let text = std::fs::read_to_string(data_dir().join(demo::TARGETS_FILE)).unwrap();
    let shipped: demo::ShippedTargets = serde_json::from_str(&text).unwrap();
    assert_eq!(
        (shipped.photons_per_band, shipped.seed),
        (opts.photons_per_band, opts.seed)
    );
    assert_eq!(shipped.targets.len(), fresh.len());
    for (s, f) in shipped.targets.iter().zip(&fresh) {
        assert_eq!(s, &serde_json::to_value(f).unwrap(), "{}", f.name);
    }
    // And seeding with the default options stores them as they are.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("demo.sqlite");
    demo::seed(&path, &data_dir(), &opts).unwrap();
    let store = tintlab_store::Store::open(&path).unwrap();
    for f in &fresh {
        assert_eq!(
            store.target(&f.name).unwrap(),
            serde_json::to_value(f).unwrap()
        );
    }
}
