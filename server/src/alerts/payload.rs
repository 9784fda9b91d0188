//! What a message says: the webhook's JSON body ([`WebhookBody`]), the e-mail's subject and
//! text, and the idempotency keys.

use chrono::{DateTime, Duration, TimeZone as _, Utc};
use pumpwatch_wire::alerts::{AlertEvent, EventKind, WebhookBody};

use super::AlertSettings;
use crate::db::events::EventRow;

/// The idempotency key of event `event_id`'s message to subscription `subscription_id`.
pub fn event_key(event_id: i64, subscription_id: i64) -> String {
    format!("event-{event_id}-subscription-{subscription_id}")
}

/// The idempotency key of subscription `subscription_id`'s digest that goes out at `due` (to the
/// hour, as it always was for daily digests; to the second when a period is not whole hours).
pub fn digest_key(subscription_id: i64, due: DateTime<Utc>) -> String {
    let at = if due.timestamp().rem_euclid(3600) == 0 {
        due.format("%Y-%m-%dT%H")
    } else {
        due.format("%Y-%m-%dT%H:%M:%S")
    };
    format!("digest-{at}-subscription-{subscription_id}")
}

/// The digest that holds an event recorded at `at`: the first digest time at or after it. Digests
/// go out every `period` from `hour` UTC (a day: once a day at that hour; 8 h: at that hour
/// and 8 and 16 hours later), each with the events recorded in the `period` before it.
pub fn digest_due(at: DateTime<Utc>, hour: u32, period: Duration) -> DateTime<Utc> {
    let period_ms = period.num_milliseconds().max(1);
    let anchor_ms = i64::from(hour.min(23)) * 3_600_000;
    let since = at.timestamp_millis() - anchor_ms;
    let k = since.div_euclid(period_ms) + i64::from(since.rem_euclid(period_ms) != 0);
    Utc.timestamp_millis_opt(anchor_ms + k * period_ms)
        .single()
        .unwrap_or(at)
}

/// Event `e` as a message shows it, with the link to its pump's page.
pub fn alert_event(settings: &AlertSettings, e: &EventRow) -> AlertEvent {
    AlertEvent {
        id: e.id,
        kind: EventKind::parse(&e.kind).unwrap_or(EventKind::StatusChanged),
        pump_id: e.pump_id,
        serial: e.serial.clone(),
        site: e.site.clone(),
        pump_type: e.pump_type.clone(),
        old_state: e.old_state.clone(),
        new_state: e.new_state.clone(),
        test_id: e.test_id,
        tested_at: e.tested_at.clone(),
        leakage_factor: e.leakage_factor,
        case_drain_ref_m3_s: e.case_drain_ref_m3_s,
        reference_pressure_pa: e.reference_pressure_pa,
        warning_m3_s: e.warning_m3_s,
        limit_m3_s: e.limit_m3_s,
        projected_limit_at: e.projected_limit_at.clone(),
        detail: e.detail.clone(),
        created_at: e.created_at.clone(),
        pump_url: pump_url(settings, e.pump_id),
    }
}

/// The dashboard's page of pump `id`.
pub fn pump_url(settings: &AlertSettings, id: i64) -> String {
    format!("{}/pumps/{id}", settings.public_url.trim_end_matches('/'))
}

/// A message's body.
pub fn body(
    settings: &AlertSettings,
    key: &str,
    kind: &str,
    subscription_id: i64,
    now: &str,
    events: &[EventRow],
) -> WebhookBody {
    WebhookBody {
        delivery: key.to_owned(),
        kind: kind.to_owned(),
        subscription_id,
        created_at: now.to_owned(),
        events: events.iter().map(|e| alert_event(settings, e)).collect(),
    }
}

/// An e-mail's subject for `body`.
pub fn subject(body: &WebhookBody) -> String {
    match (body.kind.as_str(), body.events.as_slice()) {
        ("test", _) => "PumpWatch: test message".to_owned(),
        ("event", [e]) => format!("PumpWatch: pump {} — {}", e.serial, headline(e)),
        (_, events) => format!("PumpWatch: {} alerts today", events.len()),
    }
}

