//! The crash test: the real `pumpwatch serve` is killed with SIGKILL at pseudo-random moments
//! (fixed seed) while it takes concurrent uploads of rig logs and runs a training job, and
//! restarted on the same SQLite file, `PUMPWATCH_CRASH_KILLS` times (default 20). Then: every
//! training job succeeded (taken up again after its lease expired) and wrote its training set
//! once; every upload answered 2xx is stored byte-identical; no upload is half there (every
//! test's blob is whole, its SHA-256 recomputed from the content); `PRAGMA integrity_check` is ok.
//!
//! A run cut short by the death of its process is an interruption, not a failed attempt; a job
//! interrupted more than `runner::MAX_INTERRUPTIONS` times is given up by design (a job that
//! kills its process must not take every restart down with it). So should the kills outnumber
//! that, the test lets the training job finish before the next kill, and queues a new one.

use std::{
    str::FromStr as _,
    sync::{
        Arc, Mutex,
        atomic::{AtomicBool, Ordering},
    },
    time::{Duration, Instant},
};

use pumpwatch_server::jobs::runner::MAX_INTERRUPTIONS;
use serde_json::{Value, json};
use sqlx::{
    SqlitePool,
    sqlite::{SqliteConnectOptions, SqlitePoolOptions},
};
use tokio::sync::mpsc;

use crate::{
    helpers::{bearer_client, rig_log},
    process::{self, Server, expect_json, get_json, job_finished, sha256_hex, wait_for_job},
};

const DEFAULT_KILLS: usize = 20;
/// Kill this long after the server listens, ms (uniform).
const KILL_AFTER_MS: (u64, u64) = (50, 1500);
/// Seed of the kill moments.
const SEED: u64 = 0x0c2a_5e11;
/// The training job: a training set this large takes several seconds on 2 cores, longer than
/// any run between two kills.
const TRAINING_SAMPLES: u64 = 400;
const UPLOADERS: usize = 3;
const SERIAL: &str = "CRASH-0001";

/// What became of one upload.
#[derive(Debug)]
enum Outcome {
    /// Answered 2xx: must be stored, byte-identical.
    Acknowledged { status: u16, test_id: Option<i64> },
    /// Answered, but not 2xx.
    Refused { status: u16, body: String },
    /// Connected, then lost (the server died during the request): absent or whole.
    Interrupted(String),
    /// The server was gone before the request reached it.
    NotConnected,
}

#[derive(Debug)]
struct Sent {
    seed: u64,
    sha256: String,
    bytes: Vec<u8>,
    outcome: Outcome,
}

/// SplitMix64: the kill moments, reproducible from [`SEED`].
struct Moments(u64);

impl Moments {
    fn next_ms(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        KILL_AFTER_MS.0 + z % (KILL_AFTER_MS.1 - KILL_AFTER_MS.0 + 1)
    }
}

/// Rig logs to upload, (seed, bytes), shared by the uploaders.
type Logs = Arc<tokio::sync::Mutex<mpsc::Receiver<(u64, Vec<u8>)>>>;

/// The logs to upload, each from its own rig seed, made on a thread of their own so that
/// uploads keep coming while the server restarts.
fn log_maker() -> (Logs, std::thread::JoinHandle<()>) {
    let (tx, rx) = mpsc::channel(8);
    let maker = std::thread::spawn(move || {
        for seed in 1.. {
            let factor = 0.6 + 0.1 * (seed % 9) as f64;
            if tx.blocking_send((seed, rig_log(factor, seed))).is_err() {
                return;
            }
        }
    });
    (Arc::new(tokio::sync::Mutex::new(rx)), maker)
}

