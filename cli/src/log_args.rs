//! The options shared by the commands that read test logs (`inspect`, `predict`; `leakage-fit`
//! takes `--mapping` too), and reading a log file through the core's reader.

use super::flags::positive;
use anyhow::Context;
use clap::Args;
use pumpwatch_core::assessment::{AnalysisConfig, Cutoff, FilterConfig};
use pumpwatch_core::log::{
    Channel, ColumnMapping, Log, LogError, LogErrorKind, ReadOptions, read_log,
};
use pumpwatch_core::params::PumpParams;
use pumpwatch_wire::profiles::{BenchProfile, ProfileBody};
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Args)]
pub struct LogArgs {
    /// Sample rate, Hz, for logs without a time column (overrides the preamble).
    #[arg(long, value_name = "HZ", allow_negative_numbers = true, value_parser = positive("Hz"))]
    pub rate: Option<f64>,
    /// How to read the log (see docs/logs.md): a JSON list of column mappings {"column": name
    /// or 0-based index, "channel": ps|pcp|phi|…, "unit": …, "scale": {…}}, or a JSON object of
    /// read options ("mapping", "time_column", "date_order", "sample_rate_hz", …).
    #[arg(long, value_name = "FILE", conflicts_with = "profile")]
    pub mapping: Option<PathBuf>,
    /// A bench profile (JSON, as the service answers `GET /api/bench-profiles/{id}`, or its
    /// `profile` alone): its read options, and its shaft speed unless `--speed-rpm` is given.
    #[arg(long, value_name = "FILE")]
    pub profile: Option<PathBuf>,
    /// Which block of rows to read, 1-based, in a file that holds several (sessions, cycles,
    /// LabVIEW segments; `inspect` lists them).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub block: Option<u32>,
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
            speed_rpm: self.speed_rpm.or_else(|| {
                // An unreadable profile is reported by `read`.
                self.profile_body().ok().flatten().and_then(|p| p.speed_rpm)
            }),
            ..AnalysisConfig::default()
        }
    }

    /// Read one log requiring `required` channels.
    pub fn read(&self, path: &Path, required: Vec<Channel>) -> anyhow::Result<Log> {
        let mut options = match (&self.mapping, self.profile_body()?) {
            (Some(m), _) => read_options_file(m)?,
            (None, Some(profile)) => profile.read_options,
            (None, None) => ReadOptions::default(),
        };
        // The command knows which channels it needs; `--rate` overrides the file's rate.
        options.required = required;
        options.sample_rate_hz = self.rate.or(options.sample_rate_hz);
        options.block = self.block.map(|b| b as usize).or(options.block);
        read_file(path, &options)
    }

    /// `--profile FILE`'s profile, if one is given.
    pub fn profile_body(&self) -> anyhow::Result<Option<ProfileBody>> {
        self.profile.as_deref().map(profile_file).transpose()
    }

    /// [`Self::read`], but a file of several blocks with none chosen is read at its first
    /// block (the log lists them all): for looking at a file.
    pub fn read_first_block(&self, path: &Path, required: Vec<Channel>) -> anyhow::Result<Log> {
        match self.read(path, required.clone()) {
            Err(e)
                if e.downcast_ref::<LogError>()
                    .is_some_and(|e| matches!(e.kind, LogErrorKind::SeveralBlocks { .. })) =>
            {
                let first = LogArgs {
                    block: Some(1),
                    ..self.clone()
                };
                first.read(path, required)
            }
            other => other,
        }
    }
}

/// `--mapping FILE`: the read options it holds.
pub fn read_options_file(path: &Path) -> anyhow::Result<ReadOptions> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    read_options(&text).with_context(|| format!("{}", path.display()))
}

/// `--mapping`'s file: a list of column mappings, or an object of read options.
fn read_options(text: &str) -> anyhow::Result<ReadOptions> {
    if text.trim_start().starts_with('[') {
        let mapping: Vec<ColumnMapping> =
            serde_json::from_str(text).context("not a list of column mappings")?;
        Ok(ReadOptions {
            mapping,
            ..ReadOptions::default()
        })
    } else {
        serde_json::from_str(text)
            .context("neither a list of column mappings nor an object of read options")
    }
}

/// `--profile FILE`: a bench profile as the service answers it (`{"id": …, "profile": {…}}`),
/// or the `profile` alone.
pub fn profile_file(path: &Path) -> anyhow::Result<ProfileBody> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    profile_text(&text).with_context(|| format!("{}", path.display()))
}

fn profile_text(text: &str) -> anyhow::Result<ProfileBody> {
    let value: serde_json::Value = serde_json::from_str(text).context("not JSON")?;
    if value.get("profile").is_some() && value.get("id").is_some() {
        let stored: BenchProfile = serde_json::from_value(value)
            .context("not a bench profile as the service answers it")?;
        Ok(stored.profile)
    } else {
        serde_json::from_value(value).context("not a bench profile")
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
    fn the_mapping_file_is_a_list_or_the_read_options() {
        let list = read_options(r#"[{"column": 1, "channel": "ps", "unit": "psi"}]"#).unwrap();
        assert_eq!(list.mapping.len(), 1);
        assert_eq!(list.time_column, ReadOptions::default().time_column);
        let object = read_options(
            r#"{"time_column": {"column": {"column": 0, "unit": "s"}}, "date_order": "dmy",
                "mapping": [{"column": 1, "channel": "ps", "unit": "bar"}]}"#,
        )
        .unwrap();
        assert_eq!(object.mapping.len(), 1);
        assert_ne!(object.time_column, ReadOptions::default().time_column);
        assert!(object.date_order.is_some());
        let err = format!(
            "{:#}",
            read_options(r#"{"time_colum": "ignore"}"#).unwrap_err()
        );
        assert!(
            err.starts_with("neither a list of column mappings nor an object of read options: unknown field `time_colum`"),
            "{err}"
        );
    }

    #[test]
    fn the_profile_file_is_the_service_answer_or_its_profile() {
        let body = r#"{"name": "spider rig", "speed_rpm": 1800,
            "read_options": {"mapping": [{"column": "Pressure CH=2", "channel": "ps"}]}}"#;
        let bare = profile_text(body).unwrap();
        assert_eq!(bare.name, "spider rig");
        assert_eq!(bare.speed_rpm, Some(1800.0));
        assert_eq!(bare.read_options.mapping.len(), 1);
        let stored = format!(
            r#"{{"id": 3, "version": 2, "archived_at": null, "created_at": "2026-12-22T10:00:00Z",
                "updated_at": "2026-12-22T11:00:00Z", "updated_by": 1, "profile": {body}}}"#
        );
        assert_eq!(profile_text(&stored).unwrap(), bare);
        let err = format!(
            "{:#}",
            profile_text(r#"{"name": "x", "mapping": []}"#).unwrap_err()
        );
        assert!(err.contains("unknown field `mapping`"), "{err}");
    }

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
