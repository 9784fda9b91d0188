//! The virtual test rig: labelled step-test logs as a DAQ would record them, since no recorded
//! logs come with the thesis (`DESIGN.md`, "Truth we can measure against").
//!
//! The rig runs the 7-state model of a pump whose true (hidden) leakage, bulk moduli and other
//! parameters it knows, through a sequence of alternating load steps, and adds what a real rig
//! adds. Each effect and its defaults (per [`Mismatch`] level where it scales):
//!
//! | effect | `none` | `typical` | `harsh` |
//! |---|---|---|---|
//! | bulk-modulus factors Y_bps, Y_bl, Y_bcp | 1 | U(0.9, 1.1) | U(0.8, 1.2) |
//! | other pump parameters (see [`PERTURBED`]), relative σ | 0 | 2 % | 5 % |
//! | load-sense orifice K_ls (the flow setting), relative, uniform | 0 | ±3 % | ±6 % |
//! | load-orifice positions K_load of this rig (Table C.3 spread), uniform | 0 | ±2 % | ±4 % |
//! | valve landing per step (K_load per step), relative σ | 0 | 0.5 % | 1 % |
//! | margin at high pressure vs low (Appendix C.5), relative, uniform | 0 | −4 … 0 % | −8 … +2 % |
//! | transducer gain error per channel, σ | 0 | 1 % | 3 % |
//! | transducer offset per channel, uniform, of full scale | 0 | ±0.3 % | ±1 % |
//!
//! Always present (see [`SensorSpec`], [`RippleSpec`]): pump ripple at the shaft and piston
//! frequencies and harmonics (P_s 1 % of its level at the piston frequency, 0.4 % and 0.15 % at
//! its 2nd and 3rd harmonics, 0.2 % at the shaft frequency; P_cp 0.5 %; φ 0.02°), white sensor
//! noise (σ 0.02 MPa, 0.02°), and quantisation of a 14-bit DAQ over the transducers' ranges
//! (0–5000 psi, 0–25°). The shaft speed wanders ±0.5 % around the nominal from log to log, and
//! the flow gain f_gain with it.
//!
//! Steps alternate up and down: the first rising step at about 0.8 s, one step every
//! `half_period_s` (1 s) with ±0.1 s jitter; the valve switches instantly.
//!
//! The rig also runs the steady-state leakage test of Appendix C.1 ([`run_leakage_test`]):
//! case-drain flow at held pressure levels, optionally with an oil temperature that drifts over
//! the log ([`OilTemperature`]) and scales the laminar conductance by ν(T_ref)/ν(T). At steady
//! levels the case-drain flow is the model's `Q_leak = R_slope·P_s + y_int` (no dynamics to
//! integrate), so that test needs no solver.

use crate::log::PSI_PA;
#[cfg(feature = "solver")]
use crate::model::{P_CP, P_S, PumpModel, State, X_CP};
use crate::oil::{Oil, viscosity_ratio};
use crate::params::R_SLOPE_MEDIAN_M3_S_PA;
use crate::params::{Factors, PumpParams};
use crate::scenario::StepTest;
#[cfg(feature = "solver")]
use crate::solve::StiffSolver;
#[cfg(feature = "solver")]
use crate::steady::steady_state;
#[cfg(feature = "solver")]
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};
#[cfg(feature = "solver")]
use std::f64::consts::PI;
use std::fmt::Write as _;

/// How far the rig's pump and instruments are from the nominal model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mismatch {
    /// The pump is the nominal model (but for its leakage); exact valve and instruments.
    None,
    /// What a careful real rig shows.
    Typical,
    /// A sloppy rig or an unusual pump.
    Harsh,
}

impl std::str::FromStr for Mismatch {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "none" => Ok(Self::None),
            "typical" => Ok(Self::Typical),
            "harsh" => Ok(Self::Harsh),
            other => Err(format!(
                "unknown mismatch level `{other}` (expected none, typical or harsh)"
            )),
        }
    }
}

/// The sizes of the deviations a mismatch level draws (see the module table).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MismatchSpec {
    /// Half-width of the uniform bulk-modulus factors around 1.
    pub bulk_modulus_half_width: f64,
    /// Relative σ of the other parameters.
    pub parameter_sigma: f64,
    /// Half-width of the relative K_ls deviation.
    pub k_ls_half_width: f64,
    /// Half-width of the relative deviation of this rig's K_load positions.
    pub k_load_half_width: f64,
    /// Relative σ of K_load per step.
    pub k_load_step_sigma: f64,
    /// Range of the relative margin change at high pressure.
    pub margin_shift: (f64, f64),
    /// σ of the transducer gains around 1.
    pub gain_sigma: f64,
    /// Half-width of the transducer offsets, fraction of full scale.
    pub offset_half_width_fs: f64,
}

impl MismatchSpec {
    /// The pump's deviations of `pump` measured with the instruments of `instruments`.
    pub fn pump_and_instruments(pump: Mismatch, instruments: Mismatch) -> Self {
        let i = instruments.spec();
        Self {
            gain_sigma: i.gain_sigma,
            offset_half_width_fs: i.offset_half_width_fs,
            ..pump.spec()
        }
    }

    /// Every deviation `factor` times this one's (the margin's range too): a family of spreads
    /// from the model (0) outwards.
    pub fn scaled(&self, factor: f64) -> Self {
        self.towards(&Mismatch::None.spec(), 1.0 - factor)
    }

    /// Every deviation moved the fraction `t` of the way from this spread's to `other`'s (past
    /// `other` for `t` > 1), the margin's range end by end.
    pub fn towards(&self, other: &Self, t: f64) -> Self {
        let at = |a: f64, b: f64| a + t * (b - a);
        Self {
            bulk_modulus_half_width: at(
                self.bulk_modulus_half_width,
                other.bulk_modulus_half_width,
            ),
            parameter_sigma: at(self.parameter_sigma, other.parameter_sigma),
            k_ls_half_width: at(self.k_ls_half_width, other.k_ls_half_width),
            k_load_half_width: at(self.k_load_half_width, other.k_load_half_width),
            k_load_step_sigma: at(self.k_load_step_sigma, other.k_load_step_sigma),
            margin_shift: (
                at(self.margin_shift.0, other.margin_shift.0),
                at(self.margin_shift.1, other.margin_shift.1),
            ),
            gain_sigma: at(self.gain_sigma, other.gain_sigma),
            offset_half_width_fs: at(self.offset_half_width_fs, other.offset_half_width_fs),
        }
    }

    /// Every size finite and non-negative, the margin's range ordered: what the rig can draw.
    pub fn validate(&self) -> Result<(), RigError> {
        spread_problem(
            &[
                (
                    "spread.bulk_modulus_half_width",
                    self.bulk_modulus_half_width,
                    0.5,
                ),
                ("spread.parameter_sigma", self.parameter_sigma, 0.2),
                ("spread.k_ls_half_width", self.k_ls_half_width, 0.5),
                ("spread.k_load_half_width", self.k_load_half_width, 0.5),
                ("spread.k_load_step_sigma", self.k_load_step_sigma, 0.1),
                ("spread.gain_sigma", self.gain_sigma, 0.2),
                (
                    "spread.offset_half_width_fs",
                    self.offset_half_width_fs,
                    0.1,
                ),
            ],
            ("spread.margin_shift", self.margin_shift),
        )
        .map_or(Ok(()), |(field, reason)| {
            Err(RigError::InvalidConfig { field, reason })
        })
    }
}

