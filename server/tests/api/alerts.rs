//! Alerts end to end: a test that takes a pump from below to warning records one event and
//! sends it — signed, once per subscription, again only when the receiver failed — to a webhook
//! receiver and an SMTP server started here; the same upload again sends nothing; a receiver
//! that answers 500 three times gets it on the fourth try; a server killed between the event
//! and its delivery delivers it after its restart, under the same idempotency key.

use std::time::Duration;

use pumpwatch_server::{
    alerts::{
        AlertSettings,
        email::{SmtpSettings, SmtpTls},
    },
    state::Settings,
};
use serde_json::{Value, json};

use crate::{
    helpers::{TestApp, rig_log, spawn_app_with, test_settings},
    process::{self, Server},
    sinks::{Answer, Receiver, SmtpSink},
};

pub(crate) const SECRET: &str = "a webhook secret for tests";
pub(crate) const SERIAL: &str = "ALERT-001";

/// Retries in tens of milliseconds instead of minutes; e-mail to `smtp` in plain SMTP.
pub(crate) fn quick_alerts(smtp: Option<&SmtpSink>) -> AlertSettings {
    quick_alerts_tls(smtp, SmtpTls::None)
}

/// The same with e-mail secured by `tls`.
pub(crate) fn quick_alerts_tls(smtp: Option<&SmtpSink>, tls: SmtpTls) -> AlertSettings {
    AlertSettings {
        retry_base: Duration::from_millis(50),
        retry_max: Duration::from_millis(200),
        smtp: smtp.map(|s| SmtpSettings {
            host: "127.0.0.1".into(),
            port: s.port,
            tls,
            username: None,
            password: None,
            from: "PumpWatch <pumpwatch@localhost>".into(),
        }),
        ..AlertSettings::default()
    }
}

pub(crate) fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// A pump with an estimate below its own warning level, limits set so that a test of a pump
/// leaking twice as much is at warning: (pump id, its limits).
pub(crate) async fn pump_below(app: &TestApp) -> (i64, Value) {
    let type_id = app.pump_type("alerts").await;
    app.trained_estimator(type_id).await;
    let pump = app.pump(SERIAL, type_id, "Plant A").await;
    let first = app
        .upload(
            &app.client,
            SERIAL,
            "first.csv",
            rig_log(0.8, 41),
            &[("tested_at", "2026-06-01T08:00:00Z")],
        )
        .await;
    assert_eq!(first.status().as_u16(), 201);
    let job = first.json::<Value>().await.unwrap()["job_id"]
        .as_i64()
        .unwrap();
    assert_eq!(app.wait_for_job(job).await["state"], "succeeded");
    let health = app.get_json(&format!("/api/pumps/{pump}")).await;
    let q1 = f(&health["case_drain_ref_m3_s"]);
    let limits = json!({
        "reference_pressure_pa": f(&health["limits"]["reference_pressure_pa"]),
        "warning_m3_s": 1.5 * q1,
        "limit_m3_s": 10.0 * q1,
    });
    let changed = app
        .client
        .patch(app.url(&format!("/api/pumps/{pump}")))
        .json(&json!({"limits": limits}))
        .send()
        .await
        .unwrap();
    assert_eq!(changed.status().as_u16(), 200);
    assert_eq!(
        app.get_json(&format!("/api/pumps/{pump}")).await["status"],
        "below"
    );
    (pump, limits)
}

pub(crate) async fn subscribe(app: &TestApp, body: Value) -> i64 {
    app.post_json("/api/subscriptions", &body, 201).await["id"]
        .as_i64()
        .unwrap()
}

