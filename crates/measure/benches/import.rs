//! Import of a five-band capture folder with 1600x1200 (1.9 Mpixel) images, as the paper's
//! camera gives: merged OpenEXR images, and 16-bit PNG exposure stacks (merged on import).
//! The capture is rendered once by the device simulator from a reference profile (eq. 8's
//! asymptote; the Monte Carlo is not what is timed here). Also the simulator's fibre convolution
//! of one band's pencil profile (`seen_profile`).

use criterion::{criterion_group, criterion_main, Criterion};
use tintlab_measure::capture::{import_capture_path, ImportOptions};
use tintlab_measure::simulate::{
    render_capture, seen_profile, BandTruth, DeviceSim, OutputFormat, RadialTable, SampleTruth,
    SimOptions,
};
use tintlab_model::BANDS;

fn sample() -> SampleTruth {
    let r: Vec<f64> = (0..600).map(|i| 0.025 + 0.05 * i as f64).collect();
    let v: Vec<f64> = r.iter().map(|r| (-0.5 * r).exp() / r).collect();
    SampleTruth {
        name: "bench".into(),
        thickness_mm: None,
        eta: 1.41,
        bands: BANDS
            .iter()
            .map(|b| {
                (
                    *b,
                    BandTruth {
                        reflectance: 0.6,
                        reflectance_std_error: None,
                        profile: RadialTable::new(r.clone(), v.clone()).unwrap(),
                        albedo: None,
                        sigma_t_per_mm: None,
                    },
                )
            })
            .collect(),
        profile_source_diameter_mm: 0.0,
        source: "bench reference profile".into(),
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("import_5band_1600x1200");
    g.sample_size(10);
    for (label, format) in [("exr", OutputFormat::Exr), ("png_stack", OutputFormat::Png)] {
        let dir = tempfile::tempdir().unwrap();
        let mut o = SimOptions::new(DeviceSim::new(1600, 1200, 0.0125).unwrap());
        o.format = format;
        render_capture(&sample(), &o, dir.path()).unwrap();
        let opts = ImportOptions {
            hdr_dir: Some(dir.path().join("hdr")),
            ..Default::default()
        };
        g.bench_function(label, |b| {
            b.iter(|| import_capture_path(dir.path(), &opts).unwrap())
        });
    }
    g.finish();
}

/// The fibre convolution the simulator does per band of a 1600x1200 capture at 0.0125 mm/px
/// (0.9 mm to the image diagonal every 0.0125 mm: 1925 radii).
fn fibre(c: &mut Criterion) {
    let s = sample();
    let pencil = &s.bands[&tintlab_model::Band::Green].profile;
    let r_hi = (1600f64).hypot(1200.0) * 0.0125 + 0.0125;
    c.bench_function("seen_profile_1mm_fibre_1600x1200", |b| {
        b.iter(|| seen_profile(pencil, 1.0, 0.8875, r_hi, 0.0125).unwrap())
    });
}

criterion_group!(benches, bench, fibre);
criterion_main!(benches);
