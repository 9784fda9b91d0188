//! The fleet kept in memory between changes, with what its pages, filters, sorts and summaries
//! need, built once per change of the fleet.
//!
//! A [`Snapshot`] is every pump (archived ones too) as of one state of the store. Beside the rows
//! it holds each row's filter keys (site as a number, status, lower-case serial), one ordering per
//! sort key (a permutation of the rows, built at its first use), the counts and the summaries'
//! aggregates: a filtered, sorted page is then one pass over a kept permutation, and the page,
//! `total` and `counts` of one answer all come from the same snapshot.
//!
//! [`FleetCache`] (in the application state) keeps the current snapshot while the fleet version
//! is unchanged, and the few before it for a while, so that a client paging with a snapshot token
//! or cursor gets its next page from the snapshot its first page came from, or is told plainly
//! that it is gone.

use std::{
    cmp::Ordering,
    collections::BTreeMap,
    fmt,
    sync::{Arc, Mutex, OnceLock},
    time::{Duration, Instant},
};

use axum::body::Bytes;
use pumpwatch_wire::fleet::{
    FleetCounts, GroupSummary, HistogramBin, PumpBrief, PumpSummary, StatusCounts,
};
use sqlx::{ConnectOptions as _, SqliteConnection};

use crate::{db, domain::time, error::ApiError};

/// The orders a page can be sorted in (`sort=`), each ascending; descending is the reverse.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sort {
    /// By serial.
    Serial,
    /// By site, then serial.
    Site,
    /// By pump type's name, then serial.
    Type,
    /// By status (no data, below, warning, beyond), then case-drain flow.
    Status,
    /// By case-drain flow at the reference pressure (pumps without an estimate first).
    Leakage,
    /// By the latest test's time (pumps without a test first).
    LastTest,
    /// By projected limit date, soonest first; pumps without a projection last, by serial.
    Projected,
}

impl Sort {
    /// Every sort with its name in `sort=`.
    pub const ALL: [(Sort, &'static str); 7] = [
        (Sort::Serial, "serial"),
        (Sort::Site, "site"),
        (Sort::Type, "type"),
        (Sort::Status, "status"),
        (Sort::Leakage, "leakage"),
        (Sort::LastTest, "last_test"),
        (Sort::Projected, "projected"),
    ];

    pub fn parse(name: &str) -> Option<Sort> {
        Self::ALL.iter().find(|(_, n)| *n == name).map(|(s, _)| *s)
    }

    fn index(self) -> usize {
        Self::ALL
            .iter()
            .position(|(s, _)| *s == self)
            .expect("every sort is listed")
    }
}

/// The statuses, in the order of the status sort key (`Keys::status`).
pub const STATUSES: [&str; 4] = ["below", "warning", "beyond", "no_data"];

fn status_code(s: &str) -> u8 {
    STATUSES.iter().position(|x| *x == s).unwrap_or(3) as u8
}

/// Ranks of the status sort: no data, below, warning, beyond.
fn status_rank(s: &str) -> u8 {
    match s {
        "beyond" => 3,
        "warning" => 2,
        "below" => 1,
        _ => 0,
    }
}

/// What the filters look at, per row.
#[derive(Debug)]
struct Keys {
    serial_lower: String,
    /// Index into [`Snapshot::sites`].
    site: u32,
    pump_type_id: i64,
    /// Index into [`STATUSES`].
    status: u8,
    archived: bool,
    /// Case-drain flow over the service limit, –.
    limit_fraction: Option<f64>,
    /// The projected limit date, Unix s.
    projected_s: Option<f64>,
}

/// Which pumps a page or an export shows.
#[derive(Debug, Clone, Copy, Default)]
pub struct Filter<'a> {
    pub site: Option<&'a str>,
    pub pump_type_id: Option<i64>,
    /// One of [`STATUSES`] (checked by the caller).
    pub status: Option<&'a str>,
    /// Serials containing this, case-insensitive.
    pub q: Option<&'a str>,
    pub include_archived: bool,
}

