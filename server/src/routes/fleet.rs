//! `/api/fleet`: every pump's health at a glance — latest estimate, status, trend, projected
//! limit date — with counts per site, type and status, and the same as CSV for managers.
//!
//! The fleet's rows are read in one piece ([`crate::db::pump_health::fleet_all`]) and kept in memory
//! between requests while the database is unchanged ([`cache`]).

use std::collections::BTreeMap;

use axum::{
    body::Bytes,
    extract::State,
    http::{HeaderMap, header},
    response::{IntoResponse, Response},
};
use serde::Deserialize;

use crate::{
    auth::{Authorized, Export, View},
    db::pump_health::FleetRow,
    error::{ApiError, Problem},
    routes::{csv_response, extract::Query, pump_types::LimitsView},
    state::AppState,
};

pub use pumpwatch_wire::fleet::{Fleet, FleetCounts, PumpSummary, StatusCounts};

impl From<FleetRow> for PumpSummary {
    fn from(r: FleetRow) -> Self {
        Self {
            id: r.pump_id,
            serial: r.serial,
            pump_type_id: r.pump_type_id,
            pump_type: r.pump_type,
            site: r.site,
            location: r.location,
            installed_on: r.installed_on,
            archived_at: r.archived_at,
            limits: LimitsView {
                reference_pressure_pa: r.reference_pressure_pa,
                warning_m3_s: r.warning_m3_s,
                limit_m3_s: r.limit_m3_s,
            },
            limit_overridden: r.limit_overridden,
            status: r.status.unwrap_or_else(|| "no_data".into()),
            observations: r.observations.unwrap_or(0),
            latest_test_id: r.latest_test_id,
            latest_tested_at: r.latest_tested_at,
            leakage_factor: r.leakage_factor,
            leakage_lower: r.leakage_lower,
            leakage_upper: r.leakage_upper,
            case_drain_ref_m3_s: r.case_drain_ref_m3_s,
            trend: r.trend_json.and_then(|t| serde_json::from_str(&t).ok()),
            projected_limit_at: r.projected_limit_at,
            projected_warning_at: r.projected_warning_at,
        }
    }
}

/// Filters, search, sort and paging of pump lists.
#[derive(Debug, Clone, Default, Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct PumpQuery {
    /// Only this site.
    pub site: Option<String>,
    /// Only this pump type.
    pub pump_type_id: Option<i64>,
    /// Only this status: below, warning, beyond, no_data.
    #[param(schema_with = status_schema)]
    pub status: Option<String>,
    /// Serial numbers containing this (case-insensitive).
    pub q: Option<String>,
    /// serial (default), site, type, status, leakage, last_test, projected.
    #[param(schema_with = sort_schema)]
    pub sort: Option<String>,
    /// asc (default) or desc.
    #[param(schema_with = order_schema)]
    pub order: Option<String>,
    /// Archived pumps too.
    #[serde(default)]
    pub include_archived: bool,
    /// 1-based page (default 1).
    #[param(schema_with = page_schema)]
    pub page: Option<usize>,
    /// Pumps per page (default: all for the fleet, 50 for /api/pumps; at most 10 000).
    #[param(schema_with = per_page_schema)]
    pub per_page: Option<usize>,
}

const STATUSES: [&str; 4] = ["below", "warning", "beyond", "no_data"];
/// The orders of `sort`, as `select` takes them.
const SORTS: [&str; 7] = [
    "serial",
    "site",
    "type",
    "status",
    "leakage",
    "last_test",
    "projected",
];
const ORDERS: [&str; 2] = ["asc", "desc"];
/// The most pumps per page.
const MAX_PER_PAGE: usize = 10_000;
/// The highest page number taken (far beyond any fleet: the pages after the last are empty).
const MAX_PAGE: usize = u32::MAX as usize;

// The query's schemas in the OpenAPI document, from the lists `select` checks.
fn status_schema() -> utoipa::openapi::schema::Object {
    crate::routes::openapi::one_of(&STATUSES)
}
fn sort_schema() -> utoipa::openapi::schema::Object {
    crate::routes::openapi::one_of(&SORTS)
}
fn order_schema() -> utoipa::openapi::schema::Object {
    crate::routes::openapi::one_of(&ORDERS)
}
fn page_schema() -> utoipa::openapi::schema::Object {
    crate::routes::openapi::integer(1, Some(MAX_PAGE as i64))
}
fn per_page_schema() -> utoipa::openapi::schema::Object {
    crate::routes::openapi::integer(1, Some(MAX_PER_PAGE as i64))
}

