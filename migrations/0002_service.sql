-- The service: accounts, pumps and their tests, stored files, estimators, assessments, the
-- fleet's health and the job queue. SI units in every column; times are UTC text
-- ('2026-12-15T05:50:00.123Z', which sorts as it reads) except the job leases, which are Unix
-- milliseconds so that a claim compares integers.

-- Accounts. Roles: technician (upload, view), manager (view, export), engineer (pump types,
-- estimators, training and analysis jobs), admin (accounts, everything).
CREATE TABLE users (
    id                   INTEGER PRIMARY KEY,
    username             TEXT NOT NULL COLLATE NOCASE UNIQUE,
    role                 TEXT NOT NULL CHECK (role IN ('technician', 'manager', 'engineer', 'admin')),
    password_hash        TEXT NOT NULL,
    created_at           TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    disabled_at          TEXT
) STRICT;

-- Browser sessions: the cookie's token is stored as its SHA-256; the CSRF token is sent back in a
-- header on every state-changing request.
CREATE TABLE sessions (
    id          INTEGER PRIMARY KEY,
    token_hash  TEXT NOT NULL UNIQUE,
    csrf_token  TEXT NOT NULL,
    user_id     INTEGER NOT NULL REFERENCES users (id) ON DELETE CASCADE,
    created_at  TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    expires_at  TEXT NOT NULL
) STRICT;
CREATE INDEX sessions_user ON sessions (user_id);

-- API tokens of REST clients, created by a user for itself, shown once, stored as SHA-256.
CREATE TABLE api_tokens (
    id            INTEGER PRIMARY KEY,
    user_id       INTEGER NOT NULL REFERENCES users (id) ON DELETE CASCADE,
    name          TEXT NOT NULL,
    token_hash    TEXT NOT NULL UNIQUE,
    created_at    TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    last_used_at  TEXT,
    revoked_at    TEXT
) STRICT;
CREATE INDEX api_tokens_user ON api_tokens (user_id);

-- Every stored file (uploaded logs, estimator artifacts, training sets), content-addressed.
CREATE TABLE blobs (
    sha256      TEXT PRIMARY KEY CHECK (length(sha256) = 64),
    size_bytes  INTEGER NOT NULL CHECK (size_bytes = length(content)),
    content     BLOB NOT NULL,
    created_at  TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
) STRICT;

-- Monte Carlo training sets (the `Dataset` as JSON in a blob).
CREATE TABLE datasets (
    id           INTEGER PRIMARY KEY,
    name         TEXT NOT NULL,
    blob_sha256  TEXT NOT NULL REFERENCES blobs (sha256),
    samples      INTEGER NOT NULL,
    failures     INTEGER NOT NULL,
    config_json  TEXT NOT NULL CHECK (json_valid(config_json)),
    created_by   INTEGER REFERENCES users (id),
    created_at   TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
) STRICT;

-- Trained estimators: the artifact (the `Estimator` JSON) in a blob, and what a list shows.
CREATE TABLE estimators (
    id                   INTEGER PRIMARY KEY,
    name                 TEXT NOT NULL,
    blob_sha256          TEXT NOT NULL REFERENCES blobs (sha256),
    content_hash         TEXT NOT NULL,
    dataset_id           INTEGER REFERENCES datasets (id),
    calibrated_from_id   INTEGER REFERENCES estimators (id),
    signals              TEXT NOT NULL,
    k                    INTEGER NOT NULL,
    cv_rmse              REAL NOT NULL,
    interval_half_width  REAL NOT NULL,
    calibrated           INTEGER NOT NULL CHECK (calibrated IN (0, 1)),
    created_by           INTEGER REFERENCES users (id),
    created_at           TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
) STRICT;

-- Pump types: a parameter set (`PumpParams` JSON), the default limits and the active estimator.
CREATE TABLE pump_types (
    id                     INTEGER PRIMARY KEY,
    name                   TEXT NOT NULL UNIQUE,
    params_json            TEXT NOT NULL CHECK (json_valid(params_json)),
    reference_pressure_pa  REAL NOT NULL CHECK (reference_pressure_pa > 0),
    warning_m3_s           REAL NOT NULL CHECK (warning_m3_s > 0),
    limit_m3_s             REAL NOT NULL CHECK (limit_m3_s > warning_m3_s),
    active_estimator_id    INTEGER REFERENCES estimators (id),
    created_at             TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
) STRICT;

-- Pumps by serial number. A limit override is all three columns or none.
CREATE TABLE pumps (
    id                       INTEGER PRIMARY KEY,
    serial                   TEXT NOT NULL UNIQUE,
    pump_type_id             INTEGER NOT NULL REFERENCES pump_types (id),
    site                     TEXT NOT NULL,
    location                 TEXT NOT NULL DEFAULT '',
    installed_on             TEXT,
    limit_reference_pressure_pa REAL,
    limit_warning_m3_s       REAL,
    limit_m3_s               REAL,
    notes                    TEXT NOT NULL DEFAULT '',
    archived_at              TEXT,
    created_at               TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    updated_at               TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    CHECK ((limit_reference_pressure_pa IS NULL) = (limit_m3_s IS NULL)
           AND (limit_warning_m3_s IS NULL) = (limit_m3_s IS NULL)),
    CHECK (limit_m3_s IS NULL OR (limit_reference_pressure_pa > 0 AND limit_warning_m3_s > 0
           AND limit_m3_s > limit_warning_m3_s))
) STRICT;
CREATE INDEX pumps_site ON pumps (site);
CREATE INDEX pumps_type ON pumps (pump_type_id);

