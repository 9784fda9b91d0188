//! `GET /api/openapi.json`: the OpenAPI 3.1 document, generated from the handlers' annotations
//! as the router is built (so a route cannot be served without being documented), with each
//! operation's roles (`x-roles`, from [`super::ACCESS`]) and security schemes added.

use axum::{Extension, Json};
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
                       application/problem+json (RFC 9457).",
    ),
    modifiers(&Security),
    tags(
        (name = "auth"), (name = "tokens"), (name = "users"), (name = "pump types"), (name = "bench profiles"),
        (name = "pumps"), (name = "tests"), (name = "leakage tests"), (name = "estimators"),
        (name = "jobs"), (name = "fleet"), (name = "model"), (name = "service"),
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
