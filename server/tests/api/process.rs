//! The `pumpwatch` binary as a child process: `serve` on a random port over a SQLite file (or any
//! store), or `worker`, its log (stderr) collected line by line, killed (SIGKILL) or stopped
//! (SIGTERM) by the test. For the tests that need the real process rather than the in-process
//! server of `helpers`: `crash`, `demo`, `readme` and `fleet_of_processes`.
//!
//! The server's log is echoed to the test's stderr when `TEST_LOG` is set.

use std::{
    io::{BufRead as _, BufReader},
    path::Path,
    process::{Child, Command, ExitStatus, Stdio},
    sync::{Arc, Mutex},
    time::{Duration, Instant},
};

use serde_json::{Value, json};

use crate::helpers::{self, ADMIN_PASSWORD};

/// The binary `cargo test` built.
pub const BINARY: &str = env!("CARGO_BIN_EXE_pumpwatch");

/// The log filter of the child (the binary's default): the tests wait for its `info` lines, so a
/// `RUST_LOG` of the caller must not hide them.
const LOG_FILTER: &str = "info,sqlx=warn,diffsol=warn,tower_http=warn";

/// A running `pumpwatch serve`.
#[derive(Debug)]
pub struct Server {
    child: Child,
    /// `http://127.0.0.1:PORT`, from its "listening on" line.
    pub address: String,
    log: Arc<Mutex<Vec<String>>>,
}

impl Server {
    /// `pumpwatch serve --addr 127.0.0.1:0 --database sqlite:<database> --static-dir
    /// <static_dir> <extra…>` with `PUMPWATCH_ADMIN_PASSWORD` = [`ADMIN_PASSWORD`] and `env` (no
    /// other `PUMPWATCH_…` variable of the caller's); returns once it listens (at most 60 s).
    pub async fn start(
        database: &Path,
        static_dir: &Path,
        extra: &[&str],
        env: &[(&str, &str)],
    ) -> Self {
        let url = format!("sqlite:{}", database.display());
        Self::start_url(&url, static_dir, extra, env).await
    }

    /// As [`Server::start`], on the store at `url` (SQLite or PostgreSQL).
    pub async fn start_url(
        url: &str,
        static_dir: &Path,
        extra: &[&str],
        env: &[(&str, &str)],
    ) -> Self {
        let index = static_dir.join("index.html");
        if !index.exists() {
            std::fs::write(&index, helpers::INDEX_HTML).expect("index.html");
        }
        let mut args: Vec<String> = ["serve", "--addr", "127.0.0.1:0", "--database", url]
            .map(String::from)
            .into();
        args.push("--static-dir".into());
        args.push(static_dir.display().to_string());
        args.extend(extra.iter().map(|a| a.to_string()));
        let mut server = Self::launch(&args, env);
        let line = server
            .wait_for_line("listening on http://", Duration::from_secs(60))
            .await;
        let at = line.find("http://").unwrap();
        server.address = line[at..].trim().to_owned();
        server
    }

    /// `pumpwatch worker --database <url> <extra…>`: job workers and no HTTP (`address` is
    /// empty); returns once it runs jobs (at most 60 s).
    pub async fn start_worker(url: &str, extra: &[&str], env: &[(&str, &str)]) -> Self {
        let mut args: Vec<String> = ["worker", "--database", url].map(String::from).into();
        args.extend(extra.iter().map(|a| a.to_string()));
        let mut worker = Self::launch(&args, env);
        worker
            .wait_for_line("running jobs", Duration::from_secs(60))
            .await;
        worker
    }

