//! `/api/bench-profiles`: how a bench's exports are read — listed and read by everyone signed
//! in, created, edited (each edit a new version, the old ones kept), archived and restored by
//! engineers and admins. An upload or an inspection names one (`profile` in the form).

use axum::{Json, extract::State, http::StatusCode};
use serde::Deserialize;

use crate::{
    auth::{Authorized, Engineering, View},
    db::{self, bench_profiles::Filing},
    domain::time,
    error::{ApiError, Problem},
    routes::extract::{JsonObject, Path, Query},
    state::AppState,
};

pub use pumpwatch_wire::profiles::{BenchProfile, ProfileBody, ProfileUsed, ProfileVersion};

fn body_of(json: &str) -> Result<ProfileBody, ApiError> {
    serde_json::from_str(json).map_err(|e| ApiError::Internal(e.into()))
}

pub fn view(row: db::bench_profiles::ProfileRow) -> Result<BenchProfile, ApiError> {
    Ok(BenchProfile {
        id: row.id,
        version: row.version,
        archived_at: row.archived_at,
        created_at: row.created_at,
        updated_at: row.updated_at,
        updated_by: row.updated_by,
        profile: body_of(&row.profile_json)?,
    })
}

/// A profile body checked: its name trimmed, the site's too, numbers in range, the pump type
/// there; the JSON to store.
async fn checked(
    state: &AppState,
    mut body: ProfileBody,
) -> Result<(ProfileBody, String), ApiError> {
    body.name = crate::routes::checked_name("name", &body.name)?.to_owned();
    body.site = body
        .site
        .map(|s| s.trim().to_owned())
        .filter(|s| !s.is_empty());
    if body.site.as_ref().is_some_and(|s| s.chars().count() > 100) {
        return Err(ApiError::validation(
            "site",
            "must be at most 100 characters",
        ));
    }
    if let Some(id) = body.pump_type_id
        && db::pump_types::find(&state.db, id).await?.is_none()
    {
        return Err(ApiError::validation(
            "pump_type_id",
            format!("no pump type {id}"),
        ));
    }
    if let Some(t) = body.oil_temperature_c
        && !(t.is_finite() && (-40.0..=150.0).contains(&t))
    {
        return Err(ApiError::validation(
            "oil_temperature_c",
            format!("must be a number from -40 to 150 °C, got {t}"),
        ));
    }
    if let Some(n) = body.speed_rpm
        && !(n.is_finite() && n > 0.0)
    {
        return Err(ApiError::validation(
            "speed_rpm",
            format!("must be a positive number in rev/min, got {n}"),
        ));
    }
    let o = &body.read_options;
    for (field, rate) in [
        ("read_options.sample_rate_hz", o.sample_rate_hz),
        (
            "read_options.fallback_sample_rate_hz",
            o.fallback_sample_rate_hz,
        ),
    ] {
        if let Some(r) = rate
            && !(r.is_finite() && r > 0.0)
        {
            return Err(ApiError::validation(
                field,
                format!("must be a positive number in Hz, got {r}"),
            ));
        }
    }
    if o.block == Some(0) {
        return Err(ApiError::validation(
            "read_options.block",
            "blocks are numbered from 1",
        ));
    }
    let json = serde_json::to_string(&body).map_err(|e| ApiError::Internal(e.into()))?;
    Ok((body, json))
}

fn taken(name: &str) -> ApiError {
    ApiError::conflict("name", format!("a bench profile {name:?} exists"))
}

/// Which profiles to list.
#[derive(Debug, Clone, Default, Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct ProfileQuery {
    /// Archived profiles too.
    #[serde(default)]
    pub include_archived: bool,
    /// Only the profiles of this site.
    pub site: Option<String>,
    /// Only the profiles of this pump type.
    pub pump_type_id: Option<i64>,
}

/// The bench profiles by name (not the archived ones unless asked).
#[utoipa::path(get, path = "/bench-profiles", tag = "bench profiles", params(ProfileQuery),
    responses((status = 200, body = Vec<BenchProfile>), (status = "4XX", body = Problem)))]
pub async fn list(
    State(state): State<AppState>,
    _: Authorized<View>,
    Query(q): Query<ProfileQuery>,
) -> Result<Json<Vec<BenchProfile>>, ApiError> {
    let mut out = Vec::new();
    for row in db::bench_profiles::list(&state.db, q.include_archived).await? {
        let p = view(row)?;
        let site_ok = q
            .site
            .as_deref()
            .is_none_or(|s| p.profile.site.as_deref() == Some(s));
        let type_ok = q
            .pump_type_id
            .is_none_or(|t| p.profile.pump_type_id == Some(t));
        if site_ok && type_ok {
            out.push(p);
        }
    }
    Ok(Json(out))
}

/// A profile at its newest version. The answer is also a profile file for the command line's
/// `--profile FILE`.
#[utoipa::path(get, path = "/bench-profiles/{id}", tag = "bench profiles",
    params(("id" = i64, Path, description = "profile id")),
    responses((status = 200, body = BenchProfile), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn get(
    State(state): State<AppState>,
    _: Authorized<View>,
    Path(id): Path<i64>,
) -> Result<Json<BenchProfile>, ApiError> {
    let row = db::bench_profiles::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("bench profile {id}")))?;
    Ok(Json(view(row)?))
}

/// Create a profile (version 1).
#[utoipa::path(post, path = "/bench-profiles", tag = "bench profiles", request_body = ProfileBody,
    responses((status = 201, body = BenchProfile), (status = 409, body = Problem), (status = "4XX", body = Problem)))]
