//! What Schemathesis found against the API and what an attacker or a proxy does to sign-in
//! (issue 29): RFC 6266 file names, the bearer scheme in any case, and the sign-in throttle —
//! keyed by account and client address, progressive, read behind trusted proxies only, and
//! shared by the processes of one store.
//!
//! Client addresses: the test server listens on 127.0.0.1, and each "address" is a client bound
//! to another loopback address (127.0.0.0/8 is all loopback on Linux).

use std::{
    net::IpAddr,
    time::{Duration, Instant},
};

use pumpwatch_server::{auth::client_addr::parse_net, domain::Role};
use serde_json::json;

use crate::{
    helpers::{ADMIN_PASSWORD, problem, spawn_app, spawn_app_with, test_settings},
    process::Server,
};

/// A client whose connections come from `addr` (a loopback address).
fn client_from(addr: &str) -> reqwest::Client {
    crate::helpers::http_client_builder()
        .local_address(addr.parse::<IpAddr>().unwrap())
        .build()
        .unwrap()
}

async fn login_from(
    client: &reqwest::Client,
    address: &str,
    username: &str,
    password: &str,
    forwarded_for: Option<&str>,
) -> reqwest::Response {
    let mut request = client
        .post(format!("{address}/api/auth/login"))
        .json(&json!({"username": username, "password": password}));
    if let Some(hop) = forwarded_for {
        request = request.header("x-forwarded-for", hop);
    }
    request.send().await.expect("POST /api/auth/login")
}

fn retry_after(response: &reqwest::Response) -> u64 {
    response
        .headers()
        .get("retry-after")
        .expect("Retry-After")
        .to_str()
        .unwrap()
        .parse()
        .unwrap()
}

/// A first delay of a minute, so that a 429 expected after the free failures cannot be missed on
/// a slow machine.
fn long_delays() -> pumpwatch_server::state::Settings {
    let mut settings = test_settings();
    settings.login_throttle.first_delay = Duration::from_secs(60);
    settings
}

#[tokio::test]
async fn a_non_ascii_serial_downloads_under_its_own_name() {
    let app = spawn_app().await;
    let type_id = app.pump_type("contract").await;
    let id = app.pump("Ⱥ 7/b", type_id, "Zürich").await;
    let response = app.get(&format!("/api/pumps/{id}/history.csv")).await;
    assert_eq!(response.status().as_u16(), 200);
    let disposition = response.headers()["content-disposition"]
        .to_str()
        .unwrap()
        .to_owned();
    assert_eq!(
        disposition,
        "attachment; filename=\"pumpwatch-__7_b-history.csv\"; \
         filename*=UTF-8''pumpwatch-%C8%BA_7_b-history.csv"
    );
    let text = response.text().await.unwrap();
    assert!(text.lines().count() >= 1, "{text}");
}

#[tokio::test]
async fn the_bearer_scheme_is_read_in_any_case() {
    let app = spawn_app().await;
    let technician = app.user(Role::Technician).await;
    for scheme in ["bearer", "BEARER", "Bearer"] {
        let response = app
            .anon
            .get(app.url("/api/auth/me"))
            .header("authorization", format!("{scheme} {}", technician.token))
            .send()
            .await
            .unwrap();
        assert_eq!(response.status().as_u16(), 200, "{scheme}");
    }
    problem(
        app.anon
            .get(app.url("/api/auth/me"))
            .header("authorization", format!("Basic {}", technician.token))
            .send()
            .await
            .unwrap(),
        401,
    )
    .await;
}

#[tokio::test]
async fn wrong_passwords_from_one_address_do_not_keep_the_owner_out_from_another() {
    // A first delay of 3 s, so that A's attempts below fall within it on a slow machine.
    let mut settings = test_settings();
    settings.login_throttle.first_delay = Duration::from_secs(3);
    let app = spawn_app_with(settings, 0).await;
    let manager = app.user(Role::Manager).await;
    let (a, b) = (client_from("127.0.0.2"), client_from("127.0.0.3"));
    let mut statuses = Vec::new();
    for _ in 0..20 {
        let response = login_from(&a, &app.address, &manager.username, "guess", None).await;
        statuses.push(response.status().as_u16());
    }
    // The first five are checked; then A waits a delay (doubling with each further failure).
    assert_eq!(statuses[..5], [401; 5], "{statuses:?}");
    assert!(statuses[5..].iter().all(|s| *s == 429), "{statuses:?}");

    let started = Instant::now();
    let response = login_from(&b, &app.address, &manager.username, &manager.password, None).await;
    assert_eq!(response.status().as_u16(), 200);
    assert!(
        started.elapsed() < Duration::from_secs(5),
        "{:?}",
        started.elapsed()
    );

    // A's delay is a delay, not a lock: after it, the right password gets in from A too.
    let response = login_from(&a, &app.address, &manager.username, &manager.password, None).await;
    let wait = retry_after(&problem_keep(response, 429).await);
    assert!((1..=3).contains(&wait), "{wait}");
    tokio::time::sleep(Duration::from_secs(wait) + Duration::from_millis(100)).await;
    let response = login_from(&a, &app.address, &manager.username, &manager.password, None).await;
    assert_eq!(response.status().as_u16(), 200);
}

