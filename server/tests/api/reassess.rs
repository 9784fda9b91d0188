//! Re-assessment in parts: a `reassess` job splits its type's tests into `reassess_part` jobs
//! that any worker claims, waits for them without holding a worker, and ends with their
//! combined tally — every test assessed exactly once, on either store; cancelling it cancels
//! its parts.

use std::{sync::atomic::Ordering, time::Duration};

use pumpwatch_server::{domain::Role, jobs::runner};
use serde_json::{Value, json};

use crate::{
    helpers::{TestApp, problem, rig_log, spawn_app_with, test_settings},
    jobs::events,
};

async fn json_of(response: reqwest::Response, status: u16) -> Value {
    let got = response.status().as_u16();
    let text = response.text().await.unwrap();
    assert_eq!(got, status, "{text}");
    serde_json::from_str(&text).unwrap()
}

/// A pump type with an estimator and `pumps` pumps of `tests` uploaded (and assessed) tests
/// each; returns the type's id and the tests' ids.
async fn fleet(app: &TestApp, name: &str, pumps: usize, tests: usize) -> (i64, Vec<i64>) {
    let type_id = app.pump_type(name).await;
    app.trained_estimator(type_id).await;
    let mut test_ids = Vec::new();
    for p in 0..pumps {
        let serial = format!("RP-{p:03}");
        app.pump(&serial, type_id, "Plant North").await;
        for t in 0..tests {
            let seed = (10 * p + t) as u64 + 1;
            let uploaded = json_of(
                app.upload(
                    &app.client,
                    &serial,
                    &format!("{serial}-{t}.csv"),
                    rig_log(0.8 + 0.05 * t as f64, seed),
                    &[],
                )
                .await,
                201,
            )
            .await;
            let job = app.wait_for_job(uploaded["job_id"].as_i64().unwrap()).await;
            assert_eq!(job["state"], "succeeded", "{job}");
            test_ids.push(uploaded["test"]["id"].as_i64().unwrap());
        }
    }
    (type_id, test_ids)
}

#[tokio::test]
async fn a_reassessment_in_parts_assesses_every_test_exactly_once_with_one_worker() {
    // One worker: the re-assessment must free it for its own parts (no deadlock).
    let app = spawn_app_with(test_settings(), 1).await;
    let manager = app.user(Role::Manager).await;
    let (type_id, test_ids) = fleet(&app, "LS-45 parts", 5, 2).await;
    let assessments_before = app.count("assessments").await;

    // Bad part sizes are refused before anything is queued.
    for bad in [0, 10_001] {
        let response = app
            .client
            .post(app.url("/api/jobs"))
            .json(&json!({"kind": "reassess", "pump_type_id": type_id, "chunk_tests": bad}))
            .send()
            .await
            .unwrap();
        let body = problem(response, 422).await;
        assert_eq!(body["field"], "chunk_tests", "{body}");
    }
    // A client cannot queue a part itself.
    let response = app
        .client
        .post(app.url("/api/jobs"))
        .json(&json!({"kind": "reassess_part", "parent_id": 1, "estimator_id": 1, "test_ids": []}))
        .send()
        .await
        .unwrap();
    problem(response, 422).await;

    // 10 tests of 5 pumps, parts of up to 4 tests of whole pumps: 3 parts (4, 4, 2 tests).
    let job = app
        .post_json(
            "/api/jobs",
            &json!({"kind": "reassess", "pump_type_id": type_id, "chunk_tests": 4}),
            202,
        )
        .await;
    let id = job["id"].as_i64().unwrap();
    let stream = events(&app, &manager.client, id, Duration::from_secs(120)).await;
    let (end, progress) = stream.split_last().expect("events");
    assert_eq!(end.event, "end", "{stream:?}");
    let done = &end.data;
    assert_eq!(done["state"], "succeeded", "{done}");
    assert_eq!(done["kind"], "reassess");
    assert_eq!(done["progress"], 1.0);
    assert_eq!(done["result"]["assessed"], 10, "{done}");
    assert_eq!(done["result"]["failed"], json!([]), "{done}");
    assert_eq!(done["result"]["parts"], 3, "{done}");
    assert_eq!(
        done["attempts"], 1,
        "waiting for its parts is not an attempt: {done}"
    );
    let mut last = 0.0;
    for e in progress {
        let p = e.data["progress"].as_f64().unwrap();
        assert!(p >= last, "progress went back: {last} → {p} in {stream:?}");
        last = p;
    }

    // The parts: jobs of their own, each succeeded, whole pumps.
    let parts = app.get_json("/api/jobs?kind=reassess_part").await;
    let parts: Vec<&Value> = parts
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["request"]["parent_id"] == id)
        .collect();
    assert_eq!(parts.len(), 3, "{parts:?}");
    let mut sizes: Vec<u64> = parts
        .iter()
        .map(|p| {
            assert_eq!(p["state"], "succeeded", "{p}");
            p["result"]["assessed"].as_u64().unwrap()
        })
        .collect();
    sizes.sort();
    assert_eq!(sizes, [2, 4, 4]);

    // Every test exactly once, recorded as the re-assessment's (whichever part made it).
    assert_eq!(app.count("assessments").await, assessments_before + 10);
    let (once, twice): (i64, i64) = app
        .one(&format!(
            "SELECT count(*), coalesce(sum(CASE WHEN n > 1 THEN 1 ELSE 0 END), 0) FROM
                 (SELECT a.test_id, count(*) AS n FROM assessments a
                  WHERE a.job_id = {id} GROUP BY a.test_id) AS per_test"
        ))
        .await;
    assert_eq!((once, twice), (10, 0));
    let (covered,): (i64,) = app
        .one(&format!(
            "SELECT count(DISTINCT a.test_id) FROM assessments a
             WHERE a.job_id = {id} AND a.test_id IN ({})",
            test_ids
                .iter()
                .map(i64::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ))
        .await;
    assert_eq!(covered, 10);
    // The pumps' latest estimates are the new ones.
    let (health_from_parts,): (i64,) = app
        .one(&format!(
            "SELECT count(*) FROM pump_health h JOIN assessments a ON a.test_id = h.latest_test_id
             WHERE a.job_id = {id}"
        ))
        .await;
    assert_eq!(health_from_parts, 5);
    // Nothing left in the queue.
    assert_eq!(
        app.one::<(i64,)>("SELECT count(*) FROM jobs WHERE state IN ('queued', 'running')")
            .await
            .0,
        0
    );
}