/// A [`Filter`] in the snapshot's terms.
struct Compiled {
    /// `Some(None)`: a site the snapshot does not know, so nothing passes.
    site: Option<Option<u32>>,
    pump_type_id: Option<i64>,
    status: Option<u8>,
    needle: Option<String>,
    include_archived: bool,
}

impl Compiled {
    fn passes(&self, k: &Keys) -> bool {
        (self.include_archived || !k.archived)
            && self.site.is_none_or(|s| s == Some(k.site))
            && self.pump_type_id.is_none_or(|t| t == k.pump_type_id)
            && self.status.is_none_or(|s| s == k.status)
            && self
                .needle
                .as_deref()
                .is_none_or(|n| k.serial_lower.contains(n))
    }
}

/// The rows of one page: indices into [`Snapshot::pumps`], and how many pass the filter.
#[derive(Debug)]
pub struct Selection {
    pub rows: Vec<u32>,
    pub total: usize,
}

/// Bin edges of the summaries' histogram, as fractions of each pump's service limit: tenths up
/// to 1.5, and one bin beyond.
pub const HISTOGRAM_EDGES: [f64; 16] = [
    0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5,
];
/// The most worst pumps kept per group.
pub const MAX_WORST: usize = 50;

/// A site's, a type's or the fleet's aggregates.
#[derive(Debug)]
pub struct Group {
    pub name: String,
    pub pump_type_id: Option<i64>,
    pub counts: StatusCounts,
    /// The rows with an estimate, highest fraction of the limit first (at most [`MAX_WORST`]).
    worst: Vec<u32>,
    histogram: Vec<HistogramBin>,
}

/// The summaries' aggregates over the pumps of one `include_archived`.
#[derive(Debug)]
pub struct Aggregates {
    pub all: Group,
    pub by_site: Vec<Group>,
    pub by_type: Vec<Group>,
}

/// Every pump, archived ones too, as of one state of the store, with its indexes.
pub struct Snapshot {
    /// The fleet version, read before the rows (`None`: not kept).
    version: Option<i64>,
    /// As the store lists them (by serial).
    pub pumps: Vec<PumpSummary>,
    keys: Vec<Keys>,
    /// The sites' names, sorted.
    sites: Vec<String>,
    /// Per [`Sort`], the rows in its ascending order (built at first use).
    orders: [OnceLock<Vec<u32>>; 7],
    /// Counts without and with archived pumps.
    counts: [OnceLock<FleetCounts>; 2],
    aggregates: [OnceLock<Aggregates>; 2],
    /// The answer to a plain `GET /api/fleet`, serialised at its first request.
    pub plain: OnceLock<Bytes>,
    /// The same gzipped, at its first request that accepts gzip.
    pub plain_gzip: OnceLock<Bytes>,
}

impl fmt::Debug for Snapshot {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Snapshot")
            .field("version", &self.version)
            .field("pumps", &self.pumps.len())
            .finish_non_exhaustive()
    }
}

impl Snapshot {
    /// The snapshot of `pumps` read at fleet version `version`.
    pub fn new(version: Option<i64>, pumps: Vec<PumpSummary>) -> Self {
        let mut sites: Vec<String> = pumps.iter().map(|p| p.site.clone()).collect();
        sites.sort();
        sites.dedup();
        let keys = pumps
            .iter()
            .map(|p| Keys {
                serial_lower: p.serial.to_lowercase(),
                site: sites.binary_search(&p.site).expect("listed above") as u32,
                pump_type_id: p.pump_type_id,
                status: status_code(&p.status),
                archived: p.archived_at.is_some(),
                limit_fraction: p
                    .case_drain_ref_m3_s
                    .filter(|_| p.limits.limit_m3_s > 0.0)
                    .map(|f| f / p.limits.limit_m3_s),
                projected_s: p.projected_limit_at.as_deref().and_then(time::unix_s),
            })
            .collect();
        Self {
            version,
            pumps,
            keys,
            sites,
            orders: Default::default(),
            counts: Default::default(),
            aggregates: Default::default(),
            plain: OnceLock::new(),
            plain_gzip: OnceLock::new(),
        }
    }

