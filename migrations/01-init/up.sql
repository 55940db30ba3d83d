-- tintlab lab inventory, schema version 1.
--
-- Masses are stored as INTEGER nanograms (`*_ng`) so that the accounting is exact: a container's
-- mass is the sum of its movements, and its per-material masses sum to its mass, with no rounding
-- drift. The library converts to and from grams (`*_g`) at its boundary.
--
-- The weighing log and the mass ledger (movements) are append-only: triggers refuse UPDATE and
-- DELETE. Corrections are new weighings that reference the one they correct.

CREATE TABLE materials (
    id              INTEGER PRIMARY KEY,
    name            TEXT NOT NULL UNIQUE,
    kind            TEXT NOT NULL CHECK (kind IN ('pigment', 'base_a', 'catalyst_b')),
    supplier        TEXT,
    colour_ref      TEXT,
    -- part A : part B by mass, for catalysts (10 means 10:1).
    mix_ratio_a_per_b REAL CHECK (mix_ratio_a_per_b IS NULL OR mix_ratio_a_per_b > 0),
    created         TEXT NOT NULL
);

CREATE TABLE lots (
    id              INTEGER PRIMARY KEY,
    material_id     INTEGER NOT NULL REFERENCES materials(id),
    lot_number      TEXT NOT NULL,
    received        TEXT NOT NULL,          -- YYYY-MM-DD
    expiry          TEXT,                   -- YYYY-MM-DD, NULL = does not expire
    created         TEXT NOT NULL,
    UNIQUE (material_id, lot_number)
);

CREATE TABLE containers (
    id              INTEGER PRIMARY KEY,
    label           TEXT NOT NULL UNIQUE,
    kind            TEXT NOT NULL CHECK (kind IN ('master_batch', 'dilution', 'base_stock', 'final_mix', 'cured_sample')),
    state           TEXT NOT NULL DEFAULT 'open' CHECK (state IN ('open', 'used_up', 'discarded', 'cured')),
    mass_ng         INTEGER NOT NULL DEFAULT 0 CHECK (mass_ng >= 0),
    -- Bumped on every change of mass or state: callers can guard against stale reads with it.
    version         INTEGER NOT NULL DEFAULT 0,
    location        TEXT,
    made_by         TEXT,
    created         TEXT NOT NULL,
    note            TEXT
);

-- Current mass of each material in each container (the composition, materialised).
CREATE TABLE container_components (
    container_id    INTEGER NOT NULL REFERENCES containers(id),
    material_id     INTEGER NOT NULL REFERENCES materials(id),
    mass_ng         INTEGER NOT NULL CHECK (mass_ng >= 0),
    PRIMARY KEY (container_id, material_id)
) WITHOUT ROWID;

CREATE TABLE plans (
    id              INTEGER PRIMARY KEY,
    name            TEXT NOT NULL,
    created         TEXT NOT NULL,
    status          TEXT NOT NULL DEFAULT 'active' CHECK (status IN ('draft', 'active', 'done', 'abandoned')),
    plan_json       TEXT NOT NULL
);

CREATE TABLE weighings (
    id                  INTEGER PRIMARY KEY,
    plan_id             INTEGER REFERENCES plans(id),
    step_id             TEXT,
    source_container_id INTEGER REFERENCES containers(id),
    source_lot_id       INTEGER REFERENCES lots(id),
    target_container_id INTEGER NOT NULL REFERENCES containers(id),
    target_g            REAL,
    actual_g            REAL NOT NULL,      -- as the caller gave it
    actual_ng           INTEGER NOT NULL,   -- what the ledger moved (for a correction: the corrected total)
    stable              INTEGER NOT NULL CHECK (stable IN (0, 1)),
    raw_frames          TEXT NOT NULL DEFAULT '[]',  -- JSON array of the balance's raw lines
    balance_id          TEXT,
    operator            TEXT NOT NULL,
    created             TEXT NOT NULL,
    corrects_id         INTEGER REFERENCES weighings(id),
    note                TEXT,
    CHECK ((source_container_id IS NULL) <> (source_lot_id IS NULL)),
    CHECK (actual_ng > 0 OR (corrects_id IS NOT NULL AND actual_ng >= 0))
);
CREATE INDEX weighings_plan ON weighings(plan_id, step_id);
CREATE INDEX weighings_target ON weighings(target_container_id);
CREATE INDEX weighings_source ON weighings(source_container_id);
CREATE INDEX weighings_corrects ON weighings(corrects_id);

