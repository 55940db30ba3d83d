//! Reflectance-table speed: lookups and inversions per second on the shipped tables, and the
//! time to load (parse and validate) the shipped file.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;
use tintlab_optics::reflectance_table::{Convention, ReflectanceTables};

fn path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/tables/reflectance_tables.json")
}

fn bench(c: &mut Criterion) {
    let tables =
        ReflectanceTables::load(&path()).expect("shipped tables: run `tintlab table build` first");
    let mut group = c.benchmark_group("table");
    // 1000 queries spread over the grid, thin to semi-infinite.
    let queries: Vec<(f64, f64)> = (0..1000)
        .map(|k| {
            let a = 1.0 - ((k * 7919) % 1000) as f64 / 1000.0 * 0.9;
            let tau = if k % 10 == 0 {
                f64::INFINITY
            } else {
                0.05 * 1.02f64.powi(k % 500)
            };
            (a, tau)
        })
        .collect();
    group.throughput(Throughput::Elements(queries.len() as u64));
    group.bench_function("lookup_device_45_0", |b| {
        b.iter(|| {
            for &(a, tau) in &queries {
                black_box(
                    tables
                        .lookup(Convention::Device45_0, black_box(a), black_box(tau))
                        .unwrap(),
                );
            }
        })
    });
    let targets: Vec<(f64, f64)> = queries
        .iter()
        .map(|&(a, tau)| {
            (
                tables.lookup(Convention::NormalDiffuseSce, a, tau).unwrap(),
                tau,
            )
        })
        .collect();
    group.bench_function("invert_normal_diffuse_sce", |b| {
        b.iter(|| {
            for &(r, tau) in &targets {
                black_box(
                    tables
                        .invert(Convention::NormalDiffuseSce, black_box(r), black_box(tau))
                        .unwrap(),
                );
            }
        })
    });
    group.finish();
    let mut group = c.benchmark_group("table_load");
    group.bench_function("load_shipped_file", |b| {
        b.iter(|| ReflectanceTables::load(&path()).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
