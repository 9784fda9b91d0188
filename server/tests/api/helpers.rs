//! `spawn_app()`: a real server on a random port with a fresh store and its job workers, an
//! admin signed in by API token, and helpers to make users, pump types, estimators and rig logs.
//!
//! The store is a fresh SQLite file, or — when `PUMPWATCH_TEST_POSTGRES` holds the URL of a
//! PostgreSQL server's maintenance database (`postgres://postgres@127.0.0.1:PORT/postgres`;
//! `cargo xtask test` starts such a server) — a fresh PostgreSQL database on that server, one
//! per test.
//!
//! Logs are quiet unless `TEST_LOG` is set (e.g. `TEST_LOG=1 cargo test -p pumpwatch-server`).

use std::time::Duration;

use pumpwatch_core::rig::{self, DaqDialect, Mismatch, PressureUnit, RigConfig};
use pumpwatch_server::{
    db,
    domain::Role,
    jobs::runner,
    startup,
    state::{AppState, Settings},
    telemetry,
};
use reqwest::header::{AUTHORIZATION, HeaderMap, HeaderValue};
use serde_json::{Value, json};
use tempfile::TempDir;
use tokio::net::TcpListener;

/// The stub page the test server serves as its frontend.
pub const INDEX_HTML: &str = "<!doctype html><title>PumpWatch test page</title>";
/// The first admin's password in every test server.
pub const ADMIN_PASSWORD: &str = "admin password for tests";

#[derive(Debug)]
pub struct TestApp {
    /// `http://127.0.0.1:PORT`
    pub address: String,
    /// The same store the server uses, for checking what it stored ([`TestApp::one`]).
    pub db: db::Db,
    /// Signed in as the admin (bearer token).
    pub client: reqwest::Client,
    /// Nobody signed in.
    pub anon: reqwest::Client,
    pub state: AppState,
    /// The store's URL (`sqlite:…` or `postgres://…`), for a `pumpwatch` process on the same
    /// store.
    pub db_url: String,
    /// Holds the database file and the static folder until the test ends.
    #[allow(dead_code, reason = "held for its Drop, which removes the files")]
    pub dir: TempDir,
}

/// A user of one role, with a client that carries its token.
#[derive(Debug, Clone)]
pub struct TestUser {
    pub id: i64,
    pub username: String,
    pub password: String,
    pub token: String,
    pub client: reqwest::Client,
}

/// A test's HTTP client. reqwest is built with rustls but no crypto provider of its own (the
/// server's `alerts::tls`): ring is installed as the process's provider first.
pub fn http_client() -> reqwest::Client {
    http_client_builder().build().unwrap()
}

pub fn http_client_builder() -> reqwest::ClientBuilder {
    pumpwatch_server::alerts::tls::install_default_provider();
    reqwest::Client::builder()
}

pub fn bearer_client(token: &str) -> reqwest::Client {
    let mut headers = HeaderMap::new();
    headers.insert(
        AUTHORIZATION,
        HeaderValue::from_str(&format!("Bearer {token}")).unwrap(),
    );
    http_client_builder()
        .default_headers(headers)
        .build()
        .unwrap()
}

/// Short leases, so a test that kills a worker's job sees it taken over quickly.
pub fn test_settings() -> Settings {
    Settings {
        job_lease: Duration::from_secs(2),
        ..Settings::default()
    }
}

pub async fn spawn_app() -> TestApp {
    spawn_app_with(test_settings(), 2).await
}

