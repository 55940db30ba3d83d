//! `tintlab stock list|show|add|discard|correct|export|import`: the lab's inventory at the
//! command line (materials, lots, containers with lineage, weighings recorded by hand).

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{bail, Context as _, Result};
use chrono::NaiveDate;
use clap::{Args, Subcommand};
use serde::Serialize;
use tintlab_store::*;

use super::db::{open_existing, open_read_only};
use super::{emit, Context};

#[derive(Debug, Args)]
pub struct StockArgs {
    #[command(subcommand)]
    pub command: StockCommand,
}

#[derive(Debug, Subcommand)]
pub enum StockCommand {
    /// List the containers with their mass, pigment fractions and parents.
    List {
        /// Only open containers (not used up, discarded or cured).
        #[arg(long)]
        open: bool,
        /// Only this kind: master_batch, dilution, base_stock, final_mix, cured_sample.
        #[arg(long)]
        kind: Option<String>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Show one container: composition, lineage back to the lots, what was made from it, history.
    Show {
        label: String,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Add to the inventory: a material, a received lot, a master batch, a weighing, existing stock.
    Add(AddArgs),
    /// Throw a container away: its mass goes to zero (recorded as waste) and it can no longer be used.
    Discard {
        label: String,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Correct a recorded weighing: GRAMS is what really went in. The original row stays.
    Correct {
        weighing_id: i64,
        /// The corrected amount in g (0 if nothing went in).
        #[arg(long = "grams", value_name = "G", allow_negative_numbers = true)]
        grams: f64,
        /// Why (kept with the correction).
        #[arg(long)]
        note: Option<String>,
        #[command(flatten)]
        who: Operator,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Write lots and/or containers as CSV for spreadsheets.
    Export {
        /// Containers CSV to write.
        #[arg(long, value_name = "PATH")]
        containers: Option<PathBuf>,
        /// Lots CSV to write.
        #[arg(long, value_name = "PATH")]
        lots: Option<PathBuf>,
        /// Replace the CSV files if they exist.
        #[arg(long)]
        force: bool,
    },
    /// Read lots and/or containers from CSV (lots first). All or nothing; unchanged rows are skipped.
    Import {
        /// Containers CSV (columns: label,kind,state,mass_g,composition,location,made_by,note).
        #[arg(long, value_name = "PATH")]
        containers: Option<PathBuf>,
        /// Lots CSV (columns: material,kind,supplier,colour_ref,mix_ratio_a_per_b,lot_number,received,expiry).
        #[arg(long, value_name = "PATH")]
        lots: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Args)]
pub struct AddArgs {
    #[command(subcommand)]
    pub what: AddCommand,
}

#[derive(Debug, Clone, Args)]
pub struct Operator {
    /// Who did it (default: $TINTLAB_OPERATOR, else the configuration's `operator`, else $USER).
    #[arg(long, env = "TINTLAB_OPERATOR")]
    pub operator: Option<String>,
}

impl Operator {
    /// `--operator`, `TINTLAB_OPERATOR`, the configuration's `operator`, else `$USER`.
    fn name(&self, ctx: &Context) -> String {
        crate::config::pick(self.operator.as_deref(), ctx.config.operator.as_deref())
            .or_else(|| std::env::var("USER").ok())
            .filter(|s| !s.trim().is_empty())
            .unwrap_or_else(|| "unknown".into())
    }
}

#[derive(Debug, Subcommand)]
pub enum AddCommand {
    /// A material: a pigment (its name is the pigment's key in recipes, e.g. white), the base
    /// silicone part A, or its catalyst part B.
    Material {
        name: String,
        /// pigment, base_a or catalyst_b.
        #[arg(long)]
        kind: String,
        #[arg(long)]
        supplier: Option<String>,
        /// A colour reference such as "Pantone White C".
        #[arg(long)]
        colour_ref: Option<String>,
        /// Part A : part B by mass for a catalyst (default 10, i.e. 10:1).
        #[arg(long)]
        mix_ratio: Option<f64>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Receive a lot of a material; with --into and --grams, also fill a base stock container from it.
    Lot {
        #[arg(long)]
        material: String,
        /// The supplier's lot number.
        #[arg(long = "lot")]
        lot_number: String,
        /// Day received, YYYY-MM-DD (default: today).
        #[arg(long)]
        received: Option<NaiveDate>,
        /// Expiry, YYYY-MM-DD.
        #[arg(long)]
        expiry: Option<NaiveDate>,
        /// Label of a new base stock container to fill from the lot.
        #[arg(long, requires = "grams")]
        into: Option<String>,
        /// Grams put into that container.
        #[arg(long, requires = "into", allow_negative_numbers = true)]
        grams: Option<f64>,
        #[command(flatten)]
        who: Operator,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Make a master batch by weighing: pigment from a lot, then base from a container, in one go.
    MasterBatch {
        /// Label of the new master batch.
        label: String,
        /// The pigment lot, as MATERIAL:LOT (e.g. white:W-2026-01).
        #[arg(long)]
        pigment: String,
        /// Grams of pigment weighed in.
        #[arg(long, value_name = "G", allow_negative_numbers = true)]
        pigment_g: f64,
        /// Label of the base (part A) container taken from.
        #[arg(long)]
        base: String,
        /// Grams of base weighed in.
        #[arg(long, value_name = "G", allow_negative_numbers = true)]
        base_g: f64,
        #[arg(long)]
        location: Option<String>,
        #[command(flatten)]
        who: Operator,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Record one weighing by hand: GRAMS from a container (or lot:MATERIAL:LOT) into a container.
    Weighing {
        /// Source: a container label, or lot:MATERIAL:LOT.
        #[arg(long)]
        from: String,
        /// Destination container label.
        #[arg(long)]
        into: String,
        /// Grams weighed.
        #[arg(long, value_name = "G", allow_negative_numbers = true)]
        grams: f64,
        /// Create the destination with this kind if it does not exist yet.
        #[arg(long)]
        kind: Option<String>,
        /// The source mass in g you based this on; refused if the container changed since.
        #[arg(long, value_name = "G", allow_negative_numbers = true)]
        seen_g: Option<f64>,
        #[command(flatten)]
        who: Operator,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Register stock that already exists: a container with its mass and composition.
    Container {
        label: String,
        /// master_batch, dilution, base_stock, final_mix or cured_sample.
        #[arg(long)]
        kind: String,
        /// Its current mass in g.
        #[arg(long, value_name = "G", allow_negative_numbers = true)]
        mass_g: f64,
        /// Mass fractions, e.g. "white=0.05"; the rest is --remainder.
        #[arg(long, default_value = "")]
        composition: String,
        /// The material making up the rest (default: the only base_a material).
        #[arg(long)]
        remainder: Option<String>,
        #[arg(long)]
        location: Option<String>,
        #[command(flatten)]
        who: Operator,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
}

/// A container as `stock list` / `stock show` print it.
#[derive(Serialize)]
struct ContainerOut {
    label: String,
    kind: ContainerKind,
    state: ContainerState,
    mass_g: f64,
    /// Mass fraction per material (base included).
    composition: BTreeMap<String, f64>,
    /// Mass fraction per pigment.
    pigment_fractions: BTreeMap<String, f64>,
    parents: Vec<ParentOut>,
    location: Option<String>,
    made_by: Option<String>,
    created: String,
    version: i64,
}

#[derive(Serialize)]
struct ParentOut {
    from: String,
    taken_g: f64,
}

impl From<&Container> for ContainerOut {
    fn from(c: &Container) -> Self {
        ContainerOut {
            label: c.label.clone(),
            kind: c.kind,
            state: c.state,
            mass_g: c.mass_g,
            composition: c.composition(),
            pigment_fractions: c.pigment_fractions(),
            parents: c
                .parents
                .iter()
                .map(|p| ParentOut {
                    from: p.source.to_string(),
                    taken_g: p.taken_g,
                })
                .collect(),
            location: c.location.clone(),
            made_by: c.made_by.clone(),
            created: c.created.to_rfc3339(),
            version: c.version,
        }
    }
}

fn percent_list(fr: &BTreeMap<String, f64>) -> String {
    if fr.is_empty() {
        return "-".into();
    }
    fr.iter()
        .map(|(k, v)| format!("{k} {}", percent(*v)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A mass fraction shown as a percentage with enough digits for dilutions (1e-6 = 0.0001 %).
fn percent(f: f64) -> String {
    let p = f * 100.0;
    if p == 0.0 {
        "0 %".into()
    } else if p >= 0.1 {
        format!("{p:.3} %")
    } else {
        format!("{p:.3e} %")
    }
}

fn parse_source(s: &str) -> Result<Source> {
    if let Some(rest) = s.strip_prefix(tintlab_store::LOT_SOURCE_PREFIX) {
        let (m, l) = rest
            .split_once(':')
            .with_context(|| format!("'{s}': a lot source is lot:MATERIAL:LOT"))?;
        return Ok(Source::lot(m, l));
    }
    Ok(Source::container(s))
}

fn print_warnings(w: &[String]) {
    for w in w {
        eprintln!("warning: {w}");
    }
}

#[derive(Serialize)]
struct ListOut {
    containers: Vec<ContainerOut>,
}

#[derive(Serialize)]
struct ShowOut {
    container: ContainerOut,
    ancestry: Vec<AncestryNode>,
    children: Vec<ParentOut>,
    history: Vec<HistoryEntry>,
    weighings: Vec<Weighing>,
}

#[derive(Serialize)]
struct RecordedOut {
    weighing_ids: Vec<i64>,
    container: ContainerOut,
    warnings: Vec<String>,
}

pub fn run(args: &StockArgs, ctx: &Context) -> Result<()> {
    match &args.command {
        StockCommand::List { open, kind, json } => {
            let store = open_read_only(&ctx.db)?;
            let kind: Option<ContainerKind> = kind.as_deref().map(str::parse).transpose()?;
            let cs: Vec<Container> = store
                .containers()?
                .into_iter()
                .filter(|c| !*open || c.state == ContainerState::Open)
                .filter(|c| kind.is_none_or(|k| c.kind == k))
                .collect();
            let out = ListOut {
                containers: cs.iter().map(ContainerOut::from).collect(),
            };
            emit(*json, &out, || {
                if cs.is_empty() {
                    return format!("no containers in {}", ctx.db.display());
                }
                let mut s = format!(
                    "{:<16} {:<13} {:<9} {:>12}  {:<36} {}\n",
                    "LABEL", "KIND", "STATE", "MASS", "PIGMENTS", "MADE FROM"
                );
                for c in &cs {
                    let parents = c
                        .parents
                        .iter()
                        .map(|p| format!("{} ({:.4} g)", p.source, p.taken_g))
                        .collect::<Vec<_>>()
                        .join(", ");
                    s.push_str(&format!(
                        "{:<16} {:<13} {:<9} {:>10.4} g  {:<36} {}\n",
                        c.label,
                        c.kind.as_str(),
                        c.state.as_str(),
                        c.mass_g,
                        percent_list(&c.pigment_fractions()),
                        if parents.is_empty() {
                            "-".into()
                        } else {
                            parents
                        }
                    ));
                }
                s.push_str(&format!("{} container(s)", cs.len()));
                s
            })
        }
        StockCommand::Show { label, json } => {
            let store = open_read_only(&ctx.db)?;
            let d = store.container_detail(label)?;
            let weighings = store.weighings_of(label)?;
            let out = ShowOut {
                container: ContainerOut::from(&d.container),
                ancestry: d.ancestry.clone(),
                children: d
                    .children
                    .iter()
                    .map(|p| ParentOut {
                        from: p.source.to_string(),
                        taken_g: p.taken_g,
                    })
                    .collect(),
                history: d.history.clone(),
                weighings,
            };
            emit(*json, &out, || show_text(&d))
        }
        StockCommand::Add(add) => run_add(&add.what, ctx),
        StockCommand::Discard { label, json } => {
            let mut store = open_existing(&ctx.db)?;
            let before = store.container(label)?.mass_g;
            let c = store.discard(label)?;
            emit(*json, &ContainerOut::from(&c), || {
                format!("discarded {} ({before:.4} g thrown away)", c.label)
            })
        }
        StockCommand::Correct {
            weighing_id,
            grams,
            note,
            who,
            json,
        } => {
            let mut store = open_existing(&ctx.db)?;
            let old = store.weighing(*weighing_id)?;
            let r = store.record_correction(&NewCorrection {
                corrects: *weighing_id,
                actual_g: *grams,
                stable: true,
                raw_frames: vec![],
                balance_id: None,
                operator: who.name(ctx),
                note: note.clone(),
            })?;
            print_warnings(&r.warnings);
            let c = store.container(&old.target)?;
            let out = RecordedOut {
                weighing_ids: vec![r.weighing_id],
                container: ContainerOut::from(&c),
                warnings: r.warnings,
            };
            emit(*json, &out, || {
                format!(
                    "weighing {} corrected from {:.4} g to {grams:.4} g (correction {}); {} now holds {:.4} g",
                    weighing_id, old.actual_g, r.weighing_id, c.label, c.mass_g
                )
            })
        }
        StockCommand::Export {
            containers,
            lots,
            force,
        } => {
            if containers.is_none() && lots.is_none() {
                bail!("nothing to export: give --containers PATH and/or --lots PATH");
            }
            let store = open_read_only(&ctx.db)?;
            let mut lines = vec![];
            if lots.is_some() && lots == containers {
                bail!("--lots and --containers are the same file; give two paths");
            }
            let db = [ctx.db.as_path()];
            if let Some(p) = lots {
                let mut csv = Vec::new();
                store.export_lots(&mut csv)?;
                super::write_out(p, *force, &db, &csv)?;
                lines.push(format!("lots written to {}", p.display()));
            }
            if let Some(p) = containers {
                let mut csv = Vec::new();
                store.export_containers(&mut csv)?;
                super::write_out(p, *force, &db, &csv)?;
                lines.push(format!("containers written to {}", p.display()));
            }
            println!("{}", lines.join("\n"));
            Ok(())
        }
        StockCommand::Import {
            containers,
            lots,
            json,
        } => {
            if containers.is_none() && lots.is_none() {
                bail!("nothing to import: give --lots PATH and/or --containers PATH");
            }
            let mut store = open_existing(&ctx.db)?;
            let mut total = ImportSummary::default();
            if let Some(p) = lots {
                let f = std::fs::File::open(p)
                    .with_context(|| format!("cannot read {}", p.display()))?;
                let s = store.import_lots(f, &p.display().to_string())?;
                total.materials_added += s.materials_added;
                total.lots_added += s.lots_added;
                total.skipped_unchanged += s.skipped_unchanged;
                total.warnings.extend(s.warnings);
            }
            if let Some(p) = containers {
                let f = std::fs::File::open(p)
                    .with_context(|| format!("cannot read {}", p.display()))?;
                let s = store.import_containers(f, &p.display().to_string())?;
                total.containers_added += s.containers_added;
                total.skipped_unchanged += s.skipped_unchanged;
            }
            print_warnings(&total.warnings);
            emit(*json, &total, || {
                format!(
                    "imported {} material(s), {} lot(s), {} container(s); {} unchanged row(s) skipped",
                    total.materials_added, total.lots_added, total.containers_added, total.skipped_unchanged
                )
            })
        }
    }
}

fn show_text(d: &ContainerDetail) -> String {
    let c = &d.container;
    let mut s = format!(
        "{} ({}, {}): {:.4} g{}{}\ncreated {}{}\n",
        c.label,
        c.kind,
        c.state,
        c.mass_g,
        c.location
            .as_ref()
            .map(|l| format!(", at {l}"))
            .unwrap_or_default(),
        c.note
            .as_ref()
            .map(|n| format!(" — {n}"))
            .unwrap_or_default(),
        crate::clock::minute(c.created),
        c.made_by
            .as_ref()
            .map(|m| format!(" by {m}"))
            .unwrap_or_default(),
    );
    s.push_str("composition (mass fraction):\n");
    for comp in &c.components {
        s.push_str(&format!(
            "  {:<14} {:>12}  {:.6} g  ({})\n",
            comp.material,
            percent(comp.fraction),
            comp.mass_g,
            comp.kind
        ));
    }
    s.push_str("lineage:\n");
    if d.ancestry.is_empty() {
        s.push_str("  (registered stock, no recorded parents)\n");
    }
    for a in &d.ancestry {
        s.push_str(&format!(
            "  {}{} ({:.4} g taken)\n",
            "  ".repeat(a.depth - 1),
            a.source,
            a.taken_g
        ));
    }
    if !d.children.is_empty() {
        s.push_str("used in:\n");
        for ch in &d.children {
            s.push_str(&format!("  {} ({:.4} g)\n", ch.source, ch.taken_g));
        }
    }
    s.push_str("history:\n");
    for h in &d.history {
        s.push_str(&format!(
            "  {} {:>+12.4} g  {}{}{}\n",
            crate::clock::second(h.created),
            h.delta_g,
            h.kind,
            h.counterpart
                .as_ref()
                .map(|c| format!(" {} {c}", if h.delta_g >= 0.0 { "from" } else { "to" }))
                .unwrap_or_default(),
            h.weighing_id
                .map(|w| format!(" (weighing {w})"))
                .unwrap_or_default(),
        ));
    }
    s.trim_end().to_string()
}

fn run_add(what: &AddCommand, ctx: &Context) -> Result<()> {
    let mut store = open_existing(&ctx.db)?;
    match what {
        AddCommand::Material {
            name,
            kind,
            supplier,
            colour_ref,
            mix_ratio,
            json,
        } => {
            let m = store.add_material(&NewMaterial {
                name: name.clone(),
                kind: kind.parse()?,
                supplier: supplier.clone(),
                colour_ref: colour_ref.clone(),
                mix_ratio_a_per_b: *mix_ratio,
            })?;
            emit(*json, &m, || {
                format!(
                    "added material {} ({}){}",
                    m.name,
                    m.kind,
                    m.mix_ratio_a_per_b
                        .map(|r| format!(", mix ratio {r}:1 part A : part B by mass"))
                        .unwrap_or_default()
                )
            })
        }
        AddCommand::Lot {
            material,
            lot_number,
            received,
            expiry,
            into,
            grams,
            who,
            json,
        } => {
            let received = received.unwrap_or_else(crate::clock::today);
            let new_lot = NewLot {
                material: material.clone(),
                lot_number: lot_number.clone(),
                received,
                expiry: *expiry,
            };
            // Lot and filling in one transaction would need a combined API; check the fill first
            // so that a bad mass is refused before the lot is stored.
            if let Some(g) = grams {
                if !g.is_finite() || *g <= 0.0 {
                    bail!("--grams is {g}; it must be a finite number of grams > 0");
                }
            }
            if let Some(label) = into {
                if let Ok(c) = store.container(label) {
                    if c.kind != ContainerKind::BaseStock || c.state != ContainerState::Open {
                        bail!("'{label}' is a {} container ({}); fill an open base_stock container or a new label", c.kind, c.state);
                    }
                }
            }
            let (lot, mut warnings) = store.add_lot(&new_lot)?;
            let mut filled = None;
            if let (Some(label), Some(g)) = (into, grams) {
                let r = store.record_weighing(&NewWeighing::simple(
                    Source::lot(&lot.material, &lot.lot_number),
                    Target::new_or_existing(label, ContainerKind::BaseStock),
                    *g,
                    who.name(ctx),
                ))?;
                // The expiry warning was already given for the lot itself.
                warnings.extend(
                    r.warnings
                        .into_iter()
                        .filter(|w| !warnings_contains_expiry(w)),
                );
                filled = Some(store.container(label)?);
            }
            print_warnings(&warnings);
            #[derive(Serialize)]
            struct Out {
                lot: Lot,
                container: Option<ContainerOut>,
                warnings: Vec<String>,
            }
            let out = Out {
                lot: lot.clone(),
                container: filled.as_ref().map(ContainerOut::from),
                warnings,
            };
            emit(*json, &out, || {
                let mut s = format!(
                    "received lot {} of {} on {}{}",
                    lot.lot_number,
                    lot.material,
                    lot.received,
                    lot.expiry
                        .map(|e| format!(", expires {e}"))
                        .unwrap_or_default()
                );
                if let Some(c) = &filled {
                    s.push_str(&format!("\n{} now holds {:.4} g", c.label, c.mass_g));
                }
                s
            })
        }
        AddCommand::MasterBatch {
            label,
            pigment,
            pigment_g,
            base,
            base_g,
            location,
            who,
            json,
        } => {
            let (material, lot) = pigment
                .split_once(':')
                .with_context(|| format!("--pigment '{pigment}': give MATERIAL:LOT"))?;
            let mut target = Target::new_or_existing(label, ContainerKind::MasterBatch);
            if let Some(spec) = target.create.as_mut() {
                spec.location = location.clone();
            }
            if store.container(label).is_ok() {
                bail!("a container labelled '{label}' already exists; a master batch needs a new label");
            }
            let op = who.name(ctx);
            let rs = store.record_weighings(&[
                NewWeighing::simple(Source::lot(material, lot), target, *pigment_g, op.clone()),
                NewWeighing::simple(
                    Source::container(base),
                    Target::existing(label),
                    *base_g,
                    op,
                ),
            ])?;
            let warnings: Vec<String> = rs.iter().flat_map(|r| r.warnings.clone()).collect();
            print_warnings(&warnings);
            let c = store.container(label)?;
            let out = RecordedOut {
                weighing_ids: rs.iter().map(|r| r.weighing_id).collect(),
                container: ContainerOut::from(&c),
                warnings,
            };
            emit(*json, &out, || {
                format!(
                    "made master batch {}: {:.4} g, {}",
                    c.label,
                    c.mass_g,
                    percent_list(&c.pigment_fractions())
                )
            })
        }
        AddCommand::Weighing {
            from,
            into,
            grams,
            kind,
            seen_g,
            who,
            json,
        } => {
            let mut source = parse_source(from)?;
            if let (Source::Container { seen_mass_g, .. }, Some(g)) = (&mut source, seen_g) {
                *seen_mass_g = Some(*g);
            }
            let target = match kind {
                Some(k) => Target::new_or_existing(into, k.parse()?),
                None => Target::existing(into),
            };
            let r = store.record_weighing(&NewWeighing::simple(
                source,
                target,
                *grams,
                who.name(ctx),
            ))?;
            print_warnings(&r.warnings);
            let c = store.container(into)?;
            let out = RecordedOut {
                weighing_ids: vec![r.weighing_id],
                container: ContainerOut::from(&c),
                warnings: r.warnings,
            };
            emit(*json, &out, || {
                format!(
                    "weighing {}: {grams:.4} g from {from} into {}{}; it now holds {:.4} g ({})",
                    r.weighing_id,
                    c.label,
                    if r.target_created { " (new)" } else { "" },
                    c.mass_g,
                    percent_list(&c.pigment_fractions())
                )
            })
        }
        AddCommand::Container {
            label,
            kind,
            mass_g,
            composition,
            remainder,
            location,
            who,
            json,
        } => {
            let fractions = tintlab_store::csv_io::parse_composition(composition)
                .map_err(|e| anyhow::anyhow!("--composition: {e}"))?;
            let spec = NewContainer {
                kind: kind.parse()?,
                location: location.clone(),
                made_by: Some(who.name(ctx)),
                note: None,
            };
            let c = store.add_container(
                label,
                &spec,
                Some(&OpeningContents {
                    mass_g: *mass_g,
                    fractions,
                    remainder: remainder.clone(),
                }),
            )?;
            emit(*json, &ContainerOut::from(&c), || {
                format!(
                    "registered {} ({}): {:.4} g, {}",
                    c.label,
                    c.kind,
                    c.mass_g,
                    percent_list(&c.composition())
                )
            })
        }
    }
}

fn warnings_contains_expiry(w: &str) -> bool {
    w.contains("expired on")
}