fn status_rank(s: &str) -> usize {
    match s {
        "beyond" => 3,
        "warning" => 2,
        "below" => 1,
        _ => 0,
    }
}

/// The pumps that pass `q`'s filters, in its order, and the total before paging.
pub fn select(
    rows: Vec<PumpSummary>,
    q: &PumpQuery,
    default_per_page: Option<usize>,
) -> Result<(Vec<PumpSummary>, usize), ApiError> {
    if let Some(s) = &q.status
        && !STATUSES.contains(&s.as_str())
    {
        return Err(ApiError::validation(
            "status",
            format!("must be one of {}, got {s:?}", STATUSES.join(", ")),
        ));
    }
    let needle = q.q.as_deref().map(str::to_lowercase);
    let mut rows: Vec<PumpSummary> = rows
        .into_iter()
        .filter(|p| q.site.as_ref().is_none_or(|s| &p.site == s))
        .filter(|p| q.pump_type_id.is_none_or(|t| p.pump_type_id == t))
        .filter(|p| q.status.as_ref().is_none_or(|s| &p.status == s))
        .filter(|p| {
            needle
                .as_ref()
                .is_none_or(|n| p.serial.to_lowercase().contains(n.as_str()))
        })
        .collect();
    let by_f64 = |a: Option<f64>, b: Option<f64>| {
        a.unwrap_or(f64::NEG_INFINITY)
            .total_cmp(&b.unwrap_or(f64::NEG_INFINITY))
    };
    let sort = q.sort.as_deref().unwrap_or("serial");
    if !SORTS.contains(&sort) {
        return Err(ApiError::validation(
            "sort",
            format!("must be one of {}, got {sort:?}", SORTS.join(", ")),
        ));
    }
    match sort {
        "serial" => rows.sort_by(|a, b| a.serial.cmp(&b.serial)),
        "site" => rows.sort_by(|a, b| (&a.site, &a.serial).cmp(&(&b.site, &b.serial))),
        "type" => rows.sort_by(|a, b| (&a.pump_type, &a.serial).cmp(&(&b.pump_type, &b.serial))),
        "status" => rows.sort_by(|a, b| {
            status_rank(&a.status)
                .cmp(&status_rank(&b.status))
                .then(by_f64(a.case_drain_ref_m3_s, b.case_drain_ref_m3_s))
        }),
        "leakage" => rows.sort_by(|a, b| by_f64(a.case_drain_ref_m3_s, b.case_drain_ref_m3_s)),
        "last_test" => rows.sort_by(|a, b| a.latest_tested_at.cmp(&b.latest_tested_at)),
        // Soonest first; pumps without a projection last.
        "projected" => rows.sort_by(
            |a, b| match (&a.projected_limit_at, &b.projected_limit_at) {
                (Some(x), Some(y)) => x.cmp(y),
                (Some(_), None) => std::cmp::Ordering::Less,
                (None, Some(_)) => std::cmp::Ordering::Greater,
                (None, None) => a.serial.cmp(&b.serial),
            },
        ),
        other => unreachable!("{other:?} is not in SORTS, checked above"),
    }
    match q.order.as_deref().unwrap_or("asc") {
        "asc" => {}
        "desc" => rows.reverse(),
        other => {
            return Err(ApiError::validation(
                "order",
                format!("must be one of {}, got {other:?}", ORDERS.join(", ")),
            ));
        }
    }
    let total = rows.len();
    let per_page = q.per_page.or(default_per_page).unwrap_or(total.max(1));
    if !(1..=MAX_PER_PAGE).contains(&per_page) {
        return Err(ApiError::validation(
            "per_page",
            format!("must be from 1 to {MAX_PER_PAGE}"),
        ));
    }
    let page = q.page.unwrap_or(1);
    if page == 0 || page > MAX_PAGE {
        return Err(ApiError::validation(
            "page",
            format!("pages count from 1 to {MAX_PAGE}"),
        ));
    }
    let start = (page - 1).saturating_mul(per_page);
    let rows = rows.into_iter().skip(start).take(per_page).collect();
    Ok((rows, total))
}

