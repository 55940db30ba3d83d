//! Photons per second of the slab simulator, on one thread and on all cores, for two
//! reference slabs (MCML measured here: about 1.5 M/s and 60 k/s on one thread): albedo 0.9,
//! optical thickness 1 (sigma_t 1/mm, 1 mm), and albedo 0.99, sigma_t 2/mm, 20 mm (optical
//! thickness 40). Normal pencil beam without profile (MCML's totals), with the radial profile, and the device
//! source (next-event estimation). Throughput is reported in photons (elements) per second.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use tintlab_optics::monte_carlo::{ProfileGrid, Simulation, Slab, Source};

fn cases() -> Vec<(&'static str, Slab, u64)> {
    vec![
        ("a0.9_tau1", Slab::new(0.9, 1.0, 1.0), 200_000),
        ("a0.99_s2_d20", Slab::new(0.99, 2.0, 20.0), 10_000),
    ]
}

fn bench(c: &mut Criterion) {
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let pools = [
        (
            "1thread",
            rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .build()
                .unwrap(),
        ),
        (
            "allcores",
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap(),
        ),
    ];
    let mut group = c.benchmark_group("monte_carlo");
    group.sample_size(10);
    for (name, slab, photons) in cases() {
        let variants = [
            (
                "normal",
                Simulation::new(slab, Source::NormalPencil, None, None).unwrap(),
            ),
            (
                "normal_profile",
                Simulation::new(
                    slab,
                    Source::NormalPencil,
                    Some(ProfileGrid {
                        dr_mm: 0.1,
                        r_max_mm: 20.0,
                    }),
                    None,
                )
                .unwrap(),
            ),
            (
                "device",
                Simulation::new(slab, Source::Device45, None, None).unwrap(),
            ),
        ];
        for (variant, sim) in &variants {
            for (pool_name, pool) in &pools {
                group.throughput(Throughput::Elements(photons));
                group.bench_function(format!("{name}/{variant}/{pool_name}"), |b| {
                    let mut seed = 0;
                    b.iter(|| {
                        seed += 1;
                        pool.install(|| sim.run(photons, seed).unwrap())
                    })
                });
            }
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