/// One line about an event: "status warning (was below)".
fn headline(e: &AlertEvent) -> String {
    let state = |s: &Option<String>| s.clone().unwrap_or_else(|| "none".into());
    match e.kind {
        EventKind::StatusChanged => {
            format!(
                "status {} (was {})",
                state(&e.new_state),
                state(&e.old_state)
            )
        }
        EventKind::LimitWithinHorizon => format!(
            "limit projected for {}",
            e.projected_limit_at.as_deref().unwrap_or("?")
        ),
        EventKind::NotAssessable => "a test could not be assessed".to_owned(),
    }
}

/// An e-mail's text for `body`: per event the pump, what happened, the estimate, the limits (in
/// L/min and MPa, as the dashboard shows them) and the pump's page.
pub fn text(body: &WebhookBody) -> String {
    let mut out = String::new();
    if body.kind == "test" {
        out.push_str(
            "This is a test message from PumpWatch: this subscription's e-mails reach you.\n",
        );
    }
    for e in &body.events {
        out.push_str(&format!(
            "Pump {} ({}, site {}): {}\n",
            e.serial,
            e.pump_type,
            e.site,
            headline(e)
        ));
        if let Some(t) = &e.tested_at {
            out.push_str(&format!(
                "  test {} of {t}\n",
                e.test_id.unwrap_or_default()
            ));
        }
        if let Some(y) = e.leakage_factor {
            out.push_str(&format!("  estimate: leakage factor Y_rslope {y:.3}\n"));
        }
        let mpa = e.reference_pressure_pa.map(|p| p / 1e6);
        if let (Some(q), Some(p)) = (e.case_drain_ref_m3_s, mpa) {
            out.push_str(&format!(
                "  case-drain flow {:.2} L/min at {p:.2} MPa\n",
                q * 60_000.0
            ));
        }
        if let (Some(w), Some(l), Some(p)) = (e.warning_m3_s, e.limit_m3_s, mpa) {
            out.push_str(&format!(
                "  limit {:.2} L/min at {p:.2} MPa (warning at {:.2} L/min)\n",
                l * 60_000.0,
                w * 60_000.0
            ));
        }
        if let Some(at) = &e.projected_limit_at {
            out.push_str(&format!("  projected to reach the limit on {at}\n"));
        }
        if !e.detail.is_empty() {
            out.push_str(&format!("  {}\n", e.detail));
        }
        out.push_str(&format!("  {}\n\n", e.pump_url));
    }
    out.push_str(&format!("Delivery {}\n", body.delivery));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_event_goes_into_the_next_digest_at_or_after_it() {
        let at = |s: &str| DateTime::parse_from_rfc3339(s).unwrap().with_timezone(&Utc);
        let day = Duration::days(1);
        assert_eq!(
            digest_due(at("2026-12-01T05:59:00Z"), 6, day),
            at("2026-12-01T06:00:00Z")
        );
        // At the digest time itself: that digest (its window ends there, inclusive).
        assert_eq!(
            digest_due(at("2026-12-01T06:00:00Z"), 6, day),
            at("2026-12-01T06:00:00Z")
        );
        assert_eq!(
            digest_due(at("2026-12-01T06:00:00.001Z"), 6, day),
            at("2026-12-02T06:00:00Z")
        );
        // Shift digests every 8 h from 06:00: 06, 14, 22.
        let shift = Duration::hours(8);
        assert_eq!(
            digest_due(at("2026-12-01T13:00:00Z"), 6, shift),
            at("2026-12-01T14:00:00Z")
        );
        assert_eq!(
            digest_due(at("2026-12-01T22:30:00Z"), 6, shift),
            at("2026-12-02T06:00:00Z")
        );
        assert_eq!(
            digest_due(at("2026-12-02T01:00:00Z"), 6, shift),
            at("2026-12-02T06:00:00Z")
        );
        assert_eq!(
            digest_key(3, at("2026-12-02T06:00:00Z")),
            "digest-2026-12-02T06-subscription-3"
        );
        assert_eq!(
            digest_key(3, at("2026-12-02T06:00:10Z")),
            "digest-2026-12-02T06:00:10-subscription-3"
        );
    }
}
