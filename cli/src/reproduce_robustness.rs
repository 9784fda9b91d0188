//! `pumpwatch reproduce robustness`: how each estimator holds up when the pump is not the model
//! — estimator × rig (the own and the second, `core::second_rig`) × mismatch level × signal
//! set, on labelled logs that no training or selection saw: RMSE, bias, interval coverage and width, and the time to assess a test.

use anyhow::Context as _;
use pumpwatch_core::assessment::{AnalysisConfig, ServiceLimit, analyse, assess};
use pumpwatch_core::dataset::{Dataset, DatasetConfig, NuisanceRanges, generate};
use pumpwatch_core::estimator::model_fit::ModelFitEstimator;
use pumpwatch_core::estimator::plateau::PlateauEstimator;
use pumpwatch_core::estimator::{
    Estimator, LocalConfig, NoiseConfig, Recipe, StepEstimator, TrainConfig, train,
};
use pumpwatch_core::grid::Signal;
use pumpwatch_core::log::{ReadOptions, read_log};
use pumpwatch_core::params::PumpParams;
use pumpwatch_core::rig::{self, DaqDialect, Mismatch, PressureUnit};
use pumpwatch_core::second_rig::BenchLevel;
use pumpwatch_core::trial::{self, SecondRigTrial, SpreadConfig, TrialConfig, TrialReport};
use std::fmt::Write as _;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Logs per cell.
const LOGS: usize = 50;
/// Seed of the first log of every cell. The estimators' settings were chosen on the seeds from
/// 10000 (the trials' default); these logs were seen by nothing before the table.
const SEED: u64 = 40_000;
/// Seed of the first log of every cell on the second rig (`second_rig`), which no training or
/// choice of a setting ever used.
const SECOND_SEED: u64 = 60_000;
/// Training samples of every set.
const SAMPLES: usize = 3000;

/// A cell's rig and level.
#[derive(Clone, Copy)]
enum Cell {
    Own(Mismatch),
    Second(BenchLevel),
}

const CELLS: [Cell; 6] = [
    Cell::Own(Mismatch::None),
    Cell::Own(Mismatch::Typical),
    Cell::Own(Mismatch::Harsh),
    Cell::Second(BenchLevel::None),
    Cell::Second(BenchLevel::Typical),
    Cell::Second(BenchLevel::Harsh),
];

impl Cell {
    fn rig(self) -> &'static str {
        match self {
            Cell::Own(_) => "own",
            Cell::Second(_) => "second",
        }
    }

    fn level(self) -> String {
        match self {
            Cell::Own(m) => format!("{m:?}"),
            Cell::Second(l) => format!("{l:?}"),
        }
    }

    /// Score `est` on this cell's logs, `measure` kept as each log's distance.
    fn run(
        self,
        est: &(dyn StepEstimator + Sync),
        measure: &(dyn Fn(&pumpwatch_core::assessment::LogAnalysis) -> Option<f64> + Sync),
    ) -> TrialReport {
        let params = PumpParams::default();
        let no = AtomicBool::new(false);
        match self {
            Cell::Own(level) => {
                trial::run_measuring(est, &params, &trial_config(level), measure, &|_, _| {}, &no)
            }
            Cell::Second(level) => trial::run_second_rig(
                est,
                &params,
                &SecondRigTrial {
                    logs: LOGS,
                    seed: SECOND_SEED,
                    level,
                    ..SecondRigTrial::default()
                },
                measure,
                &|_, _| {},
                &no,
            ),
        }
    }
}

fn dataset(nuisance: Option<NuisanceRanges>, nominal_samples: usize) -> anyhow::Result<Dataset> {
    Ok(generate(
        &DatasetConfig {
            samples: SAMPLES,
            nuisance,
            nominal_samples,
            ..DatasetConfig::default()
        },
        &|_| {},
        &AtomicBool::new(false),
    )?)
}

/// One estimator of the table, trained.
struct Entry {
    name: String,
    signals: Vec<Signal>,
    estimator: Box<dyn StepEstimator + Sync>,
    /// The same estimator, when it is a PCA one (a model fit starts from it).
    pca: Option<Estimator>,
    train_s: f64,
}

