//! What a test log says about its pump (thesis Ch. 5, Fig. 5.4): filter the log, find its pump
//! frequencies and spectra, detect and cut its load steps ([`analyse`]); then estimate the
//! leakage from every usable step and combine them into the test's result, with the case-drain
//! flow and the service-limit class ([`assess`]).

use crate::estimator::{FleetInterval, PredictError, Prediction, StepEstimator};
/// The estimator's types a test's analysis and verdict are made of (defined with the
/// estimator, which reads the windows and states the basis).
pub use crate::estimator::{IntervalBasis, StepWindow};
use crate::grid::{Alignment, Grid, Signal};
use crate::log::{Channel, Log};
use crate::oil::{MAX_TEMPERATURE_K, MIN_TEMPERATURE_K, Oil, viscosity_ratio};
use crate::params::{PumpParams, R_SLOPE_MEDIAN_M3_S_PA};
use crate::signal::{
    PumpFrequencies, SignalError, Spectrum, butterworth_lowpass, filtfilt, refine_line_hz,
    welch_spectrum,
};
use crate::steps::{DetectedStep, Sampled, StepDetectionConfig, detect_steps};
use serde::{Deserialize, Serialize};

/// The low-pass cutoff.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "rule", rename_all = "snake_case")]
pub enum Cutoff {
    /// A fraction of the piston frequency (thesis 5.2: 0.9, just below the pumping ripple).
    PistonFraction {
        /// Fraction, –.
        fraction: f64,
    },
    /// A fixed frequency, Hz.
    Fixed {
        /// Hz.
        hz: f64,
    },
    /// No filtering.
    Unfiltered,
}

/// The zero-phase Butterworth low-pass applied to every channel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FilterConfig {
    /// Butterworth order (each pass; forward-backward doubles it).
    pub order: usize,
    /// Where the −3 dB point of one pass sits.
    pub cutoff: Cutoff,
}

impl Default for FilterConfig {
    fn default() -> Self {
        Self {
            order: 4,
            cutoff: Cutoff::PistonFraction { fraction: 0.9 },
        }
    }
}

/// How a log is analysed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AnalysisConfig {
    /// The low-pass filter.
    pub filter: FilterConfig,
    /// Step detection and judgement.
    pub detection: StepDetectionConfig,
    /// Shaft speed, rev/min, when known (else the log's speed channel, else the spectrum).
    pub speed_rpm: Option<f64>,
    /// Largest number of points per returned spectrum (peaks are kept).
    pub spectrum_points: usize,
    /// Whether the swash windows are scaled to the type's nominal speed: a pump turning at n
    /// delivers f_gain·(n/n₀)·φ, so its φ reads as φ·n/n₀ on the type's model (the speed is the
    /// one found: given, the speed channel, or the refined ripple line when it lies within
    /// [`MAX_SPECTRAL_SPEED_DEVIATION`] of nominal; else 1).
    pub flow_gain_follows_speed: bool,
}

impl Default for AnalysisConfig {
    fn default() -> Self {
        Self {
            filter: FilterConfig::default(),
            detection: StepDetectionConfig::default(),
            speed_rpm: None,
            spectrum_points: 2048,
            flow_gain_follows_speed: true,
        }
    }
}

/// Spectra of one channel, in its SI unit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChannelSpectra {
    /// Which channel.
    pub channel: Channel,
    /// Unit of the amplitudes (the channel's SI unit).
    pub unit: String,
    /// Of the raw signal.
    pub raw: Spectrum,
    /// Of the filtered signal.
    pub filtered: Spectrum,
    /// The strongest lines of the raw signal above 5 Hz (amplitudes in `unit`).
    pub peaks: Vec<crate::signal::Peak>,
}

/// Frequencies to mark on the spectra, Hz.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Markers {
    /// Shaft frequency, Hz.
    pub shaft_hz: f64,
    /// Piston frequency, Hz.
    pub piston_hz: f64,
    /// Filter cutoff, Hz (None: unfiltered).
    pub cutoff_hz: Option<f64>,
}

