//! The step test (thesis Ch. 4, `MODEL.md`): start at the exact steady state for `K_load_before`,
//! switch the load orifice to `K_load_after` at `t_step`, and record the response on a uniform
//! grid over `[0, t_end]`.
//!
//! The discontinuity is handled exactly: the integrator starts at `t_step` from the steady state
//! with the new orifice; grid samples at or before `t_step` are that steady state.

#[cfg(feature = "solver")]
use crate::model::PumpModel;
use crate::model::{N_STATES, P_CP, P_L, P_S, State, V_CP, V_LS, X_CP, X_LS};
use crate::params::ParamsError;
#[cfg(feature = "solver")]
use crate::params::PumpParams;
#[cfg(feature = "solver")]
use crate::solve::StiffSolver;
use crate::solve::{SolveError, SolverConfig, SolverStats};
#[cfg(feature = "solver")]
use crate::steady::steady_state;
use crate::steady::{SteadyState, SteadyStateError};
use serde::{Deserialize, Serialize};

/// A load step test: orifice settings, timing and output grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StepTest {
    /// Load orifice constant before the step, m² (Table C.3 median; ≈ 3.5 MPa load).
    pub k_load_before_m2: f64,
    /// Load orifice constant after the step, m² (Table C.3 median; ≈ 16 MPa).
    pub k_load_after_m2: f64,
    /// Time of the step, s.
    pub t_step_s: f64,
    /// End of the window `[0, t_end]`, s.
    pub t_end_s: f64,
    /// Number of uniform output points over the window (including both ends).
    pub points: usize,
    /// The integrator and its tolerances.
    pub solver: SolverConfig,
    /// The pump's pressure margin after the step relative to before, dimensionless (1: the
    /// nominal pump; Appendix C.5 saw the margin of a real pump fall at high pressure, which a
    /// training set with nuisance draws varies here).
    pub margin_after_factor: f64,
    /// How long the load valve takes to move, s: the orifice goes linearly from before to after
    /// over this time (10 constant sub-steps). 0: it switches at once (the thesis's test).
    /// Used by the onset-aligned simulation ([`simulate_onset_aligned`]), which training sets
    /// and the model fit use. Left out of the JSON when 0, so artifacts without it keep their
    /// bytes and hashes.
    #[serde(skip_serializing_if = "is_zero")]
    pub valve_ramp_s: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Default for StepTest {
    fn default() -> Self {
        Self {
            k_load_before_m2: 3.939e-6,
            k_load_after_m2: 1.598e-6,
            t_step_s: 0.05,
            t_end_s: 0.4,
            points: 300,
            solver: SolverConfig::default(),
            margin_after_factor: 1.0,
            valve_ramp_s: 0.0,
        }
    }
}

impl StepTest {
    /// The output grid, s.
    pub fn grid_s(&self) -> Vec<f64> {
        let n = self.points;
        (0..n)
            .map(|i| self.t_end_s * i as f64 / (n - 1) as f64)
            .collect()
    }

