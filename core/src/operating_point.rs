//! Operating points: the orifice settings that put the pump where a test or a table wants it
//! (a load pressure at the pump's flow, or a pump pressure; the Table 2.1 targets).

use crate::model::PumpModel;
use crate::params::PumpParams;
use crate::steady::{SteadyState, SteadyStateError, steady_state};
use serde::{Deserialize, Serialize};

/// No orifice setting reaches the target.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum OperatingPointError {
    /// A steady state on the way failed.
    #[error(transparent)]
    SteadyState(#[from] SteadyStateError),
    /// The search did not converge.
    #[error(
        "no orifice setting reaches {quantity} = {target:.6e} (closest {closest:.6e} after {iterations} iterations)"
    )]
    NotReached {
        quantity: &'static str,
        target: f64,
        closest: f64,
        iterations: usize,
    },
    /// The target is not a positive finite value.
    #[error("{quantity} = {target:e} is not a reachable target: it must be positive and finite")]
    BadTarget { quantity: &'static str, target: f64 },
}

/// Solve `g(ln k) = 0` for a monotonic `g` by secant steps from two guesses, falling back to
/// bisection once a bracket is known. Returns `k` and the last evaluation's payload.
fn solve_log<T>(
    quantity: &'static str,
    target: f64,
    k_guess: f64,
    mut eval: impl FnMut(f64) -> Result<(f64, T), OperatingPointError>,
) -> Result<(f64, T), OperatingPointError> {
    const MAX_ITERATIONS: usize = 60;
    if !(target.is_finite() && target > 0.0) {
        return Err(OperatingPointError::BadTarget { quantity, target });
    }
    let rel = |v: f64| (v - target) / target.abs().max(f64::MIN_POSITIVE);
    let (mut x0, mut x1) = (k_guess.ln(), k_guess.ln() + 0.01);
    let (v0, _) = eval(x0.exp())?;
    let (mut r0, mut closest) = (rel(v0), v0);
    let mut bracket: Option<((f64, f64), (f64, f64))> = None;
    for _ in 0..MAX_ITERATIONS {
        let (v1, payload) = eval(x1.exp())?;
        let r1 = rel(v1);
        if r1.abs() < rel(closest).abs() {
            closest = v1;
        }
        if r1.abs() < 1e-12 {
            return Ok((x1.exp(), payload));
        }
        if r0 * r1 < 0.0 {
            bracket = Some(((x0, r0), (x1, r1)));
        } else if let Some(((a, ra), (b, rb))) = bracket {
            bracket = Some(if ra * r1 < 0.0 {
                ((a, ra), (x1, r1))
            } else {
                ((x1, r1), (b, rb))
            });
        }
        let mut next = if r1 != r0 {
            x1 - r1 * (x1 - x0) / (r1 - r0)
        } else {
            x1 + 0.1
        };
        if let Some(((a, _), (b, _))) = bracket {
            let (lo, hi) = if a < b { (a, b) } else { (b, a) };
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
        } else {
            // Without a bracket, limit the step to a factor of e per iteration.
            next = next.clamp(x1 - 1.0, x1 + 1.0);
        }
        (x0, r0, x1) = (x1, r1, next);
    }
    Err(OperatingPointError::NotReached {
        quantity,
        target,
        closest,
        iterations: MAX_ITERATIONS,
    })
}

/// The load orifice constant K_load (m²) whose steady state has load pressure `p_load_pa`.
pub fn k_load_for_load_pressure(
    params: &PumpParams,
    p_load_pa: f64,
) -> Result<(f64, SteadyState), OperatingPointError> {
    let s = (2.0 / params.rho_kg_m3).sqrt();
    let flow = params.k_ls_orifice_m2 * s * params.p_margin_pa.sqrt();
    let guess = flow / (s * p_load_pa.sqrt());
    solve_log("load pressure P_L (Pa)", p_load_pa, guess, |k| {
        let ss = steady_state(&PumpModel::new(params, k))?;
        Ok((ss.state[crate::model::P_L], ss))
    })
}

