//! Jobs: a running job cancelled (it stops within a second and writes nothing), progress as
//! Server-Sent Events up to 100 %, a failing job with its error recorded, and the job list's
//! filters.

use std::time::{Duration, Instant};

use pumpwatch_server::{domain::Role, state::Settings};
use serde_json::{Value, json};

use crate::helpers::{TestApp, problem, spawn_app, spawn_app_with, test_settings};

fn finished(job: &Value) -> bool {
    ["succeeded", "failed", "cancelled"].contains(&job["state"].as_str().unwrap())
}

/// One Server-Sent Event.
#[derive(Debug)]
pub struct Event {
    pub event: String,
    pub data: Value,
}

/// Read `GET /api/jobs/{id}/events` until the stream ends (at most `limit`).
pub async fn events(
    app: &TestApp,
    client: &reqwest::Client,
    id: i64,
    limit: Duration,
) -> Vec<Event> {
    let started = Instant::now();
    let mut response = client
        .get(app.url(&format!("/api/jobs/{id}/events")))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 200);
    assert_eq!(
        response.headers()["content-type"].to_str().unwrap(),
        "text/event-stream"
    );
    let mut buffer = String::new();
    let mut out = Vec::new();
    loop {
        let left = limit.saturating_sub(started.elapsed());
        let chunk = tokio::time::timeout(left, response.chunk())
            .await
            .unwrap_or_else(|_| panic!("the stream of job {id} did not end in {limit:?}: {out:?}"))
            .expect("reading the stream");
        let Some(chunk) = chunk else { break };
        buffer.push_str(std::str::from_utf8(&chunk).expect("UTF-8 events"));
        // Events end with a blank line; comments (keep-alives) start with ':'.
        while let Some(end) = buffer.find("\n\n") {
            let block: String = buffer.drain(..end + 2).collect();
            let (mut event, mut data) = (String::from("message"), String::new());
            for line in block.lines() {
                if let Some(v) = line.strip_prefix("event:") {
                    event = v.trim().to_owned();
                } else if let Some(v) = line.strip_prefix("data:") {
                    data.push_str(v.strip_prefix(' ').unwrap_or(v));
                }
            }
            if !data.is_empty() {
                let data = serde_json::from_str(&data).unwrap_or(Value::String(data));
                out.push(Event { event, data });
            }
        }
    }
    out
}

#[tokio::test]
async fn a_running_job_cancelled_stops_within_a_second_and_leaves_nothing() {
    let app = spawn_app().await;
    let engineer = app.user(Role::Engineer).await;
    let (datasets, blobs) = (app.count("datasets").await, app.count("blobs").await);

    let response = engineer
        .client
        .post(app.url("/api/jobs"))
        .json(&json!({"kind": "dataset", "samples": 20000, "seed": 3}))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 202);
    let id = response.json::<Value>().await.unwrap()["id"]
        .as_i64()
        .unwrap();
    let running = app
        .wait_job_until(id, Duration::from_secs(30), |j| {
            j["state"] == "running" && j["progress"].as_f64().unwrap() > 0.0
        })
        .await;
    assert!(running["heartbeat_at"].is_string(), "{running}");
    assert!(running["started_at"].is_string());
    let message = running["message"].as_str().unwrap();
    assert!(message.contains("of 20000 samples"), "{message}");

    let asked = Instant::now();
    let response = engineer
        .client
        .post(app.url(&format!("/api/jobs/{id}/cancel")))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 202);
    let body: Value = response.json().await.unwrap();
    assert_eq!(body["cancel_requested"], true);
    let ended = app
        .wait_job_until(id, Duration::from_secs(5), finished)
        .await;
    let took = asked.elapsed();
    assert_eq!(ended["state"], "cancelled", "{ended}");
    assert!(took < Duration::from_secs(2), "stopped after {took:?}");
    let progress = ended["progress"].as_f64().unwrap();
    assert!(
        progress > 0.0 && progress < 0.9,
        "stopped midway: {progress}"
    );
    assert!(ended["result"].is_null(), "{ended}");
    assert!(ended["finished_at"].is_string());
    assert_eq!(ended["attempts"], 1);

    // Nothing half-written: no training set, no blob.
    assert_eq!(app.count("datasets").await, datasets);
    assert_eq!(app.count("blobs").await, blobs);
    // The worker is free again: a small job runs to its end.
    let job = app
        .post_json("/api/jobs", &json!({"kind": "dataset", "samples": 20}), 202)
        .await;
    let done = app.wait_for_job(job["id"].as_i64().unwrap()).await;
    assert_eq!(done["state"], "succeeded", "{done}");
    assert_eq!(app.count("datasets").await, datasets + 1);
    assert_eq!(
        app.wait_for_job(id).await["state"],
        "cancelled",
        "stays cancelled"
    );

    // Cancelling a finished job changes nothing; an unknown one is a 404.
    let response = engineer
        .client
        .post(app.url(&format!("/api/jobs/{}/cancel", done["id"])))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 202);
    assert_eq!(
        response.json::<Value>().await.unwrap()["state"],
        "succeeded"
    );
    let response = engineer
        .client
        .post(app.url("/api/jobs/999999/cancel"))
        .send()
        .await
        .unwrap();
    problem(response, 404).await;
}

