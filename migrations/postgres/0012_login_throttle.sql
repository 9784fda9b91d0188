-- Failed sign-ins, counted by the throttle (server/src/auth/rate_limit.rs): one row per key — an
-- (account, address) pair, an address (`account` = ''), or an account (`address` = '') — with the
-- failures since its count last started and the newest one's time, Unix ms. In the store, so
-- every process on it counts together. A row whose newest failure is older than the throttle's
-- window counts for nothing and is deleted as new failures come in.
CREATE TABLE login_throttle (
    scope            TEXT NOT NULL CHECK (scope IN ('pair', 'address', 'account')),
    account          TEXT NOT NULL,
    address          TEXT NOT NULL,
    failures         BIGINT NOT NULL,
    last_failure_ms  BIGINT NOT NULL,
    PRIMARY KEY (scope, account, address)
);
CREATE INDEX login_throttle_last ON login_throttle (last_failure_ms);
