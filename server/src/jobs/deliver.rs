//! `deliver`: send one message of the delivery log (an event's, a digest's or a test's) to its
//! subscription — a signed webhook `POST` or an e-mail — and record how it went. Queued by
//! `crate::alerts` in the transaction that recorded the event, so it survives a restart and runs
//! on any worker of any process; retried with backoff (`AlertSettings::backoff_ms`) until
//! `give_up_after` (a day) has passed since it was queued, then marked failed.

use serde_json::json;

use super::{Done, Job, JobContext, JobError, JobRequestError};
use crate::{
    alerts::{self, email, payload, webhook},
    db::{
        self, Db,
        deliveries::{Attempt, DeliveryRow},
        events::EventFilter,
        subscriptions::SubscriptionRow,
    },
    domain::time,
    state::Settings,
};
use pumpwatch_wire::alerts::{EventKind, WebhookBody};

/// Send delivery `delivery_id` (a job only the server queues; the request is the queue's).
pub use crate::queue::DeliverJob;

/// How an attempt ended, channel aside.
enum Sent {
    Delivered(Option<i64>),
    Retry(Option<i64>, String),
    Refused(Option<i64>, String),
}

impl Job for DeliverJob {
    const KIND: &'static str = DeliverJob::KIND;
    /// Bounded by time instead (`give_up_after`): see [`DeliverJob::MAX_ATTEMPTS`].
    const MAX_ATTEMPTS: i64 = DeliverJob::MAX_ATTEMPTS;

    fn backoff_ms(attempts: i64, settings: &Settings) -> i64 {
        settings.alerts.backoff_ms(attempts)
    }

    async fn validate(&self, _db: &Db) -> Result<(), JobRequestError> {
        Ok(())
    }

    async fn run(self, ctx: JobContext) -> Result<Done, JobError> {
        let db = &ctx.state.db;
        let id = self.delivery_id;
        let Some(delivery) = db::deliveries::find(db, id).await? else {
            let tx = ctx.begin().await?;
            return ctx
                .succeed(
                    tx,
                    "its subscription was deleted",
                    json!({ "delivery_id": id }),
                )
                .await;
        };
        if delivery.state != "pending" {
            let tx = ctx.begin().await?;
            let message = format!("already {}", delivery.state);
            return ctx.succeed(tx, message, json!({ "delivery_id": id })).await;
        }
        let Some(subscription) = db::subscriptions::find(db, delivery.subscription_id).await?
        else {
            let tx = ctx.begin().await?;
            return ctx
                .succeed(
                    tx,
                    "its subscription was deleted",
                    json!({ "delivery_id": id }),
                )
                .await;
        };
        if subscription.paused {
            let mut tx = ctx.begin().await?;
            db::deliveries::fail(&mut tx, id, "the subscription is paused", &time::now_text())
                .await?;
            return ctx
                .succeed(
                    tx,
                    "not sent: the subscription is paused",
                    json!({ "delivery_id": id }),
                )
                .await;
        }
        let body = body_of(&ctx, &delivery, &subscription).await?;
        ctx.progress(0.5, format!("sending to {}", subscription.target));
        let sent = send(&ctx, &subscription, &delivery, &body).await?;
        let now = time::now_text();
        let settings = &ctx.state.settings.alerts;
        match sent {
            Sent::Delivered(code) => {
                let mut tx = ctx.begin().await?;
                let attempt = Attempt {
                    state: "delivered",
                    status_code: code,
                    error: None,
                };
                db::deliveries::record_attempt(&mut tx, id, attempt, &now).await?;
                if delivery.kind == "digest" {
                    db::subscriptions::set_digest_sent(&mut tx, subscription.id, &now).await?;
                }
                let message = match code {
                    Some(c) => format!("delivered ({c})"),
                    None => "delivered".to_owned(),
                };
                ctx.succeed(
                    tx,
                    message,
                    json!({ "delivery_id": id, "status_code": code, "attempts": delivery.attempts + 1 }),
                )
                .await
            }
            Sent::Refused(code, error) => {
                finish_attempt(db, id, "failed", code, &error, &now).await?;
                Err(JobError::Failed(error))
            }
            Sent::Retry(code, error) => {
                let age_ms = time::unix_s(&delivery.created_at)
                    .map_or(0.0, |t| (time::now_ms() as f64) - t * 1000.0);
                if age_ms >= settings.give_up_after.as_millis() as f64 {
                    finish_attempt(db, id, "failed", code, &error, &now).await?;
                    return Err(JobError::Failed(format!(
                        "gave up after {} attempts over {:.0} s: {error}",
                        delivery.attempts + 1,
                        age_ms / 1000.0
                    )));
                }
                finish_attempt(db, id, "pending", code, &error, &now).await?;
                Err(JobError::Retry(error))
            }
        }
    }
}

