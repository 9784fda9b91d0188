//! What the model-based fit ([`super::model_fit`]) frees and how it runs: plain data, compiled
//! without the solver too, so that an artifact that names a fit (a [`super::SpreadCalibration`])
//! loads anywhere.

use crate::estimator::PerSignal;
use crate::grid::Signal;
use serde::{Deserialize, Serialize};

/// A parameter the fit can free. Every one is a factor on the nominal value (the leakage and
/// bulk-modulus factors of [`crate::params::Factors`]; the margin after the step as the step test's
/// `margin_after_factor`; the others multiply the nominal pump's or test's constant).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Parameter {
    /// Leakage factor Y_rslope.
    RSlope,
    /// Y_bps.
    BetaPs,
    /// Y_bl.
    BetaL,
    /// Y_bcp.
    BetaCp,
    /// The margin after the step relative to before.
    MarginAfter,
    /// The load-sense orifice K_ls.
    KLs,
    /// The load orifice before the step.
    KLoadBefore,
    /// The load orifice after the step.
    KLoadAfter,
    /// One of the lumped constants of [`crate::rig::PERTURBED`], by name.
    Lumped(String),
}

impl Parameter {
    /// A short name.
    pub fn name(&self) -> String {
        match self {
            Self::RSlope => "y_rslope".into(),
            Self::BetaPs => "y_bps".into(),
            Self::BetaL => "y_bl".into(),
            Self::BetaCp => "y_bcp".into(),
            Self::MarginAfter => "margin_after".into(),
            Self::KLs => "k_ls".into(),
            Self::KLoadBefore => "k_load_before".into(),
            Self::KLoadAfter => "k_load_after".into(),
            Self::Lumped(n) => n.clone(),
        }
    }

    /// What a person reads: the thesis's symbol and what it is (every parameter is a factor on
    /// the nominal value, –).
    pub fn label(&self) -> String {
        match self {
            Self::RSlope => "Y_rslope (leakage)".into(),
            Self::BetaPs => "Y_bps (bulk modulus, pump volume)".into(),
            Self::BetaL => "Y_bl (bulk modulus, load volume)".into(),
            Self::BetaCp => "Y_bcp (bulk modulus, control piston)".into(),
            Self::MarginAfter => "margin after the step".into(),
            Self::KLs => "K_ls (load-sense orifice)".into(),
            Self::KLoadBefore => "K_load before the step".into(),
            Self::KLoadAfter => "K_load after the step".into(),
            Self::Lumped(n) => n.clone(),
        }
    }
}

/// A fitted parameter and its prior (a factor, –; `prior_sigma` infinite: a flat prior).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitParameter {
    /// Which.
    pub parameter: Parameter,
    /// Prior mean and start of the fit, –.
    pub prior_mean: f64,
    /// Prior standard deviation, – (`f64::INFINITY`: flat; `null` in JSON, which has no
    /// infinity).
    #[serde(with = "flat_prior")]
    pub prior_sigma: f64,
    /// Forward-difference step, –.
    pub step: f64,
    /// The fit keeps the factor within these bounds, –.
    pub bounds: (f64, f64),
}

/// A flat prior's infinite σ as JSON's `null`, and back.
mod flat_prior {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(sigma: &f64, s: S) -> Result<S::Ok, S::Error> {
        if sigma.is_finite() {
            s.serialize_f64(*sigma)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
    }
}

impl FitParameter {
    /// A nuisance factor around 1 with relative spread `sigma`.
    pub fn nuisance(parameter: Parameter, mean: f64, sigma: f64) -> Self {
        Self {
            parameter,
            prior_mean: mean,
            prior_sigma: sigma,
            step: 1e-3,
            bounds: (mean - 6.0 * sigma, mean + 6.0 * sigma),
        }
    }

