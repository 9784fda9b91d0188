//! Model analysis for choosing what to measure and where (thesis 2.5 and Ch. 3): relative
//! sensitivities of response features to parameters (eqs. 2.29–2.30) with the step-size study,
//! linear-versus-nonlinear step responses, and the movement of the linearised poles with leakage
//! and bulk modulus at several operating points. Results are plain serialisable values; long
//! computations take a progress callback and a cancellation flag.

use crate::dataset::Progress;
use crate::linear::{Pole, poles, state_matrix};
#[cfg(feature = "solver")]
use crate::model::P_S;
use crate::model::{N_STATES, PumpModel, State, typical_scale};
use crate::operating_point::{OperatingPointError, k_load_for_load_pressure};
use crate::params::PumpParams;
#[cfg(feature = "solver")]
use crate::reproduction::response;
use crate::reproduction::{ReproductionError, ResponseSummary};
#[cfg(feature = "solver")]
use crate::scenario::simulate;
use crate::scenario::{SimulationError, StepTest};
use crate::steady::{SteadyStateError, steady_state};
use nalgebra::{SMatrix, SVector};
#[cfg(feature = "solver")]
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
#[cfg(feature = "solver")]
use std::sync::atomic::AtomicUsize;
use std::sync::atomic::{AtomicBool, Ordering};

/// Bias-piston area A_bias, m² (MODEL.md: from C2 = 5.75e-7 m³); `B = A_bias − C2/L`.
pub const A_BIAS_M2: f64 = 8.19e-5;

