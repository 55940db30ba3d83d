//! The bench runner: reads the balance, feeds the pure state machine of
//! `tintlab-bench`, and writes every confirmed weighing to the lab database in one transaction
//! before the next addition shows. On start it finds the plan in the database (or stores it) and
//! resumes at the step where the recorded weighings leave off. When a step's ratios cannot be
//! restored it re-optimises the part with the poured amounts fixed ([`reopt`]) and records the
//! technician's decision as its own row the moment the key is pressed ([`new_decision`]), so a
//! crash between the decision and the next weighing loses nothing. [`port`] opens a real
//! balance (the same for the headless runner and the TUI bench screen).

pub mod port;
pub mod reopt;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{bail, Context as _, Result};
use tintlab_balance::{
    Balance, BalanceConfig, Fault, ProtocolKind, SerialBalance, SimConfig, SimHandle,
    SimulatedBalance, StabilityConfig,
};
use tintlab_bench::{
    Confirmed, Decision, Effect, Event, Key, Machine, MachineError, Phase, ProposalState, Recorded,
    Taken, View,
};
use tintlab_dilution::{Plan, SourceKind};
use tintlab_store::{
    BenchDecision, ContainerState, DecisionKind, NewDecision, NewWeighing, PlanId, PlanProgress,
    PlanStatus, Store, Target,
};

/// Read a plan file (the planner's `--out` JSON).
pub fn read_plan(path: &Path) -> Result<Plan> {
    tintlab_model::read_json::<Plan>(path, "plan file")
        .with_context(|| format!("cannot read the plan {}", path.display()))
}

/// The plan's name in the database: its file name.
pub fn plan_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "plan".into())
}

/// The stored plan with this name and content, if any.
pub fn find_plan(store: &Store, name: &str, plan: &Plan) -> Result<Option<PlanId>> {
    let value = serde_json::to_value(plan)?;
    for s in store.plans()?.into_iter().filter(|s| s.name == name) {
        if store.plan(s.id)?.plan == value {
            return Ok(Some(s.id));
        }
    }
    Ok(None)
}

/// The confirmed weighings of a plan in order, as the machine replays them (corrections apply
/// to the weighing they correct), with the decisions their notes carry.
pub fn recorded(progress: &PlanProgress) -> Vec<Recorded> {
    replay(progress, &[]).0
}

/// A recorded decision as the machine takes it.
pub fn machine_decision(d: &BenchDecision) -> Decision {
    match d.decision {
        DecisionKind::Accepted => Decision::Reoptimised {
            targets_g: d.targets_g.clone(),
            summary: d.summary.clone(),
        },
        DecisionKind::Declined => Decision::Declined {
            summary: d.summary.clone(),
        },
    }
}

/// What a resumed machine replays: the confirmed weighings, each with the decision taken just
/// before it (a decision row placed after the previous weighing; else, for databases from before
/// the decision table, the decision its note carries), and the decision taken after the last
/// weighing, if any. A stuck step takes the first decision recorded for it.
pub fn replay(
    progress: &PlanProgress,
    decisions: &[BenchDecision],
) -> (Vec<Recorded>, Option<Decision>) {
    let entries = confirmed_weighings(progress);
    let mut from_rows: Vec<Option<Decision>> = vec![None; entries.len()];
    let mut trailing = None;
    for d in decisions {
        let next = entries
            .iter()
            .position(|(id, _)| d.after_weighing_id.is_none_or(|after| *id > after));
        let slot = match next {
            Some(k) => &mut from_rows[k],
            None => &mut trailing,
        };
        if slot.is_none() {
            *slot = Some(machine_decision(d));
        }
    }
    let list = entries
        .into_iter()
        .zip(from_rows)
        .map(|((_, mut r), row)| {
            if row.is_some() {
                r.decision = row;
            }
            r
        })
        .collect();
    (list, trailing)
}

/// The machine where the plan's weighings and decisions leave it, working the plan as stored
/// under `plan_name`: every step makes its own container, labelled with the plan's batch id and
/// the step ([`Plan::for_batch`]), as its printed label says.
pub fn resume(
    plan: Plan,
    plan_name: &str,
    progress: &PlanProgress,
    decisions: &[BenchDecision],
) -> Result<Machine, MachineError> {
    let (list, trailing) = replay(progress, decisions);
    let plan = plan_for_run(plan, plan_name, progress);
    Machine::resume_decided(plan, &list, trailing.as_ref())
}

