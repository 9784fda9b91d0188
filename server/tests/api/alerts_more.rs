//! Alerts from re-assessment, digests, a test that cannot be assessed, and a cancelled delivery:
//!
//! - re-assessing a pump type with another estimator records the status changes its new
//!   estimates imply, once each (the same re-assessment again records nothing);
//! - a digest subscription gets one signed message per digest period holding all of that
//!   period's events, several in one message (the period is a setting: seconds here, hours in
//!   service — `--digest-every-hours`);
//! - a test the estimator cannot read is an event (once per test and estimator);
//! - a delivery whose job is cancelled is shown failed, "cancelled", not pending for ever.

use std::{collections::BTreeSet, time::Duration};

use pumpwatch_server::state::Settings;
use serde_json::{Value, json};

use crate::{
    alerts::{SECRET, drain, f, quick_alerts, subscribe},
    helpers::{TestApp, rig_log, spawn_app_with, test_settings},
    sinks::{Answer, Receiver},
};

/// Two estimators of one type from one data set, trained differently so that their estimates
/// of the same test differ: (first, second); the first is active.
async fn two_estimators(app: &TestApp, type_id: i64) -> (i64, i64) {
    let dataset = app
        .job_result(&json!({"kind": "dataset", "samples": 300, "seed": 7,
                            "pump_type_id": type_id}))
        .await["dataset_id"]
        .as_i64()
        .unwrap();
    let mut ids = Vec::new();
    for max_pcs in [40, 6] {
        let id = app
            .job_result(&json!({"kind": "train", "dataset_id": dataset,
                                "config": {"noise": {}, "folds": 5, "max_pcs": max_pcs}}))
            .await["estimator_id"]
            .as_i64()
            .unwrap();
        ids.push(id);
    }
    app.post_json(
        &format!("/api/pump-types/{type_id}/activate"),
        &json!({"estimator_id": ids[0]}),
        200,
    )
    .await;
    (ids[0], ids[1])
}

async fn reassess(app: &TestApp, type_id: i64, estimator_id: i64) {
    app.job_result(&json!({"kind": "reassess", "pump_type_id": type_id,
                           "estimator_id": estimator_id, "chunk_tests": 100}))
        .await;
    drain(app).await;
}

/// Every event, oldest first.
async fn events(app: &TestApp) -> Vec<Value> {
    let mut all = app
        .get_json("/api/events?limit=500")
        .await
        .as_array()
        .unwrap()
        .clone();
    all.sort_by_key(|e| e["id"].as_i64());
    all
}

