//! The model's behaviour against the thesis and `MODEL.md` (issue "the pump model", acceptance).

use pumpwatch_core::model::{P_CP, P_L, P_S, PumpModel, X_CP};
use pumpwatch_core::params::{Factors, PumpParams};
use pumpwatch_core::reproduction::{effects, response};
use pumpwatch_core::scenario::{StepTest, simulate};
use pumpwatch_core::solve::Method;
use pumpwatch_core::steady::steady_state;

fn at(factors: Factors) -> PumpParams {
    PumpParams::default().with_factors(&factors)
}

#[test]
fn chapter_4_operating_point_has_the_thesis_margin_and_flow() {
    let r = response(&PumpParams::default(), &StepTest::default()).unwrap();
    let flow_l_min = r.load_flow_before_m3_s * 60_000.0;
    assert!(
        (r.margin_before_pa / 1.0e6 - 1.0).abs() < 0.05,
        "margin {} Pa",
        r.margin_before_pa
    );
    assert!(
        (flow_l_min / 17.4 - 1.0).abs() < 0.05,
        "flow {flow_l_min} L/min"
    );
}

#[test]
fn ps_overshoot_at_the_medians_is_between_5_and_30_percent() {
    let r = response(&PumpParams::default(), &StepTest::default()).unwrap();
    assert!(
        (5.0..=30.0).contains(&r.ps.overshoot_percent),
        "{}",
        r.ps.overshoot_percent
    );
}

#[test]
fn more_leakage_means_a_larger_swash_angle_and_a_lower_control_pressure_after_the_step() {
    let rows = effects(
        &PumpParams::default(),
        &[0.01, 0.5, 1.0, 1.5, 1.99].map(|r| Factors {
            r_slope: r,
            ..Factors::default()
        }),
    )
    .unwrap();
    for w in rows.windows(2) {
        let (a, b) = (&w[0].response, &w[1].response);
        assert!(
            b.phi.settled > a.phi.settled,
            "phi after: {} then {}",
            a.phi.settled,
            b.phi.settled
        );
        assert!(
            b.pcp.settled < a.pcp.settled,
            "Pcp after: {} then {}",
            a.pcp.settled,
            b.pcp.settled
        );
    }
}

/// Every state within its physical range over the Table 4.2 box (corners and centre), on a fine grid.
#[test]
fn no_state_leaves_its_physical_range_over_the_factor_box() {
    let y_max = PumpParams::default().y_max_m;
    let mut cases = Factors::table_4_2_corners();
    cases.push(Factors::default());
    for f in cases {
        let tr = simulate(
            &at(f),
            &StepTest {
                points: 4001,
                ..StepTest::default()
            },
        )
        .unwrap();
        let min = |v: &[f64]| v.iter().cloned().fold(f64::INFINITY, f64::min);
        let max = |v: &[f64]| v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        for (name, v) in [("Ps", &tr.ps_pa), ("Pcp", &tr.pcp_pa), ("PL", &tr.pload_pa)] {
            assert!(min(v) >= -10e3, "{f:?}: {name} falls to {} Pa", min(v));
        }
        assert!(
            min(&tr.x_cp_m) >= -1e-4,
            "{f:?}: x_cp {} m",
            min(&tr.x_cp_m)
        );
        assert!(
            max(&tr.x_cp_m) <= y_max + 1e-4,
            "{f:?}: x_cp {} m",
            max(&tr.x_cp_m)
        );
    }
}

#[test]
fn default_tolerance_is_within_1e_4_of_a_run_10_000_times_tighter() {
    for f in [
        Factors::default(),
        Factors {
            r_slope: 1.99,
            beta_ps: 0.8,
            ..Factors::default()
        },
    ] {
        let test = StepTest::default();
        let tight = StepTest {
            solver: test.solver.tightened(1e-4),
            ..test
        };
        let a = simulate(&at(f), &test).unwrap();
        let b = simulate(&at(f), &tight).unwrap();
        let d = a.deviation_from(&b);
        let (ps, pcp, phi) = (d.ps_of_step, d.pcp_of_step, d.phi_rad);
        assert!(
            ps < 1e-4 && pcp < 1e-4 && phi < 1e-4,
            "{f:?}: Ps {ps:.2e}, Pcp {pcp:.2e} of step, phi {phi:.2e} rad"
        );
    }
}

#[test]
fn every_method_agrees_with_a_tight_bdf_run_within_1e_4() {
    let test = StepTest::default();
    let reference = simulate(
        &PumpParams::default(),
        &StepTest {
            // The reference method, whatever the default.
            solver: test.solver.tightened(1e-4).with_method(Method::Bdf),
            ..test
        },
    )
    .unwrap();
    for method in Method::ALL {
        let t = StepTest {
            solver: test.solver.with_method(method),
            ..test
        };
        let tr = simulate(&PumpParams::default(), &t).unwrap();
        let d = tr.deviation_from(&reference);
        let (ps, pcp, phi) = (d.ps_of_step, d.pcp_of_step, d.phi_rad);
        assert!(
            ps < 1e-4 && pcp < 1e-4 && phi < 1e-4,
            "{method}: Ps {ps:.2e}, Pcp {pcp:.2e}, phi {phi:.2e}"
        );
        assert!(
            tr.stats.steps > 0
                && tr.stats.rhs_evals > tr.stats.steps
                && tr.stats.lu_factorisations > 0,
            "{method}: {:?}",
            tr.stats
        );
    }
}

#[test]
fn steady_state_flow_balance_closes_to_1e_9_over_the_box() {
    for f in Factors::table_4_2_corners() {
        for k_load in [3.939e-6, 1.598e-6] {
            let ss = steady_state(&PumpModel::new(&at(f), k_load)).unwrap();
            let fl = ss.flows;
            assert!(
                fl.pump_volume_net_m3_s.abs() / fl.pump_m3_s < 1e-9,
                "{f:?}: {fl:?}"
            );
            assert!(
                (fl.load_sense_m3_s - fl.load_m3_s).abs() / fl.load_m3_s < 1e-9,
                "{f:?}: {fl:?}"
            );
            assert!(
                (fl.compensator_m3_s - fl.cp_leakage_m3_s).abs() / fl.pump_m3_s < 1e-9,
                "{f:?}: {fl:?}"
            );
            assert!(ss.state[P_S] > ss.state[P_L] && ss.state[P_CP] > 0.0 && ss.state[X_CP] > 0.0);
        }
    }
}

#[test]
fn table_a1_bulk_moduli_put_the_swash_on_its_stop() {
    // MODEL.md: with A.1's reading the swash sits on its full-stroke stop ~30 ms after the step.
    let p = PumpParams::default().with_table_a1_bulk_moduli();
    let tr = simulate(
        &p,
        &StepTest {
            points: 4001,
            ..StepTest::default()
        },
    )
    .unwrap();
    let min_x_cp = tr.x_cp_m.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(min_x_cp <= 0.0, "A.1 reading: x_cp stays at {min_x_cp} m");
    let tr = simulate(
        &PumpParams::default(),
        &StepTest {
            points: 4001,
            ..StepTest::default()
        },
    )
    .unwrap();
    assert!(
        tr.x_cp_m.iter().all(|&x| x > 0.0),
        "Table 4.2 reading touches the stop"
    );
}
