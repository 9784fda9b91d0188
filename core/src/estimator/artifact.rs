//! Which estimator an artifact holds: the thesis's PCA estimator ([`Estimator`](super::Estimator), with its local
//! experts and nominal branch when trained so), the model-based fit (`model_fit::ModelFitEstimator`) or
//! the plateau baseline ([`PlateauEstimator`](super::plateau::PlateauEstimator)). `Artifact` is the one thing the service
//! stores and the assessment reads, whichever of them it is.
//!
//! The JSON says its kind in `"kind"`. A PCA artifact is the `Estimator`'s own JSON with that
//! key added, so every PCA artifact written before kinds existed (no `"kind"`) still loads, with
//! its hash. The other kinds wrap their estimator:
//! `{"kind", "format_version", "estimator", "log_calibration"?, "content_hash"}`, the hash over
//! the rest as the PCA artifact's is.

use serde::{Deserialize, Serialize};

/// The method behind a stored estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// PCA of the time windows and least squares (thesis Ch. 4), with the local experts and the
    /// nominal branch when trained with them.
    #[default]
    Pca,
    /// Levenberg–Marquardt on the pump model, started from a PCA estimate.
    ModelFit,
    /// The leakage read from the steady swash-angle plateaus through the flow balance.
    Plateau,
}

impl Method {
    /// Every method.
    pub const ALL: [Method; 3] = [Method::Pca, Method::ModelFit, Method::Plateau];

    /// The name in JSON and on the command line (`model_fit`; the command line also takes
    /// `model-fit`).
    pub fn name(self) -> &'static str {
        match self {
            Method::Pca => "pca",
            Method::ModelFit => "model_fit",
            Method::Plateau => "plateau",
        }
    }

    /// What a person is told it is.
    pub fn describe(self) -> &'static str {
        match self {
            Method::Pca => "PCA and least squares (the thesis's estimator)",
            Method::ModelFit => "model fit (Levenberg–Marquardt on the pump model)",
            Method::Plateau => "plateau baseline (steady-state flow balance)",
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let wanted = s.trim().to_ascii_lowercase().replace('-', "_");
        Method::ALL
            .into_iter()
            .find(|m| m.name() == wanted)
            .ok_or_else(|| {
                format!("unknown estimator method `{s}` (expected pca, model-fit or plateau)")
            })
    }
}

#[cfg(feature = "solver")]
pub use stored::Artifact;

#[cfg(feature = "solver")]
mod stored {
    use super::*;
    use crate::dataset::DatasetConfig;
    use crate::estimator::model_fit::{ModelFitConfig, ModelFitEstimator};
    use crate::estimator::plateau::PlateauEstimator;
    use crate::estimator::{ArtifactError, StepEstimator};
    use crate::estimator::{Estimator, LogCalibration};
    use crate::estimator::{FORMAT_VERSION, GridSample, PredictError, Prediction};
    use crate::estimator::{FleetInterval, FleetSpread, SpreadCalibration};
    use crate::estimator::{IntervalBasis, StepWindow};
    use crate::grid::{Grid, Signal};
    use serde_json::{Map, Value};
    use sha2::{Digest, Sha256};

    /// A trained estimator of any [`Method`], as stored.
    // One per stored estimator, kept behind an `Arc`: the variants' sizes do not matter.
    #[allow(clippy::large_enum_variant)]
    #[derive(Debug, Clone)]
    pub enum Artifact {
        /// The PCA estimator (its calibration on logs is its own field).
        Pca(Estimator),
        /// The model fit, and its interval calibrated on labelled logs if it was.
        ModelFit(Box<ModelFitEstimator>, Option<LogCalibration>),
        /// The plateau baseline, and its interval calibrated on labelled logs if it was.
        Plateau(PlateauEstimator, Option<LogCalibration>),
    }

