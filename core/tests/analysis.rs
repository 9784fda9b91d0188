//! Model analysis against the thesis (issue "model analysis tools", acceptance).

use pumpwatch_core::analysis::{
    Feature, Parameter, SensitivitySetup, jacobian_check, linearity_study, pole_study,
    sensitivity_table, step_study, table_3_1_points,
};
use pumpwatch_core::model::PumpModel;
use pumpwatch_core::operating_point::k_load_for_load_pressure;
use pumpwatch_core::params::PumpParams;
use pumpwatch_core::reproduction::table_3_1_params;
use pumpwatch_core::steady::steady_state;
use std::sync::atomic::AtomicBool;

#[test]
fn overshoot_sensitivity_signs_agree_with_table_2_2() {
    let setup = SensitivitySetup::table_2_1().unwrap();
    let t = sensitivity_table(
        &setup,
        Parameter::TABLE_2_2,
        &[Feature::PsOvershoot, Feature::PsRise],
        &|_| {},
        &AtomicBool::new(false),
    )
    .unwrap();
    let s = |p: Parameter| {
        t.rows
            .iter()
            .find(|r| r.parameter == p)
            .unwrap()
            .sensitivity[0]
    };
    for (p, thesis) in [
        (Parameter::BetaPs, -0.5525),
        (Parameter::BetaL, 0.3555),
        (Parameter::VbPump, 0.5564),
        (Parameter::VbLoad, -0.4474),
        (Parameter::RSlope, -0.1160),
        (Parameter::Cd, 0.4860),
    ] {
        println!("{:8} model {:+.4}  thesis {:+.4}", p.symbol(), s(p), thesis);
        assert_eq!(
            s(p).signum(),
            f64::signum(thesis),
            "{p:?}: model {} vs thesis {thesis}",
            s(p)
        );
    }
    let mut ranked: Vec<_> = t
        .rows
        .iter()
        .map(|r| (r.parameter.symbol(), r.sensitivity[0].abs()))
        .collect();
    ranked.sort_by(|a, b| b.1.total_cmp(&a.1));
    println!("top five |S_os|: {:?}", &ranked[..5]);
}

#[test]
fn the_step_study_has_a_plateau_around_the_default_step() {
    let setup = SensitivitySetup::table_2_1().unwrap();
    let study = step_study(
        &setup,
        Parameter::VbLoad,
        Feature::PsOvershoot,
        &[1e-4, 1e-3, 1e-2],
    )
    .unwrap();
    println!("{study:?}");
    let s: Vec<f64> = study.iter().map(|p| p.1).collect();
    assert!(
        (s[0] - s[1]).abs() < 0.02 * s[1].abs() && (s[2] - s[1]).abs() < 0.02 * s[1].abs(),
        "{study:?}"
    );
}

#[test]
fn analytic_jacobian_equals_finite_differences_at_every_operating_point() {
    let params = table_3_1_params(&PumpParams::default());
    for point in table_3_1_points() {
        let (k, _) = k_load_for_load_pressure(&params, point.p_load_pa).unwrap();
        let model = PumpModel::new(&params, k);
        let x = steady_state(&model).unwrap().state;
        let err = jacobian_check(&model, &x);
        assert!(
            err < 1e-6,
            "{}: relative Jacobian error {err:e}",
            point.name
        );
    }
}

#[test]
fn linear_model_error_falls_monotonically_as_the_step_shrinks() {
    let steps = [1e-1, 1e-2, 1e-3, 1e-4];
    let study = linearity_study(&PumpParams::default(), 3.939e-6, &steps).unwrap();
    println!("{study:?}");
    for w in study.windows(2) {
        assert!(w[1].relative_error < w[0].relative_error, "{study:?}");
    }
    assert!(study[3].relative_error < 1e-3, "{study:?}");
}

#[test]
fn dominant_poles_move_more_per_unit_leakage_at_ic5_than_at_ic1() {
    let params = table_3_1_params(&PumpParams::default());
    let study = pole_study(
        &params,
        &table_3_1_points(),
        &|_| {},
        &AtomicBool::new(false),
    )
    .unwrap();
    for m in &study.merit {
        println!(
            "{}: {:.2} 1/s per unit Y_rslope, {:.2} per unit Y_bps, ratio {:.2}",
            m.name, m.leakage_travel_per_s, m.beta_ps_travel_per_s, m.ratio
        );
    }
    let (ic1, ic5) = (&study.merit[0], &study.merit[4]);
    assert!(
        ic5.leakage_travel_per_s > ic1.leakage_travel_per_s,
        "IC5 {} vs IC1 {}",
        ic5.leakage_travel_per_s,
        ic1.leakage_travel_per_s
    );
    println!("recommended: {}", study.recommended);
}
