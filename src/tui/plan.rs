//! The Plan screen's batch building and printing (screen 7): pick recipes from the lab
//! and their part masses, plan the batch with the dilution planner on a worker thread, look at
//! the merged tree and steps, save the plan to the lab (the bench then weighs it), and print the
//! mixing protocol and the container labels as PDF into `sheets/` beside the lab database.
//!
//! [`apply`] is the pure state change (it returns effects); [`run_effect`] and [`poll`] are the
//! session's side (database, worker, files).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{bail, Context as _, Result};
use tintlab_dilution::{BatchItem, Plan, PlanRequest, ShelfStock};
use tintlab_store::{ContainerKind, ContainerState, PlanStatus};

use super::action::{Action, Screen};
use super::app::{App, Effect};
use super::session::Session;
use super::worker::Job;

/// A new recipe's part mass, g, and the step of `+` / `-`.
pub const DEFAULT_PART_MASS_G: f64 = 150.0;
pub const PART_MASS_STEP_G: f64 = 50.0;
pub const MIN_PART_MASS_G: f64 = 50.0;
pub const MAX_PART_MASS_G: f64 = 5000.0;

/// A plan made on this screen, not necessarily saved yet.
#[derive(Debug, Clone)]
pub struct BuiltPlan {
    pub name: String,
    pub plan: Plan,
    /// The planner's time, s.
    pub seconds: f64,
    /// The lab's id once saved.
    pub saved_id: Option<i64>,
}

/// Where a plan's sheets were written.
#[derive(Debug, Clone, PartialEq)]
pub struct Printed {
    pub plan: String,
    pub protocol: PathBuf,
    pub labels: PathBuf,
    /// Whether the protocol carries the predicted colour swatches (a pigment set was in use).
    pub predicted: bool,
}

#[derive(Debug, Clone, Default)]
pub struct PlanState {
    /// The batch builder is open (the recipe picker replaces the stored plans' list).
    pub building: bool,
    /// Cursor in the lab's recipes.
    pub cursor: usize,
    /// Picked recipes (index into the lab's recipes) and their part mass, g.
    pub picked: BTreeMap<usize, f64>,
    /// The planner is running on the worker.
    pub planning: bool,
    /// The sheets are being rendered on the worker.
    pub printing: bool,
    pub built: Option<BuiltPlan>,
    /// Why the last planning failed.
    pub error: Option<String>,
    /// Selected step of the built plan.
    pub step: usize,
    /// Every print of this session, newest last.
    pub printed: Vec<Printed>,
}

impl PlanState {
    /// The last print of the plan named `name`.
    pub fn printed_for(&self, name: &str) -> Option<&Printed> {
        self.printed.iter().rev().find(|p| p.plan == name)
    }
}

/// Work for the session.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanEffect {
    /// Plan these (recipe index, part mass g) on the worker.
    Plan(Vec<(usize, f64)>),
    CancelPlanning,
    /// Save the built plan to the lab.
    Save,
    /// Print the built plan (`None`) or the stored plan at this index.
    Print(Option<usize>),
}

/// What the worker sends back: a planned batch (with the planner's time, s) or printed sheets.
#[derive(Debug, Clone)]
pub enum PlanOutcome {
    Planned(Result<Box<(Plan, f64)>, String>),
    Printed(Result<Printed, String>),
}

/// The Plan screen's keys, for the help overlay.
pub fn keys() -> Vec<(Action, &'static str)> {
    vec![
        (Action::Up, "previous plan (builder: previous recipe)"),
        (Action::Down, "next plan (builder: next recipe)"),
        (Action::Left, "previous step"),
        (Action::Right, "next step"),
        (
            Action::Select,
            "weigh this plan at the bench (builder: pick / unpick the recipe)",
        ),
        (Action::NewBatch, "open / close the batch builder"),
        (Action::MoreMass, "builder: part mass + 50 g"),
        (Action::LessMass, "builder: part mass - 50 g"),
        (
            Action::PlanBatch,
            "builder: plan the picked recipes (in the background)",
        ),
        (Action::SaveResult, "builder: save the plan to the lab"),
        (
            Action::Print,
            "print the protocol and labels (PDF into sheets/ beside the lab)",
        ),
        (Action::CancelJob, "cancel the planning"),
        (Action::Back, "close the batch builder"),
    ]
}

/// A planning or printing job is running.
fn busy(app: &App) -> bool {
    app.batch.planning || app.batch.printing
}

fn say(app: &mut App, m: impl Into<String>) -> Option<Vec<Effect>> {
    app.message = Some(m.into());
    Some(vec![])
}

