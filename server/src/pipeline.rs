//! From stored rows to `core/`'s inputs and back: a pump type's parameters and limits, an
//! estimator artifact (parsed once per process: artifacts never change; stored for the import
//! route and the training and calibration jobs alike), a stored log read as
//! it was uploaded, and one test's assessment; the last analyses of stored tests, kept for the
//! test views ([`AnalysisCache`], in the state).

use std::{
    collections::HashMap,
    fmt,
    sync::{Arc, Mutex, OnceLock},
};

use crate::db::Db;
use pumpwatch_core::{
    assessment::{
        AnalysisConfig, Assessment, AssessmentError, Cutoff, LogAnalysis, OilReference,
        ServiceLimit, analyse, assess_in_fleet,
    },
    estimator::{Artifact, FleetSpread, StepEstimator},
    grid::Signal,
    log::{Channel, Log, ReadOptions, read_log},
    oil::CELSIUS_ZERO_K,
    params::PumpParams,
    signal::{butterworth_lowpass, filtfilt},
};

use pumpwatch_wire::pumps::OilSpec;

use crate::{
    auth::secret,
    db::{
        self, Tx, assessments::FleetDistanceRow, pump_types::PumpTypeRow, pumps::PumpRow,
        step_tests::StepTestRow,
    },
};

/// Why a stored thing could not be used.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error("{0} not found")]
    Missing(String),
    #[error("{0}")]
    Unusable(String),
    #[error(transparent)]
    Database(#[from] sqlx::Error),
}

/// A pump type's parameter set.
pub fn type_params(t: &PumpTypeRow) -> Result<PumpParams, PipelineError> {
    PumpParams::from_json_str(&t.params_json)
        .map_err(|e| PipelineError::Unusable(format!("pump type {}'s parameters: {e}", t.name)))
}

/// A pump type's oil as given and as the core uses it, if the type has one.
pub fn type_oil(t: &PumpTypeRow) -> Result<Option<(OilSpec, OilReference)>, PipelineError> {
    let Some(text) = &t.oil_json else {
        return Ok(None);
    };
    let unusable = |e: String| PipelineError::Unusable(format!("pump type {}'s oil: {e}", t.name));
    let spec: OilSpec = serde_json::from_str(text).map_err(|e| unusable(e.to_string()))?;
    let reference = spec
        .reference()
        .map_err(|(field, reason)| unusable(format!("{field}: {reason}")))?;
    Ok(Some((spec, reference)))
}

/// The limits that hold for a pump: its own, else its type's.
pub fn effective_limits(pump: &PumpRow, t: &PumpTypeRow) -> pumpwatch_core::fleet::HealthLimits {
    match (
        pump.limit_reference_pressure_pa,
        pump.limit_warning_m3_s,
        pump.limit_m3_s,
    ) {
        (Some(reference_pressure_pa), Some(warning_m3_s), Some(limit_m3_s)) => {
            pumpwatch_core::fleet::HealthLimits {
                reference_pressure_pa,
                warning_m3_s,
                limit_m3_s,
            }
        }
        _ => pumpwatch_core::fleet::HealthLimits {
            reference_pressure_pa: t.reference_pressure_pa,
            warning_m3_s: t.warning_m3_s,
            limit_m3_s: t.limit_m3_s,
        },
    }
}

/// The core's service limit for an assessment: the limit at its reference pressure, with the
/// band reaching down to the warning level.
pub fn service_limit(limits: &pumpwatch_core::fleet::HealthLimits) -> ServiceLimit {
    ServiceLimit {
        reference_pressure_pa: limits.reference_pressure_pa,
        case_drain_limit_m3_s: limits.limit_m3_s,
        band: (1.0 - limits.warning_m3_s / limits.limit_m3_s).clamp(0.0, 0.99),
    }
}

/// The estimator artifacts parsed so far, by id (they never change once stored): the state's
/// `estimators`.
pub type EstimatorCache = Mutex<HashMap<i64, Arc<Artifact>>>;

