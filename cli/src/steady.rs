//! `pumpwatch steady`: a steady state and its flow balance as JSON.

use super::flags::positive;
use super::output::{self, write_json};
use super::params_file::ModelArgs;
use clap::Args;
use pumpwatch_core::model::{PumpModel, STATE_NAMES};
use pumpwatch_core::scenario::StepTest;
use pumpwatch_core::steady::steady_state;
use serde_json::json;
use std::io::Write;

#[derive(Debug, Args)]
pub struct SteadyArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Load orifice constant K_load, m² (default: the step test's "before", 3.939e-6).
    #[arg(long, value_name = "M2", allow_negative_numbers = true, value_parser = positive("m²"))]
    pub k_load: Option<f64>,
    /// Load-sense orifice constant K_ls, m² (default 6.09e-6).
    #[arg(long, value_name = "M2", allow_negative_numbers = true, value_parser = positive("m²"))]
    pub k_ls: Option<f64>,
}

pub fn run(args: SteadyArgs) -> anyhow::Result<()> {
    let mut params = args.model.params()?;
    if let Some(k_ls) = args.k_ls {
        params.k_ls_orifice_m2 = k_ls;
        params.validate()?;
    }
    let k_load = args.k_load.unwrap_or(StepTest::default().k_load_before_m2);
    let ss = steady_state(&PumpModel::new(&params, k_load))?;
    let state: serde_json::Map<String, serde_json::Value> = STATE_NAMES
        .iter()
        .zip(ss.state.iter())
        .map(|(n, v)| (n.to_string(), json!(v)))
        .collect();
    let f = &ss.flows;
    let l_min = 60_000.0;
    let out = json!({
        "k_load_m2": k_load,
        "k_ls_m2": params.k_ls_orifice_m2,
        "state": state,
        "phi_rad": ss.phi_rad,
        "phi_deg": ss.phi_rad.to_degrees(),
        "margin_pa": ss.margin_pa,
        "flows_m3_s": f,
        "flow_balance_l_min": {
            "pump": f.pump_m3_s * l_min,
            "load_sense": f.load_sense_m3_s * l_min,
            "load": f.load_m3_s * l_min,
            "case_drain": f.case_drain_m3_s * l_min,
            "compensator": f.compensator_m3_s * l_min,
            "cp_leakage": f.cp_leakage_m3_s * l_min,
            "pump_volume_net": f.pump_volume_net_m3_s * l_min,
        },
        "relative_residual": ss.relative_residual,
        "newton_iterations": ss.iterations,
    });
    let mut stdout = output::stdout();
    write_json(&mut stdout, &out)?;
    stdout.flush()?;
    Ok(())
}
