//! A second virtual rig, written apart from [`crate::rig`] and used only to validate: no
//! training set, no choice of a setting may be made on its logs (`docs/assessment.md`, "Which
//! estimator for a real pump"). It runs the same 7-state model ([`crate::model`]) but draws its
//! pumps from its own description of what a real pump of the type varies, and records them
//! through its own chain of instruments, so that an estimator tuned on the project's rig meets
//! logs it did not make.
//!
//! Its own structure: a log is four stages, each a plain value drawn from the seed and each
//! with its own nuisance switches ([`Nuisances`]), so that one nuisance can be switched on alone
//! (the bias study of `reproduce robustness`):
//!
//! 1. [`BenchPump`]: the pump. Every lumped constant of the compensator valve, the spool and the
//!    control piston ([`VALVE_CONSTANTS`]) uniform ±10 %, the bulk moduli ±10 %, the margin ±3 %
//!    (one value for the pump, before and after the step alike), y_int ±20 %.
//! 2. [`Drive`]: the shaft speed, 1740 rpm ± 20 rpm from log to log and wandering ±3 rpm within
//!    it (a slow sinusoid), the flow gain f_gain proportional to the speed (the geometric
//!    displacement per radian of swash is fixed; the flow per second follows the shaft).
//! 3. [`Schedule`]: the load valve. Every move is a linear ramp of the orifice over 2–5 ms
//!    (integrated as 10 constant sub-steps), and each plateau's load orifice is jittered so that
//!    its load pressure moves ±3 % from step to step.
//! 4. [`Instruments`]: per channel a gain N(1, 1 %), an offset (±30 kPa, ±0.1°) and a
//!    first-order transducer lag (0.2–1 ms for the pressures, 0.5–2 ms for the swash sensor);
//!    ripple at the piston frequency and its second and third harmonic and at the shaft frequency
//!    (amplitudes ±15 % around [`RIPPLE`], random phases, phase following the wandering speed);
//!    white noise; the sampling instants jittered (σ 1 % of the interval) while the time column
//!    says the nominal instant, single samples dropped (1 in 5000, never two in a row); a 14-bit
//!    ADC over 0–5000 psi and 0–25°.
//!
//! `typical` is that description; `harsh` widens every size ([`BenchLevel::sizes`]); `none` is
//! the nominal pump at 1740 rpm through ideal instruments (the ADC and a small noise kept).
//! Logs are written at 2 or 5 kHz in three CSV dialects of its own ([`BenchLog::to_csv`]).

use crate::model::{P_CP, P_S, PumpModel, State, X_CP};
use crate::params::{Factors, PumpParams};
use crate::scenario::StepTest;
use crate::solve::StiffSolver;
use crate::steady::steady_state;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha20Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;
use std::fmt::Write as _;

/// One psi, Pa.
const PSI: f64 = 6894.757293168;

/// The pump's lumped constants of the compensator valve, the spool and the control piston that
/// the bench varies (geometry — radii, overlaps, lever, travel — is machined and held).
pub const VALVE_CONSTANTS: [&str; 15] = [
    "cd",
    "ccc",
    "cdc",
    "m_ls_kg",
    "k_ls_n_m",
    "d_ls_n_s_m",
    "m_cp_kg",
    "m_bias_kg",
    "a_cp_m2",
    "b_m2",
    "c1_nm_rad",
    "k_bias_n_m",
    "f_bias_n",
    "k_ag_n_s_m",
    "c_cp_m4_pa_s",
];

fn valve_constant<'a>(p: &'a mut PumpParams, name: &str) -> Option<&'a mut f64> {
    Some(match name {
        "cd" => &mut p.cd,
        "ccc" => &mut p.ccc,
        "cdc" => &mut p.cdc,
        "m_ls_kg" => &mut p.m_ls_kg,
        "k_ls_n_m" => &mut p.k_ls_n_m,
        "d_ls_n_s_m" => &mut p.d_ls_n_s_m,
        "m_cp_kg" => &mut p.m_cp_kg,
        "m_bias_kg" => &mut p.m_bias_kg,
        "a_cp_m2" => &mut p.a_cp_m2,
        "b_m2" => &mut p.b_m2,
        "c1_nm_rad" => &mut p.c1_nm_rad,
        "k_bias_n_m" => &mut p.k_bias_n_m,
        "f_bias_n" => &mut p.f_bias_n,
        "k_ag_n_s_m" => &mut p.k_ag_n_s_m,
        "c_cp_m4_pa_s" => &mut p.c_cp_m4_pa_s,
        _ => return None,
    })
}