/// Estimator `id`, parsed and validated once and kept in `cache`.
pub async fn estimator(
    db: &Db,
    cache: &EstimatorCache,
    id: i64,
) -> Result<Arc<Artifact>, PipelineError> {
    if let Some(e) = cache.lock().expect("estimator cache").get(&id) {
        return Ok(e.clone());
    }
    let row = db::estimators::find(db, id)
        .await?
        .ok_or_else(|| PipelineError::Missing(format!("estimator {id}")))?;
    let bytes = db::blobs::get(db, &row.blob_sha256)
        .await?
        .ok_or_else(|| PipelineError::Missing(format!("the artifact of estimator {id}")))?;
    let parsed = tokio::task::spawn_blocking(move || {
        let text = String::from_utf8(bytes).map_err(|e| e.to_string())?;
        Artifact::from_json(&text).map_err(|e| e.to_string())
    })
    .await
    .map_err(|e| PipelineError::Unusable(format!("reading estimator {id} panicked: {e}")))?
    .map_err(|e| PipelineError::Unusable(format!("estimator {id}: {e}")))?;
    let parsed = Arc::new(parsed);
    cache
        .lock()
        .expect("estimator cache")
        .insert(id, parsed.clone());
    Ok(parsed)
}

/// Store an estimator's artifact (its blob) and its row inside the caller's transaction: for
/// the import route and the training and calibration jobs alike.
pub async fn store_estimator(
    tx: &mut Tx,
    est: &Artifact,
    name: &str,
    dataset_id: Option<i64>,
    calibrated_from_id: Option<i64>,
    created_by: Option<i64>,
) -> Result<i64, sqlx::Error> {
    let json = est.to_json();
    let sha = secret::sha256_hex(json.as_bytes());
    db::blobs::put(&mut *tx, &sha, json.as_bytes()).await?;
    let signals: Vec<&str> = est.signals().iter().map(|s| s.name()).collect();
    let content_hash = est.content_hash();
    let (narrowest, widest) = est.stated_half_widths();
    let (k, cv_rmse) = match (est.pca(), est) {
        (Some(pca), _) => (pca.k, pca.cv.at(pca.k).map_or(f64::NAN, |p| p.rmse)),
        (None, Artifact::Plateau(p, _)) => (0, p.training_rmse.unwrap_or(f64::NAN)),
        (None, _) => (0, f64::NAN),
    };
    db::estimators::insert(
        &mut *tx,
        &db::estimators::NewEstimator {
            name,
            blob_sha256: &sha,
            content_hash: &content_hash,
            dataset_id,
            calibrated_from_id,
            signals: &signals.join(","),
            k: k as i64,
            cv_rmse,
            interval_half_width: widest,
            interval_half_width_narrowest: (narrowest < widest).then_some(narrowest),
            calibrated: est.log_calibration().is_some(),
            created_by,
            method: est.method().name(),
            spread_min_pumps: est.spread_calibration().map(|c| c.min_pumps as i64),
        },
    )
    .await
}

/// The channels a log must have for `estimator`: P_s always (steps are found on it), and every
/// signal it uses.
pub fn required_channels(estimator: Option<&Artifact>) -> Vec<Channel> {
    let signals = estimator.map_or(Signal::ALL.to_vec(), |e| e.signals().to_vec());
    let mut required = vec![Channel::Ps];
    for s in signals {
        let c = match s {
            Signal::Ps => Channel::Ps,
            Signal::Pcp => Channel::Pcp,
            Signal::Phi => Channel::Phi,
        };
        if !required.contains(&c) {
            required.push(c);
        }
    }
    required
}

/// The read options stored with a test.
pub fn stored_read_options(test: &StepTestRow) -> Result<ReadOptions, PipelineError> {
    serde_json::from_str(&test.read_options_json)
        .map_err(|e| PipelineError::Unusable(format!("test {}'s read options: {e}", test.id)))
}

/// How a test's log is analysed: its shaft speed when the upload gave one.
pub fn analysis_config(test: &StepTestRow) -> AnalysisConfig {
    AnalysisConfig {
        speed_rpm: test.speed_rpm,
        ..AnalysisConfig::default()
    }
}

/// Everything one test's assessment needs, loaded from the store.
#[derive(Debug, Clone)]
pub struct TestInputs {
    pub test: StepTestRow,
    pub pump: PumpRow,
    pub pump_type: PumpTypeRow,
    pub params: PumpParams,
    pub bytes: Arc<Vec<u8>>,
}

