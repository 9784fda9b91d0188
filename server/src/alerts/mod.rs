//! Alerts: events, who is told of them, and how (a service: routes, jobs and the demo use it).
//!
//! An event is recorded in the transaction that recomputed a pump's health ([`record`], called
//! by [`crate::fleet::recompute`]), or by the job that found a test could not be assessed. In
//! the same transaction each subscription whose filter lets it through gets a delivery (a row
//! keyed by its idempotency key) and a `deliver` job — an outbox: an event and its messages are
//! committed together or not at all, so a process killed after the commit still sends them
//! (the job is in the store), and one killed before sends nothing for an event that is not
//! there. Sending is the job's (`jobs::deliver`), never the upload's or the assessment's.

pub mod detect;
pub mod email;
pub mod payload;
pub mod signature;
pub mod tls;
pub mod webhook;

use std::time::Duration;

use pumpwatch_wire::alerts::EventKind;

use crate::{
    db::{self, Tx, events::NewEvent, subscriptions::SubscriptionRow},
    domain::time,
    queue::{self, DeliverJob, PartRequest},
};

/// How alerts are found and sent (from the `--alert-…`, `--delivery-…` and `--smtp-…` flags).
#[derive(Debug, Clone)]
pub struct AlertSettings {
    /// A projected limit date this close (or past) is an event.
    pub horizon: Duration,
    /// The dashboard's address as its users reach it, for the pump links in messages.
    pub public_url: String,
    /// The wait after a delivery's first failed attempt; it doubles with each further one, up
    /// to [`Self::retry_max`].
    pub retry_base: Duration,
    pub retry_max: Duration,
    /// A delivery still failing this long after it was queued is marked failed.
    pub give_up_after: Duration,
    /// Longest wait for a webhook's answer or an SMTP exchange.
    pub send_timeout: Duration,
    /// The hour of the day (UTC) at which digests go out.
    pub digest_hour_utc: u32,
    /// How often digests go out from that hour, each with the events of the period before it:
    /// a day (`--digest-every-hours 24`), or a shift's length.
    pub digest_period: Duration,
    /// The SMTP server for e-mail subscriptions (none: e-mail deliveries fail, saying so).
    pub smtp: Option<email::SmtpSettings>,
    /// Certificates trusted besides the public roots, by HTTPS webhooks and SMTP over TLS
    /// (`--tls-ca-file`).
    pub extra_roots: tls::ExtraRoots,
}

impl Default for AlertSettings {
    fn default() -> Self {
        Self {
            horizon: Duration::from_secs(90 * 86_400),
            public_url: "http://127.0.0.1:8080".into(),
            retry_base: Duration::from_secs(30),
            retry_max: Duration::from_secs(3600),
            give_up_after: Duration::from_secs(86_400),
            send_timeout: Duration::from_secs(10),
            digest_hour_utc: 6,
            digest_period: Duration::from_secs(86_400),
            smtp: None,
            extra_roots: tls::ExtraRoots::default(),
        }
    }
}

impl AlertSettings {
    /// The wait before the attempt after `attempts` failed ones, ms.
    pub fn backoff_ms(&self, attempts: i64) -> i64 {
        let base = self.retry_base.as_millis() as i64;
        let doubled = base.saturating_mul(1_i64 << (attempts - 1).clamp(0, 30));
        doubled.min(self.retry_max.as_millis() as i64).max(1)
    }
}

/// Whether subscription `s` wants events of `kind`.
pub fn wants(s: &SubscriptionRow, kind: EventKind) -> bool {
    match &s.kinds_json {
        None => true,
        Some(json) => serde_json::from_str::<Vec<EventKind>>(json)
            .map(|kinds| kinds.contains(&kind))
            .unwrap_or(true),
    }
}

/// The event of test `test_id` (of pump `pump_id`) that estimator `estimator_id` could not
/// assess, for `error`: recorded once per test and estimator, however often its job runs.
pub fn not_assessable(
    pump_id: i64,
    test_id: i64,
    estimator_id: i64,
    tested_at: &str,
    error: &str,
) -> NewEvent {
    NewEvent {
        pump_id,
        kind: EventKind::NotAssessable.as_str(),
        new_state: Some("not_assessable".into()),
        test_id: Some(test_id),
        estimator_id: Some(estimator_id),
        tested_at: Some(tested_at.to_owned()),
        detail: error.to_owned(),
        dedup_key: Some(format!(
            "not_assessable-test-{test_id}-estimator-{estimator_id}"
        )),
        ..NewEvent::default()
    }
}

