//! Plans as the planner made them (its Plan JSON, stored whole) and the bench's progress through
//! them: which steps are done and which weighings were recorded under each.

use rusqlite::{params, Connection, OptionalExtension};

use crate::domain::*;
use crate::error::{Result, StoreError};
use crate::rows::clean_name;
use crate::Store;

impl Store {
    /// Store a plan (the planner's Plan JSON) and return its id.
    pub fn save_plan(
        &mut self,
        name: &str,
        plan: &serde_json::Value,
        status: PlanStatus,
    ) -> Result<PlanId> {
        let name = clean_name("a plan name", name)?;
        let json = serde_json::to_string(plan)?;
        self.write(|tx| {
            tx.execute(
                "INSERT INTO plans (name, created, status, plan_json) VALUES (?1, ?2, ?3, ?4)",
                params![name, crate::now(), status.as_str(), json],
            )?;
            Ok(tx.last_insert_rowid())
        })
    }

    pub fn plan(&self, id: PlanId) -> Result<StoredPlan> {
        let row: Option<(String, chrono::DateTime<chrono::Utc>, String, String)> = self
            .conn
            .query_row(
                "SELECT name, created, status, plan_json FROM plans WHERE id = ?1",
                [id],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)),
            )
            .optional()?;
        let (name, created, status, json) = row.ok_or(StoreError::UnknownPlan(id))?;
        Ok(StoredPlan {
            summary: PlanSummary {
                id,
                name,
                created,
                status: status.parse()?,
            },
            plan: serde_json::from_str(&json)?,
        })
    }

    pub fn plans(&self) -> Result<Vec<PlanSummary>> {
        let mut st = self
            .conn
            .prepare("SELECT id, name, created, status FROM plans ORDER BY id")?;
        let rows = st.query_map([], |r| {
            Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get::<_, String>(3)?))
        })?;
        rows.map(|row| {
            let (id, name, created, status) = row?;
            Ok(PlanSummary {
                id,
                name,
                created,
                status: status.parse()?,
            })
        })
        .collect()
    }

    pub fn set_plan_status(&mut self, id: PlanId, status: PlanStatus) -> Result<()> {
        self.write(|tx| {
            let n = tx.execute(
                "UPDATE plans SET status = ?2 WHERE id = ?1",
                params![id, status.as_str()],
            )?;
            if n == 0 {
                return Err(StoreError::UnknownPlan(id));
            }
            Ok(())
        })
    }

    /// Mark a step done without a weighing (a step that weighs nothing). Marking twice is harmless.
    pub fn mark_step_done(&mut self, plan_id: PlanId, step_id: &str) -> Result<()> {
        self.write(|tx| {
            require_plan(tx, plan_id)?;
            insert_done(tx, plan_id, step_id, None)
        })
    }

    /// What the bench needs to resume: done steps and every weighing under the plan.
    pub fn plan_progress(&self, plan_id: PlanId) -> Result<PlanProgress> {
        require_plan(&self.conn, plan_id)?;
        let mut st = self.conn.prepare("SELECT step_id, weighing_id, done_at FROM plan_steps_done WHERE plan_id = ?1 ORDER BY done_at, step_id")?;
        let done_steps = st
            .query_map([plan_id], |r| {
                Ok(DoneStep {
                    step_id: r.get(0)?,
                    weighing_id: r.get(1)?,
                    done_at: r.get(2)?,
                })
            })?
            .collect::<rusqlite::Result<Vec<_>>>()?;
        let weighings =
            crate::weighing::weighings_where(&self.conn, "w.plan_id = ?1", params![plan_id])?;
        Ok(PlanProgress {
            plan_id,
            done_steps,
            weighings,
        })
    }
}

fn require_plan(conn: &Connection, id: PlanId) -> Result<()> {
    conn.query_row("SELECT id FROM plans WHERE id = ?1", [id], |r| {
        r.get::<_, i64>(0)
    })
    .optional()?
    .ok_or(StoreError::UnknownPlan(id))?;
    Ok(())
}

pub(crate) fn insert_done(
    conn: &Connection,
    plan_id: PlanId,
    step_id: &str,
    weighing: Option<WeighingId>,
) -> Result<()> {
    let step_id = clean_name("a step id", step_id)?;
    conn.prepare_cached("INSERT OR IGNORE INTO plan_steps_done (plan_id, step_id, weighing_id, done_at) VALUES (?1, ?2, ?3, ?4)")?
        .execute(params![plan_id, step_id, weighing, crate::now()])?;
    Ok(())
}