/// A log, analysed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogAnalysis {
    /// The file name.
    pub source: String,
    /// Hz.
    pub sample_rate_hz: f64,
    /// s.
    pub duration_s: f64,
    /// Pump frequencies and how they were found.
    pub frequencies: PumpFrequencies,
    /// Frequencies to mark on the spectra.
    pub markers: Markers,
    /// Spectra of P_s, P_cp, φ (those present).
    pub spectra: Vec<ChannelSpectra>,
    /// Every step found, usable or not.
    pub steps: Vec<DetectedStep>,
    /// The usable steps cut onto the grid.
    pub windows: Vec<StepWindow>,
    /// The grid the windows are on.
    pub grid: Grid,
    /// How the steps were found and judged.
    #[serde(default)]
    pub detection: StepDetectionConfig,
    /// The oil's mean temperature over the log, K, when it has a temperature channel.
    #[serde(default)]
    pub oil_temperature_k: Option<f64>,
    /// The shaft speed used, and the factor the swash windows were scaled by to the type's
    /// nominal speed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<SpeedUsed>,
}

/// The shaft speed an analysis used.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpeedUsed {
    /// Shaft speed, rev/min.
    pub rpm: f64,
    /// Where it came from.
    pub source: crate::signal::FrequencySource,
    /// The factor n/n₀ the swash windows were multiplied by (1: not scaled), –.
    pub flow_gain_factor: f64,
}

impl LogAnalysis {
    /// Number of usable steps.
    pub fn usable_steps(&self) -> usize {
        self.windows.len()
    }
}

/// A log cannot be analysed or assessed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum AssessmentError {
    /// The pump pressure is needed to find the steps.
    #[error("{file}: no pump-pressure channel (P_s): steps cannot be found")]
    NoPumpPressure { file: String },
    /// The filter cannot be built at this sample rate.
    #[error(
        "{file}: the {cutoff_hz:.0} Hz low-pass needs a sample rate above {needed_hz:.0} Hz (the log has {rate_hz:.1} Hz)"
    )]
    SampleRateTooLow {
        file: String,
        cutoff_hz: f64,
        needed_hz: f64,
        rate_hz: f64,
    },
    /// Filtering failed.
    #[error("{file}: {error}")]
    Signal { file: String, error: SignalError },
    /// The estimator places its windows by the step instant, which a log does not record.
    #[error(
        "the estimator was trained on windows aligned at the valve's switching instant, which a log does not record: retrain it with the onset rule (grid alignment `onset`)"
    )]
    StepTimeAlignedEstimator,
    /// The estimator needs a channel the log lacks.
    #[error("{file}: the estimator uses {} but the log has no such channel", .signal.name())]
    MissingSignal { file: String, signal: Signal },
    /// No step at all: P_s never rose by the detection's minimum step.
    #[error(
        "{file}: no load step found: P_s never rose by at least {min_step_mpa} MPa and held for the detection's quiet time"
    )]
    NoStep { file: String, min_step_mpa: f64 },
    /// The log's oil temperature is no temperature oil is used at.
    #[error(
        "{file}: the oil temperature channel averages {temperature_c:.1} °C, outside the −100 to 300 °C the viscosity formula holds for (check the channel and its unit)"
    )]
    OilTemperature { file: String, temperature_c: f64 },
    /// No step could be used.
    #[error("{file}: none of the {found} steps found is usable{}", reasons_suffix(.reasons))]
    NoUsableStep {
        file: String,
        found: usize,
        reasons: Vec<String>,
    },
    /// The shaft speed is not a positive finite number.
    #[error("{file}: the shaft speed from {from} is {rpm} rev/min; expected a positive speed")]
    BadSpeed {
        file: String,
        from: &'static str,
        rpm: f64,
    },
    /// The service limit is not usable.
    #[error("service limit field `{field}` {reason}")]
    BadLimit { field: &'static str, reason: String },
    /// A window did not fit the estimator.
    #[error("{file}: step {step}: {error}")]
    Predict {
        file: String,
        step: usize,
        error: PredictError,
    },
}

fn reasons_suffix(reasons: &[String]) -> String {
    if reasons.is_empty() {
        String::new()
    } else {
        format!(": {}", reasons.join("; "))
    }
}

/// Largest relative deviation from the type's nominal speed of a speed read off the spectrum
/// that the swash windows are scaled by (10 %).
pub const MAX_SPECTRAL_SPEED_DEVIATION: f64 = 0.1;

