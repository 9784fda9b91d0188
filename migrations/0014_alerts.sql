-- Alerts. `events`: what happened to a pump that someone may have to act on — its status
-- changed (below / warning / beyond, either way), its projected limit date came within the
-- horizon, or a test could not be assessed — recorded in the transaction that recomputed the
-- pump's health (or, for a test that could not be assessed, by its assessment job), with what
-- caused it (the test, its assessment and estimator, the estimate and the limits then).
-- `dedup_key` makes an event that a retried job could record twice (a test not assessable by an
-- estimator) unique; the others are recorded once by their transaction.
CREATE TABLE events (
    id                     INTEGER PRIMARY KEY,
    pump_id                INTEGER NOT NULL REFERENCES pumps (id),
    kind                   TEXT NOT NULL
                           CHECK (kind IN ('status_changed', 'limit_within_horizon', 'not_assessable')),
    old_state              TEXT,
    new_state              TEXT,
    test_id                INTEGER REFERENCES step_tests (id),
    assessment_id          INTEGER REFERENCES assessments (id),
    estimator_id           INTEGER REFERENCES estimators (id),
    tested_at              TEXT,
    leakage_factor         REAL,
    case_drain_ref_m3_s    REAL,
    reference_pressure_pa  REAL,
    warning_m3_s           REAL,
    limit_m3_s             REAL,
    projected_limit_at     TEXT,
    detail                 TEXT NOT NULL DEFAULT '',
    dedup_key              TEXT UNIQUE,
    created_at             TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    acknowledged_at        TEXT,
    acknowledged_by        INTEGER REFERENCES users (id),
    ack_note               TEXT
) STRICT;
CREATE INDEX events_pump ON events (pump_id, id);
CREATE INDEX events_open ON events (acknowledged_at, id);

-- Who is told: a webhook (URL and the secret its body is signed with) or an e-mail address,
-- with a filter (site, pump type, event kinds as a JSON list; NULL: all) and, with `digest`,
-- one message a day instead of one per event.
CREATE TABLE subscriptions (
    id              INTEGER PRIMARY KEY,
    name            TEXT NOT NULL,
    channel         TEXT NOT NULL CHECK (channel IN ('webhook', 'email')),
    target          TEXT NOT NULL,
    secret          TEXT,
    site            TEXT,
    pump_type_id    INTEGER REFERENCES pump_types (id),
    kinds_json      TEXT CHECK (kinds_json IS NULL OR json_valid(kinds_json)),
    digest          INTEGER NOT NULL DEFAULT 0 CHECK (digest IN (0, 1)),
    paused          INTEGER NOT NULL DEFAULT 0 CHECK (paused IN (0, 1)),
    created_by      INTEGER NOT NULL REFERENCES users (id),
    created_at      TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    digest_sent_at  TEXT
) STRICT;

-- One message to one subscription: an event's, a digest's or a test's. `idempotency_key` is
-- sent with every attempt (an event's: `event-{event}-subscription-{subscription}`), so a
-- receiver that sees it twice — a server killed after sending and before recording — acts once.
-- `job_id` is the `deliver` job that sends it. The log: attempts, the last status code and
-- error, and the state (pending, delivered, failed).
CREATE TABLE deliveries (
    id               INTEGER PRIMARY KEY,
    subscription_id  INTEGER NOT NULL REFERENCES subscriptions (id) ON DELETE CASCADE,
    event_id         INTEGER REFERENCES events (id),
    kind             TEXT NOT NULL CHECK (kind IN ('event', 'digest', 'test')),
    idempotency_key  TEXT NOT NULL UNIQUE,
    payload_json     TEXT NOT NULL CHECK (json_valid(payload_json)),
    job_id           INTEGER REFERENCES jobs (id),
    state            TEXT NOT NULL DEFAULT 'pending'
                     CHECK (state IN ('pending', 'delivered', 'failed')),
    attempts         INTEGER NOT NULL DEFAULT 0,
    status_code      INTEGER,
    error            TEXT,
    created_at       TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    last_attempt_at  TEXT,
    delivered_at     TEXT
) STRICT;
CREATE INDEX deliveries_subscription ON deliveries (subscription_id, id);
