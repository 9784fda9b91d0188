-- Jobs made of parts (a re-assessment split into chunks of tests, each a job of its own that any
-- worker of any process may claim). `parent_id` is the job that queued a part. `waiting` marks a
-- running job that has handed its work to its parts and holds no worker meanwhile (no lease
-- owner): it is claimed again, as a job whose lease expired but without counting an interrupted
-- run, once `lease_expires_ms` has passed — which its last part to end (or one that did not
-- succeed, or a cancellation) sets to 0, and which is otherwise its next look at its parts.
ALTER TABLE jobs ADD COLUMN parent_id BIGINT REFERENCES jobs (id);
ALTER TABLE jobs ADD COLUMN waiting BIGINT NOT NULL DEFAULT 0 CHECK (waiting IN (0, 1));
CREATE INDEX jobs_parent ON jobs (parent_id, state);