pub async fn spawn_app_with(settings: Settings, workers: usize) -> TestApp {
    if std::env::var_os("TEST_LOG").is_some() {
        telemetry::init("debug,sqlx=info,diffsol=warn");
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let static_dir = dir.path().join("static");
    std::fs::create_dir(&static_dir).expect("static dir");
    std::fs::write(static_dir.join("index.html"), INDEX_HTML).expect("index.html");

    let url = match std::env::var("PUMPWATCH_TEST_POSTGRES") {
        Ok(server) if !server.is_empty() => fresh_postgres_database(&server).await,
        _ => format!("sqlite:{}", dir.path().join("pumpwatch.db").display()),
    };
    let pool = db::connect(&url)
        .await
        .expect("open and migrate the test database");
    startup::bootstrap_admin(&pool, "admin", Some(ADMIN_PASSWORD))
        .await
        .expect("the first admin");
    let listener = TcpListener::bind("127.0.0.1:0").await.expect("bind");
    let address = format!("http://{}", listener.local_addr().expect("local addr"));
    // As `serve` does: the links in alerts name the address listened on.
    let mut settings = settings;
    settings.alerts.public_url = address.clone();
    let state = AppState::with_settings(pool.clone(), static_dir, settings);
    // The workers live as long as the runtime of the test.
    std::mem::forget(runner::spawn_workers(&state, workers));

    tokio::spawn(startup::run(listener, state.clone()));

    let anon = http_client();
    let token = token_for(&anon, &address, "admin", ADMIN_PASSWORD).await;
    TestApp {
        address,
        db: pool,
        client: bearer_client(&token),
        anon,
        state,
        db_url: url,
        dir,
    }
}

/// A new, empty database on the PostgreSQL server whose maintenance database is at `server`;
/// its URL.
pub async fn fresh_postgres_database(server: &str) -> String {
    use sqlx::Connection as _;

    let name = format!("pw_test_{}_{}", std::process::id(), rand_suffix());
    let mut conn = sqlx::PgConnection::connect(server)
        .await
        .expect("connect to the test PostgreSQL server (PUMPWATCH_TEST_POSTGRES)");
    sqlx::query(sqlx::AssertSqlSafe(format!("CREATE DATABASE {name}")))
        .execute(&mut conn)
        .await
        .expect("create the test database");
    let _ = conn.close().await;
    let base = server.rsplit_once('/').map_or(server, |(base, _)| base);
    format!("{base}/{name}")
}

/// Sign in and create an API token; returns the token.
pub async fn token_for(
    client: &reqwest::Client,
    address: &str,
    username: &str,
    password: &str,
) -> String {
    let login = client
        .post(format!("{address}/api/auth/login"))
        .json(&json!({"username": username, "password": password}))
        .send()
        .await
        .expect("login");
    assert_eq!(login.status().as_u16(), 200, "login as {username}");
    let cookie = login
        .headers()
        .get("set-cookie")
        .expect("a session cookie")
        .to_str()
        .unwrap()
        .split(';')
        .next()
        .unwrap()
        .to_owned();
    let body: Value = login.json().await.unwrap();
    let csrf = body["csrf_token"].as_str().unwrap().to_owned();
    let created = client
        .post(format!("{address}/api/tokens"))
        .header("cookie", cookie)
        .header("x-csrf-token", csrf)
        .json(&json!({"name": "tests"}))
        .send()
        .await
        .expect("create a token");
    assert_eq!(created.status().as_u16(), 201);
    let body: Value = created.json().await.unwrap();
    body["token"].as_str().unwrap().to_owned()
}

impl TestApp {
    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.address)
    }

    pub async fn get(&self, path: &str) -> reqwest::Response {
        self.client
            .get(self.url(path))
            .send()
            .await
            .expect("GET request")
    }

    /// GET `path` as the admin and read JSON, asserting 200.
    pub async fn get_json(&self, path: &str) -> Value {
        let response = self.get(path).await;
        let status = response.status().as_u16();
        let body = response.text().await.unwrap();
        assert_eq!(status, 200, "GET {path}: {body}");
        serde_json::from_str(&body).unwrap()
    }

    /// POST JSON as the admin, asserting `status`, and read the JSON answer.
    pub async fn post_json(&self, path: &str, body: &Value, status: u16) -> Value {
        let response = self
            .client
            .post(self.url(path))
            .json(body)
            .send()
            .await
            .unwrap();
        let got = response.status().as_u16();
        let text = response.text().await.unwrap();
        assert_eq!(got, status, "POST {path}: {text}");
        serde_json::from_str(&text).unwrap_or(Value::Null)
    }

    pub async fn post_simulate(&self, body: &Value) -> reqwest::Response {
        self.client
            .post(self.url("/api/simulate"))
            .json(body)
            .send()
            .await
            .expect("POST /api/simulate")
    }

    /// POST `body` as it is, declared JSON: for bodies `serde_json::Value` cannot hold (`1e400`)
    /// or that are not JSON at all.
    pub async fn post_simulate_raw(&self, body: &str) -> reqwest::Response {
        self.client
            .post(self.url("/api/simulate"))
            .header("content-type", "application/json")
            .body(body.to_owned())
            .send()
            .await
            .expect("POST /api/simulate")
    }

    /// The one row of `sql` (no parameters: SQL both backends read alike) on the server's store.
    pub async fn one<T>(&self, sql: &str) -> T
    where
        T: Send
            + Unpin
            + for<'r> sqlx::FromRow<'r, sqlx::sqlite::SqliteRow>
            + for<'r> sqlx::FromRow<'r, sqlx::postgres::PgRow>,
    {
        let query = sqlx::AssertSqlSafe(sql.to_owned());
        match &self.db {
            db::Db::Sqlite(pool) => sqlx::query_as(query).fetch_one(pool).await,
            db::Db::Postgres(pool) => sqlx::query_as(query).fetch_one(pool).await,
        }
        .unwrap_or_else(|e| panic!("{sql}: {e}"))
    }

    /// How many simulations the store holds.
    pub async fn stored_simulations(&self) -> i64 {
        self.count("simulations").await
    }

    /// `SELECT count(*) FROM table`.
    pub async fn count(&self, table: &str) -> i64 {
        let (n,): (i64,) = self.one(&format!("SELECT count(*) FROM {table}")).await;
        n
    }

    /// A new account of `role`, signed in with a token.
    pub async fn user(&self, role: Role) -> TestUser {
        let username = format!("{role}-{}", rand_suffix());
        let password = format!("{username} password");
        let body = self
            .post_json(
                "/api/users",
                &json!({"username": username, "role": role, "password": password}),
                201,
            )
            .await;
        let token = token_for(&self.anon, &self.address, &username, &password).await;
        TestUser {
            id: body["id"].as_i64().unwrap(),
            username,
            password,
            client: bearer_client(&token),
            token,
        }
    }

    /// A pump type with MODEL.md's parameters and the default limits; returns its id.
    pub async fn pump_type(&self, name: &str) -> i64 {
        let body = self
            .post_json("/api/pump-types", &json!({"name": name}), 201)
            .await;
        body["id"].as_i64().unwrap()
    }

    /// Train (small, noise-augmented) and activate an estimator for `pump_type_id` through the
    /// job API; returns the estimator's id.
    pub async fn trained_estimator(&self, pump_type_id: i64) -> i64 {
        let dataset_id = self
            .job_result(
                &json!({"kind": "dataset", "samples": 300, "seed": 7, "pump_type_id": pump_type_id}),
            )
            .await["dataset_id"]
            .as_i64()
            .unwrap();
        let estimator_id = self
            .job_result(&json!({"kind": "train", "dataset_id": dataset_id,
                                "config": {"noise": {}, "folds": 5, "max_pcs": 40}}))
            .await["estimator_id"]
            .as_i64()
            .unwrap();
        self.post_json(
            &format!("/api/pump-types/{pump_type_id}/activate"),
            &json!({"estimator_id": estimator_id}),
            200,
        )
        .await;
        estimator_id
    }

    /// Register a pump; returns its id.
    pub async fn pump(&self, serial: &str, pump_type_id: i64, site: &str) -> i64 {
        let body = self
            .post_json(
                "/api/pumps",
                &json!({"serial": serial, "pump_type_id": pump_type_id, "site": site}),
                201,
            )
            .await;
        body["id"].as_i64().unwrap()
    }

    /// Upload `bytes` as a step test of `serial` with the extra form `fields`, as `client`.
    pub async fn upload(
        &self,
        client: &reqwest::Client,
        serial: &str,
        file_name: &str,
        bytes: Vec<u8>,
        fields: &[(&str, &str)],
    ) -> reqwest::Response {
        let mut all = vec![("serial", serial)];
        all.extend_from_slice(fields);
        self.post_log(client, "/api/tests", file_name, bytes, &all)
            .await
    }

    /// Inspect `bytes` (`POST /api/logs/inspect`, nothing stored) with the form `fields`.
    pub async fn inspect(
        &self,
        client: &reqwest::Client,
        file_name: &str,
        bytes: Vec<u8>,
        fields: &[(&str, &str)],
    ) -> reqwest::Response {
        self.post_log(client, "/api/logs/inspect", file_name, bytes, fields)
            .await
    }

    /// POST a log file and text `fields` as a multipart form to `path`.
    async fn post_log(
        &self,
        client: &reqwest::Client,
        path: &str,
        file_name: &str,
        bytes: Vec<u8>,
        fields: &[(&str, &str)],
    ) -> reqwest::Response {
        let mut form = reqwest::multipart::Form::new().part(
            "file",
            reqwest::multipart::Part::bytes(bytes).file_name(file_name.to_owned()),
        );
        for (k, v) in fields {
            form = form.text(k.to_string(), v.to_string());
        }
        client
            .post(self.url(path))
            .multipart(form)
            .send()
            .await
            .unwrap_or_else(|e| panic!("POST {path}: {e}"))
    }

    /// Start a job, wait for it to succeed and return its result.
    pub async fn job_result(&self, request: &Value) -> Value {
        let job = self.post_json("/api/jobs", request, 202).await;
        let done = self.wait_for_job(job["id"].as_i64().unwrap()).await;
        assert_eq!(done["state"], "succeeded", "{request}: {done}");
        done["result"].clone()
    }

    /// Poll a job until it has finished (at most two minutes); returns it.
    pub async fn wait_for_job(&self, id: i64) -> Value {
        let start = std::time::Instant::now();
        loop {
            let job = self.get_json(&format!("/api/jobs/{id}")).await;
            if ["succeeded", "failed", "cancelled"].contains(&job["state"].as_str().unwrap()) {
                return job;
            }
            assert!(
                start.elapsed() < Duration::from_secs(120),
                "job {id} still {} after 2 min: {job}",
                job["state"]
            );
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }
}

