//! A large fleet for the service benchmarks (`tests/bench/service.sh`, `BENCHMARKS.md`): a pump
//! type with MODEL.md's parameters and default limits, a real estimator (trained here with noise
//! augmentation, or imported from a file `pumpwatch train` wrote) made the type's active one,
//! `--pumps` pumps at `--sites` sites with `--tests` step tests each spread over `--months`
//! months, an assessment per test, the pumps' health as the server computes it
//! (`fleet::recompute`), and an admin account to sign in with.
//!
//! ```sh
//! cargo run --release -p pumpwatch-server --example seed_fleet -- \
//!     --database sqlite:/tmp/bench/pw.db --pumps 1000 --tests 20 --admin-password bench-password
//! ```
//!
//! Every stored row is real: the tests' files are excerpts of virtual-rig logs around their
//! first step (`--log-from-s` to `--log-to-s`, at `--log-rate-hz`: 32.7 kB by default, so 20 000
//! of them make a 0.7 GB database), `--levels` of them, one per leakage level, each assessed once
//! by the estimator as the assessment job does. Each test stores its own copy of the log of the
//! level nearest its pump's wear at that date, with the pump's serial and the test's number in
//! the preamble — so every test has its own bytes (`step_tests` is unique per pump and SHA-256),
//! reads as the upload path would read it, and its stored assessment is what the estimator gives
//! for those samples. With `--shared-files` the k-th tests of all pumps at one level share one
//! file instead (only the test's number in its preamble), stored once: 10 000 pumps × 20 tests
//! then make 200 000 tests over at most 76 × 20 stored files.
//!
//! `--database` is a SQLite or a PostgreSQL URL (`postgres://…`; the database must exist).

use std::{path::PathBuf, sync::atomic::AtomicBool, time::Instant};

use anyhow::{Context as _, bail};
use chrono::{Duration as Span, Utc};
use clap::Parser;
use pumpwatch_core::{
    assessment::{AnalysisConfig, Assessment, analyse, assess},
    dataset::{self, DatasetConfig},
    estimator::{self, Artifact, Estimator, NoiseConfig, StepEstimator, TrainConfig},
    log::{ReadOptions, read_log},
    params::{PumpParams, R_SLOPE_MEDIAN_M3_S_PA},
    rig::{self, DaqDialect, Mismatch, PressureUnit, RigConfig},
};
use pumpwatch_server::{
    auth::secret,
    db,
    domain::time,
    fleet, pipeline,
    routes::{pump_types::LimitsView, upload::LogSummary},
    services::estimators,
    startup,
};
use rayon::prelude::*;

#[derive(Debug, Parser)]
#[command(about = "Seed a large fleet (pumps, tests, assessments, health) for the benchmarks")]
struct Args {
    /// The store's URL, `sqlite:FILE` or `postgres://…`; it must hold no pump type yet (it is
    /// created and migrated).
    #[arg(long, default_value = "sqlite:/tmp/bench/pw.db")]
    database: String,
    /// Pumps.
    #[arg(long, default_value_t = 1000)]
    pumps: usize,
    /// Step tests per pump.
    #[arg(long, default_value_t = 20)]
    tests: usize,
    /// Sites the pumps are spread over.
    #[arg(long, default_value_t = 10)]
    sites: usize,
    /// Months the tests of a pump span (the last one within the past month).
    #[arg(long, default_value_t = 18)]
    months: u32,
    /// The admin account's name.
    #[arg(long, default_value = "admin")]
    admin_user: String,
    /// The admin account's password (at least 10 characters).
    #[arg(long, env = "PUMPWATCH_ADMIN_PASSWORD", hide_env_values = true)]
    admin_password: String,
    /// Import this estimator artifact (what `pumpwatch train --out` wrote) instead of training.
    #[arg(long, value_name = "FILE")]
    estimator: Option<PathBuf>,
    /// Samples of the training set when training here.
    #[arg(long, default_value_t = 1000)]
    samples: usize,
    /// Distinct rig logs (leakage levels from 0.30 to 1.80, evenly spaced).
    #[arg(long, default_value_t = 76)]
    levels: usize,
    /// Sample rate of the tests' rig logs, Hz.
    #[arg(long, default_value_t = 1000.0)]
    log_rate_hz: f64,
    /// Rising steps (each followed by a falling one) in a test's rig log.
    #[arg(long, default_value_t = 1)]
    log_steps: usize,
    /// Keep a test's rig log from this time, s (the rig's first step comes at about 0.8 s).
    #[arg(long, default_value_t = 0.3)]
    log_from_s: f64,
    /// Keep it to this time, s (0: to its end).
    #[arg(long, default_value_t = 1.35)]
    log_to_s: f64,
    /// Seed of the fleet's draws and the rig logs.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Pumps per write transaction.
    #[arg(long, default_value_t = 50)]
    batch: usize,
    /// Store each distinct file once: a test's file is its level's log with only the test's
    /// number in the preamble (no serial), so the k-th tests of every pump at the same level
    /// share one stored file (blobs are content-addressed by SHA-256; `step_tests` is unique
    /// per pump and SHA-256, which the test number keeps) — at most `--levels` × `--tests`
    /// files instead of one per test. For fleets too large for a file per test.
    #[arg(long)]
    shared_files: bool,
}

