//! `tintlab sheet`: printed mixing protocols, completed records and container labels
//! from a plan JSON (`tintlab plan --out`). Lot numbers come from the lab database when the
//! global `--db LAB` is given; the parts' predicted appearance from `--pigments SET.json` or the
//! lab's stored pigment set. The TUI's Plan screen prints through the same functions.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _, Result};
use clap::{Args, Subcommand};
use tintlab_dilution::Plan;
use tintlab_model::PigmentSet;
use tintlab_sheet::{LabelTemplate, Paper, ProtocolTemplate, SheetInfo};

use super::Context;

#[derive(Debug, Args)]
pub struct SheetArgs {
    #[command(subcommand)]
    pub command: SheetCommand,
}

#[derive(Debug, Args)]
pub struct Common {
    /// The plan JSON written by `tintlab plan --out`.
    #[arg(value_name = "PLAN")]
    pub plan: PathBuf,
    /// Where to write the PDF.
    #[arg(long, value_name = "FILE.pdf")]
    pub out: PathBuf,
    /// Replace --out if it exists.
    #[arg(long)]
    pub force: bool,
    /// Layout template (TOML; default: the built-in copy of templates/protocol.toml or
    /// templates/labels-a4.toml / labels-letter.toml).
    #[arg(long, value_name = "FILE.toml")]
    pub template: Option<PathBuf>,
    /// Paper size, a4 or letter (default: the template's).
    #[arg(long, value_name = "SIZE")]
    pub paper: Option<String>,
    /// Batch id printed in the header and in every label id (default: the plan file's name).
    #[arg(long, value_name = "ID")]
    pub batch: Option<String>,
    /// Plan date, YYYY-MM-DD (default: the plan file's modification date).
    #[arg(long, value_name = "DATE")]
    pub date: Option<String>,
    /// Who makes the containers (printed on labels; blank line if not given).
    #[arg(long, value_name = "NAME")]
    pub maker: Option<String>,
}

/// Where the parts' predicted appearance comes from.
#[derive(Debug, Args)]
pub struct Predict {
    /// The pigment set (JSON) that predicts each part's colour swatch, CIELab and mean free
    /// paths (default with --db LAB: the lab's stored pigment set; without either, the sheet
    /// says no prediction is available).
    #[arg(long, value_name = "SET.json")]
    pub pigments: Option<PathBuf>,
    /// With --db LAB: the name of the stored pigment set to use (default: the newest stored,
    /// the one the TUI uses).
    #[arg(long, value_name = "NAME")]
    pub pigment_set: Option<String>,
    /// Illuminant of the prediction: D65, D50, A or a blackbody temperature such as 4700K.
    #[arg(long, default_value = "D65")]
    pub illuminant: String,
    /// Observer of the prediction: 2 (CIE 1931) or 10 (CIE 1964).
    #[arg(long, default_value = "2")]
    pub observer: String,
}

#[derive(Debug, Subcommand)]
pub enum SheetCommand {
    /// The mixing protocol to work from (lots from the global --db LAB when given).
    Protocol {
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        predict: Predict,
    },
    /// The completed record, filled in from recorded weighings.
    Record {
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        predict: Predict,
        /// Recorded weighings: a JSON list of {"step", "input", "actual_g", "time", "operator",
        /// "reoptimised", "note"} (the bench writes it).
        #[arg(long, value_name = "WEIGHINGS.json")]
        weighings: Option<PathBuf>,
    },
    /// A sheet of container labels with a QR code of each label id.
    Labels(Common),
}

fn read_plan(path: &Path) -> Result<Plan> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the plan {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| {
        let is_recipe = serde_json::from_str::<serde_json::Value>(&text)
            .is_ok_and(|v| v.get("fractions").is_some() && v.get("steps").is_none());
        if is_recipe {
            format!(
                "{} is a recipe, not a plan: plan it first (`tintlab plan {} --out PLAN.json`), then print the plan",
                path.display(),
                path.display()
            )
        } else {
            format!(
                "{} is not a plan JSON (make one with `tintlab plan RECIPES --out PLAN.json`)",
                path.display()
            )
        }
    })
}