    /// The leakage factor, flat prior.
    pub fn r_slope() -> Self {
        Self {
            parameter: Parameter::RSlope,
            prior_mean: 1.0,
            prior_sigma: f64::INFINITY,
            step: 5e-3,
            bounds: (0.002, 3.0),
        }
    }
}

/// How the fit runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelFitConfig {
    /// The nonlinear parameters (the leakage factor must be one of them).
    pub parameters: Vec<FitParameter>,
    /// Signals fitted.
    pub signals: Vec<Signal>,
    /// Noise scale of each signal's residual (Pa, Pa, rad).
    pub noise_scale: PerSignal,
    /// Prior σ of each channel's transducer gain (0: held at 1), –.
    pub gain_sigma: PerSignal,
    /// Prior σ of each channel's offset (0: held at 0), Pa, Pa, rad.
    pub offset_sigma: PerSignal,
    /// Most Levenberg–Marquardt iterations (Jacobians).
    pub max_iterations: usize,
    /// Stop when the relative decrease of the cost falls below this.
    pub cost_tolerance: f64,
    /// Stop when every scaled step falls below this (in units of the parameter's step).
    pub step_tolerance: f64,
    /// Nominal coverage of the step interval, 0–1.
    pub interval_level: f64,
}

impl Default for ModelFitConfig {
    fn default() -> Self {
        Self {
            parameters: Self::typical_parameters(),
            signals: Signal::ALL.to_vec(),
            noise_scale: PerSignal {
                ps: 0.15e6,
                pcp: 0.15e6,
                phi: 0.15f64.to_radians(),
            },
            gain_sigma: PerSignal::all(0.01),
            offset_sigma: PerSignal {
                ps: 0.06e6,
                pcp: 0.06e6,
                phi: 0.045f64.to_radians(),
            },
            max_iterations: 12,
            cost_tolerance: 1e-4,
            step_tolerance: 0.05,
            interval_level: 0.9,
        }
    }
}

impl ModelFitConfig {
    /// How far fitted `values` (in [`Self::parameters`] order) put a pump from its type: the
    /// prior distance Σ((θ − μ)/σ)² over the nuisance parameters with a prior, the leakage and
    /// the bulk moduli left out (they are what the type's pumps are expected to vary in; the
    /// channels' gains and offsets are the instruments', solved apart), –.
    pub fn prior_distance(&self, values: &[f64]) -> f64 {
        self.parameters
            .iter()
            .zip(values)
            .filter(|(p, _)| {
                p.prior_sigma.is_finite()
                    && !matches!(
                        p.parameter,
                        Parameter::RSlope
                            | Parameter::BetaPs
                            | Parameter::BetaL
                            | Parameter::BetaCp
                    )
            })
            .map(|(p, v)| ((v - p.prior_mean) / p.prior_sigma).powi(2))
            .sum()
    }

    /// The parameters the fit frees by default, with priors of the virtual rig's `typical`
    /// spread ([`crate::rig::Mismatch::Typical`]; bulk moduli Table 4.2's box): the leakage
    /// factor (flat), the three bulk-modulus factors (σ 0.115), the margin after the step
    /// (−2 % ± 1.15 %), and the nuisance that move the leakage estimate most when held
    /// (`model_fit_study`): the flow gain f_gain (σ 5 %: wider than the 2 % spread, the one
    /// strongly confounded with leakage), K_ls (σ 1.7 %), the load orifice after the step
    /// (σ 1.15 %), the spool spring k_ls and the discharge coefficient C_d (σ 2 %).
    pub fn typical_parameters() -> Vec<FitParameter> {
        let n = FitParameter::nuisance;
        let lumped = |name: &str| Parameter::Lumped(name.into());
        vec![
            FitParameter::r_slope(),
            n(Parameter::BetaPs, 1.0, 0.115),
            n(Parameter::BetaL, 1.0, 0.115),
            n(Parameter::BetaCp, 1.0, 0.115),
            n(Parameter::MarginAfter, 0.98, 0.0115),
            n(lumped("f_gain_m3_s_rad"), 1.0, 0.05),
            n(Parameter::KLs, 1.0, 0.017),
            n(Parameter::KLoadAfter, 1.0, 0.0115),
            n(lumped("k_ls_n_m"), 1.0, 0.02),
            n(lumped("cd"), 1.0, 0.02),
        ]
    }
}