    /// Check the scenario itself (not the pump parameters).
    pub fn validate(&self) -> Result<(), SimulationError> {
        let bad = |field: &'static str, reason: String| {
            Err(SimulationError::BadScenario { field, reason })
        };
        for (field, v) in [
            ("k_load_before_m2", self.k_load_before_m2),
            ("k_load_after_m2", self.k_load_after_m2),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(
                    field,
                    format!("must be a positive orifice constant in m² (got {v})"),
                );
            }
        }
        if !(self.margin_after_factor.is_finite()
            && (0.5..=1.5).contains(&self.margin_after_factor))
        {
            return bad(
                "margin_after_factor",
                format!(
                    "must be between 0.5 and 1.5 (got {})",
                    self.margin_after_factor
                ),
            );
        }
        if !(self.valve_ramp_s.is_finite() && (0.0..=0.02).contains(&self.valve_ramp_s)) {
            return bad(
                "valve_ramp_s",
                format!("must be 0–0.02 s (got {})", self.valve_ramp_s),
            );
        }
        if !(self.t_step_s.is_finite() && self.t_step_s >= 0.0) {
            return bad("t_step_s", format!("must be ≥ 0 s (got {})", self.t_step_s));
        }
        if !(self.t_end_s.is_finite() && self.t_end_s > self.t_step_s) {
            return bad(
                "t_end_s",
                format!(
                    "must be after the step at {} s (got {})",
                    self.t_step_s, self.t_end_s
                ),
            );
        }
        if !(2..=1_000_000).contains(&self.points) {
            return bad(
                "points",
                format!("must be between 2 and 1000000 (got {})", self.points),
            );
        }
        if !(self.solver.rtol.is_finite() && self.solver.rtol > 0.0 && self.solver.rtol < 1.0) {
            return bad(
                "solver.rtol",
                format!("must be in (0, 1) (got {})", self.solver.rtol),
            );
        }
        if !(self.solver.atol_relative_to_scale.is_finite()
            && self.solver.atol_relative_to_scale > 0.0)
        {
            return bad(
                "solver.atol_relative_to_scale",
                format!("must be > 0 (got {})", self.solver.atol_relative_to_scale),
            );
        }
        Ok(())
    }
}

/// A simulated step response on the test's grid. SI units; one vector per signal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Transient {
    /// Time, s.
    pub t_s: Vec<f64>,
    /// Pump outlet pressure P_s, Pa.
    pub ps_pa: Vec<f64>,
    /// Control-piston pressure P_cp, Pa.
    pub pcp_pa: Vec<f64>,
    /// Swash angle φ, rad.
    pub phi_rad: Vec<f64>,
    /// Spool position x_ls, m.
    pub x_ls_m: Vec<f64>,
    /// Spool velocity v_ls, m/s.
    pub v_ls_m_s: Vec<f64>,
    /// Control-piston position x_cp, m.
    pub x_cp_m: Vec<f64>,
    /// Control-piston velocity v_cp, m/s.
    pub v_cp_m_s: Vec<f64>,
    /// Load pressure P_L, Pa.
    pub pload_pa: Vec<f64>,
    /// Time of the step, s.
    pub t_step_s: f64,
    /// The steady state before the step (the initial condition).
    pub before: SteadyState,
    /// The steady state the response settles to.
    pub after: SteadyState,
    /// Integrator counters.
    pub stats: SolverStats,
}

impl Transient {
    /// Column names of [`Transient::rows`], with units.
    pub const COLUMNS: [&'static str; 9] = [
        "t_s", "ps_pa", "pcp_pa", "phi_rad", "x_ls_m", "v_ls_m_s", "x_cp_m", "v_cp_m_s", "pload_pa",
    ];

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// One row per sample, in the order of [`Transient::COLUMNS`].
    pub fn rows(&self) -> impl Iterator<Item = [f64; 9]> + '_ {
        (0..self.len()).map(|i| {
            [
                self.t_s[i],
                self.ps_pa[i],
                self.pcp_pa[i],
                self.phi_rad[i],
                self.x_ls_m[i],
                self.v_ls_m_s[i],
                self.x_cp_m[i],
                self.v_cp_m_s[i],
                self.pload_pa[i],
            ]
        })
    }

    /// Largest deviation from `reference` on the same grid: P_s and P_cp as fractions of the
    /// reference's step height (peak − initial), φ in rad.
    pub fn deviation_from(&self, reference: &Transient) -> Deviation {
        let height = |v: &[f64]| v.iter().cloned().fold(f64::MIN, f64::max) - v[0];
        let dev = |x: &[f64], y: &[f64]| {
            x.iter()
                .zip(y)
                .map(|(p, q)| (p - q).abs())
                .fold(0.0, f64::max)
        };
        Deviation {
            ps_of_step: dev(&self.ps_pa, &reference.ps_pa) / height(&reference.ps_pa),
            pcp_of_step: dev(&self.pcp_pa, &reference.pcp_pa) / height(&reference.pcp_pa),
            phi_rad: dev(&self.phi_rad, &reference.phi_rad),
        }
    }

    /// The state vector at sample `i`.
    pub fn state(&self, i: usize) -> State {
        let mut x = [0.0; N_STATES];
        x[X_LS] = self.x_ls_m[i];
        x[V_LS] = self.v_ls_m_s[i];
        x[P_CP] = self.pcp_pa[i];
        x[X_CP] = self.x_cp_m[i];
        x[V_CP] = self.v_cp_m_s[i];
        x[P_L] = self.pload_pa[i];
        x[P_S] = self.ps_pa[i];
        x
    }
}

