//! The options shared by the commands that read test logs (`inspect`, `predict`), and reading a
//! log file through the core's reader.

use super::flags::positive;
use anyhow::Context;
use clap::Args;
use pumpwatch_core::assessment::{AnalysisConfig, Cutoff, FilterConfig};
use pumpwatch_core::log::{Channel, ColumnMapping, Log, ReadOptions, read_log};
use pumpwatch_core::params::PumpParams;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct LogArgs {
    /// Sample rate, Hz, for logs without a time column (overrides the preamble).
    #[arg(long, value_name = "HZ", allow_negative_numbers = true, value_parser = positive("Hz"))]
    pub rate: Option<f64>,
    /// Column mapping: a JSON list of {"column": name or 0-based index, "channel": ps|pcp|phi|…,
    /// "unit": …, "scale": {…}} (see docs/logs.md).
    #[arg(long, value_name = "FILE")]
    pub mapping: Option<PathBuf>,
    /// Shaft speed, rev/min (default: the log's speed channel, else the ripple line).
    #[arg(
        long,
        value_name = "RPM",
        allow_negative_numbers = true,
        value_parser = positive("rev/min")
    )]
    pub speed_rpm: Option<f64>,
    /// Low-pass cutoff, Hz, or `none` (default: 90 % of the piston frequency).
    #[arg(long, value_name = "HZ|none", value_parser = cutoff)]
    pub cutoff: Option<Cutoff>,
    /// Butterworth order of each filter pass.
    #[arg(long, value_name = "N", default_value_t = 4)]
    pub filter_order: usize,
    /// Nominal pump parameters (TOML or JSON): pistons, speed, full-stroke angle, y_int.
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
}

impl LogArgs {
    /// The nominal pump.
    pub fn params(&self) -> anyhow::Result<PumpParams> {
        match &self.params {
            Some(p) => super::params_file::read_params(p),
            None => Ok(PumpParams::default()),
        }
    }

    /// How to analyse.
    pub fn analysis(&self) -> AnalysisConfig {
        AnalysisConfig {
            filter: FilterConfig {
                order: self.filter_order,
                cutoff: self.cutoff.unwrap_or(FilterConfig::default().cutoff),
            },
            speed_rpm: self.speed_rpm,
            ..AnalysisConfig::default()
        }
    }

    /// Read one log requiring `required` channels.
    pub fn read(&self, path: &Path, required: Vec<Channel>) -> anyhow::Result<Log> {
        let mapping: Vec<ColumnMapping> = match &self.mapping {
            Some(m) => {
                let text = std::fs::read_to_string(m)
                    .with_context(|| format!("cannot read {}", m.display()))?;
                serde_json::from_str(&text)
                    .with_context(|| format!("{}: column mapping", m.display()))?
            }
            None => Vec::new(),
        };
        let options = ReadOptions {
            sample_rate_hz: self.rate,
            mapping,
            required,
            ..ReadOptions::default()
        };
        read_file(path, &options)
    }
}

/// `--cutoff`: a frequency in Hz, or `none` for no filter.
fn cutoff(text: &str) -> Result<Cutoff, String> {
    if text == "none" {
        return Ok(Cutoff::Unfiltered);
    }
    positive("Hz")(text)
        .map(|hz| Cutoff::Fixed { hz })
        .map_err(|_| "must be a positive finite frequency in Hz, or `none`".into())
}

/// Read a log file; the error names the file, line and column.
pub fn read_file(path: &Path, options: &ReadOptions) -> anyhow::Result<Log> {
    let limit = options.limits.max_bytes as u64;
    let size = std::fs::metadata(path)
        .with_context(|| format!("cannot read {}", path.display()))?
        .len();
    anyhow::ensure!(
        size <= limit,
        "{}: {size} bytes is more than the {limit}-byte limit",
        path.display()
    );
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    Ok(read_log(&path.display().to_string(), &bytes, options)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cutoff_is_a_frequency_or_none() {
        assert_eq!(cutoff("250"), Ok(Cutoff::Fixed { hz: 250.0 }));
        assert_eq!(cutoff("none"), Ok(Cutoff::Unfiltered));
        for text in ["0", "-5", "nan", "inf", "off", ""] {
            assert_eq!(
                cutoff(text),
                Err("must be a positive finite frequency in Hz, or `none`".to_string()),
                "{text:?}"
            );
        }
    }
}