/// The Plan screen's actions; `None` leaves the action to the app.
pub fn apply(app: &mut App, action: &Action) -> Option<Vec<Effect>> {
    if app.help || app.screen != Screen::Plan {
        return None;
    }
    let n_recipes = app.lab.recipes.len();
    match action {
        Action::NewBatch => {
            app.batch.building = !app.batch.building;
            app.batch.cursor = app.batch.cursor.min(n_recipes.saturating_sub(1));
            if app.batch.building && n_recipes == 0 {
                return say(
                    app,
                    "the lab has no recipes yet: compute one on the Targets screen or store one with the editor",
                );
            }
            Some(vec![])
        }
        Action::Print | Action::PlanBatch if busy(app) => say(
            app,
            "the planner or the printer is still working; x cancels it",
        ),
        Action::Print if !app.batch.building => {
            if app.lab.plans.get(app.plan_selected).is_none() {
                return say(app, "no plan to print");
            }
            Some(vec![Effect::Plan(PlanEffect::Print(Some(
                app.plan_selected,
            )))])
        }
        Action::CancelJob if busy(app) => Some(vec![Effect::Plan(PlanEffect::CancelPlanning)]),
        _ if !app.batch.building => None,
        Action::Up | Action::Down => {
            if n_recipes > 0 {
                let d: i64 = if *action == Action::Up { -1 } else { 1 };
                app.batch.cursor =
                    (app.batch.cursor as i64 + d).clamp(0, n_recipes as i64 - 1) as usize;
            }
            Some(vec![])
        }
        Action::Left | Action::Right => {
            let n = app.batch.built.as_ref().map_or(0, |b| b.plan.steps.len());
            if n > 0 {
                let d: i64 = if *action == Action::Left { -1 } else { 1 };
                app.batch.step = (app.batch.step as i64 + d).clamp(0, n as i64 - 1) as usize;
            }
            Some(vec![])
        }
        Action::Select => {
            if n_recipes > 0 {
                let c = app.batch.cursor;
                if app.batch.picked.remove(&c).is_none() {
                    app.batch.picked.insert(c, DEFAULT_PART_MASS_G);
                }
            }
            Some(vec![])
        }
        Action::MoreMass | Action::LessMass => {
            if n_recipes > 0 {
                let d = if *action == Action::MoreMass {
                    PART_MASS_STEP_G
                } else {
                    -PART_MASS_STEP_G
                };
                let m = app
                    .batch
                    .picked
                    .entry(app.batch.cursor)
                    .or_insert(DEFAULT_PART_MASS_G);
                *m = (*m + d).clamp(MIN_PART_MASS_G, MAX_PART_MASS_G);
            }
            Some(vec![])
        }
        Action::PlanBatch => {
            if app.batch.picked.is_empty() {
                return say(app, "pick recipes first (Enter), then g plans them");
            }
            app.batch.planning = true;
            app.batch.error = None;
            let items = app.batch.picked.iter().map(|(i, m)| (*i, *m)).collect();
            Some(vec![Effect::Plan(PlanEffect::Plan(items))])
        }
        Action::SaveResult => match &app.batch.built {
            None => say(app, "plan the batch first (g)"),
            Some(b) if b.saved_id.is_some() => {
                let m = format!(
                    "{} is already saved as plan #{}",
                    b.name,
                    b.saved_id.unwrap()
                );
                say(app, m)
            }
            Some(_) => Some(vec![Effect::Plan(PlanEffect::Save)]),
        },
        Action::Print => match &app.batch.built {
            None => say(app, "plan the batch first (g), then P prints it"),
            Some(_) => Some(vec![Effect::Plan(PlanEffect::Print(None))]),
        },
        Action::Back => {
            app.batch.building = false;
            Some(vec![])
        }
        _ => None,
    }
}

/// A plan name no stored plan has: "batch YYYY-MM-DD" plus a number when needed.
fn fresh_name(app: &App, today: &str) -> String {
    let taken: BTreeSet<&str> = app
        .lab
        .plans
        .iter()
        .map(|p| p.summary.name.as_str())
        .collect();
    let base = format!("batch {today}");
    (1..)
        .map(|k| {
            if k == 1 {
                base.clone()
            } else {
                format!("{base} #{k}")
            }
        })
        .find(|n| !taken.contains(n.as_str()))
        .expect("an unused name")
}