pub async fn test_inputs(db: &Db, test_id: i64) -> Result<TestInputs, PipelineError> {
    let test = db::step_tests::find(db, test_id)
        .await?
        .ok_or_else(|| PipelineError::Missing(format!("test {test_id}")))?;
    let pump = db::pumps::find(db, test.pump_id)
        .await?
        .ok_or_else(|| PipelineError::Missing(format!("pump {}", test.pump_id)))?;
    let pump_type = db::pump_types::find(db, pump.pump_type_id)
        .await?
        .ok_or_else(|| PipelineError::Missing(format!("pump type {}", pump.pump_type_id)))?;
    let params = type_params(&pump_type)?;
    let bytes = db::blobs::get(db, &test.blob_sha256)
        .await?
        .ok_or_else(|| PipelineError::Missing(format!("the file of test {test_id}")))?;
    Ok(TestInputs {
        test,
        pump,
        pump_type,
        params,
        bytes: Arc::new(bytes),
    })
}

impl TestInputs {
    /// The log, read as at upload (CPU: call on the blocking pool).
    pub fn read(&self, required: Vec<Channel>) -> Result<Log, PipelineError> {
        let mut options = stored_read_options(&self.test)?;
        options.required = required;
        read_log(&self.test.file_name, &self.bytes, &options)
            .map_err(|e| PipelineError::Unusable(e.to_string()))
    }

    /// Filter, spectra and steps on `grid` (CPU), for looking at the test. A log sampled too
    /// slowly for the piston-frequency filter (a bench's 2 Hz catman export) is analysed
    /// unfiltered, as the inspection shows it: it is stored, so its signals are shown.
    pub fn analyse(
        &self,
        grid: &pumpwatch_core::grid::Grid,
        required: Vec<Channel>,
    ) -> Result<(Log, LogAnalysis), PipelineError> {
        let log = self.read(required)?;
        let config = analysis_config(&self.test);
        let analysis = match analyse(&log, &self.params, grid, &config) {
            Err(AssessmentError::SampleRateTooLow { .. }) => {
                let mut raw = config;
                raw.filter.cutoff = Cutoff::Unfiltered;
                analyse(&log, &self.params, grid, &raw)
            }
            other => other,
        }
        .map_err(|e| PipelineError::Unusable(e.to_string()))?;
        Ok((log, analysis))
    }

    /// The test's assessment by `estimator` (CPU). With the type's oil the leakage is also
    /// normalised to its reference temperature, at the oil temperature of the log's channel or,
    /// without one, the temperature given at upload.
    ///
    /// With a spread calibration the test's prior distance is measured (two model fits) and
    /// kept, and its interval is read at its type's fleet: `fleet` holds the type's other
    /// tests' distances by this estimator ([`fleet_distances`]); each pump counts once, by the
    /// median of its tests, this one included.
    pub fn assess(
        &self,
        estimator: &Artifact,
        fleet: &[FleetDistanceRow],
    ) -> Result<Assessment, PipelineError> {
        let analysis = self.analysis_for(estimator)?;
        let distance = estimator.test_distance(&analysis.windows);
        self.assess_analysed(estimator, &analysis, fleet, distance)
    }

    /// The test's prior distance from its type's model by `estimator` (CPU: two model fits),
    /// `None` when the estimator has no spread calibration or no step could be fitted.
    pub fn distance(&self, estimator: &Artifact) -> Result<Option<f64>, PipelineError> {
        if estimator.spread_calibration().is_none() {
            return Ok(None);
        }
        Ok(estimator.test_distance(&self.analysis_for(estimator)?.windows))
    }

    /// [`Self::assess`] with the test's distance measured before ([`Self::distance`]), so that
    /// the fleet may hold the distances of tests assessed alongside.
    pub fn assess_at(
        &self,
        estimator: &Artifact,
        fleet: &[FleetDistanceRow],
        distance: Option<f64>,
    ) -> Result<Assessment, PipelineError> {
        let analysis = self.analysis_for(estimator)?;
        self.assess_analysed(estimator, &analysis, fleet, distance)
    }

    /// The log analysed on `estimator`'s grid, its oil temperature the upload's when the log
    /// has no channel.
    fn analysis_for(&self, estimator: &Artifact) -> Result<LogAnalysis, PipelineError> {
        let (_, mut analysis) =
            self.analyse(&estimator.grid(), required_channels(Some(estimator)))?;
        if analysis.oil_temperature_k.is_none() {
            analysis.oil_temperature_k = self.test.oil_temperature_c.map(|c| c + CELSIUS_ZERO_K);
        }
        Ok(analysis)
    }

