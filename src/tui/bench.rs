//! The bench screen's logic: it drives the bench workflow machine of `tintlab-bench` (the same
//! one the headless runner uses) over the plan the screen shows. Key presses and balance readings
//! become machine events; the machine's effects become the session's work: tare, record the
//! confirmed weighing in one transaction (the runner's [`crate::bench::new_weighing`] and
//! [`crate::bench::commit_weighing`]), and re-optimise a stuck step on a worker thread. The
//! machine is rebuilt from the recorded weighings whenever the database and it disagree (a new
//! plan picked, another writer), so a restart resumes at the same addition. A decision on a
//! re-optimisation proposal is recorded as its own row the moment its key is pressed.

use std::time::Duration;

use tintlab_bench::{Effect as MachineEffect, Event, Key, Machine, Phase, Proposal, ProposalState};
use tintlab_dilution::{Input, Plan, SourceKind, Step, StepKind};
use tintlab_store::{
    BenchDecision, Container, ContainerKind, ContainerState, Lot, MaterialKind, NewDecision,
    NewWeighing, PlanProgress, Source,
};

use super::action::{Action, Screen};
use super::app::{App, Effect};
use super::session::Session;
use super::worker::Job;

/// The bench screen's state: the machine over the bench plan.
#[derive(Debug, Clone, Default)]
pub struct BenchState {
    /// The stored plan the machine follows.
    pub plan_id: Option<i64>,
    pub machine: Option<Machine>,
    /// Why the plan cannot be followed (an unreadable plan, weighings out of its order).
    pub error: Option<String>,
    /// The balance's raw line of the last reading (recorded with the weighing).
    pub raw: String,
}

/// Work for the session.
#[derive(Debug, Clone, PartialEq)]
pub enum BenchEffect {
    /// Record this weighing in one transaction, then dispatch [`Action::BenchRecorded`].
    Record {
        weighing: Box<NewWeighing>,
        plan_id: i64,
        completes_plan: bool,
    },
    /// Re-optimise off the UI thread, then dispatch [`Action::BenchProposal`].
    Reoptimise(Box<tintlab_bench::ReoptimiseRequest>),
    /// Record the decision just taken on a proposal, at once.
    Decide(Box<NewDecision>),
}

/// The running re-optimisation.
pub type ProposalJob = Job<Result<Box<Proposal>, String>>;

/// The next addition of a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct NextAddition {
    pub step_index: usize,
    pub input_index: usize,
    pub step_id: String,
    /// The container the step fills.
    pub container: String,
    pub container_kind: ContainerKind,
    pub what: String,
    /// The current target (recomputed after off-target additions), g.
    pub target_g: f64,
    pub tolerance_g: f64,
    /// The last addition of its step: confirming it marks the step done.
    pub completes_step: bool,
}

/// The next addition as the machine resumed from the recorded weighings and decisions sees it.
pub fn next_addition(
    plan: &Plan,
    plan_name: &str,
    progress: &PlanProgress,
    decisions: &[BenchDecision],
) -> Option<NextAddition> {
    let m = crate::bench::resume(plan.clone(), plan_name, progress, decisions).ok()?;
    let (si, ii) = m.position()?;
    let plan = m.plan();
    let step = &plan.steps[si];
    Some(NextAddition {
        step_index: si,
        input_index: ii,
        step_id: step.id.clone(),
        container: step.label.clone(),
        container_kind: container_kind(step),
        what: plan.source_name(&step.inputs[ii]),
        target_g: m.target_g()?,
        tolerance_g: m.tolerance_g(),
        completes_step: ii + 1 == step.inputs.len(),
    })
}

fn confirmed_count(m: &Machine) -> usize {
    m.weighed().iter().flatten().filter(|w| w.is_some()).count()
}