/// The plan as the bench works it: every step's container labelled with the batch id and the
/// step ([`Plan::for_batch`]). A plan whose recorded weighings already went into a step's bare
/// label (begun by a version that shared containers by label) keeps its labels, so that it
/// resumes into the containers it filled instead of stopping at a label no container has.
pub fn plan_for_run(plan: Plan, plan_name: &str, progress: &PlanProgress) -> Plan {
    let begun_bare = progress.weighings.iter().any(|w| {
        w.step_id
            .as_deref()
            .and_then(|id| plan.step(id))
            .is_some_and(|step| step.label == w.target)
    });
    if begun_bare {
        plan
    } else {
        plan.for_batch(&tintlab_dilution::batch_id(plan_name))
    }
}

/// The decision row for a decision taken at the bench.
pub fn new_decision(plan_id: PlanId, t: &Taken, operator: &str) -> Result<NewDecision> {
    let (decision, summary) = match &t.decision {
        Decision::Reoptimised { summary, .. } => (DecisionKind::Accepted, summary),
        Decision::Declined { summary } => (DecisionKind::Declined, summary),
    };
    Ok(NewDecision {
        plan_id,
        step_id: t.step_id.clone(),
        decision,
        reason: t.reason.clone(),
        targets_g: t.targets_g.clone(),
        proposal: t.proposal.as_ref().map(serde_json::to_value).transpose()?,
        delta_e00_proposed: t.proposal.as_ref().map(|p| p.delta_e00_vs_plan.proposed),
        delta_e00_declined: t.proposal.as_ref().map(|p| p.delta_e00_vs_plan.declined),
        summary: summary.clone(),
        operator: operator.to_string(),
    })
}

/// Every input still to weigh draws on something the lab has: the plan's stock containers
/// exist and are open, and its materials resolve to a container or lot of the inventory.
pub fn check_sources(
    m: &Machine,
    containers: &[tintlab_store::Container],
    lots: &[tintlab_store::Lot],
) -> Result<(), Vec<String>> {
    let Some((si, ii)) = m.position() else {
        return Ok(());
    };
    let plan = m.plan();
    let mut missing: Vec<String> = Vec::new();
    for (i, step) in plan.steps.iter().enumerate().skip(si) {
        for (j, input) in step.inputs.iter().enumerate() {
            if (i == si && j < ii) || input.source == SourceKind::Step {
                continue;
            }
            let problem = match input.source {
                SourceKind::Stock => match containers.iter().find(|c| c.label == input.from) {
                    None => Some(format!(
                        "no container labelled {} (step {})",
                        input.from, step.id
                    )),
                    Some(c) if c.state != ContainerState::Open => Some(format!(
                        "container {} is {} (step {})",
                        c.label,
                        c.state.as_str(),
                        step.id
                    )),
                    Some(_) => None,
                },
                _ => crate::tui::bench::resolve_source(plan, input, containers, lots)
                    .err()
                    .map(|e| format!("{e} (step {})", step.id)),
            };
            if let Some(p) = problem {
                if !missing.contains(&p) {
                    missing.push(p);
                }
            }
        }
    }
    if missing.is_empty() {
        Ok(())
    } else {
        Err(missing)
    }
}

fn confirmed_weighings(progress: &PlanProgress) -> Vec<(i64, Recorded)> {
    let mut out: Vec<(i64, Recorded)> = Vec::new();
    for w in &progress.weighings {
        match (w.corrects, &w.step_id) {
            (None, Some(step)) => out.push((
                w.id,
                Recorded {
                    step_id: step.clone(),
                    grams: w.actual_g,
                    decision: w.note.as_deref().and_then(Decision::from_note),
                },
            )),
            (Some(orig), _) => {
                if let Some(e) = out.iter_mut().find(|e| e.0 == orig) {
                    e.1.grams = w.actual_g;
                }
            }
            _ => {}
        }
    }
    out
}