/// Wait until no job is running or queued and due within a minute (a digest waits for its
/// hour).
pub(crate) async fn drain(app: &TestApp) {
    let start = std::time::Instant::now();
    loop {
        let soon = chrono::Utc::now().timestamp_millis() + 60_000;
        let (open,): (i64,) = app
            .one(&format!(
                "SELECT count(*) FROM jobs WHERE state = 'running'
                 OR (state = 'queued' AND run_after_ms < {soon})"
            ))
            .await;
        if open == 0 {
            return;
        }
        assert!(start.elapsed() < Duration::from_secs(60), "jobs still open");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_status_change_is_delivered_signed_once_retried_and_mailed() {
    let smtp = SmtpSink::start().await;
    let settings = Settings {
        alerts: quick_alerts(Some(&smtp)),
        ..test_settings()
    };
    let app = spawn_app_with(settings, 2).await;
    let (pump, limits) = pump_below(&app).await;
    assert_eq!(
        app.count("events").await,
        0,
        "a first status below is no event"
    );

    let healthy = Receiver::start(SECRET, vec![]).await;
    let flaky = Receiver::start(
        SECRET,
        vec![
            Answer::Status(500),
            Answer::Status(500),
            Answer::Status(500),
        ],
    )
    .await;
    let status_only = json!(["status_changed"]);
    let healthy_id = subscribe(
        &app,
        json!({"name": "maintenance system", "channel": "webhook", "target": healthy.url,
               "secret": SECRET, "kinds": status_only}),
    )
    .await;
    let flaky_id = subscribe(
        &app,
        json!({"name": "flaky", "channel": "webhook", "target": flaky.url, "secret": SECRET,
               "kinds": status_only, "site": "Plant A"}),
    )
    .await;
    let mail_id = subscribe(
        &app,
        json!({"name": "planner", "channel": "email", "target": "planner@plant.example",
               "kinds": status_only}),
    )
    .await;
    // Filtered out: another site, and a kind that does not happen here.
    let other_site = Receiver::start(SECRET, vec![]).await;
    subscribe(
        &app,
        json!({"name": "other site", "channel": "webhook", "target": other_site.url,
               "secret": SECRET, "site": "Plant B"}),
    )
    .await;
    // A daily digest: queued once for the day, not sent now.
    let digest_id = subscribe(
        &app,
        json!({"name": "digest", "channel": "webhook", "target": other_site.url,
               "secret": SECRET, "digest": true}),
    )
    .await;

    // The test that takes the pump from below to warning.
    let bytes = rig_log(2.0, 42);
    let second = app
        .upload(
            &app.client,
            SERIAL,
            "second.csv",
            bytes.clone(),
            &[("tested_at", "2026-09-01T08:00:00Z")],
        )
        .await;
    assert_eq!(second.status().as_u16(), 201);
    let uploaded: Value = second.json().await.unwrap();
    let test_id = uploaded["test"]["id"].as_i64().unwrap();
    let job = uploaded["job_id"].as_i64().unwrap();
    assert_eq!(app.wait_for_job(job).await["state"], "succeeded");
    let health = app.get_json(&format!("/api/pumps/{pump}")).await;
    assert_eq!(health["status"], "warning", "{health}");

    // One event, with its cause.
    let events = app.get_json(&format!("/api/events?pump_id={pump}")).await;
    let events = events.as_array().unwrap();
    assert_eq!(events.len(), 1, "{events:?}");
    let event = &events[0];
    assert_eq!(event["kind"], "status_changed");
    assert_eq!(event["old_state"], "below");
    assert_eq!(event["new_state"], "warning");
    assert_eq!(event["test_id"], test_id);
    assert_eq!(event["tested_at"], "2026-09-01T08:00:00.000Z");
    assert_eq!(event["limit_m3_s"], limits["limit_m3_s"]);
    assert_eq!(event["case_drain_ref_m3_s"], health["case_drain_ref_m3_s"]);
    let event_id = event["id"].as_i64().unwrap();

    // The healthy receiver: exactly one request, signed, with the event.
    let got = healthy.wait_for(1, Duration::from_secs(30)).await;
    let first = &got[0];
    assert!(first.verified, "the HMAC verifies: {}", first.signature);
    assert_eq!(
        first.key,
        format!("event-{event_id}-subscription-{healthy_id}")
    );
    let body = first.json();
    assert_eq!(body["delivery"], first.key.as_str());
    assert_eq!(body["kind"], "event");
    assert_eq!(body["events"][0]["serial"], SERIAL);
    assert_eq!(body["events"][0]["new_state"], "warning");
    assert_eq!(body["events"][0]["leakage_factor"], event["leakage_factor"]);
    assert!(
        body["events"][0]["pump_url"]
            .as_str()
            .unwrap()
            .ends_with(&format!("/pumps/{pump}")),
        "{body}"
    );
    // A signature over another body, or another timestamp, does not verify.
    assert!(!crate::sinks::verify(
        SECRET,
        &(first.timestamp + 1).to_string(),
        &first.body,
        &first.signature
    ));

    // The flaky one: three 500s, then delivered on the fourth try, the same key each time.
    let tries = flaky.wait_for(4, Duration::from_secs(30)).await;
    assert!(tries.iter().all(|t| t.verified));
    assert!(tries.iter().all(|t| t.key == tries[0].key));
    assert!(
        tries.iter().all(|t| t.body == tries[0].body),
        "one body, resent"
    );
    let log = app
        .get_json(&format!("/api/subscriptions/{flaky_id}/deliveries"))
        .await;
    let delivery = wait_delivered(&app, flaky_id).await;
    assert_eq!(delivery["attempts"], 4, "{log}");
    assert_eq!(delivery["status_code"], 200);

    // The e-mail: the pump, its estimate, the limit and the link to its page.
    let mails = smtp.wait_for(1, Duration::from_secs(30)).await;
    let (to, text) = &mails[0];
    assert_eq!(to, &vec!["<planner@plant.example>".to_owned()]);
    assert!(text.contains(SERIAL), "{text}");
    assert!(text.contains("status warning (was below)"), "{text}");
    let y = f(&event["leakage_factor"]);
    assert!(text.contains(&format!("Y_rslope {y:.3}")), "{text}");
    let limit_l_min = f(&limits["limit_m3_s"]) * 60_000.0;
    assert!(
        text.contains(&format!("limit {limit_l_min:.2} L/min")),
        "{text}"
    );
    assert!(
        text.contains(&format!("{}/pumps/{pump}", app.address)),
        "{text}"
    );
    wait_delivered(&app, mail_id).await;

    // The digest is queued for its hour, once, and not sent yet.
    let digests = app
        .get_json(&format!("/api/subscriptions/{digest_id}/deliveries"))
        .await;
    assert_eq!(digests.as_array().unwrap().len(), 1, "{digests}");
    assert_eq!(digests[0]["kind"], "digest");
    assert_eq!(digests[0]["state"], "pending");
    assert_eq!(digests[0]["attempts"], 0);

    // The same upload again is the same test: no job, no event, nothing sent.
    let again = app
        .upload(
            &app.client,
            SERIAL,
            "second.csv",
            bytes,
            &[("tested_at", "2026-09-01T08:00:00Z")],
        )
        .await;
    assert_eq!(again.status().as_u16(), 200);
    tokio::time::sleep(Duration::from_millis(500)).await;
    wait_delivered(&app, healthy_id).await;
    assert_eq!(healthy.received().len(), 1);
    assert_eq!(flaky.received().len(), 4);
    assert_eq!(smtp.messages().len(), 1);
    assert!(
        other_site.received().is_empty(),
        "filtered out, digest not due"
    );
    assert_eq!(app.count("events").await, 1);

    // "Send a test": a signed body without events.
    let sent = app
        .post_json(
            &format!("/api/subscriptions/{healthy_id}/test"),
            &json!({}),
            202,
        )
        .await;
    assert_eq!(
        app.wait_for_job(sent["job_id"].as_i64().unwrap()).await["state"],
        "succeeded"
    );
    let got = healthy.wait_for(2, Duration::from_secs(10)).await;
    assert!(got[1].verified);
    assert_eq!(got[1].json()["kind"], "test");
    assert_eq!(got[1].json()["events"], json!([]));

    // Acknowledged with a note, it goes below the open ones.
    let acked = app
        .post_json(
            &format!("/api/events/{event_id}/acknowledge"),
            &json!({"note": "replacement ordered"}),
            200,
        )
        .await;
    assert_eq!(acked["ack_note"], "replacement ordered");
    assert_eq!(acked["acknowledged_by"], "admin");
    let again = app
        .client
        .post(app.url(&format!("/api/events/{event_id}/acknowledge")))
        .json(&json!({"note": "twice"}))
        .send()
        .await
        .unwrap();
    assert_eq!(again.status().as_u16(), 409);
    let open = app.get_json("/api/events?open=true").await;
    assert_eq!(open, json!([]));

    // Re-assessing the type recomputes the pump's health from its new estimates: the status it
    // had stays, so no event is recorded again and nothing is sent again.
    let type_id = health["pump_type_id"].as_i64().unwrap();
    let reassessed = app
        .job_result(&json!({"kind": "reassess", "pump_type_id": type_id}))
        .await;
    assert_eq!(reassessed["assessed"], 2, "{reassessed}");
    assert_eq!(
        app.get_json(&format!("/api/pumps/{pump}")).await["status"],
        "warning"
    );
    drain(&app).await;
    assert_eq!(app.count("events").await, 1);
    assert_eq!(
        healthy.received().len(),
        2,
        "the event and the test message only"
    );
    assert_eq!(smtp.messages().len(), 1);
}

/// The subscription's event delivery once delivered (at most 30 s).
pub(crate) async fn wait_delivered(app: &TestApp, subscription: i64) -> Value {
    let start = std::time::Instant::now();
    loop {
        let log = app
            .get_json(&format!("/api/subscriptions/{subscription}/deliveries"))
            .await;
        if let Some(d) = log
            .as_array()
            .unwrap()
            .iter()
            .find(|d| d["kind"] == "event" && d["state"] == "delivered")
        {
            return d.clone();
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "subscription {subscription}: {log}"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_server_killed_between_the_event_and_its_delivery_delivers_after_restart_once() {
    let app = spawn_app_with(test_settings(), 2).await;
    let (pump, _) = pump_below(&app).await;
    // The receiver takes the first request and never answers it: the server dies meanwhile.
    let receiver = Receiver::start(SECRET, vec![Answer::Hold]).await;
    subscribe(
        &app,
        json!({"name": "crash", "channel": "webhook", "target": receiver.url,
               "secret": SECRET}),
    )
    .await;
    // From here on the `pumpwatch` processes do the work: this process's workers stop.
    app.state
        .shutting_down
        .store(true, std::sync::atomic::Ordering::SeqCst);
    app.state.job_queued.notify_waiters();
    tokio::time::sleep(Duration::from_millis(700)).await;

    let statics = app.dir.path().join("static");
    let flags = [
        "--job-lease",
        "1",
        "--delivery-retry-base-ms",
        "50",
        "--workers",
        "1",
    ];
    let mut first = Server::start_url(&app.db_url, &statics, &flags, &[]).await;
    let (_, admin) = first.admin().await;
    let form = reqwest::multipart::Form::new()
        .text("serial", SERIAL)
        .text("tested_at", "2026-09-01T08:00:00Z")
        .part(
            "file",
            reqwest::multipart::Part::bytes(rig_log(2.0, 42)).file_name("second.csv"),
        );
    let uploaded =
        process::expect_json(admin.post(first.url("/api/tests")).multipart(form), 201).await;
    let job = uploaded["job_id"].as_i64().unwrap();
    process::wait_for_job(&admin, &first.address, job, Duration::from_secs(120)).await;
    // The event is stored; its delivery is on the wire, unanswered: kill the server now.
    let held = receiver.wait_for(1, Duration::from_secs(30)).await;
    first.kill();
    assert_eq!(app.count("events").await, 1);
    let (state,): (String,) = app
        .one("SELECT state FROM deliveries ORDER BY id LIMIT 1")
        .await;
    assert_eq!(
        state, "pending",
        "not recorded as delivered before the kill"
    );

    // After the restart it goes out again under the same key, and is delivered.
    let mut second = Server::start_url(&app.db_url, &statics, &flags, &[]).await;
    let got = receiver.wait_for(2, Duration::from_secs(30)).await;
    let (_, admin) = second.admin().await;
    let start = std::time::Instant::now();
    let delivery = loop {
        let log = process::get_json(&admin, &second.url("/api/events")).await;
        assert_eq!(log.as_array().unwrap().len(), 1, "one event: {log}");
        let (state,): (String,) = app.one("SELECT state FROM deliveries").await;
        if state == "delivered" {
            break state;
        }
        assert!(start.elapsed() < Duration::from_secs(30), "still {state}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    assert_eq!(delivery, "delivered");
    assert!(got.iter().all(|r| r.verified));
    assert_eq!(got[1].key, held[0].key, "the same idempotency key");
    assert_eq!(got[1].body, held[0].body);
    let keys: std::collections::BTreeSet<_> = got.iter().map(|r| r.key.clone()).collect();
    assert_eq!(keys.len(), 1, "exactly once by idempotency key");
    assert_eq!(app.count("deliveries").await, 1);
    assert!(
        got[0].json()["events"][0]["pump_url"]
            .as_str()
            .unwrap()
            .ends_with(&format!("/pumps/{pump}"))
    );
    // Nothing more is sent.
    tokio::time::sleep(Duration::from_millis(300)).await;
    assert_eq!(receiver.received().len(), 2);
    second.terminate(Duration::from_secs(30)).await;
}

#[tokio::test]
async fn subscriptions_refuse_what_cannot_be_delivered_and_belong_to_their_maker() {
    let app = crate::helpers::spawn_app().await;
    // The OpenAPI document describes the webhook: its body and the headers that sign it.
    let doc = app.get_json("/api/openapi.json").await;
    let hook = &doc["webhooks"]["alert"]["post"];
    assert_eq!(
        hook["requestBody"]["content"]["application/json"]["schema"]["$ref"],
        "#/components/schemas/WebhookBody"
    );
    let headers: Vec<&str> = hook["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        headers,
        [
            "X-PumpWatch-Delivery",
            "X-PumpWatch-Timestamp",
            "X-PumpWatch-Signature"
        ]
    );
    let body = &doc["components"]["schemas"]["WebhookBody"]["properties"];
    for member in [
        "delivery",
        "kind",
        "subscription_id",
        "created_at",
        "events",
    ] {
        assert!(body.get(member).is_some(), "WebhookBody.{member}: {body}");
    }
    let refused = |body: Value, field: &'static str| {
        let app = &app;
        async move {
            let response = app
                .client
                .post(app.url("/api/subscriptions"))
                .json(&body)
                .send()
                .await
                .unwrap();
            let problem = crate::helpers::problem(response, 422).await;
            assert_eq!(problem["field"], field, "{body}: {problem}");
        }
    };
    let hook = |target: &str| json!({"name": "h", "channel": "webhook", "target": target, "secret": SECRET});
    refused(
        json!({"name": "h", "channel": "webhook", "target": "http://127.0.0.1:9/x"}),
        "secret",
    )
    .await;
    refused(hook("ftp://cmms.example/hook"), "target").await;
    refused(hook("not a url"), "target").await;
    refused(
        json!({"name": "m", "channel": "email", "target": "planner@plant.example", "secret": SECRET}),
        "secret",
    )
    .await;
    refused(
        json!({"name": "m", "channel": "email", "target": "no address"}),
        "target",
    )
    .await;
    refused(
        json!({"name": "k", "channel": "email", "target": "a@b.example", "kinds": []}),
        "kinds",
    )
    .await;
    refused(
        json!({"name": "t", "channel": "email", "target": "a@b.example", "pump_type_id": 999}),
        "pump_type_id",
    )
    .await;

    // A manager's subscription: another manager may neither pause nor delete it; an admin may.
    let manager = app.user(pumpwatch_server::domain::Role::Manager).await;
    let created = manager
        .client
        .post(app.url("/api/subscriptions"))
        .json(
            &json!({"name": "mine", "channel": "webhook", "target": "http://127.0.0.1:9/x",
                      "secret": SECRET}),
        )
        .send()
        .await
        .unwrap();
    assert_eq!(created.status().as_u16(), 201);
    let id = created.json::<Value>().await.unwrap()["id"]
        .as_i64()
        .unwrap();
    let other = app.user(pumpwatch_server::domain::Role::Engineer).await;
    let denied = other
        .client
        .delete(app.url(&format!("/api/subscriptions/{id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(denied.status().as_u16(), 403);
    // Paused, its test message is not sent but marked failed.
    let paused = manager
        .client
        .post(app.url(&format!("/api/subscriptions/{id}/pause")))
        .json(&json!({"paused": true}))
        .send()
        .await
        .unwrap();
    assert_eq!(paused.json::<Value>().await.unwrap()["paused"], true);
    let sent: Value = manager
        .client
        .post(app.url(&format!("/api/subscriptions/{id}/test")))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    app.wait_for_job(sent["job_id"].as_i64().unwrap()).await;
    let log = app
        .get_json(&format!("/api/subscriptions/{id}/deliveries"))
        .await;
    assert_eq!(log[0]["state"], "failed", "{log}");
    assert_eq!(log[0]["attempts"], 0, "{log}");
    assert_eq!(log[0]["error"], "the subscription is paused");
    let deleted = app
        .client
        .delete(app.url(&format!("/api/subscriptions/{id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(deleted.status().as_u16(), 204);
    assert_eq!(app.count("subscriptions").await, 0);
    assert_eq!(app.count("deliveries").await, 0, "its log goes with it");
}