    /// What a model-fit artifact keeps: the fit's start and everything its simulations need.
    #[derive(Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct ModelFitSpec {
        /// The PCA estimator that gives the start.
        inner: Estimator,
        /// The pump, step test and grid the fit simulates.
        setup: DatasetConfig,
        /// The fit.
        config: ModelFitConfig,
        /// A whole test's interval half-width and level from simulated steps.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        test_half_width: Option<(f64, f64)>,
    }

    /// The wrapper of a non-PCA artifact.
    #[derive(Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Wrapped<T> {
        kind: Method,
        format_version: u32,
        estimator: T,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        log_calibration: Option<LogCalibration>,
        content_hash: String,
    }

    impl<T: Serialize> Wrapped<T> {
        fn hash(&self) -> String {
            let unhashed = Wrapped {
                kind: self.kind,
                format_version: self.format_version,
                estimator: &self.estimator,
                log_calibration: self.log_calibration.clone(),
                content_hash: String::new(),
            };
            let bytes = serde_json::to_vec(&unhashed).expect("an artifact always serialises");
            Sha256::digest(&bytes)
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect()
        }

        fn new(kind: Method, estimator: T, log_calibration: Option<LogCalibration>) -> Self {
            let mut w = Wrapped {
                kind,
                format_version: FORMAT_VERSION,
                estimator,
                log_calibration,
                content_hash: String::new(),
            };
            w.content_hash = w.hash();
            w
        }

        fn to_json(&self) -> String {
            serde_json::to_string(self).expect("an artifact always serialises")
        }
    }

    fn malformed(e: impl std::fmt::Display) -> ArtifactError {
        ArtifactError::Malformed(e.to_string())
    }

    /// Parse a wrapped artifact of `kind`, checking version and hash.
    fn unwrap<T: Serialize + for<'de> Deserialize<'de>>(
        value: Value,
    ) -> Result<Wrapped<T>, ArtifactError> {
        let version = value.get("format_version").and_then(Value::as_u64);
        if version != Some(u64::from(FORMAT_VERSION)) {
            return Err(ArtifactError::Version {
                expected: FORMAT_VERSION,
                got: version.map_or(0, |v| v.min(u64::from(u32::MAX)) as u32),
            });
        }
        let w: Wrapped<T> = serde_json::from_value(value).map_err(malformed)?;
        let computed = w.hash();
        if computed != w.content_hash {
            return Err(ArtifactError::HashMismatch {
                stored: w.content_hash,
                computed,
            });
        }
        if let Some(c) = &w.log_calibration
            && !(c.half_width.is_finite() && c.half_width >= 0.0 && c.level > 0.0 && c.level < 1.0)
        {
            return Err(ArtifactError::Inconsistent {
                field: "log_calibration",
                reason: format!(
                    "needs a finite half-width ≥ 0 and a level in (0, 1) (got ±{} at {})",
                    c.half_width, c.level
                ),
            });
        }
        Ok(w)
    }

    impl Artifact {
        /// Which method it holds.
        pub fn method(&self) -> Method {
            match self {
                Artifact::Pca(_) => Method::Pca,
                Artifact::ModelFit(..) => Method::ModelFit,
                Artifact::Plateau(..) => Method::Plateau,
            }
        }

        /// The PCA estimator it is, or the one the model fit starts from.
        pub fn pca(&self) -> Option<&Estimator> {
            match self {
                Artifact::Pca(e) => Some(e),
                Artifact::ModelFit(m, _) => Some(&m.inner),
                Artifact::Plateau(..) => None,
            }
        }

        /// Its interval calibrated on labelled logs, when it was.
        pub fn log_calibration(&self) -> Option<&LogCalibration> {
            match self {
                Artifact::Pca(e) => e.log_calibration.as_ref(),
                Artifact::ModelFit(_, c) | Artifact::Plateau(_, c) => c.as_ref(),
            }
        }

        /// The same artifact with a test-level interval calibrated on labelled logs.
        pub fn with_log_calibration(self, calibration: LogCalibration) -> Self {
            match self {
                Artifact::Pca(e) => Artifact::Pca(e.with_log_calibration(calibration)),
                Artifact::ModelFit(m, _) => Artifact::ModelFit(m, Some(calibration)),
                Artifact::Plateau(p, _) => Artifact::Plateau(p, Some(calibration)),
            }
        }

        /// The half-width of a test's interval it states before seeing a test (the calibrated
        /// one when calibrated; the widest of [`Self::stated_half_widths`]), target units: what
        /// lists show.
        pub fn stated_half_width(&self) -> f64 {
            self.stated_half_widths().1
        }

        /// The narrowest and the widest half-width of a test's interval it states before
        /// seeing a test, target units. They differ for a PCA estimator with local experts and
        /// no calibration on logs, whose interval is the blend of its experts' at the estimate
        /// (narrower for a tight pump than for a worn one); the thesis's interval that a test
        /// of nominal steps takes instead is its nominal branch's, stated there.
        pub fn stated_half_widths(&self) -> (f64, f64) {
            if let Some(c) = self.log_calibration() {
                return (c.half_width, c.half_width);
            }
            let one = |h: f64| (h, h);
            match self {
                Artifact::Pca(e) if !e.experts.is_empty() => e
                    .experts
                    .iter()
                    .map(|x| x.estimator.interval_half_width)
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), h| {
                        (lo.min(h), hi.max(h))
                    }),
                Artifact::Pca(e) => one(e.interval_half_width),
                Artifact::ModelFit(m, _) => one(m
                    .test_half_width
                    .map_or(m.inner.interval_half_width, |(h, _)| h)),
                Artifact::Plateau(p, _) => one(p.interval_half_width),
            }
        }

        /// Its test intervals by how far its type's fleet is from the model, when it has them
        /// (a PCA estimator only).
        pub fn spread_calibration(&self) -> Option<&SpreadCalibration> {
            match self {
                Artifact::Pca(e) => e.spread_calibration.as_ref(),
                _ => None,
            }
        }

        /// The same artifact with test intervals by its type's fleet; only a PCA estimator
        /// takes them (the fit's distance starts from its estimates).
        pub fn with_spread_calibration(
            self,
            calibration: SpreadCalibration,
        ) -> Result<Self, ArtifactError> {
            match self {
                Artifact::Pca(e) => {
                    let e = e.with_spread_calibration(calibration);
                    e.check()?;
                    Ok(Artifact::Pca(e))
                }
                other => Err(ArtifactError::Inconsistent {
                    field: "spread_calibration",
                    reason: format!(
                        "only a PCA estimator takes one, this is a {} artifact",
                        other.method().name()
                    ),
                }),
            }
        }

        /// A test's prior distance from its type's model, from its steps' `windows` (two model
        /// fits, about 0.1–0.3 s), when the artifact has a spread calibration and a step could
        /// be fitted.
        pub fn test_distance(&self, windows: &[StepWindow]) -> Option<f64> {
            let Artifact::Pca(e) = self else { return None };
            let c = e.spread_calibration.as_ref()?;
            let fit = c.fit_for(e).ok()?;
            c.test_distance(&fit, windows)
        }

        /// The interval of a test of `fleet`'s type: `None` without a spread calibration, for
        /// a fleet too small, and when calibrated on labelled logs (the type's own, which
        /// goes first).
        pub fn fleet_interval(&self, fleet: &FleetSpread) -> Option<FleetInterval> {
            if self.log_calibration().is_some() {
                return None;
            }
            self.spread_calibration()?.interval(fleet)
        }

        /// The model fit's spec as stored (without its run counters).
        fn model_fit_spec(m: &ModelFitEstimator) -> ModelFitSpec {
            ModelFitSpec {
                inner: m.inner.clone(),
                setup: m.setup.clone(),
                config: m.config.clone(),
                test_half_width: m.test_half_width,
            }
        }

        /// SHA-256 of its content (hex), as stored in the JSON.
        pub fn content_hash(&self) -> String {
            match self {
                Artifact::Pca(e) => e.content_hash.clone(),
                Artifact::ModelFit(m, c) => {
                    Wrapped::new(Method::ModelFit, Self::model_fit_spec(m), c.clone()).content_hash
                }
                Artifact::Plateau(p, c) => {
                    Wrapped::new(Method::Plateau, p.clone(), c.clone()).content_hash
                }
            }
        }

        /// Serialise as JSON (with `"kind"`).
        pub fn to_json(&self) -> String {
            match self {
                Artifact::Pca(e) => {
                    let mut object: Map<String, Value> =
                        match serde_json::to_value(e).expect("an estimator always serialises") {
                            Value::Object(o) => o,
                            _ => unreachable!("an estimator serialises as an object"),
                        };
                    object.insert("kind".into(), Value::String(Method::Pca.name().into()));
                    Value::Object(object).to_string()
                }
                Artifact::ModelFit(m, c) => {
                    Wrapped::new(Method::ModelFit, Self::model_fit_spec(m), c.clone()).to_json()
                }
                Artifact::Plateau(p, c) => {
                    Wrapped::new(Method::Plateau, p.clone(), c.clone()).to_json()
                }
            }
        }

        /// Load from JSON, checking kind, version, hash and consistency. JSON without `"kind"`
        /// is a PCA estimator's (as `Estimator::to_json` writes, and as every artifact was
        /// before kinds).
        pub fn from_json(text: &str) -> Result<Self, ArtifactError> {
            let mut value: Value = serde_json::from_str(text).map_err(malformed)?;
            let Some(object) = value.as_object_mut() else {
                return Err(malformed("expected a JSON object"));
            };
            let kind = match object.get("kind") {
                None => return Estimator::from_json(text).map(Artifact::Pca),
                Some(Value::String(k)) => {
                    k.parse::<Method>()
                        .map_err(|reason| ArtifactError::Inconsistent {
                            field: "kind",
                            reason,
                        })?
                }
                Some(other) => {
                    return Err(ArtifactError::Inconsistent {
                        field: "kind",
                        reason: format!("must be a string such as \"pca\" (got {other})"),
                    });
                }
            };
            match kind {
                Method::Pca => {
                    object.remove("kind");
                    Estimator::from_json(&value.to_string()).map(Artifact::Pca)
                }
                Method::ModelFit => {
                    let w: Wrapped<ModelFitSpec> = unwrap(value)?;
                    let spec = w.estimator;
                    spec.inner.verify()?;
                    let mut fit = ModelFitEstimator::new(spec.inner, spec.setup, spec.config)
                        .map_err(|e| ArtifactError::Inconsistent {
                            field: "estimator.config",
                            reason: e.to_string(),
                        })?;
                    if let Some((h, level)) = spec.test_half_width {
                        if !(h.is_finite() && h >= 0.0 && level > 0.0 && level < 1.0) {
                            return Err(ArtifactError::Inconsistent {
                                field: "estimator.test_half_width",
                                reason: format!(
                                    "needs a finite half-width ≥ 0 and a level in (0, 1) (got ±{h} at {level})"
                                ),
                            });
                        }
                        fit = fit.with_test_interval(h, level);
                    }
                    Ok(Artifact::ModelFit(Box::new(fit), w.log_calibration))
                }
                Method::Plateau => {
                    let w: Wrapped<PlateauEstimator> = unwrap(value)?;
                    w.estimator
                        .check()
                        .map_err(|reason| ArtifactError::Inconsistent {
                            field: "estimator",
                            reason,
                        })?;
                    Ok(Artifact::Plateau(w.estimator, w.log_calibration))
                }
            }
        }

        fn step_estimator(&self) -> &(dyn StepEstimator + Sync) {
            match self {
                Artifact::Pca(e) => e,
                Artifact::ModelFit(m, _) => m.as_ref(),
                Artifact::Plateau(p, _) => p,
            }
        }
    }

    impl From<Estimator> for Artifact {
        fn from(e: Estimator) -> Self {
            Artifact::Pca(e)
        }
    }

    impl StepEstimator for Artifact {
        fn grid(&self) -> Grid {
            self.step_estimator().grid()
        }
        fn signals(&self) -> &[Signal] {
            self.step_estimator().signals()
        }
        fn predict(&self, sample: &GridSample) -> Result<Prediction, PredictError> {
            self.step_estimator().predict(sample)
        }
        fn test_interval(&self, steps: &[Prediction], value: f64) -> (f64, f64, IntervalBasis) {
            match self {
                // The PCA estimator applies its own calibration.
                Artifact::ModelFit(_, Some(c)) | Artifact::Plateau(_, Some(c)) => {
                    (c.half_width, c.level, IntervalBasis::CalibratedOnLogs)
                }
                _ => self.step_estimator().test_interval(steps, value),
            }
        }
        fn target_range(&self) -> Option<(f64, f64)> {
            self.step_estimator().target_range()
        }
    }
}