fn pca(
    name: String,
    ds: &Dataset,
    signals: &[Signal],
    local: Option<LocalConfig>,
    noise: NoiseConfig,
    plateau_weight: Option<f64>,
) -> anyhow::Result<Entry> {
    let started = Instant::now();
    let est = train(
        ds,
        &TrainConfig {
            signals: signals.to_vec(),
            noise: Some(noise),
            local,
            plateau_weight,
            ..TrainConfig::default()
        },
        &|_| {},
        &AtomicBool::new(false),
    )?;
    Ok(Entry {
        name,
        signals: signals.to_vec(),
        estimator: Box::new(est.clone()),
        pca: Some(est),
        train_s: started.elapsed().as_secs_f64(),
    })
}

/// The model-based fit (`estimator::model_fit`, its default parameters and priors), started
/// from `start`, the nuisance set's plain PCA, made as the service and `pumpwatch train
/// --method model-fit` make it (`ModelFitEstimator::standard`). Its test interval is the
/// split-conformal one of its errors on 100 simulated steps with the set's `typical` nuisance,
/// a careful rig's transducer errors (gain σ 1 %, offsets ±0.3 % of 5000 psi and 25°) and white
/// noise of the filtered ripple's size (0.04 MPa, 0.02°).
fn model_fit(start: &Entry) -> anyhow::Result<Entry> {
    let started = Instant::now();
    let inner = start
        .pca
        .clone()
        .context("the model fit starts from a PCA estimator")?;
    let setup = DatasetConfig {
        samples: SAMPLES,
        nuisance: Some(NuisanceRanges::of(Mismatch::Typical)),
        ..DatasetConfig::default()
    };
    let est = ModelFitEstimator::standard(inner, &setup, 0.9, 777)?;
    Ok(Entry {
        name: "model fit (Levenberg–Marquardt on the model, 10 parameters), from the nuisance set's PCA"
            .into(),
        signals: Signal::ALL.to_vec(),
        estimator: Box::new(est),
        pca: None,
        train_s: start.train_s + started.elapsed().as_secs_f64(),
    })
}

fn trial_config(level: Mismatch) -> TrialConfig {
    let mut config = TrialConfig {
        logs: LOGS,
        seed: SEED,
        ..TrialConfig::default()
    };
    config.rig.mismatch = level;
    config
}

/// Median wall time of reading, analysing and assessing one 10-step rig log, ms.
fn assess_ms(est: &(dyn StepEstimator + Sync)) -> anyhow::Result<f64> {
    assess_and_ms(est, &|_| {})
}

