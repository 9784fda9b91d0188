//! Alerts over TLS: a webhook to a real HTTPS receiver and an e-mail through a real STARTTLS SMTP
//! server, both with a certificate of a CA made for the test and trusted through the service's
//! extra roots (`--tls-ca-file`); implicit TLS (SMTPS); and what happens when the certificate is
//! not trusted or the server does not offer STARTTLS — nothing goes out in the clear, the
//! delivery is retried with an error that says why.

use std::time::Duration;

use pumpwatch_server::{
    alerts::{
        email::{self, SmtpSettings, SmtpTls},
        tls::ExtraRoots,
        webhook,
    },
    state::Settings,
};
use serde_json::{Value, json};

use crate::{
    alerts::{SECRET, SERIAL, pump_below, quick_alerts_tls, subscribe, wait_delivered},
    helpers::{rig_log, spawn_app_with, test_settings},
    sinks::{Receiver, SinkTls, SmtpSink, TestCa},
};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_status_change_goes_out_over_https_and_starttls_to_servers_of_a_configured_ca() {
    let ca = TestCa::new("PumpWatch test CA");
    let smtp = SmtpSink::start_with(SinkTls::StartTls(ca.acceptor())).await;
    let mut alerts = quick_alerts_tls(Some(&smtp), SmtpTls::Starttls);
    alerts.extra_roots = ExtraRoots::new(vec![ca.cert.clone()]);
    let settings = Settings {
        alerts,
        ..test_settings()
    };
    let app = spawn_app_with(settings, 2).await;
    let (pump, _) = pump_below(&app).await;

    let https = Receiver::start_tls(SECRET, vec![], &ca).await;
    assert!(https.url.starts_with("https://127.0.0.1:"), "{}", https.url);
    // A receiver whose certificate comes from a CA the service does not trust.
    let stranger = TestCa::new("someone else's CA");
    let untrusted = Receiver::start_tls(SECRET, vec![], &stranger).await;
    let kinds = json!(["status_changed"]);
    let https_id = subscribe(
        &app,
        json!({"name": "cmms over https", "channel": "webhook", "target": https.url,
               "secret": SECRET, "kinds": kinds}),
    )
    .await;
    let untrusted_id = subscribe(
        &app,
        json!({"name": "untrusted", "channel": "webhook", "target": untrusted.url,
               "secret": SECRET, "kinds": kinds}),
    )
    .await;
    let mail_id = subscribe(
        &app,
        json!({"name": "planner", "channel": "email", "target": "planner@plant.example",
               "kinds": kinds}),
    )
    .await;

    let uploaded = app
        .upload(
            &app.client,
            SERIAL,
            "second.csv",
            rig_log(2.0, 42),
            &[("tested_at", "2026-09-01T08:00:00Z")],
        )
        .await;
    assert_eq!(uploaded.status().as_u16(), 201);
    let job = uploaded.json::<Value>().await.unwrap()["job_id"]
        .as_i64()
        .unwrap();
    assert_eq!(app.wait_for_job(job).await["state"], "succeeded");
    let events = app.get_json(&format!("/api/events?pump_id={pump}")).await;
    assert_eq!(events.as_array().unwrap().len(), 1, "{events}");
    let event_id = events[0]["id"].as_i64().unwrap();

    // Over TLS, signed, once.
    let got = https.wait_for(1, Duration::from_secs(30)).await;
    assert!(got[0].verified, "the HMAC verifies over HTTPS");
    assert_eq!(
        got[0].key,
        format!("event-{event_id}-subscription-{https_id}")
    );
    assert_eq!(got[0].json()["events"][0]["new_state"], "warning");
    let delivered = wait_delivered(&app, https_id).await;
    assert_eq!(delivered["status_code"], 200);
    assert_eq!(delivered["attempts"], 1);

    // Through STARTTLS: the sink refuses mail before it, so a message there came encrypted.
    let mails = smtp.wait_for(1, Duration::from_secs(30)).await;
    assert_eq!(mails[0].0, vec!["<planner@plant.example>".to_owned()]);
    assert!(mails[0].1.contains(SERIAL), "{}", mails[0].1);
    assert!(mails[0].1.contains("status warning (was below)"));
    wait_delivered(&app, mail_id).await;
    assert_eq!(smtp.failed_handshakes(), 0);

    // The untrusted receiver: handshakes fail, nothing is received, the delivery stays pending
    // (retried: the certificate may be fixed) and its log says why.
    let start = std::time::Instant::now();
    let log = loop {
        let log = app
            .get_json(&format!("/api/subscriptions/{untrusted_id}/deliveries"))
            .await;
        if log[0]["attempts"].as_i64().unwrap_or(0) >= 2 {
            break log;
        }
        assert!(start.elapsed() < Duration::from_secs(30), "{log}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    assert_eq!(log[0]["state"], "pending", "{log}");
    let error = log[0]["error"].as_str().unwrap();
    assert!(
        error.contains("certificate") && error.contains("UnknownIssuer"),
        "{error}"
    );
    assert!(untrusted.received().is_empty());
    assert!(untrusted.failed_handshakes() >= 2);
}

/// The channels' own functions against sinks, without a service around them.
#[tokio::test]
async fn tls_is_checked_and_never_dropped_for_plain_text() {
    let ca = TestCa::new("PumpWatch test CA");
    let trusted = ExtraRoots::new(vec![ca.cert.clone()]);
    let timeout = Duration::from_secs(10);
    let smtp_to = |sink: &SmtpSink, tls| SmtpSettings {
        host: "127.0.0.1".into(),
        port: sink.port,
        tls,
        username: None,
        password: None,
        from: "PumpWatch <pumpwatch@localhost>".into(),
    };
    let send = |smtp: SmtpSettings, roots: ExtraRoots| async move {
        email::send(
            &smtp,
            &roots,
            "planner@plant.example",
            "key-1",
            "subject",
            "text\n".into(),
            timeout,
        )
        .await
    };

    // Implicit TLS (SMTPS): delivered.
    let smtps = SmtpSink::start_with(SinkTls::Implicit(ca.acceptor())).await;
    let sent = send(smtp_to(&smtps, SmtpTls::Tls), trusted.clone()).await;
    assert_eq!(sent, email::Outcome::Delivered { code: 250 });
    assert_eq!(smtps.messages().len(), 1);

    // The same server without its CA trusted: not sent, retried, saying why.
    let sent = send(smtp_to(&smtps, SmtpTls::Tls), ExtraRoots::default()).await;
    let email::Outcome::Retry { error, .. } = sent else {
        panic!("{sent:?}")
    };
    assert!(error.contains("UnknownIssuer"), "{error}");
    assert_eq!(smtps.messages().len(), 1);

    // STARTTLS required, and a server that does not offer it: nothing is sent in the clear.
    let plain = SmtpSink::start().await;
    let sent = send(smtp_to(&plain, SmtpTls::Starttls), trusted.clone()).await;
    assert!(
        !matches!(sent, email::Outcome::Delivered { .. }),
        "{sent:?}"
    );
    assert!(plain.messages().is_empty());
    // Plain SMTP, when asked for, still works.
    let sent = send(smtp_to(&plain, SmtpTls::None), trusted.clone()).await;
    assert_eq!(sent, email::Outcome::Delivered { code: 250 });

    // Webhooks: HTTPS to a trusted receiver, refused handshake with an untrusted one, and
    // plain HTTP, all with the one client.
    let client = webhook::client(&trusted);
    let https = Receiver::start_tls(SECRET, vec![], &ca).await;
    let posted = webhook::post(&client, &https.url, SECRET, "k", b"{}", timeout).await;
    assert_eq!(posted, webhook::Outcome::Delivered { status: 200 });
    assert!(https.received()[0].verified);
    let other = Receiver::start_tls(SECRET, vec![], &TestCa::new("another CA")).await;
    let posted = webhook::post(&client, &other.url, SECRET, "k", b"{}", timeout).await;
    assert!(
        matches!(&posted, webhook::Outcome::Retry { status: None, error } if error.contains("UnknownIssuer")),
        "{posted:?}"
    );
    assert!(other.received().is_empty());
    let http = Receiver::start(SECRET, vec![]).await;
    let posted = webhook::post(&client, &http.url, SECRET, "k", b"{}", timeout).await;
    assert_eq!(posted, webhook::Outcome::Delivered { status: 200 });

    // `--tls-ca-file`: a PEM file of certificates; anything else is said, with the file.
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("ca.pem");
    std::fs::write(&good, &ca.pem).unwrap();
    let roots = ExtraRoots::from_pem_file(&good).unwrap();
    assert_eq!(roots.certs.len(), 1);
    assert_eq!(roots.certs[0], ca.cert);
    let bad = dir.path().join("bad.pem");
    std::fs::write(&bad, "not a certificate\n").unwrap();
    let error = ExtraRoots::from_pem_file(&bad).unwrap_err();
    assert!(
        error.contains("bad.pem") && error.contains("no PEM certificate"),
        "{error}"
    );
    let error = ExtraRoots::from_pem_file(&dir.path().join("missing.pem")).unwrap_err();
    assert!(error.contains("missing.pem"), "{error}");
}
