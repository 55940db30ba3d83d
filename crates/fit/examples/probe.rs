//! Scratch probe: timing of the forward model and the Monte Carlo for typical database samples.
use std::time::Instant;
use tintlab_fit::forward::*;
use tintlab_fit::sample_fit::fit_measurement;
use tintlab_fit::synth::*;
use tintlab_model::PigmentSet;

fn main() {
    let data = workspace_data_dir();
    let model = default_model(&data).unwrap();
    println!("model {}", model.name());
    let set = PigmentSet::read(&data.join("pigments/papas2013-table1.json")).unwrap();
    for (name, fr) in [("white0.2%", vec![("white", 0.002)]), ("blue", vec![("white", 0.0005), ("blue", 0.0005)]), ("yellow", vec![("white", 0.0005), ("yellow", 0.003)])] {
        let f = fr.iter().map(|(n, c)| (n.to_string(), *c)).collect();
        let mix = set.mix(&f).unwrap();
        let slabs = slabs_of(&mix, Some(30.0), 1.41);
        let t = Instant::now();
        let r: Vec<f64> = (0..100).map(|i| 0.75 + 0.25 * i as f64).collect();
        for _ in 0..20 {
            model.predict(&slabs[0], tintlab_measure::ReflectanceConvention::Device45_0, &r).unwrap();
        }
        println!("{name}: predict {:.3} ms; slabs {:?}", t.elapsed().as_secs_f64() * 1e3 / 20.0, slabs.iter().map(|s| (s.albedo, s.sigma_t_per_mm)).collect::<Vec<_>>());
        let spec = MeasureSpec { reflectance_photons: 20_000, profile_photons: 20_000, ..MeasureSpec::default() };
        let t = Instant::now();
        let m = measure_by_mc(name, &slabs, &spec).unwrap();
        println!("  mc measure {:.2} s", t.elapsed().as_secs_f64());
        let t = Instant::now();
        let fits = fit_measurement(model.as_ref(), &m).unwrap();
        println!("  fit {:.3} s", t.elapsed().as_secs_f64());
        for (b, f) in &fits {
            let s = slabs[b.index()];
            let mb = m.band(*b);
            println!("  {b}: fit a {:.5} st {:.4} (true {:.5} {:.4}) init ({:.5},{:.4}) F {:.2e} E {:.2e} range [{:.2},{:.2}] evals {}", f.albedo, f.sigma_t_per_mm, s.albedo, s.sigma_t_per_mm, f.initial_albedo, f.initial_sigma_t_per_mm, f.residual, f.distance.profile, mb.fit_range.r0_mm, mb.fit_range.r1_mm, f.evaluations);
        }
    }
}
