-- A counter that every change to the fleet's rows (pumps, pump types, pump health) moves on, in
-- the writing transaction, whichever process or tool writes: the servers keep the fleet summary
-- in memory while it has not moved (the twin of PostgreSQL's 0004_fleet_version). Before it, the
-- SQLite store watched `PRAGMA data_version`, which every commit moves — a token's last use or a
-- job's heartbeat too — so the whole fleet was read again after commits that did not touch it.
CREATE TABLE fleet_version (
    one  INTEGER PRIMARY KEY CHECK (one = 1),
    n    INTEGER NOT NULL
) STRICT;
INSERT INTO fleet_version (one, n) VALUES (1, 0);

CREATE TRIGGER pumps_fleet_insert AFTER INSERT ON pumps
    BEGIN UPDATE fleet_version SET n = n + 1; END;
CREATE TRIGGER pumps_fleet_update AFTER UPDATE ON pumps
    BEGIN UPDATE fleet_version SET n = n + 1; END;
CREATE TRIGGER pumps_fleet_delete AFTER DELETE ON pumps
    BEGIN UPDATE fleet_version SET n = n + 1; END;
CREATE TRIGGER pump_types_fleet_insert AFTER INSERT ON pump_types
    BEGIN UPDATE fleet_version SET n = n + 1; END;
CREATE TRIGGER pump_types_fleet_update AFTER UPDATE ON pump_types
    BEGIN UPDATE fleet_version SET n = n + 1; END;
CREATE TRIGGER pump_types_fleet_delete AFTER DELETE ON pump_types
    BEGIN UPDATE fleet_version SET n = n + 1; END;
CREATE TRIGGER pump_health_fleet_insert AFTER INSERT ON pump_health
    BEGIN UPDATE fleet_version SET n = n + 1; END;
CREATE TRIGGER pump_health_fleet_update AFTER UPDATE ON pump_health
    BEGIN UPDATE fleet_version SET n = n + 1; END;
CREATE TRIGGER pump_health_fleet_delete AFTER DELETE ON pump_health
    BEGIN UPDATE fleet_version SET n = n + 1; END;
