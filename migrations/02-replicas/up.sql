-- tintlab lab inventory, schema version 2: replicas.
--
-- A replica is a cured sample made to reproduce a stored target. Its row links the sample to the
-- target, the recipe it was made to (kept whole, as proposed: a later edit of the recipes row
-- must not rewrite history), the plan the bench followed and the pigment set the recipe came
-- from. The weighings that made it are not copied: they are the weighings into the sample
-- container and its ancestors (the lineage), and its as-made composition is computed from the
-- ledger those weighings wrote. Nothing of schema version 1 changes.

CREATE TABLE replicas (
    sample_id       INTEGER PRIMARY KEY REFERENCES samples(container_id),
    target_id       INTEGER NOT NULL REFERENCES targets(id),
    recipe_id       INTEGER REFERENCES recipes(id),
    plan_id         INTEGER REFERENCES plans(id),
    pigment_set_id  INTEGER REFERENCES pigment_sets(id),
    -- The recipe as proposed (a Recipe JSON: name, fractions as mass fractions of the final part).
    recipe_json     TEXT NOT NULL,
    created         TEXT NOT NULL
);
CREATE INDEX replicas_target ON replicas(target_id);