/// Follow the bench plan: (re)build the machine when the plan changed or the database holds a
/// different number of weighings than the machine confirmed.
pub fn sync(app: &mut App) {
    let Some(entry) = app.bench_plan() else {
        app.bench.plan_id = None;
        app.bench.machine = None;
        app.bench.error = None;
        return;
    };
    let id = entry.summary.id;
    let (recorded, trailing) = crate::bench::replay(&entry.progress, &entry.decisions);
    let plan = entry
        .plan
        .clone()
        .map(|p| crate::bench::plan_for_run(p, &entry.summary.name, &entry.progress));
    let plan_error = entry.plan_error.clone();
    let in_sync = app.bench.plan_id == Some(id)
        && app
            .bench
            .machine
            .as_ref()
            .is_some_and(|m| confirmed_count(m) == recorded.len());
    if in_sync || (app.bench.plan_id == Some(id) && app.bench.error.is_some()) {
        return;
    }
    app.bench.plan_id = Some(id);
    let Some(plan) = plan else {
        app.bench.machine = None;
        app.bench.error =
            Some(plan_error.unwrap_or_else(|| "the stored plan cannot be read".into()));
        return;
    };
    match Machine::resume_decided(plan, &recorded, trailing.as_ref()) {
        Ok(m) => {
            app.bench.machine = Some(m);
            app.bench.error = None;
        }
        Err(e) => {
            app.bench.machine = None;
            app.bench.error = Some(format!("cannot follow this plan: {e}"));
        }
    }
}

fn require_balance(app: &App) -> Result<(), String> {
    if app.balance.name.is_none() {
        return Err("no balance connected: start the bench with `tintlab bench run PLAN --port PATH` (or --simulate)".into());
    }
    if let Some(f) = &app.balance.fault {
        return Err(format!("the balance reports a fault: {f}"));
    }
    Ok(())
}

/// Feed the machine; what it asks for becomes the session's work, and a notice it gives in
/// answer to a key becomes the status message.
fn feed(app: &mut App, event: Event) -> Vec<Effect> {
    let Some(m) = app.bench.machine.as_mut() else {
        return vec![];
    };
    let before = m.notice_count();
    let keyed = matches!(event, Event::Key(_));
    let effect = m.handle(event);
    if keyed && m.notice_count() > before {
        app.message = m.view().notices.last().cloned();
    }
    carry(app, effect)
}

fn carry(app: &mut App, effect: MachineEffect) -> Vec<Effect> {
    match effect {
        MachineEffect::None => vec![],
        MachineEffect::Tare => vec![Effect::Tare],
        MachineEffect::Reoptimise(req) => {
            app.message = Some(format!(
                "{}: the recipe's ratios cannot be restored; re-optimising with the poured amounts fixed...",
                req.step_id
            ));
            vec![Effect::Bench(BenchEffect::Reoptimise(req))]
        }
        MachineEffect::Decided(t) => {
            let Some(plan_id) = app.bench.plan_id else {
                return vec![];
            };
            match crate::bench::new_decision(plan_id, &t, &app.operator) {
                Ok(d) => vec![
                    Effect::Bench(BenchEffect::Decide(Box::new(d))),
                    Effect::Reload,
                ],
                Err(e) => {
                    app.message = Some(format!(
                        "the decision was NOT recorded as its own row ({}); the step's next weighing keeps it in its note",
                        crate::errors::chain_text(&e)
                    ));
                    vec![]
                }
            }
        }
        MachineEffect::Record(c) => {
            let (Some(m), Some(plan_id)) = (app.bench.machine.as_ref(), app.bench.plan_id) else {
                return vec![];
            };
            let plan = m.plan();
            let built = crate::bench::new_weighing(
                plan,
                plan_id,
                &c,
                &app.lab.containers,
                &app.lab.lots,
                &app.operator,
                &app.bench.raw,
                app.balance.name.clone(),
            );
            match built {
                Ok(w) => {
                    let completes_plan = c.completes_step && c.step_index + 1 == plan.steps.len();
                    vec![
                        Effect::Bench(BenchEffect::Record {
                            weighing: Box::new(w),
                            plan_id,
                            completes_plan,
                        }),
                        Effect::Reload,
                    ]
                }
                Err(e) => {
                    app.message = Some(format!("NOT recorded: {}", crate::errors::chain_text(&e)));
                    feed(app, Event::RecordFailed(crate::errors::chain_text(&e)))
                }
            }
        }
    }
}

