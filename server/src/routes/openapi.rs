//! `GET /api/openapi.json`: the OpenAPI 3.1 document, generated from the handlers' annotations
//! as the router is built (so a route cannot be served without being documented), with each
//! operation's roles (`x-roles`, from [`super::ACCESS`]) and security schemes added.
//!
//! What utoipa cannot say is said by [`to_json`], on the document's JSON, for every operation
//! at once (so that a handler's annotation cannot forget it): error answers are
//! `application/problem+json`; every operation may answer a 5XX problem; an internally tagged
//! `oneOf` (`JobRequest`) becomes one object schema per variant with a `discriminator` (utoipa's
//! `allOf` of a closed variant and its tag admits no value at all); the SSE stream's events are
//! objects of `event` and `data`.

use axum::{Extension, Json};
use serde_json::{Value, json};
use std::sync::Arc;
use utoipa::{
    Modify, OpenApi,
    openapi::{
        self,
        security::{
            ApiKey, ApiKeyValue, Http, HttpAuthScheme, SecurityRequirement, SecurityScheme,
        },
    },
};

use super::{ACCESS, Access};

#[derive(Debug, OpenApi)]
#[openapi(
    info(
        title = "PumpWatch",
        description = "Case-drain leakage of load-sensing axial piston pumps from step tests. \
                       SI units in every field (the unit is in its name); errors are \
                       application/problem+json (RFC 9457). Text may not contain U+0000 \
                       (NUL): a JSON string or member name, a query parameter or a text field \
                       of an upload form that holds one is refused with a 422 whose `field` \
                       names it.",
    ),
    modifiers(&Security),
    components(schemas(
        pumpwatch_wire::jobs::JobProgress,
        pumpwatch_wire::alerts::WebhookBody,
        pumpwatch_wire::alerts::AlertEvent,
    )),
    tags(
        (name = "auth"), (name = "tokens"), (name = "users"), (name = "pump types"), (name = "bench profiles"),
        (name = "pumps"), (name = "tests"), (name = "leakage tests"), (name = "estimators"),
        (name = "jobs"), (name = "fleet"), (name = "alerts"), (name = "model"), (name = "service"),
    )
)]
pub struct ApiDoc;

struct Security;

impl Modify for Security {
    fn modify(&self, doc: &mut openapi::OpenApi) {
        let components = doc.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "session",
            SecurityScheme::ApiKey(ApiKey::Cookie(ApiKeyValue::new(
                crate::auth::SESSION_COOKIE,
            ))),
        );
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(Http::new(HttpAuthScheme::Bearer)),
        );
    }
}

/// Add each operation's roles and security requirements from the access table.
pub fn annotate(doc: &mut openapi::OpenApi) {
    for (path, item) in doc.paths.paths.iter_mut() {
        for (method, op) in [
            ("GET", item.get.as_mut()),
            ("POST", item.post.as_mut()),
            ("PUT", item.put.as_mut()),
            ("PATCH", item.patch.as_mut()),
            ("DELETE", item.delete.as_mut()),
        ] {
            let Some(op) = op else { continue };
            let Some(entry) = ACCESS.iter().find(|a| a.method == method && a.path == path) else {
                continue;
            };
            let roles: Vec<&str> = match entry.access {
                Access::Public => Vec::new(),
                Access::Roles(roles) => roles.iter().map(|r| r.as_str()).collect(),
            };
            let ext: openapi::extensions::Extensions =
                [("x-roles".to_owned(), serde_json::json!(roles))]
                    .into_iter()
                    .collect();
            match &mut op.extensions {
                Some(e) => e.merge(ext),
                None => op.extensions = Some(ext),
            }
            if matches!(entry.access, Access::Roles(_)) {
                op.security = Some(vec![
                    SecurityRequirement::new("session", Vec::<String>::new()),
                    SecurityRequirement::new("bearer", Vec::<String>::new()),
                ]);
            }
        }
    }
}

/// The document as JSON (built once at startup).
#[derive(Debug, Clone)]
pub struct Document(pub Arc<serde_json::Value>);

/// The OpenAPI 3.1 document of this API.
#[utoipa::path(get, path = "/openapi.json", tag = "service",
    responses((status = 200, content_type = "application/json", body = Object)))]
pub async fn openapi_json(Extension(doc): Extension<Document>) -> Json<serde_json::Value> {
    Json((*doc.0).clone())
}

