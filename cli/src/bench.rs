//! `pumpwatch bench …`: wall-time medians of the core computations on one thread.

use super::flags::positive;
use super::output;
use super::simulate::{RTOL, scenario_error};
use clap::{Args, Subcommand};
use pumpwatch_core::params::PumpParams;
use pumpwatch_core::scenario::{StepTest, simulate};
use pumpwatch_core::solve::Method;
use std::io::Write;
use std::time::{Duration, Instant};

#[derive(Debug, Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub what: BenchTarget,
}

#[derive(Debug, Subcommand)]
pub enum BenchTarget {
    /// One standard step transient (MODEL.md window, 300 points, rtol 1e-6).
    Simulate {
        /// Method to time; `all` compares every method.
        #[arg(long, default_value = "rodas4")]
        method: String,
        /// Timed runs per method (after 10 warm-up runs).
        #[arg(long, default_value_t = 200)]
        runs: usize,
        /// Relative tolerance (default: the library's, 1e-6).
        #[arg(long, allow_negative_numbers = true, value_parser = positive(RTOL))]
        rtol: Option<f64>,
        /// Absolute tolerance as a fraction of each state's typical magnitude (default: the
        /// library's, 1e-5).
        #[arg(
            long,
            allow_negative_numbers = true,
            value_parser = positive("a fraction of each state's typical magnitude")
        )]
        atol: Option<f64>,
    },
    /// The analysis: the whole Table 2.3 sensitivity table (19 parameters × 6 features) and the
    /// Table 3.1 pole study.
    Analysis {
        /// Timed runs of each.
        #[arg(long, default_value_t = 5)]
        runs: usize,
    },
    /// A 60 s, 3-channel, 10 kHz rig log: reading + filtering + spectra + step detection +
    /// prediction, and the peak memory of one pass (in a child process).
    Log {
        /// Timed runs (after one warm-up).
        #[arg(long, default_value_t = 5)]
        runs: usize,
        /// Also write the log's bytes to this file (for the pandas anchor,
        /// `tests/bench/pandas_log.py`).
        #[arg(long)]
        csv_out: Option<std::path::PathBuf>,
    },
    /// Internal: one pass over FILE with MODEL in a fresh process, printing its peak memory.
    #[command(hide = true)]
    LogMemory {
        file: std::path::PathBuf,
        model: std::path::PathBuf,
    },
    /// The estimator: a 1000-sample dataset on all cores, one PCA fit, 10-fold CV over k = 1…100,
    /// training the default estimator (3000 nuisance samples, 8 local experts), one prediction.
    Estimator {
        /// Timed runs of the dataset and the CV (the PCA and the prediction run 20× / 10000× more).
        #[arg(long, default_value_t = 5)]
        runs: usize,
    },
}

