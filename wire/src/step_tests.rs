//! `/api/tests` and `/api/logs/inspect`: step-test logs as read, stored and assessed, and what a
//! test page plots (decimated channels, spectra, step windows, the simulated response).

use pumpwatch_core::{
    assessment::{Assessment, ChannelSpectra, LogAnalysis, Markers, StepWindow},
    log::{Channel, FileColumn, Log, LogBlock, LogFormat},
    signal::{MinMaxBuckets, PumpFrequencies},
    steps::DetectedStep,
};
use serde::{Deserialize, Serialize};

/// One channel as read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ChannelRead {
    #[cfg_attr(feature = "openapi", schema(value_type = String))]
    pub channel: Channel,
    /// 1-based column of the file.
    pub column: usize,
    /// The column's header as written.
    pub header: String,
    /// The unit the values were read in (converted to `si_unit`).
    pub unit_read: String,
    pub si_unit: String,
}

/// What the reader made of a log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct LogSummary {
    pub file_name: String,
    /// The export format recognised by the content: `delimited`, `labview-lvm`, `catman-ascii`.
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(value_type = String))]
    pub format: LogFormat,
    pub samples: usize,
    pub sample_rate_hz: f64,
    pub duration_s: f64,
    pub channels: Vec<ChannelRead>,
    /// Key–value lines of the file's preamble.
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<Vec<String>>))]
    pub metadata: Vec<(String, String)>,
    pub warnings: Vec<String>,
    /// Every block of rows of a file that holds several (sessions, cycles, LabVIEW segments);
    /// empty for a file of one.
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<Object>))]
    pub blocks: Vec<LogBlock>,
    /// The 1-based block read, when the file holds several.
    #[serde(default)]
    pub block: Option<usize>,
    /// Which line was taken for the header and why (`line 9: the names line after the catman
    /// file header …`), so a wrong guess can be corrected from what is shown.
    #[serde(default)]
    pub header_reason: Option<String>,
    /// Every column of the file with the unit written for it and what its name says (core
    /// `FileColumn`), for a mapping by name.
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<Object>))]
    pub columns: Vec<FileColumn>,
}

impl LogSummary {
    pub fn of(log: &Log) -> Self {
        Self {
            file_name: log.source.clone(),
            format: log.dialect.format,
            samples: log.len(),
            sample_rate_hz: log.sample_rate_hz,
            duration_s: log.duration_s(),
            channels: log
                .channels
                .iter()
                .map(|c| ChannelRead {
                    channel: c.channel,
                    column: c.column + 1,
                    header: c.header.clone(),
                    unit_read: c.unit.symbol().to_owned(),
                    si_unit: c.channel.si_unit().to_owned(),
                })
                .collect(),
            metadata: log.metadata.clone(),
            warnings: log.warnings.clone(),
            blocks: log.blocks.clone(),
            block: log.block,
            header_reason: log.header_reason(),
            columns: log.columns.clone(),
        }
    }
}

/// An estimator's verdict on a test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct AssessmentView {
    pub id: i64,
    pub estimator_id: i64,
    pub job_id: Option<i64>,
    pub created_at: String,
    /// Per-step and per-test estimates with intervals, R_slope, case-drain flow at operating
    /// and reference pressure, the service class and warnings (core `Assessment`, SI units).
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub result: Assessment,
}

/// A stored test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct StepTest {
    pub id: i64,
    pub pump_id: i64,
    pub serial: String,
    pub file_name: String,
    /// SHA-256 of the file as uploaded.
    pub sha256: String,
    pub size_bytes: usize,
    pub tested_at: String,
    pub operator: String,
    pub oil_temperature_c: Option<f64>,
    pub speed_rpm: Option<f64>,
    /// The read options the log was read with.
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub read_options: serde_json::Value,
    /// What the reader made of the log.
    pub summary: LogSummary,
    pub uploaded_by: Option<i64>,
    pub created_at: String,
    /// The newest assessment, when there is one.
    pub assessment: Option<AssessmentView>,
    /// The bench profile (and its version) the log was read with, if any.
    #[serde(default)]
    pub profile: Option<crate::profiles::ProfileUsed>,
}

/// The answer to an upload.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Uploaded {
    pub test: StepTest,
    /// The assessment job (none for a repeated upload, or when the type has no estimator).
    pub job_id: Option<i64>,
    /// True when these bytes were already stored for this pump: the existing test is returned.
    pub duplicate: bool,
}

/// Body of `POST /api/logs/inspect`: a log read and analysed, nothing stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Inspection {
    /// What was read.
    pub log: LogSummary,
    /// Pump frequencies, spectra, every step found (usable or not, and why), the windows.
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub analysis: LogAnalysis,
    /// Steps found / usable.
    pub steps_found: usize,
    pub steps_usable: usize,
    /// The raw channels, min/max per bucket.
    pub preview: Vec<ChannelSeries>,
}

/// One channel of a log (inspected or stored), decimated to min/max buckets, in SI units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ChannelSeries {
    #[cfg_attr(feature = "openapi", schema(value_type = String))]
    pub channel: Channel,
    /// The SI unit of the values.
    pub unit: String,
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub buckets: MinMaxBuckets,
}

impl ChannelSeries {
    /// `buckets` of `channel`'s SI values.
    pub fn new(channel: Channel, buckets: MinMaxBuckets) -> Self {
        Self {
            channel,
            unit: channel.si_unit().to_owned(),
            buckets,
        }
    }
}

/// Body of `GET /api/tests/{id}/channels`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Channels {
    pub sample_rate_hz: f64,
    pub duration_s: f64,
    pub from_s: f64,
    pub to_s: f64,
    pub filtered: bool,
    /// The low-pass cutoff, Hz, when filtered.
    pub cutoff_hz: Option<f64>,
    pub channels: Vec<ChannelSeries>,
    /// The raw channels' buckets beside the filtered ones, when asked for (`with_raw`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub raw: Option<Vec<ChannelSeries>>,
}

/// Body of `GET /api/tests/{id}/spectra`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Spectra {
    /// Shaft, piston and cutoff frequencies to mark, Hz.
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub markers: Markers,
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub frequencies: PumpFrequencies,
    /// Raw and filtered amplitude spectra per channel, with their peaks.
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<Object>))]
    pub spectra: Vec<ChannelSpectra>,
}

/// Body of `GET /api/tests/{id}/steps`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Steps {
    /// Every step found, with why any was rejected.
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<Object>))]
    pub steps: Vec<DetectedStep>,
    /// The usable steps' filtered signals on the estimator's grid.
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<Object>))]
    pub windows: Vec<StepWindow>,
    /// The grid's times, s after the window's start.
    pub grid_t_s: Vec<f64>,
}

/// Body of `GET /api/tests/{id}/simulated`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Simulated {
    pub step: usize,
    /// The leakage factor simulated: the step's own estimate.
    pub leakage_factor: f64,
    /// The grid's times, s after the window's start.
    pub grid_t_s: Vec<f64>,
    /// The measured window (filtered, SI).
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub measured: StepWindow,
    /// The model with the estimated leakage (nominal bulk moduli): P_s, Pa.
    pub ps_pa: Vec<f64>,
    /// P_cp, Pa.
    pub pcp_pa: Vec<f64>,
    /// φ, rad.
    pub phi_rad: Vec<f64>,
}