/// An analysis failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum AnalysisError {
    /// A simulation failed.
    #[error(transparent)]
    Simulation(#[from] SimulationError),
    /// A steady state failed.
    #[error(transparent)]
    SteadyState(#[from] SteadyStateError),
    /// An operating point was not found.
    #[error(transparent)]
    OperatingPoint(#[from] OperatingPointError),
    /// A feature is undefined (e.g. no rise within the record).
    #[error("feature {feature:?} is undefined at {parameter:?} × {factor}")]
    UndefinedFeature {
        feature: Feature,
        parameter: Parameter,
        factor: f64,
    },
    /// Cancelled by the flag.
    #[error("analysis cancelled")]
    Cancelled,
    /// What failed at one operating point of a study.
    #[error("operating point {name} (P_L {p_load_mpa} MPa): {error}")]
    AtOperatingPoint {
        name: String,
        p_load_mpa: f64,
        error: Box<AnalysisError>,
    },
}

impl From<ReproductionError> for AnalysisError {
    fn from(e: ReproductionError) -> Self {
        match e {
            ReproductionError::OperatingPoint(e) => Self::OperatingPoint(e),
            ReproductionError::Simulation(e) => Self::Simulation(e),
        }
    }
}

/// A model parameter of Tables 2.2 and 2.3.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[allow(missing_docs)]
pub enum Parameter {
    BetaPs,
    BetaL,
    BetaCp,
    VbPump,
    VbLoad,
    VCp,
    Rho,
    Cd,
    RSlope,
    KLs,
    FBias,
    KBias,
    KAg,
    DLs,
    FGain,
    C1,
    C2,
    YInt,
    YMax,
}

impl Parameter {
    /// Table 2.3's list (swashplate response).
    pub const TABLE_2_3: [Parameter; 19] = [
        Parameter::BetaPs,
        Parameter::BetaL,
        Parameter::BetaCp,
        Parameter::VbPump,
        Parameter::VbLoad,
        Parameter::VCp,
        Parameter::Rho,
        Parameter::Cd,
        Parameter::RSlope,
        Parameter::KLs,
        Parameter::FBias,
        Parameter::KBias,
        Parameter::KAg,
        Parameter::DLs,
        Parameter::FGain,
        Parameter::C1,
        Parameter::C2,
        Parameter::YInt,
        Parameter::YMax,
    ];

    /// Table 2.2's list (pump-pressure response): the first ten of Table 2.3's.
    pub const TABLE_2_2: &'static [Parameter] = Parameter::TABLE_2_3.split_at(10).0;

    /// The thesis's symbol.
    pub fn symbol(self) -> &'static str {
        match self {
            Parameter::BetaPs => "β_ps",
            Parameter::BetaL => "β_l",
            Parameter::BetaCp => "β_cp",
            Parameter::VbPump => "VB_pump",
            Parameter::VbLoad => "VB_load",
            Parameter::VCp => "V_cp",
            Parameter::Rho => "ρ",
            Parameter::Cd => "C_d",
            Parameter::RSlope => "R_slope",
            Parameter::KLs => "k_ls",
            Parameter::FBias => "F_bias",
            Parameter::KBias => "k_bias",
            Parameter::KAg => "K_ag",
            Parameter::DLs => "d_ls",
            Parameter::FGain => "f_gain",
            Parameter::C1 => "C_1",
            Parameter::C2 => "C_2",
            Parameter::YInt => "y_int",
            Parameter::YMax => "Y_max",
        }
    }

    /// Its value in `p` (SI).
    pub fn get(self, p: &PumpParams) -> f64 {
        match self {
            Parameter::BetaPs => p.beta_ps_pa,
            Parameter::BetaL => p.beta_l_pa,
            Parameter::BetaCp => p.beta_cp_pa,
            Parameter::VbPump => p.vb_pump_m3,
            Parameter::VbLoad => p.vb_load_m3,
            Parameter::VCp => p.v_cp_m3,
            Parameter::Rho => p.rho_kg_m3,
            Parameter::Cd => p.cd,
            Parameter::RSlope => p.r_slope_m3_s_pa,
            Parameter::KLs => p.k_ls_n_m,
            Parameter::FBias => p.f_bias_n,
            Parameter::KBias => p.k_bias_n_m,
            Parameter::KAg => p.k_ag_n_s_m,
            Parameter::DLs => p.d_ls_n_s_m,
            Parameter::FGain => p.f_gain_m3_s_rad,
            Parameter::C1 => p.c1_nm_rad,
            Parameter::C2 => (A_BIAS_M2 - p.b_m2) * p.lever_m,
            Parameter::YInt => p.y_int_m3_s,
            Parameter::YMax => p.y_max_m,
        }
    }

    /// `p` with this parameter set to `v` (SI).
    pub fn with(self, p: &PumpParams, v: f64) -> PumpParams {
        let mut q = p.clone();
        match self {
            Parameter::BetaPs => q.beta_ps_pa = v,
            Parameter::BetaL => q.beta_l_pa = v,
            Parameter::BetaCp => q.beta_cp_pa = v,
            Parameter::VbPump => q.vb_pump_m3 = v,
            Parameter::VbLoad => q.vb_load_m3 = v,
            Parameter::VCp => q.v_cp_m3 = v,
            Parameter::Rho => q.rho_kg_m3 = v,
            Parameter::Cd => q.cd = v,
            Parameter::RSlope => q.r_slope_m3_s_pa = v,
            Parameter::KLs => q.k_ls_n_m = v,
            Parameter::FBias => q.f_bias_n = v,
            Parameter::KBias => q.k_bias_n_m = v,
            Parameter::KAg => q.k_ag_n_s_m = v,
            Parameter::DLs => q.d_ls_n_s_m = v,
            Parameter::FGain => q.f_gain_m3_s_rad = v,
            Parameter::C1 => q.c1_nm_rad = v,
            Parameter::C2 => q.b_m2 = A_BIAS_M2 - v / p.lever_m,
            Parameter::YInt => q.y_int_m3_s = v,
            Parameter::YMax => q.y_max_m = v,
        }
        q
    }
}

/// A response feature (eqs. 2.27–2.28; SS1/SS2 of Table 2.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Feature {
    /// Overshoot of P_s, %.
    PsOvershoot,
    /// 10–90 % rise time of P_s, s.
    PsRise,
    /// Overshoot of φ, %.
    PhiOvershoot,
    /// 10–90 % rise time of φ, s.
    PhiRise,
    /// Steady φ before the step (SS1), rad.
    PhiBefore,
    /// Steady φ after the step (SS2), rad.
    PhiAfter,
}

impl Feature {
    /// Every feature.
    pub const ALL: [Feature; 6] = [
        Feature::PsOvershoot,
        Feature::PsRise,
        Feature::PhiOvershoot,
        Feature::PhiRise,
        Feature::PhiBefore,
        Feature::PhiAfter,
    ];