    /// The token that names this snapshot (`None`: it is not kept, so pages cannot be pinned).
    pub fn token(&self) -> Option<String> {
        self.version.map(|v| v.to_string())
    }

    /// The rows in `sort`'s ascending order.
    pub fn order(&self, sort: Sort) -> &[u32] {
        self.orders[sort.index()].get_or_init(|| self.build_order(sort))
    }

    fn build_order(&self, sort: Sort) -> Vec<u32> {
        let p = &self.pumps;
        let mut rows: Vec<u32> = (0..p.len() as u32).collect();
        // Every order starts from serials' (stable sorts below), whatever the store's collation.
        rows.sort_by(|&a, &b| p[a as usize].serial.cmp(&p[b as usize].serial));
        let flow = |i: u32| {
            p[i as usize]
                .case_drain_ref_m3_s
                .unwrap_or(f64::NEG_INFINITY)
        };
        let by = |f: &dyn Fn(&PumpSummary, &PumpSummary) -> Ordering, rows: &mut Vec<u32>| {
            rows.sort_by(|&a, &b| f(&p[a as usize], &p[b as usize]));
        };
        match sort {
            Sort::Serial => {}
            Sort::Site => by(&|a, b| a.site.cmp(&b.site), &mut rows),
            Sort::Type => by(&|a, b| a.pump_type.cmp(&b.pump_type), &mut rows),
            Sort::Status => rows.sort_by(|&a, &b| {
                status_rank(&p[a as usize].status)
                    .cmp(&status_rank(&p[b as usize].status))
                    .then(flow(a).total_cmp(&flow(b)))
            }),
            Sort::Leakage => rows.sort_by(|&a, &b| flow(a).total_cmp(&flow(b))),
            Sort::LastTest => by(
                &|a, b| a.latest_tested_at.cmp(&b.latest_tested_at),
                &mut rows,
            ),
            Sort::Projected => by(
                &|a, b| match (&a.projected_limit_at, &b.projected_limit_at) {
                    (Some(x), Some(y)) => x.cmp(y),
                    (Some(_), None) => Ordering::Less,
                    (None, Some(_)) => Ordering::Greater,
                    (None, None) => a.serial.cmp(&b.serial),
                },
                &mut rows,
            ),
        }
        rows
    }

    fn compile(&self, f: &Filter<'_>) -> Compiled {
        Compiled {
            site: f.site.map(|s| {
                self.sites
                    .binary_search_by(|x| x.as_str().cmp(s))
                    .ok()
                    .map(|i| i as u32)
            }),
            pump_type_id: f.pump_type_id,
            status: f.status.map(status_code),
            needle: f.q.map(str::to_lowercase),
            include_archived: f.include_archived,
        }
    }

    /// The rows passing `filter` in `sort`'s order (reversed when `descending`), `limit` of them
    /// from the `offset`-th, and how many pass.
    pub fn select(
        &self,
        filter: &Filter<'_>,
        sort: Sort,
        descending: bool,
        offset: usize,
        limit: usize,
    ) -> Selection {
        let f = self.compile(filter);
        if f.site == Some(None) {
            return Selection {
                rows: Vec::new(),
                total: 0,
            };
        }
        let order = self.order(sort);
        let mut rows = Vec::with_capacity(limit.min(order.len()));
        let mut total = 0;
        let mut take = |i: u32| {
            if f.passes(&self.keys[i as usize]) {
                if total >= offset && rows.len() < limit {
                    rows.push(i);
                }
                total += 1;
            }
        };
        if descending {
            order.iter().rev().for_each(|&i| take(i));
        } else {
            order.iter().for_each(|&i| take(i));
        }
        Selection { rows, total }
    }