async fn finish_attempt(
    db: &Db,
    id: i64,
    state: &str,
    code: Option<i64>,
    error: &str,
    now: &str,
) -> Result<(), JobError> {
    let mut tx = db.begin().await?;
    let attempt = Attempt {
        state,
        status_code: code,
        error: Some(error),
    };
    db::deliveries::record_attempt(&mut tx, id, attempt, now).await?;
    tx.commit().await?;
    Ok(())
}

/// The body to send: as queued, or — a digest's first attempt — the day's events, then kept.
async fn body_of(
    ctx: &JobContext,
    delivery: &DeliveryRow,
    subscription: &SubscriptionRow,
) -> Result<WebhookBody, JobError> {
    let stored: serde_json::Value = serde_json::from_str(&delivery.payload_json)
        .map_err(|e| JobError::Failed(format!("delivery {}'s body: {e}", delivery.id)))?;
    if let Some(window_end) = stored.get("window_end").and_then(|v| v.as_str()) {
        let end = chrono::DateTime::parse_from_rfc3339(window_end)
            .map_err(|e| JobError::Failed(format!("digest window {window_end:?}: {e}")))?
            .with_timezone(&chrono::Utc);
        // Queued before digests had periods other than a day: a day.
        let start = match stored.get("window_start").and_then(|v| v.as_str()) {
            Some(start) => start.to_owned(),
            None => time::to_text(end - chrono::Duration::days(1)),
        };
        let events = db::events::list(
            &ctx.state.db,
            &EventFilter {
                site: subscription.site.as_deref(),
                after: Some(&start),
                until: Some(window_end),
                limit: 10_000,
                ..EventFilter::default()
            },
        )
        .await?;
        let mut events: Vec<_> = events
            .into_iter()
            .filter(|e| {
                subscription
                    .pump_type_id
                    .is_none_or(|t| t == e.pump_type_id)
            })
            .filter(|e| EventKind::parse(&e.kind).is_some_and(|k| alerts::wants(subscription, k)))
            .collect();
        events.sort_by_key(|e| e.id);
        let body = payload::body(
            &ctx.state.settings.alerts,
            &delivery.idempotency_key,
            "digest",
            subscription.id,
            &time::now_text(),
            &events,
        );
        let json = serde_json::to_string(&body)
            .map_err(|e| JobError::Failed(format!("serialising a digest: {e}")))?;
        let mut tx = ctx.begin().await?;
        db::deliveries::set_payload(&mut tx, delivery.id, &json).await?;
        tx.commit().await?;
        return Ok(body);
    }
    serde_json::from_value(stored)
        .map_err(|e| JobError::Failed(format!("delivery {}'s body: {e}", delivery.id)))
}

async fn send(
    ctx: &JobContext,
    subscription: &SubscriptionRow,
    delivery: &DeliveryRow,
    body: &WebhookBody,
) -> Result<Sent, JobError> {
    let settings = &ctx.state.settings.alerts;
    let key = &delivery.idempotency_key;
    Ok(match subscription.channel.as_str() {
        "webhook" => {
            let bytes = serde_json::to_vec(body)
                .map_err(|e| JobError::Failed(format!("serialising the body: {e}")))?;
            let secret = subscription.secret.as_deref().unwrap_or_default();
            match webhook::post(
                &ctx.state.http,
                &subscription.target,
                secret,
                key,
                &bytes,
                settings.send_timeout,
            )
            .await
            {
                webhook::Outcome::Delivered { status } => Sent::Delivered(Some(status.into())),
                webhook::Outcome::Retry { status, error } => {
                    Sent::Retry(status.map(Into::into), error)
                }
                webhook::Outcome::Refused { status, error } => {
                    Sent::Refused(Some(status.into()), error)
                }
            }
        }
        _ => {
            let Some(smtp) = &settings.smtp else {
                return Ok(Sent::Retry(
                    None,
                    "no SMTP server is configured (--smtp-host): e-mail cannot be sent".into(),
                ));
            };
            match email::send(
                smtp,
                &settings.extra_roots,
                &subscription.target,
                key,
                &payload::subject(body),
                payload::text(body),
                settings.send_timeout,
            )
            .await
            {
                email::Outcome::Delivered { code } => Sent::Delivered(Some(code.into())),
                email::Outcome::Retry { code, error } => Sent::Retry(code.map(Into::into), error),
                email::Outcome::Refused { code, error } => {
                    Sent::Refused(code.map(Into::into), error)
                }
            }
        }
    })
}
