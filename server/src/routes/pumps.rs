//! `/api/pumps`: pumps by serial number — register, read, change, archive (never delete), list
//! with filters, search, sort and paging — and each pump's history.

use axum::{Json, extract::State, http::StatusCode, response::Response};
use pumpwatch_core::params::R_SLOPE_MEDIAN_M3_S_PA;

use crate::{
    auth::{Authorized, CreatePumps, EditPumps, Export, View},
    db::{self, pumps::PumpValues},
    domain::{Serial, time},
    error::{ApiError, Problem},
    fleet, pipeline,
    routes::{
        csv_response,
        extract::{JsonObject, Path, Query},
        fleet::{PumpQuery, PumpSummary, select},
        pump_types::{self, LimitsView},
    },
    state::AppState,
};

pub use pumpwatch_wire::pumps::{
    History, HistoryEstimate, HistoryLeakageTest, Pump, PumpBody, PumpChange, PumpPage,
};

/// A pump's data checked into what the store takes (the fields named as in [`PumpBody`]).
async fn checked_values(state: &AppState, b: &PumpBody) -> Result<PumpValues, ApiError> {
    let PumpBody {
        serial,
        pump_type_id,
        site,
        location,
        installed_on,
        limits,
        notes,
    } = b;
    let pump_type_id = *pump_type_id;
    let serial = Serial::parse(serial).map_err(|m| ApiError::validation("serial", m))?;
    if db::pump_types::find(&state.db, pump_type_id)
        .await?
        .is_none()
    {
        return Err(ApiError::validation(
            "pump_type_id",
            format!("no pump type {pump_type_id}"),
        ));
    }
    let site = crate::routes::checked_name("site", site)?;
    if location.chars().count() > 200 {
        return Err(ApiError::validation(
            "location",
            "must be at most 200 characters",
        ));
    }
    if notes.chars().count() > 10_000 {
        return Err(ApiError::validation(
            "notes",
            "must be at most 10 000 characters",
        ));
    }
    let installed_on = installed_on
        .as_deref()
        .map(|d| time::parse_date(d).map(|d| d.to_string()))
        .transpose()
        .map_err(|m| ApiError::validation("installed_on", m))?;
    let limit = limits
        .map(|l| pump_types::validated_limits(l, "limits"))
        .transpose()?
        .map(|l| (l.reference_pressure_pa, l.warning_m3_s, l.limit_m3_s));
    Ok(PumpValues {
        serial: serial.as_str().to_owned(),
        pump_type_id,
        site: site.to_owned(),
        location: location.trim().to_owned(),
        installed_on,
        limit,
        notes: notes.clone(),
    })
}

pub async fn full(state: &AppState, id: i64) -> Result<Pump, ApiError> {
    let row = db::pumps::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("pump {id}")))?;
    let summary = db::pump_health::fleet_row(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("pump {id}")))?;
    Ok(Pump {
        summary: summary.into(),
        notes: row.notes,
        created_at: row.created_at,
        updated_at: row.updated_at,
    })
}

/// Pumps with their health: filter by site, type and status, search by serial, sort, page.
#[utoipa::path(get, path = "/pumps", tag = "pumps", params(PumpQuery),
    responses((status = 200, body = PumpPage), (status = "4XX", body = Problem)))]
pub async fn list(
    State(state): State<AppState>,
    _: Authorized<View>,
    Query(q): Query<PumpQuery>,
) -> Result<Json<PumpPage>, ApiError> {
    let rows = db::pump_health::fleet(&state.db, q.include_archived).await?;
    let (pumps, total) = select(rows.into_iter().map(Into::into).collect(), &q, Some(50))?;
    Ok(Json(PumpPage {
        pumps,
        total,
        page: q.page.unwrap_or(1),
        per_page: q.per_page.unwrap_or(50),
    }))
}

/// Register a pump. A serial that exists is a 409.
#[utoipa::path(post, path = "/pumps", tag = "pumps", request_body = PumpBody,
    responses((status = 201, body = Pump), (status = 409, body = Problem), (status = "4XX", body = Problem)))]
pub async fn create(
    State(state): State<AppState>,
    _: Authorized<CreatePumps>,
    JsonObject(b): JsonObject<PumpBody>,
) -> Result<(StatusCode, Json<Pump>), ApiError> {
    let values = checked_values(&state, &b).await?;
    let mut tx = state.db.begin().await?;
    let id = db::pumps::insert(&mut tx, &values).await?.ok_or_else(|| {
        ApiError::conflict("serial", format!("a pump {} is registered", values.serial))
    })?;
    let queued = fleet::recompute(&mut tx, id, &state.settings.alerts).await?;
    tx.commit().await?;
    wake_if(&state, queued);
    Ok((StatusCode::CREATED, Json(full(&state, id).await?)))
}