/// A one-parameter family of spreads: the line from the model (position 0) through `levels`
/// (position k is `levels[k − 1]`), straight between them and continued past the last along its
/// last segment. One level gives that level scaled ([`MismatchSpec::scaled`]); the rig's two
/// levels give spreads shaped like `typical` near the model and like `harsh` far from it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpreadFamily {
    /// The spreads at positions 1, 2, …; at least one.
    pub levels: Vec<MismatchSpec>,
}

impl SpreadFamily {
    /// `base` scaled: position s is s × `base`.
    pub fn scaled(base: MismatchSpec) -> Self {
        Self { levels: vec![base] }
    }

    /// The positions a spread calibration takes on [`Self::rig_levels`] by default: half of
    /// `typical`, `typical`, midway to `harsh`, `harsh`, and as far past it.
    pub const DEFAULT_POSITIONS: [f64; 5] = [0.5, 1.0, 1.5, 2.0, 2.5];

    /// Through the rig's levels: `typical` at 1, `harsh` at 2.
    pub fn rig_levels() -> Self {
        Self {
            levels: vec![Mismatch::Typical.spec(), Mismatch::Harsh.spec()],
        }
    }

    /// The spread at `position` (≥ 0; check it with [`MismatchSpec::validate`]).
    pub fn at(&self, position: f64) -> MismatchSpec {
        let none = Mismatch::None.spec();
        let n = self.levels.len();
        if n == 0 {
            return none;
        }
        // The segment that holds the position, the last one for every position past it.
        let k = (position.max(0.0).floor() as usize).min(n - 1);
        let from = if k == 0 { none } else { self.levels[k - 1] };
        from.towards(&self.levels[k], position - k as f64)
    }

    /// How the family reads after its positions in a description: "× harsh", "from the model
    /// through typical and harsh".
    pub fn describe(&self) -> String {
        let names = self.level_names();
        match names.as_slice() {
            [] => "× the model".into(),
            [one] => format!("× {one}"),
            [first @ .., last] => format!("from the model through {} and {last}", first.join(", ")),
        }
    }

    /// The spread at `position` as a person reads it: "0.50 × typical", "harsh",
    /// "typical–harsh, 0.50 of the way", "harsh and 0.50 past".
    pub fn label(&self, position: f64) -> String {
        let names = self.level_names();
        let n = names.len();
        let near = |a: f64, b: f64| (a - b).abs() < 1e-9;
        let k = (position.max(0.0).floor() as usize).min(n.saturating_sub(1));
        let t = position - k as f64;
        if n == 0 {
            "the model".into()
        } else if k == 0 && !near(t, 1.0) {
            format!("{position:.2} × {}", names[0])
        } else if near(t, 0.0) {
            names[k - 1].clone()
        } else if near(t, 1.0) {
            names[k].clone()
        } else if n == 1 || position > n as f64 {
            format!("{} and {:.2} past", names[n - 1], position - n as f64)
        } else {
            format!("{}–{}, {t:.2} of the way", names[k - 1], names[k])
        }
    }

    /// The levels' names: the rig's level when it is one, else "spread k".
    fn level_names(&self) -> Vec<String> {
        self.levels
            .iter()
            .enumerate()
            .map(|(i, l)| {
                [Mismatch::Typical, Mismatch::Harsh]
                    .into_iter()
                    .find(|m| m.spec() == *l)
                    .map_or_else(
                        || format!("spread {}", i + 1),
                        |m| format!("{m:?}").to_lowercase(),
                    )
            })
            .collect()
    }
}

/// A spread family by name, as a command line or a request gives it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NamedFamily {
    /// Through the rig's levels ([`SpreadFamily::rig_levels`]).
    #[default]
    RigLevels,
    /// The rig's `typical` spread scaled.
    Typical,
    /// The rig's `harsh` spread scaled.
    Harsh,
}

impl NamedFamily {
    /// The family.
    pub fn family(self) -> SpreadFamily {
        match self {
            Self::RigLevels => SpreadFamily::rig_levels(),
            Self::Typical => SpreadFamily::scaled(Mismatch::Typical.spec()),
            Self::Harsh => SpreadFamily::scaled(Mismatch::Harsh.spec()),
        }
    }

    /// What position 1 and 2 of the family are, for a form or a help text.
    pub fn positions(self) -> &'static str {
        match self {
            Self::RigLevels => "1 is the rig's typical spread, 2 its harsh one",
            Self::Typical => "position s is s × the rig's typical spread",
            Self::Harsh => "position s is s × the rig's harsh spread",
        }
    }
}

impl std::str::FromStr for NamedFamily {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().replace('-', "_").as_str() {
            "rig_levels" => Ok(Self::RigLevels),
            "typical" => Ok(Self::Typical),
            "harsh" => Ok(Self::Harsh),
            other => Err(format!(
                "unknown spread family `{other}` (expected rig-levels, typical or harsh)"
            )),
        }
    }
}

/// What is wrong with a spread of deviations, if anything: each `(field, size, largest)` must be
/// finite and within 0…largest, and the margin's range `(field, (low, high))` ordered within
/// ±0.3. Shared by the rig's own spreads and a training set's nuisance ranges, which must be
/// what the rig can draw.
pub(crate) fn spread_problem(
    sizes: &[(&'static str, f64, f64)],
    (margin_field, (lo, hi)): (&'static str, (f64, f64)),
) -> Option<(&'static str, String)> {
    for &(field, v, max) in sizes {
        if !(v.is_finite() && (0.0..=max).contains(&v)) {
            return Some((field, format!("must be between 0 and {max} (got {v})")));
        }
    }
    if !(lo.is_finite() && hi.is_finite() && -0.3 <= lo && lo <= hi && hi <= 0.3) {
        return Some((
            margin_field,
            format!("must satisfy −0.3 ≤ low ≤ high ≤ 0.3 (got {lo} … {hi})"),
        ));
    }
    None
}

impl Mismatch {
    /// The deviations of this level.
    pub fn spec(self) -> MismatchSpec {
        match self {
            Mismatch::None => MismatchSpec {
                bulk_modulus_half_width: 0.0,
                parameter_sigma: 0.0,
                k_ls_half_width: 0.0,
                k_load_half_width: 0.0,
                k_load_step_sigma: 0.0,
                margin_shift: (0.0, 0.0),
                gain_sigma: 0.0,
                offset_half_width_fs: 0.0,
            },
            Mismatch::Typical => MismatchSpec {
                bulk_modulus_half_width: 0.1,
                parameter_sigma: 0.02,
                k_ls_half_width: 0.03,
                k_load_half_width: 0.02,
                k_load_step_sigma: 0.005,
                margin_shift: (-0.04, 0.0),
                gain_sigma: 0.01,
                offset_half_width_fs: 0.003,
            },
            Mismatch::Harsh => MismatchSpec {
                bulk_modulus_half_width: 0.2,
                parameter_sigma: 0.05,
                k_ls_half_width: 0.06,
                k_load_half_width: 0.04,
                k_load_step_sigma: 0.01,
                margin_shift: (-0.08, 0.02),
                gain_sigma: 0.03,
                offset_half_width_fs: 0.01,
            },
        }
    }
}

/// The pump parameters a real pump of the type differs in (lumped constants and test-circuit
/// volumes; machined geometry — radii, overlaps, lever, travel, areas — is held).
pub const PERTURBED: [&str; 17] = [
    "cd",
    "m_ls_kg",
    "k_ls_n_m",
    "d_ls_n_s_m",
    "m_cp_kg",
    "m_bias_kg",
    "c1_nm_rad",
    "k_bias_n_m",
    "f_bias_n",
    "k_ag_n_s_m",
    "f_gain_m3_s_rad",
    "c_cp_m4_pa_s",
    "vb_pump_m3",
    "vb_load_m3",
    "v_cp_m3",
    "rho_kg_m3",
    "nu_m2_s",
];

/// The field of `p` a name of [`PERTURBED`] stands for.
pub(crate) fn perturbed_field<'a>(p: &'a mut PumpParams, name: &str) -> &'a mut f64 {
    match name {
        "cd" => &mut p.cd,
        "m_ls_kg" => &mut p.m_ls_kg,
        "k_ls_n_m" => &mut p.k_ls_n_m,
        "d_ls_n_s_m" => &mut p.d_ls_n_s_m,
        "m_cp_kg" => &mut p.m_cp_kg,
        "m_bias_kg" => &mut p.m_bias_kg,
        "c1_nm_rad" => &mut p.c1_nm_rad,
        "k_bias_n_m" => &mut p.k_bias_n_m,
        "f_bias_n" => &mut p.f_bias_n,
        "k_ag_n_s_m" => &mut p.k_ag_n_s_m,
        "f_gain_m3_s_rad" => &mut p.f_gain_m3_s_rad,
        "c_cp_m4_pa_s" => &mut p.c_cp_m4_pa_s,
        "vb_pump_m3" => &mut p.vb_pump_m3,
        "vb_load_m3" => &mut p.vb_load_m3,
        "v_cp_m3" => &mut p.v_cp_m3,
        "rho_kg_m3" => &mut p.rho_kg_m3,
        "nu_m2_s" => &mut p.nu_m2_s,
        _ => unreachable!("PERTURBED lists only these"),
    }
}

/// A transducer channel's range and noise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Transducer {
    /// Lower end of the range, SI unit.
    pub min: f64,
    /// Upper end of the range, SI unit.
    pub max: f64,
    /// White-noise σ, SI unit.
    pub noise_sigma: f64,
}