    /// The feature's value in a response summary.
    pub fn of(self, r: &ResponseSummary) -> Option<f64> {
        match self {
            Feature::PsOvershoot => Some(r.ps.overshoot_percent),
            Feature::PsRise => r.ps.rise_time_s,
            Feature::PhiOvershoot => Some(r.phi.overshoot_percent),
            Feature::PhiRise => r.phi.rise_time_s,
            Feature::PhiBefore => Some(r.phi.initial),
            Feature::PhiAfter => Some(r.phi.settled),
        }
    }

    /// The unit of its value.
    pub fn unit(self) -> &'static str {
        match self {
            Feature::PsOvershoot | Feature::PhiOvershoot => "%",
            Feature::PsRise | Feature::PhiRise => "s",
            Feature::PhiBefore | Feature::PhiAfter => "rad",
        }
    }

    /// Command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Feature::PsOvershoot => "ps-overshoot",
            Feature::PsRise => "ps-rise",
            Feature::PhiOvershoot => "phi-overshoot",
            Feature::PhiRise => "phi-rise",
            Feature::PhiBefore => "phi-before",
            Feature::PhiAfter => "phi-after",
        }
    }
}

impl std::str::FromStr for Feature {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Feature::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| {
                format!(
                    "unknown feature `{s}` (expected one of {})",
                    Feature::ALL.map(Feature::name).join(", ")
                )
            })
    }
}

/// Where and how the sensitivities are computed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensitivitySetup {
    /// The pump.
    pub params: PumpParams,
    /// The step test (its solver should be tight: differences of nearby runs are taken).
    pub test: StepTest,
    /// Relative central-difference step δ: p·(1 ± δ).
    pub relative_step: f64,
}

/// Default relative step, from the step-size study (`pumpwatch sensitivity --step-study`; see
/// `docs/reproduction.md`): at the Table 2.1 point the overshoot sensitivities are flat to four
/// digits from 1e-6 to 1e-3; at 1e-7 solver noise shows in the third digit (β_cp, ρ, k_ls), from
/// 1e-2 on the nonlinearity does. 1e-4 sits in the middle of the plateau.
pub const DEFAULT_RELATIVE_STEP: f64 = 1e-4;

#[cfg(feature = "solver")]
impl SensitivitySetup {
    /// The Table 2.1 operating point (R_slope 1e-12, y_int 4e-6, orifices for 17.4 L/min and
    /// P_s 3.5 → 16 MPa) with a solver 10⁴× tighter than the default.
    pub fn table_2_1() -> Result<Self, AnalysisError> {
        let base = PumpParams::default();
        let t = crate::reproduction::table_2_1(&base)?;
        let params = PumpParams {
            r_slope_m3_s_pa: 1e-12,
            y_int_m3_s: 4e-6,
            k_ls_orifice_m2: t.k_ls_m2,
            ..base
        };
        let test = StepTest {
            k_load_before_m2: t.k_load_m2.0,
            k_load_after_m2: t.k_load_m2.1,
            solver: StepTest::default().solver.tightened(1e-3),
            ..StepTest::default()
        };
        Ok(Self {
            params,
            test,
            relative_step: DEFAULT_RELATIVE_STEP,
        })
    }
}

/// One parameter's relative sensitivities.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensitivityRow {
    /// The parameter.
    pub parameter: Parameter,
    /// Its nominal value, SI (the parameter's unit in MODEL.md's Table A.1).
    pub nominal: f64,
    /// Relative sensitivity per feature, in the order of [`SensitivityTable::features`].
    pub sensitivity: Vec<f64>,
}

/// Relative sensitivities `(∂F/∂p)·(p/F)` of features to parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensitivityTable {
    /// Features (columns).
    pub features: Vec<Feature>,
    /// Base feature values, each in its feature's unit (`units`).
    pub base: Vec<f64>,
    /// The unit of each base value: `%`, `s` or `rad` ([`Feature::unit`]).
    pub units: Vec<String>,
    /// Relative step used.
    pub relative_step: f64,
    /// One row per parameter.
    pub rows: Vec<SensitivityRow>,
}

#[cfg(feature = "solver")]
fn features_at(
    setup: &SensitivitySetup,
    params: &PumpParams,
    parameter: Parameter,
    factor: f64,
    features: &[Feature],
) -> Result<Vec<f64>, AnalysisError> {
    let r = response(params, &setup.test)?;
    features
        .iter()
        .map(|&f| {
            f.of(&r).ok_or(AnalysisError::UndefinedFeature {
                feature: f,
                parameter,
                factor,
            })
        })
        .collect()
}