#[utoipa::path(get, path = "/pumps/{id}", tag = "pumps",
    params(("id" = i64, Path, description = "pump id")),
    responses((status = 200, body = Pump), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn get(
    State(state): State<AppState>,
    _: Authorized<View>,
    Path(id): Path<i64>,
) -> Result<Json<Pump>, ApiError> {
    Ok(Json(full(&state, id).await?))
}

/// Change a pump's data; its health is recomputed when its limits or type change.
#[utoipa::path(patch, path = "/pumps/{id}", tag = "pumps", request_body = PumpChange,
    params(("id" = i64, Path, description = "pump id")),
    responses((status = 200, body = Pump), (status = 404, body = Problem), (status = 409, body = Problem),
              (status = "4XX", body = Problem)))]
pub async fn update(
    State(state): State<AppState>,
    _: Authorized<EditPumps>,
    Path(id): Path<i64>,
    JsonObject(c): JsonObject<PumpChange>,
) -> Result<Json<Pump>, ApiError> {
    let old = db::pumps::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("pump {id}")))?;
    let old_limits = match (
        old.limit_reference_pressure_pa,
        old.limit_warning_m3_s,
        old.limit_m3_s,
    ) {
        (Some(reference_pressure_pa), Some(warning_m3_s), Some(limit_m3_s)) => Some(LimitsView {
            reference_pressure_pa,
            warning_m3_s,
            limit_m3_s,
        }),
        _ => None,
    };
    let merged = PumpBody {
        serial: c.serial.unwrap_or(old.serial),
        pump_type_id: c.pump_type_id.unwrap_or(old.pump_type_id),
        site: c.site.unwrap_or(old.site),
        location: c.location.unwrap_or(old.location),
        installed_on: c.installed_on.unwrap_or(old.installed_on),
        limits: c.limits.unwrap_or(old_limits),
        notes: c.notes.unwrap_or(old.notes),
    };
    let values = checked_values(&state, &merged).await?;
    let mut tx = state.db.begin().await?;
    match db::pumps::update(&mut tx, id, &values, &time::now_text()).await {
        Ok(_) => {}
        Err(e) if db::is_unique_violation(&e) => {
            return Err(ApiError::conflict(
                "serial",
                format!("a pump {} is registered", values.serial),
            ));
        }
        Err(e) => return Err(e.into()),
    }
    let queued = fleet::recompute(&mut tx, id, &state.settings.alerts).await?;
    tx.commit().await?;
    wake_if(&state, queued);
    Ok(Json(full(&state, id).await?))
}

/// Wake the job workers when a recomputation queued alert deliveries.
fn wake_if(state: &AppState, queued: usize) {
    if queued > 0 {
        state.job_queued.notify_waiters();
    }
}

/// Archive a pump: it leaves the fleet view; its data stays (restore brings it back).
#[utoipa::path(post, path = "/pumps/{id}/archive", tag = "pumps",
    params(("id" = i64, Path, description = "pump id")),
    responses((status = 200, body = Pump), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn archive(
    State(state): State<AppState>,
    _: Authorized<EditPumps>,
    Path(id): Path<i64>,
) -> Result<Json<Pump>, ApiError> {
    let now = time::now_text();
    let old = db::pumps::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("pump {id}")))?;
    let at = old.archived_at.unwrap_or(now);
    db::pumps::set_archived(&state.db, id, Some(&at)).await?;
    Ok(Json(full(&state, id).await?))
}

