-- tintlab lab inventory, schema version 4: recipes as lab records.
--
-- A recipe computed for a stored target is kept as a record: the recipes row holds its name and
-- Recipe JSON (name, thickness, mass fractions of the cured part), this row what it was computed
-- from and what was predicted: the target, the pigment set, the method (global or local fit,
-- a correction from a replica, an appearance-editor variation), the forward model's profile
-- shape, the part's thickness and mass, the settings that change the result, the predicted
-- appearance (per band reflectance and mean free path, CIELab) and the distance to the target.
-- A corrected or varied recipe names the recipe it came from. Records are append-only: a name
-- that exists is refused, never overwritten. Nothing of schema versions 1 to 3 changes.

CREATE TABLE recipe_records (
    recipe_id       INTEGER PRIMARY KEY REFERENCES recipes(id),
    target_id       INTEGER NOT NULL REFERENCES targets(id),
    pigment_set_id  INTEGER NOT NULL REFERENCES pigment_sets(id),
    -- The recipe this one was corrected or varied from.
    parent_id       INTEGER REFERENCES recipes(id),
    method          TEXT NOT NULL CHECK (method IN ('global', 'local', 'correction', 'variation')),
    -- The forward model's profile shape (`qd` or `mc`).
    profile_model   TEXT NOT NULL CHECK (length(profile_model) > 0),
    -- NULL: a semi-infinite part.
    thickness_mm    REAL CHECK (thickness_mm IS NULL OR thickness_mm > 0),
    -- Cured mass of one part, g (NULL: not given).
    part_mass_g     REAL CHECK (part_mass_g IS NULL OR part_mass_g > 0),
    -- Eq. 14's distance to the target at the recipe (summed over bands).
    distance        REAL NOT NULL CHECK (distance >= 0),
    -- {"bands": {BAND: {"reflectance", "mean_free_path_mm"}}, "cielab": [L, a, b], "viewing"}.
    prediction_json TEXT NOT NULL,
    -- The options that changed the result (cure limit, local weights, reflectance term, ...).
    settings_json   TEXT NOT NULL,
    created         TEXT NOT NULL
);
CREATE INDEX recipe_records_target ON recipe_records(target_id);
CREATE INDEX recipe_records_parent ON recipe_records(parent_id);

CREATE TRIGGER recipe_records_no_update BEFORE UPDATE ON recipe_records
BEGIN SELECT RAISE(ABORT, 'recipe records are append-only: store a new recipe instead'); END;
CREATE TRIGGER recipe_records_no_delete BEFORE DELETE ON recipe_records
BEGIN SELECT RAISE(ABORT, 'recipe records are append-only: store a new recipe instead'); END;
-- The recipe JSON of a record is what was predicted: it is not rewritten either.
CREATE TRIGGER recipes_of_records_no_update BEFORE UPDATE OF recipe_json, name ON recipes
WHEN EXISTS (SELECT 1 FROM recipe_records WHERE recipe_id = OLD.id)
BEGIN SELECT RAISE(ABORT, 'this recipe is a lab record: store a new recipe instead'); END;
