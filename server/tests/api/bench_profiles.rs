//! Bench profiles: created, edited (a new version each time, the old ones kept), archived and
//! restored by engineers and admins, read by everyone; an upload that names one reads a real
//! catman export by its column names and records the profile and its version on the test; the
//! command line reads the same JSON with `--profile`.

use pumpwatch_server::domain::Role;
use serde_json::{Value, json};

use crate::helpers::{problem, spawn_app};

/// A real HBM catman export (log/tests/fixtures/real/SOURCES.md).
const CATMAN: &[u8] = include_bytes!(
    "../../../log/tests/fixtures/real/cycle01_2019_12_18_16_15_36_Job1_001_002_001_001_001.txt"
);
const CATMAN_NAME: &str = "cycle01_2019_12_18_16_15_36_Job1_001_002_001_001_001.txt";

/// The spider rig's channels by their names in the file. The rig has no control-piston
/// pressure nor swash angle: two of its channels stand in for them (scaled), so that the
/// upload's three required channels are mapped as a user maps them, by name.
fn spider_profile(name: &str) -> Value {
    json!({
        "name": name,
        "site": "Spider lab",
        "read_options": {
            "mapping": [
                {"column": "Pressure CH=2", "channel": "ps"},
                {"column": "Force_south CH=3", "channel": "pcp", "unit": "bar",
                 "scale": {"raw_lo": 0, "raw_hi": 1, "value_lo": 0, "value_hi": 10}},
                {"column": "LVDT_ne CH=7", "channel": "phi", "unit": "deg",
                 "scale": {"raw_lo": -20, "raw_hi": 20, "value_lo": -20, "value_hi": 20}}
            ]
        },
        "oil_temperature_c": 48.5,
        "speed_rpm": 1500
    })
}

async fn send(
    client: &reqwest::Client,
    method: reqwest::Method,
    url: String,
    body: &Value,
) -> reqwest::Response {
    client.request(method, url).json(body).send().await.unwrap()
}