/// Filter, spectra, steps and windows of a read log. `params` gives the nominal pump (pistons,
/// speed, full-stroke angle); `grid` the estimator's window.
pub fn analyse(
    log: &Log,
    params: &PumpParams,
    grid: &Grid,
    config: &AnalysisConfig,
) -> Result<LogAnalysis, AssessmentError> {
    let file = log.source.clone();
    let fs = log.sample_rate_hz;
    if log.get(Channel::Ps).is_none() {
        return Err(AssessmentError::NoPumpPressure { file });
    }

    // Raw spectra first: the piston line may be needed for the cutoff.
    let segment = (fs.max(64.0) as usize).next_power_of_two().min(1 << 16);
    let present: Vec<(Channel, &[f64])> = [Channel::Ps, Channel::Pcp, Channel::Phi]
        .into_iter()
        .filter_map(|c| log.get(c).map(|v| (c, v)))
        .collect();
    let raw_spectra: Vec<Spectrum> = present
        .iter()
        .map(|(_, v)| welch_spectrum(v, fs, segment))
        .collect();

    let given_speed = config
        .speed_rpm
        .map(|rpm| ("the analysis options", rpm))
        .or_else(|| {
            let median_rev_s = log.get(Channel::Speed).and_then(median)?;
            Some(("the log's speed channel (median)", median_rev_s * 60.0))
        });
    let frequencies = if let Some((from, rpm)) = given_speed {
        if !(rpm.is_finite() && rpm > 0.0) {
            return Err(AssessmentError::BadSpeed { file, from, rpm });
        }
        PumpFrequencies::from_speed_rpm(rpm, params.n_pistons)
    } else {
        let band = (60.0, (0.45 * fs).min(2000.0));
        match PumpFrequencies::from_spectrum(&raw_spectra[0], params.n_pistons, band, 10.0) {
            // The spectrum's bins are fs/segment wide (0.6–1 Hz, 0.2–0.4 % of the piston
            // line): the line refined over the whole record gives the speed to ~0.01 %.
            Some(f) => {
                let bin = fs / segment as f64;
                let ps = present[0].1;
                let piston_hz = refine_line_hz(ps, fs, f.piston_hz, bin).unwrap_or(f.piston_hz);
                PumpFrequencies {
                    shaft_hz: piston_hz / f64::from(params.n_pistons),
                    piston_hz,
                    ..f
                }
            }
            None => PumpFrequencies {
                source: crate::signal::FrequencySource::Nominal,
                ..PumpFrequencies::from_speed_rpm(params.shaft_speed_rpm, params.n_pistons)
            },
        }
    };
    let speed_rpm = frequencies.shaft_hz * 60.0;
    // A line of the spectrum far from the type's speed is more likely the steps' own spectrum
    // than the pump's (a log without ripple); only a stated speed is believed that far off.
    let ratio = speed_rpm / params.shaft_speed_rpm;
    let flow_gain_factor = match frequencies.source {
        _ if !config.flow_gain_follows_speed => 1.0,
        crate::signal::FrequencySource::Speed => ratio,
        crate::signal::FrequencySource::Spectrum
            if (ratio - 1.0).abs() <= MAX_SPECTRAL_SPEED_DEVIATION =>
        {
            ratio
        }
        _ => 1.0,
    };
    let cutoff_hz = match config.filter.cutoff {
        Cutoff::PistonFraction { fraction } => Some(fraction * frequencies.piston_hz),
        Cutoff::Fixed { hz } => Some(hz),
        Cutoff::Unfiltered => None,
    };
    let sos = match cutoff_hz {
        Some(fc) => {
            if !(fc < 0.5 * fs) {
                return Err(AssessmentError::SampleRateTooLow {
                    file,
                    cutoff_hz: fc,
                    needed_hz: 2.0 * fc,
                    rate_hz: fs,
                });
            }
            Some(
                butterworth_lowpass(config.filter.order, fc, fs).map_err(|error| {
                    AssessmentError::Signal {
                        file: file.clone(),
                        error,
                    }
                })?,
            )
        }
        None => None,
    };
    let filter = |v: &[f64]| -> Result<Vec<f64>, AssessmentError> {
        match &sos {
            Some(sos) => filtfilt(sos, v).map_err(|error| AssessmentError::Signal {
                file: file.clone(),
                error,
            }),
            None => Ok(v.to_vec()),
        }
    };
    let filtered: Vec<(Channel, Vec<f64>)> = present
        .iter()
        .map(|&(c, v)| filter(v).map(|f| (c, f)))
        .collect::<Result<_, _>>()?;
    let spectra = present
        .iter()
        .zip(&filtered)
        .zip(raw_spectra)
        .map(|(((c, _), (_, f)), raw)| ChannelSpectra {
            channel: *c,
            unit: c.si_unit().to_owned(),
            peaks: raw.peaks(5.0, 5),
            filtered: welch_spectrum(f, fs, segment).decimated(config.spectrum_points),
            raw: raw.decimated(config.spectrum_points),
        })
        .collect();

    let sampled = |c: Channel| {
        filtered
            .iter()
            .find(|(k, _)| *k == c)
            .map(|(_, v)| Sampled {
                values: v,
                start_s: log.start_time_s,
                rate_hz: fs,
            })
    };
    let ps = sampled(Channel::Ps).expect("P_s is present");
    let steps = detect_steps(
        ps,
        sampled(Channel::Phi),
        params.swash_angle_rad(0.0),
        grid,
        &config.detection,
    );
    let windows = steps
        .iter()
        .filter(|s| s.is_usable())
        .map(|s| StepWindow {
            step: s.number,
            sample: crate::estimator::GridSample {
                grid: *grid,
                ps_pa: Some(ps.on_grid(s.window_start_s, grid)),
                pcp_pa: sampled(Channel::Pcp).map(|v| v.on_grid(s.window_start_s, grid)),
                phi_rad: sampled(Channel::Phi).map(|v| {
                    let mut phi = v.on_grid(s.window_start_s, grid);
                    phi.iter_mut().for_each(|x| *x *= flow_gain_factor);
                    phi
                }),
            },
        })
        .collect();
    Ok(LogAnalysis {
        source: log.source.clone(),
        sample_rate_hz: fs,
        duration_s: log.duration_s(),
        frequencies,
        markers: Markers {
            shaft_hz: frequencies.shaft_hz,
            piston_hz: frequencies.piston_hz,
            cutoff_hz,
        },
        spectra,
        steps,
        windows,
        grid: *grid,
        detection: config.detection,
        oil_temperature_k: log
            .get(Channel::Temperature)
            .filter(|t| !t.is_empty())
            .map(|t| t.iter().sum::<f64>() / t.len() as f64),
        speed: Some(SpeedUsed {
            rpm: speed_rpm,
            source: frequencies.source,
            flow_gain_factor,
        }),
    })
}

