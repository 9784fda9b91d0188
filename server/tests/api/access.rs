//! The access matrix, generated from the router: the OpenAPI document (built from the same
//! route list the router serves) must hold exactly the routes of `routes::ACCESS`, and every
//! route is called as every role and as nobody, so a new route cannot be forgotten here nor be
//! served without its role check.

use std::collections::BTreeSet;

use pumpwatch_server::{
    domain::Role,
    routes::{ACCESS, Access},
};
use serde_json::{Value, json};

use crate::helpers::{TestApp, TestUser, leakage_table, rig_log, spawn_app};

const METHODS: [&str; 5] = ["get", "post", "put", "patch", "delete"];

/// Ids of things that exist, to fill path parameters with.
struct Fixtures {
    pump_type: i64,
    pump: i64,
    test: i64,
    leakage_test: i64,
    job: i64,
    user: i64,
    bench_profile: i64,
}

impl Fixtures {
    /// `path` with its `{id}` filled: an existing id where there is one (tokens are never
    /// revoked here: they get an id that does not exist), else 999999.
    fn fill(&self, path: &str) -> String {
        let Some((prefix, _)) = path.split_once("{id}") else {
            return match path {
                "/api/tests" => format!("/api/tests?pump_id={}", self.pump),
                _ => path.to_owned(),
            };
        };
        let id = match prefix {
            "/api/pump-types/" => self.pump_type,
            "/api/pumps/" => self.pump,
            "/api/tests/" => self.test,
            "/api/leakage-tests/" => self.leakage_test,
            "/api/jobs/" => self.job,
            "/api/users/" => self.user,
            "/api/bench-profiles/" => self.bench_profile,
            _ => 999_999,
        };
        path.replace("{id}", &id.to_string())
    }
}

async fn fixtures(app: &TestApp, technician: &TestUser) -> Fixtures {
    let pump_type = app.pump_type("access matrix").await;
    let pump = app.pump("ACCESS-1", pump_type, "Plant A").await;
    let uploaded = app
        .upload(&app.client, "ACCESS-1", "a.csv", rig_log(1.0, 21), &[])
        .await;
    assert_eq!(uploaded.status().as_u16(), 201);
    let test = uploaded.json::<Value>().await.unwrap()["test"]["id"]
        .as_i64()
        .unwrap();
    let leakage = app
        .client
        .post(app.url("/api/leakage-tests"))
        .multipart(
            reqwest::multipart::Form::new()
                .text("serial", "ACCESS-1")
                .part(
                    "file",
                    reqwest::multipart::Part::bytes(leakage_table(6e-12, 1e-5)).file_name("l.csv"),
                ),
        )
        .send()
        .await
        .unwrap();
    assert_eq!(leakage.status().as_u16(), 201);
    let leakage_test = leakage.json::<Value>().await.unwrap()["id"]
        .as_i64()
        .unwrap();
    let job = app
        .post_json("/api/jobs", &json!({"kind": "dataset", "samples": 20}), 202)
        .await["id"]
        .as_i64()
        .unwrap();
    assert_eq!(app.wait_for_job(job).await["state"], "succeeded");
    let bench_profile = app
        .post_json(
            "/api/bench-profiles",
            &json!({"name": "access matrix"}),
            201,
        )
        .await["id"]
        .as_i64()
        .unwrap();
    Fixtures {
        bench_profile,
        pump_type,
        pump,
        test,
        leakage_test,
        job,
        user: technician.id,
    }
}

/// Every (METHOD, path) of the document.
fn operations(doc: &Value) -> Vec<(String, String, Value)> {
    let mut out = Vec::new();
    for (path, item) in doc["paths"].as_object().expect("paths") {
        for method in METHODS {
            if let Some(op) = item.get(method) {
                out.push((method.to_uppercase(), path.clone(), op.clone()));
            }
        }
    }
    out
}

/// Every `$ref` in `v`.
fn refs(v: &Value, out: &mut BTreeSet<String>) {
    match v {
        Value::Object(map) => {
            for (k, v) in map {
                match (k.as_str(), v) {
                    ("$ref", Value::String(r)) => {
                        out.insert(r.clone());
                    }
                    _ => refs(v, out),
                }
            }
        }
        Value::Array(items) => items.iter().for_each(|v| refs(v, out)),
        _ => {}
    }
}

fn role_names(access: Access) -> Vec<&'static str> {
    match access {
        Access::Public => Vec::new(),
        Access::Roles(roles) => roles.iter().map(|r| r.as_str()).collect(),
    }
}

