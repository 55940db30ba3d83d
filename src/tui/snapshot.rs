//! A read-only copy of what the screens show, loaded from the lab database in one go. Views
//! render this snapshot and never touch the database; the session reloads it after each write.

use std::collections::BTreeMap;

use anyhow::{Context as _, Result};
use chrono::{DateTime, NaiveDate, Utc};
use tintlab_dilution::Plan;
use tintlab_measure::Measurement;
use tintlab_model::{PigmentSet, Recipe};
use tintlab_store::{
    Container, ContainerDetail, ContainerState, Lot, PlanProgress, PlanStatus, PlanSummary, Store,
    Weighing,
};

/// One stored plan with the bench's progress through it.
#[derive(Debug, Clone)]
pub struct PlanEntry {
    pub summary: PlanSummary,
    /// `None` when the stored JSON is not a plan this version reads (the error says why).
    pub plan: Option<Plan>,
    pub plan_error: Option<String>,
    pub progress: PlanProgress,
    /// The bench's decisions on re-optimisation proposals (replayed on resume).
    pub decisions: Vec<tintlab_store::BenchDecision>,
}

impl PlanEntry {
    pub fn done_steps(&self) -> usize {
        self.progress.done_steps.len()
    }
    pub fn total_steps(&self) -> usize {
        self.plan.as_ref().map_or(0, |p| p.steps.len())
    }
    pub fn is_open(&self) -> bool {
        matches!(self.summary.status, PlanStatus::Active | PlanStatus::Draft)
    }
}

#[derive(Debug, Clone)]
pub struct LabSnapshot {
    pub db: String,
    /// The day "expires in N days" counts from.
    pub today: NaiveDate,
    pub containers: Vec<Container>,
    pub details: BTreeMap<String, ContainerDetail>,
    pub lots: Vec<Lot>,
    pub weighings: Vec<Weighing>,
    pub plans: Vec<PlanEntry>,
    pub targets: Vec<Measurement>,
    pub recipes: Vec<Recipe>,
    /// Oldest first; the newest is the one in use ([`LabSnapshot::pigment_set_in_use`]).
    pub pigment_sets: Vec<PigmentSet>,
    /// Measurements stored on samples (the dilution database and replicas).
    pub sample_measurements: Vec<super::measurements::SampleMeasurement>,
    /// Every target's replicas with their distance to it, by target name.
    pub target_history: BTreeMap<String, Vec<super::history::HistoryRow>>,
}

impl LabSnapshot {
    pub fn load(store: &Store, today: NaiveDate) -> Result<LabSnapshot> {
        let containers = store.containers().context("cannot list the containers")?;
        let mut details = BTreeMap::new();
        for c in &containers {
            details.insert(c.label.clone(), store.container_detail(&c.label)?);
        }
        let mut plans = Vec::new();
        for summary in store.plans()? {
            let stored = store.plan(summary.id)?;
            let (plan, plan_error) = match serde_json::from_value::<Plan>(stored.plan) {
                Ok(p) => (Some(p), None),
                Err(e) => (None, Some(format!("the stored plan cannot be read: {e}"))),
            };
            let progress = store.plan_progress(summary.id)?;
            let decisions = store.decisions(summary.id)?;
            plans.push(PlanEntry {
                summary,
                plan,
                plan_error,
                progress,
                decisions,
            });
        }
        let mut snapshot = LabSnapshot {
            db: store.path().display().to_string(),
            today,
            containers,
            details,
            lots: store.lots()?,
            weighings: store.weighings()?,
            plans,
            targets: named_json(
                store,
                "SELECT measurement_json FROM targets ORDER BY name",
                |t| Measurement::from_json_str(t).map_err(|e| e.to_string()),
            )?,
            recipes: named_json(store, "SELECT recipe_json FROM recipes ORDER BY id", |t| {
                serde_json::from_str::<Recipe>(t).map_err(|e| e.to_string())
            })?,
            pigment_sets: named_json(
                store,
                "SELECT pigment_set_json FROM pigment_sets ORDER BY created, id",
                |t| serde_json::from_str::<PigmentSet>(t).map_err(|e| e.to_string()),
            )?,
            sample_measurements: super::measurements::load_sample_measurements(store)?,
            target_history: BTreeMap::new(),
        };
        snapshot.target_history = super::history::load(store, &snapshot.targets)?;
        Ok(snapshot)
    }

    /// The pigment set recipes and fits use: the newest stored (as `--db LAB` chooses).
    pub fn pigment_set_in_use(&self) -> Option<&PigmentSet> {
        self.pigment_sets.last()
    }

    pub fn open_containers(&self) -> impl Iterator<Item = &Container> {
        self.containers
            .iter()
            .filter(|c| c.state == ContainerState::Open)
    }

    /// Move every stored time and date by the same amount so that `today` becomes `day` and
    /// all times read `at`: deterministic renders for snapshot tests.
    pub fn pin_times(&mut self, day: NaiveDate, at: DateTime<Utc>) {
        let shift = day - self.today;
        self.today = day;
        for l in &mut self.lots {
            l.received += shift;
            if let Some(e) = l.expiry.as_mut() {
                *e += shift;
            }
        }
        for c in &mut self.containers {
            c.created = at;
        }
        for d in self.details.values_mut() {
            d.container.created = at;
            for h in &mut d.history {
                h.created = at;
            }
        }
        for w in &mut self.weighings {
            w.created = at;
        }
        for p in &mut self.plans {
            p.summary.created = at;
            for d in &mut p.progress.done_steps {
                d.done_at = at;
            }
            for w in &mut p.progress.weighings {
                w.created = at;
            }
        }
        self.db = "demo-lab.sqlite".into();
    }
}

/// Read the JSON column of a records table (the store keeps them by name but lists none).
fn named_json<T>(
    store: &Store,
    sql: &str,
    parse: impl Fn(&str) -> Result<T, String>,
) -> Result<Vec<T>> {
    let mut st = store.connection().prepare(sql)?;
    let rows = st.query_map([], |r| r.get::<_, String>(0))?;
    let mut out = Vec::new();
    for row in rows {
        let text = row?;
        match parse(&text) {
            Ok(v) => out.push(v),
            Err(e) => tracing::warn!("skipping an unreadable record: {e}"),
        }
    }
    Ok(out)
}