/// The note of a confirmed weighing: the override flag and the decision taken before it.
pub fn weighing_note(c: &Confirmed) -> Option<String> {
    let mut parts = Vec::new();
    if c.overridden {
        parts.push("confirmed outside tolerance by override".to_string());
    }
    if let Some(d) = &c.decision {
        parts.push(d.to_note());
    }
    (!parts.is_empty()).then(|| parts.join("; "))
}

/// The weighing to record for a confirmed addition (the same for the headless runner and the
/// TUI): the step's container as target (created with the first addition), the inventory
/// source the plan's input names.
#[allow(clippy::too_many_arguments)] // the weighing's fields, each a plain value
pub fn new_weighing(
    plan: &Plan,
    plan_id: PlanId,
    c: &Confirmed,
    containers: &[tintlab_store::Container],
    lots: &[tintlab_store::Lot],
    operator: &str,
    raw_frame: &str,
    balance_id: Option<String>,
) -> Result<NewWeighing> {
    let step = &plan.steps[c.step_index];
    let input = &step.inputs[c.input_index];
    let source = crate::tui::bench::resolve_source(plan, input, containers, lots)
        .map_err(anyhow::Error::msg)?;
    let kind = crate::tui::bench::container_kind(step);
    let mut target = if c.input_index == 0 {
        Target::new_or_existing(&step.label, kind)
    } else {
        Target::existing(&step.label)
    };
    if let Some(n) = target.create.as_mut() {
        n.made_by = Some(operator.to_string());
        n.note = Some(format!("plan step {}", step.id));
    }
    Ok(NewWeighing {
        plan_id: Some(plan_id),
        step_id: Some(c.step_id.clone()),
        completes_step: c.completes_step,
        source,
        target,
        target_g: Some(c.target_g),
        actual_g: c.actual_g,
        stable: c.stable,
        raw_frames: vec![raw_frame.to_string()],
        balance_id,
        operator: operator.to_string(),
        note: weighing_note(c),
    })
}

/// Record one weighing in one transaction; the plan is marked done with its last one.
pub fn commit_weighing(
    store: &mut Store,
    w: &NewWeighing,
    plan_id: PlanId,
    completes_plan: bool,
) -> Result<Vec<String>> {
    let r = store.record_weighing(w)?;
    if completes_plan {
        store.set_plan_status(plan_id, PlanStatus::Done)?;
    }
    Ok(r.warnings)
}

/// Where a run stands, for `tintlab bench status`.
#[derive(Debug, serde::Serialize)]
pub struct Status {
    pub done_steps: usize,
    pub total_steps: usize,
    pub current_step: Option<String>,
    pub weighings: Vec<tintlab_store::Weighing>,
    /// The decisions on re-optimisation proposals, oldest first.
    pub decisions: Vec<BenchDecision>,
}

pub fn status(db: &Path, plan_path: &Path) -> Result<Status> {
    let plan = read_plan(plan_path)?;
    let store = Store::open_read_only(db)?;
    let total_steps = plan.steps.len();
    let Some(id) = find_plan(&store, &plan_name(plan_path), &plan)? else {
        return Ok(Status {
            done_steps: 0,
            total_steps,
            current_step: plan.steps.first().map(|s| s.id.clone()),
            weighings: vec![],
            decisions: vec![],
        });
    };
    let progress = store.plan_progress(id)?;
    let decisions = store.decisions(id)?;
    let machine = resume(plan, &plan_name(plan_path), &progress, &decisions)?;
    Ok(Status {
        done_steps: progress.done_steps.len(),
        total_steps,
        current_step: machine.current_step_id(),
        weighings: progress.weighings,
        decisions,
    })
}

/// A lab with the plan in it, resumed from its records.
pub struct Prepared {
    pub store: Store,
    pub plan_id: PlanId,
    pub machine: Machine,
}

