//! Steady state of the pump and circuit for given orifice constants: the equilibrium `f(x) = 0`
//! with both velocities zero, found by damped Newton on the analytic Jacobian from a physical
//! first guess (flow through the load-sense orifice at the margin, swash from the flow balance,
//! control pressure from the force balance, spool opening from the control-volume balance).

use crate::model::{Flows, N_STATES, P_CP, P_L, P_S, PumpModel, State, V_CP, V_LS, X_CP, X_LS};
use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// Unknowns of the steady state (state indices) and the residual rows that must vanish.
const UNKNOWNS: [usize; 5] = [X_LS, P_CP, X_CP, P_L, P_S];
const ROWS: [usize; 5] = [V_LS, P_CP, V_CP, P_L, P_S];

/// Relative residual at which Newton stops.
const TOLERANCE: f64 = 1e-13;
const MAX_ITERATIONS: usize = 60;

/// An equilibrium of the model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SteadyState {
    /// The state (velocities are zero).
    pub state: State,
    /// Swash angle φ, rad.
    pub phi_rad: f64,
    /// Pump-to-load margin P_s − P_L, Pa.
    pub margin_pa: f64,
    /// The flows at this state, m³/s.
    pub flows: Flows,
    /// Newton iterations used.
    pub iterations: usize,
    /// Largest residual, relative (flows to the pump flow, forces to the spring preloads).
    pub relative_residual: f64,
}

/// Why a steady state could not be found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SteadyStateError {
    /// Newton did not reach the tolerance.
    #[error(
        "steady state did not converge in {iterations} iterations (relative residual {residual:.3e})"
    )]
    NoConvergence { iterations: usize, residual: f64 },
    /// The iteration produced NaN or infinity.
    #[error("steady state iteration became non-finite at iteration {iteration}")]
    NonFinite { iteration: usize },
    /// The Newton matrix was singular.
    #[error("steady state Jacobian is singular at iteration {iteration}")]
    Singular { iteration: usize },
}

/// Per-row scales that turn residuals into relative ones: accelerations become forces over a
/// typical force, pressure rates become flows over the pump flow.
fn row_scales(model: &PumpModel, pump_flow: f64) -> [f64; 5] {
    let p = model.params();
    let force_ls = p.a_ls_m2() * p.p_margin_pa;
    let force_cp = p.f_bias_n.max(1.0) + p.k_bias_n_m * p.y_max_m;
    [
        p.m_ls_kg / force_ls,
        (p.v_cp_m3 + p.a_cp_m2 * p.y_max_m * 0.5) / p.beta_cp_pa / pump_flow,
        (p.m_cp_kg + p.m_bias_kg) / force_cp,
        p.vb_load_m3 / p.beta_l_pa / pump_flow,
        p.vb_pump_m3 / p.beta_ps_pa / pump_flow,
    ]
}

fn residual(model: &PumpModel, x: &State, scales: &[f64; 5]) -> SVector<f64, 5> {
    let mut dx = [0.0; N_STATES];
    model.rhs(x, &mut dx);
    SVector::<f64, 5>::from_fn(|i, _| dx[ROWS[i]] * scales[i])
}

