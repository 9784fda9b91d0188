//! The whole flow over HTTP: sign in (cookie and bearer token) → register a pump → upload a rig
//! log → the assessment job → the estimate in the pump's history and in the fleet with the right
//! status; what a test page reads; the CSV exports; a steady-state leakage test; and
//! re-assessment with another estimator.

use pumpwatch_server::{auth::secret::sha256_hex, domain::Role};
use serde_json::{Value, json};

use crate::helpers::{Session, TestApp, bearer_client, leakage_table, problem, rig_log, spawn_app};

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(f)
        .collect()
}

/// The status a case-drain flow has against `limits` (`{warning_m3_s, limit_m3_s}`).
fn expected_status(flow_m3_s: f64, limits: &Value) -> &'static str {
    if flow_m3_s < f(&limits["warning_m3_s"]) {
        "below"
    } else if flow_m3_s < f(&limits["limit_m3_s"]) {
        "warning"
    } else {
        "beyond"
    }
}

/// A request carrying `session`'s cookie, and its CSRF token when `csrf`.
fn with_session(
    request: reqwest::RequestBuilder,
    session: &Session,
    csrf: bool,
) -> reqwest::RequestBuilder {
    let request = request.header("cookie", &session.cookie);
    if csrf {
        request.header("x-csrf-token", &session.csrf)
    } else {
        request
    }
}

fn log_form(serial: &str, bytes: Vec<u8>, tested_at: &str) -> reqwest::multipart::Form {
    reqwest::multipart::Form::new()
        .text("serial", serial.to_owned())
        .text("tested_at", tested_at.to_owned())
        .text("operator", "J. Tech")
        .text("oil_temperature_c", "45")
        .part(
            "file",
            reqwest::multipart::Part::bytes(bytes).file_name("bench-7/run 1.csv"),
        )
}

async fn json_of(response: reqwest::Response, status: u16) -> Value {
    let got = response.status().as_u16();
    let text = response.text().await.unwrap();
    assert_eq!(got, status, "{text}");
    serde_json::from_str(&text).unwrap()
}

async fn get_as(app: &TestApp, client: &reqwest::Client, path: &str) -> reqwest::Response {
    client.get(app.url(path)).send().await.unwrap()
}

/// The pump `id` in `GET /api/fleet`.
async fn fleet_entry(app: &TestApp, id: i64) -> Value {
    let fleet = app.get_json("/api/fleet").await;
    fleet["pumps"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["id"] == id)
        .unwrap_or_else(|| panic!("pump {id} not in the fleet: {fleet}"))
        .clone()
}

