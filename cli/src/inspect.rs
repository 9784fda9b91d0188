//! `pumpwatch inspect LOG`: what was read, the pump frequencies, the spectra's peaks and the
//! detected steps.

use super::log_args::LogArgs;
use super::output::{self, write_json};
use clap::Args;
use pumpwatch_core::assessment::analyse;
use pumpwatch_core::grid::Grid;
use pumpwatch_core::log::Channel;
use std::io::Write;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The log file.
    pub log: PathBuf,
    /// Print JSON (the whole analysis: channels, frequencies, spectra, steps).
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub log_args: LogArgs,
}

pub fn run(args: InspectArgs) -> anyhow::Result<()> {
    let params = args.log_args.params()?;
    let log = args
        .log_args
        .read_first_block(&args.log, vec![Channel::Ps])?;
    let analysis = analyse(&log, &params, &Grid::default(), &args.log_args.analysis())?;
    let mut out = output::stdout();
    if args.json {
        let channels: Vec<_> = log
            .channels
            .iter()
            .map(|c| {
                serde_json::json!({"channel": c.channel, "column": c.column + 1, "header": c.header,
                    "unit_read": c.unit.symbol(), "si_unit": c.channel.si_unit()})
            })
            .collect();
        let json = serde_json::json!({
            "source": log.source, "format": log.dialect.format, "sample_rate_hz": log.sample_rate_hz, "duration_s": log.duration_s(),
            "samples": log.len(), "channels": channels, "metadata": log.metadata, "warnings": log.warnings,
            "blocks": log.blocks, "block": log.block,
            "header_reason": log.header_reason(), "columns": log.columns,
            "analysis": analysis,
        });
        write_json(&mut out, &json)?;
        out.flush()?;
        return Ok(());
    }
    if log.dialect.format != pumpwatch_core::log::LogFormat::Delimited {
        writeln!(out, "format: {}", log.dialect.format.name())?;
    }
    writeln!(
        out,
        "{}: {} samples at {} Hz ({:.3} s)",
        log.source,
        log.len(),
        // Rates from stamps carry rounding noise (10000.000000001943): three decimals at most.
        format!("{:.3}", log.sample_rate_hz)
            .trim_end_matches('0')
            .trim_end_matches('.'),
        log.duration_s()
    )?;
    if let Some(why) = log.header_reason() {
        writeln!(out, "header: {why}")?;
    }
    if let Some(block) = log.block {
        writeln!(
            out,
            "blocks: {} in the file; block {block} is shown (choose one with --block N)",
            log.blocks.len()
        )?;
        for b in &log.blocks {
            writeln!(out, "  {}", b.describe())?;
        }
    }
    for (k, v) in &log.metadata {
        if v.is_empty() {
            writeln!(out, "  {k}")?;
        } else {
            writeln!(out, "  {k}: {v}")?;
        }
    }
    writeln!(out, "channels:")?;
    for c in &log.channels {
        let v = &c.values;
        let (lo, hi) = v
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        let (scale, unit) = display_unit(c.channel);
        writeln!(
            out,
            "  {:<16} column {:>2} {:<32} read in {:<6} range {:.3} … {:.3} {unit}",
            c.channel.name(),
            c.column + 1,
            format!("\"{}\"", c.header),
            c.unit.symbol(),
            lo * scale,
            hi * scale
        )?;
    }
    for w in &log.warnings {
        writeln!(out, "  warning: {w}")?;
    }
    let f = analysis.frequencies;
    writeln!(
        out,
        "pump: shaft {:.2} Hz, piston {:.1} Hz ({:?}); low-pass {}",
        f.shaft_hz,
        f.piston_hz,
        f.source,
        analysis.markers.cutoff_hz.map_or("off".into(), |c| format!(
            "{c:.1} Hz (order {} × 2, zero phase)",
            args.log_args.filter_order
        ))
    )?;
    writeln!(out, "spectral peaks of the raw signals (above 5 Hz):")?;
    for s in &analysis.spectra {
        let (scale, unit) = display_unit(s.channel);
        let peaks: Vec<String> = s
            .peaks
            .iter()
            .map(|p| format!("{:.1} Hz {:.4} {unit}", p.freq_hz, p.amplitude * scale))
            .collect();
        writeln!(out, "  {:<4} {}", s.channel.name(), peaks.join(", "))?;
    }
    writeln!(
        out,
        "steps: {} found, {} usable",
        analysis.steps.len(),
        analysis.usable_steps()
    )?;
    for s in &analysis.steps {
        writeln!(
            out,
            "  #{:<3} {:<7} onset {:>8.4} s  {}  window {:.3}–{:.3} s  {}",
            s.number,
            format!("{:?}", s.direction).to_lowercase(),
            s.onset_s,
            match s.levels.measured() {
                Some((before, after)) =>
                    format!("{:>6.2} → {:>6.2} MPa", before / 1e6, after / 1e6),
                None => "levels not measured (too few samples around the step)".into(),
            },
            s.window_start_s,
            s.window_end_s,
            match s.rejection {
                None if s.stop_contact_s > 0.0 => format!(
                    "used (touched the full-stroke stop for {:.0} ms)",
                    s.stop_contact_s * 1e3
                ),
                None => "used".into(),
                Some(r) => format!("not used: {r}"),
            }
        )?;
    }
    out.flush()?;
    Ok(())
}

/// How a channel's SI values are shown to a person: (multiplier, unit).
pub fn display_unit(c: Channel) -> (f64, &'static str) {
    match c {
        Channel::Ps | Channel::Pcp | Channel::LoadPressure => (1e-6, "MPa"),
        Channel::Phi => (180.0 / std::f64::consts::PI, "°"),
        Channel::CaseDrainFlow => (60_000.0, "L/min"),
        Channel::Temperature => (1.0, "K"),
        Channel::Speed => (60.0, "rpm"),
    }
}