/// Ripple at the nominal amplitudes: P_s at 1×, 2×, 3× the piston frequency and at the shaft
/// frequency (fractions of P_s), P_cp at 1× and 2× the piston frequency (fractions of P_cp), φ at
/// the piston frequency (rad).
pub const RIPPLE: Ripple = Ripple {
    ps: [0.012, 0.005, 0.002, 0.003],
    pcp: [0.006, 0.002],
    phi_rad: 0.03 * std::f64::consts::PI / 180.0,
};

/// Ripple amplitudes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ripple {
    /// P_s: piston 1×, 2×, 3×, shaft; fractions of P_s.
    pub ps: [f64; 4],
    /// P_cp: piston 1×, 2×; fractions of P_cp.
    pub pcp: [f64; 2],
    /// φ at the piston frequency, rad.
    pub phi_rad: f64,
}

/// How far the bench's pumps and instruments are from the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BenchLevel {
    /// The nominal pump, ideal instruments (ADC and small noise kept).
    None,
    /// The bench's description of a real pump and a careful rig.
    Typical,
    /// Everything wider.
    Harsh,
}

/// The sizes of everything the bench draws.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sizes {
    /// Relative half-width of the uniform draws of [`VALVE_CONSTANTS`], –.
    pub valve_half_width: f64,
    /// Relative half-width of the bulk moduli, –.
    pub bulk_half_width: f64,
    /// Relative half-width of the pump's margin, –.
    pub margin_half_width: f64,
    /// Relative half-width of y_int, –.
    pub y_int_half_width: f64,
    /// Half-width of the log's mean speed around nominal, rev/min.
    pub speed_half_width_rpm: f64,
    /// Amplitude of the speed's wander within a log, rev/min.
    pub speed_wander_rpm: f64,
    /// σ of the transducer gains, –.
    pub gain_sigma: f64,
    /// Half-width of the pressure offsets, Pa.
    pub pressure_offset_pa: f64,
    /// Half-width of the angle offset, rad.
    pub angle_offset_rad: f64,
    /// Pressure transducers' time constant range, s.
    pub pressure_lag_s: (f64, f64),
    /// Swash sensor's time constant range, s.
    pub angle_lag_s: (f64, f64),
    /// Relative half-width of each ripple amplitude, –.
    pub ripple_half_width: f64,
    /// Duration range of a valve ramp, s.
    pub ramp_s: (f64, f64),
    /// Relative half-width of a plateau's load pressure from step to step, –.
    pub plateau_half_width: f64,
    /// σ of the sampling instant, fraction of the sample interval.
    pub clock_jitter: f64,
    /// Probability that a sample is dropped.
    pub drop_rate: f64,
    /// White noise of the pressures, Pa, and of the angle, rad.
    pub noise: (f64, f64),
}

impl BenchLevel {
    /// The sizes of this level.
    pub fn sizes(self) -> Sizes {
        let typical = Sizes {
            valve_half_width: 0.10,
            bulk_half_width: 0.10,
            margin_half_width: 0.03,
            y_int_half_width: 0.20,
            speed_half_width_rpm: 20.0,
            speed_wander_rpm: 3.0,
            gain_sigma: 0.01,
            pressure_offset_pa: 30e3,
            angle_offset_rad: 0.1f64.to_radians(),
            pressure_lag_s: (0.2e-3, 1.0e-3),
            angle_lag_s: (0.5e-3, 2.0e-3),
            ripple_half_width: 0.15,
            ramp_s: (2e-3, 5e-3),
            plateau_half_width: 0.03,
            clock_jitter: 0.01,
            drop_rate: 2e-4,
            noise: (0.015e6, 0.015f64.to_radians()),
        };
        match self {
            Self::Typical => typical,
            Self::Harsh => Sizes {
                valve_half_width: 0.15,
                bulk_half_width: 0.20,
                margin_half_width: 0.05,
                y_int_half_width: 0.30,
                speed_half_width_rpm: 35.0,
                speed_wander_rpm: 6.0,
                gain_sigma: 0.02,
                pressure_offset_pa: 70e3,
                angle_offset_rad: 0.2f64.to_radians(),
                pressure_lag_s: (0.5e-3, 2.0e-3),
                angle_lag_s: (1.0e-3, 3.0e-3),
                ripple_half_width: 0.30,
                ramp_s: (3e-3, 8e-3),
                plateau_half_width: 0.05,
                clock_jitter: 0.02,
                drop_rate: 5e-4,
                noise: (0.03e6, 0.03f64.to_radians()),
            },
            Self::None => Sizes {
                valve_half_width: 0.0,
                bulk_half_width: 0.0,
                margin_half_width: 0.0,
                y_int_half_width: 0.0,
                speed_half_width_rpm: 0.0,
                speed_wander_rpm: 0.0,
                gain_sigma: 0.0,
                pressure_offset_pa: 0.0,
                angle_offset_rad: 0.0,
                pressure_lag_s: (0.0, 0.0),
                angle_lag_s: (0.0, 0.0),
                ripple_half_width: 0.0,
                ramp_s: (0.0, 0.0),
                plateau_half_width: 0.0,
                clock_jitter: 0.0,
                drop_rate: 0.0,
                noise: (0.005e6, 0.005f64.to_radians()),
            },
        }
    }
}

