//! `/api/subscriptions`: who is told of events — a webhook or an e-mail address, for some pumps
//! and kinds, at once or as a daily digest — and the delivery log of each. Managers, engineers
//! and admins subscribe (technicians may not subscribe anyone); a subscription is paused,
//! tested and deleted by whoever made it, or an admin.

use axum::{Json, extract::State, http::StatusCode};

use crate::{
    alerts,
    auth::{Alerts, Authorized, secret},
    db::{self, deliveries::DeliveryRow, subscriptions::SubscriptionRow},
    domain::{Role, time},
    error::{ApiError, Problem},
    routes::extract::{JsonObject, Path},
    state::AppState,
};

pub use pumpwatch_wire::alerts::{
    Channel, Delivery, EventKind, NewSubscription, Pause, Subscription, TestSent,
};

/// The longest URL or address, characters.
pub const MAX_TARGET_CHARS: usize = 2000;
/// A webhook secret's length bounds, characters.
pub const MIN_SECRET_CHARS: usize = 16;
pub const MAX_SECRET_CHARS: usize = 200;
/// The newest deliveries a log answers.
const LOG_LIMIT: i64 = 200;

fn view(row: SubscriptionRow) -> Subscription {
    Subscription {
        id: row.id,
        name: row.name,
        channel: if row.channel == "email" {
            Channel::Email
        } else {
            Channel::Webhook
        },
        target: row.target,
        site: row.site,
        pump_type_id: row.pump_type_id,
        kinds: row
            .kinds_json
            .and_then(|k| serde_json::from_str::<Vec<EventKind>>(&k).ok()),
        digest: row.digest,
        paused: row.paused,
        created_by: row.created_by,
        created_at: row.created_at,
        digest_sent_at: row.digest_sent_at,
        pending: row.pending,
        delivered: row.delivered,
        failed: row.failed,
    }
}

fn delivery_view(row: DeliveryRow) -> Delivery {
    Delivery {
        id: row.id,
        subscription_id: row.subscription_id,
        kind: row.kind,
        event_id: row.event_id,
        idempotency_key: row.idempotency_key,
        state: row.state,
        attempts: row.attempts,
        status_code: row.status_code,
        error: row.error,
        job_id: row.job_id,
        created_at: row.created_at,
        last_attempt_at: row.last_attempt_at,
        delivered_at: row.delivered_at,
    }
}

/// The target checked for its channel: an `http://` or `https://` URL with a host, or an
/// e-mail address.
fn checked_target(channel: Channel, raw: &str) -> Result<String, ApiError> {
    let target = raw.trim();
    if target.is_empty() || raw.chars().count() > MAX_TARGET_CHARS {
        return Err(ApiError::validation("target", "must be 1–2000 characters"));
    }
    match channel {
        Channel::Webhook => {
            let url = reqwest::Url::parse(target)
                .map_err(|e| ApiError::validation("target", format!("not a URL: {e}")))?;
            if !matches!(url.scheme(), "http" | "https") || url.host_str().is_none() {
                return Err(ApiError::validation(
                    "target",
                    "a webhook is an https:// (or http://) URL with a host",
                ));
            }
            Ok(url.to_string())
        }
        Channel::Email => {
            target.parse::<lettre::Address>().map_err(|e| {
                ApiError::validation("target", format!("not an e-mail address: {e}"))
            })?;
            Ok(target.to_owned())
        }
    }
}

/// Messages whose `deliver` job was cancelled (or failed outside its bookkeeping) are marked
/// failed before a log is shown: they will never be sent. A failure here is logged, and the log
/// shown as it is.
async fn settle(state: &AppState) {
    if let Err(e) = db::deliveries::settle_ended_jobs(&state.db, &time::now_text()).await {
        tracing::warn!(error = %e, "could not settle the deliveries of ended jobs");
    }
}

/// The subscription `id`, if `who` may change it (its maker, or an admin).
async fn owned(
    state: &AppState,
    who: &Authorized<Alerts>,
    id: i64,
) -> Result<SubscriptionRow, ApiError> {
    let row = db::subscriptions::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("subscription {id}")))?;
    if row.created_by != who.user_id() && who.user().role != Role::Admin {
        return Err(ApiError::Forbidden(format!(
            "subscription {id} is another user's: only they or an admin may change it"
        )));
    }
    Ok(row)
}