fn info(c: &Common, config: &crate::config::Config) -> Result<SheetInfo> {
    let batch = match &c.batch {
        Some(b) => b.clone(),
        None => tintlab_dilution::batch_id(&crate::bench::plan_name(&c.plan)),
    };
    let plan_date = match &c.date {
        Some(d) => chrono::NaiveDate::parse_from_str(d.trim(), "%Y-%m-%d")
            .map(|day| day.format("%Y-%m-%d").to_string())
            .map_err(|_| {
                anyhow::anyhow!(
                    "--date {d}: not a calendar date; write YYYY-MM-DD, e.g. 2026-12-21"
                )
            })?,
        None => std::fs::metadata(&c.plan)
            .and_then(|m| m.modified())
            .map(|t| {
                crate::clock::local(chrono::DateTime::<chrono::Utc>::from(t))
                    .format("%Y-%m-%d")
                    .to_string()
            })
            .unwrap_or_default(),
    };
    let paper = crate::config::pick(c.paper.as_deref(), config.paper.as_deref())
        .as_deref()
        .map(Paper::parse)
        .transpose()?;
    Ok(SheetInfo {
        batch,
        plan_date,
        printed: crate::clock::today().to_string(),
        maker: c.maker.clone().unwrap_or_default(),
        lots: BTreeMap::new(),
        lots_note: None,
        paper,
        predictions: None,
        prediction_note: None,
    })
}

/// The lab's pigment set: `name`, else the newest stored (the one the TUI uses).
pub(crate) fn stored_pigment_set(
    store: &tintlab_store::Store,
    name: Option<&str>,
) -> Result<Option<PigmentSet>> {
    let json = match name {
        Some(n) => Some(store.pigment_set(n).with_context(|| {
            format!("no pigment set named '{n}' in {}", store.path().display())
        })?),
        None => {
            let mut st = store
                .connection()
                .prepare("SELECT pigment_set_json FROM pigment_sets ORDER BY id DESC LIMIT 1")?;
            let mut rows = st.query_map([], |r| r.get::<_, String>(0))?;
            match rows.next() {
                Some(t) => Some(serde_json::from_str(&t?)?),
                None => None,
            }
        }
    };
    json.map(|j| {
        serde_json::from_value::<PigmentSet>(j)
            .context("the lab's stored pigment set is not a readable pigment set JSON")
    })
    .transpose()
}

/// The parts' predicted appearance through the forward model of `data_dir` (the shipped
/// reflectance tables) and the colour pipeline.
pub(crate) fn predictions(
    plan: &Plan,
    set: &PigmentSet,
    illuminant: &str,
    observer: &str,
    data_dir: &Path,
) -> Result<tintlab_sheet::Predictions> {
    let model = tintlab_fit::forward::default_model(data_dir)
        .context("loading the forward model's reflectance tables")?;
    predictions_with(plan, set, model.as_ref(), illuminant, observer)
}

/// The parts' predicted appearance through `model` and the colour pipeline.
fn predictions_with(
    plan: &Plan,
    set: &PigmentSet,
    model: &dyn tintlab_fit::forward::ForwardModel,
    illuminant: &str,
    observer: &str,
) -> Result<tintlab_sheet::Predictions> {
    use tintlab_edit::tintlab_color::{ColorPipeline, Illuminant, Observer};
    let il: Illuminant = illuminant.parse()?;
    let ob: Observer = observer.parse()?;
    let pipeline = ColorPipeline::with_defaults(il, ob).context("loading the colour tables")?;
    Ok(tintlab_sheet::predict_parts(
        plan,
        set,
        model,
        &pipeline,
        &format!("{il}, {}", ob.label()),
    )?)
}

/// Fill `info`'s predictions from `--pigments`, else the lab's set (with --db), else a note.
fn predict_into(info: &mut SheetInfo, plan: &Plan, p: &Predict, ctx: &Context) -> Result<()> {
    let set = match &p.pigments {
        Some(path) => Some(PigmentSet::read(path)?),
        None if ctx.db_explicit => {
            let store = super::db::open_read_only(&ctx.db)?;
            let set = stored_pigment_set(&store, p.pigment_set.as_deref())?;
            if set.is_none() {
                info.prediction_note = Some(format!(
                    "No prediction available: {} holds no pigment set (pass --pigments SET.json).",
                    ctx.db.display()
                ));
            }
            set
        }
        None => {
            info.prediction_note = Some(
                "No prediction available: no pigment set given (pass --pigments SET.json, or --db LAB with a stored pigment set).".into(),
            );
            None
        }
    };
    if let Some(set) = set {
        info.predictions = Some(
            predictions_with(
                plan,
                &set,
                super::pigments::model()?.as_ref(),
                &p.illuminant,
                &p.observer,
            )
            .with_context(|| format!("predicting the parts with pigment set '{}'", set.name))?,
        );
    }
    Ok(())
}