/// Open the lab (which must exist), find the plan in it or store it, resume the machine from
/// the recorded weighings and decisions, and check the lab has what the rest of the plan draws.
pub fn prepare(db: &Path, plan_path: &Path) -> Result<Prepared> {
    let plan = read_plan(plan_path)?;
    let mut store = Store::open_existing(db)?;
    let name = plan_name(plan_path);
    let plan_id = match find_plan(&store, &name, &plan)? {
        Some(id) => id,
        None => store.save_plan(&name, &serde_json::to_value(&plan)?, PlanStatus::Active)?,
    };
    let progress = store.plan_progress(plan_id)?;
    let decisions = store.decisions(plan_id)?;
    let machine = resume(plan, &name, &progress, &decisions)
        .context("cannot resume the plan from the recorded weighings")?;
    if let Err(missing) = check_sources(&machine, &store.containers()?, &store.lots()?) {
        bail!(
            "the plan {} draws on what the lab {} does not have: {}. Give the --db of the lab the plan was made for, or add these to the inventory first",
            plan_path.display(),
            db.display(),
            missing.join("; ")
        );
    }
    Ok(Prepared {
        store,
        plan_id,
        machine,
    })
}

/// Where the readings come from.
pub enum BalanceSource {
    Port(port::PortSpec),
    /// The in-process simulated balance; the headless driver pours on it.
    Simulate,
}

pub struct RunOptions {
    pub operator: String,
    pub headless: bool,
    /// Headless script: `STEP.INPUT=+G` pours the target plus G grams there and overrides.
    pub script: Option<String>,
    /// Print each view as one JSON line (headless).
    pub json_lines: bool,
}

/// What the headless script does at one addition.
#[derive(Debug, Clone, PartialEq)]
pub enum ScriptAction {
    /// Pour the target plus this many grams (confirmed by override when off tolerance).
    Offset(f64),
    /// Play this balance fault half-way through the pour.
    Fault(Fault),
    /// When the step gets stuck: accept the re-optimised amounts (`STEP=reoptimise`).
    Reoptimise,
    /// When the step gets stuck: decline, accepting the deviation (`STEP=decline`, the default).
    Decline,
}

/// The headless script: `STEP.INPUT=+G` (pour G grams off target), `STEP.INPUT=disconnect`,
/// `=unit` (switch to ounces and back), `=overload` (balance faults mid-pour), and
/// `STEP=reoptimise` / `STEP=decline` (what to do when STEP's ratios cannot be restored),
/// comma separated.
pub fn parse_script(text: &str) -> Result<Vec<(String, usize, ScriptAction)>> {
    let mut out = Vec::new();
    for tok in text.split([',', ' ', '\n']).filter(|t| !t.is_empty()) {
        let (at, what) = tok
            .split_once('=')
            .with_context(|| format!("script item {tok:?}: write STEP.INPUT=+GRAMS, STEP.INPUT=disconnect|unit|overload or STEP=reoptimise|decline, e.g. s3.1=+0.5"))?;
        if matches!(what, "reoptimise" | "decline") {
            if at.is_empty() || at.contains('.') {
                bail!("script item {tok:?}: a decision names the step only, e.g. s46=reoptimise");
            }
            let action = if what == "reoptimise" {
                ScriptAction::Reoptimise
            } else {
                ScriptAction::Decline
            };
            out.push((at.to_string(), 0, action));
            continue;
        }
        let (step, input) = at.split_once('.').with_context(|| {
            format!("script item {tok:?}: the addition is STEP.INPUT, e.g. s3.1")
        })?;
        let input: usize = input
            .parse()
            .with_context(|| format!("script item {tok:?}: the input index must be a number"))?;
        let action = match what {
            "disconnect" => ScriptAction::Fault(Fault::Disconnect(Duration::from_millis(300))),
            "unit" => ScriptAction::Fault(Fault::Unit("oz".into())),
            "overload" => ScriptAction::Fault(Fault::Overload(Duration::from_millis(300))),
            g => {
                let g: f64 = g.parse().with_context(|| {
                    format!("script item {tok:?}: write an offset in grams (+0.5, -0.3) or disconnect|unit|overload")
                })?;
                if !g.is_finite() {
                    bail!("script item {tok:?}: the offset must be a finite number of grams");
                }
                ScriptAction::Offset(g)
            }
        };
        out.push((step.to_string(), input, action));
    }
    Ok(out)
}

pub struct Runner {
    pub store: Store,
    pub plan_id: PlanId,
    pub machine: Machine,
    balance: SerialBalance,
    sim: Option<(SimulatedBalance, SimHandle)>,
    /// Held while the runner owns a real port.
    _lock: Option<port::PortLock>,
    operator: String,
    last_raw: String,
    /// Why the last confirmed weighing was refused by the lab (the headless runner stops on it).
    record_error: Option<String>,
    /// The shipped data (reflectance tables for the forward model of a re-optimisation).
    data_dir: PathBuf,
}