/// Median, min and max of `runs` calls of `f`, after 10 warm-up calls.
fn time_runs(runs: usize, f: impl FnMut()) -> (Duration, Duration, Duration) {
    time_runs_n(runs, 10, f)
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn bench_estimator(out: &mut impl Write, runs: usize) -> anyhow::Result<()> {
    use pumpwatch_core::dataset::{DatasetConfig, generate};
    use pumpwatch_core::estimator::{GridSample, Recipe, TrainConfig, design_matrix, train};
    use pumpwatch_core::grid::Signal;
    use pumpwatch_core::pca::{Pca, Standardiser};
    use std::sync::atomic::AtomicBool;
    let no = AtomicBool::new(false);
    let config = DatasetConfig {
        samples: 1000,
        seed: 1,
        ..Default::default()
    };
    writeln!(
        out,
        "estimator benchmarks ({} rayon threads)",
        rayon::current_num_threads()
    )?;
    let mut ds = None;
    let (med, min, max) = time_runs_n(runs, 1, || {
        ds = Some(generate(&config, &|_| {}, &no).expect("dataset"))
    });
    let ds = ds.expect("ran");
    writeln!(
        out,
        "dataset 1000 samples, all cores   median {:>9.3} ms  min {:>9.3}  max {:>9.3}",
        ms(med),
        ms(min),
        ms(max)
    )?;
    let tc = TrainConfig::default();
    let (x, _) = design_matrix(&ds, &tc);
    let (med, min, max) = time_runs_n(runs * 4, 1, || {
        let z = Standardiser::fit(x.as_ref()).transform(x.as_ref());
        std::hint::black_box(Pca::fit(z.as_ref()).expect("pca"));
    });
    writeln!(
        out,
        "PCA fit 1000 × 897                median {:>9.3} ms  min {:>9.3}  max {:>9.3}",
        ms(med),
        ms(min),
        ms(max)
    )?;
    let mut est = None;
    let (med, min, max) = time_runs_n(runs, 1, || {
        est = Some(train(&ds, &tc, &|_| {}, &no).expect("train"))
    });
    writeln!(
        out,
        "10-fold CV k = 1…100 + final fit   median {:>9.3} ms  min {:>9.3}  max {:>9.3}",
        ms(med),
        ms(min),
        ms(max)
    )?;
    let est = est.expect("ran");
    // The recommended estimator (`Recipe::recommended`, docs/assessment.md): 3000 samples with
    // the rig's nuisance draws, noise augmentation, 8 local experts (issue 13's ≤ 10 s on 2
    // cores).
    let recipe = Recipe::recommended(&Signal::ALL);
    let nuisance = generate(&recipe.dataset(3000, 2), &|_| {}, &no).expect("nuisance dataset");
    let default_training = recipe.train_config();
    let (med, min, max) = time_runs_n(runs.min(3), 0, || {
        std::hint::black_box(train(&nuisance, &default_training, &|_| {}, &no).expect("train"));
    });
    writeln!(
        out,
        "default estimator, 3000 nuisance + 3000 nominal samples, 8 experts, nominal branch  median {:>9.1} ms  min {:>9.1}  max {:>9.1}",
        ms(med),
        ms(min),
        ms(max)
    )?;
    let sample = GridSample::from_dataset(&ds, 0);
    let (med, min, max) = time_runs(10_000, || {
        std::hint::black_box(est.predict(&sample).expect("predict"));
    });
    writeln!(
        out,
        "one prediction (k = {:>3})           median {:>9.4} ms  min {:>9.4}  max {:>9.4}",
        est.k,
        ms(med),
        ms(min),
        ms(max)
    )?;
    out.flush()?;
    Ok(())
}

fn bench_analysis(out: &mut impl Write, runs: usize) -> anyhow::Result<()> {
    use pumpwatch_core::analysis::{
        Feature, Parameter, SensitivitySetup, pole_study, sensitivity_table, table_3_1_points,
    };
    use pumpwatch_core::reproduction::table_3_1_params;
    use std::sync::atomic::AtomicBool;
    let no = AtomicBool::new(false);
    let setup = SensitivitySetup::table_2_1()?;
    writeln!(
        out,
        "analysis benchmarks ({} rayon threads)",
        rayon::current_num_threads()
    )?;
    let (med, min, max) = time_runs_n(runs, 1, || {
        std::hint::black_box(
            sensitivity_table(&setup, &Parameter::TABLE_2_3, &Feature::ALL, &|_| {}, &no)
                .expect("sensitivity"),
        );
    });
    writeln!(
        out,
        "sensitivity table 19 × 6 (39 transients)  median {:>8.2} ms  min {:>8.2}  max {:>8.2}",
        ms(med),
        ms(min),
        ms(max)
    )?;
    let params = table_3_1_params(&PumpParams::default());
    let points = table_3_1_points();
    let (med, min, max) = time_runs_n(runs, 1, || {
        std::hint::black_box(pole_study(&params, &points, &|_| {}, &no).expect("poles"));
    });
    writeln!(
        out,
        "pole study IC1–IC5 × (5 leakages + 3 β_ps)  median {:>8.2} ms  min {:>8.2}  max {:>8.2}",
        ms(med),
        ms(min),
        ms(max)
    )?;
    out.flush()?;
    Ok(())
}

/// Median, min and max of `runs` calls of `f`, after `warmup` calls.
fn time_runs_n(runs: usize, warmup: usize, mut f: impl FnMut()) -> (Duration, Duration, Duration) {
    for _ in 0..warmup {
        f();
    }
    let mut times: Vec<Duration> = (0..runs.max(1))
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed()
        })
        .collect();
    times.sort();
    (times[times.len() / 2], times[0], times[times.len() - 1])
}

/// Read, analyse and assess one log held in memory.
fn log_pipeline(
    name: &str,
    bytes: &[u8],
    est: &dyn pumpwatch_core::estimator::StepEstimator,
) -> anyhow::Result<pumpwatch_core::assessment::Assessment> {
    use pumpwatch_core::assessment::{AnalysisConfig, ServiceLimit, analyse, assess};
    use pumpwatch_core::log::{ReadOptions, read_log};
    let params = PumpParams::default();
    let log = read_log(name, bytes, &ReadOptions::default())?;
    let analysis = analyse(&log, &params, &est.grid(), &AnalysisConfig::default())?;
    Ok(assess(est, &analysis, &params, &ServiceLimit::default())?)
}

