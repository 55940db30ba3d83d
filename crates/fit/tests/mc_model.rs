//! The Monte Carlo profile model against fresh Monte Carlo of the device's capture
//! (fibre disk source simulated photon by photon, not through the ring weights), and the QD model
//! through the same fibre for comparison.

use tintlab_fit::forward::{model_for, workspace_data_dir, ProfileModel, SlabBand};
use tintlab_fit::synth::{mc_band, MeasureSpec};
use tintlab_measure::ReflectanceConvention;

fn data_dir() -> std::path::PathBuf {
    std::env::var_os("TINTLAB_FIT_DATA")
        .map(Into::into)
        .unwrap_or_else(workspace_data_dir)
}

/// Mean squared z of a model profile against a Monte Carlo one after normalising both to their
/// means: z = (model / mc - 1) / sqrt(se_rel^2 + tol^2), tol the model tolerance allowed.
fn shape_chi2(model: &[f64], mc: &[f64], se: &[f64], tol: f64) -> f64 {
    let ma = model.iter().sum::<f64>() / model.len() as f64;
    let mb = mc.iter().sum::<f64>() / mc.len() as f64;
    let s: f64 = (0..mc.len())
        .map(|i| {
            let d = (model[i] / ma) / (mc[i] / mb) - 1.0;
            let rel = se[i] / mc[i];
            d * d / (rel * rel + tol * tol)
        })
        .sum();
    s / mc.len() as f64
}

#[test]
fn mc_profile_through_the_fibre_matches_fresh_monte_carlo() {
    let mc = model_for(ProfileModel::Mc, Some(1.0), &data_dir()).unwrap();
    let qd = model_for(ProfileModel::Qd, Some(1.0), &data_dir()).unwrap();
    let spec = MeasureSpec {
        profile_photons: 300_000,
        reflectance_photons: 1000,
        ..MeasureSpec::default()
    };
    // Bright thick, mid-albedo thick, and dark thin (albedo 0.75, optical thickness 4): the last
    // is where QD is worst.
    let mut chi = Vec::new();
    for (albedo, sigma_t, d) in [(0.99, 2.0, 20.0), (0.9, 3.0, 20.0), (0.75, 2.0, 2.0)] {
        let slab = SlabBand {
            albedo,
            sigma_t_per_mm: sigma_t,
            thickness_mm: Some(d),
            eta: 1.41,
        };
        let m = mc_band(&slab, &spec, 4242, true).unwrap();
        // Radii where this Monte Carlo is good to 3 %, up to 10 mm.
        let keep: Vec<usize> = (0..m.r_mm.len())
            .filter(|&i| m.std_error[i] < 0.03 * m.value[i] && m.r_mm[i] <= 10.0)
            .collect();
        let r: Vec<f64> = keep.iter().map(|&i| m.r_mm[i]).collect();
        let v: Vec<f64> = keep.iter().map(|&i| m.value[i]).collect();
        let se: Vec<f64> = keep.iter().map(|&i| m.std_error[i]).collect();
        let pm = mc
            .predict(&slab, ReflectanceConvention::Device45_0, &r)
            .unwrap();
        let pq = qd
            .predict(&slab, ReflectanceConvention::Device45_0, &r)
            .unwrap();
        // 2 % model tolerance, as the optics crate's off-grid test of the table.
        let (cm, cq) = (
            shape_chi2(&pm.profile, &v, &se, 0.02),
            shape_chi2(&pq.profile, &v, &se, 0.02),
        );
        println!(
            "a' {albedo} sigma_t {sigma_t} /mm d {d} mm: {} radii {:.2}-{:.2} mm, mean z^2 mc {cm:.2}, qd {cq:.2}",
            r.len(),
            r[0],
            r[r.len() - 1]
        );
        chi.push((cm, cq));
    }
    for (i, (cm, _)) in chi.iter().enumerate() {
        assert!(
            *cm < 2.0,
            "case {i}: the table profile is off fresh Monte Carlo: mean z^2 {cm}"
        );
    }
    // QD's mean z^2 is printed for comparison only: over these short ranges (the profile of a
    // dark slab is above the noise for 2-3 mm) its shape error is within the same noise.
}