const SITES: [&str; 12] = [
    "Rotterdam yard",
    "Hamburg mill",
    "Gdansk port",
    "Antwerp terminal",
    "Le Havre docks",
    "Bilbao works",
    "Genoa quay",
    "Aarhus plant",
    "Tallinn yard",
    "Porto foundry",
    "Bremen depot",
    "Trieste pier",
];

const MACHINES: [&str; 8] = [
    "reach stacker",
    "straddle carrier",
    "press line",
    "mobile crane",
    "ship loader",
    "coil handler",
    "conveyor drive",
    "hatch winch",
];

/// splitmix64: the fleet's draws, reproducible from `--seed` without another dependency.
struct Draws(u64);

impl Draws {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// One leakage level: its rig log (the rows after the preamble) and the estimator's verdict.
struct Level {
    factor: f64,
    sample_rate_hz: f64,
    /// The header line and the rows.
    body: String,
    assessment: Assessment,
}

/// One stored file (a test's own, or shared by tests: `--shared-files`).
struct SeedFile {
    bytes: Vec<u8>,
    sha256: String,
    summary_json: String,
}

/// One test to store.
struct SeedTest {
    pump_index: usize,
    file_name: String,
    tested_at: String,
    oil_temperature_c: f64,
    /// Its file, in the list of files.
    file: usize,
    assessment_json: String,
    level: usize,
}

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let started = Instant::now();
    if args.pumps == 0 || args.tests == 0 || args.sites == 0 || args.sites > SITES.len() {
        bail!(
            "--pumps and --tests must be positive, --sites from 1 to {}",
            SITES.len()
        );
    }
    if args.levels < 2 {
        bail!("--levels must be at least 2");
    }
    let pool = db::connect(&args.database)
        .await
        .with_context(|| format!("opening {}", args.database))?;
    if !db::pump_types::list(&pool).await?.is_empty() {
        bail!(
            "{} already holds pump types: seed an empty database",
            args.database
        );
    }
    startup::bootstrap_admin(&pool, &args.admin_user, Some(&args.admin_password)).await?;
    let admin = db::users::credentials(&pool, &args.admin_user)
        .await?
        .context("the admin account")?
        .user
        .id;

    // The pump type: MODEL.md's parameters, the default limits.
    let params = PumpParams::default();
    let limits = LimitsView::default();
    let params_json = serde_json::to_string(&params)?;
    let type_id = db::pump_types::insert(
        &pool,
        &db::pump_types::PumpTypeValues {
            name: "PCLS-45 (MODEL.md)",
            params_json: &params_json,
            reference_pressure_pa: limits.reference_pressure_pa,
            warning_m3_s: limits.warning_m3_s,
            limit_m3_s: limits.limit_m3_s,
            oil_json: None,
        },
    )
    .await?
    .context("the pump type's name is taken")?;