/// The document as the API serves it (see the module).
pub fn to_json(doc: &openapi::OpenApi) -> serde_json::Value {
    let mut doc = serde_json::to_value(doc).expect("the OpenAPI document serialises");
    problem_responses(&mut doc);
    tagged_one_ofs(&mut doc);
    event_stream(&mut doc);
    body_bounds(&mut doc);
    links(&mut doc);
    webhooks(&mut doc);
    doc
}

/// The webhook a subscription receives (OpenAPI 3.1 `webhooks`): its body and the headers
/// that sign it (`crate::alerts::signature`; docs/service.md says how to verify them).
fn webhooks(doc: &mut Value) {
    use crate::alerts::signature::{DELIVERY_HEADER, SIGNATURE_HEADER, TIMESTAMP_HEADER};
    let header = |name: &str, description: &str| {
        json!({"name": name, "in": "header", "required": true, "description": description,
               "schema": {"type": "string"}})
    };
    doc["webhooks"] = json!({
        "alert": {
            "post": {
                "operationId": "alert_webhook",
                "summary": "An alert to a webhook subscription: an event, a day's digest, or a test",
                "tags": ["alerts"],
                "parameters": [
                    header(DELIVERY_HEADER, "The idempotency key (as `delivery` in the body): the same on every attempt of one message; act once per key."),
                    header(TIMESTAMP_HEADER, "Unix seconds of this attempt."),
                    header(SIGNATURE_HEADER, "`sha256=` and the hex HMAC-SHA256, keyed by the subscription's secret, of the timestamp, `.`, and the body's bytes."),
                ],
                "requestBody": {
                    "required": true,
                    "content": {"application/json": {"schema": {"$ref": "#/components/schemas/WebhookBody"}}}
                },
                "responses": {
                    "2XX": {"description": "Delivered: not sent again."},
                    "4XX": {"description": "Refused (408, 425 and 429 excepted): marked failed, not retried."},
                    "5XX": {"description": "Retried with backoff (as are 408, 425, 429, timeouts and refused connections) for a day, then marked failed."}
                }
            }
        }
    });
}

/// A text with a character that is not a space (anchored, so that generators which match a
/// pattern whole read it as validators do).
const NOT_BLANK: &str = "^[\\s\\S]*\\S[\\s\\S]*$";

/// Bounds of body members, from the constants their handlers check them with: (schema,
/// member, schema keywords).
fn bounds() -> Vec<(&'static str, &'static str, Value)> {
    use crate::{auth::password, domain::Serial, routes::MAX_NAME_CHARS, routes::simulate};
    // Names and serials are trimmed, and must keep a character that is not a space.
    let name = json!({"minLength": 1, "maxLength": MAX_NAME_CHARS, "pattern": NOT_BLANK});
    let password = json!({"minLength": password::MIN_LEN});
    vec![
        ("NewToken", "name", name.clone()),
        ("PumpTypeBody", "name", name.clone()),
        ("ProfileBody", "name", name.clone()),
        ("ProfileBody", "read_options", read_options_schema()),
        ("PumpBody", "site", name.clone()),
        ("PumpChange", "site", name.clone()),
        (
            "PumpBody",
            "serial",
            json!({"minLength": 1, "maxLength": Serial::MAX_CHARS, "pattern": NOT_BLANK}),
        ),
        ("NewSubscription", "name", name.clone()),
        ("NewSubscription", "site", name),
        (
            "NewSubscription",
            "target",
            json!({"minLength": 1, "maxLength": crate::routes::subscriptions::MAX_TARGET_CHARS}),
        ),
        (
            "NewSubscription",
            "secret",
            json!({"minLength": crate::routes::subscriptions::MIN_SECRET_CHARS,
                   "maxLength": crate::routes::subscriptions::MAX_SECRET_CHARS}),
        ),
        (
            "Acknowledge",
            "note",
            json!({"maxLength": crate::routes::events::MAX_NOTE_CHARS}),
        ),
        ("NewUser", "password", password.clone()),
        ("UserChange", "password", password),
        (
            "SimulateRequest",
            "points",
            json!({"minimum": 2, "maximum": simulate::MAX_POINTS}),
        ),
        (
            "InspectForm",
            "points",
            json!({"minimum": 2, "maximum": simulate::MAX_POINTS}),
        ),
    ]
}