-- Step-test logs as uploaded (the bytes in `blobs`), with what the reader made of them.
CREATE TABLE step_tests (
    id                 INTEGER PRIMARY KEY,
    pump_id            INTEGER NOT NULL REFERENCES pumps (id),
    blob_sha256        TEXT NOT NULL REFERENCES blobs (sha256),
    file_name          TEXT NOT NULL,
    tested_at          TEXT NOT NULL,
    operator           TEXT NOT NULL DEFAULT '',
    oil_temperature_c  REAL,
    speed_rpm          REAL,
    read_options_json  TEXT NOT NULL CHECK (json_valid(read_options_json)),
    summary_json       TEXT NOT NULL CHECK (json_valid(summary_json)),
    uploaded_by        INTEGER REFERENCES users (id),
    created_at         TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    UNIQUE (pump_id, blob_sha256)
) STRICT;
CREATE INDEX step_tests_pump ON step_tests (pump_id, tested_at);

-- An estimator's verdict on a test. Re-assessing adds a row; the newest one per test counts.
CREATE TABLE assessments (
    id                    INTEGER PRIMARY KEY,
    test_id               INTEGER NOT NULL REFERENCES step_tests (id),
    estimator_id          INTEGER NOT NULL REFERENCES estimators (id),
    leakage_factor        REAL NOT NULL,
    leakage_lower         REAL NOT NULL,
    leakage_upper         REAL NOT NULL,
    r_slope_m3_s_pa       REAL NOT NULL,
    case_drain_ref_m3_s   REAL NOT NULL,
    result_json           TEXT NOT NULL CHECK (json_valid(result_json)),
    job_id                INTEGER,
    created_at            TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
) STRICT;
CREATE INDEX assessments_test ON assessments (test_id, id);

-- Steady-state leakage tests (the leakage line of Appendix C.1): the measured leakage.
CREATE TABLE leakage_tests (
    id                   INTEGER PRIMARY KEY,
    pump_id              INTEGER NOT NULL REFERENCES pumps (id),
    blob_sha256          TEXT NOT NULL REFERENCES blobs (sha256),
    file_name            TEXT NOT NULL,
    tested_at            TEXT NOT NULL,
    oil_temperature_c    REAL,
    r_slope_m3_s_pa      REAL NOT NULL,
    y_int_m3_s           REAL NOT NULL,
    r_squared            REAL NOT NULL,
    case_drain_ref_m3_s  REAL NOT NULL,
    fit_json             TEXT NOT NULL CHECK (json_valid(fit_json)),
    uploaded_by          INTEGER REFERENCES users (id),
    created_at           TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    UNIQUE (pump_id, blob_sha256)
) STRICT;
CREATE INDEX leakage_tests_pump ON leakage_tests (pump_id, tested_at);

-- Each pump's health, recomputed (core `fleet::health`) in the transaction that changes its
-- estimates or limits, so the fleet summary is one indexed read.
CREATE TABLE pump_health (
    pump_id                  INTEGER PRIMARY KEY REFERENCES pumps (id),
    observations             INTEGER NOT NULL,
    latest_test_id           INTEGER REFERENCES step_tests (id),
    latest_tested_at         TEXT,
    leakage_factor           REAL,
    leakage_lower            REAL,
    leakage_upper            REAL,
    case_drain_ref_m3_s      REAL,
    status                   TEXT CHECK (status IN ('below', 'warning', 'beyond')),
    trend_json               TEXT CHECK (trend_json IS NULL OR json_valid(trend_json)),
    trend_direction          TEXT,
    projected_limit_at       TEXT,
    projected_warning_at     TEXT,
    updated_at               TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
) STRICT;

-- The job queue. A worker claims a queued job (or one whose lease expired) by setting its lease
-- in one statement; it renews the lease while it runs and writes the results, and the job's end,
-- in one transaction that first checks it still holds the lease.
CREATE TABLE jobs (
    id                INTEGER PRIMARY KEY,
    kind              TEXT NOT NULL,
    payload_json      TEXT NOT NULL CHECK (json_valid(payload_json)),
    state             TEXT NOT NULL DEFAULT 'queued'
                      CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
    progress          REAL NOT NULL DEFAULT 0 CHECK (progress >= 0 AND progress <= 1),
    message           TEXT NOT NULL DEFAULT '',
    attempts          INTEGER NOT NULL DEFAULT 0,
    max_attempts      INTEGER NOT NULL DEFAULT 3,
    run_after_ms      INTEGER NOT NULL DEFAULT 0,
    lease_owner       TEXT,
    lease_expires_ms  INTEGER,
    heartbeat_at      TEXT,
    cancel_requested  INTEGER NOT NULL DEFAULT 0 CHECK (cancel_requested IN (0, 1)),
    error             TEXT,
    result_json       TEXT CHECK (result_json IS NULL OR json_valid(result_json)),
    created_by        INTEGER REFERENCES users (id),
    created_at        TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    started_at        TEXT,
    finished_at       TEXT,
    -- Runs cut short by the death of their process (counted apart from failed attempts).
    interruptions     INTEGER NOT NULL DEFAULT 0
) STRICT;
CREATE INDEX jobs_claim ON jobs (state, run_after_ms, id);
CREATE INDEX jobs_creator ON jobs (created_by, state);