#[cfg(all(test, feature = "solver"))]
mod tests {
    use super::*;
    use crate::estimator::model_fit::{ModelFitConfig, ModelFitEstimator};
    use crate::estimator::plateau::PlateauEstimator;
    use crate::estimator::small_for_tests as small;
    use crate::estimator::{ArtifactError, GridSample, LogCalibration, StepEstimator};

    #[test]
    fn method_names_parse_both_spellings() {
        for m in Method::ALL {
            assert_eq!(m.name().parse::<Method>(), Ok(m));
            assert_eq!(m.name().replace('_', "-").parse::<Method>(), Ok(m));
        }
        let err = "pls".parse::<Method>().unwrap_err();
        assert!(err.contains("`pls`") && err.contains("model-fit"), "{err}");
    }

    #[test]
    fn every_kind_round_trips_and_says_what_it_holds() {
        let (ds, est) = small();
        let sample = GridSample::from_dataset(&ds, 3);
        let fit = ModelFitEstimator::new(est.clone(), ds.config.clone(), ModelFitConfig::default())
            .unwrap()
            .with_test_interval(0.05, 0.9);
        let plateau = PlateauEstimator::calibrated(&ds.config.params, &ds, 0.9).unwrap();
        for artifact in [
            Artifact::Pca(est.clone()),
            Artifact::ModelFit(Box::new(fit), None),
            Artifact::Plateau(plateau, None),
        ] {
            let json = artifact.to_json();
            let kind = serde_json::from_str::<serde_json::Value>(&json).unwrap()["kind"].clone();
            assert_eq!(kind, artifact.method().name(), "{json:.200}");
            let back =
                Artifact::from_json(&json).unwrap_or_else(|e| panic!("{}: {e}", artifact.method()));
            assert_eq!(back.method(), artifact.method());
            assert_eq!(back.content_hash(), artifact.content_hash());
            assert_eq!(back.to_json(), json);
            if artifact.method() != Method::ModelFit {
                // (A fit is slow to run in a unit test; its predictions are model_fit's tests'.)
                assert_eq!(
                    StepEstimator::predict(&back, &sample).unwrap(),
                    StepEstimator::predict(&artifact, &sample).unwrap()
                );
            }
        }
        // A PCA artifact from before kinds is read as one, hash and all.
        let legacy = Artifact::from_json(&est.to_json()).unwrap();
        assert_eq!(legacy.method(), Method::Pca);
        assert_eq!(legacy.content_hash(), est.content_hash);
    }

