//! The bench's decisions on re-optimisation proposals (schema 3, `bench_decisions`): accepted or
//! declined, with the amounts and predicted CIEDE2000 the technician saw, one append-only row per
//! decision. The store places each decision after the plan's newest weighing inside the writing
//! transaction, so a resumed run knows exactly where in the sequence of weighings it was taken.

use rusqlite::{params, OptionalExtension, Row};
use serde::{Deserialize, Serialize};

use crate::domain::{PlanId, WeighingId};
use crate::error::{Result, StoreError};
use crate::rows::clean_name;
use crate::Store;

pub type DecisionId = i64;

/// What the technician chose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DecisionKind {
    /// The re-optimised amounts were taken.
    Accepted,
    /// The proposal was declined: the step goes on with the best rescaling.
    Declined,
}

impl DecisionKind {
    pub fn as_str(self) -> &'static str {
        match self {
            DecisionKind::Accepted => "accepted",
            DecisionKind::Declined => "declined",
        }
    }
}

/// A decision to record.
#[derive(Debug, Clone, PartialEq)]
pub struct NewDecision {
    pub plan_id: PlanId,
    pub step_id: String,
    pub decision: DecisionKind,
    /// Why the step's ratios could not be restored.
    pub reason: String,
    /// The step's target of every input from now on, g.
    pub targets_g: Vec<f64>,
    /// The proposal shown (JSON), if one could be computed.
    pub proposal: Option<serde_json::Value>,
    /// Predicted CIEDE2000 against the planned part with the re-optimised amounts.
    pub delta_e00_proposed: Option<f64>,
    /// Predicted CIEDE2000 against the planned part with the declined (rescaled) amounts.
    pub delta_e00_declined: Option<f64>,
    pub summary: String,
    pub operator: String,
}

/// A recorded decision.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchDecision {
    pub id: DecisionId,
    pub plan_id: PlanId,
    pub step_id: String,
    /// The plan's newest weighing when the decision was taken (`None`: before any).
    pub after_weighing_id: Option<WeighingId>,
    pub decision: DecisionKind,
    pub reason: String,
    pub targets_g: Vec<f64>,
    pub proposal: Option<serde_json::Value>,
    pub delta_e00_proposed: Option<f64>,
    pub delta_e00_declined: Option<f64>,
    pub summary: String,
    pub operator: String,
    pub created: chrono::DateTime<chrono::Utc>,
}

fn check_delta(what: &str, v: Option<f64>) -> Result<()> {
    match v {
        Some(x) if !(x.is_finite() && x >= 0.0) => Err(StoreError::Invalid(format!(
            "{what} is {x}; a predicted colour difference must be a finite number of at least 0"
        ))),
        _ => Ok(()),
    }
}

impl Store {
    /// Record a decision in one transaction, placed after the plan's newest weighing.
    pub fn record_decision(&mut self, d: &NewDecision) -> Result<DecisionId> {
        let step_id = clean_name("a step id", &d.step_id)?;
        let operator = clean_name("an operator name", &d.operator)?;
        if d.summary.trim().is_empty() {
            return Err(StoreError::Invalid(
                "a bench decision needs a summary of what was decided".into(),
            ));
        }
        if d.targets_g.is_empty() {
            return Err(StoreError::Invalid(format!(
                "the decision at step {step_id} gives no targets; it must give one per input of the step"
            )));
        }
        for &g in &d.targets_g {
            if !(g.is_finite() && g >= 0.0) {
                return Err(StoreError::InvalidMass {
                    what: "a decided target",
                    value: g,
                    rule: "of at least 0",
                });
            }
        }
        check_delta(
            "the predicted \u{394}E00 of the re-optimised part",
            d.delta_e00_proposed,
        )?;
        check_delta(
            "the predicted \u{394}E00 of the declined part",
            d.delta_e00_declined,
        )?;
        let targets = serde_json::to_string(&d.targets_g)?;
        let proposal = d.proposal.as_ref().map(serde_json::to_string).transpose()?;
        self.write(|tx| {
            tx.query_row("SELECT id FROM plans WHERE id = ?1", [d.plan_id], |r| {
                r.get::<_, i64>(0)
            })
            .optional()?
            .ok_or(StoreError::UnknownPlan(d.plan_id))?;
            let after: Option<WeighingId> = tx.query_row(
                "SELECT MAX(id) FROM weighings WHERE plan_id = ?1",
                [d.plan_id],
                |r| r.get(0),
            )?;
            tx.execute(
                "INSERT INTO bench_decisions (plan_id, step_id, after_weighing_id, decision, reason, \
                 targets_g_json, proposal_json, delta_e00_proposed, delta_e00_declined, summary, \
                 operator, created) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12)",
                params![
                    d.plan_id,
                    step_id,
                    after,
                    d.decision.as_str(),
                    d.reason,
                    targets,
                    proposal,
                    d.delta_e00_proposed,
                    d.delta_e00_declined,
                    d.summary,
                    operator,
                    crate::now()
                ],
            )?;
            Ok(tx.last_insert_rowid())
        })
    }

    /// The plan's decisions, oldest first.
    pub fn decisions(&self, plan_id: PlanId) -> Result<Vec<BenchDecision>> {
        self.conn
            .query_row("SELECT id FROM plans WHERE id = ?1", [plan_id], |r| {
                r.get::<_, i64>(0)
            })
            .optional()?
            .ok_or(StoreError::UnknownPlan(plan_id))?;
        let mut st = self.conn.prepare(
            "SELECT id, plan_id, step_id, after_weighing_id, decision, reason, targets_g_json, \
             proposal_json, delta_e00_proposed, delta_e00_declined, summary, operator, created \
             FROM bench_decisions WHERE plan_id = ?1 ORDER BY id",
        )?;
        let rows = st.query_map([plan_id], read_row)?;
        rows.map(|r| r?).collect()
    }
}

/// One row; the JSON columns are parsed after the row is read, so a bad one is a clear error.
fn read_row(r: &Row<'_>) -> rusqlite::Result<Result<BenchDecision>> {
    let kind: String = r.get(4)?;
    let targets: String = r.get(6)?;
    let proposal: Option<String> = r.get(7)?;
    let id: DecisionId = r.get(0)?;
    let parsed = (|| -> Result<(DecisionKind, Vec<f64>, Option<serde_json::Value>)> {
        let kind = match kind.as_str() {
            "accepted" => DecisionKind::Accepted,
            "declined" => DecisionKind::Declined,
            other => {
                return Err(StoreError::Invalid(format!(
                    "bench decision {id} is '{other}', neither accepted nor declined"
                )))
            }
        };
        let targets: Vec<f64> = serde_json::from_str(&targets)?;
        let proposal = proposal.as_deref().map(serde_json::from_str).transpose()?;
        Ok((kind, targets, proposal))
    })();
    let out = match parsed {
        Ok((decision, targets_g, proposal)) => Ok(BenchDecision {
            id,
            plan_id: r.get(1)?,
            step_id: r.get(2)?,
            after_weighing_id: r.get(3)?,
            decision,
            reason: r.get(5)?,
            targets_g,
            proposal,
            delta_e00_proposed: r.get(8)?,
            delta_e00_declined: r.get(9)?,
            summary: r.get(10)?,
            operator: r.get(11)?,
            created: r.get(12)?,
        }),
        Err(e) => Err(e),
    };
    Ok(out)
}