/// The bench's share of [`App::apply`]: `Some` when it took the action.
pub fn apply(app: &mut App, action: &Action) -> Option<Vec<Effect>> {
    sync(app);
    let on_bench = app.screen == Screen::Bench && !app.help;
    let mut effects = match action {
        Action::Reading(r) => {
            app.balance.reading = Some(r.clone());
            app.balance.fault = None;
            app.bench.raw = r.raw.clone();
            feed(
                app,
                Event::Reading {
                    grams: r.grams,
                    stable: r.stable,
                },
            )
        }
        Action::BalanceFault(msg) => {
            app.balance.fault = Some(msg.clone());
            feed(app, Event::Fault(msg.clone()))
        }
        Action::BenchRecorded(Ok(text)) => {
            app.message = Some(text.clone());
            feed(app, Event::Committed)
        }
        Action::BenchRecorded(Err(e)) => {
            app.message = Some(format!("the weighing was NOT recorded: {e}"));
            feed(app, Event::RecordFailed(e.clone()))
        }
        Action::BenchProposal(result) => {
            app.message = Some(match result {
                Ok(_) => "re-optimisation ready: A accepts it, D declines".into(),
                Err(e) => format!("no re-optimisation: {e}"),
            });
            feed(app, Event::Proposal(result.clone()))
        }
        Action::Tare if on_bench => match require_balance(app) {
            Err(m) => {
                app.message = Some(m);
                vec![]
            }
            Ok(()) => feed(app, Event::Key(Key::Tare)),
        },
        Action::SimPour if on_bench => sim_pour(app),
        Action::Confirm | Action::ConfirmOverride if on_bench => match require_balance(app) {
            Err(m) => {
                app.message = Some(m);
                vec![]
            }
            Ok(()) if app.bench.machine.is_none() => {
                app.message = Some("no open plan to weigh for".into());
                vec![]
            }
            Ok(()) => {
                let key = if *action == Action::Confirm {
                    Key::Confirm
                } else {
                    Key::Override
                };
                feed(app, Event::Key(key))
            }
        },
        Action::AcceptProposal if on_bench => feed(app, Event::Key(Key::AcceptProposal)),
        Action::DeclineProposal if on_bench => feed(app, Event::Key(Key::Decline)),
        _ => return None,
    };
    // Resumed at a stuck step: ask for the preview again.
    if let Some(m) = app.bench.machine.as_mut() {
        let e = m.request_proposal();
        effects.extend(carry(app, e));
    }
    Some(effects)
}

fn sim_pour(app: &mut App) -> Vec<Effect> {
    if !app.balance.simulated {
        app.message = Some(
            "pouring from the keyboard works only on the simulated balance (tintlab demo)".into(),
        );
        return vec![];
    }
    let Some(m) = app.bench.machine.as_ref() else {
        return vec![];
    };
    if *m.phase() != Phase::Pour {
        app.message = Some(match m.phase() {
            Phase::Tare => "tare first (t), then pour".into(),
            _ => format!("not pouring now: {}", m.view().instruction),
        });
        return vec![];
    }
    let (Some(target), already) = (
        m.target_g(),
        app.balance.reading.as_ref().map_or(0.0, |r| r.grams),
    ) else {
        return vec![];
    };
    // A technician's pour: a little over the target, still inside tolerance.
    let grams = target - already + 0.4 * m.tolerance_g();
    vec![Effect::Pour(grams.max(0.0), Duration::from_millis(1200))]
}

