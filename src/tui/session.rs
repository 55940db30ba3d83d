//! The session: the app state plus the things it acts on (the lab database, the balance
//! thread, the running job). It turns actions into state changes and carries out the effects;
//! the terminal loop and the tests both drive it through [`Session::dispatch`].

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{bail, Context as _, Result};
use chrono::NaiveDate;
use tintlab_store::Store;

use super::action::Action;
use super::app::{App, Effect, JobView, RecipeView};
use super::keymap::KeyMap;
use super::snapshot::LabSnapshot;
use super::worker::{BalanceCommand, BalanceLink, Job};

pub struct Session {
    pub app: App,
    pub store: Store,
    pub balance: Option<BalanceLink>,
    pub job: Option<Job<RecipeView>>,
    /// The Measurements / Pigments task (src/tui/labwork.rs).
    pub lab_task: Option<super::labwork::Running>,
    /// The Editor screen's computation (src/tui/editor.rs).
    pub editor_job: Option<super::editor::EditorJob>,
    /// The Plan screen's planner run (src/tui/plan.rs).
    pub plan_job: Option<Job<super::plan::PlanOutcome>>,
    /// The Bench screen's re-optimisation (src/tui/bench.rs).
    pub bench_job: Option<super::bench::ProposalJob>,
    /// The shipped data directory (reflectance tables for the forward model).
    pub data_dir: PathBuf,
    today: NaiveDate,
}

impl Session {
    pub fn new(
        store: Store,
        keymap: KeyMap,
        truecolor: bool,
        today: NaiveDate,
        data_dir: PathBuf,
    ) -> Result<Session> {
        let lab = LabSnapshot::load(&store, today)?;
        Ok(Session {
            app: App::new(lab, keymap, truecolor),
            store,
            balance: None,
            job: None,
            lab_task: None,
            editor_job: None,
            plan_job: None,
            bench_job: None,
            data_dir,
            today,
        })
    }

    pub fn attach_balance(&mut self, link: BalanceLink) {
        self.app.balance.name = Some(link.name.clone());
        self.app.balance.simulated = link.simulated;
        self.balance = Some(link);
    }

    pub fn reload(&mut self) -> Result<()> {
        self.app.lab = LabSnapshot::load(&self.store, self.today)?;
        Ok(())
    }

    pub fn dispatch(&mut self, action: Action) {
        for effect in self.app.apply(action) {
            if let Err(e) = self.run_effect(effect) {
                self.app.message = Some(crate::errors::chain_text(&e));
                tracing::warn!("{}", crate::errors::chain_text(&e));
            }
        }
    }

    fn run_effect(&mut self, effect: Effect) -> Result<()> {
        match effect {
            Effect::Record(w) => {
                let r = self
                    .store
                    .record_weighing(&w)
                    .context("the weighing was NOT recorded")?;
                if !r.warnings.is_empty() {
                    self.app.message = Some(r.warnings.join("; "));
                }
                tracing::info!(weighing = r.weighing_id, "recorded");
            }
            Effect::Tare => {
                if let Some(b) = &self.balance {
                    let _ = b.commands.send(BalanceCommand::Tare);
                    // The next readings are stale until the tare lands.
                    self.app.balance.reading = None;
                }
            }
            Effect::Pour(g, d) => {
                if let Some(b) = &self.balance {
                    let _ = b.commands.send(BalanceCommand::Pour(g, d));
                }
            }
            Effect::Reload => self.reload()?,
            Effect::Lab(e) => self.run_lab_effect(e)?,
            Effect::Editor(e) => super::editor::run_effect(self, e)?,
            Effect::Plan(e) => super::plan::run_effect(self, e)?,
            Effect::Bench(e) => super::bench::run_effect(self, e)?,
            Effect::CancelJob => {
                if let Some(j) = self.job.take() {
                    j.cancel();
                    self.app.message = Some(format!("cancelled: {}", j.name));
                }
                self.app.job = None;
            }
            Effect::StoreRecipe { target } => self.store_recipe(&target)?,
            Effect::ComputeRecipe { target } => {
                let m = self.app.lab.targets[target].clone();
                let set = self
                    .app
                    .lab
                    .pigment_set_in_use()
                    .cloned()
                    .context("the lab has no pigment set")?;
                let data_dir = self.data_dir.clone();
                let name = format!("recipe for {}", m.name);
                let job = Job::spawn(name.clone(), move || {
                    let result = tintlab_fit::forward::default_model(&data_dir)
                        .and_then(|model| {
                            tintlab_fit::recipe::optimise_recipe(
                                model.as_ref(),
                                &set,
                                &m,
                                &Default::default(),
                            )
                        })
                        .map_err(|e| e.to_string());
                    RecipeView {
                        target: m.name.clone(),
                        result,
                    }
                });
                self.app.job = Some(JobView {
                    name,
                    elapsed_s: 0.0,
                });
                self.job = Some(job);
            }
        }
        Ok(())
    }