impl Runner {
    pub fn open(
        db: &Path,
        plan_path: &Path,
        source: BalanceSource,
        operator: &str,
    ) -> Result<Runner> {
        let Prepared {
            store,
            plan_id,
            machine,
        } = prepare(db, plan_path)?;
        let mut config = BalanceConfig::new(ProtocolKind::MtSics);
        let (balance, sim, lock) = match source {
            BalanceSource::Port(spec) => {
                let (b, lock) = port::connect(&spec)?;
                (b, None, Some(lock))
            }
            BalanceSource::Simulate => {
                let mut sc = SimConfig::new(ProtocolKind::MtSics);
                sc.capacity_g = 2000.0;
                sc.settle = Duration::from_millis(20);
                sc.noise_digits = 0.0;
                sc.stable_wait = Duration::from_millis(500);
                sc.power_up_line = false;
                let sim =
                    SimulatedBalance::start(sc).context("cannot start the simulated balance")?;
                let h = sim.handle();
                config.stability = StabilityConfig {
                    spread_g: 0.02,
                    window: Duration::from_millis(60),
                };
                config.timeouts.poll_interval = Duration::from_millis(10);
                let path = h.path().to_string_lossy().into_owned();
                let balance = SerialBalance::open(&path, config)
                    .with_context(|| format!("cannot open the balance on {path}"))?;
                (balance, Some((sim, h)), None)
            }
        };
        let mut runner = Runner {
            store,
            plan_id,
            machine,
            balance,
            sim,
            _lock: lock,
            operator: operator.to_string(),
            last_raw: String::new(),
            record_error: None,
            data_dir: crate::paths::lab_data_dir(),
        };
        // Resumed at a stuck step: the preview again (the decision was not recorded yet).
        let effect = runner.machine.request_proposal();
        runner.carry_out(effect)?;
        Ok(runner)
    }

    /// Feed one event and carry out the effect (tare the balance, record the weighing).
    pub fn step(&mut self, event: Event) -> Result<()> {
        let effect = self.machine.handle(event);
        self.carry_out(effect)
    }

    fn carry_out(&mut self, effect: Effect) -> Result<()> {
        match effect {
            Effect::None => {}
            Effect::Reoptimise(req) => {
                let result = reopt::LabRecords::from_store(&self.store)
                    .map_err(|e| crate::errors::chain_text(&e))
                    .and_then(|lab| reopt::propose(&self.data_dir, &lab, &req))
                    .map(Box::new);
                let effect = self.machine.handle(Event::Proposal(result));
                return self.carry_out(effect);
            }
            Effect::Tare => {
                if let Err(e) = self.balance.tare() {
                    self.machine.handle(Event::Fault(e.to_string()));
                }
            }
            Effect::Decided(t) => {
                // At once: a crash before the next weighing must not lose the decision.
                let d = new_decision(self.plan_id, &t, &self.operator)?;
                self.store
                    .record_decision(&d)
                    .context("the decision was NOT recorded")?;
            }
            Effect::Record(c) => {
                let ev = match self.record(&c) {
                    Ok(()) => {
                        self.record_error = None;
                        Event::Committed
                    }
                    Err(e) => {
                        let text = crate::errors::chain_text(&e);
                        self.record_error = Some(text.clone());
                        Event::RecordFailed(text)
                    }
                };
                let effect = self.machine.handle(ev);
                return self.carry_out(effect);
            }
        }
        Ok(())
    }

    fn record(&mut self, c: &Confirmed) -> Result<()> {
        let plan = self.machine.plan();
        let w = new_weighing(
            plan,
            self.plan_id,
            c,
            &self.store.containers()?,
            &self.store.lots()?,
            &self.operator,
            &self.last_raw,
            None,
        )?;
        let last = c.completes_step && c.step_index + 1 == plan.steps.len();
        commit_weighing(&mut self.store, &w, self.plan_id, last)?;
        Ok(())
    }