/// The batch request: the picked recipes, the lab's open dilutions as shelf stock, the pigment
/// set's cure limit and pigments.
fn request(s: &Session, items: &[(usize, f64)], today: &str) -> Result<PlanRequest> {
    let mut req = PlanRequest::new(&[], 0.0, 1);
    for &(i, mass) in items {
        let recipe = s
            .app
            .lab
            .recipes
            .get(i)
            .cloned()
            .context("the picked recipe is gone (the lab was reloaded); pick again")?;
        req.items.push(BatchItem {
            recipe,
            part_mass_g: mass,
            count: 1,
        });
    }
    if let Some(set) = s.app.lab.pigment_set_in_use() {
        req.rules.max_total_fraction = set.max_total_fraction;
        req.known_pigments = Some(set.pigment_names().into_iter().map(String::from).collect());
    }
    req.stock = s
        .app
        .lab
        .containers
        .iter()
        .filter(|c| c.state == ContainerState::Open && c.kind == ContainerKind::Dilution)
        .map(|c| ShelfStock {
            label: c.label.clone(),
            fractions: c.pigment_fractions(),
            mass_g: c.mass_g,
            expiry: None,
        })
        .collect();
    req.today = Some(today.to_string());
    Ok(req)
}

pub fn run_effect(s: &mut Session, e: PlanEffect) -> Result<()> {
    match e {
        PlanEffect::Plan(items) => {
            let today = s.app.lab.today.to_string();
            let req = match request(s, &items, &today) {
                Ok(r) => r,
                Err(e) => {
                    s.app.batch.planning = false;
                    return Err(e);
                }
            };
            let n = req.items.len();
            s.plan_job = Some(Job::spawn(format!("planning {n} recipes"), move || {
                let t = Instant::now();
                PlanOutcome::Planned(
                    tintlab_dilution::plan(&req)
                        .map(|p| Box::new((p, t.elapsed().as_secs_f64())))
                        .map_err(|e| e.to_string()),
                )
            }));
            s.app.message = Some(format!(
                "planning {n} recipes in the background (x cancels)"
            ));
        }
        PlanEffect::CancelPlanning => {
            if let Some(j) = s.plan_job.take() {
                j.cancel();
            }
            let what = if s.app.batch.printing {
                "printing"
            } else {
                "planning"
            };
            s.app.batch.planning = false;
            s.app.batch.printing = false;
            s.app.message = Some(format!("{what} cancelled"));
        }
        PlanEffect::Save => {
            let Some(b) = s.app.batch.built.clone() else {
                bail!("nothing to save: plan the batch first");
            };
            let id = s
                .store
                .save_plan(&b.name, &serde_json::to_value(&b.plan)?, PlanStatus::Active)
                .context("the plan was NOT saved")?;
            s.reload()?;
            if let Some(built) = s.app.batch.built.as_mut() {
                built.saved_id = Some(id);
            }
            if let Some(i) = s.app.lab.plans.iter().position(|p| p.summary.id == id) {
                s.app.plan_selected = i;
                s.app.step_selected = 0;
            }
            s.app.message = Some(format!(
                "saved as plan #{id} \"{}\"; the Bench screen weighs it",
                b.name
            ));
            tracing::info!(plan = id, name = %b.name, "plan saved from the TUI");
        }
        PlanEffect::Print(which) => {
            let (name, plan) = match which {
                None => {
                    let b = s
                        .app
                        .batch
                        .built
                        .as_ref()
                        .context("nothing to print: plan the batch first")?;
                    (b.name.clone(), b.plan.clone())
                }
                Some(i) => {
                    let e = s.app.lab.plans.get(i).context("no such plan")?;
                    let plan = e.plan.clone().with_context(|| {
                        e.plan_error
                            .clone()
                            .unwrap_or_else(|| "the plan cannot be read".into())
                    })?;
                    (e.summary.name.clone(), plan)
                }
            };
            let job = print_job(s, &name, plan)?;
            s.app.batch.printing = true;
            s.app.message = Some(format!("printing {name} in the background…"));
            s.plan_job = Some(job);
        }
    }
    Ok(())
}

/// Where the sheets go: `sheets/` beside the lab database.
pub fn sheets_dir(db: &Path) -> PathBuf {
    db.parent()
        .map(Path::to_path_buf)
        .unwrap_or_default()
        .join("sheets")
}

/// A file name from a plan name: letters, digits, `-` and `_` kept, the rest `-`.
fn file_stem(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '-'
            }
        })
        .collect();
    let s = s.trim_matches('-').to_string();
    if s.is_empty() {
        "plan".into()
    } else {
        s
    }
}

