//! `pumpwatch predict --model MODEL LOG...`: the leakage of each log's pump, per step and per
//! test, with the case-drain flow and the service-limit class.

use super::flags::{self, positive};
use super::log_args::LogArgs;
use super::oil_args::OilArgs;
use super::output::{self, write_json};
use anyhow::Context;
use clap::Args;
use pumpwatch_core::assessment::{
    Assessment, AssessmentError, IntervalBasis, ServiceLimit, analyse, assess_in_fleet,
};
use pumpwatch_core::estimator::{Artifact, FleetSpread, StepEstimator};
use pumpwatch_core::grid::Signal;
use pumpwatch_core::log::Channel;
use pumpwatch_core::oil::CELSIUS_ZERO_K;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct PredictArgs {
    /// The estimator (JSON from `pumpwatch train`, any method, ideally calibrated by `pumpwatch
    /// calibrate`).
    #[arg(long, value_name = "FILE")]
    pub model: PathBuf,
    /// Log files. With an estimator calibrated by `pumpwatch calibrate-spread` they are taken
    /// as one pump type's fleet, one pump per log, and every test's interval is read at their
    /// median prior distance (from its `min_pumps` logs on).
    #[arg(value_name = "LOG", required = true)]
    pub logs: Vec<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Service limit: case-drain flow at the reference pressure, L/min (default 10.44 L/min).
    #[arg(
        long,
        value_name = "L/MIN",
        allow_negative_numbers = true,
        value_parser = positive("L/min")
    )]
    pub limit_l_min: Option<f64>,
    /// Reference pressure of the limit, MPa (default 19.31 MPa = 2800 psi).
    #[arg(long, value_name = "MPA", allow_negative_numbers = true, value_parser = positive("MPa"))]
    pub reference_mpa: Option<f64>,
    #[command(flatten)]
    pub log_args: LogArgs,
    #[command(flatten)]
    pub oil: OilArgs,
    /// The oil's temperature during the tests, °C, for logs without a temperature channel (a
    /// log's own channel wins). Used with an oil.
    #[arg(long, value_name = "CELSIUS", allow_negative_numbers = true)]
    pub oil_temperature: Option<f64>,
}

/// Read an estimator artifact of any method; the error names the file.
pub fn read_estimator(path: &Path) -> anyhow::Result<Artifact> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    Artifact::from_json(&text).with_context(|| format!("{}", path.display()))
}

fn channel(s: Signal) -> Channel {
    match s {
        Signal::Ps => Channel::Ps,
        Signal::Pcp => Channel::Pcp,
        Signal::Phi => Channel::Phi,
    }
}

pub fn run(args: PredictArgs) -> anyhow::Result<()> {
    let mut limit = ServiceLimit::default();
    if let Some(p) = args.reference_mpa {
        limit.reference_pressure_pa = p * 1e6;
    }
    if let Some(q) = args.limit_l_min {
        limit.case_drain_limit_m3_s = q / 60_000.0;
    }
    // Once, before any log (a limit that overflowed on the way to SI, e.g. `--reference-mpa 1e308`).
    limit.validate().map_err(|err| match &err {
        AssessmentError::BadLimit { field, reason } => {
            let flags = [
                ("reference_pressure_pa", "--reference-mpa"),
                ("case_drain_limit_m3_s", "--limit-l-min"),
            ];
            flags::core_field(&flags, field, reason).unwrap_or_else(|| err.into())
        }
        _ => err.into(),
    })?;
    let est = read_estimator(&args.model)?;
    let params = args.log_args.params()?;
    let analysis_config = args.log_args.analysis();
    let oil = args.oil.reference()?;
    if let Some(t_c) = args.oil_temperature {
        anyhow::ensure!(
            oil.is_some(),
            "'--oil-temperature' needs the oil: give '--oil GRADE' or '--oil-viscosities NU40,NU100'"
        );
        anyhow::ensure!(
            t_c.is_finite() && (-50.0..=150.0).contains(&t_c),
            "invalid value for '--oil-temperature': {t_c} °C is not an oil temperature (−50 to 150 °C)"
        );
    }
    let mut required: Vec<Channel> = est.signals().iter().map(|&s| channel(s)).collect();
    if !required.contains(&Channel::Ps) {
        required.insert(0, Channel::Ps);
    }
    let mut out = output::stdout();
    let mut results: Vec<Assessment> = Vec::new();
    let mut failed = 0;
    // Every log analysed first: with a spread calibration each test's interval is read at the
    // median distance of them all.
    let analysed: Vec<_> = args
        .logs
        .iter()
        .map(|path| {
            let analysis = args
                .log_args
                .read(path, required.clone())
                .and_then(|log| Ok(analyse(&log, &params, &est.grid(), &analysis_config)?))?;
            let distance = est.test_distance(&analysis.windows);
            Ok((analysis, distance))
        })
        .collect();
    let fleet = FleetSpread::of(
        &analysed
            .iter()
            .filter_map(|r: &anyhow::Result<_>| r.as_ref().ok().and_then(|(_, d)| *d))
            .collect::<Vec<f64>>(),
    );
    let fleet_interval = fleet.and_then(|f| est.fleet_interval(&f));
    if let Some(c) = est.spread_calibration()
        && fleet_interval.is_none()
        && est.log_calibration().is_none()
    {
        eprintln!(
            "note: {} of {} logs gave a prior distance; an interval read at the fleet needs {} pumps, so each test takes the estimator's own",
            fleet.map_or(0, |f| f.pumps),
            args.logs.len(),
            c.min_pumps
        );
    }
    for outcome in analysed {
        let outcome = outcome.and_then(|(mut a, distance)| {
            if a.oil_temperature_k.is_none() {
                a.oil_temperature_k = args.oil_temperature.map(|c| c + CELSIUS_ZERO_K);
            }
            let mut assessment = assess_in_fleet(
                &est,
                &a,
                &params,
                &limit,
                oil.as_ref(),
                fleet_interval.as_ref(),
            )?;
            assessment.spread_distance = distance;
            Ok(assessment)
        });
        match outcome {
            Ok(a) => {
                if !args.json {
                    // Each log's lines before the next log's errors on stderr.
                    print_human(&mut out, &a)?;
                    out.flush()?;
                }
                results.push(a);
            }
            Err(e) => {
                failed += 1;
                eprintln!("error: {e:#}");
            }
        }
    }
    if args.json {
        write_json(&mut out, &results)?;
        out.flush()?;
    }
    anyhow::ensure!(
        failed == 0,
        "{failed} of {} logs gave no estimate",
        args.logs.len()
    );
    Ok(())
}

