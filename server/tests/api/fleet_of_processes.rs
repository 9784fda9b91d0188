//! Several `pumpwatch` processes on one store, as a company runs them on many machines: two
//! `serve --workers 0` behind (no) proxy, two `worker`s. Every job queued through either server
//! runs exactly once; a worker killed with SIGKILL mid-job loses nothing (the other takes its
//! jobs over when their leases expire); both servers answer the same fleet.
//!
//! On the PostgreSQL server of `PUMPWATCH_TEST_POSTGRES` when it is set (a fresh database; the
//! workers claim `FOR UPDATE SKIP LOCKED`), else on one SQLite file shared by the four processes.

use std::{collections::HashMap, time::Duration};

use pumpwatch_server::db;
use serde_json::{Value, json};
use sqlx::Row as _;

use crate::{
    helpers,
    process::{self, Server, expect_json, get_json, queue_job, wait_for_job},
};

const ASSESS_JOBS: usize = 200;
const TESTS: usize = 10;

/// `(job_id, rows)` of the assessments table: how many assessment rows each job wrote.
async fn assessments_per_job(store: &db::Db) -> HashMap<i64, i64> {
    let sql =
        "SELECT job_id, count(*) AS n FROM assessments WHERE job_id IS NOT NULL GROUP BY job_id";
    let pairs: Vec<(i64, i64)> = match store {
        db::Db::Sqlite(pool) => sqlx::query(sql)
            .fetch_all(pool)
            .await
            .unwrap()
            .iter()
            .map(|r| (r.get(0), r.get(1)))
            .collect(),
        db::Db::Postgres(pool) => sqlx::query(sql)
            .fetch_all(pool)
            .await
            .unwrap()
            .iter()
            .map(|r| (r.get(0), r.get(1)))
            .collect(),
    };
    pairs.into_iter().collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_servers_and_two_workers_run_each_job_once_through_a_sigkill() {
    let dir = tempfile::tempdir().expect("temp dir");
    let url = match std::env::var("PUMPWATCH_TEST_POSTGRES") {
        Ok(server) if !server.is_empty() => helpers::fresh_postgres_database(&server).await,
        _ => format!("sqlite:{}", dir.path().join("pw.db").display()),
    };
    // Leases of 2 s, so the killed worker's jobs are taken over soon; room for every job queued.
    let env = [
        ("PUMPWATCH_JOB_LEASE", "2"),
        ("PUMPWATCH_MAX_JOBS_PER_USER", "1000"),
    ];
    let a = Server::start_url(&url, dir.path(), &["--workers", "0"], &env).await;
    let b = Server::start_url(&url, dir.path(), &["--workers", "0"], &env).await;
    let (_, client) = a.admin().await;
    let mut first = Server::start_worker(&url, &["--workers", "2"], &env).await;

    // An estimator, trained by the first worker through server A.
    let type_id = process::pump_type(&client, &a.address, "fleet of processes").await;
    let dataset = queue_job(
        &client,
        &a.address,
        &json!({"kind": "dataset", "samples": 300, "seed": 7, "pump_type_id": type_id}),
    )
    .await;
    let done = wait_for_job(&client, &a.address, dataset, Duration::from_secs(300)).await;
    assert_eq!(done["state"], "succeeded", "{done}");
    let train = queue_job(
        &client,
        &b.address,
        &json!({"kind": "train", "dataset_id": done["result"]["dataset_id"],
                "config": {"noise": {}, "folds": 5, "max_pcs": 40}}),
    )
    .await;
    let done = wait_for_job(&client, &b.address, train, Duration::from_secs(300)).await;
    assert_eq!(done["state"], "succeeded", "{done}");
    let estimator_id = done["result"]["estimator_id"].as_i64().unwrap();
    expect_json(
        client
            .post(a.url(&format!("/api/pump-types/{type_id}/activate")))
            .json(&json!({"estimator_id": estimator_id})),
        200,
    )
    .await;

    // Pumps and their tests, half through each server (each upload queues its assessment).
    let mut tests = Vec::new();
    for i in 0..TESTS {
        let server = if i % 2 == 0 { &a } else { &b };
        let serial = format!("FP-{i:03}");
        expect_json(
            client.post(server.url("/api/pumps")).json(
                &json!({"serial": serial, "pump_type_id": type_id, "site": format!("site {}", i % 3)}),
            ),
            201,
        )
        .await;
        let form = reqwest::multipart::Form::new()
            .text("serial", serial.clone())
            .text("tested_at", format!("2026-03-{:02}T08:00:00Z", i + 1))
            .part(
                "file",
                reqwest::multipart::Part::bytes(helpers::rig_log(1.0 + 0.05 * i as f64, i as u64))
                    .file_name(format!("rig-{i}.csv")),
            );
        let body = expect_json(client.post(server.url("/api/tests")).multipart(form), 201).await;
        tests.push(body["test"]["id"].as_i64().expect("the test's id"));
    }

    // A long job for the first worker, which it will not live to finish: long enough to
    // outlast queueing the assessments below many times over (2000 samples did not, once the
    // transient got faster).
    let long = queue_job(
        &client,
        &b.address,
        &json!({"kind": "dataset", "samples": 10000, "seed": 11, "pump_type_id": type_id,
                "name": "the killed worker's"}),
    )
    .await;
    first
        .wait_for_line(&format!("job={long} "), Duration::from_secs(60))
        .await;
    let second = Server::start_worker(&url, &["--workers", "2"], &env).await;

    // 200 assessments, queued alternately through the two servers, while both workers run.
    let mut jobs = Vec::with_capacity(ASSESS_JOBS);
    for i in 0..ASSESS_JOBS {
        let server = if i % 2 == 0 { &a } else { &b };
        let test_id = tests[i % TESTS];
        jobs.push(
            queue_job(
                &client,
                &server.address,
                &json!({"kind": "assess", "test_id": test_id}),
            )
            .await,
        );
        if i == ASSESS_JOBS / 2 {
            assert!(
                first
                    .find_line(&format!("job succeeded job={long}"))
                    .is_none(),
                "the long job must still run when its worker is killed:\n{}",
                first.log().join("\n")
            );
            // Mid-job (the long one at least): no goodbye, no requeue.
            first.kill();
        }
    }
    let long_done = wait_for_job(&client, &a.address, long, Duration::from_secs(600)).await;
    assert_eq!(long_done["state"], "succeeded", "{long_done}");
    assert!(
        second.find_line(&format!("job={long} ")).is_some(),
        "the second worker took the long job over:\n{}",
        second.log().join("\n")
    );
    for &id in &jobs {
        let job = wait_for_job(&client, &b.address, id, Duration::from_secs(300)).await;
        assert_eq!(job["state"], "succeeded", "{job}");
    }

    // Each job ran to its end exactly once: one assessment per job, one training set.
    let store = db::connect(&url).await.expect("open the store");
    let per_job = assessments_per_job(&store).await;
    for &id in &jobs {
        assert_eq!(
            per_job.get(&id),
            Some(&1),
            "assessments written by job {id}"
        );
    }
    let interruptions: i64 = match &store {
        db::Db::Sqlite(pool) => sqlx::query_scalar("SELECT interruptions FROM jobs WHERE id = ?1")
            .bind(long)
            .fetch_one(pool)
            .await
            .unwrap(),
        db::Db::Postgres(pool) => {
            sqlx::query_scalar("SELECT interruptions FROM jobs WHERE id = $1")
                .bind(long)
                .fetch_one(pool)
                .await
                .unwrap()
        }
    };
    assert_eq!(
        interruptions, 1,
        "the long job was cut short once, by the SIGKILL"
    );
    let datasets = get_json(&client, &a.url("/api/datasets")).await;
    let named = datasets
        .as_array()
        .expect("a list of datasets")
        .iter()
        .filter(|d| d["name"] == "the killed worker's")
        .count();
    assert_eq!(
        named, 1,
        "the long job's training set was stored once: {datasets}"
    );

    // Either server answers the same fleet.
    let fleet_a: Value = get_json(&client, &a.url("/api/fleet")).await;
    let fleet_b: Value = get_json(&client, &b.url("/api/fleet")).await;
    assert_eq!(fleet_a, fleet_b);
    assert_eq!(
        fleet_a["pumps"].as_array().map(Vec::len),
        Some(TESTS),
        "{fleet_a}"
    );
    store.close().await;
    drop(second);
}

/// Processes starting at once on an empty store (several servers and workers rolled out
/// together): each migrates it or finds it migrated, none fails, and every migration is applied
/// once.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn processes_starting_at_once_migrate_the_store_once() {
    let dir = tempfile::tempdir().expect("temp dir");
    let url = match std::env::var("PUMPWATCH_TEST_POSTGRES") {
        Ok(server) if !server.is_empty() => helpers::fresh_postgres_database(&server).await,
        _ => format!("sqlite:{}", dir.path().join("pw.db").display()),
    };
    let opening: Vec<_> = (0..4)
        .map(|_| {
            let url = url.clone();
            tokio::spawn(async move { db::connect(&url).await })
        })
        .collect();
    let mut stores = Vec::new();
    for open in opening {
        stores.push(open.await.unwrap().expect("open and migrate the store"));
    }
    let sql = "SELECT count(*) FROM _sqlx_migrations";
    let applied: i64 = match &stores[0] {
        db::Db::Sqlite(pool) => sqlx::query_scalar(sql).fetch_one(pool).await.unwrap(),
        db::Db::Postgres(pool) => sqlx::query_scalar(sql).fetch_one(pool).await.unwrap(),
    };
    let expected = match &stores[0] {
        db::Db::Sqlite(_) => db::MIGRATOR.iter().count(),
        db::Db::Postgres(_) => db::MIGRATOR_POSTGRES.iter().count(),
    };
    assert_eq!(applied as usize, expected);
    for store in stores {
        store.close().await;
    }
}