    /// One balance reading into the machine (a fault pauses it).
    pub fn read(&mut self) -> Result<()> {
        let ev = match self.balance.read_now() {
            Ok(r) => {
                self.last_raw = r.raw.clone();
                Event::Reading {
                    grams: r.grams,
                    stable: r.stable && r.balance_stable,
                }
            }
            Err(e) if e.is_transient() => return Ok(()),
            Err(e) => Event::Fault(e.to_string()),
        };
        self.step(ev)
    }

    pub fn view(&self) -> View {
        self.machine.view()
    }

    pub fn sim(&self) -> Option<&SimHandle> {
        self.sim.as_ref().map(|s| &s.1)
    }

    /// The headless driver on the simulated balance: empty the pan and tare for every addition,
    /// pour the target (plus the script's offset), confirm once the reading settles inside
    /// tolerance (override for scripted off-target pours); when a step cannot be restored, print
    /// the re-optimisation preview and take it if the script says `STEP=reoptimise`, else
    /// decline (the deviation is accepted and recorded).
    pub fn run_headless(&mut self, opts: &RunOptions) -> Result<()> {
        let script = match &opts.script {
            Some(s) => parse_script(s)?,
            None => Vec::new(),
        };
        let Some(sim) = self.sim().cloned() else {
            bail!("--headless pours on the simulated balance only: add --simulate (or run without --headless at a real balance)");
        };
        if let Some(c) = self.machine.last_confirmed() {
            eprintln!(
                "resumed: last confirmed {} {} {:.3} g",
                c.step_id, c.from, c.actual_g
            );
        }
        while !self.machine.is_done() {
            if let Phase::Reoptimise { step_id, reason } = self.machine.phase().clone() {
                let wanted = script.iter().rev().find_map(|(s, _, a)| {
                    (*s == step_id && matches!(a, ScriptAction::Reoptimise | ScriptAction::Decline))
                        .then_some(a.clone())
                });
                eprintln!("{step_id}: the ratios cannot be restored ({reason})");
                let key = match (self.machine.proposal(), wanted) {
                    (ProposalState::Ready { proposal }, Some(ScriptAction::Reoptimise)) => {
                        eprintln!("{step_id}: {}", describe(proposal));
                        Key::AcceptProposal
                    }
                    (ProposalState::Ready { proposal }, _) => {
                        eprintln!("{step_id}: {}; declining", describe(proposal));
                        Key::Decline
                    }
                    (ProposalState::Unavailable { reason }, Some(ScriptAction::Reoptimise)) => {
                        bail!("{step_id}: the script asks to re-optimise, but {reason}")
                    }
                    (other, _) => {
                        eprintln!("{step_id}: no re-optimisation ({other:?}); declining");
                        Key::Decline
                    }
                };
                self.step(Event::Key(key))?;
                continue;
            }
            let (i, j) = self.machine.position().expect("not done");
            let step_id = self.machine.plan().steps[i].id.clone();
            let here: Vec<&ScriptAction> = script
                .iter()
                .filter(|s| s.0 == step_id && s.1 == j)
                .map(|s| &s.2)
                .collect();
            let offset: f64 = here
                .iter()
                .map(|a| {
                    if let ScriptAction::Offset(g) = a {
                        *g
                    } else {
                        0.0
                    }
                })
                .sum();
            let fault = here.iter().find_map(|a| {
                if let ScriptAction::Fault(f) = a {
                    Some(f.clone())
                } else {
                    None
                }
            });
            sim.set_load(0.0);
            self.step(Event::Key(Key::Tare))?;
            let target = self.machine.target_g().unwrap_or(0.0);
            if let Some(f) = fault {
                // Half poured, the balance fails; the rest is poured while it is out.
                sim.add((target + offset) / 2.0);
                self.read()?;
                let unit = matches!(f, Fault::Unit(_));
                sim.inject(f);
                let t0 = Instant::now();
                while !matches!(self.machine.phase(), Phase::Paused { .. })
                    && t0.elapsed() < Duration::from_secs(5)
                {
                    self.read()?;
                    std::thread::sleep(Duration::from_millis(5));
                }
                if let Phase::Paused { message, .. } = self.machine.phase() {
                    eprintln!("{step_id}.{j} paused: {message}");
                }
                sim.add((target + offset) / 2.0);
                if unit {
                    std::thread::sleep(Duration::from_millis(100));
                    sim.inject(Fault::Unit("g".into()));
                }
            } else {
                sim.add(target + offset);
            }
            let key = if offset.abs() > self.machine.tolerance_g() {
                Key::Override
            } else {
                Key::Confirm
            };
            let start = Instant::now();
            let before = self.machine.position();
            loop {
                self.read()?;
                let v = self.machine.view();
                if matches!(v.phase, Phase::Pour)
                    && v.live_stable
                    && v.live_g.is_some()
                    && (key == Key::Override || v.can_confirm)
                {
                    self.step(Event::Key(key))?;
                    if self.machine.position() != before || self.machine.is_done() {
                        break;
                    }
                }
                if matches!(v.phase, Phase::Tare) {
                    self.step(Event::Key(Key::Tare))?;
                }
                if let Some(e) = self.record_error.take() {
                    bail!("addition {step_id}.{j} was NOT recorded: {e}");
                }
                if start.elapsed() > Duration::from_secs(20) {
                    bail!(
                        "addition {step_id}.{j} did not settle within 20 s: {}",
                        v.instruction
                    );
                }
                std::thread::sleep(Duration::from_millis(5));
            }
            if opts.json_lines {
                println!("{}", serde_json::to_string(&self.machine.view())?);
            }
        }
        Ok(())
    }
}