fn case_drain(health: &Value) -> f64 {
    f(&health["case_drain_ref_m3_s"])
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn reassessing_records_its_changes_once_digests_hold_them_and_cancelled_ones_fail() {
    let mut alerts = quick_alerts(None);
    alerts.digest_hour_utc = 0;
    alerts.digest_period = Duration::from_secs(8);
    let settings = Settings {
        alerts,
        ..test_settings()
    };
    let app = spawn_app_with(settings, 2).await;
    let type_id = app.pump_type("alerts-reassess").await;
    let (a, b) = two_estimators(&app, type_id).await;
    let serials = ["REASSESS-1", "REASSESS-2"];
    let mut pumps = Vec::new();
    for (i, (serial, y)) in serials.iter().zip([1.0, 1.4]).enumerate() {
        let pump = app.pump(serial, type_id, "Plant R").await;
        let uploaded = app
            .upload(
                &app.client,
                serial,
                "t.csv",
                rig_log(y, 51 + i as u64),
                &[("tested_at", "2026-06-01T08:00:00Z")],
            )
            .await;
        assert_eq!(uploaded.status().as_u16(), 201);
        let job = uploaded.json::<Value>().await.unwrap()["job_id"]
            .as_i64()
            .unwrap();
        assert_eq!(app.wait_for_job(job).await["state"], "succeeded");
        pumps.push(pump);
    }
    let health = |pump: i64| {
        let app = &app;
        async move { app.get_json(&format!("/api/pumps/{pump}")).await }
    };
    let mut q_a = Vec::new();
    for &p in &pumps {
        q_a.push(case_drain(&health(p).await));
    }
    reassess(&app, type_id, b).await;
    let mut q_b = Vec::new();
    for &p in &pumps {
        q_b.push(case_drain(&health(p).await));
    }
    // Each pump's warning level between its two estimates: every re-assessment from one
    // estimator to the other moves each pump across it.
    let mut under_a = Vec::new();
    for (i, &p) in pumps.iter().enumerate() {
        let (qa, qb) = (q_a[i], q_b[i]);
        assert!(
            (qa - qb).abs() > 1e-6 * qa.abs(),
            "the two estimators agree on pump {p}: {qa} and {qb} m³/s"
        );
        let h = health(p).await;
        let limits = json!({
            "reference_pressure_pa": f(&h["limits"]["reference_pressure_pa"]),
            "warning_m3_s": 0.5 * (qa + qb),
            "limit_m3_s": 10.0 * qa.max(qb),
        });
        let changed = app
            .client
            .patch(app.url(&format!("/api/pumps/{p}")))
            .json(&json!({"limits": limits}))
            .send()
            .await
            .unwrap();
        assert_eq!(changed.status().as_u16(), 200);
        let (now, then) = if qa > qb {
            ("warning", "below")
        } else {
            ("below", "warning")
        };
        assert_eq!(
            health(p).await["status"],
            then,
            "pump {p} under estimator {b}"
        );
        under_a.push(now);
    }
    drain(&app).await;
    let before = events(&app).await.len();

    let status_only = json!(["status_changed"]);
    let each = Receiver::start(SECRET, vec![]).await;
    let digest = Receiver::start(SECRET, vec![]).await;
    subscribe(
        &app,
        json!({"name": "each", "channel": "webhook", "target": each.url, "secret": SECRET,
               "kinds": status_only, "site": "Plant R"}),
    )
    .await;
    let digest_id = subscribe(
        &app,
        json!({"name": "shift digest", "channel": "webhook", "target": digest.url,
               "secret": SECRET, "kinds": status_only, "digest": true}),
    )
    .await;

    // Back to the first estimator: one status change per pump, caused by its estimate.
    reassess(&app, type_id, a).await;
    let all = events(&app).await;
    let new: Vec<&Value> = all[before..].iter().collect();
    assert_eq!(new.len(), 2, "{new:?}");
    for (i, &p) in pumps.iter().enumerate() {
        let e = new
            .iter()
            .find(|e| e["pump_id"] == p)
            .unwrap_or_else(|| panic!("no event of pump {p}: {new:?}"));
        assert_eq!(e["kind"], "status_changed");
        assert_eq!(e["new_state"], under_a[i], "{e}");
        assert_eq!(e["estimator_id"], a, "{e}");
        assert!((f(&e["case_drain_ref_m3_s"]) - q_a[i]).abs() <= 1e-12 * q_a[i]);
    }
    // The same re-assessment again changes nothing: no event.
    reassess(&app, type_id, a).await;
    assert_eq!(events(&app).await.len(), before + 2);
    // And to the second estimator again: the changes back, once.
    reassess(&app, type_id, b).await;
    reassess(&app, type_id, b).await;
    let all = events(&app).await;
    assert_eq!(all.len(), before + 4, "{:?}", &all[before..]);
    let ours: Vec<i64> = all[before..]
        .iter()
        .map(|e| e["id"].as_i64().unwrap())
        .collect();
    assert!(all[before + 2..].iter().all(|e| e["estimator_id"] == b));

    // One message per event to the immediate subscription, each once.
    let got = each.wait_for(4, Duration::from_secs(30)).await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    assert_eq!(each.received().len(), 4);
    let keys: BTreeSet<_> = got.iter().map(|r| r.key.clone()).collect();
    assert_eq!(keys.len(), 4);

    // The digests: each period's events in one signed message, every event in exactly one.
    let start = std::time::Instant::now();
    let (digests, in_digests) = loop {
        let got = digest.received();
        let ids: Vec<i64> = got
            .iter()
            .flat_map(|r| r.json()["events"].as_array().unwrap().clone())
            .map(|e| e["id"].as_i64().unwrap())
            .collect();
        if ours.iter().all(|id| ids.contains(id)) {
            break (got, ids);
        }
        assert!(
            start.elapsed() < Duration::from_secs(40),
            "digests so far hold {ids:?}, not all of {ours:?}"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    let unique: BTreeSet<_> = in_digests.iter().collect();
    assert_eq!(unique.len(), in_digests.len(), "an event in two digests");
    assert!(
        digests
            .iter()
            .all(|d| d.verified && d.json()["kind"] == "digest")
    );
    assert!(
        digests
            .iter()
            .any(|d| d.json()["events"].as_array().unwrap().len() >= 2),
        "one message holds several events: {:?}",
        digests
            .iter()
            .map(|d| d.json()["events"].as_array().unwrap().len())
            .collect::<Vec<_>>()
    );
    let log = app
        .get_json(&format!("/api/subscriptions/{digest_id}/deliveries"))
        .await;
    assert!(
        log.as_array()
            .unwrap()
            .iter()
            .all(|d| d["kind"] == "digest" && d["state"] == "delivered"),
        "{log}"
    );
    assert_eq!(log.as_array().unwrap().len(), digests.len());

    // A test the estimator cannot read: an event, and its message to a receiver that fails
    // every time until its job is cancelled.
    let failing = Receiver::start(SECRET, vec![Answer::Status(500); 10_000]).await;
    let failing_id = subscribe(
        &app,
        json!({"name": "failing", "channel": "webhook", "target": failing.url,
               "secret": SECRET, "kinds": ["not_assessable"]}),
    )
    .await;
    // A rig log cut before its first load step (0.6 s of steady running): a valid log of the
    // type's channels, but no step for the estimator to read.
    let text = String::from_utf8(rig_log(1.0, 60)).unwrap();
    let bytes: Vec<u8> = text
        .lines()
        .filter(|line| {
            line.split(',')
                .next()
                .and_then(|t| t.parse::<f64>().ok())
                .is_none_or(|t| t < 0.6)
        })
        .collect::<Vec<_>>()
        .join("\n")
        .into_bytes();
    let uploaded = app
        .upload(
            &app.client,
            serials[0],
            "before-the-step.csv",
            bytes,
            &[("tested_at", "2026-07-01T08:00:00Z")],
        )
        .await;
    let status = uploaded.status().as_u16();
    let text = uploaded.text().await.unwrap();
    assert_eq!(status, 201, "{text}");
    let uploaded: Value = serde_json::from_str(&text).unwrap();
    let test_id = uploaded["test"]["id"].as_i64().unwrap();
    let job = app.wait_for_job(uploaded["job_id"].as_i64().unwrap()).await;
    assert_eq!(job["state"], "failed", "{job}");
    let all = events(&app).await;
    let unassessable: Vec<&Value> = all
        .iter()
        .filter(|e| e["kind"] == "not_assessable")
        .collect();
    assert_eq!(unassessable.len(), 1, "{unassessable:?}");
    let e = unassessable[0];
    assert_eq!(e["test_id"], test_id);
    assert_eq!(e["pump_id"], pumps[0]);
    assert_eq!(e["estimator_id"], a);
    assert_eq!(e["new_state"], "not_assessable");
    assert!(
        e["detail"]
            .as_str()
            .unwrap()
            .contains(job["error"].as_str().unwrap()),
        "{e} / {job}"
    );
    // Re-assessing with the same estimator fails the same way: not another event.
    // (Its message is being retried meanwhile: wait for this job, not for the queue to empty.)
    let job = app
        .post_json(
            "/api/jobs",
            &json!({"kind": "reassess", "pump_type_id": type_id, "estimator_id": a}),
            202,
        )
        .await;
    let done = app.wait_for_job(job["id"].as_i64().unwrap()).await;
    assert_eq!(done["state"], "succeeded", "{done}");
    assert_eq!(
        done["result"]["failed"].as_array().map(Vec::len),
        Some(1),
        "{done}"
    );
    let n = events(&app)
        .await
        .iter()
        .filter(|e| e["kind"] == "not_assessable")
        .count();
    assert_eq!(n, 1, "once per test and estimator");

    // Its message is retried; cancelling its job ends it, and the log says so.
    failing.wait_for(2, Duration::from_secs(30)).await;
    let log = app
        .get_json(&format!("/api/subscriptions/{failing_id}/deliveries"))
        .await;
    let deliver_job = log[0]["job_id"].as_i64().unwrap();
    app.post_json(&format!("/api/jobs/{deliver_job}/cancel"), &json!({}), 202)
        .await;
    let ended = app.wait_for_job(deliver_job).await;
    assert_eq!(ended["state"], "cancelled", "{ended}");
    let log = app
        .get_json(&format!("/api/subscriptions/{failing_id}/deliveries"))
        .await;
    assert_eq!(log[0]["state"], "failed", "{log}");
    assert!(
        log[0]["error"]
            .as_str()
            .unwrap()
            .starts_with("cancelled: its deliver job"),
        "{log}"
    );
    let subscription = app
        .get_json(&format!("/api/subscriptions/{failing_id}"))
        .await;
    assert_eq!(subscription["pending"], 0, "{subscription}");
    assert_eq!(subscription["failed"], 1, "{subscription}");
    let sent = failing.received().len();
    tokio::time::sleep(Duration::from_millis(500)).await;
    assert_eq!(
        failing.received().len(),
        sent,
        "nothing sent after the cancel"
    );
}