/// Which nuisances are on (each can be switched on alone; what is off is the model's or an ideal
/// instrument's).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Nuisances {
    /// The valve, spool and control-piston constants.
    pub valve_constants: bool,
    /// The bulk moduli.
    pub bulk_moduli: bool,
    /// The pump's margin.
    pub margin: bool,
    /// y_int.
    pub y_int: bool,
    /// Shaft speed and the flow gain that follows it.
    pub speed: bool,
    /// Transducer gains.
    pub sensor_gain: bool,
    /// Transducer offsets.
    pub sensor_offset: bool,
    /// Transducer lag.
    pub lag: bool,
    /// Ripple (without it, also no shaft or piston line in the spectrum).
    pub ripple: bool,
    /// Valve ramps (without them the valve switches at once).
    pub valve_ramp: bool,
    /// Plateau jitter.
    pub plateau_jitter: bool,
    /// Sample-clock jitter and dropped samples.
    pub clock: bool,
}

impl Default for Nuisances {
    fn default() -> Self {
        Self::ALL
    }
}

impl Nuisances {
    /// Everything on.
    pub const ALL: Self = Self {
        valve_constants: true,
        bulk_moduli: true,
        margin: true,
        y_int: true,
        speed: true,
        sensor_gain: true,
        sensor_offset: true,
        lag: true,
        ripple: true,
        valve_ramp: true,
        plateau_jitter: true,
        clock: true,
    };
    /// Everything off.
    pub const NONE: Self = Self {
        valve_constants: false,
        bulk_moduli: false,
        margin: false,
        y_int: false,
        speed: false,
        sensor_gain: false,
        sensor_offset: false,
        lag: false,
        ripple: false,
        valve_ramp: false,
        plateau_jitter: false,
        clock: false,
    };

    /// The names of the switches, in order, for a study's rows.
    pub const NAMES: [&'static str; 12] = [
        "valve_constants",
        "bulk_moduli",
        "margin",
        "y_int",
        "speed",
        "sensor_gain",
        "sensor_offset",
        "lag",
        "ripple",
        "valve_ramp",
        "plateau_jitter",
        "clock",
    ];

    /// The switches on in either.
    pub fn or(self, other: Self) -> Self {
        let mut out = self;
        for name in Self::NAMES {
            let on = *other.clone().switch(name).expect("listed");
            let slot = out.switch(name).expect("listed");
            *slot = *slot || on;
        }
        out
    }

    /// Only the switch `name` on (one of [`Self::NAMES`]).
    pub fn only(name: &str) -> Option<Self> {
        let mut n = Self::NONE;
        *n.switch(name)? = true;
        Some(n)
    }

    fn switch(&mut self, name: &str) -> Option<&mut bool> {
        Some(match name {
            "valve_constants" => &mut self.valve_constants,
            "bulk_moduli" => &mut self.bulk_moduli,
            "margin" => &mut self.margin,
            "y_int" => &mut self.y_int,
            "speed" => &mut self.speed,
            "sensor_gain" => &mut self.sensor_gain,
            "sensor_offset" => &mut self.sensor_offset,
            "lag" => &mut self.lag,
            "ripple" => &mut self.ripple,
            "valve_ramp" => &mut self.valve_ramp,
            "plateau_jitter" => &mut self.plateau_jitter,
            "clock" => &mut self.clock,
            _ => return None,
        })
    }
}

/// One bench log to make.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BenchConfig {
    /// The pump's true leakage factor Y_rslope, –.
    pub r_slope_factor: f64,
    /// Seed of every draw.
    pub seed: u64,
    /// The level.
    pub level: BenchLevel,
    /// The nuisances switched on (of the level's sizes).
    pub nuisances: Nuisances,
    /// Rising load steps (each followed by a falling one).
    pub rising_steps: usize,
    /// Sample rate, Hz (the bench's DAQ runs at 2 or 5 kHz).
    pub sample_rate_hz: f64,
    /// The type's nominal pump.
    pub nominal: PumpParams,
    /// The type's test circuit (load orifices, solver).
    pub test: StepTest,
}

impl Default for BenchConfig {
    fn default() -> Self {
        Self {
            r_slope_factor: 1.0,
            seed: 1,
            level: BenchLevel::Typical,
            nuisances: Nuisances::ALL,
            rising_steps: 4,
            sample_rate_hz: 5000.0,
            nominal: PumpParams::default(),
            test: StepTest::default(),
        }
    }
}

