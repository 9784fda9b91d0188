//! `/api/fleet`: every pump's health at a glance — latest estimate, status, trend, projected
//! limit date — with counts per site, type and status, and the same as CSV for managers.
//!
//! The fleet's rows are read in one piece ([`crate::db::pump_health::fleet_all`]) and kept in memory
//! between requests while the database is unchanged, indexed for pages, filters, sorts and the
//! summaries ([`crate::fleet::snapshot`], kept in the application state).

use std::sync::Arc;

use axum::{
    body::{Body, Bytes},
    extract::State,
    http::{HeaderMap, header},
    response::{IntoResponse, Response},
};
use serde::{Deserialize, Serialize};

use crate::{
    auth::{Authorized, Export, View},
    db::pump_health::FleetRow,
    error::{ApiError, Problem},
    fleet::snapshot::{Filter, Group, MAX_WORST, Snapshot, Sort},
    routes::{extract::Query, pump_types::LimitsView},
    state::AppState,
};

pub use pumpwatch_wire::fleet::{
    Fleet, FleetCounts, FleetSummary, GroupSummary, HistogramBin, PumpBrief, PumpSummary,
    StatusCounts,
};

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

/// `GET /api/fleet` and its CSV: [`PumpQuery`]'s filters, sort and paging, and the snapshot to
/// page through.
#[derive(Debug, Clone, Default, Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct FleetQuery {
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
    /// 1-based page (default 1); not with `cursor`.
    #[param(schema_with = page_schema)]
    pub page: Option<usize>,
    /// Pumps per page (default: all; at most 10 000).
    #[param(schema_with = per_page_schema)]
    pub per_page: Option<usize>,
    /// Answer from this snapshot (the `snapshot` of an earlier answer), so that pages do not
    /// shift while the fleet changes; a 409 when it is no longer kept (the fleet changed and
    /// some minutes passed, or several changes came since). Empty: none, as a form sends it.
    #[serde(default, deserialize_with = "empty_as_none")]
    pub snapshot: Option<String>,
    /// The `next_cursor` of an earlier answer: the page after it, from the same snapshot, with
    /// the same filters and sort (send those again); a 409 as for `snapshot`. Empty: none.
    #[serde(default, deserialize_with = "empty_as_none")]
    pub cursor: Option<String>,
}

/// An optional query value where `name=` (as a form sends an empty field) means absent.
fn empty_as_none<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<String>, D::Error> {
    Ok(Option::<String>::deserialize(d)?.filter(|s| !s.is_empty()))
}

/// A checked [`FleetQuery`].
struct Plan<'a> {
    filter: Filter<'a>,
    sort: Sort,
    descending: bool,
    /// The first row of the page.
    offset: usize,
    /// Rows on the page (all: `usize::MAX`).
    limit: usize,
    /// The snapshot asked for.
    pin: Option<String>,
    /// What a cursor must match: the filters and the sort.
    fingerprint: u32,
}

fn plan(q: &FleetQuery) -> Result<Plan<'_>, ApiError> {
    if let Some(s) = &q.status
        && !STATUSES.contains(&s.as_str())
    {
        return Err(ApiError::validation(
            "status",
            format!("must be one of {}, got {s:?}", STATUSES.join(", ")),
        ));
    }
    let sort_name = q.sort.as_deref().unwrap_or("serial");
    let sort = Sort::parse(sort_name).ok_or_else(|| {
        ApiError::validation(
            "sort",
            format!("must be one of {}, got {sort_name:?}", SORTS.join(", ")),
        )
    })?;
    let order = q.order.as_deref().unwrap_or("asc");
    if !ORDERS.contains(&order) {
        return Err(ApiError::validation(
            "order",
            format!("must be one of {}, got {order:?}", ORDERS.join(", ")),
        ));
    }
    if let Some(n) = q.per_page
        && !(1..=MAX_PER_PAGE).contains(&n)
    {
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
    let fingerprint = fingerprint(q, sort_name, order);
    let limit = q.per_page.unwrap_or(usize::MAX);
    let mut pin = q.snapshot.clone();
    let offset = match &q.cursor {
        Some(cursor) => {
            if q.page.is_some() {
                return Err(ApiError::validation(
                    "page",
                    "give either page or cursor, not both",
                ));
            }
            let (version, offset) = read_cursor(cursor, fingerprint)?;
            if pin.as_ref().is_some_and(|p| *p != version) {
                return Err(ApiError::validation(
                    "cursor",
                    format!("belongs to snapshot {version}, not to the snapshot asked for"),
                ));
            }
            pin = Some(version);
            offset
        }
        None if q.per_page.is_none() => {
            // Everything on page 1, nothing after it.
            if page == 1 { 0 } else { usize::MAX }
        }
        None => (page - 1).saturating_mul(limit),
    };
    Ok(Plan {
        filter: Filter {
            site: q.site.as_deref(),
            pump_type_id: q.pump_type_id,
            status: q.status.as_deref(),
            q: q.q.as_deref(),
            include_archived: q.include_archived,
        },
        sort,
        descending: order == "desc",
        offset,
        limit,
        pin,
        fingerprint,
    })
}