/// A bench profile's read options: an object of the reader's own members (named by what it
/// serialises, so the two cannot drift), no others.
fn read_options_schema() -> Value {
    let defaults = serde_json::to_value(pumpwatch_core::log::ReadOptions::default())
        .expect("read options serialise");
    // Each member's own shape is the reader's (docs/logs.md); any JSON type is passed to it.
    let any =
        json!({"type": ["object", "array", "string", "number", "integer", "boolean", "null"]});
    let properties: serde_json::Map<String, Value> = defaults
        .as_object()
        .map(|members| members.keys().map(|k| (k.clone(), any.clone())).collect())
        .unwrap_or_default();
    json!({"type": "object", "properties": properties, "additionalProperties": false})
}

fn body_bounds(doc: &mut Value) {
    // A multipart form takes its named fields only: the upload reader refuses any other.
    if let Some(schemas) = doc["components"]["schemas"].as_object_mut() {
        for (name, schema) in schemas.iter_mut() {
            if name.ends_with("Form") && schema.get("properties").is_some() {
                schema["additionalProperties"] = json!(false);
            }
        }
    }
    for (schema, member, keywords) in bounds() {
        let Some(target) = doc
            .pointer_mut(&format!("/components/schemas/{schema}/properties/{member}"))
            .and_then(Value::as_object_mut)
        else {
            continue;
        };
        if let Some(keywords) = keywords.as_object() {
            for (k, v) in keywords {
                target.insert(k.clone(), v.clone());
            }
        }
    }
}

/// OpenAPI links from each `POST` that creates a resource (201 with an `id`) to the operations
/// on it (`…/{id}…`), so that clients and test tools can follow what they made.
fn links(doc: &mut Value) {
    let Some(paths) = doc["paths"].as_object().cloned() else {
        return;
    };
    for (collection, item) in &paths {
        if item.pointer("/post/responses/201").is_none() {
            continue;
        }
        let prefix = format!("{collection}/{{id}}");
        let mut links = serde_json::Map::new();
        for (path, other) in &paths {
            if !(path == &prefix || path.starts_with(&format!("{prefix}/"))) {
                continue;
            }
            let Some(other) = other.as_object() else {
                continue;
            };
            for op in other.values() {
                if let Some(id) = op.get("operationId").and_then(Value::as_str) {
                    links.insert(
                        id.to_owned(),
                        json!({"operationId": id, "parameters": {"id": "$response.body#/id"}}),
                    );
                }
            }
        }
        if !links.is_empty()
            && let Some(created) = doc.pointer_mut(&format!(
                "/paths/{}/post/responses/201",
                collection.replace('~', "~0").replace('/', "~1")
            ))
        {
            created["links"] = Value::Object(links);
        }
    }
}

const PROBLEM: &str = "application/problem+json";

/// Error answers (4xx, 5xx) are problem+json, and every operation documents a 5XX.
fn problem_responses(doc: &mut Value) {
    let Some(paths) = doc["paths"].as_object_mut() else {
        return;
    };
    for item in paths.values_mut() {
        let Some(item) = item.as_object_mut() else {
            continue;
        };
        for op in item.values_mut() {
            let Some(responses) = op.get_mut("responses").and_then(Value::as_object_mut) else {
                continue;
            };
            for (status, response) in responses.iter_mut() {
                if !(status.starts_with('4') || status.starts_with('5')) {
                    continue;
                }
                if let Some(content) = response.get_mut("content").and_then(Value::as_object_mut)
                    && let Some(json) = content.remove("application/json")
                {
                    content.insert(PROBLEM.to_owned(), json);
                }
            }
            responses.entry("5XX").or_insert_with(|| {
                json!({
                    "description": "the server failed (logged), or the request took longer than \
                                    its limit (503)",
                    "content": {PROBLEM: {"schema": {"$ref": "#/components/schemas/Problem"}}}
                })
            });
        }
    }
}