/// The sensitivity table for `parameters` × `features` (parallel over parameters).
#[cfg(feature = "solver")]
pub fn sensitivity_table(
    setup: &SensitivitySetup,
    parameters: &[Parameter],
    features: &[Feature],
    progress: &(dyn Fn(Progress) + Sync),
    cancel: &AtomicBool,
) -> Result<SensitivityTable, AnalysisError> {
    let base = features_at(setup, &setup.params, Parameter::RSlope, 1.0, features)?;
    let done = AtomicUsize::new(0);
    let d = setup.relative_step;
    let rows = parameters
        .par_iter()
        .map(|&parameter| {
            if cancel.load(Ordering::Relaxed) {
                return Err(AnalysisError::Cancelled);
            }
            let nominal = parameter.get(&setup.params);
            let up = features_at(
                setup,
                &parameter.with(&setup.params, nominal * (1.0 + d)),
                parameter,
                1.0 + d,
                features,
            )?;
            let down = features_at(
                setup,
                &parameter.with(&setup.params, nominal * (1.0 - d)),
                parameter,
                1.0 - d,
                features,
            )?;
            let sensitivity = (0..features.len())
                .map(|i| (up[i] - down[i]) / (2.0 * d) / base[i])
                .collect();
            progress(Progress {
                done: done.fetch_add(1, Ordering::Relaxed) + 1,
                total: parameters.len(),
            });
            Ok(SensitivityRow {
                parameter,
                nominal,
                sensitivity,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(SensitivityTable {
        features: features.to_vec(),
        units: features.iter().map(|f| f.unit().to_string()).collect(),
        base,
        relative_step: d,
        rows,
    })
}

/// Sensitivity of one feature to one parameter for each relative step (Section 2.5.1).
#[cfg(feature = "solver")]
pub fn step_study(
    setup: &SensitivitySetup,
    parameter: Parameter,
    feature: Feature,
    relative_steps: &[f64],
) -> Result<Vec<(f64, f64)>, AnalysisError> {
    relative_steps
        .par_iter()
        .map(|&d| {
            let s = SensitivitySetup {
                relative_step: d,
                ..setup.clone()
            };
            let t = sensitivity_table(
                &s,
                &[parameter],
                &[feature],
                &|_| {},
                &AtomicBool::new(false),
            )?;
            Ok((d, t.rows[0].sensitivity[0]))
        })
        .collect()
}

/// Nonlinear vs linearised response of P_s to a small load step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LinearityPoint {
    /// Relative change of K_load at the step.
    pub relative_step: f64,
    /// max |ΔP_s nonlinear − ΔP_s linear| / max |ΔP_s nonlinear|.
    pub relative_error: f64,
}

/// The linearised step response `δx(t) = A⁻¹(e^{At} − I)·b·ΔK` at the steady state `x0` for a
/// change `dk` of K_load, on `times` after the step (computed on the state matrix balanced by the
/// typical magnitudes).
pub fn linear_step_response(model: &PumpModel, x0: &State, dk: f64, times: &[f64]) -> Vec<State> {
    let a = state_matrix(model, x0);
    let d: SVector<f64, N_STATES> = SVector::from_fn(|i, _| typical_scale(i));
    let ab = SMatrix::<f64, N_STATES, N_STATES>::from_fn(|i, j| a[(i, j)] * d[j] / d[i]);
    let b = model.load_orifice_input(x0);
    let bb = SVector::<f64, N_STATES>::from_fn(|i, _| b[i] / d[i] * dk);
    let lu = ab.lu();
    let eye = SMatrix::<f64, N_STATES, N_STATES>::identity();
    times
        .iter()
        .map(|&t| {
            let rhs = ((ab * t).exp() - eye) * bb;
            let y = lu.solve(&rhs).unwrap_or_else(SVector::zeros);
            std::array::from_fn(|i| y[i] * d[i])
        })
        .collect()
}

/// The Fig. 3.1 check: error of the linearised response for each relative load step.
#[cfg(feature = "solver")]
pub fn linearity_study(
    params: &PumpParams,
    k_load_m2: f64,
    relative_steps: &[f64],
) -> Result<Vec<LinearityPoint>, AnalysisError> {
    let model = PumpModel::new(params, k_load_m2);
    let x0 = steady_state(&model)?.state;
    relative_steps
        .par_iter()
        .map(|&delta| {
            let test = StepTest {
                k_load_before_m2: k_load_m2,
                k_load_after_m2: k_load_m2 * (1.0 - delta),
                points: 601,
                solver: StepTest::default().solver.tightened(1e-5),
                ..StepTest::default()
            };
            let tr = simulate(params, &test)?;
            let after: Vec<usize> = (0..tr.len())
                .filter(|&i| tr.t_s[i] > test.t_step_s)
                .collect();
            let times: Vec<f64> = after.iter().map(|&i| tr.t_s[i] - test.t_step_s).collect();
            let lin = linear_step_response(&model, &x0, -k_load_m2 * delta, &times);
            let scale = after
                .iter()
                .map(|&i| (tr.ps_pa[i] - x0[P_S]).abs())
                .fold(0.0, f64::max);
            let err = after
                .iter()
                .zip(&lin)
                .map(|(&i, l)| (tr.ps_pa[i] - x0[P_S] - l[P_S]).abs())
                .fold(0.0, f64::max);
            Ok(LinearityPoint {
                relative_step: delta,
                relative_error: err / scale,
            })
        })
        .collect()
}

/// An operating point: a name and a load pressure at the pump's flow.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OperatingPoint {
    /// Name (IC1 …).
    pub name: String,
    /// Load pressure, Pa.
    pub p_load_pa: f64,
}

/// Which parameter moves the poles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Vary {
    /// The leakage factor Y_rslope over 0.01 … 1.99.
    RSlope,
    /// The pump-volume bulk modulus factor over 0.8 … 1.2.
    BetaPs,
}

/// Poles at one operating point as one factor varies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoleLocus {
    /// The operating point.
    pub point: OperatingPoint,
    /// K_load that puts P_L there at the nominal parameters, m².
    pub k_load_m2: f64,
    /// Factor values.
    pub factors: Vec<f64>,
    /// Poles (slowest first) per factor value, 1/s.
    pub poles: Vec<Vec<Pole>>,
}