/// Resident-set figures of this process from /proc (Linux), bytes: (current, peak).
fn rss_bytes() -> Option<(u64, u64)> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let field = |name: &str| {
        status
            .lines()
            .find(|l| l.starts_with(name))?
            .split_whitespace()
            .nth(1)?
            .parse::<u64>()
            .ok()
            .map(|kb| kb * 1024)
    };
    Some((field("VmRSS:")?, field("VmHWM:")?))
}

fn bench_log_memory(
    out: &mut impl Write,
    file: &std::path::Path,
    model: &std::path::Path,
) -> anyhow::Result<()> {
    let est = super::predict::read_estimator(model)?;
    // Reset the peak to the current resident set (Linux ≥ 4.0), then one pass from the file.
    std::fs::write("/proc/self/clear_refs", "5")?;
    let (base, _) = rss_bytes().ok_or_else(|| anyhow::anyhow!("no /proc/self/status"))?;
    let bytes = std::fs::read(file)?;
    let a = log_pipeline(&file.display().to_string(), &bytes, &est)?;
    std::hint::black_box(&a);
    drop(bytes);
    let (_, peak) = rss_bytes().ok_or_else(|| anyhow::anyhow!("no /proc/self/status"))?;
    writeln!(out, "{}", peak.saturating_sub(base))?;
    out.flush()?;
    Ok(())
}