/// The drawn pump.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchPump {
    /// Its parameters at the nominal speed.
    pub params: PumpParams,
    /// Its true factors.
    pub factors: Factors,
}

/// The shaft: mean speed and its wander.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Drive {
    /// Mean speed over the log, rev/min.
    pub mean_rpm: f64,
    /// Wander amplitude, rev/min.
    pub wander_rpm: f64,
    /// Wander frequency, Hz.
    pub wander_hz: f64,
    /// Wander phase, rad.
    pub wander_phase: f64,
}

impl Drive {
    /// Speed at `t`, rev/min.
    pub fn rpm(&self, t: f64) -> f64 {
        self.mean_rpm + self.wander_rpm * (TAU * self.wander_hz * t + self.wander_phase).sin()
    }

    /// Shaft revolutions from 0 to `t` (the integral of the speed), –.
    pub fn revolutions(&self, t: f64) -> f64 {
        let w = TAU * self.wander_hz;
        let wander = if w > 0.0 {
            self.wander_rpm * (self.wander_phase.cos() - (w * t + self.wander_phase).cos()) / w
        } else {
            0.0
        };
        (self.mean_rpm * t + wander) / 60.0
    }
}

/// A valve move: from one load orifice to the next over a ramp.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ValveMove {
    /// Start of the ramp, s.
    pub start_s: f64,
    /// Its duration, s (0: a switch).
    pub ramp_s: f64,
    /// The load orifice after the move, m².
    pub k_load_m2: f64,
    /// True for a rising (load-up) step.
    pub rising: bool,
}

/// The load valve's moves over a log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    /// The orifice before the first move, m².
    pub initial_k_load_m2: f64,
    /// The moves, in time order.
    pub moves: Vec<ValveMove>,
    /// Log length, s.
    pub duration_s: f64,
}

/// One channel's transducer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Transducer {
    /// Gain, –.
    pub gain: f64,
    /// Offset, SI unit.
    pub offset: f64,
    /// First-order time constant, s.
    pub lag_s: f64,
    /// White-noise σ, SI unit.
    pub noise: f64,
    /// ADC range, SI unit.
    pub range: (f64, f64),
}

/// The instruments.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Instruments {
    /// P_s, P_cp, φ.
    pub channels: [Transducer; 3],
    /// Ripple amplitudes of this log.
    pub ripple: Ripple,
    /// Ripple phases: P_s 4, P_cp 2, φ 1, rad.
    pub phases: [f64; 7],
    /// σ of the sampling instant, s.
    pub clock_jitter_s: f64,
    /// Probability of a dropped sample.
    pub drop_rate: f64,
    /// ADC bits.
    pub bits: u32,
}

/// What the bench knows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchTruth {
    /// The config.
    pub config: BenchConfig,
    /// The pump.
    pub pump: BenchPump,
    /// The shaft.
    pub drive: Drive,
    /// The valve.
    pub schedule: Schedule,
    /// The instruments.
    pub instruments: Instruments,
}

/// A bench log: the recorded rows and the truth.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchLog {
    /// What the bench knows.
    pub truth: BenchTruth,
    /// The time column as the DAQ writes it (nominal instants, dropped rows missing), s.
    pub time_s: Vec<f64>,
    /// P_s, Pa; P_cp, Pa; φ, rad (as the ADC coded them).
    pub channels: [Vec<f64>; 3],
}

/// The bench could not make its log.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BenchError {
    /// A config field is unusable.
    #[error("bench config field `{field}` {reason}")]
    InvalidConfig {
        /// The field.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The pump has no steady state or the integrator failed.
    #[error("bench simulation failed: {0}")]
    Simulation(String),
}

/// Uniform on `centre ± half`.
fn around(rng: &mut ChaCha20Rng, centre: f64, half: f64) -> f64 {
    if half > 0.0 {
        centre + half * (2.0 * rng.random::<f64>() - 1.0)
    } else {
        centre
    }
}

/// Uniform on `[lo, hi]`.
fn between(rng: &mut ChaCha20Rng, (lo, hi): (f64, f64)) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// Standard normal (Box–Muller: the bench keeps to its own draws).
fn gauss(rng: &mut ChaCha20Rng) -> f64 {
    let u: f64 = rng.random::<f64>().max(1e-300);
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (TAU * v).cos()
}

impl BenchConfig {
    fn validate(&self) -> Result<(), BenchError> {
        let bad = |field, reason: String| Err(BenchError::InvalidConfig { field, reason });
        if !(self.r_slope_factor.is_finite() && self.r_slope_factor > 0.0) {
            return bad(
                "r_slope_factor",
                format!("must be a positive factor (got {})", self.r_slope_factor),
            );
        }
        if !(self.sample_rate_hz.is_finite() && (1000.0..=50_000.0).contains(&self.sample_rate_hz))
        {
            return bad(
                "sample_rate_hz",
                format!("must be 1–50 kHz (got {} Hz)", self.sample_rate_hz),
            );
        }
        if !(1..=50).contains(&self.rising_steps) {
            return bad(
                "rising_steps",
                format!("must be 1–50 (got {})", self.rising_steps),
            );
        }
        self.nominal
            .validate()
            .map_err(|e| BenchError::Simulation(e.to_string()))
    }

