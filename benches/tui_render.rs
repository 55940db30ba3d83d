//! The terminal app's render path (target: a frame under 10 ms) and its start-up work
//! (open the demo lab and load the snapshot the first frame draws; target under 300 ms).

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use ratatui::backend::TestBackend;
use ratatui::Terminal;
use tintlab::demo::{self, DemoOptions};
use tintlab::tui::action::LiveReading;
use tintlab::tui::{view, Action, KeyMap, Screen, Session};

fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data")
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("demo.sqlite");
    demo::seed(&db, &data_dir(), &DemoOptions::default()).unwrap();
    let today = chrono::Local::now().date_naive();

    c.bench_function(
        "startup: open demo lab + load snapshot + first frame",
        |b| {
            b.iter(|| {
                let store = tintlab_store::Store::open(&db).unwrap();
                let s = Session::new(store, KeyMap::default(), true, today, data_dir()).unwrap();
                let mut t = Terminal::new(TestBackend::new(120, 40)).unwrap();
                t.draw(|f| view::render(f, &s.app)).unwrap();
            })
        },
    );

    let store = tintlab_store::Store::open(&db).unwrap();
    let mut s = Session::new(store, KeyMap::default(), true, today, data_dir()).unwrap();
    s.app.balance.name = Some("bench".into());
    s.dispatch(Action::Reading(LiveReading {
        grams: 9.98,
        stable: true,
        raw: "S S 9.98 g".into(),
    }));
    // The Pigments quality and the Measurements fit are computed on workers: let them finish so
    // the frames draw the full tables and the model curve.
    for screen in [Screen::Pigments, Screen::Measurements] {
        s.dispatch(Action::Goto(screen));
        s.pump();
        s.wait_lab(std::time::Duration::from_secs(120));
    }
    let mut t = Terminal::new(TestBackend::new(120, 40)).unwrap();
    for screen in Screen::ALL {
        s.dispatch(Action::Goto(screen));
        c.bench_function(&format!("frame 120x40: {}", screen.title()), |b| {
            b.iter(|| {
                t.draw(|f| view::render(f, &s.app)).unwrap();
            })
        });
    }
    c.bench_function("seed the demo lab", |b| {
        b.iter(|| demo::seed(&db, &data_dir(), &DemoOptions::default()).unwrap())
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