    /// Counts per status over the whole fleet (archived pumps too when asked), per site and type.
    pub fn counts(&self, include_archived: bool) -> &FleetCounts {
        self.counts[usize::from(include_archived)].get_or_init(|| {
            let mut c = FleetCounts {
                all: StatusCounts::default(),
                by_site: BTreeMap::new(),
                by_type: BTreeMap::new(),
            };
            for p in self.live(include_archived) {
                c.all.add(&p.status);
                c.by_site.entry(p.site.clone()).or_default().add(&p.status);
                c.by_type
                    .entry(p.pump_type.clone())
                    .or_default()
                    .add(&p.status);
            }
            c
        })
    }

    fn live(&self, include_archived: bool) -> impl Iterator<Item = &PumpSummary> {
        self.pumps
            .iter()
            .filter(move |p| include_archived || p.archived_at.is_none())
    }

    /// The summaries' aggregates (archived pumps too when asked).
    pub fn aggregates(&self, include_archived: bool) -> &Aggregates {
        self.aggregates[usize::from(include_archived)]
            .get_or_init(|| self.build_aggregates(include_archived))
    }

    fn build_aggregates(&self, include_archived: bool) -> Aggregates {
        let mut all = Group::new("all".into(), None);
        let mut by_site: BTreeMap<&str, Group> = BTreeMap::new();
        let mut by_type: BTreeMap<(&str, i64), Group> = BTreeMap::new();
        // Highest fraction of the limit first, then by serial.
        let mut worst: Vec<u32> = (0..self.pumps.len() as u32)
            .filter(|&i| self.keys[i as usize].limit_fraction.is_some())
            .collect();
        worst.sort_by(|&a, &b| {
            let fa = self.keys[a as usize].limit_fraction.unwrap_or(0.0);
            let fb = self.keys[b as usize].limit_fraction.unwrap_or(0.0);
            fb.total_cmp(&fa).then_with(|| {
                self.pumps[a as usize]
                    .serial
                    .cmp(&self.pumps[b as usize].serial)
            })
        });
        for (i, p) in self.pumps.iter().enumerate() {
            if !include_archived && p.archived_at.is_some() {
                continue;
            }
            let k = &self.keys[i];
            for g in [
                &mut all,
                by_site
                    .entry(&p.site)
                    .or_insert_with(|| Group::new(p.site.clone(), None)),
                by_type
                    .entry((&p.pump_type, p.pump_type_id))
                    .or_insert_with(|| Group::new(p.pump_type.clone(), Some(p.pump_type_id))),
            ] {
                g.counts.add(&p.status);
                if let Some(f) = k.limit_fraction {
                    let bin = HISTOGRAM_EDGES.iter().rposition(|e| f >= *e).unwrap_or(0);
                    let b = &mut g.histogram[bin];
                    match k.status {
                        0 => b.below += 1,
                        1 => b.warning += 1,
                        2 => b.beyond += 1,
                        _ => {}
                    }
                }
            }
        }
        for &i in &worst {
            let p = &self.pumps[i as usize];
            if !include_archived && p.archived_at.is_some() {
                continue;
            }
            for g in [
                Some(&mut all),
                by_site.get_mut(p.site.as_str()),
                by_type.get_mut(&(p.pump_type.as_str(), p.pump_type_id)),
            ]
            .into_iter()
            .flatten()
            {
                if g.worst.len() < MAX_WORST {
                    g.worst.push(i);
                }
            }
        }
        Aggregates {
            all,
            by_site: by_site.into_values().collect(),
            by_type: by_type.into_values().collect(),
        }
    }

    /// Pump `row` as the summaries name it.
    pub fn brief(&self, row: u32) -> PumpBrief {
        let p = &self.pumps[row as usize];
        PumpBrief {
            id: p.id,
            serial: p.serial.clone(),
            site: p.site.clone(),
            pump_type: p.pump_type.clone(),
            status: p.status.clone(),
            case_drain_ref_m3_s: p.case_drain_ref_m3_s,
            warning_m3_s: p.limits.warning_m3_s,
            limit_m3_s: p.limits.limit_m3_s,
            limit_fraction: self.keys[row as usize].limit_fraction,
            trend: p.trend.as_ref().map(|t| t.direction),
            projected_limit_at: p.projected_limit_at.clone(),
        }
    }