/// A labelled step-test log from the virtual rig (2 rising steps at 2.5 kHz, CSV in psi).
pub fn rig_log(r_slope_factor: f64, seed: u64) -> Vec<u8> {
    let config = RigConfig {
        r_slope_factor,
        seed,
        steps: 2,
        sample_rate_hz: 2500.0,
        mismatch: Mismatch::Typical,
        ..RigConfig::default()
    };
    rig::run(&config)
        .expect("the rig runs")
        .to_csv(DaqDialect::Comma, PressureUnit::Psi)
        .into_bytes()
}

fn rand_suffix() -> String {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    format!(
        "{}{}",
        std::process::id() % 1000,
        N.fetch_add(1, Ordering::Relaxed)
    )
}

/// Assert an RFC 9457 problem response with `status`, and return its body.
pub async fn problem(response: reqwest::Response, status: u16) -> serde_json::Value {
    let got = response.status().as_u16();
    let content_type = response
        .headers()
        .get("content-type")
        .map(|v| v.to_str().unwrap().to_owned())
        .unwrap_or_default();
    let text = response.text().await.unwrap();
    assert_eq!(got, status, "{text}");
    assert_eq!(content_type, "application/problem+json", "{text}");
    let body: serde_json::Value = serde_json::from_str(&text).expect("problem JSON");
    assert_eq!(body["status"], status);
    assert!(body["title"].is_string(), "{body}");
    body
}

