//! `pumpwatch reproduce experimental`: the thesis's Chapter 5 studies, on virtual-rig logs
//! instead of its three worn pumps: the filter-cutoff comparison (Figs. 5.8–5.10), the
//! noise-augmentation study (Figs. 5.15–5.28) and the small-step study (Figs. 5.29–5.31).

use pumpwatch_core::assessment::{AnalysisConfig, Cutoff, FilterConfig};
use pumpwatch_core::dataset::{Dataset, DatasetConfig, generate};
use pumpwatch_core::estimator::{Estimator, NoiseConfig, PerSignal, TrainConfig, train};
use pumpwatch_core::grid::Signal;
use pumpwatch_core::operating_point::k_load_for_pump_pressure;
use pumpwatch_core::params::{PumpParams, R_SLOPE_MEDIAN_M3_S_PA};
use pumpwatch_core::rig::{Mismatch, RigConfig};
use pumpwatch_core::scenario::StepTest;
use pumpwatch_core::trial::{self, TrialConfig, TrialReport};
use std::fmt::Write as _;
use std::sync::atomic::AtomicBool;

const LOGS: usize = 20;

fn dataset(test: StepTest) -> anyhow::Result<Dataset> {
    Ok(generate(
        &DatasetConfig {
            test,
            ..DatasetConfig::default()
        },
        &|_| {},
        &AtomicBool::new(false),
    )?)
}

fn fit(ds: &Dataset, signals: &[Signal], noise: NoiseConfig) -> anyhow::Result<Estimator> {
    Ok(train(
        ds,
        &TrainConfig {
            signals: signals.to_vec(),
            noise: Some(noise),
            ..TrainConfig::default()
        },
        &|_| {},
        &AtomicBool::new(false),
    )?)
}

fn score(est: &Estimator, config: &TrialConfig) -> TrialReport {
    trial::run(
        est,
        &PumpParams::default(),
        config,
        &|_, _| {},
        &AtomicBool::new(false),
    )
}

fn base_trial() -> TrialConfig {
    TrialConfig {
        logs: LOGS,
        ..TrialConfig::default()
    }
}

/// The true leakage factors of Table C.1's pumps 165 (end of life), 167 (mid life) and 172
/// (slight wear), as rig pumps.
fn thesis_pumps() -> [f64; 3] {
    [1.06e-11, 8.75e-12, 1.33e-12].map(|r| r / R_SLOPE_MEDIAN_M3_S_PA)
}

/// Estimate − truth on one log of each thesis pump (seeds 30000–30002), under `config`, as the
/// table's three cells (`+0.012 | –0.034 | –`).
fn pump_errors(est: &Estimator, config: &TrialConfig) -> String {
    thesis_pumps()
        .into_iter()
        .enumerate()
        .map(|(i, y)| {
            let one = TrialConfig {
                logs: 1,
                r_slope_range: (y, y),
                seed: 30_000 + i as u64,
                ..config.clone()
            };
            score(est, &one).logs[0]
                .estimate
                .map_or("–".into(), |e| format!("{:+.3}", e - y))
        })
        .collect::<Vec<String>>()
        .join(" | ")
}

/// The RMSE cell, saying how many logs gave no estimate.
fn rmse_cell(r: &TrialReport) -> String {
    if r.failures > 0 {
        format!(
            "{:.3} ({} of {} logs without estimate)",
            r.rmse,
            r.failures,
            r.logs.len()
        )
    } else {
        format!("{:.3}", r.rmse)
    }
}