fn counts(rows: &[PumpSummary]) -> FleetCounts {
    let mut c = FleetCounts {
        all: StatusCounts::default(),
        by_site: BTreeMap::new(),
        by_type: BTreeMap::new(),
    };
    for p in rows {
        c.all.add(&p.status);
        c.by_site.entry(p.site.clone()).or_default().add(&p.status);
        c.by_type
            .entry(p.pump_type.clone())
            .or_default()
            .add(&p.status);
    }
    c
}

/// The pumps (archived ones too when asked), by serial, as of now.
async fn summaries(state: &AppState, include_archived: bool) -> Result<Vec<PumpSummary>, ApiError> {
    let snapshot = cache::snapshot(state).await?;
    Ok(snapshot
        .pumps
        .iter()
        .filter(|p| include_archived || p.archived_at.is_none())
        .cloned()
        .collect())
}

/// A query with every member at its default: what the dashboard asks for.
fn is_plain(q: &PumpQuery) -> bool {
    let PumpQuery {
        site,
        pump_type_id,
        status,
        q,
        sort,
        order,
        include_archived,
        page,
        per_page,
    } = q;
    site.is_none()
        && pump_type_id.is_none()
        && status.is_none()
        && q.is_none()
        && sort.is_none()
        && order.is_none()
        && !include_archived
        && page.is_none()
        && per_page.is_none()
}

/// The answer to `q` from every pump, serialised.
fn answer(pumps: &[PumpSummary], q: &PumpQuery) -> Result<Bytes, ApiError> {
    let all: Vec<PumpSummary> = pumps
        .iter()
        .filter(|p| q.include_archived || p.archived_at.is_none())
        .cloned()
        .collect();
    let counts = counts(&all);
    let (pumps, total) = select(all, q, None)?;
    let body = serde_json::to_vec(&Fleet {
        pumps,
        total,
        counts,
    })
    .map_err(|e| ApiError::Internal(e.into()))?;
    Ok(Bytes::from(body))
}

/// The fleet: every pump with its health, and counts per site, type and status.
#[utoipa::path(get, path = "/fleet", tag = "fleet", params(PumpQuery),
    responses((status = 200, body = Fleet), (status = "4XX", body = Problem)))]
pub async fn fleet(
    State(state): State<AppState>,
    _: Authorized<View>,
    headers: HeaderMap,
    Query(q): Query<PumpQuery>,
) -> Result<Response, ApiError> {
    let snapshot = cache::snapshot(&state).await?;
    if !is_plain(&q) {
        let body = answer(&snapshot.pumps, &q)?;
        return Ok(([(header::CONTENT_TYPE, "application/json")], body).into_response());
    }
    let body = match snapshot.plain.get() {
        Some(body) => body.clone(),
        None => {
            let body = answer(&snapshot.pumps, &q)?;
            let _ = snapshot.plain.set(body.clone());
            body
        }
    };
    let vary = (header::VARY, "accept-encoding");
    if !accepts_gzip(&headers) {
        return Ok(([(header::CONTENT_TYPE, "application/json"), vary], body).into_response());
    }
    // The whole fleet is megabytes of JSON at thousands of pumps, and mostly repeated keys: it
    // is compressed once per snapshot and the compressed bytes are kept beside the plain ones.
    let gzipped = match snapshot.plain_gzip.get() {
        Some(z) => z.clone(),
        None => {
            let z = tokio::task::spawn_blocking(move || gzip(&body))
                .await
                .map_err(|e| ApiError::Internal(e.into()))?
                .map_err(|e| ApiError::Internal(e.into()))?;
            let _ = snapshot.plain_gzip.set(z.clone());
            z
        }
    };
    Ok((
        [
            (header::CONTENT_TYPE, "application/json"),
            (header::CONTENT_ENCODING, "gzip"),
            vary,
        ],
        gzipped,
    )
        .into_response())
}

/// Whether the client takes a gzip body: `gzip` listed in `Accept-Encoding` (or, unlisted,
/// `*`) and not at `q=0`.
fn accepts_gzip(headers: &HeaderMap) -> bool {
    let codings: Vec<(String, f64)> = headers
        .get_all(header::ACCEPT_ENCODING)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .map(|coding| {
            let mut parts = coding.split(';').map(str::trim);
            let name = parts.next().unwrap_or("").to_ascii_lowercase();
            let q = parts
                .find_map(|p| p.strip_prefix("q="))
                .and_then(|q| q.trim().parse::<f64>().ok())
                .unwrap_or(1.0);
            (name, q)
        })
        .collect();
    let q_of = |name: &str| codings.iter().find(|(n, _)| n == name).map(|(_, q)| *q);
    q_of("gzip").or_else(|| q_of("*")).is_some_and(|q| q > 0.0)
}