    fn launch(args: &[String], env: &[(&str, &str)]) -> Self {
        let mut command = Command::new(BINARY);
        command.args(args);
        for (name, _) in std::env::vars_os() {
            if name.to_string_lossy().starts_with("PUMPWATCH_") {
                command.env_remove(name);
            }
        }
        command
            .env("PUMPWATCH_ADMIN_PASSWORD", ADMIN_PASSWORD)
            .envs(env.iter().copied())
            .env("RUST_LOG", LOG_FILTER)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        let mut child = command.spawn().expect("start the pumpwatch binary");
        let stderr = child.stderr.take().expect("the child's stderr");
        let log = Arc::new(Mutex::new(Vec::new()));
        let echo = std::env::var_os("TEST_LOG").is_some();
        let pid = child.id();
        {
            let log = log.clone();
            // Read to the end, whatever happens: a full pipe would block the server's logging.
            std::thread::spawn(move || {
                for line in BufReader::new(stderr).lines() {
                    let Ok(line) = line else { break };
                    if echo {
                        eprintln!("[pumpwatch {pid}] {line}");
                    }
                    log.lock().unwrap().push(line);
                }
            });
        }
        Self {
            child,
            address: String::new(),
            log,
        }
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Every line the server has logged so far.
    pub fn log(&self) -> Vec<String> {
        self.log.lock().unwrap().clone()
    }

    /// The first log line containing `needle`, if there is one yet.
    pub fn find_line(&self, needle: &str) -> Option<String> {
        self.log
            .lock()
            .unwrap()
            .iter()
            .find(|l| l.contains(needle))
            .cloned()
    }

    /// Wait for a log line containing `needle`; panics (with the log) when the process ends or
    /// `timeout` passes first.
    pub async fn wait_for_line(&mut self, needle: &str, timeout: Duration) -> String {
        self.wait_for(needle, None, timeout).await
    }

    /// As [`Server::wait_for_line`], and panics at once on a line containing `failure`.
    pub async fn wait_for_line_unless(
        &mut self,
        needle: &str,
        failure: &str,
        timeout: Duration,
    ) -> String {
        self.wait_for(needle, Some(failure), timeout).await
    }

    async fn wait_for(&mut self, needle: &str, failure: Option<&str>, timeout: Duration) -> String {
        let start = Instant::now();
        loop {
            if let Some(line) = self.find_line(needle) {
                return line;
            }
            if let Some(line) = failure.and_then(|f| self.find_line(f)) {
                panic!("{line}\n{}", self.log().join("\n"));
            }
            if let Ok(Some(status)) = self.child.try_wait() {
                // Let the reader take in the last lines.
                tokio::time::sleep(Duration::from_millis(100)).await;
                panic!(
                    "pumpwatch ended ({status}) before logging {needle:?}:\n{}",
                    self.log().join("\n")
                );
            }
            assert!(
                start.elapsed() < timeout,
                "no {needle:?} in the log after {timeout:?}:\n{}",
                self.log().join("\n")
            );
            tokio::time::sleep(Duration::from_millis(25)).await;
        }
    }

    /// SIGKILL (what `Child::kill` sends on Unix), and reap it.
    pub fn kill(&mut self) {
        self.child.kill().expect("SIGKILL the server");
        self.child.wait().expect("reap the server");
    }

    /// SIGTERM, and wait (at most `timeout`) for it to end; returns its exit status.
    pub async fn terminate(&mut self, timeout: Duration) -> ExitStatus {
        let sent = Command::new("kill")
            .args(["-TERM", &self.pid().to_string()])
            .status()
            .expect("run kill -TERM");
        assert!(sent.success(), "kill -TERM {}", self.pid());
        let start = Instant::now();
        loop {
            if let Some(status) = self.child.try_wait().expect("wait for the server") {
                return status;
            }
            if start.elapsed() > timeout {
                self.kill();
                panic!(
                    "the server did not stop within {timeout:?} of SIGTERM:\n{}",
                    self.log().join("\n")
                );
            }
            tokio::time::sleep(Duration::from_millis(25)).await;
        }
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.address)
    }

    /// Sign in as `username` and create an API token; a client that sends it.
    pub async fn client_for(&self, username: &str, password: &str) -> reqwest::Client {
        let token =
            helpers::token_for(&helpers::http_client(), &self.address, username, password).await;
        helpers::bearer_client(&token)
    }

    /// The first admin's client.
    pub async fn admin(&self) -> (String, reqwest::Client) {
        let token = helpers::token_for(
            &helpers::http_client(),
            &self.address,
            "admin",
            ADMIN_PASSWORD,
        )
        .await;
        let client = helpers::bearer_client(&token);
        (token, client)
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Send `request`, assert `status`, and read the JSON answer.
pub async fn expect_json(request: reqwest::RequestBuilder, status: u16) -> Value {
    let response = request.send().await.expect("send the request");
    let url = response.url().clone();
    let got = response.status().as_u16();
    let text = response.text().await.expect("read the answer");
    assert_eq!(got, status, "{url}: {text}");
    serde_json::from_str(&text).unwrap_or(Value::Null)
}

/// GET JSON, asserting 200.
pub async fn get_json(client: &reqwest::Client, url: &str) -> Value {
    expect_json(client.get(url), 200).await
}

/// Poll a job until it has finished (at most `timeout`); returns it.
pub async fn wait_for_job(
    client: &reqwest::Client,
    address: &str,
    id: i64,
    timeout: Duration,
) -> Value {
    let start = Instant::now();
    loop {
        let job = get_json(client, &format!("{address}/api/jobs/{id}")).await;
        if job_finished(&job) {
            return job;
        }
        assert!(
            start.elapsed() < timeout,
            "job {id} still {} after {timeout:?}: {job}",
            job["state"]
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

pub fn job_finished(job: &Value) -> bool {
    matches!(
        job["state"].as_str(),
        Some("succeeded" | "failed" | "cancelled")
    )
}

/// Queue a job as `client`; returns its id.
pub async fn queue_job(client: &reqwest::Client, address: &str, request: &Value) -> i64 {
    let job = expect_json(
        client.post(format!("{address}/api/jobs")).json(request),
        202,
    )
    .await;
    job["id"].as_i64().expect("the job's id")
}

/// A pump type with MODEL.md's parameters and the default limits; returns its id.
pub async fn pump_type(client: &reqwest::Client, address: &str, name: &str) -> i64 {
    let body = expect_json(
        client
            .post(format!("{address}/api/pump-types"))
            .json(&json!({ "name": name })),
        201,
    )
    .await;
    body["id"].as_i64().expect("the pump type's id")
}

/// SHA-256 of `bytes`, lowercase hex (as the server names blobs).
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest as _;
    use std::fmt::Write as _;
    sha2::Sha256::digest(bytes)
        .iter()
        .fold(String::with_capacity(64), |mut s, b| {
            let _ = write!(s, "{b:02x}");
            s
        })
}
