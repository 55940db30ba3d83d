//! The bench runner (issue 8): reads the balance, feeds the pure state machine of
//! `tintlab-bench`, and writes every confirmed weighing to the lab database in one transaction
//! before the next addition shows. On start it finds the plan in the database (or stores it) and
//! resumes at the step where the recorded weighings leave off.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{bail, Context as _, Result};
use tintlab_balance::{
    Balance, BalanceConfig, Fault, ProtocolKind, SerialBalance, SimConfig, SimHandle,
    SimulatedBalance, StabilityConfig,
};
use tintlab_bench::{Confirmed, Effect, Event, Key, Machine, Phase, View};
use tintlab_dilution::Plan;
use tintlab_store::{NewWeighing, PlanId, PlanProgress, PlanStatus, Store, Target};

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
/// to the weighing they correct).
pub fn recorded(progress: &PlanProgress) -> Vec<(String, f64)> {
    let mut out: Vec<(i64, String, f64)> = Vec::new();
    for w in &progress.weighings {
        match (w.corrects, &w.step_id) {
            (None, Some(step)) => out.push((w.id, step.clone(), w.actual_g)),
            (Some(orig), _) => {
                if let Some(e) = out.iter_mut().find(|e| e.0 == orig) {
                    e.2 = w.actual_g;
                }
            }
            _ => {}
        }
    }
    out.into_iter().map(|(_, s, g)| (s, g)).collect()
}

/// Where a run stands, for `tintlab bench status`.
#[derive(Debug, serde::Serialize)]
pub struct Status {
    pub done_steps: usize,
    pub total_steps: usize,
    pub current_step: Option<String>,
    pub weighings: Vec<tintlab_store::Weighing>,
}

pub fn status(db: &Path, plan_path: &Path) -> Result<Status> {
    let plan = read_plan(plan_path)?;
    if !db.exists() {
        bail!("no lab database at {}; give --db LAB", db.display());
    }
    let store = Store::open(db)
        .with_context(|| format!("cannot open the lab database {}", db.display()))?;
    let total_steps = plan.steps.len();
    let Some(id) = find_plan(&store, &plan_name(plan_path), &plan)? else {
        return Ok(Status {
            done_steps: 0,
            total_steps,
            current_step: plan.steps.first().map(|s| s.id.clone()),
            weighings: vec![],
        });
    };
    let progress = store.plan_progress(id)?;
    let machine = Machine::resume(plan, &recorded(&progress))?;
    Ok(Status {
        done_steps: progress.done_steps.len(),
        total_steps,
        current_step: machine.current_step_id(),
        weighings: progress.weighings,
    })
}

/// Where the readings come from.
pub enum BalanceSource {
    Port(String),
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
}

/// The headless script: `STEP.INPUT=+G` (pour G grams off target), `STEP.INPUT=disconnect`,
/// `=unit` (switch to ounces and back), `=overload` (balance faults mid-pour), comma separated.
pub fn parse_script(text: &str) -> Result<Vec<(String, usize, ScriptAction)>> {
    let mut out = Vec::new();
    for tok in text.split([',', ' ', '\n']).filter(|t| !t.is_empty()) {
        let (at, what) = tok
            .split_once('=')
            .with_context(|| format!("script item {tok:?}: write STEP.INPUT=+GRAMS or STEP.INPUT=disconnect|unit|overload, e.g. s3.1=+0.5"))?;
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
    operator: String,
    last_raw: String,
}

impl Runner {
    pub fn open(
        db: &Path,
        plan_path: &Path,
        source: BalanceSource,
        operator: &str,
    ) -> Result<Runner> {
        let plan = read_plan(plan_path)?;
        let mut store = Store::open(db)
            .with_context(|| format!("cannot open the lab database {}", db.display()))?;
        let name = plan_name(plan_path);
        let plan_id = match find_plan(&store, &name, &plan)? {
            Some(id) => id,
            None => store.save_plan(&name, &serde_json::to_value(&plan)?, PlanStatus::Active)?,
        };
        let progress = store.plan_progress(plan_id)?;
        let machine = Machine::resume(plan, &recorded(&progress))
            .context("cannot resume the plan from the recorded weighings")?;
        let mut config = BalanceConfig::new(ProtocolKind::MtSics);
        let (path, sim) = match source {
            BalanceSource::Port(p) => (p, None),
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
                (h.path().to_string_lossy().into_owned(), Some((sim, h)))
            }
        };
        let balance = SerialBalance::open(&path, config)
            .with_context(|| format!("cannot open the balance on {path}"))?;
        Ok(Runner {
            store,
            plan_id,
            machine,
            balance,
            sim,
            operator: operator.to_string(),
            last_raw: String::new(),
        })
    }

    /// Feed one event and carry out the effect (tare the balance, record the weighing).
    pub fn step(&mut self, event: Event) -> Result<()> {
        match self.machine.handle(event) {
            Effect::None => {}
            Effect::Tare => {
                if let Err(e) = self.balance.tare() {
                    self.machine.handle(Event::Fault(e.to_string()));
                }
            }
            Effect::Record(c) => {
                let ev = match self.record(&c) {
                    Ok(()) => Event::Committed,
                    Err(e) => Event::RecordFailed(format!("{e:#}")),
                };
                self.machine.handle(ev);
            }
        }
        Ok(())
    }

    fn record(&mut self, c: &Confirmed) -> Result<()> {
        let plan = self.machine.plan();
        let step = &plan.steps[c.step_index];
        let input = &step.inputs[c.input_index];
        let containers = self.store.containers()?;
        let lots = self.store.lots()?;
        let source = crate::tui::bench::resolve_source(plan, input, &containers, &lots)
            .map_err(anyhow::Error::msg)?;
        let kind = crate::tui::bench::container_kind(step);
        let target = if c.input_index == 0 {
            Target::new_or_existing(&step.label, kind)
        } else {
            Target::existing(&step.label)
        };
        let w = NewWeighing {
            plan_id: Some(self.plan_id),
            step_id: Some(c.step_id.clone()),
            completes_step: c.completes_step,
            source,
            target,
            target_g: Some(c.target_g),
            actual_g: c.actual_g,
            stable: c.stable,
            raw_frames: vec![self.last_raw.clone()],
            balance_id: None,
            operator: self.operator.clone(),
            note: c
                .overridden
                .then(|| "confirmed outside tolerance by override".to_string()),
        };
        self.store.record_weighing(&w)?;
        if c.completes_step && c.step_index + 1 == plan.steps.len() {
            self.store.set_plan_status(self.plan_id, PlanStatus::Done)?;
        }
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
    /// tolerance (override for scripted off-target pours), accept when a recipe cannot be
    /// restored (re-optimisation is not available headless; the deviation is reported).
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
            if let Phase::Reoptimise { reason, .. } = self.machine.phase().clone() {
                eprintln!("re-optimisation needed ({reason}); headless: accepting the deviation");
                self.step(Event::Key(Key::Accept))?;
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