fn median(v: &[f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// Where a pump stands against its service limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ServiceClass {
    /// Clearly below the limit.
    Below,
    /// Within the band around the limit.
    At,
    /// Clearly beyond it: replace or overhaul.
    Beyond,
}

impl ServiceClass {
    /// Words for a person.
    pub fn label(self) -> &'static str {
        match self {
            Self::Below => "below service limit",
            Self::At => "at service limit",
            Self::Beyond => "beyond service limit",
        }
    }
}

/// The service limit: a case-drain flow at a reference pressure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ServiceLimit {
    /// Pump pressure at which the limit is stated, Pa (2800 psi, the top level of the
    /// Appendix C.1 leakage test).
    pub reference_pressure_pa: f64,
    /// Largest acceptable case-drain flow at that pressure, m³/s (10.44 L/min: pump 167 of
    /// Table C.1, classified "at service limit", with the median intercept).
    pub case_drain_limit_m3_s: f64,
    /// Relative half-width of the "at" band, – (±10 %).
    pub band: f64,
}

impl Default for ServiceLimit {
    fn default() -> Self {
        let reference_pressure_pa = 2800.0 * crate::log::PSI_PA;
        Self {
            reference_pressure_pa,
            case_drain_limit_m3_s: 8.75e-12 * reference_pressure_pa + 5.06e-6,
            band: 0.1,
        }
    }
}

impl ServiceLimit {
    /// Check the limit: a positive finite pressure and flow, a band in [0, 1).
    pub fn validate(&self) -> Result<(), AssessmentError> {
        let bad = |field, reason: String| Err(AssessmentError::BadLimit { field, reason });
        if !(self.reference_pressure_pa.is_finite() && self.reference_pressure_pa > 0.0) {
            return bad(
                "reference_pressure_pa",
                format!(
                    "must be a positive pressure (got {} Pa)",
                    self.reference_pressure_pa
                ),
            );
        }
        if !(self.case_drain_limit_m3_s.is_finite() && self.case_drain_limit_m3_s > 0.0) {
            return bad(
                "case_drain_limit_m3_s",
                format!(
                    "must be a positive flow (got {} m³/s)",
                    self.case_drain_limit_m3_s
                ),
            );
        }
        if !(self.band >= 0.0 && self.band < 1.0) {
            return bad("band", format!("must lie in [0, 1) (got {})", self.band));
        }
        Ok(())
    }

    /// The class an interval decides, given the classes of its two ends: the one class when
    /// both ends are in it, else none (the test is inconclusive).
    pub fn decides(&self, lower: ServiceClass, upper: ServiceClass) -> Option<ServiceClass> {
        (lower == upper).then_some(lower)
    }