#[utoipa::path(post, path = "/pumps/{id}/restore", tag = "pumps",
    params(("id" = i64, Path, description = "pump id")),
    responses((status = 200, body = Pump), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn restore(
    State(state): State<AppState>,
    _: Authorized<EditPumps>,
    Path(id): Path<i64>,
) -> Result<Json<Pump>, ApiError> {
    if !db::pumps::set_archived(&state.db, id, None).await? {
        return Err(ApiError::missing(format!("pump {id}")));
    }
    Ok(Json(full(&state, id).await?))
}

async fn history_of(state: &AppState, id: i64) -> Result<History, ApiError> {
    let pump_row = db::pumps::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("pump {id}")))?;
    let t = db::pump_types::find(&state.db, pump_row.pump_type_id)
        .await?
        .ok_or_else(|| ApiError::missing("pump type"))?;
    let params = pipeline::type_params(&t).map_err(|e| ApiError::Internal(e.into()))?;
    let summary: PumpSummary = db::pump_health::fleet_row(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("pump {id}")))?
        .into();
    let reference = summary.limits.reference_pressure_pa;
    let flow = |r: f64| fleet::case_drain_at(&params, r, reference);
    let estimates = db::assessments::history(&state.db, id)
        .await?
        .into_iter()
        .map(|h| HistoryEstimate {
            case_drain_ref_m3_s: flow(h.r_slope_m3_s_pa),
            case_drain_ref_lower_m3_s: flow(h.leakage_lower * R_SLOPE_MEDIAN_M3_S_PA),
            case_drain_ref_upper_m3_s: flow(h.leakage_upper * R_SLOPE_MEDIAN_M3_S_PA),
            test_id: h.test_id,
            tested_at: h.tested_at,
            oil_temperature_c: h.oil_temperature_c,
            assessment_id: h.assessment_id,
            estimator_id: h.estimator_id,
            leakage_factor: h.leakage_factor,
            leakage_lower: h.leakage_lower,
            leakage_upper: h.leakage_upper,
            r_slope_m3_s_pa: h.r_slope_m3_s_pa,
        })
        .collect();
    let leakage_tests = db::leakage_tests::list_for_pump(&state.db, id)
        .await?
        .into_iter()
        .map(|l| HistoryLeakageTest {
            leakage_test_id: l.id,
            tested_at: l.tested_at,
            oil_temperature_c: l.oil_temperature_c,
            r_slope_m3_s_pa: l.r_slope_m3_s_pa,
            y_int_m3_s: l.y_int_m3_s,
            r_squared: l.r_squared,
            case_drain_ref_m3_s: l.r_slope_m3_s_pa * reference + l.y_int_m3_s,
        })
        .collect();
    Ok(History {
        trend: summary.trend,
        pump: summary,
        estimates,
        leakage_tests,
    })
}

/// A pump's leakage history: the estimates with their intervals, the measured leakage tests,
/// and the trend.
#[utoipa::path(get, path = "/pumps/{id}/history", tag = "pumps",
    params(("id" = i64, Path, description = "pump id")),
    responses((status = 200, body = History), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn history(
    State(state): State<AppState>,
    _: Authorized<View>,
    Path(id): Path<i64>,
) -> Result<Json<History>, ApiError> {
    Ok(Json(history_of(&state, id).await?))
}

/// The history as CSV: flows in L/min, the unit in each header.
#[utoipa::path(get, path = "/pumps/{id}/history.csv", tag = "pumps",
    params(("id" = i64, Path, description = "pump id")),
    responses((status = 200, content_type = "text/csv", body = String), (status = 404, body = Problem),
              (status = "4XX", body = Problem)))]
pub async fn history_csv(
    State(state): State<AppState>,
    _: Authorized<Export>,
    Path(id): Path<i64>,
) -> Result<Response, ApiError> {
    let h = history_of(&state, id).await?;
    let mut w = csv::Writer::from_writer(Vec::new());
    let e = |e: csv::Error| ApiError::Internal(e.into());
    w.write_record([
        "tested at (UTC)",
        "kind",
        "test id",
        "oil temperature [°C]",
        "leakage factor Y_rslope [-]",
        "Y_rslope lower [-]",
        "Y_rslope upper [-]",
        "R_slope [L/min per MPa]",
        "case-drain flow at reference [L/min]",
        "lower [L/min]",
        "upper [L/min]",
        "reference pressure [MPa]",
    ])
    .map_err(e)?;
    let l_min = |v: f64| format!("{:.6}", v * 60_000.0);
    let per_mpa = |r: f64| format!("{:.6}", r * 60_000.0 * 1e6);
    let reference = format!("{:.4}", h.pump.limits.reference_pressure_pa / 1e6);
    let temp = |t: Option<f64>| t.map_or(String::new(), |t| format!("{t:.1}"));
    for x in &h.estimates {
        w.write_record([
            x.tested_at.clone(),
            "estimate".into(),
            x.test_id.to_string(),
            temp(x.oil_temperature_c),
            format!("{:.6}", x.leakage_factor),
            format!("{:.6}", x.leakage_lower),
            format!("{:.6}", x.leakage_upper),
            per_mpa(x.r_slope_m3_s_pa),
            l_min(x.case_drain_ref_m3_s),
            l_min(x.case_drain_ref_lower_m3_s),
            l_min(x.case_drain_ref_upper_m3_s),
            reference.clone(),
        ])
        .map_err(e)?;
    }
    for x in &h.leakage_tests {
        w.write_record([
            x.tested_at.clone(),
            "measured leakage test".into(),
            x.leakage_test_id.to_string(),
            temp(x.oil_temperature_c),
            String::new(),
            String::new(),
            String::new(),
            per_mpa(x.r_slope_m3_s_pa),
            l_min(x.case_drain_ref_m3_s),
            String::new(),
            String::new(),
            reference.clone(),
        ])
        .map_err(e)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| ApiError::Internal(anyhow::anyhow!("{e}")))?;
    Ok(csv_response(
        bytes,
        &format!(
            "pumpwatch-{}-history.csv",
            h.pump.serial.replace(['/', ' ', '#'], "_")
        ),
    ))
}