#[tokio::test]
async fn server_sent_events_follow_a_job_to_100_percent() {
    // A request timeout shorter than the job: an event stream is meant to outlast it.
    let settings = Settings {
        request_timeout: Duration::from_secs(1),
        ..test_settings()
    };
    let app = spawn_app_with(settings, 1).await;
    let manager = app.user(Role::Manager).await;
    let job = app
        .post_json(
            "/api/jobs",
            &json!({"kind": "dataset", "samples": 400, "seed": 9}),
            202,
        )
        .await;
    let id = job["id"].as_i64().unwrap();

    let stream = events(&app, &manager.client, id, Duration::from_secs(60)).await;
    let (end, progress) = stream.split_last().expect("events");
    assert_eq!(end.event, "end", "{stream:?}");
    assert_eq!(end.data["id"], id);
    assert_eq!(end.data["state"], "succeeded", "{:?}", end.data);
    assert_eq!(end.data["progress"], 1.0);
    assert!(end.data["result"]["dataset_id"].is_i64(), "{:?}", end.data);
    assert_eq!(end.data["result"]["samples"], 400, "{:?}", end.data);
    // The time spent simulating, in the result and its message.
    let seconds = end.data["result"]["simulation_s"].as_f64().unwrap();
    assert!(seconds > 0.0 && seconds < 60.0, "{:?}", end.data);
    let message = end.data["message"].as_str().unwrap();
    assert!(message.ends_with(" s"), "{message}");
    assert_eq!(end.data["links"], json!(["/api/datasets"]));

    assert!(
        progress.len() >= 2,
        "progress along the way, not only the end: {stream:?}"
    );
    let mut last = 0.0;
    for e in progress {
        assert_eq!(e.event, "progress", "{e:?}");
        assert_eq!(e.data["id"], id);
        let p = e.data["progress"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&p), "{e:?}");
        assert!(p >= last, "progress went back: {last} → {p} in {stream:?}");
        last = p;
    }
    let final_progress = progress.last().unwrap();
    assert_eq!(
        final_progress.data["progress"], 1.0,
        "100 %: {final_progress:?}"
    );
    assert_eq!(final_progress.data["state"], "succeeded");
    assert!(
        progress.iter().any(|e| e.data["state"] == "running"),
        "seen running: {stream:?}"
    );

    // A finished job's stream: its last progress, then the end, at once.
    let again = events(&app, &manager.client, id, Duration::from_secs(5)).await;
    let kinds: Vec<&str> = again.iter().map(|e| e.event.as_str()).collect();
    assert_eq!(kinds, ["progress", "end"], "{again:?}");
    assert_eq!(again[0].data["progress"], 1.0);
    problem(
        manager
            .client
            .get(app.url("/api/jobs/999999/events"))
            .send()
            .await
            .unwrap(),
        404,
    )
    .await;
}