/// A signed-in browser session: its cookie (`name=value`) and CSRF token.
#[derive(Debug, Clone)]
pub struct Session {
    pub cookie: String,
    pub csrf: String,
    /// The login's answer (`user`, `csrf_token`, `expires_at`, …).
    pub body: Value,
}

impl TestApp {
    /// `POST /api/auth/login` as nobody.
    pub async fn login(&self, username: &str, password: &str) -> reqwest::Response {
        self.anon
            .post(self.url("/api/auth/login"))
            .json(&json!({"username": username, "password": password}))
            .send()
            .await
            .expect("POST /api/auth/login")
    }

    /// Sign in by password; asserts 200 and a session cookie that is HttpOnly and
    /// SameSite=Strict.
    pub async fn session(&self, username: &str, password: &str) -> Session {
        let response = self.login(username, password).await;
        assert_eq!(response.status().as_u16(), 200, "login as {username}");
        let set_cookie = response
            .headers()
            .get("set-cookie")
            .expect("a session cookie")
            .to_str()
            .unwrap()
            .to_owned();
        assert!(set_cookie.contains("HttpOnly"), "{set_cookie}");
        assert!(set_cookie.contains("SameSite=Strict"), "{set_cookie}");
        let cookie = set_cookie.split(';').next().unwrap().to_owned();
        let body: Value = response.json().await.unwrap();
        Session {
            cookie,
            csrf: body["csrf_token"].as_str().expect("csrf_token").to_owned(),
            body,
        }
    }

    /// Poll job `id` (as the admin) until `done(job)` holds, at most `limit`; returns the job.
    pub async fn wait_job_until(
        &self,
        id: i64,
        limit: Duration,
        done: impl Fn(&Value) -> bool,
    ) -> Value {
        let start = std::time::Instant::now();
        loop {
            let job = self.get_json(&format!("/api/jobs/{id}")).await;
            if done(&job) {
                return job;
            }
            assert!(
                start.elapsed() < limit,
                "job {id} not there after {limit:?}: {job}"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }
}

/// A steady-state leakage table: six pump-pressure levels (50–300 bar) with the case-drain flow
/// exactly on the line `y_int + R_slope·P` (both SI); the header carries the units.
pub fn leakage_table(r_slope_m3_s_pa: f64, y_int_m3_s: f64) -> Vec<u8> {
    let mut out = String::from("Pump pressure [bar],Case drain flow [L/min]\n");
    for bar in [50.0, 100.0, 150.0, 200.0, 250.0, 300.0] {
        let flow_m3_s = y_int_m3_s + r_slope_m3_s_pa * bar * 1e5;
        out.push_str(&format!("{bar:.1},{:.6}\n", flow_m3_s * 60_000.0));
    }
    out.into_bytes()
}