/// Subscribe a webhook or an e-mail address to events.
#[utoipa::path(post, path = "/subscriptions", tag = "alerts", request_body = NewSubscription,
    responses((status = 201, body = Subscription), (status = "4XX", body = Problem)))]
pub async fn create(
    State(state): State<AppState>,
    who: Authorized<Alerts>,
    JsonObject(body): JsonObject<NewSubscription>,
) -> Result<(StatusCode, Json<Subscription>), ApiError> {
    let name = crate::routes::checked_name("name", &body.name)?;
    let target = checked_target(body.channel, &body.target)?;
    let secret = match (body.channel, body.secret.as_deref()) {
        (Channel::Webhook, None) => {
            return Err(ApiError::validation(
                "secret",
                "a webhook needs a secret (16–200 characters) to sign its messages with",
            ));
        }
        (Channel::Webhook, Some(s)) => {
            let n = s.chars().count();
            if !(MIN_SECRET_CHARS..=MAX_SECRET_CHARS).contains(&n) {
                return Err(ApiError::validation("secret", "must be 16–200 characters"));
            }
            Some(s)
        }
        (Channel::Email, Some(_)) => {
            return Err(ApiError::validation(
                "secret",
                "an e-mail subscription has no secret",
            ));
        }
        (Channel::Email, None) => None,
    };
    let site = match body.site.as_deref() {
        Some(s) => Some(crate::routes::checked_name("site", s)?),
        None => None,
    };
    if let Some(id) = body.pump_type_id
        && db::pump_types::find(&state.db, id).await?.is_none()
    {
        return Err(ApiError::validation(
            "pump_type_id",
            format!("no pump type {id}"),
        ));
    }
    let kinds_json = match &body.kinds {
        Some(kinds) if kinds.is_empty() => {
            return Err(ApiError::validation(
                "kinds",
                "name at least one kind, or leave it out for all",
            ));
        }
        Some(kinds) => {
            let mut kinds = kinds.clone();
            kinds.sort();
            kinds.dedup();
            Some(serde_json::to_string(&kinds).map_err(|e| ApiError::Internal(e.into()))?)
        }
        None => None,
    };
    let id = db::subscriptions::insert(
        &state.db,
        &db::subscriptions::NewSubscriptionRow {
            name,
            channel: body.channel.as_str(),
            target: &target,
            secret,
            site,
            pump_type_id: body.pump_type_id,
            kinds_json: kinds_json.as_deref(),
            digest: body.digest,
            created_by: who.user_id(),
        },
        &time::now_text(),
    )
    .await?;
    let row = db::subscriptions::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("subscription {id}")))?;
    Ok((StatusCode::CREATED, Json(view(row))))
}

/// Every subscription, with how many of its messages are pending, delivered and failed (the
/// secrets are not shown).
#[utoipa::path(get, path = "/subscriptions", tag = "alerts",
    responses((status = 200, body = Vec<Subscription>), (status = "4XX", body = Problem)))]
pub async fn list(
    State(state): State<AppState>,
    _: Authorized<Alerts>,
) -> Result<Json<Vec<Subscription>>, ApiError> {
    settle(&state).await;
    let rows = db::subscriptions::list(&state.db, None).await?;
    Ok(Json(rows.into_iter().map(view).collect()))
}

/// One subscription.
#[utoipa::path(get, path = "/subscriptions/{id}", tag = "alerts",
    params(("id" = i64, Path, description = "subscription id")),
    responses((status = 200, body = Subscription), (status = 404, body = Problem),
        (status = "4XX", body = Problem)))]
pub async fn get(
    State(state): State<AppState>,
    _: Authorized<Alerts>,
    Path(id): Path<i64>,
) -> Result<Json<Subscription>, ApiError> {
    settle(&state).await;
    let row = db::subscriptions::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("subscription {id}")))?;
    Ok(Json(view(row)))
}

