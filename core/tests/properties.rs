//! Property tests over the Table 4.2 box and around the operating points: the right-hand side is
//! finite, the analytic Jacobian matches central differences, steady states solve f(x) = 0.

use proptest::prelude::*;
use pumpwatch_core::model::{
    N_STATES, P_CP, P_L, P_S, PumpModel, V_CP, V_LS, X_CP, X_LS, finite_difference_jacobian,
};
use pumpwatch_core::params::{Factors, PumpParams};
use pumpwatch_core::steady::steady_state;

fn factors() -> impl Strategy<Value = Factors> {
    (0.01..1.99f64, 0.8..1.2f64, 0.8..1.2f64, 0.8..1.2f64).prop_map(
        |(r_slope, beta_ps, beta_l, beta_cp)| Factors {
            r_slope,
            beta_ps,
            beta_l,
            beta_cp,
        },
    )
}

/// States around the operating region, away from the kinks of the piecewise terms
/// (spool at null, pistons at their stops), where the Jacobian is defined.
fn state() -> impl Strategy<Value = [f64; N_STATES]> {
    (
        prop_oneof![-2e-4..-1e-7f64, 1e-7..1.5e-3f64],
        -0.05..0.05f64,
        0.5e6..12e6f64,
        1e-4..0.0179f64,
        -0.5..0.5f64,
        1e6..25e6f64,
        0.2e6..6e6f64,
    )
        .prop_map(|(x_ls, v_ls, pcp, x_cp, v_cp, pl, dps)| {
            let mut x = [0.0; N_STATES];
            x[X_LS] = x_ls;
            x[V_LS] = v_ls;
            x[P_CP] = pcp;
            x[X_CP] = x_cp;
            x[V_CP] = v_cp;
            x[P_L] = pl;
            x[P_S] = pl + dps;
            x
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn rhs_is_finite(f in factors(), x in state(), k_load in 1e-6..5e-6f64) {
        let model = PumpModel::new(&PumpParams::default().with_factors(&f), k_load);
        let mut dx = [0.0; N_STATES];
        model.rhs(&x, &mut dx);
        prop_assert!(dx.iter().all(|v| v.is_finite()), "{dx:?}");
    }

    #[test]
    fn jacobian_matches_finite_differences(f in factors(), x in state(), k_load in 1e-6..5e-6f64) {
        let model = PumpModel::new(&PumpParams::default().with_factors(&f), k_load);
        let mut jac = [[0.0; N_STATES]; N_STATES];
        model.jacobian(&x, &mut jac);
        let fd = finite_difference_jacobian(&model, &x);
        for i in 0..N_STATES {
            let row_scale = jac[i].iter().zip(fd[i].iter()).map(|(a, b)| a.abs().max(b.abs())).fold(0.0, f64::max);
            for j in 0..N_STATES {
                prop_assert!((jac[i][j] - fd[i][j]).abs() <= 1e-5 * row_scale + 1e-300,
                    "J[{i}][{j}] analytic {} vs fd {} (row scale {row_scale})", jac[i][j], fd[i][j]);
            }
        }
    }

    #[test]
    fn steady_state_solves_the_equations(f in factors(), k_load in 1.4e-6..4.5e-6f64) {
        let model = PumpModel::new(&PumpParams::default().with_factors(&f), k_load);
        let ss = steady_state(&model).unwrap();
        prop_assert!(ss.relative_residual < 1e-12);
        prop_assert!(ss.flows.pump_volume_net_m3_s.abs() / ss.flows.pump_m3_s < 1e-9);
        prop_assert_eq!(ss.state[V_LS], 0.0);
        prop_assert_eq!(ss.state[V_CP], 0.0);
    }
}