-- Steps the bench declared complete, written in the transaction of their last weighing.
CREATE TABLE plan_steps_done (
    plan_id         INTEGER NOT NULL REFERENCES plans(id),
    step_id         TEXT NOT NULL,
    weighing_id     INTEGER REFERENCES weighings(id),
    done_at         TEXT NOT NULL,
    PRIMARY KEY (plan_id, step_id)
) WITHOUT ROWID;

-- The mass ledger: every change of a container's mass, with its per-material split.
CREATE TABLE movements (
    id              INTEGER PRIMARY KEY,
    container_id    INTEGER NOT NULL REFERENCES containers(id),
    kind            TEXT NOT NULL CHECK (kind IN ('transfer', 'opening', 'discard')),
    delta_ng        INTEGER NOT NULL,
    weighing_id     INTEGER REFERENCES weighings(id),
    created         TEXT NOT NULL,
    CHECK ((kind = 'transfer') = (weighing_id IS NOT NULL))
);
CREATE INDEX movements_container ON movements(container_id);
CREATE INDEX movements_weighing ON movements(weighing_id);

CREATE TABLE movement_components (
    movement_id     INTEGER NOT NULL REFERENCES movements(id),
    material_id     INTEGER NOT NULL REFERENCES materials(id),
    delta_ng        INTEGER NOT NULL,
    PRIMARY KEY (movement_id, material_id)
) WITHOUT ROWID;

-- Lineage: what each container received from each parent (container or lot), net of
-- corrections (a correction moved the difference between its amount and the one it corrects).
CREATE VIEW lineage AS
SELECT w.target_container_id AS child_id,
       w.source_container_id AS parent_container_id,
       w.source_lot_id AS parent_lot_id,
       SUM(w.actual_ng - COALESCE(p.actual_ng, 0)) AS taken_ng
FROM weighings w
LEFT JOIN weighings p ON p.id = w.corrects_id
GROUP BY w.target_container_id, w.source_container_id, w.source_lot_id;

-- Samples, measurements and the fitting side's records (JSON in the shared formats).
CREATE TABLE samples (
    container_id    INTEGER PRIMARY KEY REFERENCES containers(id),
    thickness_mm    REAL CHECK (thickness_mm IS NULL OR thickness_mm > 0),
    recipe_json     TEXT,
    dilution_set    TEXT                    -- database membership (which dilution set)
);

CREATE TABLE measurements (
    id              INTEGER PRIMARY KEY,
    sample_id       INTEGER REFERENCES samples(container_id),
    name            TEXT NOT NULL,
    measurement_json TEXT NOT NULL,
    created         TEXT NOT NULL
);

CREATE TABLE targets (
    id              INTEGER PRIMARY KEY,
    name            TEXT NOT NULL UNIQUE,
    measurement_json TEXT NOT NULL,
    created         TEXT NOT NULL
);

CREATE TABLE pigment_sets (
    id              INTEGER PRIMARY KEY,
    name            TEXT NOT NULL UNIQUE,
    pigment_set_json TEXT NOT NULL,
    provenance      TEXT,
    created         TEXT NOT NULL
);

CREATE TABLE recipes (
    id              INTEGER PRIMARY KEY,
    name            TEXT NOT NULL UNIQUE,
    recipe_json     TEXT NOT NULL,
    created         TEXT NOT NULL
);

CREATE TRIGGER weighings_no_update BEFORE UPDATE ON weighings
BEGIN SELECT RAISE(ABORT, 'weighings are append-only: record a correction instead'); END;
CREATE TRIGGER weighings_no_delete BEFORE DELETE ON weighings
BEGIN SELECT RAISE(ABORT, 'weighings are append-only: record a correction instead'); END;
CREATE TRIGGER movements_no_update BEFORE UPDATE ON movements
BEGIN SELECT RAISE(ABORT, 'the mass ledger is append-only'); END;
CREATE TRIGGER movements_no_delete BEFORE DELETE ON movements
BEGIN SELECT RAISE(ABORT, 'the mass ledger is append-only'); END;
CREATE TRIGGER movement_components_no_update BEFORE UPDATE ON movement_components
BEGIN SELECT RAISE(ABORT, 'the mass ledger is append-only'); END;
CREATE TRIGGER movement_components_no_delete BEFORE DELETE ON movement_components
BEGIN SELECT RAISE(ABORT, 'the mass ledger is append-only'); END;