#[tokio::test]
async fn a_failing_job_records_its_error_and_the_list_filters() {
    let app = spawn_app().await;
    let engineer = app.user(Role::Engineer).await;
    let post = |body: Value| {
        engineer
            .client
            .post(app.url("/api/jobs"))
            .json(&body)
            .send()
    };
    let response = post(json!({"kind": "dataset", "samples": 20, "seed": 4}))
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 202);
    let dataset_job = response.json::<Value>().await.unwrap()["id"]
        .as_i64()
        .unwrap();
    let done = app.wait_for_job(dataset_job).await;
    assert_eq!(done["state"], "succeeded", "{done}");
    let dataset_id = done["result"]["dataset_id"].as_i64().unwrap();

    // Twenty samples cannot make a 50-fold cross-validation: the job fails, once, and says why.
    let response = post(json!({"kind": "train", "dataset_id": dataset_id,
                               "config": {"folds": 50, "max_pcs": 5}}))
    .await
    .unwrap();
    assert_eq!(response.status().as_u16(), 202);
    let train_job = response.json::<Value>().await.unwrap()["id"]
        .as_i64()
        .unwrap();
    let failed = app.wait_for_job(train_job).await;
    assert_eq!(failed["state"], "failed", "{failed}");
    let error = failed["error"].as_str().expect("the error");
    assert!(
        error.contains("50-fold") && error.contains("got 20"),
        "{error}"
    );
    assert_eq!(
        failed["attempts"], 1,
        "a job that cannot succeed is not retried"
    );
    assert!(failed["result"].is_null());
    assert_eq!(failed["links"], json!([]));
    assert!(failed["finished_at"].is_string());
    assert_eq!(failed["created_by"], engineer.id);
    assert_eq!(app.count("estimators").await, 0, "nothing made");
    // Its event stream ends with the failure.
    let stream = events(&app, &engineer.client, train_job, Duration::from_secs(5)).await;
    let end = stream.last().unwrap();
    assert_eq!(end.event, "end");
    assert_eq!(end.data["state"], "failed");
    assert_eq!(end.data["error"], error);

    // Requests that cannot be run are refused before they are queued.
    let jobs_before = app.count("jobs").await;
    for (body, field) in [
        (json!({"kind": "train", "dataset_id": 999999}), "dataset_id"),
        (json!({"kind": "dataset", "samples": 5}), "samples"),
        (json!({"kind": "assess", "test_id": 999999}), "test_id"),
        (
            json!({"kind": "reassess", "pump_type_id": 999999}),
            "pump_type_id",
        ),
        (
            json!({"kind": "train", "dataset_id": dataset_id, "config": {"folds": 1}}),
            "config.folds",
        ),
    ] {
        let body = problem(post(body.clone()).await.unwrap(), 422).await;
        assert_eq!(body["field"], field, "{body}");
    }
    let body = problem(post(json!({"kind": "bake"})).await.unwrap(), 422).await;
    assert!(body["detail"].as_str().unwrap().contains("bake"), "{body}");
    assert_eq!(app.count("jobs").await, jobs_before);

    // A big job cancelled at once, queued or just started: it ends cancelled either way.
    let response = post(json!({"kind": "dataset", "samples": 20000}))
        .await
        .unwrap();
    let big = response.json::<Value>().await.unwrap()["id"]
        .as_i64()
        .unwrap();
    let response = engineer
        .client
        .post(app.url(&format!("/api/jobs/{big}/cancel")))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 202);
    let cancelled = app
        .wait_job_until(big, Duration::from_secs(5), finished)
        .await;
    assert_eq!(cancelled["state"], "cancelled", "{cancelled}");

    // The list: newest first, by state and kind, limited, paged.
    let ids = |jobs: &Value| -> Vec<i64> {
        jobs.as_array()
            .unwrap()
            .iter()
            .map(|j| j["id"].as_i64().unwrap())
            .collect()
    };
    let all = app.get_json("/api/jobs").await;
    assert_eq!(ids(&all), [big, train_job, dataset_job]);
    assert_eq!(
        ids(&app.get_json("/api/jobs?state=failed").await),
        [train_job]
    );
    assert_eq!(
        ids(&app.get_json("/api/jobs?kind=dataset").await),
        [big, dataset_job]
    );
    assert_eq!(
        ids(&app.get_json("/api/jobs?kind=dataset&state=succeeded").await),
        [dataset_job]
    );
    assert_eq!(ids(&app.get_json("/api/jobs?state=cancelled").await), [big]);
    assert!(ids(&app.get_json("/api/jobs?kind=train&state=succeeded").await).is_empty());
    assert_eq!(ids(&app.get_json("/api/jobs?limit=1").await), [big]);
    assert_eq!(
        ids(&app
            .get_json(&format!("/api/jobs?before_id={big}&limit=1"))
            .await),
        [train_job]
    );
    assert_eq!(
        ids(&app
            .get_json(&format!("/api/jobs?before_id={train_job}"))
            .await),
        [dataset_job]
    );
    // Everyone may read them, with the request as it was made.
    let technician = app.user(Role::Technician).await;
    let seen: Value = technician
        .client
        .get(app.url(&format!("/api/jobs/{train_job}")))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(seen["request"]["kind"], "train");
    assert_eq!(seen["request"]["dataset_id"], dataset_id);
    assert_eq!(seen["request"]["config"]["folds"], 50);
}