fn bench_log(
    out: &mut impl Write,
    runs: usize,
    csv_out: Option<&std::path::Path>,
) -> anyhow::Result<()> {
    use pumpwatch_core::dataset::{DatasetConfig, generate};
    use pumpwatch_core::estimator::{NoiseConfig, TrainConfig, train};
    use pumpwatch_core::rig::{self, DaqDialect, PressureUnit, RigConfig};
    use std::sync::atomic::AtomicBool;
    let log = rig::run(&RigConfig {
        r_slope_factor: 1.2,
        steps: 29,
        duration_s: Some(60.0),
        sample_rate_hz: 10_000.0,
        ..RigConfig::default()
    })?;
    let csv = log
        .to_csv(DaqDialect::Comma, PressureUnit::Psi)
        .into_bytes();
    drop(log);
    if let Some(path) = csv_out {
        std::fs::write(path, &csv)?;
    }
    // The prediction's cost does not depend on the training-set size: 300 samples suffice here.
    let ds = generate(
        &DatasetConfig {
            samples: 300,
            ..DatasetConfig::default()
        },
        &|_| {},
        &AtomicBool::new(false),
    )?;
    let est = train(
        &ds,
        &TrainConfig {
            noise: Some(NoiseConfig::default()),
            max_pcs: 40,
            ..TrainConfig::default()
        },
        &|_| {},
        &AtomicBool::new(false),
    )?;
    let first = log_pipeline("bench.csv", &csv, &est)?;
    writeln!(
        out,
        "60 s, 3 channels + time, 10 kHz rig log: {:.1} MB, {} steps found, {} used; one thread for the pipeline",
        csv.len() as f64 / 1e6,
        first.steps_found,
        first.steps.len()
    )?;
    let params = PumpParams::default();
    let (med, min, max) = time_runs_n(runs, 1, || {
        std::hint::black_box(log_pipeline("bench.csv", &csv, &est).expect("ran once already"));
    });
    writeln!(
        out,
        "read + filter + spectra + steps + prediction  median {:>8.1} ms  min {:>8.1}  max {:>8.1}",
        ms(med),
        ms(min),
        ms(max)
    )?;
    use pumpwatch_core::assessment::{AnalysisConfig, analyse};
    use pumpwatch_core::log::{ReadOptions, read_log};
    let (read_med, _, _) = time_runs_n(runs, 1, || {
        std::hint::black_box(read_log("bench.csv", &csv, &ReadOptions::default()).expect("reads"));
    });
    let parsed = read_log("bench.csv", &csv, &ReadOptions::default())?;
    let (analyse_med, _, _) = time_runs_n(runs, 1, || {
        std::hint::black_box(
            analyse(&parsed, &params, &est.grid, &AnalysisConfig::default()).expect("analyses"),
        );
    });
    writeln!(
        out,
        "  of which reading {:.1} ms ({:.0} MB/s), filter + spectra + steps + windows {:.1} ms",
        ms(read_med),
        csv.len() as f64 / 1e6 / read_med.as_secs_f64(),
        ms(analyse_med)
    )?;

    let dir = std::env::temp_dir().join(format!("pumpwatch-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let (file, model) = (dir.join("bench.csv"), dir.join("model.json"));
    std::fs::write(&file, &csv)?;
    std::fs::write(&model, est.to_json())?;
    let probe = std::process::Command::new(std::env::current_exe()?)
        .args(["bench", "log-memory"])
        .arg(&file)
        .arg(&model)
        .output()?;
    let _ = std::fs::remove_dir_all(&dir);
    anyhow::ensure!(
        probe.status.success(),
        "memory probe failed: {}",
        String::from_utf8_lossy(&probe.stderr)
    );
    let peak: f64 = String::from_utf8_lossy(&probe.stdout).trim().parse()?;
    writeln!(
        out,
        "peak memory of one pass (resident-set growth, file bytes included): {:.1} MB = {:.2} × the file",
        peak / 1e6,
        peak / csv.len() as f64
    )?;
    out.flush()?;
    Ok(())
}

/// The solver settings that come from flags.
const FLAGS: &[(&str, &str)] = &[
    ("solver.rtol", "--rtol"),
    ("solver.atol_relative_to_scale", "--atol"),
];

pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    // Line-buffered: each figure shows as soon as it is measured.
    let out = &mut output::stdout_lines();
    match args.what {
        BenchTarget::Log { runs, csv_out } => bench_log(out, runs, csv_out.as_deref())?,
        BenchTarget::LogMemory { file, model } => bench_log_memory(out, &file, &model)?,
        BenchTarget::Estimator { runs } => bench_estimator(out, runs)?,
        BenchTarget::Analysis { runs } => bench_analysis(out, runs)?,
        BenchTarget::Simulate {
            method,
            runs,
            rtol,
            atol,
        } => {
            let defaults = StepTest::default().solver;
            let rtol = rtol.unwrap_or(defaults.rtol);
            let atol = atol.unwrap_or(defaults.atol_relative_to_scale);
            let methods: Vec<Method> = if method == "all" {
                Method::ALL.to_vec()
            } else {
                vec![method.parse().map_err(anyhow::Error::msg)?]
            };
            let params = PumpParams::default();
            writeln!(
                out,
                "one standard step transient (0.05 → 0.4 s, 300 points, rtol {rtol:e}, atol {atol:e} × typical scale), one thread, {runs} runs"
            )?;
            writeln!(
                out,
                "error: largest deviation from a BDF run at 1e-4 × the tolerance, in Ps / Pcp (fraction of the step height) and phi (rad)"
            )?;
            let base = pumpwatch_core::solve::SolverConfig {
                rtol,
                atol_relative_to_scale: atol,
                ..defaults
            };
            let reference = simulate(
                &params,
                &StepTest {
                    // The reference method, whatever the default.
                    solver: base.tightened(1e-4).with_method(Method::Bdf),
                    ..StepTest::default()
                },
            )
            .map_err(|err| scenario_error(FLAGS, err))?;
            writeln!(
                out,
                "{:<10} {:>10} {:>10} {:>10} {:>7} {:>6} {:>6} {:>6} {:>6}  error Ps / Pcp / phi",
                "method", "median", "min", "max", "steps", "rej", "rhs", "jac", "lu"
            )?;
            for m in methods {
                let test = StepTest {
                    solver: base.with_method(m),
                    ..StepTest::default()
                };
                let tr = simulate(&params, &test).map_err(|err| scenario_error(FLAGS, err))?;
                let stats = tr.stats;
                let error = tr.deviation_from(&reference);
                let (median, min, max) = time_runs(runs, || {
                    std::hint::black_box(simulate(&params, &test).expect("ran once already"));
                });
                writeln!(
                    out,
                    "{:<10} {:>8.3} ms {:>7.3} ms {:>7.3} ms {:>7} {:>6} {:>6} {:>6} {:>6}  {:.1e} / {:.1e} / {:.1e}",
                    m.name(),
                    median.as_secs_f64() * 1e3,
                    min.as_secs_f64() * 1e3,
                    max.as_secs_f64() * 1e3,
                    stats.steps,
                    stats.rejected_steps,
                    stats.rhs_evals,
                    stats.jacobian_evals,
                    stats.lu_factorisations,
                    error.ps_of_step,
                    error.pcp_of_step,
                    error.phi_rad,
                )?;
            }
            // What of the transient is not integration: the two steady states (damped Newton).
            let test = StepTest::default();
            let model = pumpwatch_core::model::PumpModel::new(&params, test.k_load_before_m2);
            let after = model.with_k_load(test.k_load_after_m2);
            let (median, _, _) = time_runs(runs, || {
                std::hint::black_box(pumpwatch_core::steady::steady_state(&model).expect("steady"));
                std::hint::black_box(pumpwatch_core::steady::steady_state(&after).expect("steady"));
            });
            writeln!(
                out,
                "of which the steady states before and after the step: {:.1} µs",
                median.as_secs_f64() * 1e6
            )?;
        }
    }
    out.flush()?;
    Ok(())
}
