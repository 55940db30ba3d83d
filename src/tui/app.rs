//! The app's state and how actions change it. `App::apply` is pure state change; anything that
//! needs the database, the balance or a worker comes back as an [`Effect`] for the session to
//! carry out. Views read `App` and nothing else.

use std::time::Duration;

use tintlab_store::{NewWeighing, Target};

use super::action::{Action, LiveReading, Screen};
use super::bench::{self, NextAddition};
use super::keymap::KeyMap;
use super::snapshot::{LabSnapshot, PlanEntry};

/// Work for the session.
#[derive(Debug, Clone, PartialEq)]
pub enum Effect {
    Record(Box<NewWeighing>),
    Tare,
    /// Simulated balance: pour this many grams over the given time.
    Pour(f64, Duration),
    ComputeRecipe {
        target: usize,
    },
    CancelJob,
    Reload,
}

/// A job running off the UI thread, as the status line shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct JobView {
    pub name: String,
    pub elapsed_s: f64,
}

/// Where the balance is.
#[derive(Debug, Clone, PartialEq)]
pub struct BalanceView {
    /// e.g. "simulated MT-SICS XS204 on /tmp/..."; `None`: no balance connected.
    pub name: Option<String>,
    pub simulated: bool,
    pub reading: Option<LiveReading>,
    pub fault: Option<String>,
}

/// A computed recipe for a target.
#[derive(Debug, Clone)]
pub struct RecipeView {
    pub target: String,
    pub result: Result<tintlab_fit::recipe::RecipeResult, String>,
}

#[derive(Debug, Clone)]
pub struct App {
    pub lab: LabSnapshot,
    pub screen: Screen,
    pub help: bool,
    pub quit: bool,
    pub keymap: KeyMap,
    pub truecolor: bool,
    pub size: (u16, u16),
    pub message: Option<String>,
    pub operator: String,
    // Inventory
    pub inv_selected: usize,
    pub inv_search: String,
    pub inv_searching: bool,
    // Plan
    pub plan_selected: usize,
    pub step_selected: usize,
    // Measurements
    pub meas_selected: usize,
    pub meas_band: usize,
    /// Fit range moved by the keys, in profile points (start, end), per measurement and band.
    pub fit_shift: std::collections::BTreeMap<(usize, usize), (i32, i32)>,
    // Targets
    pub target_selected: usize,
    pub recipes: Vec<RecipeView>,
    pub job: Option<JobView>,
    // Pigments
    pub pigment_selected: usize,
    // Bench
    pub balance: BalanceView,
}

impl App {
    pub fn new(lab: LabSnapshot, keymap: KeyMap, truecolor: bool) -> App {
        App {
            lab,
            screen: Screen::Today,
            help: false,
            quit: false,
            keymap,
            truecolor,
            size: (120, 40),
            message: None,
            operator: std::env::var("USER").unwrap_or_else(|_| "operator".into()),
            inv_selected: 0,
            inv_search: String::new(),
            inv_searching: false,
            plan_selected: 0,
            step_selected: 0,
            meas_selected: 0,
            meas_band: 0,
            fit_shift: Default::default(),
            target_selected: 0,
            recipes: Vec::new(),
            job: None,
            pigment_selected: 0,
            balance: BalanceView {
                name: None,
                simulated: false,
                reading: None,
                fault: None,
            },
        }
    }

    /// Containers matching the inventory search (label, kind, location or a component).
    pub fn inventory_matches(&self) -> Vec<&tintlab_store::Container> {
        let q = self.inv_search.to_lowercase();
        self.lab
            .containers
            .iter()
            .filter(|c| {
                q.is_empty()
                    || c.label.to_lowercase().contains(&q)
                    || c.kind.as_str().contains(&q)
                    || c.location
                        .as_deref()
                        .unwrap_or("")
                        .to_lowercase()
                        .contains(&q)
                    || c.components
                        .iter()
                        .any(|m| m.material.to_lowercase().contains(&q))
            })
            .collect()
    }

    /// The plan the bench works on: the selected plan if open, else the first open one.
    pub fn bench_plan(&self) -> Option<&PlanEntry> {
        let sel = self
            .lab
            .plans
            .get(self.plan_selected)
            .filter(|p| p.is_open() && p.plan.is_some());
        sel.or_else(|| {
            self.lab
                .plans
                .iter()
                .find(|p| p.is_open() && p.plan.is_some())
        })
    }

    pub fn next_addition(&self) -> Option<NextAddition> {
        let p = self.bench_plan()?;
        bench::next_addition(p.plan.as_ref()?, &p.progress)
    }

