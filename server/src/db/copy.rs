//! Moving a whole store from one backend to the other (`pumpwatch migrate-store`): every row of
//! every table copied as it is — ids, times, JSON text and file bytes unchanged — then both
//! stores read back and compared table by table, by row count and by a SHA-256 of the rows.
//!
//! The tables are listed here ([`TABLES`]) with their columns' kinds, so the copy reads and
//! writes them with queries built at run time (the same SQL for both backends, `$N` parameters
//! included); a column the list lacks, or a kind it has wrong, shows as a failed read or a
//! differing hash, never as a silent loss.

use sha2::{Digest as _, Sha256};
use sqlx::{Row as _, postgres::PgRow, sqlite::SqliteRow};

use super::{Db, Tx};

/// What a column holds (its SQLite storage class; BIGINT, DOUBLE PRECISION, TEXT and BYTEA on
/// PostgreSQL).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Int,
    Real,
    Text,
    Blob,
}

/// A table and its columns, in their order.
#[derive(Debug)]
pub struct Table {
    pub name: &'static str,
    /// The primary key (one column): rows are read in its order.
    pub key: &'static str,
    pub columns: &'static [(&'static str, Kind)],
}

/// Every table, parents before children (the order rows are copied in); but `login_throttle`,
/// whose counts of failed sign-ins only matter for the hour after them.
pub const TABLES: &[Table] = &[
    Table {
        name: "users",
        key: "id",
        columns: &[
            ("id", Kind::Int),
            ("username", Kind::Text),
            ("role", Kind::Text),
            ("password_hash", Kind::Text),
            ("created_at", Kind::Text),
            ("disabled_at", Kind::Text),
        ],
    },
    Table {
        name: "sessions",
        key: "id",
        columns: &[
            ("id", Kind::Int),
            ("token_hash", Kind::Text),
            ("csrf_token", Kind::Text),
            ("user_id", Kind::Int),
            ("created_at", Kind::Text),
            ("expires_at", Kind::Text),
        ],
    },
    Table {
        name: "api_tokens",
        key: "id",
        columns: &[
            ("id", Kind::Int),
            ("user_id", Kind::Int),
            ("name", Kind::Text),
            ("token_hash", Kind::Text),
            ("created_at", Kind::Text),
            ("last_used_at", Kind::Text),
            ("revoked_at", Kind::Text),
        ],
    },
    Table {
        name: "blobs",
        key: "sha256",
        columns: &[
            ("sha256", Kind::Text),
            ("size_bytes", Kind::Int),
            ("content", Kind::Blob),
            ("created_at", Kind::Text),
        ],
    },
    Table {
        name: "datasets",
        key: "id",
        columns: &[
            ("id", Kind::Int),
            ("name", Kind::Text),
            ("blob_sha256", Kind::Text),
            ("samples", Kind::Int),
            ("failures", Kind::Int),
            ("config_json", Kind::Text),
            ("created_by", Kind::Int),
            ("created_at", Kind::Text),
        ],
    },
    Table {
        name: "estimators",
        key: "id",
        columns: &[
            ("id", Kind::Int),
            ("name", Kind::Text),
            ("blob_sha256", Kind::Text),
            ("content_hash", Kind::Text),
            ("dataset_id", Kind::Int),
            ("calibrated_from_id", Kind::Int),
            ("signals", Kind::Text),
            ("k", Kind::Int),
            ("cv_rmse", Kind::Real),
            ("interval_half_width", Kind::Real),
            ("calibrated", Kind::Int),
            ("created_by", Kind::Int),
            ("created_at", Kind::Text),
            ("method", Kind::Text),
            ("interval_half_width_narrowest", Kind::Real),
            ("spread_min_pumps", Kind::Int),
        ],
    },
    Table {
        name: "pump_types",
        key: "id",
        columns: &[
            ("id", Kind::Int),
            ("name", Kind::Text),
            ("params_json", Kind::Text),
            ("reference_pressure_pa", Kind::Real),
            ("warning_m3_s", Kind::Real),
            ("limit_m3_s", Kind::Real),
            ("active_estimator_id", Kind::Int),
            ("created_at", Kind::Text),
            ("oil_json", Kind::Text),
        ],
    },
    Table {
        name: "bench_profiles",
        key: "id",
        columns: &[
            ("id", Kind::Int),
            ("name", Kind::Text),
            ("site", Kind::Text),
            ("pump_type_id", Kind::Int),
            ("version", Kind::Int),
            ("archived_at", Kind::Text),
            ("created_at", Kind::Text),
        ],
    },
    Table {
        name: "bench_profile_versions",
        key: "id",
        columns: &[
            ("id", Kind::Int),
            ("profile_id", Kind::Int),
            ("version", Kind::Int),
            ("profile_json", Kind::Text),
            ("created_by", Kind::Int),
            ("created_at", Kind::Text),
        ],
    },
    Table {
        name: "pumps",
        key: "id",
        columns: &[
            ("id", Kind::Int),
            ("serial", Kind::Text),
            ("pump_type_id", Kind::Int),
            ("site", Kind::Text),
            ("location", Kind::Text),
            ("installed_on", Kind::Text),
            ("limit_reference_pressure_pa", Kind::Real),
            ("limit_warning_m3_s", Kind::Real),
            ("limit_m3_s", Kind::Real),
            ("notes", Kind::Text),
            ("archived_at", Kind::Text),
            ("created_at", Kind::Text),
            ("updated_at", Kind::Text),
        ],
    },
    Table {
        name: "step_tests",
        key: "id",
        columns: &[
            ("id", Kind::Int),
            ("pump_id", Kind::Int),
            ("blob_sha256", Kind::Text),
            ("block", Kind::Int),
            ("file_name", Kind::Text),
            ("tested_at", Kind::Text),
            ("operator", Kind::Text),
            ("oil_temperature_c", Kind::Real),
            ("speed_rpm", Kind::Real),
            ("read_options_json", Kind::Text),
            ("summary_json", Kind::Text),
            ("uploaded_by", Kind::Int),
            ("created_at", Kind::Text),
            ("profile_id", Kind::Int),
            ("profile_version", Kind::Int),
        ],
    },
    Table {
        name: "assessments",
        key: "id",
        columns: &[
            ("id", Kind::Int),
            ("test_id", Kind::Int),
            ("estimator_id", Kind::Int),
            ("leakage_factor", Kind::Real),
            ("leakage_lower", Kind::Real),
            ("leakage_upper", Kind::Real),
            ("r_slope_m3_s_pa", Kind::Real),
            ("case_drain_ref_m3_s", Kind::Real),
            ("result_json", Kind::Text),
            ("job_id", Kind::Int),
            ("created_at", Kind::Text),
            ("spread_distance", Kind::Real),
        ],
    },
    Table {
        name: "leakage_tests",
        key: "id",
        columns: &[
            ("id", Kind::Int),
            ("pump_id", Kind::Int),
            ("blob_sha256", Kind::Text),
            ("file_name", Kind::Text),
            ("tested_at", Kind::Text),
            ("oil_temperature_c", Kind::Real),
            ("r_slope_m3_s_pa", Kind::Real),
            ("y_int_m3_s", Kind::Real),
            ("r_squared", Kind::Real),
            ("case_drain_ref_m3_s", Kind::Real),
            ("fit_json", Kind::Text),
            ("uploaded_by", Kind::Int),
            ("created_at", Kind::Text),
        ],
    },
    Table {
        name: "pump_health",
        key: "pump_id",
        columns: &[
            ("pump_id", Kind::Int),
            ("observations", Kind::Int),
            ("latest_test_id", Kind::Int),
            ("latest_tested_at", Kind::Text),
            ("leakage_factor", Kind::Real),
            ("leakage_lower", Kind::Real),
            ("leakage_upper", Kind::Real),
            ("case_drain_ref_m3_s", Kind::Real),
            ("status", Kind::Text),
            ("trend_json", Kind::Text),
            ("trend_direction", Kind::Text),
            ("projected_limit_at", Kind::Text),
            ("projected_warning_at", Kind::Text),
            ("updated_at", Kind::Text),
        ],
    },
    Table {
        name: "jobs",
        key: "id",
        columns: &[
            ("id", Kind::Int),
            ("kind", Kind::Text),
            ("payload_json", Kind::Text),
            ("state", Kind::Text),
            ("progress", Kind::Real),
            ("message", Kind::Text),
            ("attempts", Kind::Int),
            ("max_attempts", Kind::Int),
            ("run_after_ms", Kind::Int),
            ("lease_owner", Kind::Text),
            ("lease_expires_ms", Kind::Int),
            ("heartbeat_at", Kind::Text),
            ("cancel_requested", Kind::Int),
            ("error", Kind::Text),
            ("result_json", Kind::Text),
            ("created_by", Kind::Int),
            ("created_at", Kind::Text),
            ("started_at", Kind::Text),
            ("finished_at", Kind::Text),
            ("interruptions", Kind::Int),
            ("parent_id", Kind::Int),
            ("waiting", Kind::Int),
        ],
    },
    Table {
        name: "events",
        key: "id",
        columns: &[
            ("id", Kind::Int),
            ("pump_id", Kind::Int),
            ("kind", Kind::Text),
            ("old_state", Kind::Text),
            ("new_state", Kind::Text),
            ("test_id", Kind::Int),
            ("assessment_id", Kind::Int),
            ("estimator_id", Kind::Int),
            ("tested_at", Kind::Text),
            ("leakage_factor", Kind::Real),
            ("case_drain_ref_m3_s", Kind::Real),
            ("reference_pressure_pa", Kind::Real),
            ("warning_m3_s", Kind::Real),
            ("limit_m3_s", Kind::Real),
            ("projected_limit_at", Kind::Text),
            ("detail", Kind::Text),
            ("dedup_key", Kind::Text),
            ("created_at", Kind::Text),
            ("acknowledged_at", Kind::Text),
            ("acknowledged_by", Kind::Int),
            ("ack_note", Kind::Text),
        ],
    },
    Table {
        name: "subscriptions",
        key: "id",
        columns: &[
            ("id", Kind::Int),
            ("name", Kind::Text),
            ("channel", Kind::Text),
            ("target", Kind::Text),
            ("secret", Kind::Text),
            ("site", Kind::Text),
            ("pump_type_id", Kind::Int),
            ("kinds_json", Kind::Text),
            ("digest", Kind::Int),
            ("paused", Kind::Int),
            ("created_by", Kind::Int),
            ("created_at", Kind::Text),
            ("digest_sent_at", Kind::Text),
        ],
    },
    Table {
        name: "deliveries",
        key: "id",
        columns: &[
            ("id", Kind::Int),
            ("subscription_id", Kind::Int),
            ("event_id", Kind::Int),
            ("kind", Kind::Text),
            ("idempotency_key", Kind::Text),
            ("payload_json", Kind::Text),
            ("job_id", Kind::Int),
            ("state", Kind::Text),
            ("attempts", Kind::Int),
            ("status_code", Kind::Int),
            ("error", Kind::Text),
            ("created_at", Kind::Text),
            ("last_attempt_at", Kind::Text),
            ("delivered_at", Kind::Text),
        ],
    },
    Table {
        name: "simulations",
        key: "id",
        columns: &[
            ("id", Kind::Int),
            ("created_at", Kind::Text),
            ("request_json", Kind::Text),
            ("stats_json", Kind::Text),
        ],
    },
];

