//! `pumpwatch serve --demo` on a fresh database: the demo fleet it promises (`server/src/demo.rs`,
//! the `--demo` help) is there, seen through the API — twelve pumps at three sites with 5+
//! estimates over 6–18 months each, some past the warning level and one beyond the limit, rising
//! trends with a projected limit date, leakage tests on three pumps, a calibrated estimator
//! active on the pump type, and an account per role whose password the log shows once.

use std::{
    collections::{BTreeMap, BTreeSet},
    time::{Duration, Instant},
};

use chrono::{DateTime, Utc};
use serde_json::Value;

use crate::{
    helpers::ADMIN_PASSWORD,
    process::{Server, get_json},
};

/// A month, days (as the demo counts them).
const MONTH_DAYS: f64 = 30.44;
/// The debug build seeds the demo in 20–40 s on 2 cores.
const SEEDING_TIMEOUT: Duration = Duration::from_secs(180);

fn instant(text: &Value) -> DateTime<Utc> {
    DateTime::parse_from_rfc3339(text.as_str().expect("a time"))
        .unwrap_or_else(|e| panic!("{text}: {e}"))
        .with_timezone(&Utc)
}

/// The accounts of `demo accounts (shown once): technician / PASSWORD (technician), …`.
fn accounts(line: &str) -> BTreeMap<String, (String, String)> {
    let marker = "demo accounts (shown once): ";
    let list = &line[line.find(marker).expect("the accounts line") + marker.len()..];
    list.trim()
        .split(", ")
        .map(|entry| {
            let (name, rest) = entry.split_once(" / ").expect("name / password (role)");
            let (password, role) = rest.split_once(" (").expect("password (role)");
            (
                name.to_owned(),
                (password.to_owned(), role.trim_end_matches(')').to_owned()),
            )
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_demo_fleet_has_the_pumps_histories_statuses_and_trends_it_promises() {
    let dir = tempfile::tempdir().expect("temp dir");
    let started = Instant::now();
    let mut server = Server::start(&dir.path().join("pw.db"), dir.path(), &["--demo"], &[]).await;
    let ready = server
        .wait_for_line_unless(
            "the demo fleet is ready",
            "seeding the demo fleet failed",
            SEEDING_TIMEOUT,
        )
        .await;
    let seeded_in = started.elapsed();
    let now = Utc::now();

    // One account per role, their passwords in the log.
    let line = server
        .find_line("demo accounts (shown once)")
        .expect("the demo accounts in the log");
    let accounts = accounts(&line);
    assert_eq!(
        accounts.keys().map(String::as_str).collect::<Vec<_>>(),
        ["engineer", "manager", "technician"],
        "{line}"
    );
    for (name, (password, role)) in &accounts {
        assert_eq!(name, role, "{line}");
        let client = server.client_for(name, password).await;
        let me = get_json(&client, &server.url("/api/auth/me")).await;
        assert_eq!(me["user"]["role"], role.as_str(), "{me}");
    }
    let (_, admin) = server.admin().await;
    let manager = {
        let (password, _) = &accounts["manager"];
        server.client_for("manager", password).await
    };
    assert_ne!(ADMIN_PASSWORD, accounts["manager"].0);

    // Every job the demo queued succeeded, but the deliveries to its webhook that points at
    // nothing.
    let failed = get_json(&admin, &server.url("/api/jobs?state=failed&limit=500")).await;
    let failed: Vec<&Value> = failed
        .as_array()
        .unwrap()
        .iter()
        .filter(|j| j["kind"] != "deliver")
        .collect();
    assert!(failed.is_empty(), "failed demo jobs: {failed:?}");

    // The status changes are events, each sent to the manager's webhook, which failed.
    let events = get_json(&manager, &server.url("/api/events?limit=1000")).await;
    let changes: Vec<&Value> = events
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["kind"] == "status_changed")
        .collect();
    assert!(
        changes.iter().any(|e| e["new_state"] == "warning"),
        "{events}"
    );
    assert!(
        changes.iter().any(|e| e["new_state"] == "beyond"),
        "{events}"
    );
    let subscriptions = get_json(&manager, &server.url("/api/subscriptions")).await;
    let hook = &subscriptions[0];
    assert_eq!(hook["channel"], "webhook", "{subscriptions}");
    assert_eq!(
        hook["failed"].as_i64(),
        Some(changes.len() as i64),
        "{subscriptions}"
    );
    assert_eq!(hook["delivered"], 0);
    let log = get_json(
        &manager,
        &server.url(&format!("/api/subscriptions/{}/deliveries", hook["id"])),
    )
    .await;
    assert!(
        log.as_array()
            .unwrap()
            .iter()
            .all(|d| d["state"] == "failed" && d["status_code"] == 404 && d["attempts"] == 1),
        "{log}"
    );

    // The pump type, and its active estimator: trained, then calibrated on that type's rig.
    let types = get_json(&manager, &server.url("/api/pump-types")).await;
    let types = types.as_array().unwrap();
    assert_eq!(types.len(), 1, "{types:?}");
    let type_id = types[0]["id"].as_i64().unwrap();
    let estimator_id = types[0]["active_estimator_id"]
        .as_i64()
        .expect("an active estimator");
    let estimator = get_json(
        &manager,
        &server.url(&format!("/api/estimators/{estimator_id}")),
    )
    .await;
    assert_eq!(estimator["calibrated"], true, "{estimator}");
    assert!(estimator["log_calibration"].is_object(), "{estimator}");
    assert!(estimator["calibrated_from_id"].is_i64(), "{estimator}");
    assert_eq!(estimator["active_for"], serde_json::json!([type_id]));
    let calibrations = get_json(&manager, &server.url("/api/jobs?kind=calibrate")).await;
    let calibration = calibrations
        .as_array()
        .unwrap()
        .iter()
        .find(|j| j["result"]["estimator_id"] == estimator_id)
        .unwrap_or_else(|| panic!("no calibrate job made estimator {estimator_id}"));
    assert_eq!(calibration["state"], "succeeded");
    assert_eq!(
        calibration["request"]["pump_type_id"], type_id,
        "calibrated on the type's rig: {calibration}"
    );

    // Twelve pumps at three sites, every one assessed.
    let fleet = get_json(&manager, &server.url("/api/fleet")).await;
    let pumps = fleet["pumps"].as_array().unwrap();
    assert_eq!(pumps.len(), 12, "{fleet}");
    let sites: BTreeSet<&str> = pumps.iter().map(|p| p["site"].as_str().unwrap()).collect();
    assert_eq!(sites.len(), 3, "{sites:?}");
    assert_eq!(fleet["counts"]["by_site"].as_object().unwrap().len(), 3);
    assert_eq!(fleet["counts"]["all"]["no_data"], 0, "{}", fleet["counts"]);

    let mut statuses = BTreeMap::<String, Vec<String>>::new();
    let mut rising_with_date = Vec::new();
    let mut with_leakage_tests = Vec::new();
    let mut spans = Vec::new();
    for pump in pumps {
        let serial = pump["serial"].as_str().unwrap().to_owned();
        let id = pump["id"].as_i64().unwrap();
        let status = pump["status"].as_str().unwrap().to_owned();

        // The status is the latest estimate's flow against the pump's limits.
        let flow = pump["case_drain_ref_m3_s"].as_f64().expect("a latest flow");
        let warning = pump["limits"]["warning_m3_s"].as_f64().unwrap();
        let limit = pump["limits"]["limit_m3_s"].as_f64().unwrap();
        let expected = if flow >= limit {
            "beyond"
        } else if flow >= warning {
            "warning"
        } else {
            "below"
        };
        assert_eq!(
            status, expected,
            "{serial}: {flow} m³/s, limits {}",
            pump["limits"]
        );

        let history = get_json(&manager, &server.url(&format!("/api/pumps/{id}/history"))).await;
        let estimates = history["estimates"].as_array().unwrap();
        assert!(
            estimates.len() >= 5,
            "{serial}: {} estimates",
            estimates.len()
        );
        assert_eq!(pump["observations"], estimates.len(), "{serial}");
        for e in estimates {
            assert_eq!(e["estimator_id"], estimator_id, "{serial}: {e}");
            assert!(
                instant(&e["tested_at"]) <= now,
                "{serial}: a test in the future: {e}"
            );
        }
        let first = instant(&estimates[0]["tested_at"]);
        let last = instant(&estimates[estimates.len() - 1]["tested_at"]);
        let months = (last - first).num_seconds() as f64 / 86_400.0 / MONTH_DAYS;
        assert!(
            (6.0 - 1.0 / MONTH_DAYS..=18.0 + 1.0 / MONTH_DAYS).contains(&months),
            "{serial}: tests over {months:.2} months ({first} to {last})"
        );
        assert_eq!(
            pump["latest_test_id"],
            estimates[estimates.len() - 1]["test_id"]
        );
        spans.push(months);

        if pump["trend"]["direction"] == "rising" && !pump["projected_limit_at"].is_null() {
            // Never before the latest test: a trend line that passed the limit earlier makes
            // the pump due at its latest test (`fleet::PumpHealth::projected_limit_t_s`).
            assert!(instant(&pump["projected_limit_at"]) >= last, "{pump}");
            rising_with_date.push(serial.clone());
        }
        let leakage = history["leakage_tests"].as_array().unwrap();
        if !leakage.is_empty() {
            for l in leakage {
                assert!(l["r_squared"].as_f64().unwrap() > 0.99, "{serial}: {l}");
                assert!(l["case_drain_ref_m3_s"].as_f64().unwrap() > 0.0, "{l}");
            }
            with_leakage_tests.push(serial.clone());
        }
        statuses
            .entry(status)
            .or_default()
            .push(format!("{serial} {:.2} L/min", flow * 60_000.0));
    }
    let count = |s: &str| statuses.get(s).map_or(0, Vec::len);
    assert!(
        count("warning") + count("beyond") >= 2,
        "fewer than two pumps past the warning level: {statuses:?}"
    );
    assert!(
        count("beyond") >= 1,
        "no pump beyond the limit: {statuses:?}"
    );
    assert!(count("below") >= 1, "no healthy pump: {statuses:?}");
    assert!(
        !rising_with_date.is_empty(),
        "no rising trend with a projected limit date"
    );
    assert_eq!(with_leakage_tests.len(), 3, "{with_leakage_tests:?}");

    let limits = &pumps[0]["limits"];
    eprintln!(
        "demo: ready in {:.1} s (the server says {}); statuses (warning {:.2}, limit {:.2} L/min) {statuses:?}; \
         rising with a projected limit date: {rising_with_date:?}; histories over {:.1}–{:.1} \
         months; leakage tests on {with_leakage_tests:?}",
        seeded_in.as_secs_f64(),
        ready
            .split("the demo fleet is ready")
            .nth(1)
            .unwrap_or("")
            .trim()
            .trim_matches(['(', ')']),
        limits["warning_m3_s"].as_f64().unwrap() * 60_000.0,
        limits["limit_m3_s"].as_f64().unwrap() * 60_000.0,
        spans.iter().copied().fold(f64::INFINITY, f64::min),
        spans.iter().copied().fold(0.0, f64::max),
    );
}
