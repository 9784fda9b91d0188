//! Every rejection: a broken log (located, nothing stored), a duplicate upload, a wrong role, a
//! revoked token, an oversize upload, a bad mapping, an unknown serial, the login limit, CSRF,
//! the per-user job bound and the request timeout — each a problem+json with its status.

use std::time::Duration;

use pumpwatch_server::{domain::Role, state::Settings};
use serde_json::{Value, json};

use crate::helpers::{
    TestApp, bearer_client, leakage_table, problem, rig_log, spawn_app, spawn_app_with,
    test_settings,
};

/// What the store holds of uploads and jobs: (step_tests, blobs, jobs).
async fn stored(app: &TestApp) -> (i64, i64, i64) {
    (
        app.count("step_tests").await,
        app.count("blobs").await,
        app.count("jobs").await,
    )
}

/// A type (no estimator) and one pump `serial`.
async fn pump(app: &TestApp, serial: &str) -> i64 {
    let type_id = app.pump_type(&format!("type of {serial}")).await;
    app.pump(serial, type_id, "Plant West").await
}

/// `bytes` with the field at 1-based `line`, `column` replaced by `value`.
fn with_cell(bytes: &[u8], line: usize, column: usize, value: &str) -> Vec<u8> {
    let text = std::str::from_utf8(bytes).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let mut fields: Vec<&str> = lines[line - 1].split(',').collect();
    fields[column - 1] = value;
    lines[line - 1] = fields.join(",");
    let mut out = lines.join("\n");
    out.push('\n');
    out.into_bytes()
}

#[tokio::test]
async fn a_broken_log_is_rejected_with_its_location_and_nothing_is_stored() {
    let app = spawn_app().await;
    let technician = app.user(Role::Technician).await;
    pump(&app, "BROKEN-1").await;
    let good = rig_log(1.0, 5);
    let header = std::str::from_utf8(&good).unwrap().lines().nth(3).unwrap();
    assert_eq!(header, "Time [s],Ps [psi],Pcp [psi],Swash angle [deg]");
    let broken = with_cell(&good, 12, 3, "41x.5");
    let before = stored(&app).await;

    let response = app
        .upload(
            &technician.client,
            "BROKEN-1",
            "broken.csv",
            broken.clone(),
            &[],
        )
        .await;
    let body = problem(response, 422).await;
    assert_eq!(body["title"], "The log could not be read");
    assert_eq!(body["line"], 12, "{body}");
    assert_eq!(body["column"], 3, "{body}");
    assert_eq!(body["column_name"], "Pcp [psi]", "{body}");
    let detail = body["detail"].as_str().unwrap();
    assert!(detail.contains("41x.5"), "{detail}");
    assert_eq!(stored(&app).await, before, "nothing stored");

    // Inspecting it says the same, and stores nothing either.
    let response = app
        .inspect(&technician.client, "broken.csv", broken, &[])
        .await;
    let body = problem(response, 422).await;
    assert_eq!(
        (body["line"].clone(), body["column"].clone()),
        (json!(12), json!(3))
    );
    assert_eq!(stored(&app).await, before);

    // Inspecting the intact log: the preview has at most `points` buckets per channel (the
    // dashboard asks for fewer than the default), and nothing is stored.
    let response = app
        .inspect(
            &technician.client,
            "good.csv",
            good.clone(),
            &[("points", "120")],
        )
        .await;
    assert_eq!(response.status().as_u16(), 200);
    let inspection: Value = response.json().await.unwrap();
    let preview = inspection["preview"].as_array().unwrap();
    assert!(!preview.is_empty(), "{inspection}");
    for channel in preview {
        let buckets = channel["buckets"]["t_s"].as_array().unwrap().len();
        assert!((2..=120).contains(&buckets), "{buckets} buckets");
    }
    assert_eq!(stored(&app).await, before);

    // The intact log goes in.
    let response = app
        .upload(&technician.client, "BROKEN-1", "good.csv", good, &[])
        .await;
    assert_eq!(response.status().as_u16(), 201);
    let after = stored(&app).await;
    assert_eq!((after.0, after.1), (before.0 + 1, before.1 + 1));
    assert_eq!(after.2, before.2, "no estimator active: no assessment job");
}