/// The instruments.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorSpec {
    /// Pump-pressure transducer, Pa (0–5000 psi, σ 0.02 MPa).
    pub ps: Transducer,
    /// Control-piston pressure transducer, Pa (0–5000 psi, σ 0.02 MPa).
    pub pcp: Transducer,
    /// Swash-angle sensor, rad (0–25°, σ 0.02°).
    pub phi: Transducer,
    /// DAQ resolution over each range, bits (14).
    pub bits: u32,
}

impl Default for SensorSpec {
    fn default() -> Self {
        let psi = 6894.757293168;
        let pressure = Transducer {
            min: 0.0,
            max: 5000.0 * psi,
            noise_sigma: 0.02e6,
        };
        Self {
            ps: pressure,
            pcp: pressure,
            phi: Transducer {
                min: 0.0,
                max: 25f64.to_radians(),
                noise_sigma: 0.02f64.to_radians(),
            },
            bits: 14,
        }
    }
}

/// Pump ripple amplitudes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RippleSpec {
    /// P_s ripple at 1×, 2×, 3× the piston frequency, fraction of P_s.
    pub ps_piston: [f64; 3],
    /// P_s ripple at the shaft frequency, fraction of P_s.
    pub ps_shaft: f64,
    /// P_cp ripple at the piston frequency, fraction of P_cp.
    pub pcp_piston: f64,
    /// φ ripple at the piston frequency, rad.
    pub phi_piston_rad: f64,
}

impl Default for RippleSpec {
    fn default() -> Self {
        Self {
            ps_piston: [0.01, 0.004, 0.0015],
            ps_shaft: 0.002,
            pcp_piston: 0.005,
            phi_piston_rad: 0.02f64.to_radians(),
        }
    }
}

/// What the rig writes: the pressure unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PressureUnit {
    /// Pounds per square inch.
    Psi,
    /// Bar.
    Bar,
    /// Megapascal.
    Mpa,
}

impl std::str::FromStr for PressureUnit {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "psi" => Ok(Self::Psi),
            "bar" => Ok(Self::Bar),
            "mpa" => Ok(Self::Mpa),
            other => Err(format!(
                "unknown pressure unit `{other}` (expected psi, bar or mpa)"
            )),
        }
    }
}

impl PressureUnit {
    fn per_pa(self) -> f64 {
        match self {
            Self::Psi => 1.0 / 6894.757293168,
            Self::Bar => 1e-5,
            Self::Mpa => 1e-6,
        }
    }

    fn decimals(self) -> usize {
        match self {
            Self::Psi => 2,
            Self::Bar => 3,
            Self::Mpa => 4,
        }
    }
}

/// How the DAQ writes its CSV.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DaqDialect {
    /// `,` between fields, `.` in numbers.
    Comma,
    /// `;` between fields, `,` in numbers (European spreadsheets).
    SemicolonDecimalComma,
    /// Tab between fields.
    Tab,
}

impl std::str::FromStr for DaqDialect {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "comma" => Ok(Self::Comma),
            "semicolon-decimal-comma" => Ok(Self::SemicolonDecimalComma),
            "tab" => Ok(Self::Tab),
            other => Err(format!(
                "unknown dialect `{other}` (expected comma, semicolon-decimal-comma or tab)"
            )),
        }
    }
}

/// One rig run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RigConfig {
    /// The pump's true leakage factor Y_rslope, – (R_slope = Y · 5.965e-12 m³/(s·Pa)).
    pub r_slope_factor: f64,
    /// Serial number written into the log.
    pub serial: String,
    /// Seed of every random draw.
    pub seed: u64,
    /// Rising steps (each followed by a falling one).
    pub steps: usize,
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Log length, s (default: long enough for the steps, 0.8 s after the last).
    pub duration_s: Option<f64>,
    /// Time between consecutive (opposite) steps, s.
    pub half_period_s: f64,
    /// Deviations from the nominal model and instruments.
    pub mismatch: Mismatch,
    /// Deviations to draw instead of `mismatch`'s, for a study of where an estimate's error comes
    /// from: a `harsh` pump on `typical` instruments ([`MismatchSpec::pump_and_instruments`]), or
    /// one group of deviations at a time. `None`: `mismatch`'s own.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spread: Option<MismatchSpec>,
    /// The nominal pump (its leakage is replaced by `r_slope_factor`).
    pub nominal: PumpParams,
    /// The nominal orifices and the solver.
    pub test: StepTest,
    /// Instruments.
    pub sensors: SensorSpec,
    /// Ripple.
    pub ripple: RippleSpec,
    /// The oil's temperature over the log, and the oil: the pump's leakage `r_slope_factor` is
    /// then stated at the oil's reference temperature and scales as ν(T_ref)/ν(T) at the log's
    /// mean temperature (a step test lasts seconds), and the log gains a temperature column.
    /// `None`: the leakage as stated, no temperature column.
    pub oil_temperature: Option<OilTemperature>,
}

impl Default for RigConfig {
    fn default() -> Self {
        Self {
            r_slope_factor: 1.0,
            serial: "RIG-0001".into(),
            seed: 1,
            steps: 5,
            sample_rate_hz: 10_000.0,
            duration_s: None,
            half_period_s: 1.0,
            mismatch: Mismatch::Typical,
            spread: None,
            nominal: PumpParams::default(),
            test: StepTest::default(),
            sensors: SensorSpec::default(),
            ripple: RippleSpec::default(),
            oil_temperature: None,
        }
    }
}

