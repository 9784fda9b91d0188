//! The thesis's published model numbers (Tables 2.1, 3.1 and the Section 4.1 effects) next to
//! what this model gives, as plain rows that the command line prints and the tests check.

use crate::features::{StepFeatures, step_features};
use crate::model::{P_CP, P_L, P_S, X_CP, X_LS};
#[cfg(feature = "solver")]
use crate::operating_point::step_orifices;
use crate::operating_point::{OperatingPointError, k_load_for_load_pressure};
use crate::params::{Factors, PumpParams};
use crate::scenario::{SimulationError, Transient};
#[cfg(feature = "solver")]
use crate::scenario::{StepTest, simulate};
use serde::{Deserialize, Serialize};

/// A reproduction run failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ReproductionError {
    /// An operating point could not be found.
    #[error(transparent)]
    OperatingPoint(#[from] OperatingPointError),
    /// A step test failed.
    #[error(transparent)]
    Simulation(#[from] SimulationError),
}

/// Output points used for features: fine enough that rise times are not quantised by the grid.
#[cfg(feature = "solver")]
const FEATURE_POINTS: usize = 4001;

/// Ps and φ features of a simulated step, with the exact steady states as the end values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ResponseSummary {
    /// Pump pressure response.
    pub ps: StepFeatures,
    /// Control-piston pressure response.
    pub pcp: StepFeatures,
    /// Swash angle response, rad.
    pub phi: StepFeatures,
    /// Load flow before the step, m³/s.
    pub load_flow_before_m3_s: f64,
    /// Margin P_s − P_L before the step, Pa.
    pub margin_before_pa: f64,
}

/// Features of one transient (signals before `t_step` are the initial steady state).
pub fn summarise(tr: &Transient) -> ResponseSummary {
    let f = |y: &[f64], a: f64, b: f64| step_features(&tr.t_s, y, tr.t_step_s, a, b);
    ResponseSummary {
        ps: f(&tr.ps_pa, tr.before.state[P_S], tr.after.state[P_S]),
        pcp: f(&tr.pcp_pa, tr.before.state[P_CP], tr.after.state[P_CP]),
        phi: f(&tr.phi_rad, tr.before.phi_rad, tr.after.phi_rad),
        load_flow_before_m3_s: tr.before.flows.load_m3_s,
        margin_before_pa: tr.before.margin_pa,
    }
}

/// Simulate the standard step test on a fine grid and summarise it.
#[cfg(feature = "solver")]
pub fn response(
    params: &PumpParams,
    test: &StepTest,
) -> Result<ResponseSummary, ReproductionError> {
    let test = StepTest {
        points: FEATURE_POINTS,
        ..*test
    };
    Ok(summarise(&simulate(params, &test)?))
}

/// Table 2.1: the sensitivity-study operating point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table21 {
    /// K_ls solved for 17.4 L/min, m² (thesis C.4: 6.09e-6).
    pub k_ls_m2: f64,
    /// K_load before / after, m².
    pub k_load_m2: (f64, f64),
    /// Response at those orifices.
    pub response: ResponseSummary,
}

/// Table 2.1's conditions: R_slope 1e-12, y_int 4e-6, 17.4 L/min, P_s 3.5 → 16 MPa.
#[cfg(feature = "solver")]
pub fn table_2_1(base: &PumpParams) -> Result<Table21, ReproductionError> {
    let params = PumpParams {
        r_slope_m3_s_pa: 1e-12,
        y_int_m3_s: 4e-6,
        ..base.clone()
    };
    let o = step_orifices(&params, 17.4 / 60_000.0, 3.5e6, 16e6)?;
    let params = PumpParams {
        k_ls_orifice_m2: o.k_ls_m2,
        ..params
    };
    let test = StepTest {
        k_load_before_m2: o.k_load_before_m2,
        k_load_after_m2: o.k_load_after_m2,
        ..StepTest::default()
    };
    Ok(Table21 {
        k_ls_m2: o.k_ls_m2,
        k_load_m2: (o.k_load_before_m2, o.k_load_after_m2),
        response: response(&params, &test)?,
    })
}

/// One column of Table 3.1 (units as the thesis prints them: µm, MPa, mm).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table31Point {
    /// IC1 … IC5.
    pub name: String,
    /// Thesis values: x_ls µm, P_cp MPa, x_cp mm, P_L MPa, P_s MPa.
    pub thesis: [f64; 5],
    /// Model values in the same units.
    pub model: [f64; 5],
    /// K_load that puts P_L on the thesis's value, m².
    pub k_load_m2: f64,
}

/// Table 3.1 of the thesis: x_ls (µm), P_cp, x_cp (mm), P_L, P_s (MPa) per operating point.
pub const TABLE_3_1: [(&str, [f64; 5]); 5] = [
    ("IC1", [4.94, 2.20, 7.87, 3.019, 4.026]),
    ("IC2", [4.74, 3.88, 6.55, 8.557, 9.563]),
    ("IC3", [4.88, 5.56, 5.21, 14.10, 15.11]),
    ("IC4", [4.96, 7.24, 3.86, 19.66, 20.66]),
    ("IC5", [5.06, 8.93, 2.50, 25.22, 26.23]),
];

/// The leakage used for Table 3.1 (`MODEL.md`: inferred), m³/(s·Pa) and m³/s.
pub fn table_3_1_params(base: &PumpParams) -> PumpParams {
    PumpParams {
        r_slope_m3_s_pa: 7.443e-12,
        y_int_m3_s: 6.321e-6,
        ..base.clone()
    }
}

/// Table 3.1: steady states with K_load set per point to hit the thesis's load pressure.
pub fn table_3_1(base: &PumpParams) -> Result<Vec<Table31Point>, ReproductionError> {
    let params = table_3_1_params(base);
    TABLE_3_1
        .iter()
        .map(|(name, thesis)| {
            let (k, ss) = k_load_for_load_pressure(&params, thesis[3] * 1e6)?;
            let x = ss.state;
            Ok(Table31Point {
                name: name.to_string(),
                thesis: *thesis,
                model: [
                    x[X_LS] * 1e6,
                    x[P_CP] / 1e6,
                    x[X_CP] * 1e3,
                    x[P_L] / 1e6,
                    x[P_S] / 1e6,
                ],
                k_load_m2: k,
            })
        })
        .collect()
}

/// One factor setting and its response.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EffectRow {
    /// The factors on the medians.
    pub factors: Factors,
    /// The response.
    pub response: ResponseSummary,
}

/// Responses at the given factor settings (Section 4.1's leakage and bulk-modulus effects).
#[cfg(feature = "solver")]
pub fn effects(
    base: &PumpParams,
    factors: &[Factors],
) -> Result<Vec<EffectRow>, ReproductionError> {
    factors
        .iter()
        .map(|f| {
            Ok(EffectRow {
                factors: *f,
                response: response(&base.with_factors(f), &StepTest::default())?,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_3_1_is_reproduced_within_model_md_tolerances() {
        // MODEL.md: 1 % on P_cp, x_cp, P_s, P_L; 2 % on x_ls.
        for point in table_3_1(&PumpParams::default()).unwrap() {
            let tol = [0.02, 0.01, 0.01, 0.01, 0.01];
            for (i, tol) in tol.iter().enumerate() {
                let rel = (point.model[i] / point.thesis[i] - 1.0).abs();
                assert!(
                    rel < *tol,
                    "{} column {i}: model {} thesis {}",
                    point.name,
                    point.model[i],
                    point.thesis[i]
                );
            }
        }
    }
}