/// [`assess_ms`], with `also` run on each analysis (a test's distance).
fn assess_and_ms(
    est: &(dyn StepEstimator + Sync),
    also: &dyn Fn(&pumpwatch_core::assessment::LogAnalysis),
) -> anyhow::Result<f64> {
    let log = rig::run(&rig::RigConfig {
        steps: 10,
        seed: SEED,
        ..rig::RigConfig::default()
    })?;
    let csv = log.to_csv(DaqDialect::Comma, PressureUnit::Psi);
    let params = PumpParams::default();
    let mut times = Vec::new();
    for _ in 0..5 {
        let started = Instant::now();
        let read = read_log("timing.csv", csv.as_bytes(), &ReadOptions::default())?;
        let analysis = analyse(&read, &params, &est.grid(), &AnalysisConfig::default())?;
        std::hint::black_box(assess(est, &analysis, &params, &ServiceLimit::default())?);
        also(&analysis);
        times.push(started.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    Ok(times[times.len() / 2])
}

fn mean_half_width(r: &TrialReport) -> f64 {
    let widths: Vec<f64> = r
        .logs
        .iter()
        .filter_map(|l| l.interval.map(|(a, b)| (b - a) / 2.0))
        .collect();
    widths.iter().sum::<f64>() / widths.len().max(1) as f64
}

fn signals_name(signals: &[Signal]) -> String {
    signals
        .iter()
        .map(|s| s.name())
        .collect::<Vec<_>>()
        .join(", ")
}

pub fn tables() -> anyhow::Result<String> {
    let started = Instant::now();
    let entries = entries()?;
    let mut md = String::new();
    write_header(&mut md)?;
    for e in &entries {
        let ms = assess_ms(e.estimator.as_ref())?;
        for cell in CELLS {
            let r = cell.run(e.estimator.as_ref(), &|_| None);
            writeln!(
                md,
                "| {} | {} | {} | {} | {:.3} | {:+.3} | {:.0} % | {:.3} | {} | {ms:.0} | {:.1} |",
                e.name,
                signals_name(&e.signals),
                cell.rig(),
                cell.level(),
                r.rmse,
                r.bias,
                100.0 * r.coverage,
                mean_half_width(&r),
                r.failures,
                e.train_s
            )?;
        }
    }
    fleet_rows(&mut md, &entries)?;
    writeln!(
        md,
        "\nComputed in {:.0} s on this machine.\n",
        started.elapsed().as_secs_f64()
    )?;
    Ok(md)
}

/// Every estimator of the table, trained on its set.
fn entries() -> anyhow::Result<Vec<Entry>> {
    let thesis = dataset(None, 0)?;
    let nuisance = dataset(Some(NuisanceRanges::of(Mismatch::Typical)), 0)?;
    // The harsh set with the nominal pump's samples after it; its first part is the harsh set
    // alone.
    let harsh_nominal = dataset(Some(NuisanceRanges::of(Mismatch::Harsh)), SAMPLES)?;
    let harsh = harsh_nominal.split_nominal().0;
    let three = Signal::ALL.to_vec();
    let pressures = vec![Signal::Ps, Signal::Pcp];
    let local = Some(LocalConfig::default());
    let mut entries = Vec::new();
    for signals in [&three, &pressures] {
        let noise = NoiseConfig::default();
        let recommended = Recipe::recommended(signals);
        let mark = |nuisance: Mismatch, nominal: bool, blended: bool| {
            if recommended.nuisance == nuisance
                && (recommended.nominal_samples > 0) == nominal
                && recommended.plateau_weight.is_some() == blended
            {
                " (default)"
            } else {
                ""
            }
        };
        for (name, set) in [
            ("PCA, thesis training set", &thesis),
            ("PCA, nuisance training set", &nuisance),
        ] {
            entries.push(pca(name.into(), set, signals, None, noise, None)?);
        }
        entries.push(pca(
            format!(
                "PCA + local experts, nuisance training set{}",
                mark(Mismatch::Typical, false, false)
            ),
            &nuisance,
            signals,
            local,
            noise,
            None,
        )?);
        entries.push(pca(
            format!(
                "PCA + local experts, harsh nuisance set, wide offsets{}",
                mark(Mismatch::Harsh, false, false)
            ),
            &harsh,
            signals,
            local,
            NoiseConfig::wide_offsets(),
            None,
        )?);
        if recommended.nominal_samples > 0 {
            entries.push(pca(
                format!(
                    "the same with a nominal branch ({SAMPLES} nominal samples){}",
                    mark(Mismatch::Harsh, true, false)
                ),
                &harsh_nominal,
                signals,
                local,
                NoiseConfig::wide_offsets(),
                None,
            )?);
        }
        if let Some(weight) = recommended.plateau_weight {
            entries.push(pca(
                format!(
                    "the same with the plateau baseline blended in ({:.0} % of each step's estimate){}",
                    100.0 * weight,
                    mark(Mismatch::Harsh, recommended.nominal_samples > 0, true)
                ),
                &harsh_nominal,
                signals,
                local,
                NoiseConfig::wide_offsets(),
                Some(weight),
            )?);
        }
    }
    // Three signals' "PCA, nuisance training set".
    entries.push(model_fit(&entries[1])?);
    let plateau_started = Instant::now();
    let plateau = PlateauEstimator::calibrated(&PumpParams::default(), &nuisance, 0.9)?;
    entries.push(Entry {
        name: "plateau baseline (flow balance, its line fitted on the nuisance set)".into(),
        signals: vec![Signal::Ps, Signal::Phi],
        estimator: Box::new(plateau),
        pca: None,
        train_s: plateau_started.elapsed().as_secs_f64(),
    });
    Ok(entries)
}

/// The table's introduction and head.
fn write_header(md: &mut String) -> anyhow::Result<()> {
    writeln!(
        md,
        "## Robustness to model mismatch (`pumpwatch reproduce robustness`)\n\n\
         Every estimator scored on the same labelled logs of two rigs: the project's own \
         (`own`: {LOGS} per mismatch level, see `core/src/rig.rs` for what each level varies, \
         4 rising steps at 5 kHz, seeds {SEED}–{}) and the second rig written apart from it for \
         validation (`second`: `core/src/second_rig.rs`, its own pumps and instruments, \
         {LOGS} per level, 4 rising steps at 5 and 2 kHz in turn, seeds \
         {SECOND_SEED}–{}); true Y_rslope spread evenly over 0.01–1.99. The estimators' \
         settings were chosen on other logs (the own rig's seeds from 10000); none of these was \
         seen by any training or choice. Training sets: {SAMPLES} simulated samples each — the thesis's (Table 4.2's \
         box, the nominal pump otherwise) and one with nuisance draws of the rig's `typical` \
         spread (17 lumped constants σ 2 %, K_ls ±3 %, load orifices ±2 %, margin after the \
         step −4…0 %) and one of the rig's `harsh` spread (σ 5 %, ±6 %, ±4 %, −8…+2 %); \
         MODEL.md's noise augmentation throughout, but for the harsh set, whose offsets are \
         widened to ±0.5 MPa and ±0.35° (1.5 × the harsh rig's ±1 % of full scale). \
         The nominal branch (`estimator::nominal`) reads a step the type's model explains to \
         within the noise by the thesis's estimator, trained on {SAMPLES} more samples of the \
         nominal pump. \
         The row marked (default) is what `Recipe::recommended` trains for its signal set. \
         The interval is each \
         estimator's own at 90 % (cross-validated, not calibrated on logs; the model fit's is \
         conformal on 100 simulated steps with the `typical` nuisance and a careful rig's \
         instruments). Time: reading, \
         analysing and assessing one 10-step, 10 kHz log, median of 5, one thread.\n\n\
         | estimator | signals | rig | mismatch | RMSE | bias | 90 % coverage | mean half-width | no estimate | assess ms | train s |\n\
         |---|---|---|---|---|---|---|---|---|---|---|",
        SEED + LOGS as u64 - 1,
        SECOND_SEED + LOGS as u64 - 1
    )?;
    Ok(())
}

/// The three-signal default once more, its test intervals read at the fleet
/// (`estimator::spread`): a spread calibration on simulated rig tests (`SpreadConfig`'s
/// defaults), each level's logs scored as one type's fleet.
fn fleet_rows(md: &mut String, entries: &[Entry]) -> anyhow::Result<()> {
    let default = entries
        .iter()
        .find(|e| e.signals == Signal::ALL && e.name.ends_with("(default)"))
        .context("the three-signal default")?;
    let est = default
        .pca
        .clone()
        .context("the default is a PCA estimator")?;
    let params = PumpParams::default();
    let config = SpreadConfig::default();
    let started = Instant::now();
    let calibration = trial::calibrate_spread(
        &est,
        &params,
        &DatasetConfig::default(),
        &config,
        &|_, _| {},
        &AtomicBool::new(false),
    )?;
    let calibrate_s = started.elapsed().as_secs_f64();
    let fit = calibration.fit_for(&est)?;
    let ms = assess_and_ms(&est, &|a| {
        std::hint::black_box(calibration.test_distance(&fit, &a.windows));
    })?;
    let name = format!(
        "the default, its interval read at the fleet ({} × {} simulated tests, seeds from {})",
        config.scales.len(),
        config.tests_per_scale,
        config.trial.seed
    );
    for cell in CELLS {
        let r = cell.run(&est, &|a| calibration.test_distance(&fit, &a.windows));
        let (interval, coverage) = r
            .fleet_coverage(&calibration)
            .context("every level's logs make a fleet")?;
        writeln!(
            md,
            "| {name} | {} | {} | {} | {:.3} | {:+.3} | {:.0} % | {:.3} | {} | {ms:.0} | {:.1} |",
            signals_name(&Signal::ALL),
            cell.rig(),
            cell.level(),
            r.rmse,
            r.bias,
            100.0 * coverage,
            interval.half_width,
            r.failures,
            default.train_s + calibrate_s
        )?;
    }
    writeln!(
        md,
        "\nThe last six rows: the fleet's median prior distance (the model fit's Σ((θ − μ)/σ)² of \
         its nuisance parameters, the first two steps of each test) sets every test's half-width, \
         interpolated between the calibration's spreads ({}): {}. Assess ms includes the two fits; \
         train s the calibration.",
        calibration.family().describe(),
        calibration
            .points
            .iter()
            .zip(calibration.point_labels())
            .map(|(p, label)| format!(
                "{label}: median {:.2}, ±{:.3}",
                p.median_distance, p.half_width
            ))
            .collect::<Vec<_>>()
            .join("; ")
    )?;
    Ok(())
}