/// Gather what the sheets print from the lab (lots, pigment set) on the UI thread, then render
/// the protocol (with the predicted swatches) and the labels on the worker.
fn print_job(s: &Session, name: &str, plan: Plan) -> Result<Job<PlanOutcome>> {
    let dir = sheets_dir(s.store.path());
    let today = s.app.lab.today.to_string();
    let mut info = tintlab_sheet::SheetInfo {
        batch: tintlab_dilution::batch_id(name),
        plan_date: today.clone(),
        printed: today,
        maker: s.app.operator.clone(),
        lots: crate::cli::sheet::lots_from_store(&plan, &s.store)?,
        ..Default::default()
    };
    if info.lots.values().any(|l| l.is_empty()) {
        info.lots_note = Some(format!(
            "Blank lot fields: {} has no open lot or master batch for that material.",
            s.store.path().display()
        ));
    }
    let set = s.app.lab.pigment_set_in_use().cloned();
    let data_dir = s.data_dir.clone();
    let name = name.to_string();
    Ok(Job::spawn(format!("printing {name}"), move || {
        PlanOutcome::Printed(
            write_sheets(&dir, &name, &plan, info, set.as_ref(), &data_dir)
                .map_err(|e| crate::errors::chain_text(&e)),
        )
    }))
}

/// Write `<stem>-protocol.pdf` and `<stem>-labels.pdf` into `dir`.
fn write_sheets(
    dir: &Path,
    name: &str,
    plan: &Plan,
    mut info: tintlab_sheet::SheetInfo,
    set: Option<&tintlab_model::PigmentSet>,
    data_dir: &Path,
) -> Result<Printed> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create the sheets folder {}", dir.display()))?;
    match set {
        Some(set) => {
            info.predictions = Some(
                crate::cli::sheet::predictions(plan, set, "D65", "2", data_dir).with_context(
                    || format!("predicting the parts with pigment set '{}'", set.name),
                )?,
            )
        }
        None => {
            info.prediction_note =
                Some("No prediction available: the lab has no pigment set.".into())
        }
    }
    let stem = file_stem(name);
    let protocol = dir.join(format!("{stem}-protocol.pdf"));
    let labels = dir.join(format!("{stem}-labels.pdf"));
    let tpl = tintlab_sheet::ProtocolTemplate::builtin();
    let pdf = tintlab_sheet::render_protocol(plan, &tpl, &info)?;
    // The app's own sheets of this plan: printing again replaces them (atomically).
    crate::cli::write_out(&protocol, true, &[], &pdf)?;
    let ltpl = tintlab_sheet::LabelTemplate::builtin(tintlab_sheet::Paper::A4);
    let pdf = tintlab_sheet::render_labels(plan, &ltpl, &info)?;
    crate::cli::write_out(&labels, true, &[], &pdf)?;
    Ok(Printed {
        plan: name.to_string(),
        protocol,
        labels,
        predicted: info.predictions.is_some(),
    })
}

/// Take in the worker's result; with `wait`, block up to that long for it (tests).
pub fn poll(s: &mut Session, wait: Option<Duration>) {
    let Some(job) = &s.plan_job else { return };
    let done = match wait {
        Some(t) => job.wait(t),
        None => job.poll(),
    };
    let Some(outcome) = done else { return };
    s.plan_job = None;
    match outcome {
        PlanOutcome::Planned(Ok(planned)) => {
            let (plan, seconds) = *planned;
            s.app.batch.planning = false;
            let name = fresh_name(&s.app, &s.app.lab.today.to_string());
            s.app.message = Some(format!(
                "planned {name}: {} steps, {} weighings in {:.2} s; s saves it, P prints it",
                plan.steps.len(),
                plan.weighings,
                seconds
            ));
            s.app.batch.step = 0;
            s.app.batch.built = Some(BuiltPlan {
                name,
                plan,
                seconds,
                saved_id: None,
            });
        }
        PlanOutcome::Planned(Err(e)) => {
            s.app.batch.planning = false;
            s.app.message = Some(format!("the planner refused the batch: {e}"));
            s.app.batch.error = Some(e);
        }
        PlanOutcome::Printed(Ok(p)) => {
            s.app.batch.printing = false;
            s.app.message = Some(format!(
                "printed {}: {} and {}",
                p.plan,
                p.protocol.display(),
                p.labels.display()
            ));
            tracing::info!(plan = %p.plan, protocol = %p.protocol.display(), labels = %p.labels.display(), "sheets printed from the TUI");
            s.app.batch.printed.push(p);
        }
        PlanOutcome::Printed(Err(e)) => {
            s.app.batch.printing = false;
            s.app.message = Some(format!("the sheets were NOT printed: {e}"));
        }
    }
}