/// A load step the rig made.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RigStep {
    /// When the valve switched, s.
    pub t_s: f64,
    /// True for a rising (load-up) step.
    pub rising: bool,
    /// Load orifice after the switch, m².
    pub k_load_m2: f64,
}

/// Per-channel calibration error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Gain, –.
    pub gain: f64,
    /// Offset, SI unit.
    pub offset: f64,
}

/// Everything the rig knows and the estimator must not: written beside the log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigTruth {
    /// Serial number.
    pub serial: String,
    /// Seed.
    pub seed: u64,
    /// Mismatch level.
    pub mismatch: Mismatch,
    /// The deviations drawn instead of the level's, when the config gave its own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spread: Option<MismatchSpec>,
    /// The true factors (leakage and bulk moduli).
    pub factors: Factors,
    /// The true R_slope, m³/(s·Pa).
    pub r_slope_m3_s_pa: f64,
    /// The true pump at low load pressure (its f_gain at the nominal speed: the log's flow
    /// gain is that × `shaft_speed_rpm` / nominal).
    pub params_low: PumpParams,
    /// The true pump at high load pressure (margin shifted).
    pub params_high: PumpParams,
    /// Relative margin change at high pressure, –.
    pub margin_shift: f64,
    /// This rig's load orifice before / after a rising step (nominal positions), m².
    pub k_load_m2: (f64, f64),
    /// The steps, in time order.
    pub steps: Vec<RigStep>,
    /// Shaft speed of this run, rev/min.
    pub shaft_speed_rpm: f64,
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Calibration errors of P_s, P_cp, φ.
    pub calibration: [Calibration; 3],
    /// Instruments.
    pub sensors: SensorSpec,
    /// Ripple.
    pub ripple: RippleSpec,
    /// The oil's temperature, when the config set one.
    #[serde(default)]
    pub oil_temperature: Option<OilTemperature>,
    /// ν(T_ref)/ν(T) at the log's mean temperature: the true R_slope over the one at the
    /// reference temperature, – (1 without an oil temperature).
    #[serde(default = "one")]
    pub conductance_factor: f64,
}

fn one() -> f64 {
    1.0
}

/// A recorded log: the measured signals (SI) and the truth.
#[derive(Debug, Clone, PartialEq)]
pub struct RigLog {
    /// What the rig knows.
    pub truth: RigTruth,
    /// Sample times, s (uniform from 0).
    pub time_s: Vec<f64>,
    /// Measured P_s, Pa.
    pub ps_pa: Vec<f64>,
    /// Measured P_cp, Pa.
    pub pcp_pa: Vec<f64>,
    /// Measured φ, rad.
    pub phi_rad: Vec<f64>,
    /// Measured oil temperature, K (with an oil temperature in the config).
    pub temperature_k: Option<Vec<f64>>,
}

/// The rig could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RigError {
    /// A config field is unusable.
    #[error("rig config field `{field}` {reason}")]
    InvalidConfig { field: &'static str, reason: String },
    /// The drawn pump has no steady state or the integrator failed.
    #[error("rig simulation failed: {0}")]
    Simulation(String),
}

#[cfg(feature = "solver")]
impl RigConfig {
    fn validate(&self) -> Result<(), RigError> {
        let bad = |field, reason: String| Err(RigError::InvalidConfig { field, reason });
        if let Some(t) = &self.oil_temperature {
            t.validate()?;
        }
        if !(self.r_slope_factor.is_finite() && self.r_slope_factor > 0.0) {
            return bad(
                "r_slope_factor",
                format!("must be a positive factor (got {})", self.r_slope_factor),
            );
        }
        if !(self.sample_rate_hz.is_finite() && (100.0..=100_000.0).contains(&self.sample_rate_hz))
        {
            return bad(
                "sample_rate_hz",
                format!("must be 100 Hz to 100 kHz (got {} Hz)", self.sample_rate_hz),
            );
        }
        if self.steps == 0 && self.duration_s.is_none() {
            return bad("steps", "must be at least 1 (or give a duration)".into());
        }
        if !(self.half_period_s.is_finite() && self.half_period_s >= 0.5) {
            return bad(
                "half_period_s",
                format!("must be at least 0.5 s (got {} s)", self.half_period_s),
            );
        }
        if let Some(d) = self.duration_s {
            if !(d.is_finite() && d > 0.0 && d <= 3600.0) {
                return bad(
                    "duration_s",
                    format!("must be above 0 s and at most 3600 s (got {d} s)"),
                );
            }
            if d * self.sample_rate_hz > 50e6 {
                return bad(
                    "duration_s",
                    format!(
                        "{d} s at {} Hz is more than 50 million samples",
                        self.sample_rate_hz
                    ),
                );
            }
        }
        if let Some(spread) = &self.spread {
            spread.validate()?;
        }
        if !(1..=24).contains(&self.sensors.bits) {
            return bad(
                "sensors.bits",
                format!("must be 1–24 (got {})", self.sensors.bits),
            );
        }
        self.nominal
            .validate()
            .map_err(|e| RigError::Simulation(e.to_string()))
    }
}

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    Normal::new(0.0, 1.0).expect("unit normal").sample(rng)
}

#[cfg(feature = "solver")]
fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    if hi > lo {
        rng.random_range(lo..=hi)
    } else {
        lo
    }
}

