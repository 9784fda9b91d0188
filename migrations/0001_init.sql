-- Step-test simulations run through POST /api/simulate: what was asked and how the solver did.
CREATE TABLE simulations (
    id           INTEGER PRIMARY KEY,
    created_at   TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    request_json TEXT NOT NULL CHECK (json_valid(request_json)),
    stats_json   TEXT NOT NULL CHECK (json_valid(stats_json))
) STRICT;