    /// A group's summary with its `worst` worst pumps.
    pub fn group_summary(&self, g: &Group, worst: usize) -> GroupSummary {
        GroupSummary {
            name: g.name.clone(),
            pump_type_id: g.pump_type_id,
            counts: g.counts.clone(),
            worst: g.worst.iter().take(worst).map(|&i| self.brief(i)).collect(),
            histogram: g.histogram.clone(),
        }
    }

    /// The pumps whose projected limit date is at or before `until_s` (Unix s), soonest first:
    /// the first `limit` of them and how many there are.
    pub fn next_to_limit(&self, include_archived: bool, until_s: f64, limit: usize) -> Selection {
        let mut rows = Vec::new();
        let mut total = 0;
        for &i in self.order(Sort::Projected) {
            let k = &self.keys[i as usize];
            let Some(t) = k.projected_s else {
                // Pumps without a projection come last in this order.
                if self.pumps[i as usize].projected_limit_at.is_none() {
                    break;
                }
                continue;
            };
            if t > until_s {
                break;
            }
            if !include_archived && k.archived {
                continue;
            }
            if rows.len() < limit {
                rows.push(i);
            }
            total += 1;
        }
        Selection { rows, total }
    }
}

impl Group {
    fn new(name: String, pump_type_id: Option<i64>) -> Self {
        let histogram = HISTOGRAM_EDGES
            .iter()
            .enumerate()
            .map(|(i, &from)| HistogramBin {
                from,
                to: HISTOGRAM_EDGES.get(i + 1).copied(),
                ..HistogramBin::default()
            })
            .collect();
        Self {
            name,
            pump_type_id,
            counts: StatusCounts::default(),
            worst: Vec::new(),
            histogram,
        }
    }
}

/// How many snapshots are kept for pinned pages: the current one and those before it.
const KEPT: usize = 3;
/// How long a snapshot that is no longer current stays kept for pinned pages.
const KEPT_FOR: Duration = Duration::from_secs(10 * 60);

/// The fleet's rows kept between requests while the fleet has not changed (one per service
/// state, in [`crate::state::App`]).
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
pub struct FleetCache {
    probe: tokio::sync::Mutex<Option<SqliteConnection>>,
    /// Newest last, each with when it stopped being current.
    kept: Mutex<Vec<(Arc<Snapshot>, Option<Instant>)>>,
    reading: tokio::sync::Mutex<()>,
}

impl fmt::Debug for FleetCache {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let kept = self.kept.lock().map(|k| k.len()).unwrap_or(0);
        f.debug_struct("FleetCache")
            .field("kept", &kept)
            .finish_non_exhaustive()
    }
}

impl Default for FleetCache {
    fn default() -> Self {
        Self::new()
    }
}

impl FleetCache {
    pub fn new() -> Self {
        Self {
            probe: tokio::sync::Mutex::new(None),
            kept: Mutex::new(Vec::new()),
            reading: tokio::sync::Mutex::new(()),
        }
    }