    fn assess_analysed(
        &self,
        estimator: &Artifact,
        analysis: &LogAnalysis,
        fleet: &[FleetDistanceRow],
        distance: Option<f64>,
    ) -> Result<Assessment, PipelineError> {
        let limits = effective_limits(&self.pump, &self.pump_type);
        let oil = type_oil(&self.pump_type)?.map(|(_, reference)| reference);
        let interval = FleetSpread::of(&pump_medians(fleet, self.test.id, self.pump.id, distance))
            .and_then(|f| estimator.fleet_interval(&f));
        let mut assessment = assess_in_fleet(
            estimator,
            analysis,
            &self.params,
            &service_limit(&limits),
            oil.as_ref(),
            interval.as_ref(),
        )
        .map_err(|e| PipelineError::Unusable(e.to_string()))?;
        assessment.spread_distance = distance;
        Ok(assessment)
    }
}

/// The type's stored prior distances by `estimator_id`, when the estimator has a spread
/// calibration (none to read otherwise).
pub async fn fleet_distances(
    db: &Db,
    estimator: &Artifact,
    pump_type_id: i64,
    estimator_id: i64,
) -> Result<Vec<FleetDistanceRow>, PipelineError> {
    if estimator.spread_calibration().is_none() {
        return Ok(Vec::new());
    }
    Ok(db::assessments::fleet_distances(db, pump_type_id, estimator_id).await?)
}

/// One distance per pump — the median of its tests' — with test `test_id` of pump `pump_id`
/// taking `distance` in place of what was stored for it.
fn pump_medians(
    fleet: &[FleetDistanceRow],
    test_id: i64,
    pump_id: i64,
    distance: Option<f64>,
) -> Vec<f64> {
    let mut by_pump: std::collections::BTreeMap<i64, Vec<f64>> = Default::default();
    for row in fleet.iter().filter(|r| r.test_id != test_id) {
        by_pump
            .entry(row.pump_id)
            .or_default()
            .push(row.spread_distance);
    }
    if let Some(d) = distance {
        by_pump.entry(pump_id).or_default().push(d);
    }
    by_pump
        .values()
        .filter_map(|d| FleetSpread::of(d).map(|f| f.median_distance))
        .collect()
}

/// A stored test's log read and analysed (filter, spectra, steps), and its filtered channels
/// once asked for: what the channels, steps and spectra of a test page are cut from.
pub struct Analysed {
    pub log: Log,
    pub analysis: LogAnalysis,
    /// The channels zero-phase low-pass filtered at the analysis' cutoff (order 4), in the
    /// log's channel order; `None` when the analysis is unfiltered.
    filtered: OnceLock<Result<Option<Vec<Vec<f64>>>, String>>,
}

impl fmt::Debug for Analysed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Analysed")
            .field("channels", &self.log.channels.len())
            .field("samples", &self.log.len())
            .field("filtered", &self.filtered.get().is_some())
            .finish_non_exhaustive()
    }
}

impl Analysed {
    pub fn new(log: Log, analysis: LogAnalysis) -> Self {
        Self {
            log,
            analysis,
            filtered: OnceLock::new(),
        }
    }

    /// The samples it holds: the log's, twice once the filtered copy is made.
    fn values(&self) -> usize {
        self.log
            .channels
            .iter()
            .map(|c| c.values.len())
            .sum::<usize>()
            * if self.filtered.get().is_some() { 2 } else { 1 }
    }

    /// The filtered channels (`None`: the analysis is unfiltered), made at the first call (CPU:
    /// call on the blocking pool) and kept.
    pub fn filtered(&self) -> Result<Option<&[Vec<f64>]>, PipelineError> {
        let fs = self.log.sample_rate_hz;
        let cutoff = self.analysis.markers.cutoff_hz;
        match self.filtered.get_or_init(|| {
            let Some(c) = cutoff else { return Ok(None) };
            let sos = butterworth_lowpass(4, c, fs).map_err(|e| e.to_string())?;
            self.log
                .channels
                .iter()
                .map(|ch| filtfilt(&sos, &ch.values).map_err(|e| e.to_string()))
                .collect::<Result<Vec<_>, _>>()
                .map(Some)
        }) {
            Ok(f) => Ok(f.as_deref()),
            Err(e) => Err(PipelineError::Unusable(e.clone())),
        }
    }
}