#[tokio::test]
async fn engineers_and_admins_keep_profiles_with_their_versions_and_everyone_reads_them() {
    let app = spawn_app().await;
    let engineer = app.user(Role::Engineer).await;
    let technician = app.user(Role::Technician).await;
    let manager = app.user(Role::Manager).await;
    let url = app.url("/api/bench-profiles");

    for who in [&technician, &manager] {
        let r = send(
            &who.client,
            reqwest::Method::POST,
            url.clone(),
            &spider_profile("x"),
        )
        .await;
        problem(r, 403).await;
    }
    let r = send(
        &engineer.client,
        reqwest::Method::POST,
        url.clone(),
        &spider_profile("Spider rig"),
    )
    .await;
    assert_eq!(r.status().as_u16(), 201);
    let created: Value = r.json().await.unwrap();
    let id = created["id"].as_i64().unwrap();
    assert_eq!(created["version"], 1);
    assert_eq!(created["updated_by"], engineer.id);
    assert_eq!(created["profile"]["site"], "Spider lab");
    assert_eq!(
        created["profile"]["read_options"]["mapping"][0]["column"],
        "Pressure CH=2"
    );

    // The same name again is a conflict; a bad body names its field.
    let r = send(
        &app.client,
        reqwest::Method::POST,
        url.clone(),
        &spider_profile(" Spider rig "),
    )
    .await;
    assert_eq!(problem(r, 409).await["field"], "name");
    let mut bad = spider_profile("bad");
    bad["read_options"]["mapping"][0]["channel"] = json!("pressure");
    let r = send(&app.client, reqwest::Method::POST, url.clone(), &bad).await;
    assert_eq!(r.status().as_u16(), 422, "{}", r.text().await.unwrap());
    let mut bad = spider_profile("bad");
    bad["speed_rpm"] = json!(-3);
    let r = send(&app.client, reqwest::Method::POST, url.clone(), &bad).await;
    assert_eq!(problem(r, 422).await["field"], "speed_rpm");

    // Technicians and managers read.
    for who in [&technician, &manager] {
        let list: Value = who
            .client
            .get(&url)
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        assert_eq!(list.as_array().unwrap().len(), 1, "{list}");
        let one = who.client.get(format!("{url}/{id}")).send().await.unwrap();
        assert_eq!(one.status().as_u16(), 200);
        let edit = send(
            &who.client,
            reqwest::Method::PUT,
            format!("{url}/{id}"),
            &spider_profile("y"),
        )
        .await;
        problem(edit, 403).await;
        let archive = who
            .client
            .post(format!("{url}/{id}/archive"))
            .send()
            .await
            .unwrap();
        problem(archive, 403).await;
    }

    // An edit is version 2; version 1 is kept as it was.
    let mut edited = spider_profile("Spider rig");
    edited["read_options"]["block"] = json!(1);
    edited["speed_rpm"] = json!(1800);
    let r = send(
        &engineer.client,
        reqwest::Method::PUT,
        format!("{url}/{id}"),
        &edited,
    )
    .await;
    assert_eq!(r.status().as_u16(), 200);
    let v2: Value = r.json().await.unwrap();
    assert_eq!(v2["version"], 2);
    assert_eq!(v2["profile"]["speed_rpm"], 1800.0);
    let versions: Value = technician
        .client
        .get(format!("{url}/{id}/versions"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let versions = versions.as_array().unwrap();
    assert_eq!(versions.len(), 2);
    assert_eq!(versions[0]["version"], 1);
    assert_eq!(versions[0]["profile"]["speed_rpm"], 1500.0);
    assert_eq!(versions[1]["profile"]["read_options"]["block"], 1);
    let r = app
        .get(&format!("/api/bench-profiles/{}/versions", id + 100))
        .await;
    problem(r, 404).await;

    // Archived: not listed unless asked, not usable; restored: back.
    let r = engineer
        .client
        .post(format!("{url}/{id}/archive"))
        .send()
        .await
        .unwrap();
    let archived: Value = r.json().await.unwrap();
    assert!(archived["archived_at"].is_string(), "{archived}");
    assert_eq!(app.get_json("/api/bench-profiles").await, json!([]));
    let all = app
        .get_json("/api/bench-profiles?include_archived=true")
        .await;
    assert_eq!(all.as_array().unwrap().len(), 1);
    let pump_type = app.pump_type("spider type").await;
    app.pump("SPIDER-0", pump_type, "Spider lab").await;
    let id_text = id.to_string();
    let r = app
        .upload(
            &app.client,
            "SPIDER-0",
            CATMAN_NAME,
            CATMAN.to_vec(),
            &[("profile", &id_text)],
        )
        .await;
    let p = problem(r, 422).await;
    assert_eq!(p["field"], "profile", "{p}");
    let r = app
        .client
        .post(format!("{url}/{id}/restore"))
        .send()
        .await
        .unwrap();
    let restored: Value = r.json().await.unwrap();
    assert!(restored["archived_at"].is_null());
    assert_eq!(
        app.get_json("/api/bench-profiles?site=Spider%20lab")
            .await
            .as_array()
            .unwrap()
            .len(),
        1
    );
    assert_eq!(
        app.get_json("/api/bench-profiles?site=Elsewhere").await,
        json!([])
    );
}

#[tokio::test]
async fn an_upload_with_a_profile_reads_the_catman_file_by_name_and_the_test_records_it() {
    let app = spawn_app().await;
    let technician = app.user(Role::Technician).await;
    let pump_type = app.pump_type("spider type").await;
    app.pump("SPIDER-1", pump_type, "Spider lab").await;
    let profile = app
        .post_json("/api/bench-profiles", &spider_profile("Spider rig"), 201)
        .await;
    let id = profile["id"].as_i64().unwrap().to_string();

    // Inspected without one: no column says pump pressure, and the problem lists the file's
    // columns with their units, for the page to offer them for a mapping by name.
    let r = app
        .inspect(&technician.client, CATMAN_NAME, CATMAN.to_vec(), &[])
        .await;
    let p = problem(r, 422).await;
    assert_eq!(p["line"], 9, "{p}");
    assert!(
        p["detail"]
            .as_str()
            .unwrap()
            .contains("no column for pump pressure Ps"),
        "{p}"
    );
    let columns = p["columns"].as_array().unwrap();
    assert_eq!(columns.len(), 14, "{p}");
    assert_eq!(
        columns[1],
        json!({"index": 1, "header": "Pressure CH=2", "unit": "bar", "guess": null})
    );
    assert_eq!(columns[0]["guess"], "time");

    // Inspected with the profile: the catman structure, the reason for the header, the columns.
    let r = app
        .inspect(
            &technician.client,
            CATMAN_NAME,
            CATMAN.to_vec(),
            &[("profile", &id)],
        )
        .await;
    assert_eq!(r.status().as_u16(), 200);
    let inspected: Value = r.json().await.unwrap();
    let log = &inspected["log"];
    assert_eq!(log["format"], "catman-ascii");
    assert_eq!(log["samples"], 1808);
    assert_eq!(log["sample_rate_hz"], 2.0);
    assert!(
        log["header_reason"]
            .as_str()
            .unwrap()
            .starts_with("line 9: the names line after the catman file header"),
        "{log}"
    );
    assert_eq!(log["columns"].as_array().unwrap().len(), 14);
    assert_eq!(log["columns"][1]["header"], "Pressure CH=2");
    assert_eq!(log["columns"][1]["unit"], "bar");
    assert_eq!(log["columns"][0]["guess"], "time");
    assert!(
        log["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains("shown unfiltered")),
        "{log}"
    );

    // Both a profile and read options: which one is meant is not guessed.
    let r = app
        .upload(
            &technician.client,
            "SPIDER-1",
            CATMAN_NAME,
            CATMAN.to_vec(),
            &[("profile", &id), ("read_options", "[]")],
        )
        .await;
    assert_eq!(problem(r, 422).await["field"], "read_options");

    let r = app
        .upload(
            &technician.client,
            "SPIDER-1",
            CATMAN_NAME,
            CATMAN.to_vec(),
            &[("profile", &id)],
        )
        .await;
    assert_eq!(r.status().as_u16(), 201);
    let uploaded: Value = r.json().await.unwrap();
    let test = &uploaded["test"];
    assert_eq!(
        test["profile"],
        json!({"id": profile["id"], "version": 1, "name": "Spider rig"})
    );
    assert_eq!(test["summary"]["samples"], 1808);
    assert_eq!(test["summary"]["sample_rate_hz"], 2.0);
    let channels: Vec<(&str, &str, &str)> = test["summary"]["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["channel"].as_str().unwrap(),
                c["header"].as_str().unwrap(),
                c["unit_read"].as_str().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        channels,
        [
            ("ps", "Pressure CH=2", "bar"),
            ("pcp", "Force_south CH=3", "bar"),
            ("phi", "LVDT_ne CH=7", "deg")
        ]
    );
    // The profile's oil temperature and speed, and its read options, stored with the test.
    assert_eq!(test["oil_temperature_c"], 48.5);
    assert_eq!(test["speed_rpm"], 1500.0);
    assert_eq!(
        test["read_options"]["mapping"][0]["column"],
        "Pressure CH=2"
    );
    let test_id = test["id"].as_i64().unwrap();
    let stored = app.get_json(&format!("/api/tests/{test_id}")).await;
    assert_eq!(stored["profile"]["version"], 1);
    let (profile_id, version): (i64, i64) = app
        .one(&format!(
            "SELECT profile_id, profile_version FROM step_tests WHERE id = {test_id}"
        ))
        .await;
    assert_eq!((profile_id.to_string(), version), (id.clone(), 1));
    // Stored, the 2 Hz log is shown as the inspection showed it: unfiltered.
    for view in ["channels?points=200", "steps", "spectra"] {
        let r = app
            .client
            .get(app.url(&format!("/api/tests/{test_id}/{view}")))
            .send()
            .await
            .unwrap();
        assert_eq!(
            r.status().as_u16(),
            200,
            "{view}: {}",
            r.text().await.unwrap()
        );
    }
    let channels = app
        .get_json(&format!("/api/tests/{test_id}/channels?points=200"))
        .await;
    assert!(channels["cutoff_hz"].is_null(), "{channels:.300}");

    // Edited, the profile is at version 2; the test keeps version 1, a new one records 2.
    let mut edited = spider_profile("Spider rig");
    edited["oil_temperature_c"] = json!(55.0);
    let r = app
        .client
        .put(app.url(&format!("/api/bench-profiles/{id}")))
        .json(&edited)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 200);
    assert_eq!(
        app.get_json(&format!("/api/tests/{test_id}")).await["profile"]["version"],
        1
    );
    let mut again = CATMAN.to_vec();
    again.extend_from_slice(b"\n");
    let r = app
        .upload(
            &technician.client,
            "SPIDER-1",
            "cycle01_again.txt",
            again,
            &[("profile", &id), ("oil_temperature_c", "51")],
        )
        .await;
    assert_eq!(r.status().as_u16(), 201);
    let second: Value = r.json().await.unwrap();
    assert_eq!(second["test"]["profile"]["version"], 2);
    assert_eq!(
        second["test"]["oil_temperature_c"], 51.0,
        "the upload's own value wins"
    );
}

/// The command line reads the service's answer as a profile file.
#[tokio::test]
async fn inspect_takes_the_profile_the_service_answers() {
    let app = spawn_app().await;
    let created = app
        .post_json("/api/bench-profiles", &spider_profile("Spider rig"), 201)
        .await;
    let id = created["id"].as_i64().unwrap();
    let answer = app.get_json(&format!("/api/bench-profiles/{id}")).await;
    let dir = tempfile::tempdir().unwrap();
    let profile = dir.path().join("spider.json");
    std::fs::write(&profile, serde_json::to_vec_pretty(&answer).unwrap()).unwrap();
    let log = dir.path().join(CATMAN_NAME);
    std::fs::write(&log, CATMAN).unwrap();
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_pumpwatch"))
        .args([
            "inspect",
            log.to_str().unwrap(),
            "--profile",
            profile.to_str().unwrap(),
            // 2 Hz: too slow for the piston-frequency filter.
            "--cutoff",
            "none",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines[0], "format: catman-ascii");
    assert!(
        lines[1].ends_with(": 1808 samples at 2 Hz (904.000 s)"),
        "{stdout}"
    );
    assert!(
        lines[2].starts_with("header: line 9: the names line after the catman file header (HBM_CATMAN_DATAFILE_40, CHANNELS: 14)"),
        "{stdout}"
    );
    assert!(stdout.contains("\"Pressure CH=2\""), "{stdout}");
    // The profile's speed is the analysis's.
    assert!(stdout.contains("shaft 25.00 Hz"), "{stdout}");
}

/// `predict --profile FILE`: a bench's log whose headers name no channel is read through the
/// profile's mapping by name and assessed; the same log without the profile, a profile that
/// names a column the file does not have, and the real catman file (2 Hz, no load step) are
/// each refused with the file and what is wrong.
#[test]
fn predict_reads_a_log_through_the_profile_by_name_or_says_where_it_cannot() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).display().to_string();
    let pumpwatch = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_pumpwatch"))
            .args(args)
            .env_remove("RUST_BACKTRACE")
            .env_remove("RUST_LIB_BACKTRACE")
            .output()
            .unwrap()
    };
    let stderr = |o: &std::process::Output| String::from_utf8_lossy(&o.stderr).into_owned();
    let ok = |what: &str, o: &std::process::Output| {
        assert!(o.status.success(), "{what}: {}", stderr(o));
    };
    let set = path("set.json");
    let model = path("plateau.json");
    ok(
        "dataset",
        &pumpwatch(&[
            "dataset",
            "--samples",
            "40",
            "--nuisance",
            "typical",
            "--out",
            &set,
        ]),
    );
    ok(
        "train",
        &pumpwatch(&[
            "train",
            "--dataset",
            &set,
            "--method",
            "plateau",
            "--out",
            &model,
        ]),
    );
    let rig = path("rig.csv");
    ok(
        "rig",
        &pumpwatch(&[
            "rig",
            "--r-slope-factor",
            "1",
            "--steps",
            "4",
            "--out",
            &rig,
        ]),
    );
    // The bench's own header: numbered channels with their units, no channel the reader knows.
    let text = std::fs::read_to_string(&rig).unwrap();
    let header = "Time [s],Ps [psi],Pcp [psi],Swash angle [deg]";
    assert!(
        text.contains(header),
        "the rig's header changed: {text:.300}"
    );
    let bench = path("bench7.csv");
    std::fs::write(
        &bench,
        text.replacen(header, "Zeit [s],CH 1 [psi],CH 2 [psi],CH 3 [deg]", 1),
    )
    .unwrap();

    let profile = |columns: [&str; 3]| {
        // As the service answers `GET /api/bench-profiles/{id}`.
        json!({
            "id": 7, "version": 2, "archived_at": null,
            "created_at": "2026-12-22T10:00:00Z", "created_by": 1,
            "updated_at": "2026-12-22T11:00:00Z", "updated_by": 1,
            "profile": {
                "name": "Bench 7", "site": null, "pump_type_id": null,
                "read_options": {"mapping": [
                    {"column": columns[0], "channel": "ps"},
                    {"column": columns[1], "channel": "pcp"},
                    {"column": columns[2], "channel": "phi"}
                ]},
                "oil_temperature_c": null, "speed_rpm": null
            }
        })
    };
    let good = path("bench7.json");
    std::fs::write(
        &good,
        profile(["CH 1 [psi]", "CH 2 [psi]", "CH 3 [deg]"]).to_string(),
    )
    .unwrap();

    // Without the profile the reader finds no pump pressure, and says which columns there are.
    let o = pumpwatch(&["predict", "--model", &model, &bench]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("bench7.csv:4: no column for pump pressure Ps")
            && stderr(&o).contains(r#""CH 1 [psi]""#),
        "{}",
        stderr(&o)
    );

    // With it, the log is read by name and assessed: the rig pump leaks 1 × nominal.
    let o = pumpwatch(&[
        "predict",
        "--model",
        &model,
        &bench,
        "--profile",
        &good,
        "--json",
    ]);
    ok("predict --profile", &o);
    let results: Value = serde_json::from_slice(&o.stdout).unwrap();
    let factor = results[0]["leakage_factor"].as_f64().unwrap();
    assert!(
        (0.8..1.2).contains(&factor),
        "Y_rslope 1.0 on the rig, read {factor}"
    );
    assert!(
        results[0]["steps"]
            .as_array()
            .is_some_and(|s| !s.is_empty()),
        "{results}"
    );

    // A profile naming a column the file does not have: the file, the name, the columns.
    let bad = path("bench7-bad.json");
    std::fs::write(
        &bad,
        profile(["CH 1 [psi]", "CH 2 [psi]", "CH 4 [deg]"]).to_string(),
    )
    .unwrap();
    let o = pumpwatch(&["predict", "--model", &model, &bench, "--profile", &bad]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains(
            r#"bench7.csv: bad mapping: no column named "CH 4 [deg]"; expected one of "Zeit [s]", "CH 1 [psi]", "CH 2 [psi]", "CH 3 [deg]""#
        ),
        "{}",
        stderr(&o)
    );

    // The real catman file, read by name through the spider profile: 2 Hz is too slow for the
    // piston-frequency filter, and unfiltered its pressure holds no load step.
    let catman = path(CATMAN_NAME);
    std::fs::write(&catman, CATMAN).unwrap();
    let spider = path("spider.json");
    std::fs::write(&spider, spider_profile("Spider rig").to_string()).unwrap();
    let o = pumpwatch(&["predict", "--model", &model, &catman, "--profile", &spider]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains(&format!(
            "{CATMAN_NAME}: the 202 Hz low-pass needs a sample rate above 405 Hz (the log has 2.0 Hz)"
        )),
        "{}",
        stderr(&o)
    );
    let o = pumpwatch(&[
        "predict",
        "--model",
        &model,
        &catman,
        "--profile",
        &spider,
        "--cutoff",
        "none",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains(&format!("{CATMAN_NAME}: no load step found")),
        "{}",
        stderr(&o)
    );
}
