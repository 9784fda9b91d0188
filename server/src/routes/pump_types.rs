//! `/api/pump-types`: parameter sets, default limits, the active estimator.

use axum::{Json, extract::State, http::StatusCode};
use pumpwatch_core::{fleet::HealthLimits, params::PumpParams};
use serde::Deserialize;

use crate::{
    auth::{Authorized, Engineering, View},
    db::{
        self,
        pump_types::{PumpTypeRow, PumpTypeValues},
    },
    error::{ApiError, Problem},
    fleet,
    jobs::{self, JobRequest, reassess::ReassessJob},
    pipeline,
    routes::extract::{JsonObject, Path},
    state::AppState,
};

pub use pumpwatch_wire::{
    fleet::LimitsView,
    pumps::{ActivateRequest, Activated, OilSpec, OilViscosity, PumpType},
};

/// `limits` checked; the error names `{prefix}.{field}`.
pub fn validated_limits(limits: LimitsView, prefix: &str) -> Result<HealthLimits, ApiError> {
    let core = limits.to_core();
    core.validate().map_err(|e| match e {
        pumpwatch_core::fleet::FleetError::BadLimits { field, reason } => {
            ApiError::validation(format!("{prefix}.{field}"), reason)
        }
        other => ApiError::validation(prefix, other.to_string()),
    })?;
    Ok(core)
}

pub fn view(row: PumpTypeRow) -> Result<PumpType, ApiError> {
    let params = pipeline::type_params(&row).map_err(|e| ApiError::Internal(e.into()))?;
    let oil = pipeline::type_oil(&row).map_err(|e| ApiError::Internal(e.into()))?;
    Ok(PumpType {
        id: row.id,
        name: row.name,
        pistons: params.n_pistons,
        rated_speed_rpm: params.shaft_speed_rpm,
        params,
        limits: LimitsView {
            reference_pressure_pa: row.reference_pressure_pa,
            warning_m3_s: row.warning_m3_s,
            limit_m3_s: row.limit_m3_s,
        },
        active_estimator_id: row.active_estimator_id,
        created_at: row.created_at,
        oil_viscosity: oil.as_ref().map(|(_, r)| OilViscosity::of(r)),
        oil: oil.map(|(spec, _)| spec),
    })
}

/// A new type, or a type's new values.
#[derive(Debug, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PumpTypeBody {
    pub name: String,
    /// Any subset of `PumpParams` (SI units); the rest keep MODEL.md's values.
    #[serde(default)]
    #[schema(value_type = Object)]
    pub params: serde_json::Map<String, serde_json::Value>,
    /// Default: 10.44 L/min at 19.31 MPa, warning at 90 % of it.
    #[serde(default)]
    pub limits: Option<LimitsView>,
    /// The oil its pumps run on, to normalise leakage to one temperature (default: none).
    #[serde(default)]
    pub oil: Option<OilSpec>,
}

/// A type's values, checked.
struct CheckedType {
    name: String,
    params_json: String,
    limits: HealthLimits,
    oil_json: Option<String>,
}

impl CheckedType {
    fn values(&self) -> PumpTypeValues<'_> {
        PumpTypeValues {
            name: &self.name,
            params_json: &self.params_json,
            reference_pressure_pa: self.limits.reference_pressure_pa,
            warning_m3_s: self.limits.warning_m3_s,
            limit_m3_s: self.limits.limit_m3_s,
            oil_json: self.oil_json.as_deref(),
        }
    }
}

impl PumpTypeBody {
    fn checked(&self) -> Result<CheckedType, ApiError> {
        let name = crate::routes::checked_name("name", &self.name)?;
        let text = serde_json::Value::Object(self.params.clone()).to_string();
        let params = PumpParams::from_json_str(&text).map_err(|e| {
            use pumpwatch_core::params::ParamsError as E;
            let field = match &e {
                E::NotFinite { field, .. }
                | E::NotPositive { field, .. }
                | E::Negative { field, .. } => {
                    format!("params.{field}")
                }
                _ => "params".to_owned(),
            };
            ApiError::validation(field, e.to_string())
        })?;
        let limits = validated_limits(self.limits.unwrap_or_default(), "limits")?;
        let params_json =
            serde_json::to_string(&params).map_err(|e| ApiError::Internal(e.into()))?;
        let oil_json = match &self.oil {
            Some(spec) => {
                spec.reference().map_err(|(field, reason)| {
                    ApiError::validation(format!("oil.{field}"), reason)
                })?;
                Some(serde_json::to_string(spec).map_err(|e| ApiError::Internal(e.into()))?)
            }
            None => None,
        };
        Ok(CheckedType {
            name: name.to_owned(),
            params_json,
            limits,
            oil_json,
        })
    }
}