fn print_human(out: &mut impl Write, a: &Assessment) -> std::io::Result<()> {
    let lpm = |q: f64| q * 60_000.0;
    writeln!(out, "{}:", a.source)?;
    for s in &a.steps {
        writeln!(
            out,
            "  step #{:<3} onset {:>8.4} s  Y_rslope {:.3}  [{:.3}, {:.3}]{}",
            s.step,
            s.onset_s,
            s.prediction.value,
            s.prediction.lower,
            s.prediction.upper,
            if s.prediction.nominal_model {
                "  (the type's model to within the noise: the thesis's estimator)"
            } else {
                ""
            }
        )?;
    }
    writeln!(
        out,
        "  test: Y_rslope {:.3} (median of {} of {} steps, spread σ {:.3}), {:.0} % interval [{:.3}, {:.3}]{}",
        a.leakage_factor,
        a.steps.len(),
        a.steps_found,
        a.spread,
        a.level * 100.0,
        a.lower,
        a.upper,
        match (a.interval_basis, &a.fleet_interval) {
            (IntervalBasis::FleetSpread, Some(f)) => format!(
                " (read at the fleet of {} logs: median prior distance {:.2})",
                f.fleet.pumps, f.fleet.median_distance
            ),
            (IntervalBasis::SimulatedOnly, _) =>
                " (the estimator's own, cross-validated on simulated samples: `pumpwatch calibrate` states one for your pumps from labelled logs, `calibrate-spread` from a fleet of logs)"
                    .into(),
            _ => String::new(),
        }
    )?;
    if let Some(d) = a.spread_distance {
        writeln!(out, "  prior distance from the type's model {d:.2} (–)")?;
    }
    if let Some(speed) = &a.speed {
        writeln!(
            out,
            "  shaft speed {:.1} rev/min ({}); swash read at the type's nominal speed ×{:.4}",
            speed.rpm,
            match speed.source {
                pumpwatch_core::signal::FrequencySource::Speed => "given or the speed channel",
                pumpwatch_core::signal::FrequencySource::Spectrum => "from the piston line of Ps",
                pumpwatch_core::signal::FrequencySource::Nominal => "the type's nominal speed",
            },
            speed.flow_gain_factor
        )?;
    }
    writeln!(
        out,
        "  R_slope {:.3e} m³/(s·Pa); case drain {:.2} L/min at {:.2} MPa (operating), {:.2} L/min at {:.2} MPa (reference)",
        a.r_slope_m3_s_pa,
        lpm(a.case_drain_at_operating_m3_s),
        a.operating_pressure_pa / 1e6,
        lpm(a.case_drain_at_reference_m3_s),
        a.limit.reference_pressure_pa / 1e6
    )?;
    if let Some(n) = &a.normalised {
        writeln!(
            out,
            "  at {:.1} °C (the test at {:.1} °C, ν ratio {:.3}): Y_rslope {:.3} [{:.3}, {:.3}], R_slope {:.3e} m³/(s·Pa), case drain {:.2} L/min at {:.2} MPa (reference) — classed on this",
            n.reference_temperature_k - CELSIUS_ZERO_K,
            n.temperature_k - CELSIUS_ZERO_K,
            n.viscosity_ratio,
            n.leakage_factor,
            n.lower,
            n.upper,
            n.r_slope_m3_s_pa,
            lpm(n.case_drain_at_reference_m3_s),
            a.limit.reference_pressure_pa / 1e6
        )?;
    }
    writeln!(
        out,
        "  {} (limit {:.2} L/min at {:.2} MPa, ±{:.0} % band)",
        if a.class_decided {
            a.class.label().to_owned()
        } else {
            format!("inconclusive (the estimate alone: {})", a.class.label())
        },
        lpm(a.limit.case_drain_limit_m3_s),
        a.limit.reference_pressure_pa / 1e6,
        a.limit.band * 100.0
    )?;
    for warning in &a.warnings {
        writeln!(out, "  warning: {warning}")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Command;

    fn help(id: &str) -> String {
        let command = PredictArgs::augment_args(Command::new("predict"));
        let arg = command
            .get_arguments()
            .find(|a| a.get_id() == id)
            .unwrap_or_else(|| panic!("no argument {id}"));
        arg.get_help().expect("documented").to_string()
    }

    #[test]
    fn help_quotes_the_default_limit_as_the_output_prints_it() {
        let limit = ServiceLimit::default();
        let l_min = format!(
            "default {:.2} L/min",
            limit.case_drain_limit_m3_s * 60_000.0
        );
        assert!(help("limit_l_min").contains(&l_min), "{l_min}");
        let mpa = format!("default {:.2} MPa", limit.reference_pressure_pa / 1e6);
        assert!(help("reference_mpa").contains(&mpa), "{mpa}");
    }
}