fn protocol_template(c: &Common) -> Result<ProtocolTemplate> {
    Ok(match &c.template {
        Some(p) => ProtocolTemplate::load(p)?,
        None => ProtocolTemplate::builtin(),
    })
}

fn lots_from_db(plan: &Plan, db: &Path) -> Result<BTreeMap<String, Vec<String>>> {
    let store = super::db::open_read_only(db)?;
    lots_from_store(plan, &store)
}

/// Lots (base, catalyst) and master-batch containers from the lab, per plan material id.
pub(crate) fn lots_from_store(
    plan: &Plan,
    store: &tintlab_store::Store,
) -> Result<BTreeMap<String, Vec<String>>> {
    use tintlab_store::{ContainerKind, ContainerState, MaterialKind};
    let today = crate::clock::today();
    let lots = store.lots()?;
    let containers = store.containers()?;
    let mut out = BTreeMap::new();
    for m in &plan.materials {
        let found: Vec<String> = if m.id == "base" || m.id == "catalyst" {
            let kind = if m.id == "base" {
                MaterialKind::BaseA
            } else {
                MaterialKind::CatalystB
            };
            lots.iter()
                .filter(|l| l.material_kind == kind && !l.is_expired_on(today))
                .map(|l| format!("{} lot {}", l.material, l.lot_number))
                .collect()
        } else if let Some(pig) = m.id.strip_prefix("master:") {
            containers
                .iter()
                .filter(|c| c.kind == ContainerKind::MasterBatch && c.state == ContainerState::Open)
                .filter(|c| c.pigment_fractions().contains_key(pig))
                .map(|c| format!("{} ({:.2} g)", c.label, c.mass_g))
                .collect()
        } else {
            Vec::new()
        };
        out.insert(m.id.clone(), found);
    }
    Ok(out)
}

pub fn run(args: &SheetArgs, ctx: &Context) -> Result<()> {
    let (common, pdf) = match &args.command {
        SheetCommand::Protocol { common: c, predict } => {
            let plan = read_plan(&c.plan)?;
            let tpl = protocol_template(c)?;
            let mut info = info(c, &ctx.config)?;
            predict_into(&mut info, &plan, predict, ctx)?;
            if ctx.db_explicit {
                info.lots = lots_from_db(&plan, &ctx.db)?;
                if info.lots.values().any(|l| l.is_empty()) {
                    info.lots_note = Some(format!(
                        "Blank lot fields: {} has no open lot or master batch for that material.",
                        ctx.db.display()
                    ));
                }
            } else {
                info.lots_note = Some("Lot fields are blank: no lab database given (pass --db LAB to print the lots on the shelf).".into());
            }
            (c, tintlab_sheet::render_protocol(&plan, &tpl, &info)?)
        }
        SheetCommand::Record {
            common: c,
            predict,
            weighings,
        } => {
            let plan = read_plan(&c.plan)?;
            let tpl = protocol_template(c)?;
            let mut info = info(c, &ctx.config)?;
            predict_into(&mut info, &plan, predict, ctx)?;
            let recorded = match weighings {
                Some(p) => {
                    let text = std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?;
                    tintlab_sheet::parse_recorded(&text, &plan).with_context(|| format!("in {}", p.display()))?
                }
                None => bail!("no recorded weighings: pass --weighings WEIGHINGS.json (a JSON list of {{\"step\", \"input\", \"actual_g\", \"time\", \"operator\"}})"),
            };
            // Recorded times are stored UTC; the sheet prints the lab's local time of day.
            let recorded: Vec<_> = recorded
                .into_iter()
                .map(|mut w| {
                    if let Ok(t) = chrono::DateTime::parse_from_rfc3339(&w.time) {
                        w.time = crate::clock::local(t.with_timezone(&chrono::Utc)).to_rfc3339();
                    }
                    w
                })
                .collect();
            (
                c,
                tintlab_sheet::render_record(&plan, &tpl, &info, &recorded)?,
            )
        }
        SheetCommand::Labels(c) => {
            let plan = read_plan(&c.plan)?;
            let info = info(c, &ctx.config)?;
            let tpl = match &c.template {
                Some(p) => LabelTemplate::load(p)?,
                None => LabelTemplate::builtin(info.paper.unwrap_or(Paper::A4)),
            };
            (c, tintlab_sheet::render_labels(&plan, &tpl, &info)?)
        }
    };
    let mut inputs = vec![common.plan.as_path()];
    inputs.extend(common.template.as_deref());
    super::write_out(&common.out, common.force, &inputs, &pdf)?;
    println!("wrote {} ({} bytes)", common.out.display(), pdf.len());
    Ok(())
}