    #[test]
    fn a_calibration_on_logs_is_the_test_interval_of_every_kind() {
        use crate::estimator::IntervalBasis;
        let (ds, est) = small();
        let plateau = PlateauEstimator::calibrated(&ds.config.params, &ds, 0.9).unwrap();
        let calibration = LogCalibration {
            half_width: 0.07,
            level: 0.9,
            logs: 20,
            bias: 0.0,
            rmse: 0.04,
            description: "20 rig logs".into(),
        };
        for artifact in [Artifact::Pca(est), Artifact::Plateau(plateau, None)] {
            let (_, _, basis) = artifact.test_interval(&[], 1.0);
            assert_eq!(basis, IntervalBasis::SimulatedOnly);
            let calibrated = artifact.with_log_calibration(calibration.clone());
            assert_eq!(
                calibrated.test_interval(&[], 1.0),
                (0.07, 0.9, IntervalBasis::CalibratedOnLogs)
            );
            assert_eq!(calibrated.stated_half_width(), 0.07);
            let back = Artifact::from_json(&calibrated.to_json()).unwrap();
            assert_eq!(back.log_calibration(), Some(&calibration));
        }
    }

    #[test]
    fn local_experts_state_the_range_their_interval_moves_in() {
        use crate::dataset::{DatasetConfig, generate};
        use crate::estimator::{LocalConfig, TrainConfig, train};
        let no = std::sync::atomic::AtomicBool::new(false);
        let config = DatasetConfig {
            samples: 150,
            ..DatasetConfig::default()
        };
        let ds = generate(&config, &|_| {}, &no).unwrap();
        let local = LocalConfig {
            experts: 3,
            half_width: 0.6,
            max_pcs: 8,
        };
        let config = TrainConfig {
            folds: 5,
            max_pcs: 8,
            local: Some(local),
            ..TrainConfig::default()
        };
        let artifact = Artifact::Pca(train(&ds, &config, &|_| {}, &no).unwrap());
        let (narrowest, widest) = artifact.stated_half_widths();
        assert!(narrowest < widest, "{narrowest} … {widest}");
        assert_eq!(artifact.stated_half_width(), widest);
        let centres: Vec<f64> = artifact
            .pca()
            .unwrap()
            .experts
            .iter()
            .map(|x| x.centre)
            .collect();
        let mut seen = Vec::new();
        for value in [0.0, 0.3, 0.7, 1.0, 1.4, 1.8, 2.0]
            .into_iter()
            .chain(centres)
        {
            let (h, _, _) = artifact.test_interval(&[], value);
            assert!((narrowest..=widest).contains(&h), "±{h} at {value}");
            seen.push(h);
        }
        // Both ends are what a test gets somewhere (at an expert's centre).
        assert!(
            seen.contains(&narrowest) && seen.contains(&widest),
            "{seen:?}"
        );
    }

    #[test]
    fn damaged_or_unknown_artifacts_are_refused_by_name() {
        let (ds, est) = small();
        let plateau = PlateauEstimator::calibrated(&ds.config.params, &ds, 0.9).unwrap();
        let json = Artifact::Plateau(plateau, None).to_json();
        let edited = json.replacen("\"interval_level\":0.9", "\"interval_level\":0.5", 1);
        assert_ne!(edited, json);
        assert!(matches!(
            Artifact::from_json(&edited),
            Err(ArtifactError::HashMismatch { .. })
        ));
        let unknown = json.replacen("\"kind\":\"plateau\"", "\"kind\":\"neural\"", 1);
        let err = Artifact::from_json(&unknown).unwrap_err().to_string();
        assert!(err.contains("`kind`") && err.contains("neural"), "{err}");
        let pca = Artifact::Pca(est).to_json();
        let bad = pca.replacen("\"kind\":\"pca\"", "\"kind\":7", 1);
        let err = Artifact::from_json(&bad).unwrap_err().to_string();
        assert!(err.contains("`kind`") && err.contains("string"), "{err}");
    }
}