    fn list_len(&self) -> usize {
        match self.screen {
            Screen::Inventory => self.inventory_matches().len(),
            Screen::Plan => self.lab.plans.len(),
            Screen::Measurements | Screen::Targets => self.lab.targets.len(),
            Screen::Pigments => self
                .lab
                .pigment_sets
                .first()
                .map_or(0, |s| s.pigments.len()),
            _ => 0,
        }
    }

    fn selected_mut(&mut self) -> Option<&mut usize> {
        match self.screen {
            Screen::Inventory => Some(&mut self.inv_selected),
            Screen::Plan => Some(&mut self.plan_selected),
            Screen::Measurements => Some(&mut self.meas_selected),
            Screen::Targets => Some(&mut self.target_selected),
            Screen::Pigments => Some(&mut self.pigment_selected),
            _ => None,
        }
    }

    fn move_selection(&mut self, delta: i64) {
        let n = self.list_len();
        if let Some(sel) = self.selected_mut() {
            if n == 0 {
                *sel = 0;
            } else {
                *sel = (*sel as i64 + delta).clamp(0, n as i64 - 1) as usize;
            }
        }
        if self.screen == Screen::Plan {
            self.step_selected = 0;
        }
    }

    /// Apply one action; returns what the session must do.
    pub fn apply(&mut self, action: Action) -> Vec<Effect> {
        // Typing into the inventory search takes every character.
        if self.inv_searching && self.screen == Screen::Inventory {
            match action {
                Action::Type(c) => {
                    self.inv_search.push(c);
                    self.inv_selected = 0;
                    return vec![];
                }
                Action::Backspace => {
                    self.inv_search.pop();
                    self.inv_selected = 0;
                    return vec![];
                }
                Action::Back => {
                    self.inv_searching = false;
                    self.inv_search.clear();
                    return vec![];
                }
                Action::Select => {
                    self.inv_searching = false;
                    return vec![];
                }
                _ => {}
            }
        }
        if self.help
            && !matches!(
                action,
                Action::Reading(_) | Action::BalanceFault(_) | Action::Resize(..) | Action::Quit
            )
        {
            if matches!(action, Action::ToggleHelp | Action::Back) {
                self.help = false;
            }
            return vec![];
        }
        match action {
            Action::Quit => self.quit = true,
            Action::ToggleHelp => self.help = !self.help,
            Action::Goto(s) => self.screen = s,
            Action::NextScreen => {
                self.screen = Screen::ALL[(self.screen.index() + 1) % Screen::ALL.len()]
            }
            Action::PrevScreen => {
                self.screen =
                    Screen::ALL[(self.screen.index() + Screen::ALL.len() - 1) % Screen::ALL.len()]
            }
            Action::Up => self.move_selection(-1),
            Action::Down => self.move_selection(1),
            Action::Left | Action::Right => {
                let d: i64 = if action == Action::Left { -1 } else { 1 };
                match self.screen {
                    Screen::Measurements => {
                        self.meas_band = (self.meas_band as i64 + d).rem_euclid(5) as usize
                    }
                    Screen::Plan => {
                        let n = self
                            .lab
                            .plans
                            .get(self.plan_selected)
                            .map_or(0, |p| p.total_steps());
                        if n > 0 {
                            self.step_selected =
                                (self.step_selected as i64 + d).clamp(0, n as i64 - 1) as usize;
                        }
                    }
                    _ => {}
                }
            }
            Action::Select => {
                if self.screen == Screen::Plan
                    && self
                        .lab
                        .plans
                        .get(self.plan_selected)
                        .is_some_and(|p| p.is_open())
                {
                    self.screen = Screen::Bench;
                }
            }
            Action::Back => self.message = None,
            Action::Search => {
                if self.screen == Screen::Inventory {
                    self.inv_searching = true;
                }
            }
            Action::Type(_) | Action::Backspace => {}
            Action::Tare => {
                if self.screen == Screen::Bench {
                    return self
                        .require_balance()
                        .map_or_else(|m| self.say(m), |_| vec![Effect::Tare]);
                }
            }
            Action::SimPour => {
                if self.screen == Screen::Bench {
                    if !self.balance.simulated {
                        return self.say("pouring from the keyboard works only on the simulated balance (tintlab demo)".into());
                    }
                    if let Some(next) = self.next_addition() {
                        let already = self.balance.reading.as_ref().map_or(0.0, |r| r.grams);
                        // A technician's pour: a little over the target, still inside tolerance.
                        let grams = next.target_g - already + 0.4 * next.tolerance_g;
                        return vec![Effect::Pour(grams.max(0.0), Duration::from_millis(1200))];
                    }
                }
            }
            Action::Confirm | Action::ConfirmOverride => {
                if self.screen == Screen::Bench {
                    return self.confirm(action == Action::ConfirmOverride);
                }
            }
            Action::FitStartLeft
            | Action::FitStartRight
            | Action::FitEndLeft
            | Action::FitEndRight => {
                if self.screen == Screen::Measurements {
                    let e = self
                        .fit_shift
                        .entry((self.meas_selected, self.meas_band))
                        .or_insert((0, 0));
                    match action {
                        Action::FitStartLeft => e.0 -= 1,
                        Action::FitStartRight => e.0 += 1,
                        Action::FitEndLeft => e.1 -= 1,
                        _ => e.1 += 1,
                    }
                }
            }
            Action::ComputeRecipe => {
                if self.screen == Screen::Targets {
                    if self.job.is_some() {
                        return self.say("a job is already running; x cancels it".into());
                    }
                    if self.lab.targets.get(self.target_selected).is_some() {
                        return vec![Effect::ComputeRecipe {
                            target: self.target_selected,
                        }];
                    }
                }
            }
            Action::CancelJob => {
                if self.job.is_some() {
                    return vec![Effect::CancelJob];
                }
            }
            Action::Reload => return vec![Effect::Reload],
            Action::Reading(r) => {
                self.balance.reading = Some(r);
                self.balance.fault = None;
            }
            Action::BalanceFault(m) => self.balance.fault = Some(m),
            Action::Resize(w, h) => self.size = (w, h),
        }
        vec![]
    }