    /// Stage 1: the pump.
    fn draw_pump(&self, rng: &mut ChaCha20Rng, s: &Sizes) -> BenchPump {
        let on = self.nuisances;
        let b = if on.bulk_moduli {
            s.bulk_half_width
        } else {
            0.0
        };
        let factors = Factors {
            r_slope: self.r_slope_factor,
            beta_ps: around(rng, 1.0, b),
            beta_l: around(rng, 1.0, b),
            beta_cp: around(rng, 1.0, b),
        };
        let mut params = self.nominal.with_factors(&factors);
        // Every constant draws, switched on or not, so that switching one group on alone
        // gives that group the values it has with everything on.
        for name in VALVE_CONSTANTS {
            let f = around(rng, 1.0, s.valve_half_width);
            if on.valve_constants {
                *valve_constant(&mut params, name).expect("listed") *= f;
            }
        }
        let margin = around(rng, 1.0, s.margin_half_width);
        let y_int = around(rng, 1.0, s.y_int_half_width);
        if on.margin {
            params.p_margin_pa *= margin;
        }
        if on.y_int {
            params.y_int_m3_s *= y_int;
        }
        BenchPump { params, factors }
    }

    /// Stage 2: the shaft.
    fn draw_drive(&self, rng: &mut ChaCha20Rng, s: &Sizes) -> Drive {
        let mean = around(rng, self.nominal.shaft_speed_rpm, s.speed_half_width_rpm);
        let wander = between(rng, (0.0, s.speed_wander_rpm));
        let hz = between(rng, (0.1, 0.5));
        let phase = between(rng, (0.0, TAU));
        if self.nuisances.speed {
            Drive {
                mean_rpm: mean,
                wander_rpm: wander,
                wander_hz: hz,
                wander_phase: phase,
            }
        } else {
            Drive {
                mean_rpm: self.nominal.shaft_speed_rpm,
                wander_rpm: 0.0,
                wander_hz: 0.0,
                wander_phase: 0.0,
            }
        }
    }

    /// Stage 3: the valve.
    fn draw_schedule(&self, rng: &mut ChaCha20Rng, s: &Sizes) -> Schedule {
        let on = self.nuisances;
        let mut moves = Vec::new();
        let mut t = between(rng, (0.9, 1.1));
        for i in 0..2 * self.rising_steps {
            let rising = i.is_multiple_of(2);
            let nominal = if rising {
                self.test.k_load_after_m2
            } else {
                self.test.k_load_before_m2
            };
            // The load pressure goes as (Q/K)²: a relative level change u is K·(1 + u)^(−½).
            let u = around(rng, 0.0, s.plateau_half_width);
            let ramp = between(rng, s.ramp_s);
            moves.push(ValveMove {
                start_s: t,
                ramp_s: if on.valve_ramp { ramp } else { 0.0 },
                k_load_m2: if on.plateau_jitter {
                    nominal / (1.0 + u).sqrt()
                } else {
                    nominal
                },
                rising,
            });
            t += between(rng, (1.05, 1.35));
        }
        Schedule {
            initial_k_load_m2: self.test.k_load_before_m2,
            duration_s: t - 0.25,
            moves,
        }
    }

    /// Stage 4: the instruments.
    fn draw_instruments(&self, rng: &mut ChaCha20Rng, s: &Sizes) -> Instruments {
        let on = self.nuisances;
        let pressure_range = (0.0, 5000.0 * PSI);
        let angle_range = (0.0, 25f64.to_radians());
        let channel = |rng: &mut ChaCha20Rng, offset: f64, lag: (f64, f64), noise, range| {
            let g = 1.0 + s.gain_sigma * gauss(rng);
            let o = around(rng, 0.0, offset);
            let l = between(rng, lag);
            Transducer {
                gain: if on.sensor_gain { g } else { 1.0 },
                offset: if on.sensor_offset { o } else { 0.0 },
                lag_s: if on.lag { l } else { 0.0 },
                noise,
                range,
            }
        };
        let channels = [
            channel(
                rng,
                s.pressure_offset_pa,
                s.pressure_lag_s,
                s.noise.0,
                pressure_range,
            ),
            channel(
                rng,
                s.pressure_offset_pa,
                s.pressure_lag_s,
                s.noise.0,
                pressure_range,
            ),
            channel(
                rng,
                s.angle_offset_rad,
                s.angle_lag_s,
                s.noise.1,
                angle_range,
            ),
        ];
        let mut amp = |a: f64| {
            let f = around(rng, 1.0, s.ripple_half_width);
            if on.ripple { a * f } else { 0.0 }
        };
        let ripple = Ripple {
            ps: RIPPLE.ps.map(&mut amp),
            pcp: RIPPLE.pcp.map(&mut amp),
            phi_rad: amp(RIPPLE.phi_rad),
        };
        let phases = std::array::from_fn(|_| between(rng, (0.0, TAU)));
        let dt = 1.0 / self.sample_rate_hz;
        Instruments {
            channels,
            ripple,
            phases,
            clock_jitter_s: if on.clock { s.clock_jitter * dt } else { 0.0 },
            drop_rate: if on.clock { s.drop_rate } else { 0.0 },
            bits: 14,
        }
    }
}