/// Dominant (slowest complex or real) pole of a sorted pole list.
fn dominant(p: &[Pole]) -> Pole {
    p[0]
}

/// Pole loci and the figure of merit per operating point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoleStudy {
    /// Loci with the leakage varied.
    pub leakage: Vec<PoleLocus>,
    /// Loci with β_ps varied.
    pub beta_ps: Vec<PoleLocus>,
    /// Per operating point: dominant-pole travel per unit leakage factor, per unit β_ps factor,
    /// and their ratio (the figure of merit: high = leakage visible, bulk modulus not).
    pub merit: Vec<PoleMerit>,
    /// The point with the highest merit.
    pub recommended: String,
}

/// The figure of merit of one operating point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoleMerit {
    /// Operating point name.
    pub name: String,
    /// Load pressure, Pa.
    pub p_load_pa: f64,
    /// |Δλ_dominant| per unit Y_rslope, 1/s.
    pub leakage_travel_per_s: f64,
    /// |Δλ_dominant| per unit Y_bps, 1/s.
    pub beta_ps_travel_per_s: f64,
    /// leakage_travel_per_s / beta_ps_travel_per_s.
    pub ratio: f64,
}

/// Poles at `point` for each factor of `vary`.
pub fn pole_locus(
    params: &PumpParams,
    point: &OperatingPoint,
    vary: Vary,
    factors: &[f64],
) -> Result<PoleLocus, AnalysisError> {
    let (k_load, _) = k_load_for_load_pressure(params, point.p_load_pa)?;
    let poles = factors
        .iter()
        .map(|&f| {
            let mut p = params.clone();
            match vary {
                Vary::RSlope => p.r_slope_m3_s_pa *= f,
                Vary::BetaPs => p.beta_ps_pa *= f,
            }
            let model = PumpModel::new(&p, k_load);
            let ss = steady_state(&model)?;
            Ok(poles(&model, &ss.state))
        })
        .collect::<Result<Vec<_>, AnalysisError>>()?;
    Ok(PoleLocus {
        point: point.clone(),
        k_load_m2: k_load,
        factors: factors.to_vec(),
        poles,
    })
}

/// The operating points of Table 3.1 (load pressures).
pub fn table_3_1_points() -> Vec<OperatingPoint> {
    crate::reproduction::TABLE_3_1
        .iter()
        .map(|(n, v)| OperatingPoint {
            name: n.to_string(),
            p_load_pa: v[3] * 1e6,
        })
        .collect()
}

