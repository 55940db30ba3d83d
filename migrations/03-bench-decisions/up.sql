-- tintlab lab inventory, schema version 3: the bench's decisions.
--
-- When a step's ratios cannot be restored after an off-target addition, the bench proposes a
-- re-optimised recipe with the poured amounts fixed and the technician accepts or declines it.
-- That decision is its own append-only row, written the moment the key is pressed (before any
-- further weighing), so a crash after the decision loses nothing and a resumed run replays it
-- rather than asking again. The row keeps what was shown: the proposal's amounts, the predicted
-- CIEDE2000 of the re-optimised and the declined part, and the targets the step follows from
-- then on. Nothing of schema versions 1 and 2 changes.

CREATE TABLE bench_decisions (
    id                  INTEGER PRIMARY KEY,
    plan_id             INTEGER NOT NULL REFERENCES plans(id),
    step_id             TEXT NOT NULL CHECK (length(step_id) > 0),
    -- The plan's newest weighing when the decision was taken (NULL: none yet). A resumed run
    -- replays the decision before the plan's first weighing after this one.
    after_weighing_id   INTEGER REFERENCES weighings(id),
    decision            TEXT NOT NULL CHECK (decision IN ('accepted', 'declined')),
    -- Why the step's ratios could not be restored.
    reason              TEXT NOT NULL,
    -- The step's target of every input from then on, g (JSON array, in the plan's input order).
    targets_g_json      TEXT NOT NULL,
    -- The proposal shown (the bench's Proposal JSON: amounts, totals, predicted colours), NULL
    -- when none could be computed.
    proposal_json       TEXT,
    -- Predicted CIEDE2000 against the planned part: with the re-optimised and the declined amounts.
    delta_e00_proposed  REAL,
    delta_e00_declined  REAL,
    summary             TEXT NOT NULL,
    operator            TEXT NOT NULL,
    created             TEXT NOT NULL
);
CREATE INDEX bench_decisions_plan ON bench_decisions(plan_id, id);

CREATE TRIGGER bench_decisions_no_update BEFORE UPDATE ON bench_decisions
BEGIN SELECT RAISE(ABORT, 'bench decisions are append-only: record a new decision instead'); END;
CREATE TRIGGER bench_decisions_no_delete BEFORE DELETE ON bench_decisions
BEGIN SELECT RAISE(ABORT, 'bench decisions are append-only: record a new decision instead'); END;