/// The true states at `times` (increasing): the pump through the schedule, the flow gain at the
/// drive's speed (constant over each constant-orifice piece, taken at its start).
fn simulate(
    pump: &BenchPump,
    drive: &Drive,
    schedule: &Schedule,
    nominal_rpm: f64,
    solver: &dyn StiffSolver,
    times: &[f64],
) -> Result<Vec<State>, BenchError> {
    // Pieces of constant orifice: (start, K_load); a ramp is 10 equal sub-steps at the mid-values.
    const SUBSTEPS: usize = 10;
    let mut pieces: Vec<(f64, f64)> = Vec::new();
    let mut k = schedule.initial_k_load_m2;
    for m in &schedule.moves {
        if m.ramp_s > 0.0 {
            for j in 0..SUBSTEPS {
                let a = (j as f64 + 0.5) / SUBSTEPS as f64;
                pieces.push((
                    m.start_s + m.ramp_s * j as f64 / SUBSTEPS as f64,
                    k + a * (m.k_load_m2 - k),
                ));
            }
        } else {
            pieces.push((m.start_s, m.k_load_m2));
        }
        k = m.k_load_m2;
    }
    let at_speed = |t: f64| {
        let mut p = pump.params.clone();
        p.f_gain_m3_s_rad *= drive.rpm(t) / nominal_rpm;
        p
    };
    let sim = |e: String| BenchError::Simulation(e);
    let first = PumpModel::new(&at_speed(0.0), schedule.initial_k_load_m2);
    let mut x = steady_state(&first).map_err(|e| sim(e.to_string()))?.state;
    let mut out: Vec<State> = Vec::with_capacity(times.len());
    let mut i = 0;
    let first_start = pieces.first().map_or(f64::INFINITY, |p| p.0);
    while i < times.len() && times[i] <= first_start {
        out.push(x);
        i += 1;
    }
    for (j, &(start, k_load)) in pieces.iter().enumerate() {
        let end = pieces.get(j + 1).map_or(f64::INFINITY, |p| p.0);
        let model = PumpModel::new(&at_speed(start), k_load);
        let mut want: Vec<f64> = Vec::new();
        while i < times.len() && times[i] <= end {
            want.push(times[i]);
            i += 1;
        }
        let end_needed = end.is_finite() && want.last() != Some(&end);
        if end_needed {
            want.push(end);
        }
        if want.is_empty() {
            continue;
        }
        solver
            .integrate(&model, &x, start, &want, &mut out)
            .map_err(|e| sim(format!("valve piece at {start:.4} s: {e}")))?;
        x = *out.last().expect("asked for");
        if end_needed {
            out.pop();
        }
    }
    Ok(out)
}