/// The session's side of [`BenchEffect`].
pub fn run_effect(s: &mut Session, effect: BenchEffect) -> anyhow::Result<()> {
    match effect {
        BenchEffect::Record {
            weighing,
            plan_id,
            completes_plan,
        } => {
            let result =
                crate::bench::commit_weighing(&mut s.store, &weighing, plan_id, completes_plan)
                    .map(|warnings| {
                        let mut text = format!(
                            "recorded {:.2} g into {}",
                            weighing.actual_g, weighing.target.label
                        );
                        if !warnings.is_empty() {
                            text.push_str(&format!(" ({})", warnings.join("; ")));
                        }
                        text
                    })
                    .map_err(|e| crate::errors::chain_text(&e));
            if let Err(e) = &result {
                tracing::warn!("bench weighing not recorded: {e}");
            }
            s.dispatch(Action::BenchRecorded(result));
        }
        BenchEffect::Decide(d) => match s.store.record_decision(&d) {
            Ok(id) => {
                tracing::info!(decision = id, step = %d.step_id, "bench decision recorded");
                s.app.message = Some(format!(
                    "{}: re-optimisation {} and recorded",
                    d.step_id,
                    d.decision.as_str()
                ));
            }
            Err(e) => {
                tracing::warn!("bench decision not recorded: {e}");
                s.app.message = Some(format!(
                    "the decision was NOT recorded as its own row ({e}); the step's next weighing keeps it in its note"
                ));
            }
        },
        BenchEffect::Reoptimise(req) => {
            let lab = crate::bench::reopt::LabRecords {
                pigment_sets: s.app.lab.pigment_sets.clone(),
                recipes: s.app.lab.recipes.clone(),
                targets: s.app.lab.targets.clone(),
            };
            let data_dir = s.data_dir.clone();
            let name = format!("re-optimising {}", req.step_id);
            s.bench_job = Some(Job::spawn(name, move || {
                crate::bench::reopt::propose(&data_dir, &lab, &req).map(Box::new)
            }));
        }
    }
    Ok(())
}

/// Take in the re-optimisation when it is done; with `wait`, block up to that long (tests).
pub fn poll(s: &mut Session, wait: Option<Duration>) {
    let Some(job) = &s.bench_job else { return };
    let done = match wait {
        Some(t) => job.wait(t),
        None => job.poll(),
    };
    if let Some(result) = done {
        s.bench_job = None;
        s.dispatch(Action::BenchProposal(result));
    }
}

/// The proposal shown, if any.
pub fn proposal(app: &App) -> Option<&Proposal> {
    match app.bench.machine.as_ref()?.proposal() {
        ProposalState::Ready { proposal } => Some(proposal),
        _ => None,
    }
}

pub fn container_kind(step: &Step) -> ContainerKind {
    match step.kind {
        StepKind::FinalMix => ContainerKind::FinalMix,
        StepKind::Dilution | StepKind::ExactDilution => ContainerKind::Dilution,
    }
}

/// Which container or lot of the inventory an input draws from. Master batches, base and
/// catalyst are found by what they are (an open master batch of the pigment, the open base
/// stock with the most left, the newest unexpired catalyst lot).
pub fn resolve_source(
    plan: &Plan,
    input: &Input,
    containers: &[Container],
    lots: &[Lot],
) -> Result<Source, String> {
    match input.source {
        SourceKind::Stock => Ok(Source::container(&input.from)),
        SourceKind::Step => plan
            .step(&input.from)
            .map(|s| Source::container(&s.label))
            .ok_or_else(|| format!("the plan names an unknown step {}", input.from)),
        SourceKind::Material => {
            let open = || {
                containers
                    .iter()
                    .filter(|c| c.state == ContainerState::Open)
            };
            if let Some(pigment) = input.from.strip_prefix("master:") {
                open()
                    .filter(|c| {
                        c.kind == ContainerKind::MasterBatch
                            && c.pigment_fractions().contains_key(pigment)
                    })
                    .max_by(|a, b| a.mass_g.total_cmp(&b.mass_g))
                    .map(|c| Source::container(&c.label))
                    .ok_or_else(|| {
                        format!(
                            "no open master batch of {pigment} in the inventory; make one first"
                        )
                    })
            } else if input.from == "base" {
                open()
                    .filter(|c| c.kind == ContainerKind::BaseStock)
                    .max_by(|a, b| a.mass_g.total_cmp(&b.mass_g))
                    .map(|c| Source::container(&c.label))
                    .ok_or_else(|| {
                        "no open base stock container in the inventory; register one first"
                            .to_string()
                    })
            } else if input.from == "catalyst" {
                lots.iter()
                    .filter(|l| l.material_kind == MaterialKind::CatalystB)
                    .max_by_key(|l| l.received)
                    .map(|l| Source::lot(&l.material, &l.lot_number))
                    .ok_or_else(|| "no catalyst lot in the inventory; add one first".to_string())
            } else {
                Err(format!("the plan names an unknown material {}", input.from))
            }
        }
    }
}
