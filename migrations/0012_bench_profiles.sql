-- Bench profiles: how a bench's exports are read (the mapping by column name or index with
-- units and scales, the read options, optionally the oil and the shaft speed), kept per site or
-- pump type. Every edit is a new version; the versions are kept, so a test records the profile
-- and the version it was read with and can be read the same way later.
CREATE TABLE bench_profiles (
    id            INTEGER PRIMARY KEY,
    name          TEXT NOT NULL UNIQUE,
    site          TEXT,
    pump_type_id  INTEGER REFERENCES pump_types (id),
    version       INTEGER NOT NULL DEFAULT 1 CHECK (version >= 1),
    archived_at   TEXT,
    created_at    TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
) STRICT;

CREATE TABLE bench_profile_versions (
    id            INTEGER PRIMARY KEY,
    profile_id    INTEGER NOT NULL REFERENCES bench_profiles (id),
    version       INTEGER NOT NULL CHECK (version >= 1),
    profile_json  TEXT NOT NULL CHECK (json_valid(profile_json)),
    created_by    INTEGER REFERENCES users (id),
    created_at    TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    CONSTRAINT bench_profile_versions_key UNIQUE (profile_id, version)
) STRICT;

-- The profile (and its version) a test was read with; NULL when it was read without one.
ALTER TABLE step_tests ADD COLUMN profile_id INTEGER REFERENCES bench_profiles (id);
ALTER TABLE step_tests ADD COLUMN profile_version INTEGER;
