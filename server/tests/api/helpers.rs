//! `spawn_app()`: a real server on a random port with a fresh SQLite file, and a client for it.
//!
//! Logs are quiet unless `TEST_LOG` is set (e.g. `TEST_LOG=1 cargo test -p pumpwatch-server`).

use pumpwatch_server::{db, startup, state::AppState, telemetry};
use sqlx::SqlitePool;
use tempfile::TempDir;
use tokio::net::TcpListener;

/// The stub page the test server serves as its frontend.
pub const INDEX_HTML: &str = "<!doctype html><title>PumpWatch test page</title>";

#[derive(Debug)]
pub struct TestApp {
    /// `http://127.0.0.1:PORT`
    pub address: String,
    /// The same database the server uses, for checking what it stored.
    pub db: SqlitePool,
    pub client: reqwest::Client,
    /// Holds the database file and the static folder until the test ends.
    _dir: TempDir,
}

pub async fn spawn_app() -> TestApp {
    if std::env::var_os("TEST_LOG").is_some() {
        telemetry::init("debug,sqlx=info");
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let static_dir = dir.path().join("static");
    std::fs::create_dir(&static_dir).expect("static dir");
    std::fs::write(static_dir.join("index.html"), INDEX_HTML).expect("index.html");

    let url = format!("sqlite:{}", dir.path().join("pumpwatch.db").display());
    let db = db::connect(&url)
        .await
        .expect("open and migrate the test database");

    let listener = TcpListener::bind("127.0.0.1:0").await.expect("bind");
    let address = format!("http://{}", listener.local_addr().expect("local addr"));
    tokio::spawn(startup::run(
        listener,
        AppState::new(db.clone(), static_dir),
    ));

    TestApp {
        address,
        db,
        client: reqwest::Client::new(),
        _dir: dir,
    }
}

impl TestApp {
    pub async fn get(&self, path: &str) -> reqwest::Response {
        self.client
            .get(format!("{}{path}", self.address))
            .send()
            .await
            .expect("GET request")
    }

    pub async fn post_simulate(&self, body: &serde_json::Value) -> reqwest::Response {
        self.client
            .post(format!("{}/api/simulate", self.address))
            .json(body)
            .send()
            .await
            .expect("POST /api/simulate")
    }

    /// POST `body` as it is, declared JSON: for bodies `serde_json::Value` cannot hold (`1e400`)
    /// or that are not JSON at all.
    pub async fn post_simulate_raw(&self, body: &str) -> reqwest::Response {
        self.client
            .post(format!("{}/api/simulate", self.address))
            .header("content-type", "application/json")
            .body(body.to_owned())
            .send()
            .await
            .expect("POST /api/simulate")
    }

    /// How many simulations the store holds.
    pub async fn stored_simulations(&self) -> i64 {
        sqlx::query_scalar("SELECT count(*) FROM simulations")
            .fetch_one(&self.db)
            .await
            .expect("count the simulations")
    }
}

/// Assert an RFC 9457 problem response with `status`, and return its body.
pub async fn problem(response: reqwest::Response, status: u16) -> serde_json::Value {
    assert_eq!(response.status().as_u16(), status);
    let content_type = response.headers()["content-type"]
        .to_str()
        .unwrap()
        .to_owned();
    assert_eq!(content_type, "application/problem+json");
    let body: serde_json::Value = response.json().await.expect("problem JSON");
    assert_eq!(body["status"], status);
    assert!(body["title"].is_string(), "{body}");
    body
}
