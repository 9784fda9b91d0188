//! README's "REST clients" block, run as written (`bash -euo pipefail`) against the real binary:
//! sign in, create a token, register a pump, upload a rig log with curl, poll the job, read the
//! estimate. The server is given beforehand what the block expects of it (a pump type with an
//! active estimator, an engineer's account), through the API, as an engineer would; only the
//! environment the README names (`PUMPWATCH`, `PW_USER`, `PW_PASSWORD`, and `pumpwatch` on
//! `PATH`) is the test's.

use std::{
    path::Path,
    process::{Command, Stdio},
    time::{Duration, Instant},
};

use serde_json::json;

use crate::process::{self, Server, expect_json, get_json, queue_job, wait_for_job};

const README: &str = include_str!("../../../README.md");
const ENGINEER_PASSWORD: &str = "engineer's password 7";
/// What the block registers.
const SERIAL: &str = "PW-0042";

/// The one `sh` block of the section `heading`.
fn section_block(readme: &str, heading: &str) -> String {
    let start = readme
        .find(&format!("\n{heading}\n"))
        .unwrap_or_else(|| panic!("README has no {heading:?}"));
    let section = &readme[start + heading.len() + 2..];
    let section = &section[..section.find("\n## ").unwrap_or(section.len())];
    let blocks: Vec<&str> = section.split("```sh\n").skip(1).collect();
    assert_eq!(blocks.len(), 1, "{heading} should hold one sh block");
    let end = blocks[0].find("\n```").expect("the block's end");
    blocks[0][..end + 1].to_owned()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_readme_rest_client_block_runs_as_written() {
    let block = section_block(README, "## REST clients");
    for tool in ["curl ", "pumpwatch rig ", "/api/jobs/$JOB_ID", "-F file=@"] {
        assert!(block.contains(tool), "the block should use {tool:?}");
    }
    assert!(
        !block
            .lines()
            .any(|l| l.trim_start().starts_with("jq ") || l.contains("| jq")),
        "the block should not need jq"
    );

    let dir = tempfile::tempdir().expect("temp dir");
    let server = Server::start(&dir.path().join("pw.db"), dir.path(), &[], &[]).await;
    let address = server.address.clone();
    let (_, admin) = server.admin().await;

    // What the demo fleet has and an empty server has not: a pump type whose active estimator
    // is trained (small: this test is about the client, not the model), and an engineer.
    let type_id = process::pump_type(&admin, &address, "PCLS-45 (README test)").await;
    let job = queue_job(
        &admin,
        &address,
        &json!({"kind": "dataset", "samples": 300, "seed": 7, "pump_type_id": type_id}),
    )
    .await;
    let done = wait_for_job(&admin, &address, job, Duration::from_secs(120)).await;
    assert_eq!(done["state"], "succeeded", "{done}");
    let job = queue_job(
        &admin,
        &address,
        &json!({"kind": "train", "dataset_id": done["result"]["dataset_id"],
                "config": {"noise": {}, "folds": 5, "max_pcs": 40}}),
    )
    .await;
    let done = wait_for_job(&admin, &address, job, Duration::from_secs(120)).await;
    assert_eq!(done["state"], "succeeded", "{done}");
    expect_json(
        admin
            .post(server.url(&format!("/api/pump-types/{type_id}/activate")))
            .json(&json!({"estimator_id": done["result"]["estimator_id"]})),
        200,
    )
    .await;
    expect_json(
        admin.post(server.url("/api/users")).json(
            &json!({"username": "engineer", "role": "engineer", "password": ENGINEER_PASSWORD}),
        ),
        201,
    )
    .await;

    // The block, as written, in a folder of its own.
    let work = tempfile::tempdir().expect("work dir");
    let bin = Path::new(process::BINARY).parent().unwrap();
    let path = std::env::join_paths(std::iter::once(bin.to_owned()).chain(std::env::split_paths(
        &std::env::var_os("PATH").unwrap_or_default(),
    )))
    .unwrap();
    let started = Instant::now();
    let mut child = Command::new("bash")
        .args(["-euo", "pipefail", "-c", &block])
        .current_dir(work.path())
        .env("PUMPWATCH", &address)
        .env("PW_USER", "engineer")
        .env("PW_PASSWORD", ENGINEER_PASSWORD)
        .env("PATH", path)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run bash");
    while child.try_wait().unwrap().is_none() {
        if started.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("the README block ran longer than 2 min");
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let output = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(
        output.status.success(),
        "the README block failed ({}):\n--- stdout\n{stdout}\n--- stderr\n{stderr}",
        output.status
    );

    // What it printed is what the server holds: the test it uploaded, assessed.
    let engineer = server.client_for("engineer", ENGINEER_PASSWORD).await;
    let pumps = get_json(&engineer, &server.url(&format!("/api/pumps?q={SERIAL}"))).await;
    assert_eq!(pumps["total"], 1, "{pumps}");
    let pump = &pumps["pumps"][0];
    assert_eq!(pump["pump_type_id"], type_id);
    let tests = get_json(
        &engineer,
        &server.url(&format!("/api/tests?pump_id={}", pump["id"])),
    )
    .await;
    let tests = tests.as_array().unwrap();
    assert_eq!(tests.len(), 1, "{tests:?}");
    let test = &tests[0];
    assert_eq!(test["tested_at"], "2026-12-01T09:30:00.000Z");
    let stored = work.path().join("step-test.csv");
    let sent = std::fs::read(&stored).expect("the block's log");
    assert_eq!(test["sha256"], process::sha256_hex(&sent));
    // Read with the bench profile the block saved, at its first version.
    assert_eq!(
        test["profile"]["name"], "Virtual rig, comma export",
        "{test}"
    );
    assert_eq!(test["profile"]["version"], 1);
    let result = &test["assessment"]["result"];
    let estimate = format!(
        "leakage factor {:.3} ({:.0} % interval {:.3} to {:.3})",
        result["leakage_factor"].as_f64().expect("an estimate"),
        100.0 * result["level"].as_f64().unwrap(),
        result["lower"].as_f64().unwrap(),
        result["upper"].as_f64().unwrap(),
    );
    let job_line = format!("assessment job {}: succeeded", test["assessment"]["job_id"]);
    assert!(stdout.contains(&job_line), "no {job_line:?} in:\n{stdout}");
    assert!(stdout.contains(&estimate), "no {estimate:?} in:\n{stdout}");
    let last = stdout.lines().last().unwrap_or_default();
    assert_eq!(last, pump["status"].as_str().unwrap(), "{stdout}");
    // The rig made a pump with 1.25 times the nominal leakage; the estimate is near it.
    let factor = result["leakage_factor"].as_f64().unwrap();
    assert!((0.9..1.6).contains(&factor), "{factor}");
    // The token it made is the engineer's.
    let tokens = get_json(&engineer, &server.url("/api/tokens")).await;
    assert!(
        tokens
            .as_array()
            .unwrap()
            .iter()
            .any(|t| t["name"] == "test bench 1" && t["last_used_at"].is_string()),
        "{tokens}"
    );

    eprintln!(
        "README block: ran in {:.1} s, printed:\n{}",
        started.elapsed().as_secs_f64(),
        stdout.trim_end()
    );
}