/// Upload logs one after another until `stop`; record each outcome in `sent`.
async fn uploader(
    client: reqwest::Client,
    address: String,
    logs: Logs,
    stop: Arc<AtomicBool>,
    sent: Arc<Mutex<Vec<Sent>>>,
) {
    while !stop.load(Ordering::SeqCst) {
        let Some((seed, bytes)) = logs.lock().await.recv().await else {
            return;
        };
        if stop.load(Ordering::SeqCst) {
            return;
        }
        let form = reqwest::multipart::Form::new()
            .text("serial", SERIAL)
            .text(
                "tested_at",
                format!("2026-01-01T{:02}:{:02}:00Z", seed / 60 % 24, seed % 60),
            )
            .text("operator", "crash test")
            .part(
                "file",
                reqwest::multipart::Part::bytes(bytes.clone()).file_name(format!("rig-{seed}.csv")),
            );
        let answer = client
            .post(format!("{address}/api/tests"))
            .multipart(form)
            .timeout(Duration::from_secs(30))
            .send()
            .await;
        let outcome = match answer {
            Ok(response) if response.status().is_success() => {
                let status = response.status().as_u16();
                // The answer was sent after the commit; its body may still be cut by the kill.
                let body: Option<Value> = response.json().await.ok();
                Outcome::Acknowledged {
                    status,
                    test_id: body.and_then(|b| b["test"]["id"].as_i64()),
                }
            }
            Ok(response) => Outcome::Refused {
                status: response.status().as_u16(),
                body: response.text().await.unwrap_or_default(),
            },
            Err(e) if e.is_connect() => Outcome::NotConnected,
            Err(e) => Outcome::Interrupted(error_chain(&e)),
        };
        sent.lock().unwrap().push(Sent {
            seed,
            sha256: sha256_hex(&bytes),
            bytes,
            outcome,
        });
    }
}

fn error_chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}

/// A job's row as the file holds it: (state, interruptions).
async fn job_row(db: &SqlitePool, id: i64) -> (String, i64) {
    sqlx::query_as("SELECT state, interruptions FROM jobs WHERE id = ?1")
        .bind(id)
        .fetch_one(db)
        .await
        .expect("read the job's row")
}

async fn open(url: &str) -> SqlitePool {
    let options = SqliteConnectOptions::from_str(url)
        .unwrap()
        .busy_timeout(Duration::from_secs(10));
    SqlitePoolOptions::new()
        .max_connections(1)
        .connect_with(options)
        .await
        .expect("open the server's database")
}