    /// Store the recipe computed for `target` as a lab record with its predicted appearance,
    /// under the first free name of `TARGET`, `TARGET v2`, ... (a stored name is never
    /// overwritten); the Editor and the Plan batch builder list it from then on.
    fn store_recipe(&mut self, target: &str) -> Result<()> {
        let Some(Ok(result)) = self
            .app
            .recipes
            .iter()
            .find(|r| r.target == target)
            .map(|r| r.result.clone())
        else {
            bail!("no computed recipe for {target} to store");
        };
        let set = self
            .app
            .lab
            .pigment_set_in_use()
            .cloned()
            .context("the lab has no pigment set")?;
        let model = tintlab_fit::forward::default_model(&self.data_dir)?;
        let prediction = crate::recipe_record::predict(&set, model.as_ref(), &result)?;
        let name = self.store.free_recipe_name(target)?;
        let origin = crate::recipe_record::Origin {
            target,
            pigment_set: &set.name,
            method: tintlab_store::RecipeMethod::Global,
            parent: None,
            part_mass_g: None,
            settings: serde_json::json!({"method": "global", "from": "the app's Targets screen"}),
        };
        let rec = crate::recipe_record::new_record(&name, &result, &prediction, &origin)?;
        self.store
            .save_recipe_record(&rec)
            .context("the recipe was NOT stored")?;
        self.reload()?;
        self.app.message = Some(format!(
            "stored as recipe \"{name}\"; the Editor and the Plan batch builder list it"
        ));
        tracing::info!(recipe = %name, target, "recipe stored from the TUI");
        Ok(())
    }

    /// Take in what the workers produced since the last frame.
    pub fn pump(&mut self) {
        let mut events = Vec::new();
        if let Some(b) = &self.balance {
            while let Ok(a) = b.events.try_recv() {
                events.push(a);
            }
        }
        for a in events {
            self.dispatch(a);
        }
        self.poll_job(None);
        self.poll_lab(None);
        super::editor::poll(self, None);
        super::plan::poll(self, None);
        super::bench::poll(self, None);
    }

    /// Check the job; with `wait`, block up to that long for it (tests).
    pub fn poll_job(&mut self, wait: Option<Duration>) {
        let Some(job) = &self.job else { return };
        let done = match wait {
            Some(t) => job.wait(t),
            None => job.poll(),
        };
        match done {
            Some(view) => {
                self.app.message = Some(match &view.result {
                    Ok(r) => format!("recipe for {} ready ({:.1} s)", view.target, r.seconds),
                    Err(e) => format!("no recipe for {}: {e}", view.target),
                });
                self.app.recipes.retain(|r| r.target != view.target);
                self.app.recipes.push(view);
                self.job = None;
                self.app.job = None;
            }
            None => {
                if let (Some(j), Some(v)) = (&self.job, self.app.job.as_mut()) {
                    v.elapsed_s = j.started.elapsed().as_secs_f64();
                }
            }
        }
    }
}