/// Delete a subscription and its delivery log (its pending messages are not sent).
#[utoipa::path(delete, path = "/subscriptions/{id}", tag = "alerts",
    params(("id" = i64, Path, description = "subscription id")),
    responses((status = 204), (status = 404, body = Problem), (status = "4XX", body = Problem)))]
pub async fn delete(
    State(state): State<AppState>,
    who: Authorized<Alerts>,
    Path(id): Path<i64>,
) -> Result<StatusCode, ApiError> {
    owned(&state, &who, id).await?;
    if db::subscriptions::delete(&state.db, id).await? {
        Ok(StatusCode::NO_CONTENT)
    } else {
        Err(ApiError::missing(format!("subscription {id}")))
    }
}

/// Pause a subscription (no new messages; pending ones are marked failed at their next try) or
/// resume it.
#[utoipa::path(post, path = "/subscriptions/{id}/pause", tag = "alerts", request_body = Pause,
    params(("id" = i64, Path, description = "subscription id")),
    responses((status = 200, body = Subscription), (status = 404, body = Problem),
        (status = "4XX", body = Problem)))]
pub async fn pause(
    State(state): State<AppState>,
    who: Authorized<Alerts>,
    Path(id): Path<i64>,
    JsonObject(body): JsonObject<Pause>,
) -> Result<Json<Subscription>, ApiError> {
    owned(&state, &who, id).await?;
    db::subscriptions::set_paused(&state.db, id, body.paused).await?;
    settle(&state).await;
    let row = db::subscriptions::find(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::missing(format!("subscription {id}")))?;
    Ok(Json(view(row)))
}

/// Send a test message now (a body without events, signed as every other): its delivery is in
/// the log, and its job says how it went.
#[utoipa::path(post, path = "/subscriptions/{id}/test", tag = "alerts",
    params(("id" = i64, Path, description = "subscription id")),
    responses((status = 202, body = TestSent), (status = 404, body = Problem),
        (status = "4XX", body = Problem)))]
pub async fn test(
    State(state): State<AppState>,
    who: Authorized<Alerts>,
    Path(id): Path<i64>,
) -> Result<(StatusCode, Json<TestSent>), ApiError> {
    let row = owned(&state, &who, id).await?;
    let key = format!("test-{}-subscription-{}", secret::random_hex(8), row.id);
    let now = time::now_text();
    let body = alerts::payload::body(&state.settings.alerts, &key, "test", row.id, &now, &[]);
    let payload = serde_json::to_string(&body).map_err(|e| ApiError::Internal(e.into()))?;
    let mut tx = state.db.begin().await?;
    let delivery_id = alerts::queue(
        &mut tx,
        &db::deliveries::NewDelivery {
            subscription_id: row.id,
            event_id: None,
            kind: "test",
            idempotency_key: &key,
            payload_json: &payload,
        },
        0,
    )
    .await?
    .ok_or_else(|| ApiError::Internal(anyhow::anyhow!("a test key was taken: {key}")))?;
    tx.commit().await?;
    state.job_queued.notify_waiters();
    let job_id = db::deliveries::find(&state.db, delivery_id)
        .await?
        .and_then(|d| d.job_id)
        .ok_or_else(|| ApiError::missing(format!("delivery {delivery_id}")))?;
    Ok((
        StatusCode::ACCEPTED,
        Json(TestSent {
            delivery_id,
            job_id,
        }),
    ))
}

/// A subscription's delivery log, newest first (at most 200).
#[utoipa::path(get, path = "/subscriptions/{id}/deliveries", tag = "alerts",
    params(("id" = i64, Path, description = "subscription id")),
    responses((status = 200, body = Vec<Delivery>), (status = 404, body = Problem),
        (status = "4XX", body = Problem)))]
pub async fn deliveries(
    State(state): State<AppState>,
    _: Authorized<Alerts>,
    Path(id): Path<i64>,
) -> Result<Json<Vec<Delivery>>, ApiError> {
    if db::subscriptions::find(&state.db, id).await?.is_none() {
        return Err(ApiError::missing(format!("subscription {id}")));
    }
    settle(&state).await;
    let rows = db::deliveries::list_for_subscription(&state.db, id, LOG_LIMIT).await?;
    Ok(Json(rows.into_iter().map(delivery_view).collect()))
}