/// Run the rig: draw the pump and the instruments, simulate the step sequence, record.
#[cfg(feature = "solver")]
pub fn run(config: &RigConfig) -> Result<RigLog, RigError> {
    config.validate()?;
    let spec = config.spread.unwrap_or_else(|| config.mismatch.spec());
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);

    // The pump.
    let b = spec.bulk_modulus_half_width;
    let factors = Factors {
        r_slope: config.r_slope_factor,
        beta_ps: uniform(&mut rng, 1.0 - b, 1.0 + b),
        beta_l: uniform(&mut rng, 1.0 - b, 1.0 + b),
        beta_cp: uniform(&mut rng, 1.0 - b, 1.0 + b),
    };
    let mut params = config.nominal.with_factors(&factors);
    let conductance_factor = config
        .oil_temperature
        .map_or(1.0, |o| o.conductance_factor(o.at(0.5)));
    params.r_slope_m3_s_pa *= conductance_factor;
    for name in PERTURBED {
        let f = perturbed_field(&mut params, name);
        *f *= (1.0 + spec.parameter_sigma * normal(&mut rng)).max(0.5);
    }
    params.k_ls_orifice_m2 *= uniform(
        &mut rng,
        1.0 - spec.k_ls_half_width,
        1.0 + spec.k_ls_half_width,
    );
    let margin_shift = uniform(&mut rng, spec.margin_shift.0, spec.margin_shift.1);
    let params_low = params.clone();
    let mut params_high = params;
    params_high.p_margin_pa *= 1.0 + margin_shift;
    let kh = spec.k_load_half_width;
    let k_load = (
        config.test.k_load_before_m2 * uniform(&mut rng, 1.0 - kh, 1.0 + kh),
        config.test.k_load_after_m2 * uniform(&mut rng, 1.0 - kh, 1.0 + kh),
    );

    // The instruments.
    let calibration =
        [config.sensors.ps, config.sensors.pcp, config.sensors.phi].map(|t| Calibration {
            gain: 1.0 + spec.gain_sigma * normal(&mut rng),
            offset: uniform(
                &mut rng,
                -spec.offset_half_width_fs,
                spec.offset_half_width_fs,
            ) * (t.max - t.min),
        });
    let shaft_speed_rpm = config.nominal.shaft_speed_rpm * uniform(&mut rng, 0.995, 1.005);
    // The displacement per radian of swash is the pump's (the truth's f_gain, at the nominal
    // speed); the flow per second follows the shaft.
    let speed_ratio = shaft_speed_rpm / config.nominal.shaft_speed_rpm;
    let at_speed = |p: &PumpParams| PumpParams {
        f_gain_m3_s_rad: p.f_gain_m3_s_rad * speed_ratio,
        ..p.clone()
    };
    let (sim_low, sim_high) = (at_speed(&params_low), at_speed(&params_high));

    // The steps.
    let first_s = 0.8;
    let tail_s = 0.8;
    let jitter = 0.1 * config.half_period_s;
    let n_events = match config.duration_s {
        Some(d) if config.steps == 0 => {
            (((d - first_s - tail_s) / config.half_period_s).floor() as isize + 1).max(0) as usize
        }
        _ => 2 * config.steps,
    };
    let mut steps = Vec::with_capacity(n_events);
    for i in 0..n_events {
        let rising = i % 2 == 0;
        let t_s = first_s + i as f64 * config.half_period_s + uniform(&mut rng, -jitter, jitter);
        let nominal = if rising { k_load.1 } else { k_load.0 };
        let k_load_m2 = nominal * (1.0 + spec.k_load_step_sigma * normal(&mut rng)).max(0.5);
        steps.push(RigStep {
            t_s,
            rising,
            k_load_m2,
        });
    }
    let needed_s = steps.last().map_or(first_s, |s| s.t_s + tail_s);
    let duration_s = match config.duration_s {
        Some(d) if d + 1e-9 < needed_s => {
            return Err(RigError::InvalidConfig {
                field: "duration_s",
                reason: format!(
                    "{d} s is too short for {} steps every {} s (needs {needed_s:.2} s)",
                    config.steps, config.half_period_s
                ),
            });
        }
        Some(d) => d,
        None => needed_s,
    };

    // Simulate segment by segment from the steady state at the low load.
    let fs = config.sample_rate_hz;
    let n = (duration_s * fs).floor() as usize + 1;
    let time_s: Vec<f64> = (0..n).map(|i| i as f64 / fs).collect();
    let sim = |e: String| RigError::Simulation(e);
    let model0 = PumpModel::new(&sim_low, k_load.0);
    let mut x: State = steady_state(&model0).map_err(|e| sim(e.to_string()))?.state;
    let mut states: Vec<State> = Vec::with_capacity(n);
    let mut i = 0;
    while i < n && time_s[i] <= steps.first().map_or(f64::INFINITY, |s| s.t_s) {
        states.push(x);
        i += 1;
    }
    let solver = &config.test.solver;
    for (k, step) in steps.iter().enumerate() {
        let end_s = steps.get(k + 1).map_or(duration_s, |s| s.t_s);
        let seg_params = if step.rising { &sim_high } else { &sim_low };
        let model = PumpModel::new(seg_params, step.k_load_m2);
        let mut times: Vec<f64> = Vec::new();
        while i < n && time_s[i] <= end_s {
            times.push(time_s[i]);
            i += 1;
        }
        let exact_end = times.last().is_some_and(|&t| t == end_s);
        if !exact_end {
            times.push(end_s);
        }
        solver
            .integrate(&model, &x, step.t_s, &times, &mut states)
            .map_err(|e| sim(format!("step {} at {:.3} s: {e}", k + 1, step.t_s)))?;
        x = *states.last().expect("the segment's end was requested");
        if !exact_end {
            states.pop();
        }
    }
    while states.len() < n {
        states.push(x);
    }

    // Record: ripple, calibration, noise, quantisation.
    let shaft_hz = shaft_speed_rpm / 60.0;
    let piston_hz = shaft_hz * f64::from(params_low.n_pistons);
    let mut phase = || uniform(&mut rng, 0.0, 2.0 * PI);
    let phases: [f64; 7] = std::array::from_fn(|_| phase());
    let r = config.ripple;
    let mut ps_pa = Vec::with_capacity(n);
    let mut pcp_pa = Vec::with_capacity(n);
    let mut phi_rad = Vec::with_capacity(n);
    let s = config.sensors;
    for (t, x) in time_s.iter().zip(&states) {
        let wp = 2.0 * PI * piston_hz * t;
        let ws = 2.0 * PI * shaft_hz * t;
        let ps = x[P_S]
            * (1.0
                + r.ps_piston[0] * (wp + phases[0]).sin()
                + r.ps_piston[1] * (2.0 * wp + phases[1]).sin()
                + r.ps_piston[2] * (3.0 * wp + phases[2]).sin()
                + r.ps_shaft * (ws + phases[3]).sin());
        let pcp = x[P_CP] * (1.0 + r.pcp_piston * (wp + phases[4]).sin());
        let phi = params_low.swash_angle_rad(x[X_CP]) + r.phi_piston_rad * (wp + phases[5]).sin();
        for (value, tr, cal, out) in [
            (ps, s.ps, calibration[0], &mut ps_pa),
            (pcp, s.pcp, calibration[1], &mut pcp_pa),
            (phi, s.phi, calibration[2], &mut phi_rad),
        ] {
            let v = cal.gain * value + cal.offset + tr.noise_sigma * normal(&mut rng);
            out.push(quantise(v, tr, s.bits));
        }
    }
    Ok(RigLog {
        truth: RigTruth {
            serial: config.serial.clone(),
            seed: config.seed,
            mismatch: config.mismatch,
            spread: config.spread,
            factors,
            r_slope_m3_s_pa: params_low.r_slope_m3_s_pa,
            params_low,
            params_high,
            margin_shift,
            k_load_m2: k_load,
            steps,
            shaft_speed_rpm,
            sample_rate_hz: fs,
            duration_s,
            calibration,
            sensors: config.sensors,
            ripple: config.ripple,
            oil_temperature: config.oil_temperature,
            conductance_factor,
        },
        temperature_k: config.oil_temperature.map(|o| {
            // A thermocouple read to 0.1 °C.
            let last = time_s.len().saturating_sub(1).max(1) as f64;
            (0..time_s.len())
                .map(|i| {
                    let celsius = o.at(i as f64 / last) - crate::oil::CELSIUS_ZERO_K;
                    (celsius * 10.0).round() / 10.0 + crate::oil::CELSIUS_ZERO_K
                })
                .collect()
        }),
        time_s,
        ps_pa,
        pcp_pa,
        phi_rad,
    })
}

/// Clip to the transducer's range and round to the DAQ's levels.
#[cfg(feature = "solver")]
fn quantise(v: f64, tr: Transducer, bits: u32) -> f64 {
    let levels = f64::from((1u32 << bits) - 1);
    let lsb = (tr.max - tr.min) / levels;
    let code = ((v - tr.min) / lsb).round().clamp(0.0, levels);
    tr.min + code * lsb
}