/// The load orifice constant K_load (m²) whose steady state has pump pressure `p_s_pa`.
pub fn k_load_for_pump_pressure(
    params: &PumpParams,
    p_s_pa: f64,
) -> Result<(f64, SteadyState), OperatingPointError> {
    let s = (2.0 / params.rho_kg_m3).sqrt();
    let flow = params.k_ls_orifice_m2 * s * params.p_margin_pa.sqrt();
    let guess = flow / (s * (p_s_pa - params.p_margin_pa).max(1e5).sqrt());
    solve_log("pump pressure P_s (Pa)", p_s_pa, guess, |k| {
        let ss = steady_state(&PumpModel::new(params, k))?;
        Ok((ss.state[crate::model::P_S], ss))
    })
}

/// Orifice constants for a step test that starts at pump pressure `p_s_before_pa` with load flow
/// `flow_m3_s` and steps to pump pressure `p_s_after_pa` (the construction of Table 2.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepOrifices {
    /// Load-sense orifice constant K_ls, m².
    pub k_ls_m2: f64,
    /// Load orifice before the step, m².
    pub k_load_before_m2: f64,
    /// Load orifice after the step, m².
    pub k_load_after_m2: f64,
    /// Steady state before the step.
    pub before: SteadyState,
    /// Steady state after the step.
    pub after: SteadyState,
}

/// Solve for K_ls and both K_load values (see [`StepOrifices`]).
pub fn step_orifices(
    params: &PumpParams,
    flow_m3_s: f64,
    p_s_before_pa: f64,
    p_s_after_pa: f64,
) -> Result<StepOrifices, OperatingPointError> {
    let s = (2.0 / params.rho_kg_m3).sqrt();
    let guess = flow_m3_s / (s * params.p_margin_pa.sqrt());
    let (k_ls, (k_before, before)) = solve_log("load flow (m³/s)", flow_m3_s, guess, |k_ls| {
        let p = PumpParams {
            k_ls_orifice_m2: k_ls,
            ..params.clone()
        };
        let (k, ss) = k_load_for_pump_pressure(&p, p_s_before_pa)?;
        Ok((ss.flows.load_m3_s, (k, ss)))
    })?;
    let p = PumpParams {
        k_ls_orifice_m2: k_ls,
        ..params.clone()
    };
    let (k_after, after) = k_load_for_pump_pressure(&p, p_s_after_pa)?;
    Ok(StepOrifices {
        k_ls_m2: k_ls,
        k_load_before_m2: k_before,
        k_load_after_m2: k_after,
        before,
        after,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::P_L;

    #[test]
    fn load_pressure_target_is_hit() {
        let p = PumpParams::default();
        let (k, ss) = k_load_for_load_pressure(&p, 14.10e6).unwrap();
        assert!((ss.state[P_L] / 14.10e6 - 1.0).abs() < 1e-10);
        assert!(k > 1e-6 && k < 3e-6, "{k}");
    }

    #[test]
    fn a_zero_negative_or_nan_target_is_an_error() {
        let p = PumpParams::default();
        for target in [0.0, -1e6, f64::NAN, f64::INFINITY] {
            let err = k_load_for_load_pressure(&p, target).unwrap_err();
            assert!(
                matches!(err, OperatingPointError::BadTarget { .. }),
                "{target}: {err}"
            );
        }
    }

    #[test]
    fn table_2_1_orifices_reproduce_model_md() {
        let p = PumpParams {
            r_slope_m3_s_pa: 1e-12,
            y_int_m3_s: 4e-6,
            ..Default::default()
        };
        let o = step_orifices(&p, 17.4 / 60_000.0, 3.5e6, 16e6).unwrap();
        // MODEL.md's independent implementation: K_ls 6.07e-6 m², margin 1.007 MPa.
        assert!((o.k_ls_m2 / 6.07e-6 - 1.0).abs() < 0.005, "{}", o.k_ls_m2);
        assert!(
            (o.before.margin_pa / 1.007e6 - 1.0).abs() < 0.005,
            "{}",
            o.before.margin_pa
        );
    }
}
