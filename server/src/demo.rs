//! `serve --demo`: on an empty database, a living demo fleet, made through the same job queue
//! and upload path a user's requests take — a pump type with MODEL.md's parameters, an
//! estimator trained on a fresh training set and calibrated on labelled rig logs, twelve pumps
//! at three sites with 6–18 months of virtual-rig step tests whose wear grows at different
//! rates (some past the warning level, one beyond the limit), a measured leakage test on three
//! of them, one account per role, the events of those tests (status changes and limit dates
//! within the horizon) and a manager's webhook subscription that points at nothing, so its
//! deliveries show as failed.

use std::time::Duration;

use anyhow::Context as _;
use chrono::{Duration as Days, Utc};
use pumpwatch_core::{
    oil::CELSIUS_ZERO_K,
    params::{PumpParams, R_SLOPE_MEDIAN_M3_S_PA},
    rig::{self, DaqDialect, Mismatch, OilTemperature, PressureUnit, RigConfig},
};
use pumpwatch_wire::pumps::OilSpec;
use rayon::prelude::*;

use crate::{
    auth::{password, secret},
    db,
    domain::{Role, time},
    jobs::{
        self, Dispatch as _, JobRequest, calibrate::CalibrateJob, dataset::DatasetJob,
        train::TrainJob,
    },
    services::{
        leakage_tests,
        step_tests::{self, NewUpload},
    },
    state::AppState,
};
use pumpwatch_wire::fleet::LimitsView;

/// The demo type's oil: the thesis's ISO VG 68 (Table A.1), a mineral oil of VI 100, leakage
/// normalised to 50 °C.
fn demo_oil() -> OilSpec {
    OilSpec::grade(68, 100.0, 50.0)
}

/// The oil temperature of a pump's `k`-th demo test: 40, 46 or 52 °C in turn, °C.
fn test_oil_temperature_c(k: i64) -> f64 {
    40.0 + 6.0 * (k % 3) as f64
}

/// The demo accounts: (name, role). Their passwords are printed at start.
pub const ACCOUNTS: [(&str, Role); 3] = [
    ("technician", Role::Technician),
    ("manager", Role::Manager),
    ("engineer", Role::Engineer),
];

/// The demo's pump type.
pub const PUMP_TYPE: &str = "PCLS-45 (MODEL.md)";

/// One demo pump: serial, site, machine, months of history, leakage factor at the first test
/// and its growth per month.
struct DemoPump {
    serial: &'static str,
    site: &'static str,
    location: &'static str,
    months: u32,
    start_factor: f64,
    per_month: f64,
}

/// The wear is chosen for the statuses the demo shows. The default limits are a leakage factor
/// of about 1.47 (10.44 L/min at 19.31 MPa), the warning 1.32 (90 %); the demo estimator reads
/// factors above 1.2 some 0.05–0.08 low on these rig logs. PW-2001 ends at 1.73 (beyond the
/// limit), PW-1002 and PW-1004 at 1.45 and 1.46 (warning), PW-3001 at 1.43 (read just below the
/// warning level, rising towards it); the rest stay below.
const PUMPS: [DemoPump; 12] = [
    DemoPump {
        serial: "PW-1001",
        site: "Rotterdam yard",
        location: "reach stacker 3",
        months: 18,
        start_factor: 0.55,
        per_month: 0.012,
    },
    DemoPump {
        serial: "PW-1002",
        site: "Rotterdam yard",
        location: "reach stacker 7",
        months: 15,
        start_factor: 0.80,
        per_month: 0.043,
    },
    DemoPump {
        serial: "PW-1003",
        site: "Rotterdam yard",
        location: "straddle carrier 2",
        months: 12,
        start_factor: 0.60,
        per_month: 0.004,
    },
    DemoPump {
        serial: "PW-1004",
        site: "Rotterdam yard",
        location: "crane 1 slew",
        months: 9,
        start_factor: 1.05,
        per_month: 0.046,
    },
    DemoPump {
        serial: "PW-2001",
        site: "Hamburg mill",
        location: "press line A",
        months: 18,
        start_factor: 0.90,
        per_month: 0.046,
    },
    DemoPump {
        serial: "PW-2002",
        site: "Hamburg mill",
        location: "press line B",
        months: 14,
        start_factor: 0.45,
        per_month: 0.010,
    },
    DemoPump {
        serial: "PW-2003",
        site: "Hamburg mill",
        location: "coil handler",
        months: 10,
        start_factor: 0.70,
        per_month: 0.020,
    },
    DemoPump {
        serial: "PW-2004",
        site: "Hamburg mill",
        location: "shear",
        months: 6,
        start_factor: 0.95,
        per_month: 0.008,
    },
    DemoPump {
        serial: "PW-3001",
        site: "Gdansk port",
        location: "mobile harbour crane",
        months: 16,
        start_factor: 0.65,
        per_month: 0.049,
    },
    DemoPump {
        serial: "PW-3002",
        site: "Gdansk port",
        location: "ship loader",
        months: 12,
        start_factor: 0.50,
        per_month: 0.015,
    },
    DemoPump {
        serial: "PW-3003",
        site: "Gdansk port",
        location: "hatch cover winch",
        months: 8,
        start_factor: 0.85,
        per_month: 0.025,
    },
    DemoPump {
        serial: "PW-3004",
        site: "Gdansk port",
        location: "conveyor drive",
        months: 7,
        start_factor: 0.40,
        per_month: 0.002,
    },
];

