//! A small writer for the crash and concurrency tests (not a user tool): it opens the database
//! and records weighings in a loop, printing `confirmed <id> <grams>` on stdout after each commit
//! so that the parent, which kills it at random, knows what must have survived.
//!
//! Modes:
//!   tintlab-store-stress crash DB SEED COUNT   pour from base stock BASE into new and existing
//!                                               dilutions, and between dilutions
//!   tintlab-store-stress take DB LABEL GRAMS    take GRAMS at a time from LABEL (re-reading the
//!                                               mass and guarding against stale reads) until it
//!                                               is empty; prints `done <n>` at the end

use std::io::Write;
use std::process::ExitCode;

use tintlab_store::{ContainerKind, NewContainer, NewWeighing, Source, Store, StoreError, Target};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let r = match args.get(1).map(String::as_str) {
        Some("crash") if args.len() == 5 => crash(
            &args[2],
            args[3].parse().unwrap_or(1),
            args[4].parse().unwrap_or(100),
        ),
        Some("take") if args.len() == 5 => take(&args[2], &args[3], args[4].parse().unwrap_or(1.0)),
        _ => {
            eprintln!("usage: tintlab-store-stress crash DB SEED COUNT | take DB LABEL GRAMS");
            return ExitCode::from(2);
        }
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// xorshift64*: enough randomness for choosing labels, with no dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

fn crash(db: &str, seed: u64, count: usize) -> Result<(), StoreError> {
    let mut store = Store::open(db)?;
    let mut rng = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let out = std::io::stdout();
    for i in 0..count {
        let grams = 0.25 + rng.below(400) as f64 / 100.0;
        let dil = format!("D-{}", rng.below(12));
        let w = if i % 3 == 2 {
            // Between dilutions: exercises composition carried along, and refusals when empty.
            let from = format!(
                "D-{}",
                (rng.below(11) + 1 + dil[2..].parse::<u64>().unwrap_or(0)) % 12
            );
            NewWeighing::simple(
                Source::container(from),
                Target::existing(dil),
                grams / 4.0,
                "stress",
            )
        } else if i % 3 == 1 {
            NewWeighing::simple(
                Source::lot("white", "W1"),
                Target::new_or_existing(dil, ContainerKind::Dilution),
                grams / 10.0,
                "stress",
            )
        } else {
            let mut t = Target::new_or_existing(dil, ContainerKind::Dilution);
            t.create = Some(NewContainer {
                note: Some(format!("seed {seed}")),
                ..NewContainer::of_kind(ContainerKind::Dilution)
            });
            NewWeighing::simple(Source::container("BASE"), t, grams, "stress")
        };
        match store.record_weighing(&w) {
            Ok(r) => {
                let mut o = out.lock();
                // The parent trusts only lines it saw, printed after the commit returned.
                let _ = writeln!(o, "confirmed {} {:.9}", r.weighing_id, w.actual_g);
                let _ = o.flush();
            }
            Err(
                StoreError::UnknownContainer(_)
                | StoreError::UnknownTarget(_)
                | StoreError::InsufficientMass { .. },
            ) => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

fn take(db: &str, label: &str, grams: f64) -> Result<(), StoreError> {
    let mut store = Store::open(db)?;
    // Start together: the parent creates this file once every taker is up.
    if let Some(start) = std::env::var_os("STRESS_START_FILE") {
        println!("ready");
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
        while !std::path::Path::new(&start).exists() && std::time::Instant::now() < deadline {
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    }
    let pause = std::time::Duration::from_millis(
        std::env::var("STRESS_PAUSE_MS")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(0),
    );
    let out = std::io::stdout();
    let (mut n, mut stale) = (0, 0);
    loop {
        let seen = store.container(label)?.mass_g;
        let mut w = NewWeighing::simple(
            Source::Container {
                label: label.into(),
                seen_mass_g: Some(seen),
            },
            Target::new_or_existing(format!("T-{}", std::process::id()), ContainerKind::FinalMix),
            grams,
            "stress",
        );
        w.note = Some(format!("seen {seen}"));
        match store.record_weighing(&w) {
            Ok(r) => {
                n += 1;
                let mut o = out.lock();
                let _ = writeln!(o, "confirmed {} {:.9}", r.weighing_id, grams);
                let _ = o.flush();
                drop(o);
                // Like a technician between additions; also lets the other process's busy
                // handler (which sleeps in steps) find the database free.
                std::thread::sleep(pause);
            }
            Err(StoreError::StaleMass { .. }) => stale += 1,
            Err(StoreError::InsufficientMass { .. }) | Err(StoreError::NotOpen { .. }) => break,
            Err(e) => return Err(e),
        }
    }
    println!("done {n} stale {stale}");
    Ok(())
}
