//! Cross-check against an independent implementation of `MODEL.md` (SciPy Radau, rtol 1e-10):
//! `core/tests/fixtures/reference_transients.csv` (a copy of the project's shared fixture, so a
//! clone of the repository alone runs it). Every case must agree within 0.5 % of the step
//! height in P_s and P_cp and 0.05° in φ (issue "the pump model"), with every integration method
//! at the default tolerances.

use pumpwatch_core::params::{Factors, PumpParams};
use pumpwatch_core::scenario::{StepTest, simulate};
use pumpwatch_core::solve::Method;
use std::collections::BTreeMap;
use std::path::PathBuf;

struct Case {
    t_s: Vec<f64>,
    ps_pa: Vec<f64>,
    pcp_pa: Vec<f64>,
    phi_rad: Vec<f64>,
}

fn fixtures_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/reference_transients.csv")
}

fn read_cases() -> BTreeMap<String, Case> {
    let path = fixtures_path();
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read the reference fixture {}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (ct, cps, cpcp, cphi) = (col("t_s"), col("ps_pa"), col("pcp_pa"), col("phi_rad"));
    let mut cases: BTreeMap<String, Case> = BTreeMap::new();
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let case = cases.entry(f[0].to_string()).or_insert_with(|| Case {
            t_s: vec![],
            ps_pa: vec![],
            pcp_pa: vec![],
            phi_rad: vec![],
        });
        let num = |i: usize| f[i].parse::<f64>().unwrap();
        case.t_s.push(num(ct));
        case.ps_pa.push(num(cps));
        case.pcp_pa.push(num(cpcp));
        case.phi_rad.push(num(cphi));
    }
    cases
}

fn factors_for(case: &str) -> Factors {
    let mut f = Factors::default();
    if case == "median" {
        return f;
    }
    let (name, value) = case.rsplit_once('_').unwrap();
    let value: f64 = value.parse().unwrap();
    match name {
        "y_rslope" => f.r_slope = value,
        "y_bps" => f.beta_ps = value,
        "y_bl" => f.beta_l = value,
        other => panic!("unknown fixture case {other}"),
    }
    f
}

#[test]
fn every_reference_case_is_reproduced_by_every_method() {
    let cases = read_cases();
    assert_eq!(cases.len(), 9, "nine cases in the fixture file");
    let mut report = Vec::new();
    for method in Method::ALL {
        for (name, case) in &cases {
            check_case(method, name, case, &mut report);
        }
    }
    println!("{}", report.join("\n"));
}

fn check_case(method: Method, name: &str, case: &Case, report: &mut Vec<String>) {
    let params = PumpParams::default().with_factors(&factors_for(name));
    let defaults = StepTest::default();
    let test = StepTest {
        points: case.t_s.len(),
        solver: defaults.solver.with_method(method),
        ..defaults
    };
    let tr = simulate(&params, &test).unwrap();
    for (a, b) in tr.t_s.iter().zip(&case.t_s) {
        assert!((a - b).abs() < 1e-9, "{name}: grid differs ({a} vs {b})");
    }
    let height = |v: &[f64]| v.iter().cloned().fold(f64::MIN, f64::max) - v[0];
    let max_dev = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    let ps_rel = max_dev(&tr.ps_pa, &case.ps_pa) / height(&case.ps_pa);
    let pcp_rel = max_dev(&tr.pcp_pa, &case.pcp_pa) / height(&case.pcp_pa);
    let phi_deg = max_dev(&tr.phi_rad, &case.phi_rad).to_degrees();
    report.push(format!(
        "{method} {name}: Ps {:.4} %, Pcp {:.4} % of step, phi {:.5} deg",
        ps_rel * 100.0,
        pcp_rel * 100.0,
        phi_deg
    ));
    assert!(
        ps_rel < 0.005,
        "{method} {name}: Ps deviates {:.3} % of the step height",
        ps_rel * 100.0
    );
    assert!(
        pcp_rel < 0.005,
        "{method} {name}: Pcp deviates {:.3} % of the step height",
        pcp_rel * 100.0
    );
    assert!(
        phi_deg < 0.05,
        "{method} {name}: phi deviates {phi_deg:.4} deg"
    );
}
