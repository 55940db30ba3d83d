-- Back to schema version 2 (tests of the upgrade build a version-2 file this way).
DROP TRIGGER bench_decisions_no_delete;
DROP TRIGGER bench_decisions_no_update;
DROP TABLE bench_decisions;