/// One line on a proposal for the terminal: new remaining amounts and predicted colour changes.
pub fn describe(p: &tintlab_bench::Proposal) -> String {
    let rows: Vec<String> = p
        .rows
        .iter()
        .filter(|r| r.weighed_g.is_none())
        .map(|r| {
            format!(
                "{} {:.3} g (was {:.3} g)",
                r.name, r.proposed_g, r.declined_g
            )
        })
        .collect();
    let mut s = format!(
        "re-optimised {}: {}; part {:.2} g; predicted \u{394}E00 vs the planned part {:.2} (declining: {:.2})",
        p.recipe,
        rows.join(", "),
        p.total_proposed_g,
        p.delta_e00_vs_plan.proposed,
        p.delta_e00_vs_plan.declined
    );
    if let (Some(t), Some(name)) = (&p.delta_e00_vs_target, &p.target) {
        s.push_str(&format!(
            "; vs {name}: planned {:.2}, re-optimised {:.2}, declined {:.2}",
            t.planned, t.proposed, t.declined
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use tintlab_store::{DoneStep, SourceRef, Weighing};

    fn plan() -> Plan {
        let text = include_str!("../../crates/bench/tests/data/table2-300g-plan.json");
        serde_json::from_str(text).unwrap()
    }

    fn weighing_into(plan: &Plan, target: &str) -> Weighing {
        let step = &plan.steps[0];
        Weighing {
            id: 1,
            plan_id: Some(1),
            step_id: Some(step.id.clone()),
            source: SourceRef::Container {
                label: "white 5 %".into(),
            },
            target: target.to_string(),
            target_g: Some(10.0),
            actual_g: 10.0,
            stable: true,
            raw_frames: vec![],
            balance_id: None,
            operator: "test".into(),
            created: chrono::Utc::now(),
            corrects: None,
            note: None,
        }
    }

    fn progress(weighings: Vec<Weighing>) -> PlanProgress {
        PlanProgress {
            plan_id: 1,
            done_steps: Vec::<DoneStep>::new(),
            weighings,
        }
    }

    #[test]
    fn a_new_run_labels_its_containers_with_the_batch() {
        let p = plan();
        let run = plan_for_run(p.clone(), "monday.json", &progress(vec![]));
        let expected = p.steps[0].container_label("monday");
        assert_eq!(run.steps[0].label, expected);
        assert_ne!(run.steps[0].label, p.steps[0].label);
        // A run that already weighed into its batch label keeps it.
        let w = weighing_into(&p, &expected);
        let again = plan_for_run(p.clone(), "monday.json", &progress(vec![w]));
        assert_eq!(again.steps[0].label, expected);
    }

    #[test]
    fn a_run_begun_under_bare_labels_resumes_into_them() {
        let p = plan();
        let w = weighing_into(&p, &p.steps[0].label);
        let run = plan_for_run(p.clone(), "monday.json", &progress(vec![w]));
        assert_eq!(run.steps[0].label, p.steps[0].label);
        assert_eq!(run.steps.len(), p.steps.len());
    }
}