#[tokio::test]
async fn a_labview_measurement_file_is_inspected_as_one() {
    let app = spawn_app().await;
    let technician = app.user(Role::Technician).await;
    let lvm: &[u8] = include_bytes!("../../../core/fuzz-corpus/log_reader/ok_labview_rig.lvm");
    let response = app
        .inspect(&technician.client, "bench.lvm", lvm.to_vec(), &[])
        .await;
    assert_eq!(response.status().as_u16(), 200);
    let inspection: Value = response.json().await.unwrap();
    assert_eq!(inspection["log"]["format"], "labview-lvm", "{inspection}");
    assert_eq!(inspection["log"]["samples"], 1500);
    assert_eq!(inspection["log"]["sample_rate_hz"], 10000.0);
    let headers: Vec<&str> = inspection["log"]["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["header"].as_str().unwrap())
        .collect();
    assert_eq!(
        headers,
        [
            "Pump pressure",
            "Control piston pressure",
            "Swashplate angle"
        ]
    );
}

#[tokio::test]
async fn a_file_of_two_sessions_is_listed_then_uploaded_as_one_test_per_block() {
    let app = spawn_app().await;
    let technician = app.user(Role::Technician).await;
    pump(&app, "BLOCKS-1").await;
    // Two rig logs one after the other, each under its own header: two sessions.
    let mut bytes = rig_log(1.0, 3);
    bytes.extend_from_slice(b"\n");
    bytes.extend_from_slice(&rig_log(1.6, 4));

    // Inspecting shows the first and lists both.
    let response = app
        .inspect(&technician.client, "sessions.csv", bytes.clone(), &[])
        .await;
    assert_eq!(response.status().as_u16(), 200);
    let inspection: Value = response.json().await.unwrap();
    let blocks = inspection["log"]["blocks"].as_array().unwrap();
    assert_eq!(blocks.len(), 2, "{inspection}");
    assert_eq!(inspection["log"]["block"], 1);
    assert_eq!(blocks[1]["start"]["kind"], "lines");
    assert_eq!(inspection["log"]["samples"], blocks[0]["rows"]);
    assert!(
        blocks[1]["rows"].as_u64().unwrap() > 10_000,
        "{}",
        blocks[1]
    );

    // An upload must say which block: the problem lists them, nothing is stored.
    let before = stored(&app).await;
    let response = app
        .upload(
            &technician.client,
            "BLOCKS-1",
            "sessions.csv",
            bytes.clone(),
            &[],
        )
        .await;
    let body = problem(response, 422).await;
    assert_eq!(body["blocks"].as_array().map(Vec::len), Some(2), "{body}");
    assert!(
        body["detail"].as_str().unwrap().contains("block 2: lines"),
        "{body}"
    );
    assert_eq!(stored(&app).await, before);

    // One test per block, the bytes stored once; the same block again is the existing test.
    let mut ids = Vec::new();
    for block in ["1", "2"] {
        let options = format!(r#"{{"block": {block}}}"#);
        let response = app
            .upload(
                &technician.client,
                "BLOCKS-1",
                "sessions.csv",
                bytes.clone(),
                &[("read_options", options.as_str())],
            )
            .await;
        assert_eq!(response.status().as_u16(), 201, "block {block}");
        let uploaded: Value = response.json().await.unwrap();
        assert_eq!(
            uploaded["test"]["summary"]["block"],
            block.parse::<u64>().unwrap()
        );
        ids.push(uploaded["test"]["id"].as_i64().unwrap());
    }
    assert_ne!(ids[0], ids[1]);
    let after = stored(&app).await;
    assert_eq!((after.0, after.1), (before.0 + 2, before.1 + 1));
    let again = app
        .upload(
            &technician.client,
            "BLOCKS-1",
            "sessions.csv",
            bytes,
            &[("read_options", r#"{"block": 2}"#)],
        )
        .await;
    assert_eq!(again.status().as_u16(), 200);
    let again: Value = again.json().await.unwrap();
    assert_eq!(again["duplicate"], true);
    assert_eq!(again["test"]["id"].as_i64(), Some(ids[1]));
}

#[tokio::test]
async fn a_duplicate_upload_answers_the_existing_test() {
    let app = spawn_app().await;
    let technician = app.user(Role::Technician).await;
    pump(&app, "DUP-1").await;
    pump(&app, "DUP-2").await;
    let bytes = rig_log(1.1, 8);

    let first = app
        .upload(&technician.client, "DUP-1", "a.csv", bytes.clone(), &[])
        .await;
    assert_eq!(first.status().as_u16(), 201);
    let first: Value = first.json().await.unwrap();
    let before = stored(&app).await;

    // Same bytes, same pump, another name and date: the existing test, 200.
    let again = app
        .upload(
            &technician.client,
            "DUP-1",
            "renamed.csv",
            bytes.clone(),
            &[("tested_at", "2025-03-04")],
        )
        .await;
    assert_eq!(again.status().as_u16(), 200);
    let again: Value = again.json().await.unwrap();
    assert_eq!(again["duplicate"], true);
    assert_eq!(again["test"]["id"], first["test"]["id"]);
    assert_eq!(again["test"]["file_name"], "a.csv");
    assert!(again["job_id"].is_null());
    assert_eq!(stored(&app).await, before, "no new row");

    // The same bytes for another pump are another test, stored once.
    let other = app
        .upload(&technician.client, "DUP-2", "a.csv", bytes, &[])
        .await;
    assert_eq!(other.status().as_u16(), 201);
    let other: Value = other.json().await.unwrap();
    assert_ne!(other["test"]["id"], first["test"]["id"]);
    assert_eq!(other["duplicate"], false);
    let after = stored(&app).await;
    assert_eq!(after.0, before.0 + 1);
    assert_eq!(after.1, before.1, "content-addressed: the blob is shared");
}

#[tokio::test]
async fn a_wrong_role_is_403_and_a_revoked_or_disabled_credential_401() {
    let app = spawn_app().await;
    let technician = app.user(Role::Technician).await;
    let manager = app.user(Role::Manager).await;
    let engineer = app.user(Role::Engineer).await;
    pump(&app, "ROLE-1").await;

    let response = app
        .upload(&manager.client, "ROLE-1", "a.csv", rig_log(1.0, 1), &[])
        .await;
    let body = problem(response, 403).await;
    assert_eq!(body["title"], "Forbidden");
    assert!(
        body["detail"]
            .as_str()
            .unwrap()
            .contains("a manager may not upload tests"),
        "{body}"
    );
    assert_eq!(app.count("step_tests").await, 0);
    for (client, method, path, body) in [
        (
            &technician.client,
            "POST",
            "/api/pump-types",
            json!({"name": "x"}),
        ),
        (
            &technician.client,
            "POST",
            "/api/jobs",
            json!({"kind": "dataset"}),
        ),
        (&technician.client, "GET", "/api/fleet.csv", json!(null)),
        (&manager.client, "POST", "/api/pumps", json!({})),
        (&engineer.client, "GET", "/api/users", json!(null)),
        (&engineer.client, "POST", "/api/users", json!({})),
    ] {
        let request = match method {
            "GET" => client.get(app.url(path)),
            _ => client.post(app.url(path)).json(&body),
        };
        problem(request.send().await.unwrap(), 403).await;
    }
    assert_eq!(app.count("pump_types").await, 1);
    assert_eq!(app.count("jobs").await, 0);

    // Nobody signed in: 401, and a malformed Authorization header too.
    let body = problem(
        app.anon.get(app.url("/api/fleet")).send().await.unwrap(),
        401,
    )
    .await;
    assert_eq!(body["title"], "Unauthenticated");
    let response = app
        .anon
        .get(app.url("/api/fleet"))
        .header("authorization", "Basic YWRtaW46YWRtaW4=")
        .send()
        .await
        .unwrap();
    problem(response, 401).await;
    problem(
        bearer_client("pwt_0000")
            .get(app.url("/api/fleet"))
            .send()
            .await
            .unwrap(),
        401,
    )
    .await;

    // The scheme's name is case-insensitive.
    let response = app
        .anon
        .get(app.url("/api/auth/me"))
        .header("authorization", format!("bearer {}", technician.token))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 200);

    // A second token of the technician's, revoked: it stops at once; the first still works.
    let created = technician
        .client
        .post(app.url("/api/tokens"))
        .json(&json!({"name": "spare"}))
        .send()
        .await
        .unwrap();
    assert_eq!(created.status().as_u16(), 201);
    let created: Value = created.json().await.unwrap();
    let spare = bearer_client(created["token"].as_str().unwrap());
    assert_eq!(
        spare
            .get(app.url("/api/auth/me"))
            .send()
            .await
            .unwrap()
            .status()
            .as_u16(),
        200
    );
    let tokens: Value = technician
        .client
        .get(app.url("/api/tokens"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(tokens.as_array().unwrap().len(), 2, "{tokens}");
    assert!(
        tokens
            .as_array()
            .unwrap()
            .iter()
            .all(|t| t.get("token").is_none()),
        "tokens are shown only once: {tokens}"
    );
    let spare_id = created["id"].as_i64().unwrap();
    // Someone else's token cannot be revoked (it is not found among yours).
    let response = engineer
        .client
        .delete(app.url(&format!("/api/tokens/{spare_id}")))
        .send()
        .await
        .unwrap();
    problem(response, 404).await;
    let response = technician
        .client
        .delete(app.url(&format!("/api/tokens/{spare_id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 204);
    let body = problem(
        spare.get(app.url("/api/auth/me")).send().await.unwrap(),
        401,
    )
    .await;
    assert!(
        body["detail"].as_str().unwrap().contains("revoked"),
        "{body}"
    );
    let response = app
        .upload(&spare, "ROLE-1", "a.csv", rig_log(1.0, 1), &[])
        .await;
    problem(response, 401).await;
    assert_eq!(
        technician
            .client
            .get(app.url("/api/auth/me"))
            .send()
            .await
            .unwrap()
            .status()
            .as_u16(),
        200
    );
    let tokens: Value = technician
        .client
        .get(app.url("/api/tokens"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let revoked = tokens
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["id"] == spare_id)
        .unwrap();
    assert!(revoked["revoked_at"].is_string(), "{revoked}");
    assert!(
        tokens
            .as_array()
            .unwrap()
            .iter()
            .any(|t| t["last_used_at"].is_string()),
        "last use recorded: {tokens}"
    );

    // A disabled account: its tokens and sessions stop, its password no longer signs in.
    let session = app.session(&manager.username, &manager.password).await;
    let response = app
        .client
        .patch(app.url(&format!("/api/users/{}", manager.id)))
        .json(&json!({"disabled": true}))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 200);
    problem(
        manager
            .client
            .get(app.url("/api/fleet"))
            .send()
            .await
            .unwrap(),
        401,
    )
    .await;
    let response = app
        .anon
        .get(app.url("/api/fleet"))
        .header("cookie", &session.cookie)
        .send()
        .await
        .unwrap();
    problem(response, 401).await;
    problem(app.login(&manager.username, &manager.password).await, 401).await;
}

#[tokio::test]
async fn an_oversize_upload_is_413_and_stores_nothing() {
    let settings = Settings {
        max_upload_bytes: 64 * 1024,
        ..test_settings()
    };
    let app = spawn_app_with(settings, 1).await;
    pump(&app, "BIG-1").await;
    let bytes = rig_log(1.0, 2);
    assert!(bytes.len() > 64 * 1024, "{} bytes", bytes.len());
    let before = stored(&app).await;

    let body = problem(
        app.upload(&app.client, "BIG-1", "big.csv", bytes, &[])
            .await,
        413,
    )
    .await;
    assert_eq!(body["title"], "Payload too large");
    assert!(body["detail"].as_str().unwrap().contains("65536"), "{body}");
    assert_eq!(stored(&app).await, before);

    // A JSON body over the limit too.
    let huge = format!("{{\"points\": 300{}}}", " ".repeat(70 * 1024));
    problem(app.post_simulate_raw(&huge).await, 413).await;

    // Small uploads still go in.
    let response = app
        .client
        .post(app.url("/api/leakage-tests"))
        .multipart(
            reqwest::multipart::Form::new()
                .text("serial", "BIG-1")
                .part(
                    "file",
                    reqwest::multipart::Part::bytes(leakage_table(6e-12, 1e-5)).file_name("l.csv"),
                ),
        )
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 201);
}

#[tokio::test]
async fn bad_read_options_and_form_fields_are_422_naming_the_field() {
    let app = spawn_app().await;
    pump(&app, "MAP-1").await;
    let bytes = rig_log(1.0, 4);
    let before = stored(&app).await;

    for (options, field, mentions) in [
        (
            r#"[{"column": 1, "channel": "pressure"}]"#,
            "read_options[0].channel",
            "unknown variant",
        ),
        (
            r#"{"mapping": [{"column": 1, "channel": "ps", "unit": "furlongs"}]}"#,
            "read_options.mapping[0].unit",
            "",
        ),
        (
            r#"{"time_colum": "ignore"}"#,
            "read_options.time_colum",
            "unknown field",
        ),
        (
            r#"[{"column": 9, "channel": "ps"}]"#,
            "read_options",
            "column index 9",
        ),
        (
            r#"{"mapping": [{"column": "Pressure [bar]", "channel": "ps"}]}"#,
            "read_options",
            "no column named",
        ),
        ("not json", "read_options", ""),
    ] {
        let response = app
            .upload(
                &app.client,
                "MAP-1",
                "a.csv",
                bytes.clone(),
                &[("read_options", options)],
            )
            .await;
        let body = problem(response, 422).await;
        assert_eq!(body["field"], field, "{options}: {body}");
        let detail = body["detail"].as_str().unwrap();
        assert!(detail.contains(mentions), "{options}: {detail}");
    }
    for (name, value) in [
        ("sample_rate_hz", "fast"),
        ("speed_rpm", "-5"),
        ("oil_temperature_c", "900"),
        ("tested_at", "last Tuesday"),
        ("colour", "red"),
    ] {
        let response = app
            .upload(
                &app.client,
                "MAP-1",
                "a.csv",
                bytes.clone(),
                &[(name, value)],
            )
            .await;
        let body = problem(response, 422).await;
        assert_eq!(body["field"], name, "{body}");
    }
    assert_eq!(stored(&app).await, before, "nothing stored");
}

#[tokio::test]
async fn an_unknown_or_missing_serial_is_422() {
    let app = spawn_app().await;
    pump(&app, "KNOWN-1").await;
    let bytes = rig_log(1.0, 4);

    let body = problem(
        app.upload(&app.client, "NOPE-404", "a.csv", bytes.clone(), &[])
            .await,
        422,
    )
    .await;
    assert_eq!(body["field"], "serial");
    assert!(
        body["detail"].as_str().unwrap().contains("NOPE-404"),
        "{body}"
    );
    let body = problem(
        app.upload(&app.client, "", "a.csv", bytes.clone(), &[])
            .await,
        422,
    )
    .await;
    assert_eq!(body["field"], "serial");
    let body = problem(
        app.upload(
            &app.client,
            "KNOWN-1",
            "a.csv",
            bytes.clone(),
            &[("pump_id", "999999")],
        )
        .await,
        422,
    )
    .await;
    assert_eq!(body["field"], "pump_id", "{body}");
    // A serial and a pump id that name different pumps.
    let other = pump(&app, "KNOWN-2").await.to_string();
    let body = problem(
        app.upload(
            &app.client,
            "KNOWN-1",
            "a.csv",
            bytes.clone(),
            &[("pump_id", &other)],
        )
        .await,
        422,
    )
    .await;
    assert_eq!(body["field"], "serial", "{body}");
    assert!(
        body["detail"].as_str().unwrap().contains("KNOWN-2"),
        "{body}"
    );
    let body = problem(
        app.upload(&app.client, "KNOWN 1!", "a.csv", bytes, &[])
            .await,
        422,
    )
    .await;
    assert_eq!(body["field"], "serial", "{body}");

    // The form without its file.
    let response = app
        .client
        .post(app.url("/api/tests"))
        .multipart(reqwest::multipart::Form::new().text("serial", "KNOWN-1"))
        .send()
        .await
        .unwrap();
    assert_eq!(problem(response, 422).await["field"], "file");

    // A leakage test for an unknown pump.
    let response = app
        .client
        .post(app.url("/api/leakage-tests"))
        .multipart(
            reqwest::multipart::Form::new()
                .text("serial", "NOPE-404")
                .part(
                    "file",
                    reqwest::multipart::Part::bytes(leakage_table(6e-12, 1e-5)).file_name("l.csv"),
                ),
        )
        .send()
        .await
        .unwrap();
    assert_eq!(problem(response, 422).await["field"], "serial");
    assert_eq!(stored(&app).await.0, 0);
    assert_eq!(app.count("leakage_tests").await, 0);
}

#[tokio::test]
async fn logins_are_delayed_after_five_failures() {
    let app = spawn_app().await;
    let technician = app.user(Role::Technician).await;

    for i in 0..5 {
        let body = problem(app.login(&technician.username, "wrong password").await, 401).await;
        assert_eq!(body["detail"], "wrong username or password", "attempt {i}");
    }
    // Delayed: even the right password is refused for now, with when to try again.
    let response = app.login(&technician.username, &technician.password).await;
    let retry_after: u64 = response
        .headers()
        .get("retry-after")
        .expect("Retry-After")
        .to_str()
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(retry_after, 1, "the first delay is a second");
    let body = problem(response, 429).await;
    assert_eq!(body["title"], "Too many requests");
    // Only that account from that address: the address is not shut for everyone behind it.
    assert_eq!(
        app.login("admin", crate::helpers::ADMIN_PASSWORD)
            .await
            .status()
            .as_u16(),
        200
    );
    // And once the delay is over, the right password gets in.
    tokio::time::sleep(std::time::Duration::from_millis(1100)).await;
    assert_eq!(
        app.login(&technician.username, &technician.password)
            .await
            .status()
            .as_u16(),
        200
    );
    // Tokens are not sign-ins: they keep working.
    assert_eq!(
        technician
            .client
            .get(app.url("/api/auth/me"))
            .send()
            .await
            .unwrap()
            .status()
            .as_u16(),
        200
    );
}

#[tokio::test]
async fn cookie_sessions_need_proof_of_origin_to_change_anything() {
    let app = spawn_app().await;
    let engineer = app.user(Role::Engineer).await;
    let session = app.session(&engineer.username, &engineer.password).await;
    let tokens_before = app.count("api_tokens").await;
    let post = |headers: &[(&str, &str)]| {
        let mut request = app
            .anon
            .post(app.url("/api/tokens"))
            .header("cookie", &session.cookie)
            .json(&json!({"name": "from a page"}));
        for (k, v) in headers {
            request = request.header(*k, *v);
        }
        request.send()
    };

    let host = app.address.trim_start_matches("http://").to_owned();
    for headers in [
        vec![],
        vec![("x-csrf-token", "not the token")],
        vec![("sec-fetch-site", "cross-site")],
        vec![("origin", "http://evil.example")],
        vec![
            ("sec-fetch-site", "same-site"),
            ("origin", app.address.as_str()),
        ],
    ] {
        let body = problem(post(&headers).await.unwrap(), 403).await;
        assert!(
            body["detail"].as_str().unwrap().contains("X-CSRF-Token"),
            "{headers:?}: {body}"
        );
    }
    assert_eq!(app.count("api_tokens").await, tokens_before, "nothing made");
    let origin = format!("http://{host}");
    for headers in [
        vec![("x-csrf-token", session.csrf.as_str())],
        vec![("sec-fetch-site", "same-origin")],
        vec![("origin", origin.as_str())],
    ] {
        let response = post(&headers).await.unwrap();
        assert_eq!(response.status().as_u16(), 201, "{headers:?}");
    }
    assert_eq!(app.count("api_tokens").await, tokens_before + 3);
    // Reading needs no proof.
    let response = app
        .anon
        .get(app.url("/api/auth/me"))
        .header("cookie", &session.cookie)
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 200);
    // Signing out ends the session.
    let response = app
        .anon
        .post(app.url("/api/auth/logout"))
        .header("cookie", &session.cookie)
        .header("x-csrf-token", &session.csrf)
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 204);
    let cleared = response.headers()["set-cookie"].to_str().unwrap();
    assert!(cleared.contains("Max-Age=0"), "{cleared}");
    let response = app
        .anon
        .get(app.url("/api/auth/me"))
        .header("cookie", &session.cookie)
        .send()
        .await
        .unwrap();
    problem(response, 401).await;
}

#[tokio::test]
async fn a_users_job_queue_is_bounded() {
    let settings = Settings {
        max_jobs_per_user: 2,
        ..test_settings()
    };
    // No workers: queued jobs stay queued.
    let app = spawn_app_with(settings, 0).await;
    let engineer = app.user(Role::Engineer).await;
    let job = json!({"kind": "dataset", "samples": 20});
    let queue = |client: &reqwest::Client| client.post(app.url("/api/jobs")).json(&job).send();

    let mut ids = Vec::new();
    for _ in 0..2 {
        let response = queue(&engineer.client).await.unwrap();
        assert_eq!(response.status().as_u16(), 202);
        let body: Value = response.json().await.unwrap();
        assert_eq!(body["state"], "queued");
        ids.push(body["id"].as_i64().unwrap());
    }
    let response = queue(&engineer.client).await.unwrap();
    let retry_after = response
        .headers()
        .get("retry-after")
        .map(|v| v.to_str().unwrap().to_owned());
    let body = problem(response, 429).await;
    assert!(retry_after.is_some(), "Retry-After");
    assert!(
        body["detail"].as_str().unwrap().contains("2 unfinished"),
        "{body}"
    );
    assert_eq!(app.count("jobs").await, 2);

    // The bound is per user.
    assert_eq!(queue(&app.client).await.unwrap().status().as_u16(), 202);
    // A finished (here: cancelled) job frees a place.
    let response = engineer
        .client
        .post(app.url(&format!("/api/jobs/{}/cancel", ids[0])))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 202);
    let cancelled: Value = response.json().await.unwrap();
    assert_eq!(cancelled["state"], "cancelled", "a queued job ends at once");
    assert_eq!(
        queue(&engineer.client).await.unwrap().status().as_u16(),
        202
    );
    problem(queue(&engineer.client).await.unwrap(), 429).await;
}

#[tokio::test]
async fn a_request_past_the_timeout_is_503() {
    let settings = Settings {
        request_timeout: Duration::from_secs(1),
        ..test_settings()
    };
    let app = spawn_app_with(settings, 0).await;
    let stored_before = app.stored_simulations().await;
    // Every CPU permit taken (as by long model runs): a simulation waits for one past the limit.
    let permits = u32::try_from(app.state.cpu.available_permits()).unwrap();
    let busy = app.state.cpu.acquire_many(permits).await.unwrap();
    let started = std::time::Instant::now();
    let response = app.post_simulate(&json!({"points": 300})).await;
    let elapsed = started.elapsed();
    assert_eq!(response.status().as_u16(), 503);
    let body = problem(response, 503).await;
    assert_eq!(body["title"], "Request timed out");
    assert!(
        (Duration::from_millis(900)..Duration::from_secs(3)).contains(&elapsed),
        "answered when the time was up: {elapsed:?}"
    );
    // Requests that need no CPU permit are answered meanwhile.
    assert_eq!(app.get("/api/auth/me").await.status().as_u16(), 200);
    drop(busy);
    let response = app.post_simulate(&json!({"points": 300})).await;
    assert_eq!(response.status().as_u16(), 200);
    assert_eq!(
        app.stored_simulations().await,
        stored_before + 1,
        "the timed-out run recorded nothing"
    );
}

#[tokio::test]
async fn malformed_paths_queries_and_forms_are_problems_too() {
    let app = spawn_app().await;
    let pump_id = pump(&app, "SHAPE-1").await;

    for (path, field) in [
        ("/api/pumps/abc".to_owned(), "id"),
        ("/api/tests".to_owned(), "pump_id"),
        ("/api/jobs?colour=red".to_owned(), "colour"),
        (format!("/api/tests?pump_id={pump_id}&x=1"), "x"),
        ("/api/fleet?per_page=lots".to_owned(), "query"),
    ] {
        let body = problem(app.get(&path).await, 422).await;
        assert_eq!(body["field"], field, "{path}: {body}");
    }
    // Filters with values out of their set name themselves.
    for (path, field) in [
        ("/api/jobs?state=done", "state"),
        ("/api/jobs?kind=magic", "kind"),
        ("/api/jobs?limit=0", "limit"),
        ("/api/fleet?status=fine", "status"),
        ("/api/pumps?sort=colour", "sort"),
        ("/api/pumps?page=0", "page"),
    ] {
        let body = problem(app.get(path).await, 422).await;
        assert_eq!(body["field"], field, "{path}: {body}");
    }
    // An upload that is not a multipart form.
    for path in ["/api/tests", "/api/leakage-tests", "/api/logs/inspect"] {
        let response = app
            .client
            .post(app.url(path))
            .json(&json!({"serial": "SHAPE-1"}))
            .send()
            .await
            .unwrap();
        let body = problem(response, 415).await;
        assert!(
            body["detail"]
                .as_str()
                .unwrap()
                .contains("multipart/form-data"),
            "{body}"
        );
    }
    assert_eq!(app.count("step_tests").await, 0);
}

#[tokio::test]
async fn an_archived_pump_takes_no_tests_until_it_is_restored() {
    let app = spawn_app().await;
    let id = pump(&app, "OLD-1").await;
    app.post_json(&format!("/api/pumps/{id}/archive"), &json!({}), 200)
        .await;
    let fleet = app.get_json("/api/fleet").await;
    assert_eq!(fleet["total"], 0, "archived pumps leave the fleet");
    assert_eq!(
        app.get_json("/api/fleet?include_archived=true").await["total"],
        1
    );

    let body = problem(
        app.upload(&app.client, "OLD-1", "a.csv", rig_log(1.0, 6), &[])
            .await,
        422,
    )
    .await;
    assert_eq!(body["field"], "serial");
    assert!(
        body["detail"].as_str().unwrap().contains("archived"),
        "{body}"
    );
    let leakage = || {
        app.client
            .post(app.url("/api/leakage-tests"))
            .multipart(
                reqwest::multipart::Form::new()
                    .text("serial", "OLD-1")
                    .part(
                        "file",
                        reqwest::multipart::Part::bytes(leakage_table(6e-12, 1e-5))
                            .file_name("l.csv"),
                    ),
            )
            .send()
    };
    let body = problem(leakage().await.unwrap(), 422).await;
    assert!(
        body["detail"].as_str().unwrap().contains("archived"),
        "{body}"
    );
    assert_eq!(stored(&app).await.0, 0);
    assert_eq!(app.count("leakage_tests").await, 0);

    app.post_json(&format!("/api/pumps/{id}/restore"), &json!({}), 200)
        .await;
    assert_eq!(leakage().await.unwrap().status().as_u16(), 201);
    assert_eq!(app.get_json("/api/fleet").await["total"], 1);
}

/// Text with U+0000 (which PostgreSQL's text cannot hold) is a 422 naming the field on both
/// stores, in a JSON body, a query string and an upload's form, and nothing changes; an empty
/// `snapshot=` or `cursor=`, as a form sends it, is no snapshot and no cursor.
#[tokio::test]
async fn nul_in_text_is_refused_naming_the_field_and_empty_paging_tokens_are_absent() {
    let app = spawn_app().await;
    let pump_id = pump(&app, "NUL-1").await;
    let before = app.get_json(&format!("/api/pumps/{pump_id}")).await;

    let response = app
        .client
        .patch(app.url(&format!("/api/pumps/{pump_id}")))
        .json(&json!({"site": "Plant\u{0}East"}))
        .send()
        .await
        .unwrap();
    let body = problem(response, 422).await;
    assert_eq!(body["field"], "site", "{body}");
    assert!(
        body["detail"].as_str().unwrap().contains("U+0000"),
        "{body}"
    );
    assert_eq!(app.get_json(&format!("/api/pumps/{pump_id}")).await, before);

    let response = app
        .client
        .post(app.url("/api/tokens"))
        .json(&json!({"name": "bench\u{0}"}))
        .send()
        .await
        .unwrap();
    assert_eq!(problem(response, 422).await["field"], "name");

    let body = problem(app.get("/api/events?site=Plant%00West").await, 422).await;
    assert_eq!(body["field"], "site", "{body}");

    let (before_tests, before_blobs, _) = stored(&app).await;
    let response = app
        .upload(
            &app.client,
            "NUL-1",
            "rig.csv",
            rig_log(1.0, 3),
            &[("operator", "after\u{0}service")],
        )
        .await;
    assert_eq!(problem(response, 422).await["field"], "operator");
    let (after_tests, after_blobs, _) = stored(&app).await;
    assert_eq!((after_tests, after_blobs), (before_tests, before_blobs));

    for path in [
        "/api/fleet?page=1&per_page=1&snapshot=&cursor=",
        "/api/fleet.csv?page=1&per_page=1&snapshot=&cursor=",
        "/api/fleet/summary?snapshot=",
    ] {
        let response = app.get(path).await;
        assert_eq!(
            response.status(),
            200,
            "{path}: {}",
            response.text().await.unwrap()
        );
    }
}