/// Days between two demo tests, about.
const TEST_EVERY_DAYS: f64 = 45.0;
/// Days in a month of wear.
const MONTH_DAYS: f64 = 30.44;

/// Seed the demo on an empty database (no pump types); else only print the accounts.
pub async fn seed(state: &AppState) -> anyhow::Result<()> {
    let started = std::time::Instant::now();
    if !db::pump_types::list(&state.db).await?.is_empty() {
        tracing::info!("--demo: the database already holds data; not seeding a demo fleet");
        return Ok(());
    }
    tracing::info!("--demo: seeding a demo fleet through the job queue");
    let accounts = create_accounts(state).await?;
    let type_id = create_pump_type(state).await?;
    let estimator_id = train_estimator(state, type_id, accounts.engineer).await?;
    db::pump_types::set_active_estimator(&state.db, type_id, estimator_id).await?;
    tracing::info!(
        "--demo: estimator {estimator_id} trained and calibrated in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    // Made before the tests so that their status changes are sent to it.
    add_webhook(state, accounts.manager).await?;
    let now = Utc::now();
    let queued = upload_tests(state, type_id, accounts.technician, now).await?;
    add_leakage_tests(state, accounts.technician, now).await?;
    tracing::info!(
        "--demo: {} pumps at 3 sites, {queued} tests uploaded and queued for assessment ({:.1} s so far)",
        PUMPS.len(),
        started.elapsed().as_secs_f64()
    );
    while db::jobs::count_in_state(&state.db, "queued").await?
        + db::jobs::count_in_state(&state.db, "running").await?
        > 0
    {
        tokio::time::sleep(Duration::from_millis(250)).await;
    }
    tracing::info!(
        "--demo: the demo fleet is ready ({:.1} s)",
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// The demo's users, by role.
struct DemoAccounts {
    engineer: i64,
    technician: i64,
    manager: i64,
}

/// The demo accounts with fresh passwords, printed once in the log.
async fn create_accounts(state: &AppState) -> anyhow::Result<DemoAccounts> {
    let mut engineer_id = None;
    let mut technician_id = None;
    let mut manager_id = None;
    let mut printed = Vec::new();
    for (name, role) in ACCOUNTS {
        let pw = secret::new_password();
        let hash = password::hash(&pw)?;
        if let Some(id) = db::users::insert(&state.db, name, role, &hash).await? {
            printed.push(format!("{name} / {pw} ({role})"));
            match role {
                Role::Engineer => engineer_id = Some(id),
                Role::Technician => technician_id = Some(id),
                Role::Manager => manager_id = Some(id),
                _ => {}
            }
        }
    }
    tracing::warn!("demo accounts (shown once): {}", printed.join(", "));
    let engineer = engineer_id.context("the demo engineer account exists already")?;
    let technician = technician_id.context("the demo technician account exists already")?;
    let manager = manager_id.context("the demo manager account exists already")?;
    Ok(DemoAccounts {
        engineer,
        technician,
        manager,
    })
}

/// The demo's pump type: the model's default parameters, limits and oil.
async fn create_pump_type(state: &AppState) -> anyhow::Result<i64> {
    let limits = LimitsView::default();
    let params_json = serde_json::to_string(&PumpParams::default())?;
    let oil_json = serde_json::to_string(&demo_oil())?;
    db::pump_types::insert(
        &state.db,
        &db::pump_types::PumpTypeValues {
            name: PUMP_TYPE,
            params_json: &params_json,
            reference_pressure_pa: limits.reference_pressure_pa,
            warning_m3_s: limits.warning_m3_s,
            limit_m3_s: limits.limit_m3_s,
            oil_json: Some(&oil_json),
        },
    )
    .await?
    .context("the demo pump type exists")
}

/// A training set, an estimator and its calibration, each through the job queue as a user's
/// would go: the calibrated estimator's id.
async fn train_estimator(state: &AppState, type_id: i64, engineer: i64) -> anyhow::Result<i64> {
    let recipe = pumpwatch_core::estimator::Recipe::recommended(&pumpwatch_core::grid::Signal::ALL);
    let dataset = run_job(
        state,
        JobRequest::Dataset(DatasetJob {
            name: Some("demo training set".into()),
            pump_type_id: Some(type_id),
            samples: 1000,
            seed: 1,
            ranges: None,
            // What docs/assessment.md recommends for real pumps (`Recipe::recommended`): the
            // spread of what real pumps vary, and local experts (below).
            nuisance: Some(recipe.nuisance),
            nominal_samples: 1000,
        }),
        engineer,
        "dataset_id",
    )
    .await?;
    // The recipe's training: noise augmentation (an estimator trained on clean transients is
    // far off on rig logs), local experts and the plateau baseline blended in.
    let config = recipe.train_config();
    let trained = run_job(
        state,
        JobRequest::Train(TrainJob {
            dataset_id: dataset,
            name: Some("demo estimator".into()),
            config,
            method: Default::default(),
        }),
        engineer,
        "estimator_id",
    )
    .await?;
    run_job(
        state,
        JobRequest::Calibrate(CalibrateJob {
            estimator_id: trained,
            logs: 20,
            mismatch: Mismatch::Typical,
            seed: 20_000,
            level: 0.9,
            pump_type_id: Some(type_id),
            name: Some("demo estimator (calibrated)".into()),
        }),
        engineer,
        "estimator_id",
    )
    .await
}

/// The manager's webhook: it points at a path where nothing is (this server's API answers 404),
/// so its deliveries fail at once and show as failed in its delivery log.
async fn add_webhook(state: &AppState, manager: i64) -> anyhow::Result<()> {
    let nowhere = format!(
        "{}/api/demo/webhook-that-points-at-nothing",
        state.settings.alerts.public_url.trim_end_matches('/')
    );
    db::subscriptions::insert(
        &state.db,
        &db::subscriptions::NewSubscriptionRow {
            name: "demo webhook (points at nothing)",
            channel: "webhook",
            target: &nowhere,
            secret: Some(&secret::random_hex(16)),
            site: None,
            pump_type_id: None,
            kinds_json: Some(r#"["status_changed"]"#),
            digest: false,
            created_by: manager,
        },
        &time::now_text(),
    )
    .await?;
    Ok(())
}

/// The demo pumps, each with its history of rig tests uploaded as a bench would (and so queued
/// for assessment): how many were uploaded.
async fn upload_tests(
    state: &AppState,
    type_id: i64,
    technician: i64,
    now: chrono::DateTime<Utc>,
) -> anyhow::Result<usize> {
    let mut uploads = Vec::new();
    for (i, p) in PUMPS.iter().enumerate() {
        // `months` of history ending a few days ago (a different day for each pump), in at
        // least five tests about every 45 days.
        let span_days = p.months as f64 * MONTH_DAYS;
        let intervals = ((span_days / TEST_EVERY_DAYS).round() as i64).max(4);
        let last = now - Days::days(2 + 3 * i as i64);
        let first = last - seconds(span_days);
        let installed = first - Days::days(120);
        let pump_id = db::pumps::insert(
            &state.db,
            &db::pumps::PumpValues {
                serial: p.serial.into(),
                pump_type_id: type_id,
                site: p.site.into(),
                location: p.location.into(),
                installed_on: Some(installed.date_naive().to_string()),
                limit: None,
                notes: "demo pump (virtual test rig)".into(),
            },
        )
        .await?
        .context("demo serial taken")?;
        for k in 0..=intervals {
            let days = span_days * k as f64 / intervals as f64;
            let factor = p.start_factor + p.per_month * days / MONTH_DAYS;
            uploads.push((pump_id, i, k, first + seconds(days), factor));
        }
    }
    // The logs, made in parallel on the CPU pool (a bench would post them as files). Each test
    // is taken at its own oil temperature (a bench runs cold or warm), logged in the file; the
    // pump leaks accordingly, and the service normalises it back to the type's 50 °C.
    let oil = demo_oil()
        .reference()
        .map_err(|(field, e)| anyhow::anyhow!("the demo oil's {field}: {e}"))?;
    let made = tokio::task::spawn_blocking(move || {
        uploads
            .into_par_iter()
            .map(|(pump_id, i, k, at, factor)| {
                let config = RigConfig {
                    r_slope_factor: factor,
                    serial: PUMPS[i].serial.into(),
                    seed: 1000 * i as u64 + k as u64,
                    steps: 2,
                    sample_rate_hz: 2500.0,
                    mismatch: Mismatch::Typical,
                    oil_temperature: Some(OilTemperature {
                        oil: oil.oil,
                        reference_temperature_k: oil.reference_temperature_k,
                        start_k: test_oil_temperature_c(k) + CELSIUS_ZERO_K,
                        end_k: test_oil_temperature_c(k) + 0.5 + CELSIUS_ZERO_K,
                    }),
                    ..RigConfig::default()
                };
                let log = rig::run(&config).map_err(|e| anyhow::anyhow!("rig: {e}"))?;
                let csv = log.to_csv(DaqDialect::Comma, PressureUnit::Psi);
                Ok((pump_id, i, k, at, csv))
            })
            .collect::<anyhow::Result<Vec<_>>>()
    })
    .await??;
    let mut queued = 0;
    for (pump_id, i, k, at, csv) in made {
        let pump = db::pumps::find(&state.db, pump_id)
            .await?
            .context("demo pump")?;
        let upload = NewUpload {
            file_name: format!("{}-{:02}.csv", PUMPS[i].serial, k + 1),
            bytes: csv.into_bytes().into(),
            tested_at: time::to_text(at),
            operator: "demo bench".into(),
            oil_temperature_c: Some(test_oil_temperature_c(k)),
            speed_rpm: None,
            options: Default::default(),
            profile: None,
        };
        step_tests::store(state, &pump, upload, technician)
            .await
            .map_err(|e| anyhow::anyhow!("demo upload {}: {e}", PUMPS[i].serial))?;
        queued += 1;
    }
    Ok(queued)
}

/// A measured leakage line on three pumps, a week before their latest test.
async fn add_leakage_tests(
    state: &AppState,
    technician: i64,
    now: chrono::DateTime<Utc>,
) -> anyhow::Result<()> {
    let params = PumpParams::default();
    for (i, p) in PUMPS
        .iter()
        .enumerate()
        .filter(|(i, _)| [0, 4, 8].contains(i))
    {
        let pump = db::pumps::find_by_serial(&state.db, p.serial)
            .await?
            .context("demo pump")?;
        let factor = p.start_factor + p.per_month * (p.months as f64 - 7.0 / MONTH_DAYS);
        let table = leakage_table(&params, factor, i as u64);
        let at = now - Days::days(2 + 3 * i as i64 + 7);
        leakage_tests::store(
            state,
            &pump,
            &format!("{}-leakage.csv", p.serial),
            table.into_bytes().into(),
            &time::to_text(at),
            Some(50.0),
            technician,
        )
        .await
        .map_err(|e| anyhow::anyhow!("demo leakage test {}: {e}", p.serial))?;
    }
    Ok(())
}

/// `days` (fractional) as a duration, to the second.
fn seconds(days: f64) -> Days {
    Days::seconds((days * 86_400.0).round() as i64)
}

/// A steady-state leakage table as a bench writes it: six pressure levels in bar, case-drain
/// flow in L/min, a little scatter.
fn leakage_table(params: &PumpParams, factor: f64, seed: u64) -> String {
    let mut out = String::from("Pump pressure [bar],Case drain flow [L/min]\n");
    let r_slope = factor * R_SLOPE_MEDIAN_M3_S_PA;
    for (j, bar) in [40.0, 70.0, 100.0, 130.0, 160.0, 190.0].iter().enumerate() {
        let q = r_slope * bar * 1e5 + params.y_int_m3_s;
        // Deterministic scatter of ±0.5 %.
        let wobble = (((seed * 7 + j as u64 * 13) % 11) as f64 - 5.0) * 0.001;
        out.push_str(&format!("{bar:.1},{:.4}\n", q * 60_000.0 * (1.0 + wobble)));
    }
    out
}

/// Queue `request` as `user`, wait for it, and return `result[key]`.
async fn run_job(
    state: &AppState,
    request: JobRequest,
    user: i64,
    key: &str,
) -> anyhow::Result<i64> {
    let kind = request.kind();
    let id = jobs::enqueue(state, &request, Some(user))
        .await
        .map_err(|e| anyhow::anyhow!("queuing the demo {kind} job: {e}"))?;
    loop {
        let job = db::jobs::find(&state.db, id)
            .await?
            .context("demo job vanished")?;
        match job.state.as_str() {
            "succeeded" => {
                let result: serde_json::Value =
                    serde_json::from_str(job.result_json.as_deref().unwrap_or("{}"))?;
                return result
                    .get(key)
                    .and_then(|v| v.as_i64())
                    .with_context(|| format!("the demo {kind} job gave no {key}"));
            }
            "failed" | "cancelled" => {
                anyhow::bail!(
                    "the demo {kind} job {}: {}",
                    job.state,
                    job.error.unwrap_or_default()
                )
            }
            _ => tokio::time::sleep(Duration::from_millis(200)).await,
        }
    }
}