    // The estimator: imported, or trained on a fresh training set with noise augmentation.
    let (est, name) = match &args.estimator {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            let est = Artifact::from_json(&text)
                .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            (est, format!("imported from {}", path.display()))
        }
        None => {
            let samples = args.samples;
            let seed = args.seed;
            let t = Instant::now();
            let est = tokio::task::spawn_blocking(move || -> anyhow::Result<Estimator> {
                let cancel = AtomicBool::new(false);
                let config = DatasetConfig {
                    samples,
                    seed,
                    ..DatasetConfig::default()
                };
                let ds = dataset::generate(&config, &|_| {}, &cancel)?;
                let train = TrainConfig {
                    noise: Some(NoiseConfig::default()),
                    ..TrainConfig::default()
                };
                Ok(estimator::train(&ds, &train, &|_| {}, &cancel)?)
            })
            .await??;
            eprintln!(
                "trained an estimator on {samples} samples (noise augmentation): k = {} ({:.1} s)",
                est.k,
                t.elapsed().as_secs_f64()
            );
            let name = format!("seed_fleet: k = {} on {samples} samples, noise", est.k);
            (Artifact::Pca(est), name)
        }
    };
    let mut tx = pool.begin().await?;
    let estimator_id = estimators::store(&mut tx, &est, &name, None, None, Some(admin)).await?;
    db::pump_types::set_active_estimator(&mut tx, type_id, estimator_id).await?;
    tx.commit().await?;

    // The leakage levels: one rig log each, assessed as the assessment job would.
    let t = Instant::now();
    let type_row = db::pump_types::find(&pool, type_id)
        .await?
        .context("the pump type")?;
    let health_limits = limits.to_core();
    let service_limit = pipeline::service_limit(&health_limits);
    let required = pipeline::required_channels(Some(&est));
    let read_options = ReadOptions {
        required: required.clone(),
        ..ReadOptions::default()
    };
    let read_options_json = serde_json::to_string(&read_options)?;
    let (levels, rate, steps, seed) = (args.levels, args.log_rate_hz, args.log_steps, args.seed);
    let (from_s, to_s) = (
        args.log_from_s,
        if args.log_to_s > 0.0 {
            args.log_to_s
        } else {
            f64::INFINITY
        },
    );
    let params_for_levels = pipeline::type_params(&type_row)?;
    let est_ref = &est;
    let options_ref = &read_options;
    let levels: Vec<Level> = tokio::task::block_in_place(|| {
        (0..levels)
            .into_par_iter()
            .map(|j| -> anyhow::Result<Level> {
                let factor = 0.30 + 1.50 * j as f64 / (levels - 1) as f64;
                let config = RigConfig {
                    r_slope_factor: factor,
                    serial: format!("LEVEL-{j:03}"),
                    seed: seed * 1_000_003 + j as u64,
                    steps,
                    sample_rate_hz: rate,
                    half_period_s: 0.6,
                    mismatch: Mismatch::Typical,
                    ..RigConfig::default()
                };
                let log = rig::run(&config).map_err(|e| anyhow::anyhow!("rig: {e}"))?;
                let csv = log.to_csv(DaqDialect::Comma, PressureUnit::Psi);
                // Keep the header and the rows from `from_s` to `to_s` (the first step and the
                // time around it); each test writes its own preamble.
                let mut body = String::with_capacity(csv.len());
                for line in csv.lines().skip_while(|l| !l.starts_with("Time [s]")) {
                    let t: f64 = line
                        .split(',')
                        .next()
                        .and_then(|t| t.parse().ok())
                        .unwrap_or(from_s);
                    if (from_s..=to_s).contains(&t) {
                        body.push_str(line);
                        body.push('\n');
                    }
                }
                let file = format!("level-{j:03}.csv");
                let text = preamble(&config.serial, 0, rate) + &body;
                let read = read_log(&file, text.as_bytes(), options_ref)?;
                let analysis = analyse(
                    &read,
                    &params_for_levels,
                    &est_ref.grid(),
                    &AnalysisConfig::default(),
                )?;
                let assessment = assess(est_ref, &analysis, &params_for_levels, &service_limit)?;
                Ok(Level {
                    factor,
                    sample_rate_hz: rate,
                    body,
                    assessment,
                })
            })
            .collect::<anyhow::Result<Vec<_>>>()
    })?;
    let worst = levels
        .iter()
        .map(|l| (l.assessment.leakage_factor - l.factor).abs())
        .fold(0.0, f64::max);
    let used = levels
        .iter()
        .map(|l| l.assessment.steps.len())
        .min()
        .unwrap_or(0);
    eprintln!(
        "{} rig logs ({} bytes each, {rate} Hz), assessed ({used}+ steps used each): \
         largest |estimate − truth| of Y_rslope {worst:.3} ({:.1} s)",
        levels.len(),
        levels[0].body.len(),
        t.elapsed().as_secs_f64()
    );

    // The pumps: wear starting between 0.35 and 1.0 and growing at different rates (about one
    // in six fast), tests spread over the months up to the past few weeks.
    let mut draws = Draws(args.seed ^ 0x5EED_F1EE7);
    let now = Utc::now();
    let span = Span::days((args.months as f64 * 30.44) as i64);
    let mut pumps = Vec::with_capacity(args.pumps);
    for i in 0..args.pumps {
        let start = draws.uniform(0.35, 1.0);
        let per_month = if draws.uniform(0.0, 1.0) < 0.17 {
            draws.uniform(0.025, 0.06)
        } else {
            draws.uniform(0.0, 0.02)
        };
        let last = now - Span::days(draws.uniform(1.0, 30.0) as i64);
        let first = last - span;
        let site = SITES[i % args.sites];
        let machine = MACHINES[(i / args.sites) % MACHINES.len()];
        pumps.push((
            format!("PW-B{:05}", i + 1),
            site,
            format!("{machine} {}", i / args.sites + 1),
            first,
            last,
            start,
            per_month,
        ));
    }
    // The tests: each its own bytes, read as at upload.
    let t = Instant::now();
    let mut plan = Vec::with_capacity(args.pumps * args.tests);
    for (i, (_, _, _, first, last, start, per_month)) in pumps.iter().enumerate() {
        for k in 0..args.tests {
            let frac = if args.tests == 1 {
                1.0
            } else {
                k as f64 / (args.tests - 1) as f64
            };
            let mut at =
                *first + Span::seconds(((*last - *first).num_seconds() as f64 * frac) as i64);
            if k > 0 && k + 1 < args.tests {
                at += Span::hours(draws.uniform(-72.0, 72.0) as i64);
            }
            let months = (at - *first).num_seconds() as f64 / (30.44 * 86_400.0);
            let factor = (start + per_month * months).clamp(0.30, 1.80);
            let level = ((factor - 0.30) / 1.50 * (levels.len() - 1) as f64).round() as usize;
            let oil = 45.0 + draws.uniform(0.0, 10.0);
            plan.push((i, k, at, level, oil));
        }
    }
    let pumps_ref = &pumps;
    let levels_ref = &levels;
    let shared = args.shared_files;
    // The files: one per test, or one per (level, test number) when shared.
    let file_keys: Vec<(usize, usize, usize)> = if shared {
        let mut keys: Vec<(usize, usize, usize)> = plan
            .iter()
            .map(|&(_, k, _, level, _)| (usize::MAX, k, level))
            .collect();
        keys.sort_unstable();
        keys.dedup();
        keys
    } else {
        plan.iter()
            .map(|&(i, k, _, level, _)| (i, k, level))
            .collect()
    };
    let files: Vec<SeedFile> = tokio::task::block_in_place(|| {
        file_keys
            .par_iter()
            .map(|&(i, k, level)| -> anyhow::Result<SeedFile> {
                let l = &levels_ref[level];
                let serial = if i == usize::MAX {
                    "(shared file)"
                } else {
                    &pumps_ref[i].0
                };
                let text = preamble(serial, k + 1, l.sample_rate_hz) + &l.body;
                let log = read_log("seed.csv", text.as_bytes(), options_ref)?;
                Ok(SeedFile {
                    summary_json: serde_json::to_string(&LogSummary::of(&log))?,
                    sha256: secret::sha256_hex(text.as_bytes()),
                    bytes: text.into_bytes(),
                })
            })
            .collect::<anyhow::Result<Vec<_>>>()
    })?;
    let file_keys_ref = &file_keys;
    let tests: Vec<SeedTest> = tokio::task::block_in_place(|| {
        plan.into_par_iter()
            .enumerate()
            .map(|(n, (i, k, at, level, oil))| -> anyhow::Result<SeedTest> {
                let serial = &pumps_ref[i].0;
                let l = &levels_ref[level];
                let file_name = format!("{serial}-{:02}.csv", k + 1);
                let file = if shared {
                    file_keys_ref
                        .binary_search(&(usize::MAX, k, level))
                        .expect("every shared file was made")
                } else {
                    n
                };
                let assessment = Assessment {
                    source: file_name.clone(),
                    ..l.assessment.clone()
                };
                Ok(SeedTest {
                    pump_index: i,
                    tested_at: time::to_text(at),
                    oil_temperature_c: (oil * 10.0).round() / 10.0,
                    file,
                    assessment_json: serde_json::to_string(&assessment)?,
                    file_name,
                    level,
                })
            })
            .collect::<anyhow::Result<Vec<_>>>()
    })?;
    eprintln!(
        "{} test files made and read for {} tests ({:.1} s)",
        files.len(),
        tests.len(),
        t.elapsed().as_secs_f64()
    );

    // Store: pumps, blobs, tests, assessments and the pumps' health, a batch of pumps per
    // transaction.
    let t = Instant::now();
    let mut by_pump: Vec<Vec<&SeedTest>> = vec![Vec::new(); pumps.len()];
    for test in &tests {
        by_pump[test.pump_index].push(test);
    }
    let mut stored = vec![false; files.len()];
    for (b, chunk) in pumps.chunks(args.batch.max(1)).enumerate() {
        let mut tx = pool.begin().await?;
        for (j, (serial, site, location, first, _, _, _)) in chunk.iter().enumerate() {
            let i = b * args.batch.max(1) + j;
            let pump_id = db::pumps::insert(
                &mut tx,
                &db::pumps::PumpValues {
                    serial: serial.clone(),
                    pump_type_id: type_id,
                    site: (*site).to_owned(),
                    location: location.clone(),
                    installed_on: Some((*first - Span::days(90)).date_naive().to_string()),
                    limit: None,
                    notes: "seed_fleet (benchmark fleet)".into(),
                },
            )
            .await?
            .with_context(|| format!("serial {serial} is taken"))?;
            for test in &by_pump[i] {
                let a = &levels[test.level].assessment;
                let file = &files[test.file];
                if !stored[test.file] {
                    db::blobs::put(&mut tx, &file.sha256, &file.bytes).await?;
                    stored[test.file] = true;
                }
                let test_id = db::step_tests::insert(
                    &mut tx,
                    &db::step_tests::NewStepTest {
                        pump_id,
                        blob_sha256: &file.sha256,
                        block: 0,
                        file_name: &test.file_name,
                        tested_at: &test.tested_at,
                        operator: "seed_fleet",
                        oil_temperature_c: Some(test.oil_temperature_c),
                        speed_rpm: None,
                        read_options_json: &read_options_json,
                        summary_json: &file.summary_json,
                        uploaded_by: Some(admin),
                    },
                )
                .await?
                .with_context(|| format!("{} stored twice", test.file_name))?;
                db::assessments::insert(
                    &mut tx,
                    &db::assessments::NewAssessment {
                        test_id,
                        estimator_id,
                        leakage_factor: a.leakage_factor,
                        leakage_lower: a.lower,
                        leakage_upper: a.upper,
                        r_slope_m3_s_pa: a.r_slope_m3_s_pa,
                        case_drain_ref_m3_s: a.case_drain_at_reference_m3_s,
                        result_json: &test.assessment_json,
                        job_id: None,
                        spread_distance: a.spread_distance,
                    },
                )
                .await?;
            }
            fleet::recompute(&mut tx, pump_id, &Default::default()).await?;
        }
        tx.commit().await?;
        if (b + 1) % 20 == 0 {
            eprintln!(
                "  {} of {} pumps stored ({:.1} s)",
                ((b + 1) * args.batch.max(1)).min(pumps.len()),
                pumps.len(),
                t.elapsed().as_secs_f64()
            );
        }
    }
    eprintln!(
        "stored {} pumps, {} files, {} tests and assessments, health recomputed ({:.1} s)",
        pumps.len(),
        files.len(),
        tests.len(),
        t.elapsed().as_secs_f64()
    );
    let statuses_sql = "SELECT status, count(*) FROM pump_health GROUP BY status ORDER BY status";
    let statuses: Vec<(Option<String>, i64)> = match &pool {
        db::Db::Sqlite(p) => sqlx::query_as(statuses_sql).fetch_all(p).await?,
        db::Db::Postgres(p) => sqlx::query_as(statuses_sql).fetch_all(p).await?,
    };
    let statuses: Vec<String> = statuses
        .into_iter()
        .map(|(s, n)| format!("{} {n}", s.unwrap_or_else(|| "no data".into())))
        .collect();
    pool.close().await;
    let limit_factor = (limits.limit_m3_s - params.y_int_m3_s)
        / (R_SLOPE_MEDIAN_M3_S_PA * limits.reference_pressure_pa);
    eprintln!(
        "done in {:.1} s: pump type {type_id}, estimator {estimator_id} (active), statuses: {} \
         (the limit is Y_rslope {limit_factor:.2})",
        started.elapsed().as_secs_f64(),
        statuses.join(", ")
    );
    Ok(())
}

/// A test file's preamble: as the rig writes it, with the pump's serial and the test's number.
fn preamble(serial: &str, test: usize, rate_hz: f64) -> String {
    format!(
        "# PumpWatch virtual test rig (seed_fleet)\nSerial: {serial}\nTest: {test}\nSample rate: {rate_hz} Hz\n"
    )
}