/// Make one bench log.
pub fn run(config: &BenchConfig) -> Result<BenchLog, BenchError> {
    config.validate()?;
    let sizes = config.level.sizes();
    // One stream per stage, so that switching a nuisance off leaves the others' draws alone.
    let stream = |stage: u64| {
        let mut r = ChaCha20Rng::seed_from_u64(config.seed);
        r.set_stream(stage);
        r
    };
    let pump = config.draw_pump(&mut stream(1), &sizes);
    let drive = config.draw_drive(&mut stream(2), &sizes);
    let schedule = config.draw_schedule(&mut stream(3), &sizes);
    let instruments = config.draw_instruments(&mut stream(4), &sizes);
    let mut rng = stream(5);

    // The sampling instants: nominal k·Δt, jittered; some dropped (never two in a row).
    let dt = 1.0 / config.sample_rate_hz;
    let n = (schedule.duration_s / dt).floor() as usize + 1;
    let mut nominal_t = Vec::with_capacity(n);
    let mut actual_t = Vec::with_capacity(n);
    let mut dropped_last = false;
    for k in 0..n {
        let drop =
            k > 0 && k + 1 < n && !dropped_last && rng.random::<f64>() < instruments.drop_rate;
        let jitter = instruments.clock_jitter_s * gauss(&mut rng);
        dropped_last = drop;
        if drop {
            continue;
        }
        nominal_t.push(k as f64 * dt);
        actual_t.push((k as f64 * dt + jitter).max(0.0));
    }
    // Jitter may reorder neighbours by a hair only when σ ≥ Δt/2; keep the instants increasing.
    for k in 1..actual_t.len() {
        if actual_t[k] <= actual_t[k - 1] {
            actual_t[k] = actual_t[k - 1] + 1e-9;
        }
    }
    let states = simulate(
        &pump,
        &drive,
        &schedule,
        config.nominal.shaft_speed_rpm,
        &config.test.solver,
        &actual_t,
    )?;

    // The physical quantities at the sensors, with ripple.
    let r = instruments.ripple;
    let ph = instruments.phases;
    let pistons = f64::from(pump.params.n_pistons);
    let mut truth_signals: [Vec<f64>; 3] = Default::default();
    for (t, x) in actual_t.iter().zip(&states) {
        let shaft = TAU * drive.revolutions(*t);
        let piston = pistons * shaft;
        let ps = x[P_S]
            * (1.0
                + r.ps[0] * (piston + ph[0]).sin()
                + r.ps[1] * (2.0 * piston + ph[1]).sin()
                + r.ps[2] * (3.0 * piston + ph[2]).sin()
                + r.ps[3] * (shaft + ph[3]).sin());
        let pcp = x[P_CP]
            * (1.0 + r.pcp[0] * (piston + ph[4]).sin() + r.pcp[1] * (2.0 * piston + ph[5]).sin());
        let phi = pump.params.swash_angle_rad(x[X_CP]) + r.phi_rad * (piston + ph[6]).sin();
        truth_signals[0].push(ps);
        truth_signals[1].push(pcp);
        truth_signals[2].push(phi);
    }

    // Each transducer: first-order lag (exact for a signal held over each interval), gain,
    // offset, noise, ADC.
    let mut channels: [Vec<f64>; 3] = Default::default();
    let levels = f64::from((1u32 << instruments.bits) - 1);
    for (c, tr) in instruments.channels.iter().enumerate() {
        let input = &truth_signals[c];
        let mut y = input[0];
        let lsb = (tr.range.1 - tr.range.0) / levels;
        let out = &mut channels[c];
        out.reserve(input.len());
        for k in 0..input.len() {
            if tr.lag_s > 0.0 && k > 0 {
                let h = actual_t[k] - actual_t[k - 1];
                let a = (-h / tr.lag_s).exp();
                y = a * y + (1.0 - a) * input[k];
            } else {
                y = input[k];
            }
            let v = tr.gain * y + tr.offset + tr.noise * gauss(&mut rng);
            let code = ((v - tr.range.0) / lsb).round().clamp(0.0, levels);
            out.push(tr.range.0 + code * lsb);
        }
    }
    Ok(BenchLog {
        truth: BenchTruth {
            config: config.clone(),
            pump,
            drive,
            schedule,
            instruments,
        },
        time_s: nominal_t,
        channels,
    })
}

/// How the bench's DAQ writes its CSV.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BenchDialect {
    /// Milliseconds, kPa, comma-separated.
    MillisecondsKpa,
    /// Seconds, bar, semicolon-separated with decimal commas, swash in degrees.
    SecondsBarSemicolon,
    /// Seconds, psi, tab-separated, with the pump-pressure column last.
    SecondsPsiTab,
}

impl BenchDialect {
    /// The three, in turn by log.
    pub const ALL: [Self; 3] = [
        Self::MillisecondsKpa,
        Self::SecondsBarSemicolon,
        Self::SecondsPsiTab,
    ];
}

