//! Reading a parameter file (`--params FILE`, TOML or JSON by extension) and the factor flags.

use super::flags::{FACTOR, positive};
use anyhow::Context;
use clap::Args;
use pumpwatch_core::params::{Factors, PumpParams};
use std::path::{Path, PathBuf};

/// `--params` and the four factor flags shared by the model commands.
#[derive(Debug, Args)]
pub struct ModelArgs {
    /// Parameter file (TOML or JSON; fields not given keep the MODEL.md defaults).
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Leakage factor Y_rslope on the median R_slope (5.965e-12 m³/(s·Pa)).
    #[arg(
        long,
        value_name = "F",
        default_value_t = 1.0,
        allow_negative_numbers = true,
        value_parser = positive(FACTOR)
    )]
    pub r_slope_factor: f64,
    /// Factor Y_bps on the median β_ps (1.75 GPa).
    #[arg(
        long,
        value_name = "F",
        default_value_t = 1.0,
        allow_negative_numbers = true,
        value_parser = positive(FACTOR)
    )]
    pub beta_ps_factor: f64,
    /// Factor Y_bl on the median β_l (1.4 GPa).
    #[arg(
        long,
        value_name = "F",
        default_value_t = 1.0,
        allow_negative_numbers = true,
        value_parser = positive(FACTOR)
    )]
    pub beta_l_factor: f64,
    /// Factor Y_bcp on the median β_cp (1.0 GPa).
    #[arg(
        long,
        value_name = "F",
        default_value_t = 1.0,
        allow_negative_numbers = true,
        value_parser = positive(FACTOR)
    )]
    pub beta_cp_factor: f64,
}

impl ModelArgs {
    /// The parameters: the file (or the defaults) with the factors applied, validated.
    pub fn params(&self) -> anyhow::Result<PumpParams> {
        let base = match &self.params {
            Some(path) => read_params(path)?,
            None => PumpParams::default(),
        };
        let factors = Factors {
            r_slope: self.r_slope_factor,
            beta_ps: self.beta_ps_factor,
            beta_l: self.beta_l_factor,
            beta_cp: self.beta_cp_factor,
        };
        let params = base.with_factors(&factors);
        params
            .validate()
            .context("after applying the factor flags")?;
        Ok(params)
    }
}

/// Read and validate a parameter file; the error names the file.
pub fn read_params(path: &Path) -> anyhow::Result<PumpParams> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let parsed = match path.extension().and_then(|e| e.to_str()) {
        Some("json") => PumpParams::from_json_str(&text),
        Some("toml") => PumpParams::from_toml_str(&text),
        _ => anyhow::bail!(
            "{}: parameter files must end in .toml or .json",
            path.display()
        ),
    };
    parsed.with_context(|| format!("{}", path.display()))
}
