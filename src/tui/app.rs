//! The app's state and how actions change it. `App::apply` is pure state change; anything that
//! needs the database, the balance or a worker comes back as an [`Effect`] for the session to
//! carry out. Views read `App` and nothing else.

use std::time::Duration;

use tintlab_store::NewWeighing;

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
    /// Targets: store the recipe computed for this target as a lab recipe record (under the
    /// target's name, versioned `NAME v2`, ... when taken: never overwritten).
    StoreRecipe {
        target: String,
    },
    CancelJob,
    Reload,
    /// Measurements and Pigments screens' work (src/tui/labwork.rs).
    Lab(super::labwork::LabEffect),
    /// The Editor screen's work (src/tui/editor.rs).
    Editor(super::editor::EditorEffect),
    /// The Plan screen's batch building and printing (src/tui/plan.rs).
    Plan(super::plan::PlanEffect),
    /// The Bench screen's recording and re-optimisation (src/tui/bench.rs).
    Bench(super::bench::BenchEffect),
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
    /// Measurements: prompt, import, fits, fit-range moves (src/tui/measurements.rs).
    pub meas: super::measurements::MeasState,
    /// Pigments: quality of the set in use, the refit (src/tui/pigments.rs).
    pub pig: super::pigments::PigmentsState,
    /// The Measurements / Pigments task running off the UI thread, with its progress.
    pub task: Option<super::task::TaskView>,
    /// Editor: recipe, variations, name prompt, undo history (src/tui/editor.rs).
    pub editor: super::editor::EditorState,
    /// Plan: the batch builder and the prints (src/tui/plan.rs).
    pub batch: super::plan::PlanState,
    /// Bench: the workflow machine over the bench plan (src/tui/bench.rs).
    pub bench: super::bench::BenchState,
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
            meas: Default::default(),
            pig: Default::default(),
            task: None,
            editor: Default::default(),
            batch: Default::default(),
            bench: Default::default(),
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
        bench::next_addition(p.plan.as_ref()?, &p.summary.name, &p.progress, &p.decisions)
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
        if let Some(effects) = super::editor::apply(self, &action) {
            return effects;
        }
        if let Some(effects) = super::labwork::apply(self, &action) {
            return effects;
        }
        if let Some(effects) = super::plan::apply(self, &action) {
            return effects;
        }
        if let Some(effects) = super::bench::apply(self, &action) {
            return effects;
        }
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
            // Bench keys and results are taken by bench::apply above (the workflow machine).
            Action::Tare
            | Action::SimPour
            | Action::Confirm
            | Action::ConfirmOverride
            | Action::AcceptProposal
            | Action::DeclineProposal
            | Action::BenchRecorded(_)
            | Action::BenchProposal(_) => {}
            // Measurements and Pigments keys are taken by labwork::apply above.
            Action::FitStartLeft
            | Action::FitStartRight
            | Action::FitEndLeft
            | Action::FitEndRight
            | Action::ImportFile
            | Action::Fit
            | Action::Undo
            | Action::NewBatch
            | Action::MoreMass
            | Action::LessMass
            | Action::PlanBatch
            | Action::Print => {}
            Action::SaveResult => {
                if self.screen == Screen::Targets {
                    let Some(t) = self.lab.targets.get(self.target_selected) else {
                        return vec![];
                    };
                    return match self.recipes.iter().find(|r| r.target == t.name) {
                        Some(RecipeView { result: Ok(_), .. }) => vec![Effect::StoreRecipe {
                            target: t.name.clone(),
                        }],
                        Some(RecipeView { result: Err(_), .. }) | None => self.say(format!(
                            "no computed recipe for {} to store: r computes one first",
                            t.name
                        )),
                    };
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
}