impl BenchLog {
    /// The log as the bench's DAQ writes it.
    pub fn to_csv(&self, dialect: BenchDialect) -> String {
        let [ps, pcp, phi] = &self.channels;
        let mut out = String::with_capacity(self.time_s.len() * 48 + 256);
        match dialect {
            BenchDialect::MillisecondsKpa => {
                let _ = writeln!(
                    out,
                    "Time (ms),Pump pressure (kPa),Control pressure (kPa),Swash angle (deg)"
                );
                for k in 0..self.time_s.len() {
                    let _ = writeln!(
                        out,
                        "{:.3},{:.1},{:.1},{:.4}",
                        self.time_s[k] * 1e3,
                        ps[k] / 1e3,
                        pcp[k] / 1e3,
                        phi[k].to_degrees()
                    );
                }
            }
            BenchDialect::SecondsBarSemicolon => {
                let _ = writeln!(out, "Zeit [s];P_s [bar];P_cp [bar];Swashplate angle [deg]");
                for k in 0..self.time_s.len() {
                    let line = format!(
                        "{:.6};{:.3};{:.3};{:.4}",
                        self.time_s[k],
                        ps[k] / 1e5,
                        pcp[k] / 1e5,
                        phi[k].to_degrees()
                    );
                    let _ = writeln!(out, "{}", line.replace('.', ","));
                }
            }
            BenchDialect::SecondsPsiTab => {
                let _ = writeln!(out, "t [s]\tPcp [psi]\tphi [deg]\tPs [psi]");
                for k in 0..self.time_s.len() {
                    let _ = writeln!(
                        out,
                        "{:.6}\t{:.2}\t{:.4}\t{:.2}",
                        self.time_s[k],
                        pcp[k] / PSI,
                        phi[k].to_degrees(),
                        ps[k] / PSI
                    );
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn switches_leave_the_other_draws_alone() {
        let all = run(&BenchConfig {
            rising_steps: 1,
            ..BenchConfig::default()
        })
        .unwrap();
        let speed = run(&BenchConfig {
            rising_steps: 1,
            nuisances: Nuisances::only("speed").unwrap(),
            ..BenchConfig::default()
        })
        .unwrap();
        assert_eq!(all.truth.drive, speed.truth.drive);
        assert_ne!(all.truth.pump.params, speed.truth.pump.params);
        assert_eq!(speed.truth.pump.params.cd, PumpParams::default().cd);
        assert!((all.truth.drive.mean_rpm - 1740.0).abs() <= 20.0);
    }

    #[test]
    fn the_flow_gain_follows_the_speed() {
        // The nominal pump at a higher speed delivers the same load flow at a smaller angle.
        let slow = BenchConfig {
            rising_steps: 1,
            nuisances: Nuisances::NONE,
            level: BenchLevel::None,
            ..BenchConfig::default()
        };
        let log_slow = run(&slow).unwrap();
        let pump = BenchPump {
            params: PumpParams::default(),
            factors: Factors {
                r_slope: 1.0,
                beta_ps: 1.0,
                beta_l: 1.0,
                beta_cp: 1.0,
            },
        };
        let drive = |rpm| Drive {
            mean_rpm: rpm,
            wander_rpm: 0.0,
            wander_hz: 0.0,
            wander_phase: 0.0,
        };
        let schedule = Schedule {
            initial_k_load_m2: 3.939e-6,
            moves: vec![],
            duration_s: 0.1,
        };
        let solver = crate::solve::SolverConfig::default();
        let at = |rpm| {
            let x = simulate(&pump, &drive(rpm), &schedule, 1740.0, &solver, &[0.0]).unwrap()[0];
            pump.params.swash_angle_rad(x[X_CP])
        };
        let ratio = at(1760.0) / at(1740.0);
        assert!((ratio - 1740.0 / 1760.0).abs() < 2e-3, "{ratio}");
        assert!(!log_slow.time_s.is_empty());
    }

    #[test]
    fn a_log_reads_back_in_every_dialect() {
        let log = run(&BenchConfig {
            rising_steps: 1,
            sample_rate_hz: 2000.0,
            ..BenchConfig::default()
        })
        .unwrap();
        for d in BenchDialect::ALL {
            let csv = log.to_csv(d);
            let read = crate::log::read_log("b.csv", csv.as_bytes(), &Default::default())
                .unwrap_or_else(|e| panic!("{d:?}: {e}"));
            assert!((read.sample_rate_hz - 2000.0).abs() < 1.0, "{d:?}");
            let ps = read.get(crate::log::Channel::Ps).unwrap();
            assert!(ps.iter().cloned().fold(0.0, f64::max) > 12e6, "{d:?}");
        }
    }

    #[test]
    fn the_speed_is_found_from_the_piston_line_and_every_step_is_usable() {
        let log = run(&BenchConfig {
            rising_steps: 2,
            seed: 7,
            ..BenchConfig::default()
        })
        .unwrap();
        let csv = log.to_csv(BenchDialect::SecondsPsiTab);
        let read = crate::log::read_log("b.csv", csv.as_bytes(), &Default::default()).unwrap();
        let params = PumpParams::default();
        let grid = crate::grid::Grid::default();
        let analysis =
            crate::assessment::analyse(&read, &params, &grid, &Default::default()).unwrap();
        let speed = analysis.speed.unwrap();
        let truth = log.truth.drive;
        assert_eq!(speed.source, crate::signal::FrequencySource::Spectrum);
        // The mean over the log, within a tenth of the wander.
        assert!(
            (speed.rpm - truth.mean_rpm).abs() < 0.5 + 0.1 * truth.wander_rpm,
            "{} against {truth:?}",
            speed.rpm
        );
        assert!((speed.flow_gain_factor - speed.rpm / 1740.0).abs() < 1e-12);
        assert_eq!(analysis.windows.len(), 2, "{:?}", analysis.steps);
    }
}