    fn say(&mut self, m: String) -> Vec<Effect> {
        self.message = Some(m);
        vec![]
    }

    fn require_balance(&self) -> Result<(), String> {
        if self.balance.name.is_none() {
            return Err("no balance connected (tintlab demo wires a simulated one)".into());
        }
        if let Some(f) = &self.balance.fault {
            return Err(format!("the balance reports a fault: {f}"));
        }
        Ok(())
    }

    fn confirm(&mut self, overriding: bool) -> Vec<Effect> {
        if let Err(m) = self.require_balance() {
            return self.say(m);
        }
        let Some(entry) = self.bench_plan() else {
            return self.say("no open plan to weigh for".into());
        };
        let Some(plan) = entry.plan.as_ref() else {
            return self.say("the plan cannot be read".into());
        };
        let Some(next) = bench::next_addition(plan, &entry.progress) else {
            return self.say("every step of this plan is done".into());
        };
        let Some(reading) = self.balance.reading.clone() else {
            return self.say("no reading from the balance yet".into());
        };
        let where_ = bench::band(reading.grams, next.target_g, next.tolerance_g);
        if !overriding {
            if !reading.stable {
                return self.say("the reading is not stable yet; wait for it to settle".into());
            }
            if where_ != bench::Band::Inside {
                return self.say(format!(
                    "{:.2} g is outside {:.2} g +- {:.2} g; adjust, or press O to record it anyway",
                    reading.grams, next.target_g, next.tolerance_g
                ));
            }
        }
        let step = &plan.steps[next.step_index];
        let input = &step.inputs[next.input_index];
        let source = match bench::resolve_source(plan, input, &self.lab.containers, &self.lab.lots)
        {
            Ok(s) => s,
            Err(m) => return self.say(m),
        };
        let mut target = Target::new_or_existing(&next.container, next.container_kind);
        if let Some(c) = target.create.as_mut() {
            c.made_by = Some(self.operator.clone());
            c.note = Some(format!("plan {} step {}", entry.summary.name, step.id));
        }
        let w = NewWeighing {
            plan_id: Some(entry.summary.id),
            step_id: Some(next.step_id.clone()),
            completes_step: next.completes_step,
            source,
            target,
            target_g: Some(next.target_g),
            actual_g: reading.grams,
            stable: reading.stable,
            raw_frames: vec![reading.raw.clone()],
            balance_id: self.balance.name.clone(),
            operator: self.operator.clone(),
            note: (overriding && where_ != bench::Band::Inside || !reading.stable).then(|| {
                format!(
                    "recorded with override: {:.4} g against {:.4} g +- {:.4} g{}",
                    reading.grams,
                    next.target_g,
                    next.tolerance_g,
                    if reading.stable { "" } else { ", unstable" }
                )
            }),
        };
        self.message = Some(format!(
            "recorded {:.2} g of {} into {}",
            reading.grams, next.what, next.container
        ));
        vec![Effect::Record(Box::new(w)), Effect::Tare, Effect::Reload]
    }
}
