-- A counter that every change to the fleet's rows (pumps, pump types, pump health) moves on, at
-- the end of the statement, in the writing transaction: the servers keep the fleet summary in
-- memory while it has not moved (PostgreSQL's stand-in for SQLite's `PRAGMA data_version`,
-- which the SQLite store uses instead; this migration has no SQLite twin).
CREATE TABLE fleet_version (
    one  BOOLEAN PRIMARY KEY DEFAULT true CHECK (one),
    n    BIGINT NOT NULL
);
INSERT INTO fleet_version (one, n) VALUES (true, 0);

CREATE FUNCTION pw_fleet_changed() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
    UPDATE fleet_version SET n = n + 1;
    RETURN NULL;
END
$$;

CREATE TRIGGER pumps_fleet_version AFTER INSERT OR UPDATE OR DELETE OR TRUNCATE ON pumps
    FOR EACH STATEMENT EXECUTE FUNCTION pw_fleet_changed();
CREATE TRIGGER pump_types_fleet_version AFTER INSERT OR UPDATE OR DELETE OR TRUNCATE ON pump_types
    FOR EACH STATEMENT EXECUTE FUNCTION pw_fleet_changed();
CREATE TRIGGER pump_health_fleet_version AFTER INSERT OR UPDATE OR DELETE OR TRUNCATE ON pump_health
    FOR EACH STATEMENT EXECUTE FUNCTION pw_fleet_changed();