pub fn tables() -> anyhow::Result<String> {
    let mut md = String::new();
    let started = std::time::Instant::now();
    writeln!(
        md,
        "## Chapter 5 on virtual-rig logs (`pumpwatch reproduce experimental`)\n\n\
         The thesis's logs are not in the seed; these studies run on rig logs (`pumpwatch rig`, \
         mismatch `typical` unless stated: see `core/src/rig.rs`), {LOGS} logs per cell with true \
         Y_rslope spread evenly over 0.01–1.99, 4 rising steps each at 5 kHz (10 kHz for the \
         filter study), seeds from 10000. Estimators: 1000 simulated samples (Table 4.2 box, \
         onset-aligned windows), 10-fold CV, k by the one-standard-error rule, noise augmentation \
         as stated (default: MODEL.md's gain σ 0.05, bias ±0.2 MPa/±0.2°, noise σ 0.05 MPa/0.05°). \
         RMSE is of the test's estimate (median over its steps) of Y_rslope.\n"
    )?;
    let ds = dataset(StepTest::default())?;
    let all = fit(&ds, &Signal::ALL, NoiseConfig::default())?;

    filter_cutoffs(&mut md, &all)?;
    noise_augmentation(&mut md, &ds, &all)?;
    small_steps(&mut md)?;
    writeln!(
        md,
        "\nPump errors are estimate − truth of one log each (seeds 30000–30002; Y_rslope 1.777, \
         1.467, 0.223). Computed in {:.0} s.\n",
        started.elapsed().as_secs_f64()
    )?;
    Ok(md)
}

/// The filter cutoff (Table 5.2, Figs. 5.8–5.10), scored with the estimator `all`.
fn filter_cutoffs(md: &mut String, all: &Estimator) -> anyhow::Result<()> {
    writeln!(
        md,
        "### Filter cutoff (Table 5.2, Figs. 5.8–5.10)\n\n\
         Zero-phase Butterworth, order 4 each way. The rig's pump turns at 1740 rpm ± 0.5 % \
         (shaft ≈ 29 Hz, piston ≈ 261 Hz); the thesis's cutoffs are kept as printed. \
         Thesis: 27 and 30 Hz fail, 2700 Hz is erratic, 243 Hz (90 % of the piston frequency) \
         is good for all pumps.\n\n\
         | cutoff | RMSE, {LOGS} logs | bias | error pump 165 | pump 167 | pump 172 |\n|---|---|---|---|---|---|"
    )?;
    let cutoffs: [(&str, Cutoff); 6] = [
        ("27 Hz (90 % shaft)", Cutoff::Fixed { hz: 27.0 }),
        ("30 Hz (shaft)", Cutoff::Fixed { hz: 30.0 }),
        ("243 Hz (90 % piston)", Cutoff::Fixed { hz: 243.0 }),
        ("270 Hz (piston)", Cutoff::Fixed { hz: 270.0 }),
        ("2700 Hz", Cutoff::Fixed { hz: 2700.0 }),
        (
            "default: 0.9 × piston line found",
            Cutoff::PistonFraction { fraction: 0.9 },
        ),
    ];
    for (name, cutoff) in cutoffs {
        let analysis = AnalysisConfig {
            filter: FilterConfig {
                cutoff,
                ..FilterConfig::default()
            },
            ..AnalysisConfig::default()
        };
        let mut config = base_trial();
        config.rig.sample_rate_hz = 10_000.0;
        config.analysis = analysis;
        let r = score(all, &config);
        let per_pump = pump_errors(all, &config);
        writeln!(
            md,
            "| {name} | {} | {:+.3} | {per_pump} |",
            rmse_cell(&r),
            r.bias
        )?;
    }

    Ok(())
}