/// Leakage factors and β_ps factors of the pole study.
pub const LEAKAGE_FACTORS: [f64; 5] = [0.01, 0.5, 1.0, 1.5, 1.99];
/// β_ps factors of the pole study.
pub const BETA_PS_FACTORS: [f64; 3] = [0.8, 1.0, 1.2];

/// Poles at each operating point as leakage and β_ps vary, and the figure of merit.
pub fn pole_study(
    params: &PumpParams,
    points: &[OperatingPoint],
    progress: &dyn Fn(Progress),
    cancel: &AtomicBool,
) -> Result<PoleStudy, AnalysisError> {
    let mut leakage = Vec::new();
    let mut beta_ps = Vec::new();
    let mut merit = Vec::new();
    for point in points {
        if cancel.load(Ordering::Relaxed) {
            return Err(AnalysisError::Cancelled);
        }
        let at_point = |error| AnalysisError::AtOperatingPoint {
            name: point.name.clone(),
            p_load_mpa: point.p_load_pa / 1e6,
            error: Box::new(error),
        };
        let l = pole_locus(params, point, Vary::RSlope, &LEAKAGE_FACTORS).map_err(at_point)?;
        let b = pole_locus(params, point, Vary::BetaPs, &BETA_PS_FACTORS).map_err(at_point)?;
        let travel = |locus: &PoleLocus| {
            let (first, last) = (
                dominant(&locus.poles[0]),
                dominant(locus.poles.last().expect("factors")),
            );
            let span = locus.factors.last().expect("factors") - locus.factors[0];
            ((last.re_per_s - first.re_per_s).powi(2)
                + (last.im_rad_s.abs() - first.im_rad_s.abs()).powi(2))
            .sqrt()
                / span
        };
        let (pl, pb) = (travel(&l), travel(&b));
        merit.push(PoleMerit {
            name: point.name.clone(),
            p_load_pa: point.p_load_pa,
            leakage_travel_per_s: pl,
            beta_ps_travel_per_s: pb,
            ratio: pl / pb,
        });
        leakage.push(l);
        beta_ps.push(b);
        progress(Progress {
            done: merit.len(),
            total: points.len(),
        });
    }
    let recommended = merit
        .iter()
        .max_by(|a, b| a.ratio.total_cmp(&b.ratio))
        .map(|m| m.name.clone())
        .unwrap_or_default();
    Ok(PoleStudy {
        leakage,
        beta_ps,
        merit,
        recommended,
    })
}

/// Central-difference Jacobian error at a state, relative to each row's largest entry.
pub fn jacobian_check(model: &PumpModel, x: &State) -> f64 {
    let mut jac = [[0.0; N_STATES]; N_STATES];
    model.jacobian(x, &mut jac);
    let fd = crate::model::finite_difference_jacobian(model, x);
    let mut worst: f64 = 0.0;
    for i in 0..N_STATES {
        let scale = jac[i]
            .iter()
            .map(|v| v.abs())
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        for j in 0..N_STATES {
            worst = worst.max((jac[i][j] - fd[i][j]).abs() / scale);
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_round_trip_through_get_and_with() {
        let p = PumpParams::default();
        for par in Parameter::TABLE_2_3 {
            let v = par.get(&p) * 1.1;
            assert!(
                (par.get(&par.with(&p, v)) / v - 1.0).abs() < 1e-12,
                "{par:?}"
            );
        }
        // MODEL.md: C2 = 5.75e-7 m³ and A_bias = 8.19e-5 m², both rounded: B fixes C2 to 0.5 %.
        assert!(
            (Parameter::C2.get(&p) / 5.75e-7 - 1.0).abs() < 0.01,
            "{}",
            Parameter::C2.get(&p)
        );
    }

    #[test]
    fn a_bad_operating_point_is_named_in_the_error() {
        let points = [OperatingPoint {
            name: "X".into(),
            p_load_pa: 0.0,
        }];
        let cancel = AtomicBool::new(false);
        let err = pole_study(&PumpParams::default(), &points, &|_| {}, &cancel).unwrap_err();
        let text = err.to_string();
        assert!(
            text.starts_with("operating point X (P_L 0 MPa): load pressure"),
            "{text}"
        );
        assert!(text.contains("positive and finite"), "{text}");
    }
}