/// What [`record`] did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Recorded {
    pub events: Vec<i64>,
    /// Delivery jobs queued: the caller wakes the workers after commit.
    pub jobs: usize,
}

/// Record `events` in `tx` and queue their messages: one delivery and `deliver` job per event
/// and subscription that wants it, or — for a digest subscription — the day's digest delivery
/// (queued once, due at the next digest hour). An event whose `dedup_key` was recorded before
/// is skipped with its messages.
pub async fn record(
    tx: &mut Tx,
    settings: &AlertSettings,
    events: &[NewEvent],
) -> anyhow::Result<Recorded> {
    let mut out = Recorded::default();
    let now = time::now_text();
    for e in events {
        let Some(id) = db::events::insert(&mut *tx, e, &now).await? else {
            continue;
        };
        out.events.push(id);
        let kind = EventKind::parse(e.kind)
            .ok_or_else(|| anyhow::anyhow!("unknown event kind {:?}", e.kind))?;
        let subscriptions = db::subscriptions::active_for_pump(&mut *tx, e.pump_id).await?;
        let wanting: Vec<_> = subscriptions.iter().filter(|s| wants(s, kind)).collect();
        if wanting.is_empty() {
            continue;
        }
        let row = db::events::find(&mut *tx, id)
            .await?
            .ok_or_else(|| anyhow::anyhow!("event {id} vanished"))?;
        for s in wanting {
            let queued = if s.digest {
                queue_digest(tx, settings, s, &now).await?
            } else {
                let key = payload::event_key(id, s.id);
                let body = payload::body(
                    settings,
                    &key,
                    "event",
                    s.id,
                    &now,
                    std::slice::from_ref(&row),
                );
                queue(
                    tx,
                    &db::deliveries::NewDelivery {
                        subscription_id: s.id,
                        event_id: Some(id),
                        kind: "event",
                        idempotency_key: &key,
                        payload_json: &serde_json::to_string(&body)?,
                    },
                    0,
                )
                .await?
            };
            out.jobs += usize::from(queued.is_some());
        }
    }
    Ok(out)
}

/// Queue the digest of subscription `s` that will hold an event recorded at `at`, unless it is
/// queued already; `Some` with its delivery id when this call queued it.
async fn queue_digest(
    tx: &mut Tx,
    settings: &AlertSettings,
    s: &SubscriptionRow,
    at: &str,
) -> anyhow::Result<Option<i64>> {
    let at = chrono::DateTime::parse_from_rfc3339(at)?.with_timezone(&chrono::Utc);
    let period = chrono::Duration::from_std(settings.digest_period)?;
    let due = payload::digest_due(at, settings.digest_hour_utc, period);
    let key = payload::digest_key(s.id, due);
    // The body is made at the first attempt (the period's events are not all there yet): until
    // then it holds the period's bounds. It is sent a little after its end, so that an event of
    // the last moment, whose transaction is still open then, is in it.
    let placeholder = serde_json::json!({
        "window_start": time::to_text(due - period),
        "window_end": time::to_text(due),
    })
    .to_string();
    let grace_ms = (settings.digest_period.as_millis() as i64 / 20).min(30_000);
    queue(
        tx,
        &db::deliveries::NewDelivery {
            subscription_id: s.id,
            event_id: None,
            kind: "digest",
            idempotency_key: &key,
            payload_json: &placeholder,
        },
        due.timestamp_millis() + grace_ms,
    )
    .await
}

/// Insert a delivery and its `deliver` job (due at `run_after_ms`; 0: at once) in `tx`; `None`
/// when a delivery with its key exists.
pub async fn queue(
    tx: &mut Tx,
    d: &db::deliveries::NewDelivery<'_>,
    run_after_ms: i64,
) -> anyhow::Result<Option<i64>> {
    let Some(id) = db::deliveries::insert(&mut *tx, d, &time::now_text()).await? else {
        return Ok(None);
    };
    let job = PartRequest::Deliver(DeliverJob { delivery_id: id });
    let job_id = queue::insert_internal(tx, &job, run_after_ms)
        .await
        .map_err(|e| anyhow::anyhow!("queuing delivery {id}: {e}"))?;
    db::deliveries::set_job(&mut *tx, id, job_id).await?;
    Ok(Some(id))
}