/// Noise augmentation (Figs. 5.15–5.28): one parameter varied at a time, estimators trained on
/// `ds`; and `all` by the rig's mismatch level.
fn noise_augmentation(md: &mut String, ds: &Dataset, all: &Estimator) -> anyhow::Result<()> {
    writeln!(
        md,
        "\n### Noise augmentation (Figs. 5.15–5.28)\n\n\
         One parameter varied at a time from MODEL.md's defaults; RMSE on {LOGS} typical rig logs. \
         Thesis: bias has no clear effect; some gain helps the worn pumps; for pressures only, a \
         gain of 15–20 % is best; with all three signals the error falls below 0.2, with \
         pressures only about 0.4.\n\n\
         | training noise | all three | Ps, Pcp | φ |\n|---|---|---|---|"
    )?;
    let sets: [&[Signal]; 3] = [&Signal::ALL, &[Signal::Ps, Signal::Pcp], &[Signal::Phi]];
    let d = NoiseConfig::default();
    let mut rows: Vec<(String, NoiseConfig)> = Vec::new();
    for g in [0.0, 0.05, 0.1, 0.15, 0.2] {
        rows.push((
            format!("gain σ {g}"),
            NoiseConfig {
                gain_sigma: PerSignal::all(g),
                ..d
            },
        ));
    }
    for f in [0.0, 0.5, 2.0] {
        rows.push((
            format!(
                "white noise × {f} (σ {:.3} MPa / {:.3}°)",
                0.05 * f,
                0.05 * f
            ),
            NoiseConfig {
                noise_sigma: PerSignal {
                    ps: d.noise_sigma.ps * f,
                    pcp: d.noise_sigma.pcp * f,
                    phi: d.noise_sigma.phi * f,
                },
                ..d
            },
        ));
    }
    for f in [0.0, 2.0] {
        rows.push((
            format!("bias × {f} (±{:.1} MPa / ±{:.1}°)", 0.2 * f, 0.2 * f),
            NoiseConfig {
                bias_half_width: PerSignal {
                    ps: d.bias_half_width.ps * f,
                    pcp: d.bias_half_width.pcp * f,
                    phi: d.bias_half_width.phi * f,
                },
                ..d
            },
        ));
    }
    for (name, noise) in rows {
        let mut cells = Vec::new();
        for set in sets {
            let est = fit(ds, set, noise)?;
            let r = score(&est, &base_trial());
            cells.push(format!("{:.3}", r.rmse));
        }
        writeln!(md, "| {name} | {} |", cells.join(" | "))?;
    }
    let mut mismatch_row = Vec::new();
    for m in [Mismatch::None, Mismatch::Typical, Mismatch::Harsh] {
        let config = TrialConfig {
            rig: RigConfig {
                mismatch: m,
                ..base_trial().rig
            },
            ..base_trial()
        };
        mismatch_row.push(format!("{m:?} {}", rmse_cell(&score(all, &config))));
    }
    writeln!(
        md,
        "\nDefault noise, all three signals, by rig mismatch: {}.\n",
        mismatch_row.join(", ")
    )?;

    Ok(())
}

/// Small steps at rising pressure (Figs. 5.29–5.31), each with its own training set.
fn small_steps(md: &mut String) -> anyhow::Result<()> {
    writeln!(
        md,
        "### Small steps at three pressures (Figs. 5.29–5.31)\n\n\
         Steps of the pump pressure 3.5 → 7.5, 7.5 → 11.5 and 11.5 → 15.5 MPa at the Table C.4 \
         flow setting; for each, the training set is simulated at that step and the rig steps \
         there too. Thesis: conflicting — low pressure best for the worn pumps 165/167, high \
         pressure for the healthy 172.\n\n\
         | step | RMSE, {LOGS} logs | error pump 165 | pump 167 | pump 172 |\n|---|---|---|---|---|"
    )?;
    let params = PumpParams::default();
    for (lo, hi) in [(3.5e6, 7.5e6), (7.5e6, 11.5e6), (11.5e6, 15.5e6)] {
        let test = StepTest {
            k_load_before_m2: k_load_for_pump_pressure(&params, lo)?.0,
            k_load_after_m2: k_load_for_pump_pressure(&params, hi)?.0,
            ..StepTest::default()
        };
        let est = fit(&dataset(test)?, &Signal::ALL, NoiseConfig::default())?;
        let mut config = base_trial();
        config.rig.test = test;
        let r = score(&est, &config);
        let per_pump = pump_errors(&est, &config);
        writeln!(
            md,
            "| {:.1} → {:.1} MPa | {} | {per_pump} |",
            lo / 1e6,
            hi / 1e6,
            rmse_cell(&r)
        )?;
    }
    Ok(())
}