/// utoipa writes a `#[serde(tag = "kind")]` enum as `oneOf: [{allOf: [{$ref: Variant},
/// {properties: {kind: {enum: [name]}}}]}, …]`; with `additionalProperties: false` on the variant
/// nothing satisfies such an `allOf`. Each variant becomes its own schema (`{Enum}_{name}`: the
/// variant's properties and `kind`), and the enum a `oneOf` of them with a `discriminator`.
fn tagged_one_ofs(doc: &mut Value) {
    let Some(schemas) = doc["components"]["schemas"].as_object().cloned() else {
        return;
    };
    let mut added = serde_json::Map::new();
    let mut replaced = serde_json::Map::new();
    for (name, schema) in &schemas {
        let Some(variants) = schema.get("oneOf").and_then(Value::as_array) else {
            continue;
        };
        let mut refs = Vec::new();
        let mut mapping = serde_json::Map::new();
        let mut tag_name = None;
        let mut variant_schemas = serde_json::Map::new();
        for variant in variants {
            let Some([base, tag]) = variant
                .get("allOf")
                .and_then(Value::as_array)
                .and_then(|a| <&[Value; 2]>::try_from(a.as_slice()).ok())
            else {
                break;
            };
            let Some(base) = base
                .get("$ref")
                .and_then(Value::as_str)
                .and_then(|r| r.strip_prefix("#/components/schemas/"))
                .and_then(|r| schemas.get(r))
            else {
                break;
            };
            let Some((tag, value)) = tag["properties"].as_object().and_then(|p| {
                let (tag, schema) = p.iter().next()?;
                Some((tag.clone(), schema["enum"][0].as_str()?.to_owned()))
            }) else {
                break;
            };
            let mut merged = base.clone();
            merged["properties"][&tag] = json!({"type": "string", "enum": [value]});
            let mut required = merged["required"].as_array().cloned().unwrap_or_default();
            required.insert(0, json!(tag));
            merged["required"] = Value::Array(required);
            if let Some(description) = variant.get("description") {
                merged["description"] = description.clone();
            }
            let variant_name = format!("{name}_{value}");
            let reference = format!("#/components/schemas/{variant_name}");
            mapping.insert(value, json!(reference));
            refs.push(json!({"$ref": reference}));
            variant_schemas.insert(variant_name, merged);
            tag_name = Some(tag);
        }
        if refs.len() == variants.len()
            && let Some(tag) = tag_name
        {
            let mut schema = schema.clone();
            schema["oneOf"] = Value::Array(refs);
            schema["discriminator"] = json!({"propertyName": tag, "mapping": mapping});
            replaced.insert(name.clone(), schema);
            added.extend(variant_schemas);
        }
    }
    if let Some(schemas) = doc["components"]["schemas"].as_object_mut() {
        schemas.extend(replaced);
        schemas.extend(added);
    }
}

/// The events of `GET /api/jobs/{id}/events`: `progress` with a [`JobProgress`], `end` with the
/// whole job, `error` with a sentence; the data is JSON text.
///
/// [`JobProgress`]: pumpwatch_wire::jobs::JobProgress
fn event_stream(doc: &mut Value) {
    let event = |name: &str, data: Value| {
        json!({
            "type": "object",
            "required": ["event", "data"],
            "properties": {"event": {"type": "string", "enum": [name]}, "data": data}
        })
    };
    // `contentSchema` would say it in JSON Schema, but OpenAPI readers (utoipa's among them)
    // refuse it there: the description names the schema.
    let json_of = |schema: &str| {
        json!({
            "type": "string",
            "contentMediaType": "application/json",
            "description": format!("a {schema} as JSON text (#/components/schemas/{schema})")
        })
    };
    let schema = json!({"oneOf": [
        event("progress", json_of("JobProgress")),
        event("end", json_of("Job")),
        event("error", json!({"type": "string"})),
    ]});
    if let Some(content) = doc.pointer_mut(
        "/paths/~1api~1jobs~1{id}~1events/get/responses/200/content/text~1event-stream",
    ) {
        content["schema"] = schema;
    }
}

/// The schema of a string parameter that takes one of `values`: give it the list its handler
/// checks against, so the document and the check cannot drift apart.
pub fn one_of(values: &[&str]) -> openapi::schema::Object {
    openapi::schema::ObjectBuilder::new()
        .schema_type(openapi::schema::Type::String)
        .enum_values(Some(values.iter().copied()))
        .build()
}