/// How far one transient is from another (see [`Transient::deviation_from`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Deviation {
    /// Largest |ΔP_s| over the reference's step height, –.
    pub ps_of_step: f64,
    /// Largest |ΔP_cp| over the reference's step height, –.
    pub pcp_of_step: f64,
    /// Largest |Δφ|, rad.
    pub phi_rad: f64,
}

/// A step test could not be simulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimulationError {
    /// The pump parameters are not physical.
    #[error(transparent)]
    Params(#[from] ParamsError),
    /// The scenario is malformed.
    #[error("step test field `{field}` {reason}")]
    BadScenario { field: &'static str, reason: String },
    /// No steady state before or after the step.
    /// (The cause is in the message and not a `source`: error reporters print both.)
    #[error("steady state {which} the step: {error}")]
    SteadyState {
        which: &'static str,
        error: SteadyStateError,
    },
    /// The integrator failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// The pump pressure did not pass half its step within the onset probe.
    #[error("no step onset: P_s did not pass half its step within {probe_s} s of the step")]
    NoOnset { probe_s: f64 },
}

/// Simulate the step test with the solver named in `test.solver`.
#[cfg(feature = "solver")]
pub fn simulate(params: &PumpParams, test: &StepTest) -> Result<Transient, SimulationError> {
    simulate_with(params, test, &test.solver)
}

/// Simulate the step test with any [`StiffSolver`].
#[cfg(feature = "solver")]
pub fn simulate_with(
    params: &PumpParams,
    test: &StepTest,
    solver: &dyn StiffSolver,
) -> Result<Transient, SimulationError> {
    let (model_after, before, after) = steady_states(params, test)?;
    let grid = test.grid_s();
    let n_before = grid.iter().take_while(|&&t| t <= test.t_step_s).count();
    let mut states: Vec<State> = Vec::with_capacity(grid.len());
    states.extend(std::iter::repeat_n(before.state, n_before));
    let stats = solver.integrate(
        &model_after,
        &before.state,
        test.t_step_s,
        &grid[n_before..],
        &mut states,
    )?;
    Ok(Transient::from_states(
        params,
        grid,
        &states,
        test.t_step_s,
        before,
        after,
        stats,
    ))
}

/// Spacing of the probe that locates the onset of a simulated step, s.
#[cfg(feature = "solver")]
const ONSET_PROBE_SPACING_S: f64 = 5e-5;
/// Length of that probe after the step, s (the half-height crossing comes within ~15 ms over
/// the whole factor box).
#[cfg(feature = "solver")]
const ONSET_PROBE_S: f64 = 0.04;

/// Simulate the step test with its window placed by the onset rule of [`crate::steps`]: the
/// returned transient's grid time `t_step_s` is where P_s passes `fraction` of the way from the
/// steady state before the step to the one after. Also returns the delay of that onset after the
/// instant the orifice switched, s.
///
/// The first 40 ms after the step are integrated with output every 50 µs to find the onset (and to interpolate the window's samples there);
/// the rest of the window is integrated on from the probe's end at the shifted times.
#[cfg(feature = "solver")]
pub fn simulate_onset_aligned(
    params: &PumpParams,
    test: &StepTest,
    fraction: f64,
) -> Result<(Transient, f64), SimulationError> {
    let solver = &test.solver;
    let (model_after, before, after) = steady_states(params, test)?;
    let t0 = test.t_step_s;
    let probe_n = (ONSET_PROBE_S / ONSET_PROBE_SPACING_S).round() as usize;
    let probe_t: Vec<f64> = (1..=probe_n)
        .map(|i| t0 + i as f64 * ONSET_PROBE_SPACING_S)
        .collect();
    let mut probe: Vec<State> = Vec::with_capacity(probe_n + 1);
    probe.push(before.state);
    let mut stats = if test.valve_ramp_s > 0.0 {
        // The valve's ramp: constant pieces at the orifice's mid-values, then the rest.
        const PIECES: usize = 10;
        let ramp = test.valve_ramp_s.min(ONSET_PROBE_S);
        let (k0, k1) = (test.k_load_before_m2, test.k_load_after_m2);
        let mut x = before.state;
        let mut at = t0;
        let mut stats = SolverStats::default();
        let mut next = 0;
        for j in 0..=PIECES {
            let (end, model) = if j < PIECES {
                let a = (j as f64 + 0.5) / PIECES as f64;
                (
                    t0 + ramp * (j + 1) as f64 / PIECES as f64,
                    model_after.with_k_load(k0 + a * (k1 - k0)),
                )
            } else {
                (f64::INFINITY, model_after.clone())
            };
            let mut want: Vec<f64> = Vec::new();
            while next < probe_t.len() && probe_t[next] <= end {
                want.push(probe_t[next]);
                next += 1;
            }
            let exact = want.last() == Some(&end);
            if end.is_finite() && !exact {
                want.push(end);
            }
            if want.is_empty() {
                continue;
            }
            stats += solver.integrate(&model, &x, at, &want, &mut probe)?;
            x = *probe.last().expect("asked for");
            if end.is_finite() && !exact {
                probe.pop();
            }
            at = end;
        }
        stats
    } else {
        solver.integrate(&model_after, &before.state, t0, &probe_t, &mut probe)?
    };
    let ps_probe: Vec<f64> = probe.iter().map(|x| x[P_S]).collect();
    let levels = crate::steps::Levels {
        before_pa: before.state[P_S],
        after_pa: after.state[P_S],
    };
    let onset = crate::steps::onset_time_s(&ps_probe, t0, ONSET_PROBE_SPACING_S, levels, fraction)
        .ok_or(SimulationError::NoOnset {
            probe_s: ONSET_PROBE_S,
        })?;
    let delay = onset - t0;

    let grid = test.grid_s();
    let probe_end = t0 + probe_n as f64 * ONSET_PROBE_SPACING_S;
    let mut states: Vec<State> = Vec::with_capacity(grid.len());
    let mut later: Vec<f64> = Vec::new();
    for &g in &grid {
        let t = g + delay;
        if t <= t0 {
            states.push(before.state);
        } else if t <= probe_end {
            let pos = (t - t0) / ONSET_PROBE_SPACING_S;
            let i = (pos.floor() as usize).min(probe_n - 1);
            let u = pos - i as f64;
            let mut x = [0.0; N_STATES];
            for (k, v) in x.iter_mut().enumerate() {
                *v = probe[i][k] + u * (probe[i + 1][k] - probe[i][k]);
            }
            states.push(x);
        } else {
            later.push(t);
        }
    }
    if !later.is_empty() {
        let rest = solver.integrate(
            &model_after,
            &probe[probe_n],
            probe_end,
            &later,
            &mut states,
        )?;
        stats += rest;
    }
    Ok((
        Transient::from_states(params, grid, &states, t0, before, after, stats),
        delay,
    ))
}

#[cfg(feature = "solver")]
fn steady_states(
    params: &PumpParams,
    test: &StepTest,
) -> Result<(PumpModel, SteadyState, SteadyState), SimulationError> {
    params.validate()?;
    test.validate()?;
    let model_before = PumpModel::new(params, test.k_load_before_m2);
    let before = steady_state(&model_before).map_err(|error| SimulationError::SteadyState {
        which: "before",
        error,
    })?;
    let model_after = if test.margin_after_factor == 1.0 {
        model_before.with_k_load(test.k_load_after_m2)
    } else {
        let mut after = params.clone();
        after.p_margin_pa *= test.margin_after_factor;
        PumpModel::new(&after, test.k_load_after_m2)
    };
    let after = steady_state(&model_after).map_err(|error| SimulationError::SteadyState {
        which: "after",
        error,
    })?;
    Ok((model_after, before, after))
}

#[cfg(feature = "solver")]
impl Transient {
    fn from_states(
        params: &PumpParams,
        t_s: Vec<f64>,
        states: &[State],
        t_step_s: f64,
        before: SteadyState,
        after: SteadyState,
        stats: SolverStats,
    ) -> Self {
        let column = |i: usize| states.iter().map(|x| x[i]).collect::<Vec<f64>>();
        let x_cp = column(X_CP);
        Transient {
            phi_rad: x_cp.iter().map(|&x| params.swash_angle_rad(x)).collect(),
            ps_pa: column(P_S),
            pcp_pa: column(P_CP),
            x_ls_m: column(X_LS),
            v_ls_m_s: column(V_LS),
            x_cp_m: x_cp,
            v_cp_m_s: column(V_CP),
            pload_pa: column(P_L),
            t_s,
            t_step_s,
            before,
            after,
            stats,
        }
    }
}

#[cfg(all(test, feature = "solver"))]
/// The solvers on the step scenario (here rather than in `solve`, which knows nothing of the
/// scenario it integrates).
mod solver_tests {
    use super::{StepTest, simulate};
    use crate::params::PumpParams;
    use crate::solve::{Method, StiffSolver};

    /// RODAS4's step limit holds for the whole transient, and reaching it is an error that names
    /// the method and the time, not a truncated transient.
    #[test]
    fn rodas4s_step_limit_is_for_the_whole_transient() {
        let defaults = StepTest::default();
        let steps = simulate(&PumpParams::default(), &defaults)
            .unwrap()
            .stats
            .steps;
        let mut test = defaults;
        test.solver.max_steps = steps / 2;
        let err = simulate(&PumpParams::default(), &test).unwrap_err();
        let message = err.to_string();
        assert!(message.starts_with("rodas4 failed near t = "), "{message}");
        assert!(message.contains("maximum number of steps"), "{message}");
    }

    /// RODAS4 steps as its error control allows and interpolates the outputs: the same steps
    /// for 300 and 4001 output points, and on the fine grid as close to a tight BDF run as the
    /// default bar (1e-4 of the step height, 1e-4 rad) asks.
    #[test]
    fn rodas4s_outputs_do_not_set_its_steps_and_are_accurate_between_them() {
        let coarse = simulate(&PumpParams::default(), &StepTest::default()).unwrap();
        let fine_test = StepTest {
            points: 4001,
            ..StepTest::default()
        };
        let fine = simulate(&PumpParams::default(), &fine_test).unwrap();
        assert_eq!(coarse.stats, fine.stats);
        let reference = simulate(
            &PumpParams::default(),
            &StepTest {
                solver: fine_test.solver.tightened(1e-4).with_method(Method::Bdf),
                ..fine_test
            },
        )
        .unwrap();
        let d = fine.deviation_from(&reference);
        assert!(
            d.ps_of_step < 1e-4 && d.pcp_of_step < 1e-4 && d.phi_rad < 1e-4,
            "{d:?}"
        );
    }

    /// Repeated output times get the same state, and the output has one state per time.
    #[test]
    fn rodas4_outputs_one_state_per_time_repeats_included() {
        let test = StepTest::default();
        let model = crate::model::PumpModel::new(&PumpParams::default(), test.k_load_before_m2);
        let x0 = crate::steady::steady_state(&model).unwrap().state;
        let after = model.with_k_load(test.k_load_after_m2);
        let mut out = Vec::new();
        let times = [0.05, 0.06, 0.06, 0.1];
        let stats = test
            .solver
            .integrate(&after, &x0, 0.05, &times, &mut out)
            .unwrap();
        assert_eq!(out.len(), times.len());
        assert_eq!(out[0], x0);
        assert_eq!(out[1], out[2]);
        assert!(out[3][crate::model::P_S] > x0[crate::model::P_S] * 2.0);
        assert!(
            stats.steps > 10 && stats.lu_factorisations >= stats.steps,
            "{stats:?}"
        );
    }
}
