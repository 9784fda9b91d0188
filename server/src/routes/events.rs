//! `/api/events`: what happened to the pumps that someone may have to act on (status changes,
//! limit dates within the horizon, tests not assessable), those not acknowledged first; anyone
//! signed in reads and acknowledges them (with a note).

use axum::{Json, extract::State};
use serde::Deserialize;

use crate::{
    auth::{Authorized, View},
    db::{self, events::EventRow},
    domain::time,
    error::{ApiError, Problem},
    routes::extract::{JsonObject, Path, Query},
    state::AppState,
};

pub use pumpwatch_wire::alerts::{Acknowledge, Event, EventKind};

/// The most events one list answers.
const MAX_LIMIT: i64 = 1000;
/// The longest acknowledgement note, characters.
pub const MAX_NOTE_CHARS: usize = 1000;

fn limit_schema() -> utoipa::openapi::schema::Object {
    crate::routes::openapi::integer(1, Some(MAX_LIMIT))
}

pub fn view(row: EventRow) -> Event {
    Event {
        id: row.id,
        kind: EventKind::parse(&row.kind).unwrap_or(EventKind::StatusChanged),
        pump_id: row.pump_id,
        serial: row.serial,
        site: row.site,
        pump_type_id: row.pump_type_id,
        pump_type: row.pump_type,
        old_state: row.old_state,
        new_state: row.new_state,
        test_id: row.test_id,
        assessment_id: row.assessment_id,
        estimator_id: row.estimator_id,
        tested_at: row.tested_at,
        leakage_factor: row.leakage_factor,
        case_drain_ref_m3_s: row.case_drain_ref_m3_s,
        reference_pressure_pa: row.reference_pressure_pa,
        warning_m3_s: row.warning_m3_s,
        limit_m3_s: row.limit_m3_s,
        projected_limit_at: row.projected_limit_at,
        detail: row.detail,
        created_at: row.created_at,
        acknowledged_at: row.acknowledged_at,
        acknowledged_by: row.acknowledged_by,
        ack_note: row.ack_note,
    }
}

#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct EventQuery {
    /// Only the pumps of this site.
    pub site: Option<String>,
    /// Only this pump's.
    pub pump_id: Option<i64>,
    /// Only those not acknowledged.
    #[serde(default)]
    pub open: bool,
    /// At most this many (default 200, at most 1000).
    #[param(schema_with = limit_schema)]
    pub limit: Option<i64>,
}

/// Events, those not acknowledged first, then newest first.
#[utoipa::path(get, path = "/events", tag = "alerts", params(EventQuery),
    responses((status = 200, body = Vec<Event>), (status = "4XX", body = Problem)))]
pub async fn list(
    State(state): State<AppState>,
    _: Authorized<View>,
    Query(q): Query<EventQuery>,
) -> Result<Json<Vec<Event>>, ApiError> {
    let limit = q.limit.unwrap_or(200);
    if !(1..=MAX_LIMIT).contains(&limit) {
        return Err(ApiError::validation("limit", "must be 1–1000"));
    }
    let rows = db::events::list(
        &state.db,
        &db::events::EventFilter {
            site: q.site.as_deref(),
            pump_id: q.pump_id,
            open: q.open,
            limit,
            ..Default::default()
        },
    )
    .await?;
    Ok(Json(rows.into_iter().map(view).collect()))
}

/// Acknowledge an event, with a note of what was done or decided.
#[utoipa::path(post, path = "/events/{id}/acknowledge", tag = "alerts", request_body = Acknowledge,
    params(("id" = i64, Path, description = "event id")),
    responses((status = 200, body = Event), (status = 404, body = Problem),
        (status = 409, body = Problem), (status = "4XX", body = Problem)))]
pub async fn acknowledge(
    State(state): State<AppState>,
    who: Authorized<View>,
    Path(id): Path<i64>,
    JsonObject(body): JsonObject<Acknowledge>,
) -> Result<Json<Event>, ApiError> {
    if body.note.chars().count() > MAX_NOTE_CHARS {
        return Err(ApiError::validation(
            "note",
            "must be at most 1000 characters",
        ));
    }
    let note = body.note.trim();
    if !db::events::acknowledge(&state.db, id, who.user_id(), note, &time::now_text()).await? {
        return match db::events::find(&state.db, id).await? {
            Some(e) => Err(ApiError::Conflict {
                field: None,
                message: format!(
                    "event {id} was acknowledged at {} by {}",
                    e.acknowledged_at.unwrap_or_default(),
                    e.acknowledged_by.unwrap_or_default()
                ),
            }),
            None => Err(ApiError::missing(format!("event {id}"))),
        };
    }
    let row = db::events::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("event {id}")))?;
    Ok(Json(view(row)))
}