pub async fn create(
    State(state): State<AppState>,
    who: Authorized<Engineering>,
    JsonObject(body): JsonObject<ProfileBody>,
) -> Result<(StatusCode, Json<BenchProfile>), ApiError> {
    let (body, json) = checked(&state, body).await?;
    let filing = Filing {
        name: &body.name,
        site: body.site.as_deref(),
        pump_type_id: body.pump_type_id,
    };
    let mut tx = state.db.begin().await?;
    let id = db::bench_profiles::insert(&mut tx, &filing)
        .await?
        .ok_or_else(|| taken(&body.name))?;
    db::bench_profiles::insert_version(&mut tx, id, 1, &json, Some(who.user_id())).await?;
    tx.commit().await?;
    let row = db::bench_profiles::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing("bench profile"))?;
    Ok((StatusCode::CREATED, Json(view(row)?)))
}

/// Edit a profile: the body is its new content, saved as the next version (the versions before
/// stay, and tests read with them keep pointing at theirs).
#[utoipa::path(put, path = "/bench-profiles/{id}", tag = "bench profiles", request_body = ProfileBody,
    params(("id" = i64, Path, description = "profile id")),
    responses((status = 200, body = BenchProfile), (status = 404, body = Problem), (status = 409, body = Problem), (status = "4XX", body = Problem)))]
pub async fn update(
    State(state): State<AppState>,
    who: Authorized<Engineering>,
    Path(id): Path<i64>,
    JsonObject(body): JsonObject<ProfileBody>,
) -> Result<Json<BenchProfile>, ApiError> {
    let (body, json) = checked(&state, body).await?;
    let filing = Filing {
        name: &body.name,
        site: body.site.as_deref(),
        pump_type_id: body.pump_type_id,
    };
    let mut tx = state.db.begin().await?;
    let version = match db::bench_profiles::bump(&mut tx, id, &filing).await {
        Ok(Some(v)) => v,
        Ok(None) => return Err(ApiError::missing(format!("bench profile {id}"))),
        Err(e) if db::is_unique_violation(&e) => return Err(taken(&body.name)),
        Err(e) => return Err(e.into()),
    };
    db::bench_profiles::insert_version(&mut tx, id, version, &json, Some(who.user_id())).await?;
    tx.commit().await?;
    let row = db::bench_profiles::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing("bench profile"))?;
    Ok(Json(view(row)?))
}

/// Every version of a profile, oldest first.
#[utoipa::path(get, path = "/bench-profiles/{id}/versions", tag = "bench profiles",
    params(("id" = i64, Path, description = "profile id")),
    responses((status = 200, body = Vec<ProfileVersion>), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn versions(
    State(state): State<AppState>,
    _: Authorized<View>,
    Path(id): Path<i64>,
) -> Result<Json<Vec<ProfileVersion>>, ApiError> {
    let rows = db::bench_profiles::versions(&state.db, id).await?;
    if rows.is_empty() {
        return Err(ApiError::missing(format!("bench profile {id}")));
    }
    rows.into_iter()
        .map(|r| {
            Ok(ProfileVersion {
                version: r.version,
                created_at: r.created_at,
                created_by: r.created_by,
                profile: body_of(&r.profile_json)?,
            })
        })
        .collect::<Result<_, _>>()
        .map(Json)
}

/// Archive a profile: it is no longer offered for uploads, nor accepted by them; its versions
/// stay (restore brings it back).
#[utoipa::path(post, path = "/bench-profiles/{id}/archive", tag = "bench profiles",
    params(("id" = i64, Path, description = "profile id")),
    responses((status = 200, body = BenchProfile), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn archive(
    State(state): State<AppState>,
    _: Authorized<Engineering>,
    Path(id): Path<i64>,
) -> Result<Json<BenchProfile>, ApiError> {
    let old = db::bench_profiles::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("bench profile {id}")))?;
    let at = old.archived_at.unwrap_or_else(time::now_text);
    db::bench_profiles::set_archived(&state.db, id, Some(&at)).await?;
    get_row(&state, id).await
}

#[utoipa::path(post, path = "/bench-profiles/{id}/restore", tag = "bench profiles",
    params(("id" = i64, Path, description = "profile id")),
    responses((status = 200, body = BenchProfile), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn restore(
    State(state): State<AppState>,
    _: Authorized<Engineering>,
    Path(id): Path<i64>,
) -> Result<Json<BenchProfile>, ApiError> {
    if !db::bench_profiles::set_archived(&state.db, id, None).await? {
        return Err(ApiError::missing(format!("bench profile {id}")));
    }
    get_row(&state, id).await
}

async fn get_row(state: &AppState, id: i64) -> Result<Json<BenchProfile>, ApiError> {
    let row = db::bench_profiles::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("bench profile {id}")))?;
    Ok(Json(view(row)?))
}

/// The profile an upload names (`profile` in the form: its id), at its newest version; an
/// unknown or archived one is the field's fault.
pub async fn for_upload(state: &AppState, field: &str) -> Result<BenchProfile, ApiError> {
    let id: i64 = field.trim().parse().map_err(|_| {
        ApiError::validation(
            "profile",
            format!("must be a bench profile's id, got {field:?}"),
        )
    })?;
    let row = db::bench_profiles::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::validation("profile", format!("no bench profile {id}")))?;
    if row.archived_at.is_some() {
        return Err(ApiError::validation(
            "profile",
            format!("bench profile {id} is archived: restore it to read with it"),
        ));
    }
    view(row)
}