impl RigLog {
    /// The log as the DAQ writes it: a short preamble, a header with units, one row per sample.
    pub fn to_csv(&self, dialect: DaqDialect, unit: PressureUnit) -> String {
        let (sep, comma) = match dialect {
            DaqDialect::Comma => (',', false),
            DaqDialect::SemicolonDecimalComma => (';', true),
            DaqDialect::Tab => ('\t', false),
        };
        let u = match unit {
            PressureUnit::Psi => "psi",
            PressureUnit::Bar => "bar",
            PressureUnit::Mpa => "MPa",
        };
        let mut header = match dialect {
            DaqDialect::Comma => format!("Time [s],Ps [{u}],Pcp [{u}],Swash angle [deg]"),
            DaqDialect::SemicolonDecimalComma => format!(
                "time_s;Pump pressure ({u});Control piston pressure ({u});Swashplate angle [°]"
            ),
            DaqDialect::Tab => format!("t [s]\tPs [{u}]\tPcp [{u}]\tswash_deg"),
        };
        let temperature = self.temperature_k.as_deref();
        if temperature.is_some() {
            header.push(sep);
            header.push_str(match dialect {
                DaqDialect::Comma => "Oil temperature [°C]",
                DaqDialect::SemicolonDecimalComma => "Öltemperatur (°C)",
                DaqDialect::Tab => "T_oil [°C]",
            });
        }
        let mut out = String::with_capacity(self.time_s.len() * 40 + 256);
        let _ = writeln!(out, "# PumpWatch virtual test rig");
        let _ = writeln!(out, "Serial: {}", self.truth.serial);
        let _ = writeln!(out, "Sample rate: {} Hz", self.truth.sample_rate_hz);
        let _ = writeln!(out, "{header}");
        let k = unit.per_pa();
        let d = unit.decimals();
        let point = if comma { ',' } else { '.' };
        let push = |out: &mut String, v: f64, decimals: usize, last: bool| {
            push_fixed(out, v, decimals, point);
            out.push(if last { '\n' } else { sep });
        };
        for i in 0..self.time_s.len() {
            push(&mut out, self.time_s[i], 6, false);
            push(&mut out, self.ps_pa[i] * k, d, false);
            push(&mut out, self.pcp_pa[i] * k, d, false);
            push(
                &mut out,
                self.phi_rad[i].to_degrees(),
                4,
                temperature.is_none(),
            );
            if let Some(t) = temperature {
                push(&mut out, t[i] - 273.15, 1, true);
            }
        }
        out
    }
}

/// `v` with `decimals` digits after the `point`, as `{v:.decimals$}` writes it (a leading `-`
/// for every negative value, `-0.00` included), but by integer formatting: `format!`'s exact
/// decimal expansion was 14 % of a spread calibration, which writes 1000 logs. The scaled value
/// is rounded in binary, so a value within an ulp of a half in the last digit may round the
/// other way: one unit in the last decimal, far below the DAQ's quantisation it stands for.
fn push_fixed(out: &mut String, v: f64, decimals: usize, point: char) {
    const POW10: [u64; 7] = [1, 10, 100, 1_000, 10_000, 100_000, 1_000_000];
    let scaled = (v.abs() * POW10.get(decimals).map_or(0.0, |&p| p as f64)).round();
    // Beyond 2^53 (or NaN, infinities, more decimals than the table): the exact path.
    if decimals >= POW10.len() || !(scaled < 9.0e15) {
        let start = out.len();
        let _ = write!(out, "{v:.decimals$}");
        if let Some(i) = out[start..].find('.') {
            let i = start + i;
            out.replace_range(i..i + 1, point.encode_utf8(&mut [0; 4]));
        }
        return;
    }
    if v.is_sign_negative() {
        out.push('-');
    }
    let n = scaled as u64;
    let unit = POW10[decimals];
    let mut digits = itoa::Buffer::new();
    out.push_str(digits.format(n / unit));
    if decimals > 0 {
        out.push(point);
        let fraction = digits.format(n % unit);
        out.extend(std::iter::repeat_n('0', decimals - fraction.len()));
        out.push_str(fraction);
    }
}

/// The oil's temperature during a rig test: linear from `start_k` at the first sample to
/// `end_k` at the last (equal for a constant temperature). The pump's laminar conductance is
/// stated at `reference_temperature_k` and scales as ν(T_ref)/ν(T).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OilTemperature {
    /// The oil.
    pub oil: Oil,
    /// Temperature at which the pump's R_slope is stated, K.
    pub reference_temperature_k: f64,
    /// Temperature at the first sample, K.
    pub start_k: f64,
    /// Temperature at the last sample, K.
    pub end_k: f64,
}

impl OilTemperature {
    fn validate(&self) -> Result<(), RigError> {
        self.oil.validate().map_err(|e| RigError::InvalidConfig {
            field: "oil_temperature.oil",
            reason: e.to_string(),
        })?;
        for (field, v) in [
            (
                "oil_temperature.reference_temperature_k",
                self.reference_temperature_k,
            ),
            ("oil_temperature.start_k", self.start_k),
            ("oil_temperature.end_k", self.end_k),
        ] {
            if !(crate::oil::MIN_TEMPERATURE_K..=crate::oil::MAX_TEMPERATURE_K).contains(&v) {
                return Err(RigError::InvalidConfig {
                    field,
                    reason: format!("must be a temperature in K (got {v})"),
                });
            }
        }
        Ok(())
    }

    /// A constant temperature.
    pub fn constant(oil: Oil, reference_temperature_k: f64, temperature_k: f64) -> Self {
        Self {
            oil,
            reference_temperature_k,
            start_k: temperature_k,
            end_k: temperature_k,
        }
    }

    /// The temperature a `fraction` (0 … 1) of the way through the log, K.
    pub fn at(&self, fraction: f64) -> f64 {
        self.start_k + (self.end_k - self.start_k) * fraction
    }

    /// ν(T_ref)/ν(T): what a conductance stated at the reference temperature is multiplied by at
    /// `temperature_k`, –.
    pub fn conductance_factor(&self, temperature_k: f64) -> f64 {
        1.0 / viscosity_ratio(&self.oil, temperature_k, self.reference_temperature_k)
    }
}

/// The steady-state leakage test of Appendix C.1 on the rig: Ps held at each level (ramps of
/// `ramp_s` between them), the case-drain flow `R_slope(T)·Ps + y_int` logged with noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LeakageTestConfig {
    /// The pump's true leakage factor Y_rslope (R_slope = Y · 5.965e-12 m³/(s·Pa), at the
    /// reference temperature when `oil_temperature` is given), –.
    pub r_slope_factor: f64,
    /// The intercept y_int (not scaled with temperature), m³/s (default 5.06e-6, Table C.1).
    pub y_int_m3_s: f64,
    /// Serial number written into the log.
    pub serial: String,
    /// Seed of every random draw.
    pub seed: u64,
    /// Pressure levels in order, Pa (default 1000 to 2800 psi by 200 psi, the thesis's).
    pub levels_pa: Vec<f64>,
    /// Time at each level, s (default 10).
    pub hold_s: f64,
    /// Ramp from one level to the next, s (default 0.5).
    pub ramp_s: f64,
    /// Sample rate, Hz (default 200).
    pub sample_rate_hz: f64,
    /// White noise on Ps, Pa (default σ 5 psi).
    pub ps_noise_sigma_pa: f64,
    /// Relative white noise on the flow, – (default σ 2 %).
    pub flow_noise_relative: f64,
    /// White noise on the temperature, K (default σ 0.05 K).
    pub temperature_noise_sigma_k: f64,
    /// The oil temperature; none (default): a constant conductance and no temperature column.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub oil_temperature: Option<OilTemperature>,
}

impl Default for LeakageTestConfig {
    fn default() -> Self {
        Self {
            r_slope_factor: 1.0,
            y_int_m3_s: 5.06e-6,
            serial: "RIG-0001".into(),
            seed: 1,
            levels_pa: (0..10)
                .map(|k| (1000.0 + 200.0 * f64::from(k)) * PSI_PA)
                .collect(),
            hold_s: 10.0,
            ramp_s: 0.5,
            sample_rate_hz: 200.0,
            ps_noise_sigma_pa: 5.0 * PSI_PA,
            flow_noise_relative: 0.02,
            temperature_noise_sigma_k: 0.05,
            oil_temperature: None,
        }
    }
}