/// One analysis being made or made, shared by the requests that want it.
pub type AnalysedCell = Arc<OnceLock<Result<Arc<Analysed>, String>>>;

/// The last analyses of stored tests, the most recent last: a test page asks for its
/// channels, steps and spectra at once, and a zoom asks again, so each is one analysis, not
/// several. Keyed by what the analysis depends on (the caller's key: the file's SHA-256, the
/// test's, its type's rows and the grid, hashed), never by a row id. One per application state
/// (`App::analyses`), so two services in one process keep their own. At most
/// [`AnalysisCache::KEPT`] entries and [`AnalysisCache::KEPT_VALUES`] samples.
#[derive(Default)]
pub struct AnalysisCache {
    kept: Mutex<Vec<(String, AnalysedCell)>>,
}

impl fmt::Debug for AnalysisCache {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let kept = self.kept.lock().map(|k| k.len()).unwrap_or(0);
        f.debug_struct("AnalysisCache")
            .field("kept", &kept)
            .finish_non_exhaustive()
    }
}

impl AnalysisCache {
    /// The most analyses kept.
    pub const KEPT: usize = 4;
    /// 8 M samples (64 MB): a 60 s, 10 kHz, 3-channel log with its filtered copy is 3.6 M.
    pub const KEPT_VALUES: usize = 8_000_000;

    pub fn new() -> Self {
        Self::default()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<(String, AnalysedCell)>> {
        self.kept.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The cell of `key`, made the most recent: the kept one, else a new empty one, kept, for
    /// the caller to fill (with `OnceLock::get_or_init`, so that requests asking together make
    /// one analysis). Call [`AnalysisCache::settle`] once it is filled.
    pub fn cell(&self, key: &str) -> AnalysedCell {
        let mut kept = self.lock();
        match kept.iter().position(|(k, _)| k == key) {
            Some(i) => {
                let entry = kept.remove(i);
                let cell = entry.1.clone();
                kept.push(entry);
                cell
            }
            None => {
                let cell = AnalysedCell::default();
                kept.push((key.to_owned(), cell.clone()));
                cell
            }
        }
    }

    /// After `key`'s cell was filled: forget it if its analysis `failed`, then the oldest
    /// beyond the bounds (the newest always stays).
    pub fn settle(&self, key: &str, failed: bool) {
        let mut kept = self.lock();
        if failed {
            kept.retain(|(k, _)| k != key);
        }
        let size = |c: &AnalysedCell| {
            c.get()
                .and_then(|r| r.as_ref().ok())
                .map_or(0, |a| a.values())
        };
        while kept.len() > Self::KEPT
            || (kept.len() > 1
                && kept.iter().map(|(_, c)| size(c)).sum::<usize>() > Self::KEPT_VALUES)
        {
            kept.remove(0);
        }
    }
}

/// A stored row the pipeline cannot use is the request's 404 (a missing row) or a 500.
impl From<PipelineError> for crate::error::ApiError {
    fn from(e: PipelineError) -> Self {
        match e {
            PipelineError::Missing(what) => Self::missing(what),
            PipelineError::Unusable(m) => Self::Internal(anyhow::anyhow!(m)),
            PipelineError::Database(e) => Self::Database(e),
        }
    }
}

#[cfg(test)]
mod fleet_tests {
    use super::*;

    #[test]
    fn each_pump_counts_once_and_the_test_replaces_its_stored_distance() {
        let row = |test_id, pump_id, spread_distance| FleetDistanceRow {
            test_id,
            pump_id,
            spread_distance,
        };
        let fleet = [
            row(1, 10, 1.0),
            row(2, 10, 3.0),
            row(3, 11, 8.0),
            row(4, 12, 50.0),
        ];
        // Test 4 re-assessed: its stored 50 gives way to 6.
        let mut m = pump_medians(&fleet, 4, 12, Some(6.0));
        m.sort_by(f64::total_cmp);
        assert_eq!(m, vec![2.0, 6.0, 8.0]);
        // A new test of pump 11 without a distance leaves the pump's stored one.
        let mut m = pump_medians(&fleet, 5, 11, None);
        m.sort_by(f64::total_cmp);
        assert_eq!(m, vec![2.0, 8.0, 50.0]);
    }
}