/// Assert the status of a problem answer and hand the response back.
async fn problem_keep(response: reqwest::Response, status: u16) -> reqwest::Response {
    assert_eq!(response.status().as_u16(), status);
    assert_eq!(
        response.headers()["content-type"],
        "application/problem+json"
    );
    response
}

#[tokio::test]
async fn guesses_from_many_addresses_hold_the_owner_a_few_seconds_at_most() {
    let app = spawn_app().await;
    let manager = app.user(Role::Manager).await;
    // 12 failures of the account from four addresses, three each (no address is delayed; the
    // eleventh and twelfth are held 1 and 2 s).
    for host in 10..14 {
        let client = client_from(&format!("127.0.0.{host}"));
        for _ in 0..3 {
            let response =
                login_from(&client, &app.address, &manager.username, "guess", None).await;
            problem(response, 401).await;
        }
    }
    let started = Instant::now();
    let response = login_from(
        &client_from("127.0.0.30"),
        &app.address,
        &manager.username,
        &manager.password,
        None,
    )
    .await;
    let took = started.elapsed();
    assert_eq!(response.status().as_u16(), 200);
    // Held (the account is under attack), but only that long.
    assert!(took >= Duration::from_secs(2), "{took:?}");
    assert!(took < Duration::from_secs(5), "{took:?}");
}

#[tokio::test]
async fn behind_a_trusted_proxy_clients_are_counted_by_their_forwarded_address() {
    let settings = pumpwatch_server::state::Settings {
        trusted_proxies: vec![parse_net("127.0.0.1").unwrap()],
        ..long_delays()
    };
    let app = spawn_app_with(settings, 0).await;
    let technician = app.user(Role::Technician).await;
    let proxy = client_from("127.0.0.1");
    let login = |password: &'static str, hop: &'static str| {
        login_from(
            &proxy,
            &app.address,
            &technician.username,
            password,
            Some(hop),
        )
    };
    for _ in 0..5 {
        problem(login("guess", "198.51.100.1").await, 401).await;
    }
    problem(login("guess", "198.51.100.1").await, 429).await;
    // Another client behind the same proxy has its own count.
    problem(login("guess", "198.51.100.2").await, 401).await;
    let response = login_from(
        &proxy,
        &app.address,
        &technician.username,
        &technician.password,
        // What the client wrote itself (left) is not believed: the proxy's hop is.
        Some("198.51.100.1, 198.51.100.3"),
    )
    .await;
    assert_eq!(response.status().as_u16(), 200);
}

#[tokio::test]
async fn forwarding_headers_from_an_untrusted_peer_are_ignored() {
    let app = spawn_app_with(long_delays(), 0).await;
    let technician = app.user(Role::Technician).await;
    let peer = client_from("127.0.0.4");
    for i in 0..5 {
        let hop = format!("198.51.100.{i}");
        let response = login_from(
            &peer,
            &app.address,
            &technician.username,
            "guess",
            Some(&hop),
        )
        .await;
        problem(response, 401).await;
    }
    // Five failures from one peer, whatever it claimed: a sixth address claimed changes nothing.
    let response = login_from(
        &peer,
        &app.address,
        &technician.username,
        &technician.password,
        Some("198.51.100.99"),
    )
    .await;
    problem(response, 429).await;
    let forwarded = peer
        .post(app.url("/api/auth/login"))
        .header("forwarded", "for=198.51.100.98")
        .json(&json!({"username": technician.username, "password": technician.password}))
        .send()
        .await
        .unwrap();
    problem(forwarded, 429).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_server_processes_share_the_count() {
    let dir = tempfile::tempdir().expect("temp dir");
    let url = match std::env::var("PUMPWATCH_TEST_POSTGRES") {
        Ok(server) if !server.is_empty() => crate::helpers::fresh_postgres_database(&server).await,
        _ => format!("sqlite:{}", dir.path().join("pw.db").display()),
    };
    let a = Server::start_url(&url, dir.path(), &["--workers", "0"], &[]).await;
    let b = Server::start_url(&url, dir.path(), &["--workers", "0"], &[]).await;
    let client = crate::helpers::http_client();
    // Five failures, alternately through either process.
    for i in 0..5 {
        let server = if i % 2 == 0 { &a } else { &b };
        let response = login_from(&client, &server.address, "admin", "guess", None).await;
        problem(response, 401).await;
    }
    for server in [&a, &b] {
        let response = login_from(&client, &server.address, "admin", ADMIN_PASSWORD, None).await;
        problem(response, 429).await;
    }
    // Once the delay is over, either lets the admin in.
    tokio::time::sleep(Duration::from_millis(1100)).await;
    let (_, admin) = b.admin().await;
    let me = admin.get(b.url("/api/auth/me")).send().await.unwrap();
    assert_eq!(me.status().as_u16(), 200);
}
