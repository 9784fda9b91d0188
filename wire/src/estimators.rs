//! `/api/estimators` and `/api/datasets`: training sets and the estimators trained on them.

use pumpwatch_core::{
    estimator::{CvReport, LogCalibration, Method, SpreadPoint, TrainConfig},
    grid::Grid,
};
use serde::{Deserialize, Serialize};

/// A training set a job made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Dataset {
    pub id: i64,
    pub name: String,
    /// SHA-256 of the stored `Dataset` JSON.
    pub blob_sha256: String,
    /// Successful samples.
    pub samples: i64,
    /// Samples the solver could not simulate.
    pub failures: i64,
    /// The `DatasetConfig` it was made with (JSON).
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub config: serde_json::Value,
    pub created_by: Option<i64>,
    pub created_at: String,
}

/// An estimator in a list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct EstimatorSummary {
    pub id: i64,
    pub name: String,
    /// SHA-256 of the artifact as stored (what `/artifact` returns).
    pub artifact_sha256: String,
    /// The artifact's own content hash.
    pub content_hash: String,
    pub dataset_id: Option<i64>,
    pub calibrated_from_id: Option<i64>,
    /// Which estimator it is: `pca`, `model_fit` or `plateau`.
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(value_type = String, example = "pca"))]
    pub method: Method,
    /// Signals it reads, e.g. ["ps", "pcp", "phi"].
    pub signals: Vec<String>,
    /// Principal components used (of the PCA estimator a model fit starts from; 0 for a plateau
    /// baseline).
    pub k: i64,
    /// Cross-validated RMSE of Y_rslope at k, – (a plateau baseline's: its RMSE on the training
    /// set).
    pub cv_rmse: f64,
    /// Half-width of a test's interval, – (calibrated on logs when `calibrated`); the widest it
    /// gives, when it gives more than one.
    pub interval_half_width: f64,
    /// The narrowest half-width of a test's interval, –, when it depends on the estimate (a PCA
    /// estimator with local experts: a tight pump's is narrower than a worn one's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interval_half_width_narrowest: Option<f64>,
    pub calibrated: bool,
    /// With intervals by the fleet (`spread_calibration` in the detail): the fewest pumps of a
    /// type with a test before they set a test's interval; over a calibration on logs, that one
    /// counts.
    #[serde(default)]
    pub fleet_min_pumps: Option<usize>,
    /// Pump types that have it active.
    pub active_for: Vec<i64>,
    pub created_by: Option<i64>,
    pub created_at: String,
}

/// An estimator's full description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct EstimatorDetail {
    #[serde(flatten)]
    pub summary: EstimatorSummary,
    /// How its PCA estimator was trained (a model fit's: the one it starts from; absent for a
    /// plateau baseline, which has none).
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Object>))]
    pub training: Option<TrainConfig>,
    /// That PCA estimator's cross-validation table: RMSE, interval half-width and coverage per
    /// k.
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Object>))]
    pub cv: Option<CvReport>,
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Object>))]
    pub log_calibration: Option<LogCalibration>,
    /// Its test intervals by how far the type's fleet is from the model, when it has them.
    #[serde(default)]
    pub spread_calibration: Option<SpreadSummary>,
    /// Smallest and largest Y_rslope of the training set.
    pub target_range: Option<(f64, f64)>,
    /// The estimator's grid.
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub grid: Grid,
    /// Its nominal branch, when it has one: the thesis's estimator for steps that are the type's
    /// model to within the noise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nominal_branch: Option<NominalBranchSummary>,
    /// A model fit's settings.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_fit: Option<ModelFitSummary>,
    /// A plateau baseline's constants.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plateau: Option<PlateauSummary>,
}

/// What the dashboard shows of a model fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ModelFitSummary {
    /// The parameters it fits, each a factor on the nominal value (–), as a person reads them:
    /// e.g. "Y_rslope (leakage)", "K_ls (load-sense orifice)", "cd".
    pub parameters: Vec<String>,
    /// The signals whose windows it fits.
    pub signals: Vec<String>,
    /// Most Levenberg–Marquardt iterations per step.
    pub max_iterations: usize,
    /// A whole test's interval from simulated steps: half-width (–) and level (0–1).
    pub simulated_interval: Option<(f64, f64)>,
}

/// What the dashboard shows of a plateau baseline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct PlateauSummary {
    /// The line `a + b·ratio` from the flow-balance ratio to Y_rslope: a, b (–).
    pub line: (f64, f64),
    /// Its interval half-width (–) at `interval_level` (0–1).
    pub interval_half_width: f64,
    pub interval_level: f64,
}

/// What the dashboard shows of an estimator's nominal branch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct NominalBranchSummary {
    /// The nominal pump's samples it was trained on.
    pub samples: usize,
    /// Its components.
    pub k: usize,
    /// Its cross-validated RMSE of Y_rslope (–).
    pub cv_rmse: f64,
    /// Its interval half-width (–).
    pub interval_half_width: f64,
}

/// An estimator's spread calibration as a person reads it (core `estimator::SpreadCalibration`
/// without the fit's settings).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SpreadSummary {
    /// Nominal coverage, 0–1.
    pub level: f64,
    /// Fewest pumps of a type whose tests make a fleet median.
    pub min_pumps: usize,
    /// Per spread of the family: its position, the median prior distance of its simulated
    /// tests and the half-width there.
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<Object>))]
    pub points: Vec<SpreadPoint>,
    /// Each point's spread as a person reads it ("0.50 × typical", "harsh", …).
    pub spreads: Vec<String>,
    /// Where the points come from.
    pub description: String,
}