#[tokio::test]
async fn the_openapi_document_is_3_1_and_lists_exactly_the_routes_of_the_access_matrix() {
    let app = spawn_app().await;
    let response = app
        .anon
        .get(app.url("/api/openapi.json"))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 200, "public");
    assert!(
        response.headers()["content-type"]
            .to_str()
            .unwrap()
            .starts_with("application/json")
    );
    let doc: Value = response.json().await.unwrap();
    assert!(
        doc["openapi"].as_str().unwrap().starts_with("3.1"),
        "{}",
        doc["openapi"]
    );
    assert_eq!(doc["info"]["title"], "PumpWatch");
    assert!(doc["info"]["version"].is_string());
    // It reads back as an OpenAPI document.
    let parsed: utoipa::openapi::OpenApi =
        serde_json::from_value(doc.clone()).expect("the document parses as OpenAPI");
    assert_eq!(
        parsed.paths.paths.len(),
        doc["paths"].as_object().unwrap().len()
    );
    // Every reference resolves.
    let mut all = BTreeSet::new();
    refs(&doc, &mut all);
    assert!(!all.is_empty());
    for r in &all {
        let name = r
            .strip_prefix("#/components/schemas/")
            .unwrap_or_else(|| panic!("unexpected reference {r}"));
        assert!(
            doc["components"]["schemas"].get(name).is_some(),
            "{r} does not resolve"
        );
    }
    let schemes = &doc["components"]["securitySchemes"];
    assert_eq!(schemes["bearer"]["scheme"], "bearer", "{schemes}");
    assert_eq!(schemes["session"]["in"], "cookie", "{schemes}");
    assert!(doc["components"]["schemas"]["Problem"].is_object());

    let documented: BTreeSet<(String, String)> = operations(&doc)
        .into_iter()
        .map(|(m, p, _)| (m, p))
        .collect();
    let matrix: BTreeSet<(String, String)> = ACCESS
        .iter()
        .map(|a| (a.method.to_owned(), a.path.to_owned()))
        .collect();
    assert_eq!(matrix.len(), ACCESS.len(), "a route twice in ACCESS");
    let undocumented: Vec<_> = matrix.difference(&documented).collect();
    let unlisted: Vec<_> = documented.difference(&matrix).collect();
    assert!(
        undocumented.is_empty(),
        "in ACCESS but not served/documented: {undocumented:?}"
    );
    assert!(
        unlisted.is_empty(),
        "served but missing from ACCESS: {unlisted:?}"
    );

    for (method, path, op) in operations(&doc) {
        let entry = ACCESS
            .iter()
            .find(|a| a.method == method && a.path == path)
            .unwrap();
        let roles: Vec<&str> = op["x-roles"]
            .as_array()
            .unwrap_or_else(|| panic!("{method} {path} has no x-roles: {op}"))
            .iter()
            .map(|r| r.as_str().unwrap())
            .collect();
        assert_eq!(roles, role_names(entry.access), "{method} {path}");
        assert!(op["responses"].is_object(), "{method} {path}");
        match entry.access {
            Access::Public => assert!(op.get("security").is_none(), "{method} {path}"),
            Access::Roles(_) => assert!(op["security"].is_array(), "{method} {path}: {op}"),
        }
    }
}

#[tokio::test]
async fn every_route_as_every_role_and_as_nobody() {
    let app = spawn_app().await;
    let mut users: Vec<(Role, TestUser)> = Vec::new();
    for role in Role::ALL {
        users.push((role, app.user(role).await));
    }
    let f = fixtures(&app, &users[0].1).await;

    // The router's own 404 (no such route) has no detail; a handler's names what is missing.
    let fallback = crate::helpers::problem(app.get("/api/no-such-route").await, 404).await;
    assert_eq!(fallback["title"], "Not found");
    assert!(fallback.get("detail").is_none(), "{fallback}");

    let mut calls = 0;
    for entry in ACCESS {
        let url = app.url(&f.fill(entry.path));
        let mut callers: Vec<(Option<Role>, &reqwest::Client)> = vec![(None, &app.anon)];
        callers.extend(users.iter().map(|(r, u)| (Some(*r), &u.client)));
        for (role, client) in callers {
            let request = match entry.method {
                "GET" => client.get(&url),
                "POST" => client.post(&url).json(&json!({})),
                "PUT" => client.put(&url).json(&json!({})),
                "PATCH" => client.patch(&url).json(&json!({})),
                "DELETE" => client.delete(&url),
                other => panic!("method {other}"),
            };
            let response = request.send().await.unwrap();
            calls += 1;
            let status = response.status().as_u16();
            let content_type = response
                .headers()
                .get("content-type")
                .map(|v| v.to_str().unwrap().to_owned())
                .unwrap_or_default();
            let who = role.map_or("nobody", |r| r.as_str());
            let what = format!("{} {} as {who}", entry.method, entry.path);
            // An event stream: its status is enough (the body runs until the job's end).
            let text = if entry.path.ends_with("/events") && status == 200 {
                String::new()
            } else {
                response.text().await.unwrap()
            };
            let body: Value = serde_json::from_str(&text).unwrap_or(Value::Null);
            let short = &text[..text.len().min(300)];
            assert!(status < 500, "{what}: {status} {short}");
            if status >= 400 {
                assert_eq!(
                    content_type, "application/problem+json",
                    "{what}: {status} {short}"
                );
            }
            assert_ne!(status, 405, "{what}: the router has no such method");
            match (entry.access, role) {
                (Access::Roles(_), None) => {
                    assert_eq!(status, 401, "{what}: {short}");
                    assert_eq!(body["title"], "Unauthenticated", "{what}");
                }
                (Access::Roles(allowed), Some(role)) if !allowed.contains(&role) => {
                    assert_eq!(status, 403, "{what}: {short}");
                    assert_eq!(body["title"], "Forbidden", "{what}");
                }
                _ => {
                    assert!(status != 401 && status != 403, "{what}: {status} {short}");
                    if status == 404 {
                        assert_eq!(body["title"], "Not found", "{what}: {short}");
                        assert!(
                            body["detail"]
                                .as_str()
                                .is_some_and(|d| d.contains("not found")),
                            "{what}: the router's fallback, not the route: {short}"
                        );
                    }
                }
            }
        }
    }
    assert_eq!(calls, ACCESS.len() * 5);
}