/// The schema of an integer parameter in `min..=max` (`max` none: unbounded), from the bounds
/// its handler checks.
pub fn integer(min: i64, max: Option<i64>) -> openapi::schema::Object {
    openapi::schema::ObjectBuilder::new()
        .schema_type(openapi::schema::Type::Integer)
        .minimum(Some(min as f64))
        .maximum(max.map(|m| m as f64))
        .build()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn document() -> Value {
        let (_, mut doc) = crate::routes::api().split_for_parts();
        annotate(&mut doc);
        to_json(&doc)
    }

    #[test]
    fn errors_are_problems_and_every_operation_has_a_5xx() {
        let doc = document();
        for (path, item) in doc["paths"].as_object().unwrap() {
            for (method, op) in item.as_object().unwrap() {
                let responses = op["responses"].as_object().unwrap();
                assert!(responses.contains_key("5XX"), "{method} {path}");
                for (status, response) in responses {
                    if status.starts_with('4') || status.starts_with('5') {
                        let content = response["content"].as_object().unwrap();
                        assert!(content.contains_key(PROBLEM), "{method} {path} {status}");
                        assert!(!content.contains_key("application/json"));
                    }
                }
            }
        }
    }

    #[test]
    fn job_requests_are_closed_objects_told_apart_by_kind() {
        let doc = document();
        let request = &doc["components"]["schemas"]["JobRequest"];
        assert_eq!(request["discriminator"]["propertyName"], "kind");
        let variants = request["oneOf"].as_array().unwrap();
        assert_eq!(variants.len(), 8);
        let train = &doc["components"]["schemas"]["JobRequest_train"];
        assert_eq!(train["properties"]["kind"]["enum"], json!(["train"]));
        assert_eq!(train["required"][0], "kind");
        assert_eq!(train["additionalProperties"], false);
        assert!(train["properties"]["dataset_id"].is_object());
    }

    #[test]
    fn parameters_carry_the_lists_and_ranges_the_handlers_check() {
        let doc = document();
        let param = |path: &str, name: &str| {
            doc["paths"][path]["get"]["parameters"]
                .as_array()
                .unwrap()
                .iter()
                .find(|p| p["name"] == name)
                .unwrap()["schema"]
                .clone()
        };
        assert_eq!(
            param("/api/pumps", "sort")["enum"],
            json!([
                "serial",
                "site",
                "type",
                "status",
                "leakage",
                "last_test",
                "projected"
            ])
        );
        // The fleet's pages, snapshots and cursors, and its summaries.
        assert_eq!(
            param("/api/fleet", "sort")["enum"],
            param("/api/pumps", "sort")["enum"]
        );
        assert_eq!(param("/api/fleet", "per_page")["maximum"], 10000.0);
        assert!(
            param("/api/fleet", "cursor")["type"]
                .to_string()
                .contains("string")
        );
        assert!(
            param("/api/fleet", "snapshot")["type"]
                .to_string()
                .contains("string")
        );
        assert!(
            param("/api/fleet.csv", "cursor")["type"]
                .to_string()
                .contains("string")
        );
        assert_eq!(
            param("/api/fleet/summary", "horizon_days")["maximum"],
            3650.0
        );
        assert_eq!(param("/api/fleet/summary", "worst")["maximum"], 50.0);
        let summary = &doc["paths"]["/api/fleet/summary"]["get"]["responses"]["200"];
        assert_eq!(
            summary["content"]["application/json"]["schema"]["$ref"],
            "#/components/schemas/FleetSummary"
        );
        for member in ["snapshot", "next_cursor"] {
            assert!(
                doc["components"]["schemas"]["Fleet"]["properties"][member].is_object(),
                "Fleet.{member}"
            );
        }
        for schema in ["GroupSummary", "PumpBrief", "HistogramBin"] {
            assert!(doc["components"]["schemas"][schema].is_object(), "{schema}");
        }
        assert_eq!(param("/api/tests/{id}/channels", "points")["minimum"], 2.0);
        assert_eq!(
            param("/api/tests/{id}/channels", "points")["maximum"],
            20000.0
        );
        assert_eq!(
            param("/api/jobs", "kind")["enum"],
            json!(crate::jobs::KINDS)
        );
        let schemas = &doc["components"]["schemas"];
        assert_eq!(
            schemas["NewUser"]["properties"]["password"]["minLength"],
            crate::auth::password::MIN_LEN
        );
        let created = &doc["paths"]["/api/pumps"]["post"]["responses"]["201"]["links"];
        assert!(created.as_object().unwrap().len() >= 5, "{created}");
    }
}
