//! `/api/events` and `/api/subscriptions`: what happened to a pump that someone may have to act
//! on, who is told, and how each message went; and [`WebhookBody`], the JSON a webhook receives.

use serde::{Deserialize, Serialize};

/// What an event says happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// The pump's status changed (below / warning / beyond, either way; `old_state` and
    /// `new_state` are the statuses). A pump's first status is an event only when it is not
    /// `below`.
    StatusChanged,
    /// The pump's projected limit date came within the horizon (90 days unless configured);
    /// `new_state` is `within`, `projected_limit_at` the date.
    LimitWithinHorizon,
    /// A test could not be assessed (`detail` says why); `new_state` is `not_assessable`.
    NotAssessable,
}

impl EventKind {
    pub const ALL: [Self; 3] = [
        Self::StatusChanged,
        Self::LimitWithinHorizon,
        Self::NotAssessable,
    ];

    pub const fn as_str(self) -> &'static str {
        match self {
            Self::StatusChanged => "status_changed",
            Self::LimitWithinHorizon => "limit_within_horizon",
            Self::NotAssessable => "not_assessable",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.as_str() == s)
    }

    /// For a person: "status changed".
    pub const fn describe(self) -> &'static str {
        match self {
            Self::StatusChanged => "status changed",
            Self::LimitWithinHorizon => "limit date within the horizon",
            Self::NotAssessable => "test not assessable",
        }
    }
}

/// One event, with its pump and what caused it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Event {
    pub id: i64,
    pub kind: EventKind,
    pub pump_id: i64,
    pub serial: String,
    pub site: String,
    pub pump_type_id: i64,
    pub pump_type: String,
    /// The state before (a status, `outside` the horizon, or none).
    pub old_state: Option<String>,
    /// The state after (a status, `within`, `not_assessable`).
    pub new_state: Option<String>,
    /// The test that caused it, its assessment and the estimator.
    pub test_id: Option<i64>,
    pub assessment_id: Option<i64>,
    pub estimator_id: Option<i64>,
    /// When that test was run, UTC.
    pub tested_at: Option<String>,
    /// Y_rslope of the pump's latest estimate then (1 = a nominal pump).
    pub leakage_factor: Option<f64>,
    /// Its case-drain flow at the reference pressure, m³/s.
    pub case_drain_ref_m3_s: Option<f64>,
    /// The limits that held, Pa and m³/s.
    pub reference_pressure_pa: Option<f64>,
    pub warning_m3_s: Option<f64>,
    pub limit_m3_s: Option<f64>,
    /// When the trend reaches the limit, UTC (if it rises).
    pub projected_limit_at: Option<String>,
    /// Why a test could not be assessed; empty otherwise.
    pub detail: String,
    /// When it was recorded, UTC.
    pub created_at: String,
    pub acknowledged_at: Option<String>,
    pub acknowledged_by: Option<String>,
    pub ack_note: Option<String>,
}

/// Body of `POST /api/events/{id}/acknowledge`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct Acknowledge {
    /// What was done or decided, up to 1000 characters (may be empty).
    #[serde(default)]
    pub note: String,
}

/// How a subscription is told.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Channel {
    /// An HTTP `POST` of a [`WebhookBody`], signed with HMAC-SHA256.
    Webhook,
    /// An e-mail through the service's SMTP server.
    Email,
}

impl Channel {
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::Webhook => "webhook",
            Self::Email => "email",
        }
    }
}

/// Body of `POST /api/subscriptions`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct NewSubscription {
    /// 1–100 characters.
    pub name: String,
    pub channel: Channel,
    /// The webhook's `https://` (or `http://`) URL, or the e-mail address.
    pub target: String,
    /// A webhook's signing secret, 16–200 characters (required for a webhook; none for e-mail).
    #[serde(default)]
    pub secret: Option<String>,
    /// Only the pumps of this site.
    #[serde(default)]
    pub site: Option<String>,
    /// Only the pumps of this type.
    #[serde(default)]
    pub pump_type_id: Option<i64>,
    /// Only these kinds (all when absent).
    #[serde(default)]
    pub kinds: Option<Vec<EventKind>>,
    /// One message a day with the day's events instead of one per event.
    #[serde(default)]
    pub digest: bool,
}

/// A subscription (its secret is never shown again).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Subscription {
    pub id: i64,
    pub name: String,
    pub channel: Channel,
    pub target: String,
    pub site: Option<String>,
    pub pump_type_id: Option<i64>,
    pub kinds: Option<Vec<EventKind>>,
    pub digest: bool,
    pub paused: bool,
    pub created_by: i64,
    pub created_at: String,
    /// When the last digest went out, UTC.
    pub digest_sent_at: Option<String>,
    /// Its messages by state.
    pub pending: i64,
    pub delivered: i64,
    pub failed: i64,
}

/// Body of `POST /api/subscriptions/{id}/pause`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct Pause {
    /// `true` stops its messages (pending ones are marked failed at their next try), `false`
    /// resumes it.
    pub paused: bool,
}

/// One message to a subscription and how it went (the delivery log).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Delivery {
    pub id: i64,
    pub subscription_id: i64,
    /// `event`, `digest` or `test`.
    pub kind: String,
    pub event_id: Option<i64>,
    /// Sent with every attempt: a receiver acts once per key.
    pub idempotency_key: String,
    /// `pending`, `delivered` or `failed`.
    pub state: String,
    pub attempts: i64,
    /// The last HTTP status code (webhooks) or SMTP reply code (e-mail).
    pub status_code: Option<i64>,
    /// Why the last attempt failed.
    pub error: Option<String>,
    /// The job that sends it.
    pub job_id: Option<i64>,
    pub created_at: String,
    pub last_attempt_at: Option<String>,
    pub delivered_at: Option<String>,
}

/// What `POST /api/subscriptions/{id}/test` queued.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct TestSent {
    pub delivery_id: i64,
    pub job_id: i64,
}

/// The JSON body of every webhook `POST` (and what an e-mail says in words).
///
/// Headers: `X-PumpWatch-Delivery` (the idempotency key, as `delivery` here),
/// `X-PumpWatch-Timestamp` (Unix seconds of this attempt) and `X-PumpWatch-Signature`:
/// `sha256=` and the hex HMAC-SHA256, keyed by the subscription's secret, of the timestamp, a
/// `.`, and the body's bytes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct WebhookBody {
    /// The idempotency key: the same for every attempt of one message. An event's is
    /// `event-{event id}-subscription-{subscription id}`.
    pub delivery: String,
    /// `event` (one event), `digest` (the day's events) or `test` (none: "send a test").
    pub kind: String,
    pub subscription_id: i64,
    /// When the message was made, UTC.
    pub created_at: String,
    pub events: Vec<AlertEvent>,
}

/// One event in a [`WebhookBody`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct AlertEvent {
    pub id: i64,
    pub kind: EventKind,
    pub pump_id: i64,
    pub serial: String,
    pub site: String,
    pub pump_type: String,
    pub old_state: Option<String>,
    pub new_state: Option<String>,
    pub test_id: Option<i64>,
    pub tested_at: Option<String>,
    /// Y_rslope (1 = a nominal pump).
    pub leakage_factor: Option<f64>,
    /// m³/s at `reference_pressure_pa`.
    pub case_drain_ref_m3_s: Option<f64>,
    pub reference_pressure_pa: Option<f64>,
    pub warning_m3_s: Option<f64>,
    pub limit_m3_s: Option<f64>,
    pub projected_limit_at: Option<String>,
    pub detail: String,
    pub created_at: String,
    /// The pump's page in the dashboard.
    pub pump_url: String,
}