    /// The class of a case-drain flow at the reference pressure (a NaN flow — which [`assess`]
    /// never passes — is classed beyond, the conservative side).
    pub fn classify(&self, case_drain_m3_s: f64) -> ServiceClass {
        if case_drain_m3_s < self.case_drain_limit_m3_s * (1.0 - self.band) {
            ServiceClass::Below
        } else if case_drain_m3_s <= self.case_drain_limit_m3_s * (1.0 + self.band) {
            ServiceClass::At
        } else {
            ServiceClass::Beyond
        }
    }
}

/// The estimate from one step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepEstimate {
    /// The step's number in the log.
    pub step: usize,
    /// Its onset, s.
    pub onset_s: f64,
    /// The leakage factor Y_rslope with its interval.
    pub prediction: Prediction,
}

/// Something about a result its reader must know: the number is there, but not to be taken as
/// it stands.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum AssessmentWarning {
    /// The leakage factor lies outside those the estimator was trained on: it extrapolates.
    OutsideTraining {
        /// The estimate, –.
        value: f64,
        /// The training set's smallest and largest factor, –.
        min: f64,
        /// See `min`.
        max: f64,
    },
    /// The leakage factor is not positive: no pump leaks negatively, so the log does not look
    /// like the model (check the channels, their units and the test procedure).
    NonPositiveLeakage {
        /// The estimate, –.
        value: f64,
    },
    /// The pump type's oil is known but the log has no oil temperature: the result is as
    /// measured, not normalised, and not comparable with tests at other temperatures.
    NoOilTemperature {
        /// The type's reference temperature, K.
        reference_temperature_k: f64,
    },
    /// The interval spans more than one service class: the test does not decide the pump's
    /// class (the estimate's own class is no finding).
    Inconclusive {
        /// The class at the interval's lower end.
        lower: ServiceClass,
        /// The class at its upper end.
        upper: ServiceClass,
        /// The interval's coverage, 0–1.
        level: f64,
    },
}

impl std::fmt::Display for AssessmentWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Self::OutsideTraining { value, min, max } => write!(
                f,
                "the leakage factor {value:.3} lies outside the {min:.2}–{max:.2} the estimator \
                 was trained on: it is an extrapolation"
            ),
            Self::NonPositiveLeakage { value } => write!(
                f,
                "the leakage factor {value:.3} is not positive, which no pump can be: the log \
                 does not look like the model (check its channels, units and test procedure)"
            ),
            Self::NoOilTemperature {
                reference_temperature_k,
            } => write!(
                f,
                "the log has no oil temperature, so the leakage is as measured and not \
                 normalised to {:.0} °C: leakage rises as the oil warms, and tests at other \
                 temperatures are not comparable with it",
                reference_temperature_k - 273.15
            ),
            Self::Inconclusive {
                lower,
                upper,
                level,
            } => write!(
                f,
                "inconclusive: the {:.0} % interval runs from {} to {}, so this test does not \
                 decide the pump's class",
                level * 100.0,
                lower.label(),
                upper.label()
            ),
        }
    }
}

/// The warnings for a test's leakage factor, given the estimator's training range.
fn warnings(factor: f64, target_range: Option<(f64, f64)>) -> Vec<AssessmentWarning> {
    let mut warnings = Vec::new();
    if factor <= 0.0 {
        warnings.push(AssessmentWarning::NonPositiveLeakage { value: factor });
    }
    if let Some((min, max)) = target_range
        && !(min..=max).contains(&factor)
    {
        warnings.push(AssessmentWarning::OutsideTraining {
            value: factor,
            min,
            max,
        });
    }
    warnings
}

/// A pump type's oil and the temperature its leakage is stated at: laminar leakage scales with
/// 1/ν, so a test's leakage is normalised to `reference_temperature_k` before it is classed and
/// trended (`docs/oil.md`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OilReference {
    /// The oil.
    pub oil: Oil,
    /// Reference temperature, K.
    pub reference_temperature_k: f64,
}

/// A test's leakage at the reference temperature.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NormalisedLeakage {
    /// The oil's mean temperature during the test, K.
    pub temperature_k: f64,
    /// The temperature normalised to, K.
    pub reference_temperature_k: f64,
    /// ν(T)/ν(T_ref): what the measured leakage factor and R_slope were multiplied by, –.
    pub viscosity_ratio: f64,
    /// The leakage factor at the reference temperature, –.
    pub leakage_factor: f64,
    /// Its interval, –.
    pub lower: f64,
    /// See `lower`.
    pub upper: f64,
    /// R_slope at the reference temperature, m³/(s·Pa).
    pub r_slope_m3_s_pa: f64,
    /// Case-drain flow at the service limit's reference pressure and the reference
    /// temperature, m³/s: what the class is judged on.
    pub case_drain_at_reference_m3_s: f64,
}