#[tokio::test]
async fn a_cancelled_reassessment_cancels_its_parts() {
    let app = spawn_app_with(test_settings(), 2).await;
    let (type_id, _) = fleet(&app, "LS-45 cancel parts", 8, 1).await;
    // One test per part: 8 parts.
    let job = app
        .post_json(
            "/api/jobs",
            &json!({"kind": "reassess", "pump_type_id": type_id, "chunk_tests": 1}),
            202,
        )
        .await;
    let id = job["id"].as_i64().unwrap();
    // Wait until it has queued its parts, then cancel it.
    let start = std::time::Instant::now();
    loop {
        let (n,): (i64,) = app
            .one(&format!("SELECT count(*) FROM jobs WHERE parent_id = {id}"))
            .await;
        if n > 0 {
            assert_eq!(n, 8);
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(30), "no parts queued");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    // Hold the parts where they are: the workers stop claiming (as at shutdown: a running part
    // parks itself as queued at its next heartbeat), so the cancellation finds parts unrun.
    app.state.shutting_down.store(true, Ordering::SeqCst);
    let start = std::time::Instant::now();
    loop {
        let (held,): (i64,) = app
            .one("SELECT count(*) FROM jobs WHERE lease_owner IS NOT NULL")
            .await;
        if held == 0 {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "{held} jobs still held"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let response = app
        .client
        .post(app.url(&format!("/api/jobs/{id}/cancel")))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 202);
    // Workers again: the re-assessment, woken by its cancellation, ends cancelled.
    app.state.shutting_down.store(false, Ordering::SeqCst);
    std::mem::forget(runner::spawn_workers(&app.state, 1));
    let done = app.wait_for_job(id).await;
    assert_eq!(done["state"], "cancelled", "{done}");
    // Every part ends, none is left queued or running; those not yet run are cancelled.
    let start = std::time::Instant::now();
    loop {
        let (open,): (i64,) = app
            .one(&format!(
                "SELECT count(*) FROM jobs WHERE parent_id = {id} AND state IN ('queued', 'running')"
            ))
            .await;
        if open == 0 {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "{open} parts still open"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let (succeeded, cancelled): (i64, i64) = app
        .one(&format!(
            "SELECT coalesce(sum(CASE WHEN state = 'succeeded' THEN 1 ELSE 0 END), 0),
                    coalesce(sum(CASE WHEN state = 'cancelled' THEN 1 ELSE 0 END), 0)
             FROM jobs WHERE parent_id = {id}"
        ))
        .await;
    assert_eq!(succeeded + cancelled, 8);
    assert!(
        cancelled >= 1,
        "{succeeded} succeeded, {cancelled} cancelled"
    );
}