async fn queue_training(client: &reqwest::Client, address: &str, type_id: i64, n: u64) -> i64 {
    process::queue_job(
        client,
        address,
        &json!({"kind": "dataset", "samples": TRAINING_SAMPLES, "seed": n,
                "pump_type_id": type_id, "name": format!("crash test training set {n}")}),
    )
    .await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigkill_during_uploads_and_training_loses_nothing_acknowledged() {
    let started = Instant::now();
    let kills: usize = match std::env::var("PUMPWATCH_CRASH_KILLS") {
        Ok(n) => n.parse().expect("PUMPWATCH_CRASH_KILLS is a number"),
        Err(_) => DEFAULT_KILLS,
    };
    let dir = tempfile::tempdir().expect("temp dir");
    let database = dir.path().join("pw.db");
    let url = format!("sqlite:{}", database.display());
    // Leases of 2 s, so an interrupted job is taken up again soon after the restart.
    let lease = [("PUMPWATCH_JOB_LEASE", "2")];

    let mut server = Server::start(&database, dir.path(), &[], &lease).await;
    let (token, client) = server.admin().await;
    let type_id = process::pump_type(&client, &server.address, "crash test type").await;
    expect_json(
        client
            .post(server.url("/api/pumps"))
            .json(&json!({"serial": SERIAL, "pump_type_id": type_id, "site": "crash lab"})),
        201,
    )
    .await;
    // The test's own look at the file, beside the server (WAL: readers do not block it).
    let db = open(&url).await;

    let mut training = vec![queue_training(&client, &server.address, type_id, 1).await];
    // Runs of the current training job that a kill cut short.
    let mut killed_runs = 0;
    let mut kills_during_training = 0;
    let mut waited_for_training = 0;

    let (logs, maker) = log_maker();
    let sent = Arc::new(Mutex::new(Vec::<Sent>::new()));
    let mut moments = Moments(SEED);
    drop(client);

    for cycle in 0..kills {
        let client = bearer_client(&token);
        let stop = Arc::new(AtomicBool::new(false));
        let uploaders: Vec<_> = (0..UPLOADERS)
            .map(|_| {
                tokio::spawn(uploader(
                    client.clone(),
                    server.address.clone(),
                    logs.clone(),
                    stop.clone(),
                    sent.clone(),
                ))
            })
            .collect();

        let current = *training.last().unwrap();
        let mut job = get_json(&client, &server.url(&format!("/api/jobs/{current}"))).await;
        if !job_finished(&job) && killed_runs >= MAX_INTERRUPTIONS {
            // One more interrupted run and the job would be given up: let this one finish.
            job = wait_for_job(&client, &server.address, current, Duration::from_secs(120)).await;
            waited_for_training += 1;
        }
        if job_finished(&job) {
            assert_eq!(job["state"], "succeeded", "training job {current}: {job}");
            let next = training.len() as u64 + 1;
            training.push(queue_training(&client, &server.address, type_id, next).await);
            killed_runs = 0;
        }
        let current = *training.last().unwrap();

        let after_ms = moments.next_ms();
        tokio::time::sleep(Duration::from_millis(after_ms)).await;
        stop.store(true, Ordering::SeqCst);
        server.kill();
        for u in uploaders {
            u.await.expect("an uploader panicked");
        }

        // The server is dead: what the file says now is what the next one finds.
        let (state, interruptions) = job_row(&db, current).await;
        if state == "running" {
            // Still running with no process: its runs so far (the first, then one per claim
            // after an interruption) all died; a new one started in this process if the count
            // grew.
            let runs = interruptions + 1;
            if runs > killed_runs {
                kills_during_training += 1;
            }
            killed_runs = runs;
        }
        eprintln!(
            "kill {}: {after_ms} ms after the start; training job {current} {state}, {killed_runs} runs killed; {} uploads so far",
            cycle + 1,
            sent.lock().unwrap().len()
        );
        server = Server::start(&database, dir.path(), &[], &lease).await;
    }

    // The last server runs until the training job it inherited has completed.
    let client = bearer_client(&token);
    let current = *training.last().unwrap();
    wait_for_job(&client, &server.address, current, Duration::from_secs(120)).await;
    let mut datasets = Vec::new();
    let mut interruptions = 0;
    for id in &training {
        let job = get_json(&client, &server.url(&format!("/api/jobs/{id}"))).await;
        assert_eq!(job["state"], "succeeded", "training job {id}: {job}");
        assert_eq!(
            job["attempts"], 1,
            "an interrupted run is no failed attempt: {job}"
        );
        datasets.push(job["result"]["dataset_id"].as_i64().expect("a dataset id"));
        interruptions += job_row(&db, *id).await.1;
    }
    assert_eq!(
        interruptions, kills_during_training,
        "the interruptions the server counted vs the kills that cut a training run"
    );
    let stored_datasets: i64 = sqlx::query_scalar("SELECT count(*) FROM datasets")
        .fetch_one(&db)
        .await
        .unwrap();
    assert_eq!(
        stored_datasets,
        training.len() as i64,
        "an interrupted training run left a training set behind (jobs {training:?} made {datasets:?})"
    );

    drop(logs);
    maker.join().expect("the log maker panicked");
    let sent = std::mem::take(&mut *sent.lock().unwrap());

    // Every 2xx is there, byte-identical; the others are absent or whole.
    let mut acknowledged = 0;
    let mut interrupted_uploads = 0;
    let mut not_connected = 0;
    let mut stored_unacknowledged = 0;
    let mut refused = Vec::new();
    let mut cut = None;
    for s in &sent {
        let found: Option<i64> =
            sqlx::query_scalar("SELECT id FROM step_tests WHERE blob_sha256 = ?1")
                .bind(&s.sha256)
                .fetch_optional(&db)
                .await
                .unwrap();
        match &s.outcome {
            Outcome::Acknowledged { status, test_id } => {
                acknowledged += 1;
                assert_eq!(*status, 201, "log {}: a new log is a 201", s.seed);
                let id = found.unwrap_or_else(|| {
                    panic!("log {} was answered {status} but is not stored", s.seed)
                });
                if let Some(t) = test_id {
                    assert_eq!(*t, id, "log {}", s.seed);
                }
            }
            Outcome::Refused { status, body } => {
                refused.push(format!("log {}: {status} {body}", s.seed))
            }
            Outcome::Interrupted(e) => {
                interrupted_uploads += 1;
                cut.get_or_insert(e.clone());
            }
            Outcome::NotConnected => not_connected += 1,
        }
        if let Some(id) = found {
            if !matches!(s.outcome, Outcome::Acknowledged { .. }) {
                stored_unacknowledged += 1;
            }
            let response = client
                .get(server.url(&format!("/api/tests/{id}/file")))
                .send()
                .await
                .unwrap();
            assert_eq!(response.status().as_u16(), 200, "test {id}");
            let stored = response.bytes().await.unwrap();
            assert_eq!(
                sha256_hex(&stored),
                s.sha256,
                "test {id} (log {}) is not the bytes sent",
                s.seed
            );
            assert!(stored == s.bytes, "test {id} (log {})", s.seed);
        }
    }
    assert!(
        refused.is_empty(),
        "uploads answered without 2xx:\n{}",
        refused.join("\n")
    );
    assert!(acknowledged > 0, "no upload got through");
    if kills > 0 {
        assert!(
            kills_during_training > 0,
            "no kill landed while the training job ran"
        );
    }
    if kills >= 10 {
        assert!(
            interrupted_uploads > 0,
            "no kill landed during an upload in {kills} kills"
        );
    }

    let status = server.terminate(Duration::from_secs(35)).await;
    assert!(status.success(), "the last server ended with {status}");
    db.close().await;

    // The file itself, with the server gone.
    let db = open(&url).await;
    let integrity: Vec<String> = sqlx::query_scalar("PRAGMA integrity_check")
        .fetch_all(&db)
        .await
        .unwrap();
    assert_eq!(integrity, ["ok"]);
    let broken_keys: Vec<(String, i64)> =
        sqlx::query_as(r#"SELECT "table", rowid FROM pragma_foreign_key_check"#)
            .fetch_all(&db)
            .await
            .unwrap();
    assert!(
        broken_keys.is_empty(),
        "foreign keys broken: {broken_keys:?}"
    );
    // (test id, its blob's name, the blob's size and content when there is one)
    type StoredTest = (i64, String, Option<i64>, Option<Vec<u8>>);
    let tests: Vec<StoredTest> = sqlx::query_as(
        "SELECT t.id, t.blob_sha256, b.size_bytes, b.content
         FROM step_tests t LEFT JOIN blobs b ON b.sha256 = t.blob_sha256",
    )
    .fetch_all(&db)
    .await
    .unwrap();
    for (id, sha, size, content) in &tests {
        let content = content
            .as_ref()
            .unwrap_or_else(|| panic!("test {id}: no blob {sha}"));
        assert_eq!(*size, Some(content.len() as i64), "test {id}: blob size");
        assert_eq!(&sha256_hex(content), sha, "test {id}: blob content");
        assert!(
            sent.iter().any(|s| &s.sha256 == sha),
            "test {id}: a blob no one sent"
        );
    }
    assert_eq!(
        tests.len(),
        acknowledged + stored_unacknowledged,
        "stored tests vs uploads"
    );
    let blobs: Vec<(String, i64, Vec<u8>)> =
        sqlx::query_as("SELECT sha256, size_bytes, content FROM blobs")
            .fetch_all(&db)
            .await
            .unwrap();
    for (sha, size, content) in &blobs {
        assert_eq!(*size, content.len() as i64, "blob {sha}");
        assert_eq!(&sha256_hex(content), sha, "blob {sha}");
    }
    db.close().await;

    eprintln!(
        "crash test: {kills} kills (SIGKILL) in {:.1} s, {kills_during_training} of them during a \
         training run; {} training jobs succeeded ({waited_for_training} let run to the end \
         between kills); {} uploads sent: {acknowledged} got a 2xx (all stored byte-identical), \
         {interrupted_uploads} cut by a kill ({stored_unacknowledged} of those stored whole, the \
         rest absent; e.g. {cut:?}), {not_connected} found no server",
        started.elapsed().as_secs_f64(),
        training.len(),
        sent.len(),
    );
}