/// `body` gzipped at the fast level (a tenth of the size for the fleet's JSON).
fn gzip(body: &[u8]) -> std::io::Result<Bytes> {
    use std::io::Write as _;
    let mut encoder = flate2::write::GzEncoder::new(
        Vec::with_capacity(body.len() / 8),
        flate2::Compression::fast(),
    );
    encoder.write_all(body)?;
    Ok(Bytes::from(encoder.finish()?))
}

/// The fleet's rows kept between requests, per database, while the fleet has not changed.
///
/// Whether it changed is the fleet version: a counter that triggers move on in every transaction
/// that changes the pumps, their types or their health, whichever connection, process or tool
/// writes (`migrations/0007_fleet_version.sql`, `migrations/postgres/0004_fleet_version.sql`).
/// On SQLite it is read on a connection of the cache's own that never writes. A snapshot is read
/// *after* the version it is kept under, so it holds at least everything committed up to then;
/// while the version is unchanged the fleet's rows are as the snapshot has them. Commits that do
/// not touch the fleet (a token's last use, a job's heartbeat, a session) leave it kept; the
/// first request after a change reads the rows again, once: requests that miss together wait for
/// one read.
pub mod cache {
    use std::sync::{Arc, LazyLock, Mutex, OnceLock, Weak};

    use axum::body::Bytes;
    use sqlx::{ConnectOptions as _, SqliteConnection};

    use super::PumpSummary;
    use crate::{
        db,
        error::ApiError,
        state::{App, AppState},
    };

    /// Every pump, archived ones too, by serial, as of one state of the database.
    #[derive(Debug)]
    pub struct Snapshot {
        /// The fleet version, read before the rows (`None`: not kept).
        version: Option<i64>,
        pub pumps: Vec<PumpSummary>,
        /// The answer to a plain `GET /api/fleet`, serialised at its first request.
        pub plain: OnceLock<Bytes>,
        /// The same gzipped, at its first request that accepts gzip.
        pub plain_gzip: OnceLock<Bytes>,
    }

    /// One database's cache: the service state it belongs to (several live side by side in
    /// the API tests' process), its probe connection and its snapshot.
    #[derive(Debug)]
    struct FleetCache {
        app: Weak<App>,
        probe: tokio::sync::Mutex<Option<SqliteConnection>>,
        snapshot: Mutex<Option<Arc<Snapshot>>>,
        reading: tokio::sync::Mutex<()>,
    }

    static CACHES: LazyLock<Mutex<Vec<Arc<FleetCache>>>> = LazyLock::new(Mutex::default);

    fn of(state: &AppState) -> Arc<FleetCache> {
        let me = Arc::downgrade(&state.0);
        let mut caches = CACHES.lock().expect("fleet caches");
        // A `Weak` keeps its allocation, so a dead state's address is not reused while its
        // cache is listed; those caches (and their probe connections) are dropped here.
        caches.retain(|c| c.app.strong_count() > 0);
        if let Some(c) = caches.iter().find(|c| c.app.ptr_eq(&me)) {
            return c.clone();
        }
        let c = Arc::new(FleetCache {
            app: me,
            probe: tokio::sync::Mutex::new(None),
            snapshot: Mutex::new(None),
            reading: tokio::sync::Mutex::new(()),
        });
        caches.push(c.clone());
        c
    }

    impl FleetCache {
        /// The fleet version (SQLite: read on the probe connection); `None` when it cannot be
        /// read (the rows are then read and not kept).
        async fn version(&self, state: &AppState) -> Option<i64> {
            let pool = match &state.db {
                db::Db::Sqlite(pool) => pool,
                db::Db::Postgres(_) => {
                    return match db::pump_health::fleet_version(&state.db).await {
                        Ok(v) => v,
                        Err(err) => {
                            tracing::warn!(error = %err, "fleet cache: reading fleet_version failed");
                            None
                        }
                    };
                }
            };
            let mut probe = self.probe.lock().await;
            if probe.is_none() {
                match pool.connect_options().connect().await {
                    Ok(conn) => *probe = Some(conn),
                    Err(err) => {
                        tracing::warn!(error = %err, "fleet cache: no probe connection");
                        return None;
                    }
                }
            }
            let conn = probe.as_mut()?;
            match db::pump_health::sqlite_fleet_version(conn).await {
                Ok(v) => Some(v),
                Err(err) => {
                    tracing::warn!(error = %err, "fleet cache: reading fleet_version failed");
                    *probe = None;
                    None
                }
            }
        }