/// One stored value.
#[derive(Debug, Clone, PartialEq)]
enum Value {
    /// A NULL of a column of this kind: bound as that type, so that PostgreSQL's prepared
    /// insert, cached by its text, sees one type per parameter whichever row comes first (a
    /// NULL bound as an integer, then a text, is "incorrect binary data format").
    Null(Kind),
    Int(i64),
    Real(f64),
    Text(String),
    Blob(Vec<u8>),
}

impl Value {
    /// The value's bytes in the table hash: a tag, then the value (lengths first).
    fn hash_into(&self, hasher: &mut Sha256) {
        match self {
            Self::Null(_) => hasher.update([0]),
            Self::Int(v) => {
                hasher.update([1]);
                hasher.update(v.to_le_bytes());
            }
            Self::Real(v) => {
                hasher.update([2]);
                hasher.update(v.to_bits().to_le_bytes());
            }
            Self::Text(v) => {
                hasher.update([3]);
                hasher.update((v.len() as u64).to_le_bytes());
                hasher.update(v.as_bytes());
            }
            Self::Blob(v) => {
                hasher.update([4]);
                hasher.update((v.len() as u64).to_le_bytes());
                hasher.update(v);
            }
        }
    }
}

macro_rules! decode_row {
    ($row:expr, $table:expr) => {{
        let row = $row;
        let mut values = Vec::with_capacity($table.columns.len());
        for (i, (_, kind)) in $table.columns.iter().enumerate() {
            let value = match kind {
                Kind::Int => row.try_get::<Option<i64>, _>(i)?.map(Value::Int),
                Kind::Real => row.try_get::<Option<f64>, _>(i)?.map(Value::Real),
                Kind::Text => row.try_get::<Option<String>, _>(i)?.map(Value::Text),
                Kind::Blob => row.try_get::<Option<Vec<u8>>, _>(i)?.map(Value::Blob),
            };
            values.push(value.unwrap_or(Value::Null(*kind)));
        }
        values
    }};
}