/// The test's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Assessment {
    /// The file name.
    pub source: String,
    /// One estimate per usable step.
    pub steps: Vec<StepEstimate>,
    /// Steps found in all (usable or not).
    pub steps_found: usize,
    /// The test's leakage factor: the median over the steps, –.
    pub leakage_factor: f64,
    /// Standard deviation of the per-step estimates, – (0 for one step).
    pub spread: f64,
    /// Prediction interval of the leakage factor: the median ± the estimator's test-level
    /// half-width (its log calibration, else its per-sample CV half-width), –.
    pub lower: f64,
    /// Upper end, –.
    pub upper: f64,
    /// Nominal coverage of the interval.
    pub level: f64,
    /// What the interval's width rests on.
    pub interval_basis: IntervalBasis,
    /// R_slope = factor × 5.965e-12, m³/(s·Pa).
    pub r_slope_m3_s_pa: f64,
    /// Its interval, m³/(s·Pa).
    pub r_slope_interval_m3_s_pa: (f64, f64),
    /// The pump pressure after the rising steps (median), Pa.
    pub operating_pressure_pa: f64,
    /// Case-drain flow `R_slope·P + y_int` at the operating pressure, m³/s.
    pub case_drain_at_operating_m3_s: f64,
    /// Case-drain flow at the service limit's reference pressure, m³/s.
    pub case_drain_at_reference_m3_s: f64,
    /// The limit used.
    pub limit: ServiceLimit,
    /// The class of the estimate.
    pub class: ServiceClass,
    /// Whether the interval decides the class: false when its two ends fall in different
    /// classes. The test is then inconclusive — `class` is only the estimate's, not a finding
    /// (the warning [`AssessmentWarning::Inconclusive`] says which classes the interval spans).
    #[serde(default = "decided")]
    pub class_decided: bool,
    /// What to know before acting on the numbers (empty for a result inside the training set).
    #[serde(default)]
    pub warnings: Vec<AssessmentWarning>,
    /// The leakage normalised to the oil's reference temperature, when the pump type's oil and
    /// the test's temperature are known; the class is then judged on it, and the values above
    /// are as measured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normalised: Option<NormalisedLeakage>,
    /// The fleet the interval was read at, when its basis is
    /// [`IntervalBasis::FleetSpread`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fleet_interval: Option<FleetInterval>,
    /// This test's prior distance from its type's model, when the estimator measures it
    /// ([`crate::estimator::SpreadCalibration::test_distance`]): what the type's fleet median
    /// is made of, –.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spread_distance: Option<f64>,
    /// The shaft speed the analysis used (in the flow gain and the step windows), when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<SpeedUsed>,
}

fn decided() -> bool {
    true
}

/// Estimate the leakage from every usable step of an analysed log and combine them.
/// `params.y_int_m3_s` is the leakage intercept used for the case-drain flows.
pub fn assess(
    estimator: &dyn StepEstimator,
    analysis: &LogAnalysis,
    params: &PumpParams,
    limit: &ServiceLimit,
) -> Result<Assessment, AssessmentError> {
    assess_with_oil(estimator, analysis, params, limit, None)
}

/// [`assess`], with the pump type's oil: when the log has an oil temperature the leakage is
/// also given at the oil's reference temperature, and classed there.
pub fn assess_with_oil(
    estimator: &dyn StepEstimator,
    analysis: &LogAnalysis,
    params: &PumpParams,
    limit: &ServiceLimit,
    oil: Option<&OilReference>,
) -> Result<Assessment, AssessmentError> {
    assess_in_fleet(estimator, analysis, params, limit, oil, None)
}