    /// The fleet version (SQLite: read on the probe connection); `None` when it cannot be
    /// read (the rows are then read and not kept).
    async fn version(&self, store: &db::Db) -> Option<i64> {
        let pool = match store {
            db::Db::Sqlite(pool) => pool,
            db::Db::Postgres(_) => {
                return match db::pump_health::fleet_version(store).await {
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

    fn kept_at(&self, version: Option<i64>) -> Option<Arc<Snapshot>> {
        version?;
        let kept = self.kept.lock().expect("fleet snapshots");
        kept.iter()
            .rev()
            .find(|(s, _)| s.version == version)
            .map(|(s, _)| s.clone())
    }

    /// The fleet as of now: the kept snapshot while nothing was committed, else a fresh read.
    pub async fn current(&self, store: &db::Db) -> Result<Arc<Snapshot>, ApiError> {
        let newest = |v: Option<i64>| {
            let kept = self.kept.lock().expect("fleet snapshots");
            kept.last()
                .filter(|(s, _)| v.is_some() && s.version == v)
                .map(|(s, _)| s.clone())
        };
        if let Some(s) = newest(self.version(store).await) {
            return Ok(s);
        }
        let _reading = self.reading.lock().await;
        // The version again: the rows must be read after it (and another request may have
        // read them meanwhile).
        let version = self.version(store).await;
        if let Some(s) = newest(version) {
            return Ok(s);
        }
        let pumps = db::pump_health::fleet_all(store)
            .await?
            .into_iter()
            .map(PumpSummary::from)
            .collect();
        let s = Arc::new(Snapshot::new(version, pumps));
        if version.is_some() {
            let now = Instant::now();
            let mut kept = self.kept.lock().expect("fleet snapshots");
            for (_, superseded) in kept.iter_mut() {
                superseded.get_or_insert(now);
            }
            kept.retain(|(_, superseded)| superseded.is_none_or(|t| now - t < KEPT_FOR));
            kept.push((s.clone(), None));
            while kept.len() > KEPT {
                kept.remove(0);
            }
        }
        Ok(s)
    }

    /// The snapshot named `token`: a kept one, or the current one if it is that; else a 409
    /// saying the fleet changed since.
    pub async fn pinned(&self, store: &db::Db, token: &str) -> Result<Arc<Snapshot>, ApiError> {
        let version: i64 = token.parse().map_err(|_| {
            ApiError::validation(
                "snapshot",
                format!("{token:?} is not a snapshot this service gave"),
            )
        })?;
        if let Some(s) = self.kept_at(Some(version)) {
            return Ok(s);
        }
        let current = self.current(store).await?;
        if current.version == Some(version) {
            return Ok(current);
        }
        Err(ApiError::conflict(
            "snapshot",
            format!(
                "the fleet changed since snapshot {version} (now {}), which is no longer kept: \
                 start again from the first page",
                current.token().unwrap_or_else(|| "not kept".into())
            ),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pumpwatch_wire::fleet::LimitsView;

    fn pump(
        i: usize,
        site: &str,
        status: &str,
        flow: Option<f64>,
        projected: Option<&str>,
    ) -> PumpSummary {
        PumpSummary {
            id: i as i64,
            serial: format!("PW-{:04}", (i * 7919) % 1000),
            pump_type_id: (i % 2) as i64 + 1,
            pump_type: format!("type {}", i % 2),
            site: site.into(),
            location: String::new(),
            installed_on: None,
            archived_at: i
                .is_multiple_of(11)
                .then(|| "2026-01-01T00:00:00.000Z".into()),
            limits: LimitsView::default(),
            limit_overridden: false,
            status: status.into(),
            observations: 0,
            latest_test_id: None,
            latest_tested_at: flow.map(|_| format!("2026-02-{:02}T00:00:00.000Z", i % 28 + 1)),
            leakage_factor: None,
            leakage_lower: None,
            leakage_upper: None,
            case_drain_ref_m3_s: flow,
            trend: None,
            projected_limit_at: projected.map(str::to_owned),
            projected_warning_at: None,
        }
    }

    fn fleet(n: usize) -> Vec<PumpSummary> {
        let limit = LimitsView::default().limit_m3_s;
        (0..n)
            .map(|i| {
                let site = ["North", "South", "East"][i % 3];
                let (status, flow) = match i % 5 {
                    0 => ("no_data", None),
                    1 | 2 => ("below", Some(limit * 0.5 + (i % 13) as f64 * 1e-7)),
                    3 => ("warning", Some(limit * 0.95)),
                    _ => ("beyond", Some(limit * (1.0 + (i % 9) as f64 * 0.1))),
                };
                let projected =
                    (i % 4 == 1).then(|| format!("2027-{:02}-01T00:00:00.000Z", i % 12 + 1));
                pump(i, site, status, flow, projected.as_deref())
            })
            .collect()
    }

    #[test]
    fn the_descending_order_is_the_ascending_one_reversed_and_filters_count_what_they_pass() {
        let s = Snapshot::new(Some(1), fleet(300));
        for (sort, _) in Sort::ALL {
            let filter = Filter {
                status: Some("below"),
                site: Some("North"),
                ..Filter::default()
            };
            let asc = s.select(&filter, sort, false, 0, usize::MAX);
            let desc = s.select(&filter, sort, true, 0, usize::MAX);
            let expected = s
                .pumps
                .iter()
                .filter(|p| p.status == "below" && p.site == "North" && p.archived_at.is_none())
                .count();
            assert_eq!(asc.total, expected, "{sort:?}");
            assert_eq!(asc.rows.len(), expected);
            let mut reversed = desc.rows.clone();
            reversed.reverse();
            assert_eq!(asc.rows, reversed, "{sort:?}");
            // A page is the slice of the whole.
            let page = s.select(&filter, sort, true, 5, 7);
            assert_eq!(page.total, expected);
            assert_eq!(page.rows, desc.rows[5..12]);
        }
        let unknown = s.select(
            &Filter {
                site: Some("Nowhere"),
                ..Filter::default()
            },
            Sort::Serial,
            false,
            0,
            10,
        );
        assert_eq!((unknown.rows.len(), unknown.total), (0, 0));
    }

    #[test]
    fn aggregates_count_every_live_pump_once_per_group_and_list_the_worst_first() {
        let s = Snapshot::new(Some(1), fleet(300));
        let a = s.aggregates(false);
        let live = s.pumps.iter().filter(|p| p.archived_at.is_none()).count();
        assert_eq!(a.all.counts.total, live);
        assert_eq!(
            a.by_site.iter().map(|g| g.counts.total).sum::<usize>(),
            live
        );
        assert_eq!(
            a.by_type.iter().map(|g| g.counts.total).sum::<usize>(),
            live
        );
        let with_data = a.all.counts.total - a.all.counts.no_data;
        let binned: usize = a
            .all
            .histogram
            .iter()
            .map(|b| b.below + b.warning + b.beyond)
            .sum();
        assert_eq!(binned, with_data);
        // Beyond pumps sit at 1.0 and above, warning ones in [0.9, 1.0).
        for b in &a.all.histogram {
            if b.from < 1.0 {
                assert_eq!(b.beyond, 0, "{b:?}");
            } else {
                assert_eq!(b.warning + b.below, 0, "{b:?}");
            }
        }
        let worst = s.group_summary(&a.all, 10).worst;
        assert_eq!(worst.len(), 10);
        assert!(
            worst
                .windows(2)
                .all(|w| w[0].limit_fraction >= w[1].limit_fraction)
        );
        assert_eq!(worst[0].status, "beyond");
        assert_eq!(
            a.by_site
                .iter()
                .map(|g| g.name.as_str())
                .collect::<Vec<_>>(),
            ["East", "North", "South"]
        );
    }

    #[test]
    fn next_to_limit_lists_the_projections_up_to_the_horizon_soonest_first() {
        let s = Snapshot::new(Some(1), fleet(300));
        let until = time::unix_s("2027-03-15T00:00:00.000Z").unwrap();
        let next = s.next_to_limit(false, until, 5);
        let expected = s
            .pumps
            .iter()
            .filter(|p| p.archived_at.is_none())
            .filter(|p| {
                p.projected_limit_at
                    .as_deref()
                    .is_some_and(|t| t <= "2027-03-15")
            })
            .count();
        assert!(expected > 5);
        assert_eq!(next.total, expected);
        assert_eq!(next.rows.len(), 5);
        let dates: Vec<_> = next
            .rows
            .iter()
            .map(|&i| s.pumps[i as usize].projected_limit_at.clone().unwrap())
            .collect();
        assert!(dates.windows(2).all(|w| w[0] <= w[1]), "{dates:?}");
    }
}