/// A level of the rig's leakage test as it truly was.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LeakageTestLevel {
    /// Held pressure, Pa.
    pub pressure_pa: f64,
    /// When the hold starts, s.
    pub start_s: f64,
    /// When it ends, s.
    pub end_s: f64,
    /// True mean oil temperature over the hold, K (with an oil temperature).
    pub temperature_k: Option<f64>,
    /// True conductance at that mean temperature, m³/(s·Pa).
    pub r_slope_m3_s_pa: f64,
}

/// What the rig knows of a leakage test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LeakageTestTruth {
    /// Serial number.
    pub serial: String,
    /// Seed.
    pub seed: u64,
    /// The true conductance (at the reference temperature with an oil temperature),
    /// m³/(s·Pa).
    pub r_slope_m3_s_pa: f64,
    /// The true intercept, m³/s.
    pub y_int_m3_s: f64,
    /// The oil temperature, when given.
    pub oil_temperature: Option<OilTemperature>,
    /// The levels.
    pub levels: Vec<LeakageTestLevel>,
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
}

/// A recorded leakage test: the measured signals (SI) and the truth.
#[derive(Debug, Clone, PartialEq)]
pub struct LeakageTestLog {
    /// What the rig knows.
    pub truth: LeakageTestTruth,
    /// Sample times, s (uniform from 0).
    pub time_s: Vec<f64>,
    /// Measured Ps, Pa.
    pub ps_pa: Vec<f64>,
    /// Measured case-drain flow, m³/s.
    pub flow_m3_s: Vec<f64>,
    /// Measured oil temperature, K (with an oil temperature).
    pub temperature_k: Option<Vec<f64>>,
}

impl LeakageTestConfig {
    fn validate(&self) -> Result<(), RigError> {
        let bad = |field, reason: String| Err(RigError::InvalidConfig { field, reason });
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let non_negative = |v: f64| v.is_finite() && v >= 0.0;
        if !positive(self.r_slope_factor) {
            return bad(
                "r_slope_factor",
                format!("must be positive (got {})", self.r_slope_factor),
            );
        }
        if !self.y_int_m3_s.is_finite() {
            return bad(
                "y_int_m3_s",
                format!("must be finite (got {})", self.y_int_m3_s),
            );
        }
        if self.levels_pa.is_empty() || !self.levels_pa.iter().all(|&p| positive(p)) {
            return bad("levels_pa", "must be one or more positive pressures".into());
        }
        if !(positive(self.hold_s) && non_negative(self.ramp_s)) {
            return bad(
                "hold_s",
                format!(
                    "hold must be positive and ramp non-negative (got {} s, {} s)",
                    self.hold_s, self.ramp_s
                ),
            );
        }
        if !(1.0..=100_000.0).contains(&self.sample_rate_hz) {
            return bad(
                "sample_rate_hz",
                format!("must be 1 Hz to 100 kHz (got {} Hz)", self.sample_rate_hz),
            );
        }
        let samples =
            self.levels_pa.len() as f64 * (self.hold_s + self.ramp_s) * self.sample_rate_hz;
        if samples > 50e6 {
            return bad(
                "hold_s",
                format!("{samples:.0} samples is more than 50 million"),
            );
        }
        if !(non_negative(self.ps_noise_sigma_pa)
            && non_negative(self.flow_noise_relative)
            && non_negative(self.temperature_noise_sigma_k))
        {
            return bad(
                "ps_noise_sigma_pa",
                "noise levels must be non-negative".into(),
            );
        }
        if let Some(t) = &self.oil_temperature {
            t.validate()?;
        }
        Ok(())
    }
}

/// Run the rig's steady-state leakage test.
pub fn run_leakage_test(config: &LeakageTestConfig) -> Result<LeakageTestLog, RigError> {
    config.validate()?;
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let fs = config.sample_rate_hz;
    let r_slope = config.r_slope_factor * R_SLOPE_MEDIAN_M3_S_PA;
    let (hold, ramp) = (
        (config.hold_s * fs).round() as usize,
        (config.ramp_s * fs).round() as usize,
    );
    // The true pressure: the first level held from the start, each later one after a ramp.
    let mut target = Vec::new();
    let mut spans = Vec::new();
    for (k, &p) in config.levels_pa.iter().enumerate() {
        if k > 0 {
            let previous = config.levels_pa[k - 1];
            for j in 0..ramp {
                target.push(previous + (p - previous) * j as f64 / ramp as f64);
            }
        }
        let start = target.len();
        target.extend(std::iter::repeat_n(p, hold.max(1)));
        spans.push((start, target.len()));
    }
    let n = target.len();
    let fraction = |i: usize| {
        if n > 1 {
            i as f64 / (n - 1) as f64
        } else {
            0.0
        }
    };
    let temperature_true: Option<Vec<f64>> = config
        .oil_temperature
        .as_ref()
        .map(|t| (0..n).map(|i| t.at(fraction(i))).collect());
    let conductance = |i: usize| -> f64 {
        match (&config.oil_temperature, &temperature_true) {
            (Some(t), Some(temps)) => r_slope * t.conductance_factor(temps[i]),
            _ => r_slope,
        }
    };
    let mut time_s = Vec::with_capacity(n);
    let mut ps_pa = Vec::with_capacity(n);
    let mut flow_m3_s = Vec::with_capacity(n);
    let mut temperature_k = temperature_true.as_ref().map(|_| Vec::with_capacity(n));
    for (i, &p) in target.iter().enumerate() {
        time_s.push(i as f64 / fs);
        let q = conductance(i) * p + config.y_int_m3_s;
        ps_pa.push(p + config.ps_noise_sigma_pa * normal(&mut rng));
        flow_m3_s.push(q * (1.0 + config.flow_noise_relative * normal(&mut rng)));
        if let (Some(out), Some(temps)) = (temperature_k.as_mut(), &temperature_true) {
            out.push(temps[i] + config.temperature_noise_sigma_k * normal(&mut rng));
        }
    }
    let levels = spans
        .iter()
        .zip(&config.levels_pa)
        .map(|(&(a, b), &p)| {
            let temperature_k = temperature_true
                .as_ref()
                .map(|t| t[a..b].iter().sum::<f64>() / (b - a) as f64);
            let r = match (&config.oil_temperature, temperature_k) {
                (Some(o), Some(t)) => r_slope * o.conductance_factor(t),
                _ => r_slope,
            };
            LeakageTestLevel {
                pressure_pa: p,
                start_s: a as f64 / fs,
                end_s: b as f64 / fs,
                temperature_k,
                r_slope_m3_s_pa: r,
            }
        })
        .collect();
    Ok(LeakageTestLog {
        truth: LeakageTestTruth {
            serial: config.serial.clone(),
            seed: config.seed,
            r_slope_m3_s_pa: r_slope,
            y_int_m3_s: config.y_int_m3_s,
            oil_temperature: config.oil_temperature,
            levels,
            sample_rate_hz: fs,
        },
        time_s,
        ps_pa,
        flow_m3_s,
        temperature_k,
    })
}