#[utoipa::path(get, path = "/pump-types", tag = "pump types",
    responses((status = 200, body = Vec<PumpType>), (status = "4XX", body = Problem)))]
pub async fn list(
    State(state): State<AppState>,
    _: Authorized<View>,
) -> Result<Json<Vec<PumpType>>, ApiError> {
    let rows = db::pump_types::list(&state.db).await?;
    Ok(Json(rows.into_iter().map(view).collect::<Result<_, _>>()?))
}

#[utoipa::path(get, path = "/pump-types/{id}", tag = "pump types",
    params(("id" = i64, Path, description = "pump type id")),
    responses((status = 200, body = PumpType), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn get(
    State(state): State<AppState>,
    _: Authorized<View>,
    Path(id): Path<i64>,
) -> Result<Json<PumpType>, ApiError> {
    let row = db::pump_types::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("pump type {id}")))?;
    Ok(Json(view(row)?))
}

#[utoipa::path(post, path = "/pump-types", tag = "pump types", request_body = PumpTypeBody,
    responses((status = 201, body = PumpType), (status = 409, body = Problem), (status = "4XX", body = Problem)))]
pub async fn create(
    State(state): State<AppState>,
    _: Authorized<Engineering>,
    JsonObject(body): JsonObject<PumpTypeBody>,
) -> Result<(StatusCode, Json<PumpType>), ApiError> {
    let checked = body.checked()?;
    let id = db::pump_types::insert(&state.db, &checked.values())
        .await?
        .ok_or_else(|| {
            ApiError::conflict("name", format!("a pump type {:?} exists", checked.name))
        })?;
    let row = db::pump_types::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing("pump type"))?;
    Ok((StatusCode::CREATED, Json(view(row)?)))
}

/// Replace a type's name, parameters, default limits and oil; its pumps' health is recomputed
/// (a changed oil applies to tests assessed from now on: re-assess the type to apply it to
/// stored ones).
#[utoipa::path(put, path = "/pump-types/{id}", tag = "pump types", request_body = PumpTypeBody,
    params(("id" = i64, Path, description = "pump type id")),
    responses((status = 200, body = PumpType), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn update(
    State(state): State<AppState>,
    _: Authorized<Engineering>,
    Path(id): Path<i64>,
    JsonObject(body): JsonObject<PumpTypeBody>,
) -> Result<Json<PumpType>, ApiError> {
    let checked = body.checked()?;
    let name = &checked.name;
    let mut tx = state.db.begin().await?;
    match db::pump_types::update(&mut tx, id, &checked.values()).await {
        Ok(true) => {}
        Ok(false) => return Err(ApiError::missing(format!("pump type {id}"))),
        Err(e) if db::is_unique_violation(&e) => {
            return Err(ApiError::conflict(
                "name",
                format!("a pump type {name:?} exists"),
            ));
        }
        Err(e) => return Err(e.into()),
    }
    let mut queued = 0;
    for pump in db::pumps::ids_of_type(&mut tx, id).await? {
        queued += fleet::recompute(&mut tx, pump, &state.settings.alerts).await?;
    }
    tx.commit().await?;
    if queued > 0 {
        state.job_queued.notify_waiters();
    }
    let row = db::pump_types::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing("pump type"))?;
    Ok(Json(view(row)?))
}

/// Make an estimator the one new tests of this type are assessed with.
#[utoipa::path(post, path = "/pump-types/{id}/activate", tag = "pump types", request_body = ActivateRequest,
    params(("id" = i64, Path, description = "pump type id")),
    responses((status = 200, body = Activated), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn activate(
    State(state): State<AppState>,
    who: Authorized<Engineering>,
    Path(id): Path<i64>,
    JsonObject(body): JsonObject<ActivateRequest>,
) -> Result<Json<Activated>, ApiError> {
    if db::estimators::find(&state.db, body.estimator_id)
        .await?
        .is_none()
    {
        return Err(ApiError::validation(
            "estimator_id",
            format!("no estimator {}", body.estimator_id),
        ));
    }
    if !db::pump_types::set_active_estimator(&state.db, id, body.estimator_id).await? {
        return Err(ApiError::missing(format!("pump type {id}")));
    }
    let reassess_job_id = if body.reassess {
        let request = JobRequest::Reassess(ReassessJob {
            pump_type_id: id,
            estimator_id: Some(body.estimator_id),
            chunk_tests: None,
        });
        Some(jobs::enqueue(&state, &request, Some(who.user_id())).await?)
    } else {
        None
    };
    let row = db::pump_types::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing("pump type"))?;
    Ok(Json(Activated {
        pump_type: view(row)?,
        reassess_job_id,
    }))
}