/// FNV-1a (32 bits) of the filters and sort, so that a cursor is not followed with others.
fn fingerprint(q: &FleetQuery, sort: &str, order: &str) -> u32 {
    let text = format!(
        "{:?}\u{1f}{:?}\u{1f}{:?}\u{1f}{:?}\u{1f}{sort}\u{1f}{order}\u{1f}{}",
        q.site, q.pump_type_id, q.status, q.q, q.include_archived
    );
    text.bytes().fold(0x811c_9dc5_u32, |h, b| {
        (h ^ u32::from(b)).wrapping_mul(0x0100_0193)
    })
}

/// A cursor: `SNAPSHOT.OFFSET.FINGERPRINT` (fingerprint in hex).
fn make_cursor(snapshot: &str, offset: usize, fingerprint: u32) -> String {
    format!("{snapshot}.{offset}.{fingerprint:08x}")
}

/// The snapshot and offset of `cursor`, made for the filters and sort of `fingerprint`.
fn read_cursor(cursor: &str, fingerprint: u32) -> Result<(String, usize), ApiError> {
    let bad = || {
        ApiError::validation(
            "cursor",
            format!("{cursor:?} is not a cursor this service gave (use an answer's next_cursor)"),
        )
    };
    let mut parts = cursor.split('.');
    let (Some(version), Some(offset), Some(fp), None) =
        (parts.next(), parts.next(), parts.next(), parts.next())
    else {
        return Err(bad());
    };
    if version.is_empty() || !version.bytes().all(|b| b.is_ascii_digit() || b == b'-') {
        return Err(bad());
    }
    let offset: usize = offset.parse().map_err(|_| bad())?;
    let fp = u32::from_str_radix(fp, 16).map_err(|_| bad())?;
    if fp != fingerprint {
        return Err(ApiError::validation(
            "cursor",
            "was made for other filters or another sort: send the query of the page it came with",
        ));
    }
    Ok((version.to_owned(), offset))
}

/// Body of `GET /api/fleet` ([`Fleet`]'s members) borrowing from the snapshot.
#[derive(Serialize)]
struct FleetAnswer<'a> {
    pumps: Vec<&'a PumpSummary>,
    total: usize,
    counts: &'a FleetCounts,
    #[serde(skip_serializing_if = "Option::is_none")]
    snapshot: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    next_cursor: Option<String>,
}

/// A query with every member at its default: what a client of the whole fleet asks for.
fn is_plain(q: &FleetQuery) -> bool {
    let FleetQuery {
        site,
        pump_type_id,
        status,
        q,
        sort,
        order,
        include_archived,
        page,
        per_page,
        snapshot,
        cursor,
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
        && snapshot.is_none()
        && cursor.is_none()
}

/// The snapshot `plan` asks for: the pinned one, else the current one.
async fn snapshot_for(state: &AppState, pin: Option<&str>) -> Result<Arc<Snapshot>, ApiError> {
    match pin {
        Some(token) => state.fleet.pinned(&state.db, token).await,
        None => state.fleet.current(&state.db).await,
    }
}

/// The answer to `plan` from `snapshot`, serialised.
fn answer(snapshot: &Snapshot, plan: &Plan<'_>) -> Result<Bytes, ApiError> {
    let sel = snapshot.select(
        &plan.filter,
        plan.sort,
        plan.descending,
        plan.offset,
        plan.limit,
    );
    let token = snapshot.token();
    let end = plan.offset.saturating_add(sel.rows.len());
    let next_cursor = token
        .as_deref()
        .filter(|_| !sel.rows.is_empty() && end < sel.total)
        .map(|t| make_cursor(t, end, plan.fingerprint));
    let body = serde_json::to_vec(&FleetAnswer {
        pumps: sel
            .rows
            .iter()
            .map(|&i| &snapshot.pumps[i as usize])
            .collect(),
        total: sel.total,
        counts: snapshot.counts(plan.filter.include_archived),
        snapshot: token,
        next_cursor,
    })
    .map_err(|e| ApiError::Internal(e.into()))?;
    Ok(Bytes::from(body))
}

/// The fleet: every pump with its health (or a filtered, sorted page of them), and counts per
/// site, type and status — all from one snapshot of the fleet, which the answer names.
#[utoipa::path(get, path = "/fleet", tag = "fleet", params(FleetQuery),
    responses((status = 200, body = Fleet), (status = 409, body = Problem), (status = "4XX", body = Problem)))]