        fn current(&self, version: Option<i64>) -> Option<Arc<Snapshot>> {
            let kept = self.snapshot.lock().expect("fleet snapshot");
            kept.as_ref()
                .filter(|s| version.is_some() && s.version == version)
                .cloned()
        }
    }

    /// The fleet as of now: the kept snapshot while nothing was committed, else a fresh read.
    pub async fn snapshot(state: &AppState) -> Result<Arc<Snapshot>, ApiError> {
        let cache = of(state);
        if let Some(s) = cache.current(cache.version(state).await) {
            return Ok(s);
        }
        let _reading = cache.reading.lock().await;
        // The version again: the rows must be read after it (and another request may have
        // read them meanwhile).
        let version = cache.version(state).await;
        if let Some(s) = cache.current(version) {
            return Ok(s);
        }
        let pumps = db::pump_health::fleet_all(&state.db)
            .await?
            .into_iter()
            .map(PumpSummary::from)
            .collect();
        let s = Arc::new(Snapshot {
            version,
            pumps,
            plain: OnceLock::new(),
            plain_gzip: OnceLock::new(),
        });
        if version.is_some() {
            *cache.snapshot.lock().expect("fleet snapshot") = Some(s.clone());
        }
        Ok(s)
    }
}

const L_MIN: f64 = 60_000.0;
const SECONDS_PER_MONTH: f64 = 30.4375 * 86_400.0;

/// The fleet as CSV (filters as for `/api/fleet`); flows in L/min, pressures in MPa, the unit in
/// each header.
#[utoipa::path(get, path = "/fleet.csv", tag = "fleet", params(PumpQuery),
    responses((status = 200, content_type = "text/csv", body = String), (status = "4XX", body = Problem)))]
pub async fn fleet_csv(
    State(state): State<AppState>,
    _: Authorized<Export>,
    Query(q): Query<PumpQuery>,
) -> Result<Response, ApiError> {
    let all = summaries(&state, q.include_archived).await?;
    let (pumps, _) = select(all, &q, None)?;
    let mut w = csv::Writer::from_writer(Vec::new());
    let csv_err = |e: csv::Error| ApiError::Internal(e.into());
    w.write_record([
        "serial",
        "type",
        "site",
        "location",
        "status",
        "last test (UTC)",
        "leakage factor Y_rslope [-]",
        "Y_rslope lower [-]",
        "Y_rslope upper [-]",
        "case-drain flow at reference [L/min]",
        "reference pressure [MPa]",
        "warning level [L/min]",
        "service limit [L/min]",
        "trend [L/min per month]",
        "trend lower [L/min per month]",
        "trend upper [L/min per month]",
        "projected limit date (UTC)",
    ])
    .map_err(csv_err)?;
    let num = |v: Option<f64>, scale: f64| v.map_or(String::new(), |v| format!("{:.6}", v * scale));
    for p in &pumps {
        let t = p.trend.as_ref();
        w.write_record([
            p.serial.clone(),
            p.pump_type.clone(),
            p.site.clone(),
            p.location.clone(),
            p.status.clone(),
            p.latest_tested_at.clone().unwrap_or_default(),
            num(p.leakage_factor, 1.0),
            num(p.leakage_lower, 1.0),
            num(p.leakage_upper, 1.0),
            num(p.case_drain_ref_m3_s, L_MIN),
            num(Some(p.limits.reference_pressure_pa), 1e-6),
            num(Some(p.limits.warning_m3_s), L_MIN),
            num(Some(p.limits.limit_m3_s), L_MIN),
            num(t.map(|t| t.slope_m3_s_per_s), L_MIN * SECONDS_PER_MONTH),
            num(t.map(|t| t.slope_low_m3_s_per_s), L_MIN * SECONDS_PER_MONTH),
            num(
                t.map(|t| t.slope_high_m3_s_per_s),
                L_MIN * SECONDS_PER_MONTH,
            ),
            p.projected_limit_at.clone().unwrap_or_default(),
        ])
        .map_err(csv_err)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| ApiError::Internal(anyhow::anyhow!("{e}")))?;
    Ok(csv_response(bytes, "pumpwatch-fleet.csv"))
}
