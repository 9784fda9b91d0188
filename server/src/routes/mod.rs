//! HTTP handlers, one module per resource; the router that collects them with their OpenAPI
//! annotations; and [`ACCESS`], who may call what.

pub mod auth;
pub mod bench_profiles;
pub mod datasets;
pub mod download;
pub use download::{csv_response, file_response};
pub mod estimators;
pub mod events;
pub mod extract;
pub mod fleet;
pub mod health;
pub mod jobs;
pub mod leakage_tests;
pub mod logs;
pub mod openapi;
pub mod pump_types;
pub mod pumps;
pub mod simulate;
pub mod step_tests;
pub mod subscriptions;
pub mod tokens;
pub mod upload;
pub mod users;

use utoipa::OpenApi as _;
use utoipa_axum::{router::OpenApiRouter, routes};

use crate::{
    auth::{self as a, Access as _},
    domain::Role,
    error::ApiError,
    state::AppState,
};

/// Every route, documented: the API under `/api` and `/healthz`.
pub fn api() -> OpenApiRouter<AppState> {
    let api = OpenApiRouter::new()
        .routes(routes!(openapi::openapi_json))
        .routes(routes!(auth::login))
        .routes(routes!(auth::logout))
        .routes(routes!(auth::me))
        .routes(routes!(tokens::list, tokens::create))
        .routes(routes!(tokens::revoke))
        .routes(routes!(users::list, users::create))
        .routes(routes!(users::update))
        .routes(routes!(pump_types::list, pump_types::create))
        .routes(routes!(pump_types::get, pump_types::update))
        .routes(routes!(pump_types::activate))
        .routes(routes!(bench_profiles::list, bench_profiles::create))
        .routes(routes!(bench_profiles::get, bench_profiles::update))
        .routes(routes!(bench_profiles::versions))
        .routes(routes!(bench_profiles::archive))
        .routes(routes!(bench_profiles::restore))
        .routes(routes!(pumps::list, pumps::create))
        .routes(routes!(pumps::get, pumps::update))
        .routes(routes!(pumps::archive))
        .routes(routes!(pumps::restore))
        .routes(routes!(pumps::history))
        .routes(routes!(pumps::history_csv))
        .routes(routes!(step_tests::list, step_tests::upload))
        .routes(routes!(step_tests::get))
        .routes(routes!(step_tests::assessments))
        .routes(routes!(step_tests::channels))
        .routes(routes!(step_tests::spectra))
        .routes(routes!(step_tests::steps))
        .routes(routes!(step_tests::simulated))
        .routes(routes!(step_tests::file))
        .routes(routes!(logs::inspect))
        .routes(routes!(leakage_tests::upload))
        .routes(routes!(leakage_tests::get))
        .routes(routes!(leakage_tests::file))
        .routes(routes!(estimators::list, estimators::import))
        .routes(routes!(estimators::get))
        .routes(routes!(estimators::artifact))
        .routes(routes!(datasets::list))
        .routes(routes!(jobs::list, jobs::create))
        .routes(routes!(jobs::get))
        .routes(routes!(jobs::cancel))
        .routes(routes!(jobs::events))
        .routes(routes!(fleet::fleet))
        .routes(routes!(fleet::fleet_csv))
        .routes(routes!(fleet::fleet_summary))
        .routes(routes!(simulate::simulate))
        .routes(routes!(events::list))
        .routes(routes!(events::acknowledge))
        .routes(routes!(subscriptions::list, subscriptions::create))
        .routes(routes!(subscriptions::get, subscriptions::delete))
        .routes(routes!(subscriptions::pause))
        .routes(routes!(subscriptions::test))
        .routes(routes!(subscriptions::deliveries))
        .fallback(api_not_found);
    OpenApiRouter::with_openapi(openapi::ApiDoc::openapi())
        .routes(routes!(health::healthz))
        .nest("/api", api)
}

/// Who may call a route.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// Anyone, signed in or not.
    Public,
    /// A signed-in user with one of these roles.
    Roles(&'static [Role]),
}

/// One row of the access matrix.
#[derive(Debug, Clone, Copy)]
pub struct RouteAccess {
    pub method: &'static str,
    /// As in the OpenAPI document (`/api/pumps/{id}`).
    pub path: &'static str,
    pub access: Access,
}

const fn r(method: &'static str, path: &'static str, roles: &'static [Role]) -> RouteAccess {
    RouteAccess {
        method,
        path,
        access: Access::Roles(roles),
    }
}

const fn public(method: &'static str, path: &'static str) -> RouteAccess {
    RouteAccess {
        method,
        path,
        access: Access::Public,
    }
}

const VIEW: &[Role] = a::View::ROLES;
const UPLOAD: &[Role] = a::Upload::ROLES;
const CREATE_PUMPS: &[Role] = a::CreatePumps::ROLES;
const EDIT_PUMPS: &[Role] = a::EditPumps::ROLES;
const EXPORT: &[Role] = a::Export::ROLES;
const ENGINEERING: &[Role] = a::Engineering::ROLES;
const ADMIN: &[Role] = a::Admin::ROLES;
const ALERTS: &[Role] = a::Alerts::ROLES;