pub async fn fleet(
    State(state): State<AppState>,
    _: Authorized<View>,
    headers: HeaderMap,
    Query(q): Query<FleetQuery>,
) -> Result<Response, ApiError> {
    let plan = plan(&q)?;
    let snapshot = snapshot_for(&state, plan.pin.as_deref()).await?;
    if !is_plain(&q) {
        let body = answer(&snapshot, &plan)?;
        return Ok(([(header::CONTENT_TYPE, "application/json")], body).into_response());
    }
    let body = match snapshot.plain.get() {
        Some(body) => body.clone(),
        None => {
            let body = answer(&snapshot, &plan)?;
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

/// What the summaries show.
#[derive(Debug, Clone, Default, Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct SummaryQuery {
    /// Archived pumps too.
    #[serde(default)]
    pub include_archived: bool,
    /// The horizon of `next_to_limit`, days from now (default: the alerts' horizon).
    #[param(schema_with = horizon_schema)]
    pub horizon_days: Option<u32>,
    /// The worst pumps listed per site, per type and for the fleet (default 5).
    #[param(schema_with = worst_schema)]
    pub worst: Option<usize>,
    /// The most pumps listed in `next_to_limit` (default 10).
    #[param(schema_with = next_schema)]
    pub next: Option<usize>,
    /// Figures from this snapshot (as for `GET /api/fleet`). Empty: none.
    #[serde(default, deserialize_with = "empty_as_none")]
    pub snapshot: Option<String>,
}

/// The longest horizon, days.
const MAX_HORIZON_DAYS: u32 = 3650;
/// The most pumps in `next_to_limit`.
const MAX_NEXT: usize = 200;

fn horizon_schema() -> utoipa::openapi::schema::Object {
    crate::routes::openapi::integer(1, Some(i64::from(MAX_HORIZON_DAYS)))
}
fn worst_schema() -> utoipa::openapi::schema::Object {
    crate::routes::openapi::integer(0, Some(MAX_WORST as i64))
}
fn next_schema() -> utoipa::openapi::schema::Object {
    crate::routes::openapi::integer(0, Some(MAX_NEXT as i64))
}

/// The big picture of the fleet from one snapshot: per site and per type the counts by status,
/// the worst pumps and a histogram of the case-drain flow against the limits; and the pumps
/// whose projected limit date falls within a horizon.
#[utoipa::path(get, path = "/fleet/summary", tag = "fleet", params(SummaryQuery),
    responses((status = 200, body = FleetSummary), (status = 409, body = Problem), (status = "4XX", body = Problem)))]
