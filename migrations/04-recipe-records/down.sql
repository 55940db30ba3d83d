DROP TRIGGER recipes_of_records_no_update;
DROP TRIGGER recipe_records_no_delete;
DROP TRIGGER recipe_records_no_update;
DROP INDEX recipe_records_parent;
DROP INDEX recipe_records_target;
DROP TABLE recipe_records;
