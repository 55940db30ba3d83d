//! The demo lab's synthetic dilution database (paper section 6.1): the white
//! set and one set per colour pigment with 0.05 % white, "measured" by Monte Carlo with device
//! noise, as `tintlab simulate database --pigments data/pigments/papas2013-table1.json --seed 1`
//! makes it (the forward model that chose the concentrations is named in the file's notes).
//!
//! Simulating takes about 30 s of CPU, far over the demo's 300 ms start-up budget, so it is done
//! once and shipped as `data/demo/dilution-database.json.gz` (gzip of the database JSON, numbers
//! rounded to 6 significant digits: 1e-6 relative, far below the simulated 1 % profile and
//! 0.1 % reflectance noise). Regenerate it with
//! `cargo test --release -p tintlab --test demo_dilution -- --ignored regenerate`.
//!
//! Seeding turns every database sample into a real cured sample in the store: a container of
//! the sample's composition, its `samples` row (thickness, recipe, `dilution_set`) and its
//! measurement, so the Pigments screen refits from the lab's own records.

use std::io::{Read, Write};
use std::path::Path;

use anyhow::{Context as _, Result};
use tintlab_fit::database::Database;
use tintlab_fit::dilution_db::{simulate_database, DilutionSpec};
use tintlab_fit::synth::MeasureSpec;
use tintlab_model::PigmentSet;
use tintlab_store::{ContainerKind, NewContainer, OpeningContents, Store};

/// The shipped database, relative to the data directory.
pub const DATABASE_FILE: &str = "demo/dilution-database.json.gz";
/// Sample container labels are this prefix and the database sample's name.
pub const SAMPLE_PREFIX: &str = "S-";
/// Cured mass of each demo sample, g (a 20-30 mm thick puck).
pub const SAMPLE_MASS_G: f64 = 35.0;
/// Significant digits kept in the shipped file.
pub const SIGNIFICANT_DIGITS: i32 = 6;

/// The design `tintlab simulate database` uses with its defaults and `--seed 1`.
pub fn spec() -> DilutionSpec {
    DilutionSpec {
        levels: 5,
        monte_carlo: true,
        measure: MeasureSpec {
            reflectance_photons: 50_000,
            profile_photons: 50_000,
            reflectance_noise_rel: 0.001,
            profile_noise_rel: 0.01,
            seed: 1,
            ..MeasureSpec::default()
        },
        ..DilutionSpec::default()
    }
}

/// The shipped database: the lab's copy in `data_dir`, else the embedded one.
pub fn shipped(data_dir: &Path) -> Result<Database> {
    let (bytes, source) = crate::shipped::DEMO_DATABASE.read(data_dir)?;
    decompress(&bytes, &source.to_string())
}

/// Simulate the database afresh (slow: Monte Carlo for every sample and band).
pub fn generate(data_dir: &Path, truth: &PigmentSet) -> Result<Database> {
    let model = tintlab_fit::forward::default_model(data_dir)?;
    Ok(simulate_database(model.as_ref(), truth, &spec())?)
}

/// Round every number of a JSON value to `digits` significant digits.
fn round_numbers(v: &mut serde_json::Value, digits: i32) {
    match v {
        serde_json::Value::Number(n) if n.is_f64() => {
            if let Some(x) = n.as_f64().filter(|x| *x != 0.0 && x.is_finite()) {
                let e = x.abs().log10().floor() as i32;
                let scale = 10f64.powi(digits - 1 - e);
                let r = (x * scale).round() / scale;
                if let Some(m) = serde_json::Number::from_f64(r) {
                    *n = m;
                }
            }
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(|x| round_numbers(x, digits)),
        serde_json::Value::Object(o) => o.values_mut().for_each(|x| round_numbers(x, digits)),
        _ => {}
    }
}

/// Write `db` compactly (rounded, gzip) to `path`.
pub fn write_compact(db: &Database, path: &Path) -> Result<()> {
    db.validate()?;
    let mut v = serde_json::to_value(db)?;
    round_numbers(&mut v, SIGNIFICANT_DIGITS);
    let text = serde_json::to_string(&v)?;
    // Round-trips through the reader, so a file that would not load is never written.
    Database::from_json_str(&text).context("the rounded database does not read back")?;
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    gz.write_all(text.as_bytes())?;
    let bytes = gz.finish()?;
    // Regenerating the shipped file is this function's job: it replaces it (atomically).
    crate::cli::write_out(path, true, &[], &bytes)
}

/// Read a gzip-compressed database file.
pub fn read_compact(path: &Path) -> Result<Database> {
    let bytes = std::fs::read(path).with_context(|| {
        format!(
            "cannot open the demo dilution database {} (regenerate it: see src/demo/dilution.rs)",
            path.display()
        )
    })?;
    decompress(&bytes, &path.display().to_string())
}

/// A gzip-compressed database JSON that came from `origin` (named in errors).
fn decompress(bytes: &[u8], origin: &str) -> Result<Database> {
    let mut text = String::new();
    flate2::read::GzDecoder::new(bytes)
        .read_to_string(&mut text)
        .with_context(|| format!("{origin} is not a gzip-compressed JSON file"))?;
    Database::from_json_str(&text).with_context(|| format!("in {origin}"))
}

/// The container label of a database sample.
pub fn sample_label(sample_name: &str) -> String {
    format!("{SAMPLE_PREFIX}{sample_name}")
}

/// Store every sample of `db` as a cured sample with its measurement. Returns how many.
pub fn seed_samples(store: &mut Store, db: &Database, base_material: &str) -> Result<usize> {
    for s in &db.samples {
        let label = sample_label(&s.name);
        let mut spec = NewContainer::of_kind(ContainerKind::CuredSample);
        spec.location = Some("sample drawer".into());
        spec.made_by = Some(super::DEMO_OPERATOR.into());
        spec.note = Some(format!(
            "dilution set '{}' of the synthetic database ({})",
            s.set, db.name
        ));
        store
            .add_container(
                &label,
                &spec,
                Some(&OpeningContents {
                    mass_g: SAMPLE_MASS_G,
                    fractions: s.fractions.clone(),
                    remainder: Some(base_material.into()),
                }),
            )
            .with_context(|| format!("cannot add the demo sample {label}"))?;
        let recipe = serde_json::json!({
            "name": s.name,
            "thickness_mm": s.measurement.thickness_mm,
            "fractions": s.fractions,
        });
        store.set_sample(
            &label,
            s.measurement.thickness_mm,
            Some(&recipe),
            Some(&s.set),
        )?;
        store.add_measurement(&label, &serde_json::to_value(&s.measurement)?)?;
        store.mark_cured(&label)?;
    }
    Ok(db.samples.len())
}