pub async fn fleet_summary(
    State(state): State<AppState>,
    _: Authorized<View>,
    Query(q): Query<SummaryQuery>,
) -> Result<Response, ApiError> {
    let horizon_s = match q.horizon_days {
        Some(d) if !(1..=MAX_HORIZON_DAYS).contains(&d) => {
            return Err(ApiError::validation(
                "horizon_days",
                format!("must be from 1 to {MAX_HORIZON_DAYS} days"),
            ));
        }
        Some(d) => f64::from(d) * 86_400.0,
        None => state.settings.alerts.horizon.as_secs_f64(),
    };
    let worst = q.worst.unwrap_or(5);
    if worst > MAX_WORST {
        return Err(ApiError::validation(
            "worst",
            format!("must be from 0 to {MAX_WORST}"),
        ));
    }
    let next = q.next.unwrap_or(10);
    if next > MAX_NEXT {
        return Err(ApiError::validation(
            "next",
            format!("must be from 0 to {MAX_NEXT}"),
        ));
    }
    let snapshot = snapshot_for(&state, q.snapshot.as_deref()).await?;
    let a = snapshot.aggregates(q.include_archived);
    let now_s = crate::domain::time::now_ms() as f64 / 1000.0;
    let soon = snapshot.next_to_limit(q.include_archived, now_s + horizon_s, next);
    let group = |g: &Group| snapshot.group_summary(g, worst);
    let body = serde_json::to_vec(&FleetSummary {
        snapshot: snapshot.token(),
        all: group(&a.all),
        by_site: a.by_site.iter().map(group).collect(),
        by_type: a.by_type.iter().map(group).collect(),
        horizon_s,
        next_to_limit: soon.rows.iter().map(|&i| snapshot.brief(i)).collect(),
        next_to_limit_total: soon.total,
    })
    .map_err(|e| ApiError::Internal(e.into()))?;
    Ok(([(header::CONTENT_TYPE, "application/json")], body).into_response())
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

const L_MIN: f64 = 60_000.0;
const SECONDS_PER_MONTH: f64 = 30.4375 * 86_400.0;

/// The CSV's header, each unit in its column's name.
const CSV_HEADER: [&str; 17] = [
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
];

/// One pump's CSV record.
fn csv_record(p: &PumpSummary) -> [String; 17] {
    let num = |v: Option<f64>, scale: f64| v.map_or(String::new(), |v| format!("{:.6}", v * scale));
    let t = p.trend.as_ref();
    [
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
    ]
}

/// About how many bytes of CSV each chunk of the streamed answer holds.
const CSV_CHUNK_BYTES: usize = 16 << 10;

/// The fleet as CSV (filters, sort and paging as for `/api/fleet`); flows in L/min, pressures in
/// MPa, the unit in each header. Streamed: the rows are written as the client reads them, from
/// one snapshot.
#[utoipa::path(get, path = "/fleet.csv", tag = "fleet", params(FleetQuery),
    responses((status = 200, content_type = "text/csv", body = String), (status = 409, body = Problem), (status = "4XX", body = Problem)))]
pub async fn fleet_csv(
    State(state): State<AppState>,
    _: Authorized<Export>,
    Query(q): Query<FleetQuery>,
) -> Result<Response, ApiError> {
    let plan = plan(&q)?;
    let snapshot = snapshot_for(&state, plan.pin.as_deref()).await?;
    let rows = snapshot
        .select(
            &plan.filter,
            plan.sort,
            plan.descending,
            plan.offset,
            plan.limit,
        )
        .rows;
    // (snapshot, rows, the next row, whether the header is still to be written)
    let chunks = futures_util::stream::unfold(
        (snapshot, rows, 0usize, true),
        |(snapshot, rows, mut next, header)| async move {
            if !header && next >= rows.len() {
                return None;
            }
            let chunk = csv_chunk(&snapshot, &rows, &mut next, header).map(Bytes::from);
            Some((chunk, (snapshot, rows, next, false)))
        },
    );
    Ok((
        [
            (
                header::CONTENT_TYPE,
                header::HeaderValue::from_static("text/csv; charset=utf-8"),
            ),
            (
                header::CONTENT_DISPOSITION,
                crate::routes::download::attachment("pumpwatch-fleet.csv"),
            ),
        ],
        Body::from_stream(chunks),
    )
        .into_response())
}

/// The header (when `header`) and the rows from `rows[*next]` on, until about
/// [`CSV_CHUNK_BYTES`]; `next` moves past them.
fn csv_chunk(
    snapshot: &Snapshot,
    rows: &[u32],
    next: &mut usize,
    header: bool,
) -> Result<Vec<u8>, std::io::Error> {
    let mut w = csv::Writer::from_writer(Vec::with_capacity(CSV_CHUNK_BYTES + 1024));
    if header {
        w.write_record(CSV_HEADER)?;
    }
    while *next < rows.len() {
        w.write_record(csv_record(&snapshot.pumps[rows[*next] as usize]))?;
        *next += 1;
        w.flush()?;
        if w.get_ref().len() >= CSV_CHUNK_BYTES {
            break;
        }
    }
    w.into_inner().map_err(|e| e.into_error())
}