/// The physical first guess described in the module docs.
pub fn initial_guess(model: &PumpModel) -> Result<State, SteadyStateError> {
    let p = model.params();
    let s = model.orifice_factor();
    let q = p.k_ls_orifice_m2 * s * p.p_margin_pa.sqrt();
    let pl = (q / (model.k_load_m2() * s)).powi(2);
    let ps = pl + p.p_margin_pa;
    let demanded = q + p.case_drain_flow_m3_s(ps);
    let phi_max = p.swash_angle_rad(0.0);
    if demanded >= p.f_gain_m3_s_rad * phi_max {
        return Ok(saturated_guess(model));
    }
    let phi = demanded / p.f_gain_m3_s_rad;
    let x_cp = p.x_cp_for_swash_angle_m(phi);
    let pcp = (ps * p.b_m2 + p.k_bias_n_m * x_cp + p.f_bias_n + p.c1_nm_rad / p.lever_m * phi)
        / p.a_cp_m2;
    // Spool opening where the charging flow just feeds the control-piston leakage: bisection,
    // since the charging flow grows monotonically with the opening.
    let mut x = [0.0, 0.0, pcp, x_cp, 0.0, pl, ps];
    let target = model.flows(&x).cp_leakage_m3_s;
    let (mut lo, mut hi) = (0.0, p.o_s_m);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        x[X_LS] = mid;
        if model.flows(&x).compensator_m3_s > target {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    x[X_LS] = 0.5 * (lo + hi);
    Ok(x)
}

/// First guess when the pump cannot hold its margin: swash on its full-stroke stop, the
/// control volume drained (spool on the discharging side), P_s from the flow balance at full
/// displacement.
fn saturated_guess(model: &PumpModel) -> State {
    let p = model.params();
    let s = model.orifice_factor();
    let phi = p.swash_angle_rad(0.0);
    let q_pump = p.f_gain_m3_s_rad * phi;
    // Fixed point on the load flow: what the pump delivers minus the leakage at that pressure.
    let (mut pl, mut ps) = (0.0, 0.0);
    for _ in 0..50 {
        let q = (q_pump - p.case_drain_flow_m3_s(ps)).max(1e-9);
        pl = (q / (model.k_load_m2() * s)).powi(2);
        ps = pl + (q / (p.k_ls_orifice_m2 * s)).powi(2);
    }
    let x_ls = p.a_ls_m2() * (ps - pl - p.p_margin_pa) / p.k_ls_n_m;
    let x_cp = -(ps * p.b_m2 + p.f_bias_n + p.c1_nm_rad / p.lever_m * phi) / p.stop_stiffness_n_m;
    [x_ls, 0.0, 0.0, x_cp, 0.0, pl, ps]
}

/// The steady state of `model` (its K_load), from [`initial_guess`].
pub fn steady_state(model: &PumpModel) -> Result<SteadyState, SteadyStateError> {
    let x0 = initial_guess(model)?;
    steady_state_from(model, x0)
}

/// The steady state of `model` by Newton from the guess `x0` (velocities are set to zero).
pub fn steady_state_from(model: &PumpModel, mut x: State) -> Result<SteadyState, SteadyStateError> {
    x[V_LS] = 0.0;
    x[V_CP] = 0.0;
    let pump_flow = model.flows(&x).pump_m3_s.abs().max(1e-6);
    let scales = row_scales(model, pump_flow);
    let mut r = residual(model, &x, &scales);
    let mut norm = r.amax();
    let mut jac = [[0.0; N_STATES]; N_STATES];
    for iteration in 0..MAX_ITERATIONS {
        if !norm.is_finite() {
            return Err(SteadyStateError::NonFinite { iteration });
        }
        if norm < TOLERANCE {
            return Ok(finish(model, x, iteration, norm));
        }
        model.jacobian(&x, &mut jac);
        let j = SMatrix::<f64, 5, 5>::from_fn(|i, k| jac[ROWS[i]][UNKNOWNS[k]] * scales[i]);
        let step = j
            .lu()
            .solve(&(-r))
            .ok_or(SteadyStateError::Singular { iteration })?;
        // Backtracking: the compensator is only piecewise smooth, so a full step can overshoot.
        // Past 1e-3 any finite residual is taken; a step that stays non-finite down to 2⁻⁴⁰ (an
        // infinite or NaN step, e.g. from absurd parameters) is an error, not an endless loop.
        let mut lambda = 1.0;
        loop {
            let mut trial = x;
            for (k, &idx) in UNKNOWNS.iter().enumerate() {
                trial[idx] += lambda * step[k];
            }
            let r_trial = residual(model, &trial, &scales);
            let n_trial = r_trial.amax();
            if n_trial.is_finite() && (n_trial < norm || lambda < 1e-3) {
                x = trial;
                r = r_trial;
                norm = n_trial;
                break;
            }
            if lambda < MIN_STEP_FRACTION {
                return Err(SteadyStateError::NonFinite { iteration });
            }
            lambda *= 0.5;
        }
    }
    if norm < TOLERANCE * 1e3 {
        return Ok(finish(model, x, MAX_ITERATIONS, norm));
    }
    Err(SteadyStateError::NoConvergence {
        iterations: MAX_ITERATIONS,
        residual: norm,
    })
}

fn finish(model: &PumpModel, x: State, iterations: usize, relative_residual: f64) -> SteadyState {
    SteadyState {
        state: x,
        phi_rad: model.params().swash_angle_rad(x[X_CP]),
        margin_pa: x[P_S] - x[P_L],
        flows: model.flows(&x),
        iterations,
        relative_residual,
    }
}

/// The smallest fraction of a Newton step the backtracking tries.
const MIN_STEP_FRACTION: f64 = 1.0 / (1u64 << 40) as f64;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::PumpParams;

    #[test]
    fn absurd_parameters_give_an_error_not_an_endless_search() {
        // A load-sense orifice of 1e300 m² makes the Newton step infinite.
        let p = PumpParams {
            k_ls_orifice_m2: 1e300,
            ..PumpParams::default()
        };
        let err = steady_state(&PumpModel::new(&p, 3.939e-6)).unwrap_err();
        assert!(matches!(err, SteadyStateError::NonFinite { .. }), "{err}");
    }

    #[test]
    fn a_pump_that_cannot_hold_its_margin_settles_on_its_stop() {
        // Twice the maximum leakage at 26 MPa: more flow than full displacement gives.
        let p = PumpParams {
            r_slope_m3_s_pa: 2.0 * 1.187e-11,
            ..PumpParams::default()
        };
        let model = PumpModel::new(&p, 1.2175e-6);
        let ss = steady_state(&model).unwrap();
        assert!(ss.state[X_CP] <= 0.0, "x_cp {}", ss.state[X_CP]);
        assert!(ss.margin_pa < p.p_margin_pa, "margin {}", ss.margin_pa);
        assert!(ss.flows.pump_volume_net_m3_s.abs() / ss.flows.pump_m3_s < 1e-9);
    }

    #[test]
    fn median_steady_state_matches_the_reference_implementation() {
        // First row of fixtures/reference_transients.csv, case `median`.
        let model = PumpModel::new(&PumpParams::default(), 3.939e-6);
        let ss = steady_state(&model).unwrap();
        let reference = [
            5.160155256e-06,
            0.0,
            2023752.115,
            0.008214251378,
            0.0,
            2405755.697,
            3412239.018,
        ];
        for i in [X_LS, P_CP, X_CP, P_L, P_S] {
            eprintln!(
                "state {i}: rel dev {:.3e}",
                ss.state[i] / reference[i] - 1.0
            );
            assert!(
                (ss.state[i] / reference[i] - 1.0).abs() < 1e-4,
                "state {i}: {} vs {}",
                ss.state[i],
                reference[i]
            );
        }
        assert!(ss.relative_residual < 1e-12);
        let f = ss.flows;
        assert!(f.pump_volume_net_m3_s.abs() / f.pump_m3_s < 1e-9);
    }
}
