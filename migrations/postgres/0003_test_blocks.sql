-- A file of several blocks of rows is one test per block: `block` is the 1-based block read, 0
-- for a file of one (../0003_test_blocks.sql rebuilds SQLite's table; PostgreSQL alters it).
ALTER TABLE step_tests ADD COLUMN block BIGINT NOT NULL DEFAULT 0 CHECK (block >= 0);
ALTER TABLE step_tests DROP CONSTRAINT step_tests_pump_blob;
ALTER TABLE step_tests ADD CONSTRAINT step_tests_pump_blob_block UNIQUE (pump_id, blob_sha256, block);
