//! Criterion benchmarks on a real file (synchronous=FULL, WAL): listing 10,000 containers with
//! their compositions and lineage (target < 50 ms), and one confirmed weighing commit (target < 5 ms).

use chrono::NaiveDate;
use criterion::{criterion_group, criterion_main, Criterion};
use tintlab_store::*;

fn lab(dir: &tempfile::TempDir, containers: usize) -> Store {
    let mut s = Store::open(dir.path().join("bench.sqlite")).unwrap();
    for (name, kind) in [
        ("white", MaterialKind::Pigment),
        ("red", MaterialKind::Pigment),
        ("partA", MaterialKind::BaseA),
    ] {
        s.add_material(&NewMaterial::new(name, kind)).unwrap();
    }
    let day = NaiveDate::from_ymd_opt(2026, 1, 1).unwrap();
    for m in ["white", "red", "partA"] {
        s.add_lot(&NewLot {
            material: m.into(),
            lot_number: "L1".into(),
            received: day,
            expiry: None,
        })
        .unwrap();
    }
    s.record_weighing(&NewWeighing::simple(
        Source::lot("partA", "L1"),
        Target::new_or_existing("BASE", ContainerKind::BaseStock),
        900_000.0,
        "bench",
    ))
    .unwrap();
    // 100 master batches, then dilutions from them: each container has two or three parents.
    let mut batch = vec![];
    for i in 0..100 {
        let label = format!("MB-{i:03}");
        let pigment = if i % 2 == 0 { "white" } else { "red" };
        batch.push(NewWeighing::simple(
            Source::lot(pigment, "L1"),
            Target::new_or_existing(&label, ContainerKind::MasterBatch),
            10.0,
            "bench",
        ));
        batch.push(NewWeighing::simple(
            Source::container("BASE"),
            Target::existing(&label),
            190.0,
            "bench",
        ));
    }
    s.record_weighings(&batch).unwrap();
    let mut batch = vec![];
    for i in 0..containers.saturating_sub(101) {
        let label = format!("D-{i:05}");
        batch.push(NewWeighing::simple(
            Source::container(format!("MB-{:03}", i % 100)),
            Target::new_or_existing(&label, ContainerKind::Dilution),
            0.1,
            "bench",
        ));
        batch.push(NewWeighing::simple(
            Source::container("BASE"),
            Target::existing(&label),
            10.0,
            "bench",
        ));
        if i % 3 == 0 {
            batch.push(NewWeighing::simple(
                Source::container(format!("MB-{:03}", (i + 1) % 100)),
                Target::existing(&label),
                0.1,
                "bench",
            ));
        }
        if batch.len() > 3000 {
            s.record_weighings(&batch).unwrap();
            batch.clear();
        }
    }
    s.record_weighings(&batch).unwrap();
    s
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let mut s = lab(&dir, 10_000);
    assert_eq!(s.containers().unwrap().len(), 10_000);
    c.bench_function("list 10000 containers with lineage", |b| {
        b.iter(|| s.containers().unwrap())
    });
    c.bench_function("show one container with ancestry and history", |b| {
        b.iter(|| s.container_detail("D-04242").unwrap())
    });
    let mut n = 0u64;
    c.bench_function("confirmed weighing commit (synchronous=FULL)", |b| {
        b.iter(|| {
            n += 1;
            let mut w = NewWeighing::simple(
                Source::container("BASE"),
                Target::existing(format!("D-{:05}", n % 9000)),
                0.01,
                "bench",
            );
            w.raw_frames = vec!["S S      0.01 g".into()];
            s.record_weighing(&w).unwrap()
        })
    });
    assert!(s.check().unwrap().ok());
    // The floor on this disk: one row, one commit, same settings (WAL, synchronous=FULL).
    let conn = rusqlite::Connection::open(dir.path().join("floor.sqlite")).unwrap();
    tintlab_store::open::configure(&conn).unwrap();
    conn.execute_batch("CREATE TABLE t (x INTEGER)").unwrap();
    c.bench_function("floor: one-row commit (synchronous=FULL)", |b| {
        b.iter(|| conn.execute("INSERT INTO t VALUES (1)", []).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