impl LeakageTestLog {
    /// The log as a bench writes it: `Time [s],Ps [psi],Case drain flow [L/min]` and, with an
    /// oil temperature, `Temperature [°C]`; read it with `ReadOptions::for_leakage_fit()`.
    pub fn to_csv(&self) -> String {
        let mut out = String::with_capacity(self.time_s.len() * 36 + 128);
        let _ = writeln!(
            out,
            "# PumpWatch virtual test rig: steady-state leakage test"
        );
        let _ = writeln!(out, "Serial: {}", self.truth.serial);
        let _ = write!(out, "Time [s],Ps [psi],Case drain flow [L/min]");
        if self.temperature_k.is_some() {
            out.push_str(",Temperature [°C]");
        }
        out.push('\n');
        for i in 0..self.time_s.len() {
            let _ = write!(
                out,
                "{:.4},{:.2},{:.5}",
                self.time_s[i],
                self.ps_pa[i] / PSI_PA,
                self.flow_m3_s[i] * 60_000.0
            );
            if let Some(t) = &self.temperature_k {
                let _ = write!(out, ",{:.2}", t[i] - crate::oil::CELSIUS_ZERO_K);
            }
            out.push('\n');
        }
        out
    }
}

#[cfg(all(test, feature = "solver"))]
mod tests {
    use super::*;

    #[test]
    fn fixed_decimals_are_what_format_writes() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(31);
        let mut differ = 0;
        for n in 0..60_000 {
            let decimals = n % 7;
            let magnitude = 10f64.powi((n % 9) as i32 - 3);
            let v: f64 = rng.random_range(-1.0..1.0) * magnitude;
            let mut fast = String::new();
            push_fixed(&mut fast, v, decimals, '.');
            let exact = format!("{v:.decimals$}");
            if fast != exact {
                // Only a tie in the last decimal may round the other way, by one unit.
                let scaled = v.abs() * 10f64.powi(decimals as i32);
                let step = 10f64.powi(-(decimals as i32));
                let gap = (fast.parse::<f64>().unwrap() - exact.parse::<f64>().unwrap()).abs();
                assert!(
                    (scaled.fract() - 0.5).abs() < 1e-6 && (gap - step).abs() < step * 1e-6,
                    "{v} at {decimals}: {fast} against {exact}"
                );
                differ += 1;
            }
        }
        assert!(differ < 10, "{differ} of 60 000 differ");
        for (v, decimals, point, text) in [
            (-0.0001, 2, '.', "-0.00"),
            (1234.5678, 0, '.', "1235"),
            (-2.71849, 3, ',', "-2,718"),
            (0.05, 1, ',', "0,1"),
            (1e300, 2, ',', &format!("{:.2}", 1e300).replace('.', ",")),
            (f64::NAN, 2, '.', "NaN"),
        ] {
            let mut out = String::from("1.5;");
            push_fixed(&mut out, v, decimals, point);
            assert_eq!(out, format!("1.5;{text}"), "{v} at {decimals}");
        }
    }

    #[test]
    fn the_rig_levels_family_runs_from_the_model_through_typical_to_harsh_and_on() {
        let (none, typical, harsh) = (
            Mismatch::None.spec(),
            Mismatch::Typical.spec(),
            Mismatch::Harsh.spec(),
        );
        let family = SpreadFamily::rig_levels();
        assert_eq!(family.at(0.0), none);
        assert_eq!(family.at(1.0), typical);
        assert_eq!(family.at(2.0), harsh);
        let half = family.at(0.5);
        assert!((half.parameter_sigma - 0.01).abs() < 1e-15);
        assert_eq!(half.margin_shift, (-0.02, 0.0));
        // Between the levels the margin's range opens towards harsh's rise …
        let mid = family.at(1.5);
        assert!(
            (mid.margin_shift.0 + 0.06).abs() < 1e-12 && (mid.margin_shift.1 - 0.01).abs() < 1e-12
        );
        // … and past harsh it goes on the same way.
        let past = family.at(2.5);
        assert!((past.bulk_modulus_half_width - 0.25).abs() < 1e-12);
        assert!((past.margin_shift.1 - 0.03).abs() < 1e-12);
        assert!(past.validate().is_ok());
        assert_eq!(
            family.describe(),
            "from the model through typical and harsh"
        );
        let labels: Vec<String> = [0.5, 1.0, 1.5, 2.0, 2.5].map(|p| family.label(p)).into();
        assert_eq!(
            labels,
            [
                "0.50 × typical",
                "typical",
                "typical–harsh, 0.50 of the way",
                "harsh",
                "harsh and 0.50 past"
            ]
        );
    }

    #[test]
    fn one_level_is_that_level_scaled() {
        let harsh = Mismatch::Harsh.spec();
        let family = SpreadFamily::scaled(harsh);
        for s in [0.25, 0.5, 1.0, 1.25, 3.0] {
            let (a, b) = (family.at(s), harsh.scaled(s));
            assert!((a.parameter_sigma - b.parameter_sigma).abs() < 1e-15, "{s}");
            assert!(
                (a.margin_shift.0 - s * harsh.margin_shift.0).abs() < 1e-15,
                "{s}"
            );
        }
        assert_eq!(family.describe(), "× harsh");
        assert_eq!(family.label(0.25), "0.25 × harsh");
        assert_eq!(family.label(1.0), "harsh");
        assert_eq!(
            "rig-levels".parse::<NamedFamily>(),
            Ok(NamedFamily::RigLevels)
        );
        assert!(
            "wild"
                .parse::<NamedFamily>()
                .unwrap_err()
                .contains("rig-levels, typical or harsh")
        );
        // A family that shrinks past its last level leaves what the rig can draw: validate says so.
        let shrinking = SpreadFamily {
            levels: vec![harsh, Mismatch::Typical.spec()],
        };
        assert!(shrinking.at(4.0).validate().is_err());
    }

    #[test]
    fn a_spread_of_its_own_puts_one_levels_pump_on_anothers_instruments() {
        let config = |spread| RigConfig {
            steps: 1,
            sample_rate_hz: 1000.0,
            seed: 7,
            mismatch: Mismatch::Harsh,
            spread,
            ..RigConfig::default()
        };
        let harsh = run(&config(None)).unwrap().truth;
        let spread = MismatchSpec::pump_and_instruments(Mismatch::Harsh, Mismatch::None);
        let perfect = run(&config(Some(spread))).unwrap().truth;
        // The same harsh pump (its draws come first)…
        assert_eq!(perfect.factors, harsh.factors);
        assert_eq!(perfect.params_low, harsh.params_low);
        assert_eq!(perfect.margin_shift, harsh.margin_shift);
        // …read by perfect instruments, and the truth says so.
        assert!(harsh.calibration.iter().any(|c| c.gain != 1.0));
        for c in perfect.calibration {
            assert_eq!((c.gain, c.offset), (1.0, 0.0));
        }
        assert_eq!(perfect.spread, Some(spread));
        assert_eq!(harsh.spread, None);
    }

    #[test]
    fn a_spread_the_rig_cannot_draw_is_refused_by_field() {
        let mut spread = Mismatch::Typical.spec();
        spread.margin_shift = (0.02, -0.02);
        let config = RigConfig {
            spread: Some(spread),
            ..RigConfig::default()
        };
        let err = run(&config).unwrap_err().to_string();
        assert!(err.contains("spread.margin_shift"), "{err}");
        spread = Mismatch::Typical.spec();
        spread.gain_sigma = f64::NAN;
        let err = run(&RigConfig {
            spread: Some(spread),
            ..RigConfig::default()
        })
        .unwrap_err()
        .to_string();
        assert!(err.contains("spread.gain_sigma"), "{err}");
    }
}