/// [`assess_with_oil`], the test's interval taken from its type's fleet when `fleet` is given
/// (the caller reads it off the estimator's [`crate::estimator::SpreadCalibration`]; the
/// estimator's own interval otherwise).
pub fn assess_in_fleet(
    estimator: &dyn StepEstimator,
    analysis: &LogAnalysis,
    params: &PumpParams,
    limit: &ServiceLimit,
    oil: Option<&OilReference>,
    fleet: Option<&FleetInterval>,
) -> Result<Assessment, AssessmentError> {
    let file = analysis.source.clone();
    limit.validate()?;
    if estimator.grid().alignment == Alignment::StepTime {
        return Err(AssessmentError::StepTimeAlignedEstimator);
    }
    if analysis.steps.is_empty() {
        return Err(AssessmentError::NoStep {
            file,
            min_step_mpa: analysis.detection.min_step_pa / 1e6,
        });
    }
    if let Some(first) = analysis.windows.first() {
        for &s in estimator.signals() {
            if first.sample.get(s).is_none() {
                return Err(AssessmentError::MissingSignal { file, signal: s });
            }
        }
    }
    if analysis.windows.is_empty() {
        return Err(AssessmentError::NoUsableStep {
            file,
            found: analysis.steps.len(),
            reasons: analysis
                .steps
                .iter()
                .filter_map(|s| {
                    s.rejection
                        .map(|r| format!("step {} at {:.3} s: {r}", s.number, s.onset_s))
                })
                .collect(),
        });
    }
    let mut steps = Vec::with_capacity(analysis.windows.len());
    for w in &analysis.windows {
        let prediction =
            estimator
                .predict(&w.sample)
                .map_err(|error| AssessmentError::Predict {
                    file: file.clone(),
                    step: w.step,
                    error,
                })?;
        let onset_s = analysis
            .steps
            .iter()
            .find(|s| s.number == w.step)
            .map_or(f64::NAN, |s| s.onset_s);
        steps.push(StepEstimate {
            step: w.step,
            onset_s,
            prediction,
        });
    }
    let values: Vec<f64> = steps.iter().map(|s| s.prediction.value).collect();
    let factor = median(&values).expect("at least one step");
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let spread = if values.len() > 1 {
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    let predictions: Vec<Prediction> = steps.iter().map(|s| s.prediction).collect();
    let (half, level, interval_basis) = match fleet {
        Some(f) => (f.half_width, f.level, IntervalBasis::FleetSpread),
        None => estimator.test_interval(&predictions, factor),
    };
    let (lower, upper) = (factor - half, factor + half);
    let r_slope = factor * R_SLOPE_MEDIAN_M3_S_PA;
    let operating_pressure_pa = median(
        &analysis
            .steps
            .iter()
            .filter(|s| s.is_usable())
            .map(|s| s.levels.after_pa)
            .collect::<Vec<_>>(),
    )
    .unwrap_or(f64::NAN);
    let flow = |p: f64| r_slope * p + params.y_int_m3_s;
    let at_reference = flow(limit.reference_pressure_pa);
    let mut warnings = warnings(factor, estimator.target_range());
    let normalised = match (oil, analysis.oil_temperature_k) {
        (None, _) => None,
        (Some(o), None) => {
            warnings.push(AssessmentWarning::NoOilTemperature {
                reference_temperature_k: o.reference_temperature_k,
            });
            None
        }
        (Some(o), Some(t)) => {
            let ratio = viscosity_ratio(&o.oil, t, o.reference_temperature_k);
            if !((MIN_TEMPERATURE_K..=MAX_TEMPERATURE_K).contains(&t) && ratio.is_finite()) {
                return Err(AssessmentError::OilTemperature {
                    file,
                    temperature_c: t - 273.15,
                });
            }
            let r = r_slope * ratio;
            Some(NormalisedLeakage {
                temperature_k: t,
                reference_temperature_k: o.reference_temperature_k,
                viscosity_ratio: ratio,
                leakage_factor: factor * ratio,
                lower: lower * ratio,
                upper: upper * ratio,
                r_slope_m3_s_pa: r,
                case_drain_at_reference_m3_s: r * limit.reference_pressure_pa + params.y_int_m3_s,
            })
        }
    };
    let classed_flow = normalised.map_or(at_reference, |n| n.case_drain_at_reference_m3_s);
    // The class the interval's two ends give (on the normalised leakage when there is one).
    let ratio = normalised.map_or(1.0, |n| n.viscosity_ratio);
    let class_at = |y: f64| {
        limit.classify(
            y * ratio * R_SLOPE_MEDIAN_M3_S_PA * limit.reference_pressure_pa + params.y_int_m3_s,
        )
    };
    let (class_lower, class_upper) = (class_at(lower), class_at(upper));
    let class_decided = limit.decides(class_lower, class_upper).is_some();
    if !class_decided {
        warnings.push(AssessmentWarning::Inconclusive {
            lower: class_lower,
            upper: class_upper,
            level,
        });
    }
    Ok(Assessment {
        source: file,
        steps_found: analysis.steps.len(),
        steps,
        leakage_factor: factor,
        spread,
        lower,
        upper,
        level,
        interval_basis,
        r_slope_m3_s_pa: r_slope,
        r_slope_interval_m3_s_pa: (
            lower * R_SLOPE_MEDIAN_M3_S_PA,
            upper * R_SLOPE_MEDIAN_M3_S_PA,
        ),
        operating_pressure_pa,
        case_drain_at_operating_m3_s: flow(operating_pressure_pa),
        case_drain_at_reference_m3_s: at_reference,
        limit: *limit,
        class: limit.classify(classed_flow),
        class_decided,
        warnings,
        normalised,
        fleet_interval: fleet.copied(),
        spread_distance: None,
        speed: analysis.speed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extrapolated_and_negative_factors_are_flagged() {
        let range = Some((0.01, 1.99));
        assert!(warnings(1.2, range).is_empty());
        assert!(warnings(1.2, None).is_empty());
        assert_eq!(
            warnings(11.7, range),
            [AssessmentWarning::OutsideTraining {
                value: 11.7,
                min: 0.01,
                max: 1.99
            }]
        );
        let negative = warnings(-0.07, range);
        assert_eq!(negative.len(), 2);
        assert_eq!(
            negative[0].to_string(),
            "the leakage factor -0.070 is not positive, which no pump can be: the log does not \
             look like the model (check its channels, units and test procedure)"
        );
        assert_eq!(
            negative[1].to_string(),
            "the leakage factor -0.070 lies outside the 0.01–1.99 the estimator was trained on: \
             it is an extrapolation"
        );
    }

    #[test]
    fn a_speed_that_is_not_positive_is_an_error_naming_where_it_came_from() {
        let mut text = String::from("t [s],Ps [MPa],Pcp [MPa],Swash [deg],Speed [rpm]\n");
        for i in 0..1000 {
            text.push_str(&format!("{:.3},10,6,9,0\n", f64::from(i) / 1000.0));
        }
        let log =
            crate::log::read_log("stopped.csv", text.as_bytes(), &Default::default()).unwrap();
        let params = PumpParams::default();
        let err = analyse(&log, &params, &Grid::default(), &AnalysisConfig::default()).unwrap_err();
        assert_eq!(
            err.to_string(),
            "stopped.csv: the shaft speed from the log's speed channel (median) is 0 rev/min; expected a positive speed"
        );
        let config = AnalysisConfig {
            speed_rpm: Some(f64::NAN),
            ..Default::default()
        };
        let err = analyse(&log, &params, &Grid::default(), &config).unwrap_err();
        assert!(
            matches!(
                err,
                AssessmentError::BadSpeed {
                    from: "the analysis options",
                    ..
                }
            ),
            "{err}"
        );
    }

    #[test]
    fn an_interval_across_a_class_boundary_decides_no_class() {
        let limit = ServiceLimit::default();
        let params = PumpParams::default();
        let flow =
            |y: f64| y * R_SLOPE_MEDIAN_M3_S_PA * limit.reference_pressure_pa + params.y_int_m3_s;
        let class = |y: f64| limit.classify(flow(y));
        // A pressures-only ±1.5 band spans every class; a ±0.05 one at 0.4 stays below.
        assert_eq!(class(0.1), ServiceClass::Below);
        assert_eq!(class(2.9), ServiceClass::Beyond);
        assert_eq!(limit.decides(class(0.1), class(2.9)), None);
        assert_eq!(
            limit.decides(class(0.35), class(0.45)),
            Some(ServiceClass::Below)
        );
        let w = AssessmentWarning::Inconclusive {
            lower: ServiceClass::Below,
            upper: ServiceClass::Beyond,
            level: 0.9,
        };
        assert_eq!(
            w.to_string(),
            "inconclusive: the 90 % interval runs from below service limit to beyond service limit, so this test does not decide the pump's class"
        );
    }

    #[test]
    fn a_service_limit_must_be_positive_and_finite() {
        ServiceLimit::default().validate().unwrap();
        let cases = [
            (
                "reference_pressure_pa",
                ServiceLimit {
                    reference_pressure_pa: f64::NAN,
                    ..Default::default()
                },
            ),
            (
                "case_drain_limit_m3_s",
                ServiceLimit {
                    case_drain_limit_m3_s: 0.0,
                    ..Default::default()
                },
            ),
            (
                "case_drain_limit_m3_s",
                ServiceLimit {
                    case_drain_limit_m3_s: -5.0,
                    ..Default::default()
                },
            ),
            (
                "band",
                ServiceLimit {
                    band: 1.0,
                    ..Default::default()
                },
            ),
        ];
        for (field, limit) in cases {
            match limit.validate() {
                Err(AssessmentError::BadLimit { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{field}: {other:?}"),
            }
        }
    }
}