macro_rules! bind_values {
    ($query:expr, $values:expr) => {{
        let mut query = $query;
        for value in $values {
            query = match value {
                Value::Null(Kind::Int) => query.bind(None::<i64>),
                Value::Null(Kind::Real) => query.bind(None::<f64>),
                Value::Null(Kind::Text) => query.bind(None::<&str>),
                Value::Null(Kind::Blob) => query.bind(None::<&[u8]>),
                Value::Int(v) => query.bind(*v),
                Value::Real(v) => query.bind(*v),
                Value::Text(v) => query.bind(v.as_str()),
                Value::Blob(v) => query.bind(v.as_slice()),
            };
        }
        query
    }};
}

/// Rows read per query.
const BATCH: i64 = 500;

fn column_list(table: &Table) -> String {
    table
        .columns
        .iter()
        .map(|(name, _)| *name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The rows of `table` after the key `after` (all from the start when `None`), at most
/// [`BATCH`], in key order.
async fn read_batch(
    db: &Db,
    table: &Table,
    after: Option<&Value>,
) -> Result<Vec<Vec<Value>>, sqlx::Error> {
    let columns = column_list(table);
    let (name, key) = (table.name, table.key);
    let filter = if after.is_some() {
        format!("WHERE {key} > $1")
    } else {
        String::new()
    };
    // The names are this module's constants, not input.
    let sql = format!("SELECT {columns} FROM {name} {filter} ORDER BY {key} LIMIT {BATCH}");
    let after: Vec<Value> = after.into_iter().cloned().collect();
    match db {
        Db::Sqlite(pool) => {
            let rows: Vec<SqliteRow> =
                bind_values!(sqlx::query(sqlx::AssertSqlSafe(sql)), after.iter())
                    .fetch_all(pool)
                    .await?;
            let mut out = Vec::with_capacity(rows.len());
            for row in &rows {
                out.push(decode_row!(row, table));
            }
            Ok(out)
        }
        Db::Postgres(pool) => {
            let rows: Vec<PgRow> =
                bind_values!(sqlx::query(sqlx::AssertSqlSafe(sql)), after.iter())
                    .fetch_all(pool)
                    .await?;
            let mut out = Vec::with_capacity(rows.len());
            for row in &rows {
                out.push(decode_row!(row, table));
            }
            Ok(out)
        }
    }
}

async fn insert_rows(tx: &mut Tx, table: &Table, rows: &[Vec<Value>]) -> Result<(), sqlx::Error> {
    let columns = column_list(table);
    let n = table.columns.len();
    let placeholders = (1..=n)
        .map(|i| format!("${i}"))
        .collect::<Vec<_>>()
        .join(", ");
    let sql = format!(
        "INSERT INTO {} ({columns}) VALUES ({placeholders})",
        table.name
    );
    match tx {
        Tx::Sqlite(tx) => {
            for row in rows {
                bind_values!(sqlx::query(sqlx::AssertSqlSafe(sql.clone())), row.iter())
                    .execute(&mut **tx)
                    .await?;
            }
        }
        Tx::Postgres(tx) => {
            for row in rows {
                bind_values!(sqlx::query(sqlx::AssertSqlSafe(sql.clone())), row.iter())
                    .execute(&mut **tx)
                    .await?;
            }
        }
    }
    Ok(())
}

/// A table's row count and the SHA-256 of its rows in key order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TableSum {
    pub table: &'static str,
    pub rows: u64,
    pub sha256: String,
}

/// Count and hash every table of `db`.
pub async fn summarise(db: &Db) -> Result<Vec<TableSum>, sqlx::Error> {
    let mut sums = Vec::with_capacity(TABLES.len());
    for table in TABLES {
        let mut hasher = Sha256::new();
        let mut rows = 0_u64;
        let mut after: Option<Value> = None;
        loop {
            let batch = read_batch(db, table, after.as_ref()).await?;
            for row in &batch {
                for value in row {
                    value.hash_into(&mut hasher);
                }
            }
            rows += batch.len() as u64;
            let key = table.columns.iter().position(|(c, _)| *c == table.key);
            match (batch.last(), key) {
                (Some(last), Some(k)) if batch.len() as i64 == BATCH => {
                    after = Some(last[k].clone())
                }
                _ => break,
            }
        }
        sums.push(TableSum {
            table: table.name,
            rows,
            sha256: hasher
                .finalize()
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect(),
        });
    }
    Ok(sums)
}

/// Copy every row of `from` into `to`, which must hold no rows (a fresh store: `connect` has
/// migrated it); one transaction, so a failed copy leaves `to` empty. Then both are summarised
/// and compared: `Err` unless every table has the same count and hash on both. Returns the
/// summary.
pub async fn copy_store(from: &Db, to: &Db) -> anyhow::Result<Vec<TableSum>> {
    for sum in summarise(to).await? {
        anyhow::ensure!(
            sum.rows == 0,
            "the target store is not empty ({} rows in {}): migrate-store copies into a new store only",
            sum.rows,
            sum.table
        );
    }
    let mut tx = to.begin().await?;
    if let Tx::Sqlite(tx) = &mut tx {
        // The rows are copied parents first, but a table may point at itself (an estimator
        // calibrated from another): checked at commit instead.
        sqlx::query("PRAGMA defer_foreign_keys = ON")
            .execute(&mut **tx)
            .await?;
    }
    for table in TABLES {
        let key = table
            .columns
            .iter()
            .position(|(c, _)| *c == table.key)
            .expect("the key is a column");
        let mut after: Option<Value> = None;
        loop {
            let batch = read_batch(from, table, after.as_ref()).await?;
            insert_rows(&mut tx, table, &batch).await?;
            match batch.last() {
                Some(last) if batch.len() as i64 == BATCH => after = Some(last[key].clone()),
                _ => break,
            }
        }
        if let Tx::Postgres(tx) = &mut tx
            && table.key == "id"
        {
            // The identity goes on after the copied ids.
            let sql = format!(
                "SELECT setval(pg_get_serial_sequence('{0}', 'id'), \
                 (SELECT coalesce(max(id), 0) + 1 FROM {0}), false)",
                table.name
            );
            sqlx::query(sqlx::AssertSqlSafe(sql))
                .execute(&mut **tx)
                .await?;
        }
    }
    tx.commit().await?;
    let (source, target) = (summarise(from).await?, summarise(to).await?);
    for (a, b) in source.iter().zip(&target) {
        anyhow::ensure!(
            a == b,
            "{}: the copy differs ({} rows, sha256 {} in the source; {} rows, sha256 {} in the target)",
            a.table,
            a.rows,
            a.sha256,
            b.rows,
            b.sha256
        );
    }
    Ok(source)
}