#[tokio::test]
async fn log_in_register_upload_assess_and_find_the_estimate_in_history_and_fleet() {
    let app = spawn_app().await;
    let engineer = app.user(Role::Engineer).await;
    let technician = app.user(Role::Technician).await;
    let manager = app.user(Role::Manager).await;

    // The engineer sets up a pump type with a trained, active estimator (bearer token).
    let type_id = json_of(
        engineer
            .client
            .post(app.url("/api/pump-types"))
            .json(&json!({"name": "LS-45 flow test"}))
            .send()
            .await
            .unwrap(),
        201,
    )
    .await["id"]
        .as_i64()
        .unwrap();
    let estimator_id = app.trained_estimator(type_id).await;

    // The technician signs in with a password: a cookie session (HttpOnly, SameSite=Strict).
    let session = app
        .session(&technician.username, &technician.password)
        .await;
    assert_eq!(session.body["user"]["role"], "technician");
    assert_eq!(session.body["authenticated_by"], "session");
    let me = json_of(
        with_session(app.anon.get(app.url("/api/auth/me")), &session, false)
            .send()
            .await
            .unwrap(),
        200,
    )
    .await;
    assert_eq!(me["user"]["username"], technician.username.as_str());
    assert_eq!(me["authenticated_by"], "session");

    // Registers pumps through the session (state-changing: with the CSRF token): one with the
    // type's limits, one whose own limits put any estimate beyond, one below.
    let register = |serial: &'static str, limits: Option<Value>| {
        let mut body = json!({"serial": serial, "pump_type_id": type_id, "site": "Plant North",
                              "location": "press 4", "installed_on": "2024-05-01"});
        if let Some(l) = limits {
            body["limits"] = l;
        }
        with_session(app.anon.post(app.url("/api/pumps")), &session, true).json(&body)
    };
    let pump = json_of(register("FLOW-001", None).send().await.unwrap(), 201).await;
    let pump_id = pump["id"].as_i64().unwrap();
    assert_eq!(pump["status"], "no_data");
    assert_eq!(pump["limit_overridden"], false);
    let beyond_limits =
        json!({"reference_pressure_pa": 19.31e6, "warning_m3_s": 1e-9, "limit_m3_s": 2e-9});
    let below_limits =
        json!({"reference_pressure_pa": 19.31e6, "warning_m3_s": 0.5, "limit_m3_s": 1.0});
    let beyond_id = json_of(
        register("FLOW-002", Some(beyond_limits.clone()))
            .send()
            .await
            .unwrap(),
        201,
    )
    .await["id"]
        .as_i64()
        .unwrap();
    let below_id = json_of(
        register("FLOW-003", Some(below_limits.clone()))
            .send()
            .await
            .unwrap(),
        201,
    )
    .await["id"]
        .as_i64()
        .unwrap();

    // A bearer token for the bench computer, made through the session.
    let created = json_of(
        with_session(app.anon.post(app.url("/api/tokens")), &session, true)
            .json(&json!({"name": "bench 7"}))
            .send()
            .await
            .unwrap(),
        201,
    )
    .await;
    let token = created["token"].as_str().unwrap();
    assert!(token.starts_with("pwt_"), "{created}");
    let bench = bearer_client(token);
    let me = json_of(get_as(&app, &bench, "/api/auth/me").await, 200).await;
    assert_eq!(me["authenticated_by"], "token");
    assert_eq!(me["user"]["id"], technician.id);

    // Upload a rig log by session (multipart, CSRF token) and the same log for the other two
    // pumps by token.
    let bytes = rig_log(1.4, 11);
    let uploaded = json_of(
        with_session(app.anon.post(app.url("/api/tests")), &session, true)
            .multipart(log_form("FLOW-001", bytes.clone(), "2026-01-10T08:00:00Z"))
            .send()
            .await
            .unwrap(),
        201,
    )
    .await;
    assert_eq!(uploaded["duplicate"], false);
    let test = &uploaded["test"];
    let test_id = test["id"].as_i64().unwrap();
    assert_eq!(test["pump_id"], pump_id);
    assert_eq!(test["serial"], "FLOW-001");
    assert_eq!(
        test["file_name"], "run 1.csv",
        "only the last path component"
    );
    assert_eq!(test["sha256"], sha256_hex(&bytes).as_str());
    assert_eq!(test["size_bytes"], bytes.len());
    assert_eq!(test["tested_at"], "2026-01-10T08:00:00.000Z");
    assert_eq!(test["operator"], "J. Tech");
    assert_eq!(test["oil_temperature_c"], 45.0);
    assert_eq!(test["uploaded_by"], technician.id);
    assert!(test["assessment"].is_null(), "not assessed yet: {test}");
    let channels: Vec<&str> = test["summary"]["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["channel"].as_str().unwrap())
        .collect();
    for c in ["ps", "pcp", "phi"] {
        assert!(channels.contains(&c), "{c} in {channels:?}");
    }
    assert_eq!(f(&test["summary"]["sample_rate_hz"]), 2500.0);
    let mut jobs = vec![uploaded["job_id"].as_i64().expect("an assessment job")];
    for serial in ["FLOW-002", "FLOW-003"] {
        let response = app
            .upload(
                &bench,
                serial,
                "rig.csv",
                bytes.clone(),
                &[("tested_at", "2026-01-10")],
            )
            .await;
        jobs.push(json_of(response, 201).await["job_id"].as_i64().unwrap());
    }

    // The assessment jobs complete.
    let mut assessment_id = 0;
    for (i, job) in jobs.iter().enumerate() {
        let done = app.wait_for_job(*job).await;
        assert_eq!(done["state"], "succeeded", "{done}");
        assert_eq!(done["kind"], "assess");
        assert_eq!(f(&done["progress"]), 1.0);
        assert_eq!(done["created_by"], technician.id);
        assert!(done["error"].is_null(), "{done}");
        if i == 0 {
            assert_eq!(done["result"]["test_id"], test_id);
            assert_eq!(done["links"], json!([format!("/api/tests/{test_id}")]));
            assessment_id = done["result"]["assessment_id"].as_i64().unwrap();
        }
    }

    // The estimate is in the pump's history, with its interval.
    let history = json_of(
        get_as(
            &app,
            &technician.client,
            &format!("/api/pumps/{pump_id}/history"),
        )
        .await,
        200,
    )
    .await;
    let estimates = history["estimates"].as_array().unwrap();
    assert_eq!(estimates.len(), 1, "{history}");
    let e = &estimates[0];
    assert_eq!(e["test_id"], test_id);
    assert_eq!(e["assessment_id"], assessment_id);
    assert_eq!(e["estimator_id"], estimator_id);
    assert_eq!(e["oil_temperature_c"], 45.0);
    let factor = f(&e["leakage_factor"]);
    assert!(
        f(&e["leakage_lower"]) <= factor && factor <= f(&e["leakage_upper"]),
        "{e}"
    );
    // The rig's pump leaks 1.4 × nominal (near the warning level of the type's limits); even a
    // small estimator gets close.
    assert!((1.25..1.55).contains(&factor), "Y_rslope {factor}");
    let flow = f(&e["case_drain_ref_m3_s"]);
    assert!(
        f(&e["case_drain_ref_lower_m3_s"]) <= flow && flow <= f(&e["case_drain_ref_upper_m3_s"]),
        "{e}"
    );
    // 1.4 × nominal leakage at 19.31 MPa: some L/min.
    assert!((1e-5..1e-3).contains(&flow), "case drain {flow} m³/s");
    assert_eq!(history["pump"]["id"], pump_id);
    assert!(history["leakage_tests"].as_array().unwrap().is_empty());
    assert!(history["trend"].is_null(), "no trend from one test");

    // The test itself now shows its assessment.
    let shown = json_of(
        get_as(&app, &technician.client, &format!("/api/tests/{test_id}")).await,
        200,
    )
    .await;
    assert_eq!(shown["assessment"]["id"], assessment_id);
    assert_eq!(
        f(&shown["assessment"]["result"]["leakage_factor"]),
        factor,
        "{shown}"
    );
    let steps = shown["assessment"]["result"]["steps"].as_array().unwrap();
    assert!(!steps.is_empty(), "per-step estimates: {shown}");

    // And in the fleet, with the status its flow has against the type's limits.
    let limits = &history["pump"]["limits"];
    let status = expected_status(flow, limits);
    let entry = fleet_entry(&app, pump_id).await;
    assert_eq!(entry["status"], status, "{entry}");
    assert_eq!(entry["latest_test_id"], test_id);
    assert_eq!(entry["observations"], 1);
    assert!((f(&entry["case_drain_ref_m3_s"]) - flow).abs() <= 1e-12 * flow.max(1.0));
    assert_eq!(entry["leakage_factor"], e["leakage_factor"]);
    assert_eq!(entry["limit_overridden"], false);
    // The two with their own limits: certainly beyond, certainly below.
    let beyond = fleet_entry(&app, beyond_id).await;
    assert_eq!(beyond["status"], "beyond", "{beyond}");
    assert_eq!(beyond["limit_overridden"], true);
    assert_eq!(beyond["limits"], beyond_limits);
    assert!(beyond["projected_limit_at"].is_null(), "already beyond");
    assert_eq!(fleet_entry(&app, below_id).await["status"], "below");

    let fleet = app.get_json("/api/fleet").await;
    assert_eq!(fleet["total"], 3);
    let counts = &fleet["counts"]["all"];
    assert_eq!(counts["total"], 3);
    assert_eq!(counts["no_data"], 0);
    assert_eq!(
        counts["beyond"].as_i64().unwrap(),
        1 + i64::from(status == "beyond"),
        "{counts}"
    );
    assert_eq!(
        counts["below"].as_i64().unwrap(),
        1 + i64::from(status == "below"),
        "{counts}"
    );
    assert_eq!(fleet["counts"]["by_site"]["Plant North"]["total"], 3);
    assert_eq!(fleet["counts"]["by_type"]["LS-45 flow test"]["total"], 3);
    let only_beyond = app.get_json("/api/fleet?status=beyond").await;
    let ids: Vec<i64> = only_beyond["pumps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["id"].as_i64().unwrap())
        .collect();
    assert!(
        ids.contains(&beyond_id) && !ids.contains(&below_id),
        "{ids:?}"
    );
    assert_eq!(
        app.get_json("/api/pumps?q=flow-00&sort=serial&order=desc&per_page=2")
            .await["pumps"][0]["serial"],
        "FLOW-003"
    );

    // An engineer gives the first pump limits below its estimate: its status follows at once.
    let changed = json_of(
        engineer
            .client
            .patch(app.url(&format!("/api/pumps/{pump_id}")))
            .json(&json!({"limits": beyond_limits}))
            .send()
            .await
            .unwrap(),
        200,
    )
    .await;
    assert_eq!(changed["status"], "beyond", "{changed}");
    assert_eq!(fleet_entry(&app, pump_id).await["status"], "beyond");
    let back = json_of(
        engineer
            .client
            .patch(app.url(&format!("/api/pumps/{pump_id}")))
            .json(&json!({"limits": null}))
            .send()
            .await
            .unwrap(),
        200,
    )
    .await;
    assert_eq!(back["status"], status);
    assert_eq!(back["limit_overridden"], false);

    test_page_endpoints(&app, &technician.client, test_id, &bytes).await;
    csv_exports(&app, &manager.client, &technician.client, pump_id).await;
}

/// What a test page reads: channels decimated, spectra with markers, steps, the simulated
/// overlay, the original file.
async fn test_page_endpoints(app: &TestApp, client: &reqwest::Client, test_id: i64, bytes: &[u8]) {
    let base = format!("/api/tests/{test_id}");

    let channels = json_of(
        get_as(app, client, &format!("{base}/channels?points=200")).await,
        200,
    )
    .await;
    assert_eq!(channels["filtered"], false);
    let duration = f(&channels["duration_s"]);
    assert!(duration > 1.0, "{duration}");
    let series = channels["channels"].as_array().unwrap();
    assert!(series.len() >= 3, "{channels}");
    for c in series {
        let b = &c["buckets"];
        let (t, min, max) = (floats(&b["t_s"]), floats(&b["min"]), floats(&b["max"]));
        assert!(!t.is_empty() && t.len() <= 200, "{} buckets", t.len());
        assert!(t.len() >= 100, "a long log fills the buckets: {}", t.len());
        assert_eq!(min.len(), t.len());
        assert_eq!(max.len(), t.len());
        assert!(t.windows(2).all(|w| w[1] > w[0]), "bucket times increase");
        assert!(min.iter().zip(&max).all(|(lo, hi)| lo <= hi), "min ≤ max");
        if c["channel"] == "ps" {
            assert_eq!(c["unit"], "Pa");
            // SI: a pump pressure of some MPa, not psi.
            let top = max.iter().copied().fold(f64::MIN, f64::max);
            assert!((5e6..5e7).contains(&top), "Ps peak {top} Pa");
        }
    }
    let window = json_of(
        get_as(
            app,
            client,
            &format!("{base}/channels?from_s=0.5&to_s=1.0&points=50&filtered=true"),
        )
        .await,
        200,
    )
    .await;
    assert_eq!(window["filtered"], true);
    assert!(f(&window["cutoff_hz"]) > 0.0, "{}", window["cutoff_hz"]);
    for c in window["channels"].as_array().unwrap() {
        let t = floats(&c["buckets"]["t_s"]);
        assert!(t.len() <= 50 && !t.is_empty());
        assert!(
            t.iter().all(|t| (0.5 - 1e-9..1.0).contains(t)),
            "inside the span: {t:?}"
        );
    }
    let every = json_of(
        get_as(
            app,
            client,
            &format!("{base}/channels?from_s=0&to_s=0.01&full=true"),
        )
        .await,
        200,
    )
    .await;
    let b = &every["channels"][0]["buckets"];
    assert_eq!(
        floats(&b["t_s"]).len(),
        25,
        "0.01 s at 2.5 kHz, every sample"
    );
    assert_eq!(b["min"], b["max"]);
    for (query, field) in [
        ("points=1", "points"),
        ("points=20001", "points"),
        ("from_s=2&to_s=1", "to_s"),
    ] {
        let body = problem(
            get_as(app, client, &format!("{base}/channels?{query}")).await,
            422,
        )
        .await;
        assert_eq!(body["field"], field, "{query}: {body}");
    }

    let spectra = json_of(get_as(app, client, &format!("{base}/spectra")).await, 200).await;
    let markers = &spectra["markers"];
    let (shaft, piston) = (f(&markers["shaft_hz"]), f(&markers["piston_hz"]));
    assert!(shaft > 5.0 && piston > shaft, "{markers}");
    assert!(f(&markers["cutoff_hz"]) > 0.0, "{markers}");
    let s = spectra["spectra"].as_array().unwrap();
    assert!(!s.is_empty(), "{spectra}");
    assert!(s.iter().any(|c| c["channel"] == "ps"));

    let steps = json_of(get_as(app, client, &format!("{base}/steps")).await, 200).await;
    let found = steps["steps"].as_array().unwrap();
    assert!(
        found.len() >= 2,
        "the rig made two rising steps: {}",
        found.len()
    );
    assert!(
        found.iter().any(|s| s["rejection"].is_null()),
        "a usable step"
    );
    for s in found {
        assert!(f(&s["window_end_s"]) > f(&s["window_start_s"]), "{s}");
    }
    let grid_len = steps["grid_t_s"].as_array().unwrap().len();
    assert!(grid_len > 10, "{grid_len}");
    assert!(!steps["windows"].as_array().unwrap().is_empty());

    let sim = json_of(get_as(app, client, &format!("{base}/simulated")).await, 200).await;
    let n = sim["grid_t_s"].as_array().unwrap().len();
    assert_eq!(n, grid_len, "the estimator's grid");
    for key in ["ps_pa", "pcp_pa", "phi_rad"] {
        let v = floats(&sim[key]);
        assert_eq!(v.len(), n, "{key}");
        assert!(v.iter().all(|x| x.is_finite()), "{key}");
    }
    assert_eq!(
        sim["measured"]["sample"]["ps_pa"].as_array().unwrap().len(),
        n
    );
    assert!(f(&sim["leakage_factor"]) > 0.0);
    let step = sim["step"].as_i64().unwrap();
    let other = json_of(
        get_as(app, client, &format!("{base}/simulated?step={step}")).await,
        200,
    )
    .await;
    assert_eq!(other["ps_pa"], sim["ps_pa"]);
    let body = problem(
        get_as(app, client, &format!("{base}/simulated?step=99")).await,
        422,
    )
    .await;
    assert_eq!(body["field"], "step");

    let file = get_as(app, client, &format!("{base}/file")).await;
    assert_eq!(file.status().as_u16(), 200);
    assert_eq!(
        file.headers()["content-type"].to_str().unwrap(),
        "application/octet-stream"
    );
    let disposition = file.headers()["content-disposition"]
        .to_str()
        .unwrap()
        .to_owned();
    assert!(disposition.contains("attachment"), "{disposition}");
    let got = file.bytes().await.unwrap();
    assert_eq!(&got[..], bytes, "the exact bytes uploaded");
    let stored = json_of(get_as(app, client, &base).await, 200).await;
    assert_eq!(stored["sha256"], sha256_hex(&got).as_str());

    // Missing things are problem 404s naming them.
    let body = problem(get_as(app, client, "/api/tests/999999/steps").await, 404).await;
    assert!(
        body["detail"].as_str().unwrap().contains("test 999999"),
        "{body}"
    );
}

/// The CSV exports: managers may, technicians may not; units in every header that has one.
async fn csv_exports(
    app: &TestApp,
    manager: &reqwest::Client,
    technician: &reqwest::Client,
    pump_id: i64,
) {
    for path in [
        "/api/fleet.csv".to_owned(),
        format!("/api/pumps/{pump_id}/history.csv"),
    ] {
        let response = get_as(app, manager, &path).await;
        assert_eq!(response.status().as_u16(), 200, "{path}");
        let content_type = response.headers()["content-type"]
            .to_str()
            .unwrap()
            .to_owned();
        assert!(content_type.starts_with("text/csv"), "{content_type}");
        let disposition = response.headers()["content-disposition"]
            .to_str()
            .unwrap()
            .to_owned();
        assert!(disposition.contains(".csv"), "{disposition}");
        let text = response.text().await.unwrap();
        let mut lines = text.lines();
        let header = lines.next().unwrap();
        assert!(header.contains("[L/min]"), "{path}: {header}");
        assert!(header.contains("[MPa]"), "{path}: {header}");
        assert!(header.contains("[-]"), "{path}: {header}");
        let columns = header.split(',').count();
        let rows: Vec<&str> = lines.collect();
        assert!(!rows.is_empty(), "{path}: {text}");
        for row in &rows {
            assert_eq!(row.split(',').count(), columns, "{path}: {row}");
        }
        if path == "/api/fleet.csv" {
            assert_eq!(rows.len(), 3, "{text}");
            assert!(
                rows.iter()
                    .any(|r| r.starts_with("FLOW-002,") && r.contains(",beyond,"))
            );
        } else {
            assert_eq!(rows.len(), 1, "{text}");
            assert!(rows[0].contains(",estimate,"), "{text}");
        }
        problem(get_as(app, technician, &path).await, 403).await;
    }
}

#[tokio::test]
async fn a_leakage_test_is_fitted_and_shows_in_the_history() {
    let app = spawn_app().await;
    let technician = app.user(Role::Technician).await;
    let type_id = app.pump_type("LS-45 leakage").await;
    let pump_id = app.pump("LEAK-001", type_id, "Plant South").await;

    let (r_slope, y_int) = (6.0e-12, 1.0e-5);
    let bytes = leakage_table(r_slope, y_int);
    let send = |bytes: Vec<u8>| {
        let form = reqwest::multipart::Form::new()
            .text("serial", "LEAK-001")
            .text("tested_at", "2026-02-01T10:00:00Z")
            .text("oil_temperature_c", "50")
            .part(
                "file",
                reqwest::multipart::Part::bytes(bytes).file_name("leakage.csv"),
            );
        technician
            .client
            .post(app.url("/api/leakage-tests"))
            .multipart(form)
            .send()
    };
    let created = json_of(send(bytes.clone()).await.unwrap(), 201).await;
    let id = created["id"].as_i64().unwrap();
    assert_eq!(created["pump_id"], pump_id);
    assert_eq!(created["duplicate"], false);
    assert_eq!(created["sha256"], sha256_hex(&bytes).as_str());
    let fit = &created["fit"];
    assert!(
        (f(&fit["r_slope_m3_s_pa"]) / r_slope - 1.0).abs() < 1e-4,
        "{fit}"
    );
    assert!((f(&fit["y_int_m3_s"]) - y_int).abs() < 1e-8, "{fit}");
    assert!(f(&fit["r_squared"]) > 0.999_999, "{fit}");
    assert_eq!(fit["levels"].as_array().unwrap().len(), 6, "{fit}");
    let reference = 19.31e6;
    let at_reference = r_slope * reference + y_int;
    assert!(
        (f(&created["case_drain_ref_m3_s"]) / at_reference - 1.0).abs() < 1e-3,
        "{created}"
    );

    // The same file again: the existing test, not a second one.
    let again = json_of(send(bytes.clone()).await.unwrap(), 200).await;
    assert_eq!(again["id"], id);
    assert_eq!(again["duplicate"], true);
    assert_eq!(app.count("leakage_tests").await, 1);

    let history = app.get_json(&format!("/api/pumps/{pump_id}/history")).await;
    let measured = history["leakage_tests"].as_array().unwrap();
    assert_eq!(measured.len(), 1, "{history}");
    assert_eq!(measured[0]["leakage_test_id"], id);
    assert_eq!(measured[0]["tested_at"], "2026-02-01T10:00:00.000Z");
    assert_eq!(measured[0]["oil_temperature_c"], 50.0);
    assert!((f(&measured[0]["r_slope_m3_s_pa"]) / r_slope - 1.0).abs() < 1e-4);
    assert!((f(&measured[0]["case_drain_ref_m3_s"]) / at_reference - 1.0).abs() < 1e-3);
    assert!(history["estimates"].as_array().unwrap().is_empty());

    let shown = app.get_json(&format!("/api/leakage-tests/{id}")).await;
    assert_eq!(shown["fit"], created["fit"]);
    let file = app.get(&format!("/api/leakage-tests/{id}/file")).await;
    assert_eq!(file.status().as_u16(), 200);
    assert_eq!(&file.bytes().await.unwrap()[..], &bytes[..]);

    let csv = app
        .get(&format!("/api/pumps/{pump_id}/history.csv"))
        .await
        .text()
        .await
        .unwrap();
    let row = csv.lines().nth(1).unwrap_or_default();
    assert!(row.contains("measured leakage test"), "{csv}");
    // R_slope in L/min per MPa: 6e-12 m³/(s·Pa) = 0.36.
    assert!(row.contains(",0.36"), "{csv}");

    // A table the fit cannot use is a 422 naming the file, and nothing is stored.
    let flat = b"Pump pressure [bar],Case drain flow [L/min]\n100,1.0\n".to_vec();
    let body = problem(send(flat).await.unwrap(), 422).await;
    assert!(body["detail"].is_string(), "{body}");
    assert_eq!(app.count("leakage_tests").await, 1);
}

#[tokio::test]
async fn lists_and_reassessment_after_activating_an_estimator_keep_the_old_assessments() {
    let app = spawn_app().await;
    let engineer = app.user(Role::Engineer).await;
    let type_id = app.pump_type("LS-45 reassess").await;
    let first = app.trained_estimator(type_id).await;
    app.pump("RE-001", type_id, "Plant East").await;
    let uploaded = json_of(
        app.upload(&app.client, "RE-001", "a.csv", rig_log(0.9, 3), &[])
            .await,
        201,
    )
    .await;
    let test_id = uploaded["test"]["id"].as_i64().unwrap();
    let job = app.wait_for_job(uploaded["job_id"].as_i64().unwrap()).await;
    assert_eq!(job["state"], "succeeded", "{job}");

    // Lists: pump types with their active estimator, estimators, training sets, jobs.
    let types = app.get_json("/api/pump-types").await;
    let t = types
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["id"] == type_id)
        .unwrap();
    assert_eq!(t["active_estimator_id"], first);
    assert_eq!(t["pistons"], 9, "{t}");
    assert!(f(&t["rated_speed_rpm"]) > 0.0);
    assert!(t["params"].is_object());
    let estimators = app.get_json("/api/estimators").await;
    assert_eq!(estimators.as_array().unwrap().len(), 1);
    assert_eq!(estimators[0]["id"], first);
    assert_eq!(estimators[0]["active_for"], json!([type_id]));
    assert_eq!(estimators[0]["signals"], json!(["ps", "pcp", "phi"]));
    let detail = app.get_json(&format!("/api/estimators/{first}")).await;
    assert!(detail["cv"].is_object(), "{}", detail["cv"]);
    assert!(detail["training"].is_object());
    assert!(detail["grid"].is_object());
    let dataset_id = detail["dataset_id"].as_i64().unwrap();
    let datasets = app.get_json("/api/datasets").await;
    assert_eq!(datasets[0]["id"], dataset_id);
    assert_eq!(datasets[0]["samples"], 300);
    let all_jobs = app.get_json("/api/jobs").await;
    let kinds: Vec<&str> = all_jobs
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j["kind"].as_str().unwrap())
        .collect();
    assert_eq!(kinds, ["assess", "train", "dataset"], "newest first");
    let assess_jobs = app.get_json("/api/jobs?kind=assess&state=succeeded").await;
    assert_eq!(assess_jobs.as_array().unwrap().len(), 1);

    // A second estimator: the first one's artifact, downloaded and imported.
    let artifact = app.get(&format!("/api/estimators/{first}/artifact")).await;
    assert_eq!(artifact.status().as_u16(), 200);
    let artifact = artifact.bytes().await.unwrap();
    assert_eq!(
        sha256_hex(&artifact),
        estimators[0]["artifact_sha256"].as_str().unwrap()
    );
    let imported = json_of(
        engineer
            .client
            .post(app.url("/api/estimators?name=copy"))
            .header("content-type", "application/json")
            .body(artifact.to_vec())
            .send()
            .await
            .unwrap(),
        201,
    )
    .await;
    let second = imported["id"].as_i64().unwrap();
    assert_ne!(second, first);
    assert_eq!(imported["name"], "copy");
    assert_eq!(imported["content_hash"], estimators[0]["content_hash"]);
    let body = problem(
        engineer
            .client
            .post(app.url("/api/estimators"))
            .header("content-type", "application/json")
            .body(r#"{"not": "an estimator"}"#)
            .send()
            .await
            .unwrap(),
        422,
    )
    .await;
    assert_eq!(body["field"], "artifact");

    // Activate it with a re-assessment of every test of the type.
    let activated = json_of(
        engineer
            .client
            .post(app.url(&format!("/api/pump-types/{type_id}/activate")))
            .json(&json!({"estimator_id": second, "reassess": true}))
            .send()
            .await
            .unwrap(),
        200,
    )
    .await;
    assert_eq!(activated["pump_type"]["active_estimator_id"], second);
    let job = app
        .wait_for_job(activated["reassess_job_id"].as_i64().unwrap())
        .await;
    assert_eq!(job["state"], "succeeded", "{job}");
    assert_eq!(job["kind"], "reassess");
    assert_eq!(job["result"]["assessed"], 1, "{job}");
    assert_eq!(job["result"]["estimator_id"], second);

    let assessments = app
        .get_json(&format!("/api/tests/{test_id}/assessments"))
        .await;
    let list = assessments.as_array().unwrap();
    assert_eq!(list.len(), 2, "the old assessment is kept: {assessments}");
    assert_eq!(list[0]["estimator_id"], second, "newest first");
    assert_eq!(list[1]["estimator_id"], first);
    assert_eq!(list[0]["job_id"], job["id"]);
    // The same artifact gives the same estimate.
    assert_eq!(
        list[0]["result"]["leakage_factor"],
        list[1]["result"]["leakage_factor"]
    );
    let history = app
        .get_json(&format!(
            "/api/pumps/{}/history",
            uploaded["test"]["pump_id"]
        ))
        .await;
    assert_eq!(history["estimates"].as_array().unwrap().len(), 1);
    assert_eq!(history["estimates"][0]["estimator_id"], second);
    let estimators = app.get_json("/api/estimators").await;
    let active: Vec<&Value> = estimators
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["active_for"] == json!([type_id]))
        .collect();
    assert_eq!(active.len(), 1);
    assert_eq!(active[0]["id"], second);
}
