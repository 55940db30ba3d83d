//! `db check`: the database agrees with itself. SQLite's own integrity and foreign-key checks,
//! then the mass accounting: each container's mass is the sum of its ledger, its per-material
//! masses are the sums of their ledger lines and add up to its mass, every transfer moves as much
//! out of its source as into its target, and each weighing chain moved what its last row says;
//! every bench decision is placed after a weighing of its own plan, and no container holds the
//! weighings of two plan runs.

use rusqlite::Connection;
use serde::Serialize;

use crate::error::Result;
use crate::mass::ng_to_g;
use crate::Store;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Problem {
    /// What the problem is about: `container LABEL`, `weighing N`, `sqlite`.
    pub subject: String,
    pub message: String,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckReport {
    pub integrity: String,
    pub schema_version: usize,
    pub containers_checked: usize,
    pub weighings_checked: usize,
    pub problems: Vec<Problem>,
}

impl CheckReport {
    pub fn ok(&self) -> bool {
        self.problems.is_empty()
    }
}

impl Store {
    pub fn check(&self) -> Result<CheckReport> {
        check(&self.conn)
    }
}

fn rows<T>(
    conn: &Connection,
    sql: &str,
    f: impl FnMut(&rusqlite::Row<'_>) -> rusqlite::Result<T>,
) -> Result<Vec<T>> {
    let mut st = conn.prepare(sql)?;
    let v = st.query_map([], f)?.collect::<rusqlite::Result<Vec<_>>>()?;
    Ok(v)
}

/// id, source container, target, corrects, actual_ng, moved into target, moved out of source,
/// movements elsewhere.
type WeighingRow = (i64, Option<i64>, i64, Option<i64>, i64, i64, i64, i64);

pub(crate) fn check(conn: &Connection) -> Result<CheckReport> {
    let mut problems = vec![];
    let mut p = |subject: String, message: String| problems.push(Problem { subject, message });

    let integrity: Vec<String> = rows(conn, "PRAGMA integrity_check", |r| r.get(0))?;
    let integrity = integrity.join("; ");
    if integrity != "ok" {
        p(
            "sqlite".into(),
            format!("PRAGMA integrity_check: {integrity}"),
        );
    }
    for (table, rowid, parent) in rows(conn, "PRAGMA foreign_key_check", |r| {
        Ok((
            r.get::<_, String>(0)?,
            r.get::<_, Option<i64>>(1)?,
            r.get::<_, String>(2)?,
        ))
    })? {
        p(
            "sqlite".into(),
            format!("row {rowid:?} of {table} refers to a missing {parent}"),
        );
    }

    // Container mass against its ledger.
    for (label, mass, ledger) in rows(
        conn,
        "SELECT c.label, c.mass_ng, COALESCE((SELECT SUM(delta_ng) FROM movements m WHERE m.container_id = c.id), 0)
         FROM containers c ORDER BY c.label",
        |r| Ok((r.get::<_, String>(0)?, r.get::<_, i64>(1)?, r.get::<_, i64>(2)?)),
    )? {
        if mass != ledger {
            p(format!("container {label}"), format!("mass is {} g but its history sums to {} g", ng_to_g(mass), ng_to_g(ledger)));
        }
    }
    // Components add up to the mass.
    for (label, mass, comps) in rows(
        conn,
        "SELECT c.label, c.mass_ng, COALESCE((SELECT SUM(mass_ng) FROM container_components cc WHERE cc.container_id = c.id), 0)
         FROM containers c ORDER BY c.label",
        |r| Ok((r.get::<_, String>(0)?, r.get::<_, i64>(1)?, r.get::<_, i64>(2)?)),
    )? {
        if mass != comps {
            p(
                format!("container {label}"),
                format!("its materials add up to {} g, not its mass of {} g (composition sums to {:.9} of the contents)", ng_to_g(comps), ng_to_g(mass), comps as f64 / mass.max(1) as f64),
            );
        }
    }
    // Each material's mass against its ledger lines, both ways.
    for (label, material, stored, ledger) in rows(
        conn,
        "WITH l AS (SELECT m.container_id, mc.material_id, SUM(mc.delta_ng) AS ng
                    FROM movement_components mc JOIN movements m ON m.id = mc.movement_id
                    GROUP BY m.container_id, mc.material_id),
              s AS (SELECT container_id, material_id, mass_ng AS ng FROM container_components),
              k AS (SELECT container_id, material_id FROM l UNION SELECT container_id, material_id FROM s)
         SELECT c.label, mat.name, COALESCE(s.ng, 0), COALESCE(l.ng, 0)
         FROM k JOIN containers c ON c.id = k.container_id JOIN materials mat ON mat.id = k.material_id
         LEFT JOIN s ON s.container_id = k.container_id AND s.material_id = k.material_id
         LEFT JOIN l ON l.container_id = k.container_id AND l.material_id = k.material_id
         WHERE COALESCE(s.ng, 0) <> COALESCE(l.ng, 0) ORDER BY c.label, mat.name",
        |r| Ok((r.get::<_, String>(0)?, r.get::<_, String>(1)?, r.get::<_, i64>(2)?, r.get::<_, i64>(3)?)),
    )? {
        p(format!("container {label}"), format!("holds {} g of {material} but its history gives {} g", ng_to_g(stored), ng_to_g(ledger)));
    }
    for (label, material, ng) in rows(
        conn,
        "SELECT c.label, mat.name, cc.mass_ng FROM container_components cc JOIN containers c ON c.id = cc.container_id
         JOIN materials mat ON mat.id = cc.material_id WHERE cc.mass_ng < 0",
        |r| Ok((r.get::<_, String>(0)?, r.get::<_, String>(1)?, r.get::<_, i64>(2)?)),
    )? {
        p(format!("container {label}"), format!("negative mass of {material}: {} g", ng_to_g(ng)));
    }
    // Each movement's split adds up to the movement.
    for (id, label, delta, split) in rows(
        conn,
        "SELECT m.id, c.label, m.delta_ng, COALESCE((SELECT SUM(delta_ng) FROM movement_components mc WHERE mc.movement_id = m.id), 0)
         FROM movements m JOIN containers c ON c.id = m.container_id
         WHERE m.delta_ng <> COALESCE((SELECT SUM(delta_ng) FROM movement_components mc WHERE mc.movement_id = m.id), 0)",
        |r| Ok((r.get::<_, i64>(0)?, r.get::<_, String>(1)?, r.get::<_, i64>(2)?, r.get::<_, i64>(3)?)),
    )? {
        p(format!("container {label}"), format!("movement {id} of {} g is split into materials summing to {} g", ng_to_g(delta), ng_to_g(split)));
    }
    // States.
    for (label, state, mass) in rows(
        conn,
        "SELECT label, state, mass_ng FROM containers WHERE (state = 'used_up' AND mass_ng <> 0) OR (state = 'discarded' AND mass_ng <> 0)",
        |r| Ok((r.get::<_, String>(0)?, r.get::<_, String>(1)?, r.get::<_, i64>(2)?)),
    )? {
        p(format!("container {label}"), format!("is {state} but holds {} g", ng_to_g(mass)));
    }

    // Weighings: each moves into its target, out of a container source by the same amount, and
    // each chain of corrections moved in total what its last row says.
    let weighings: Vec<WeighingRow> = rows(
        conn,
        "SELECT w.id, w.source_container_id, w.target_container_id, w.corrects_id, w.actual_ng,
                COALESCE((SELECT SUM(delta_ng) FROM movements m WHERE m.weighing_id = w.id AND m.container_id = w.target_container_id), 0),
                COALESCE((SELECT SUM(delta_ng) FROM movements m WHERE m.weighing_id = w.id AND m.container_id = w.source_container_id), 0),
                (SELECT COUNT(*) FROM movements m WHERE m.weighing_id = w.id
                    AND m.container_id NOT IN (w.target_container_id, COALESCE(w.source_container_id, -1)))
         FROM weighings w ORDER BY w.id",
        |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?, r.get(5)?, r.get(6)?, r.get(7)?)),
    )?;
    let by_id: std::collections::HashMap<i64, (Option<i64>, i64, i64)> =
        weighings.iter().map(|w| (w.0, (w.3, w.4, w.5))).collect();
    let corrected: std::collections::HashSet<i64> = weighings.iter().filter_map(|w| w.3).collect();
    for &(id, src, _tgt, corrects, actual, into_target, out_of_source, stray) in &weighings {
        let subject = format!("weighing {id}");
        if src.is_some() && into_target != -out_of_source {
            p(
                subject.clone(),
                format!(
                    "put {} g into its target but took {} g from its source",
                    ng_to_g(into_target),
                    ng_to_g(-out_of_source)
                ),
            );
        }
        if stray > 0 {
            p(
                subject.clone(),
                "moved mass in a container that is neither its source nor its target".into(),
            );
        }
        if corrects.is_none() && into_target != actual {
            p(
                subject.clone(),
                format!(
                    "records {} g but moved {} g",
                    ng_to_g(actual),
                    ng_to_g(into_target)
                ),
            );
        }
        if !corrected.contains(&id) {
            // The head of a chain: the chain's movements sum to this row's amount.
            let mut total = 0i64;
            let mut cur = Some(id);
            let mut steps = 0;
            while let Some(c) = cur {
                let Some(&(prev, _, moved)) = by_id.get(&c) else {
                    break;
                };
                total += moved;
                cur = prev;
                steps += 1;
                if steps > weighings.len() {
                    p(subject.clone(), "circular correction chain".into());
                    break;
                }
            }
            if total != actual {
                p(
                    subject.clone(),
                    format!(
                        "its correction chain moved {} g in total but it says {} g",
                        ng_to_g(total),
                        ng_to_g(actual)
                    ),
                );
            }
        }
    }

    // A bench decision is replayed after the weighing it names: that weighing must be its plan's.
    let misplaced: Vec<(i64, i64, i64)> = rows(
        conn,
        "SELECT d.id, d.plan_id, w.id FROM bench_decisions d JOIN weighings w ON w.id = d.after_weighing_id \
         WHERE w.plan_id IS NOT d.plan_id ORDER BY d.id",
        |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
    )?;
    for (id, plan, w) in misplaced {
        p(
            format!("bench decision {id}"),
            format!("it is placed after weighing {w}, which is not a weighing of its plan {plan}"),
        );
    }

    // A container is made by at most one plan run: two runs in one container mean the database
    // no longer matches the shelf (each plan step makes its own container).
    let mixed: Vec<(String, String)> = rows(
        conn,
        "SELECT label, group_concat(plan_id, ', ') FROM \
         (SELECT DISTINCT c.id AS cid, c.label AS label, w.plan_id AS plan_id FROM weighings w \
          JOIN containers c ON c.id = w.target_container_id WHERE w.plan_id IS NOT NULL \
          ORDER BY c.id, w.plan_id) \
         GROUP BY cid HAVING COUNT(*) > 1 ORDER BY cid",
        |r| Ok((r.get(0)?, r.get(1)?)),
    )?;
    for (label, plans) in mixed {
        p(
            format!("container {label}"),
            format!(
                "it holds weighings of different plan runs (plans {plans}); each plan step makes its \
                 own container, so this one no longer matches the shelf"
            ),
        );
    }

    let containers_checked: i64 =
        conn.query_row("SELECT COUNT(*) FROM containers", [], |r| r.get(0))?;
    Ok(CheckReport {
        integrity,
        schema_version: crate::open::user_version(conn)?,
        containers_checked: containers_checked as usize,
        weighings_checked: weighings.len(),
        problems,
    })
}