/// The access matrix: every route and who may call it. The handlers enforce it (their
/// `Authorized<…>` extractors); the API tests walk it against the OpenAPI document, so a route
/// missing here fails them.
pub const ACCESS: &[RouteAccess] = &[
    public("GET", "/healthz"),
    public("GET", "/api/openapi.json"),
    public("POST", "/api/auth/login"),
    r("POST", "/api/auth/logout", VIEW),
    r("GET", "/api/auth/me", VIEW),
    r("GET", "/api/tokens", VIEW),
    r("POST", "/api/tokens", VIEW),
    r("DELETE", "/api/tokens/{id}", VIEW),
    r("GET", "/api/users", ADMIN),
    r("POST", "/api/users", ADMIN),
    r("PATCH", "/api/users/{id}", ADMIN),
    r("GET", "/api/pump-types", VIEW),
    r("POST", "/api/pump-types", ENGINEERING),
    r("GET", "/api/pump-types/{id}", VIEW),
    r("PUT", "/api/pump-types/{id}", ENGINEERING),
    r("POST", "/api/pump-types/{id}/activate", ENGINEERING),
    r("GET", "/api/bench-profiles", VIEW),
    r("POST", "/api/bench-profiles", ENGINEERING),
    r("GET", "/api/bench-profiles/{id}", VIEW),
    r("PUT", "/api/bench-profiles/{id}", ENGINEERING),
    r("GET", "/api/bench-profiles/{id}/versions", VIEW),
    r("POST", "/api/bench-profiles/{id}/archive", ENGINEERING),
    r("POST", "/api/bench-profiles/{id}/restore", ENGINEERING),
    r("GET", "/api/pumps", VIEW),
    r("POST", "/api/pumps", CREATE_PUMPS),
    r("GET", "/api/pumps/{id}", VIEW),
    r("PATCH", "/api/pumps/{id}", EDIT_PUMPS),
    r("POST", "/api/pumps/{id}/archive", EDIT_PUMPS),
    r("POST", "/api/pumps/{id}/restore", EDIT_PUMPS),
    r("GET", "/api/pumps/{id}/history", VIEW),
    r("GET", "/api/pumps/{id}/history.csv", EXPORT),
    r("GET", "/api/tests", VIEW),
    r("POST", "/api/tests", UPLOAD),
    r("GET", "/api/tests/{id}", VIEW),
    r("GET", "/api/tests/{id}/assessments", VIEW),
    r("GET", "/api/tests/{id}/channels", VIEW),
    r("GET", "/api/tests/{id}/spectra", VIEW),
    r("GET", "/api/tests/{id}/steps", VIEW),
    r("GET", "/api/tests/{id}/simulated", VIEW),
    r("GET", "/api/tests/{id}/file", VIEW),
    r("POST", "/api/logs/inspect", UPLOAD),
    r("POST", "/api/leakage-tests", UPLOAD),
    r("GET", "/api/leakage-tests/{id}", VIEW),
    r("GET", "/api/leakage-tests/{id}/file", VIEW),
    r("GET", "/api/estimators", VIEW),
    r("POST", "/api/estimators", ENGINEERING),
    r("GET", "/api/estimators/{id}", VIEW),
    r("GET", "/api/estimators/{id}/artifact", VIEW),
    r("GET", "/api/datasets", VIEW),
    r("GET", "/api/jobs", VIEW),
    r("POST", "/api/jobs", ENGINEERING),
    r("GET", "/api/jobs/{id}", VIEW),
    r("POST", "/api/jobs/{id}/cancel", ENGINEERING),
    r("GET", "/api/jobs/{id}/events", VIEW),
    r("GET", "/api/fleet", VIEW),
    r("GET", "/api/fleet.csv", EXPORT),
    r("GET", "/api/fleet/summary", VIEW),
    r("POST", "/api/simulate", VIEW),
    r("GET", "/api/events", VIEW),
    r("POST", "/api/events/{id}/acknowledge", VIEW),
    r("GET", "/api/subscriptions", ALERTS),
    r("POST", "/api/subscriptions", ALERTS),
    r("GET", "/api/subscriptions/{id}", ALERTS),
    r("DELETE", "/api/subscriptions/{id}", ALERTS),
    r("POST", "/api/subscriptions/{id}/pause", ALERTS),
    r("POST", "/api/subscriptions/{id}/test", ALERTS),
    r("GET", "/api/subscriptions/{id}/deliveries", ALERTS),
];

/// The longest name of a token, pump type, bench profile or site, characters (as sent, so that
/// the OpenAPI document's `maxLength` is the rule; at least one that is not a space).
pub const MAX_NAME_CHARS: usize = 100;

/// A name member checked against [`MAX_NAME_CHARS`] as sent, then trimmed.
pub fn checked_name<'a>(field: &str, raw: &'a str) -> Result<&'a str, ApiError> {
    let name = raw.trim();
    if name.is_empty() || raw.chars().count() > MAX_NAME_CHARS {
        return Err(ApiError::validation(field, "must be 1–100 characters"));
    }
    Ok(name)
}

/// Fallback for unknown `/api/...` paths: a problem+json 404 rather than the frontend page.
pub async fn api_not_found() -> ApiError {
    ApiError::NotFound
}
