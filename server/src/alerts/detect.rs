//! Which events a pump's recomputed health implies, from what it said before and what it says
//! now: pure, so that every rule is tested without a store.

use pumpwatch_wire::alerts::EventKind;

use crate::domain::time;

/// A change the new health implies (the caller adds the cause: test, estimate, limits).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Change {
    pub kind: EventKind,
    pub old_state: Option<String>,
    pub new_state: Option<String>,
}

/// What the health says, before or after.
#[derive(Debug, Clone, Copy, Default)]
pub struct HealthState<'a> {
    /// below, warning, beyond; `None` without an estimate.
    pub status: Option<&'a str>,
    /// When the trend reaches the limit, stored text.
    pub projected_limit_at: Option<&'a str>,
}

/// The instant the horizon is measured from, Unix seconds: the date of the test that gave the
/// latest estimate (`tested_at`), or now without one. An event says what the data says — "at
/// its test of 1 September the trend reaches the limit 60 days later" — so re-assessing the
/// same tests next month, or uploading last year's tests late, records the same events as on
/// the day; and a pump whose latest test is old and whose projected date has passed is within
/// the horizon (past dates count as within) whichever way it is measured.
pub fn horizon_origin_s(tested_at: Option<&str>) -> f64 {
    tested_at
        .and_then(time::unix_s)
        .unwrap_or_else(|| time::now_ms() as f64 / 1000.0)
}

/// The changes from `old` (`None`: the pump had no health yet) to `new`, the horizon `horizon_s`
/// measured from `now_s` (Unix seconds, [`horizon_origin_s`]):
///
/// - the status changed, either way; a pump's first status only when it is not `below` (a new
///   pump that is fine is nothing to act on);
/// - the projected limit date is within the horizon (or past) and was not before (no date, or
///   a later one): each entry into the horizon once, again only after it left it.
pub fn changes(
    old: Option<HealthState<'_>>,
    new: HealthState<'_>,
    now_s: f64,
    horizon_s: f64,
) -> Vec<Change> {
    let mut out = Vec::new();
    let old_status = old.and_then(|o| o.status);
    if let Some(new_status) = new.status
        && old_status != Some(new_status)
        && !(old_status.is_none() && new_status == "below")
    {
        out.push(Change {
            kind: EventKind::StatusChanged,
            old_state: old_status.map(str::to_owned),
            new_state: Some(new_status.to_owned()),
        });
    }
    let within = |at: Option<&str>| {
        at.and_then(time::unix_s)
            .is_some_and(|t| t <= now_s + horizon_s)
    };
    let old_at = old.and_then(|o| o.projected_limit_at);
    if within(new.projected_limit_at) && !within(old_at) {
        out.push(Change {
            kind: EventKind::LimitWithinHorizon,
            old_state: Some(if old_at.is_some() { "outside" } else { "none" }.to_owned()),
            new_state: Some("within".to_owned()),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const DAY: f64 = 86_400.0;
    // 2026-12-01T00:00:00Z
    const NOW: f64 = 1_796_083_200.0;

    fn state<'a>(status: Option<&'a str>, at: Option<&'a str>) -> HealthState<'a> {
        HealthState {
            status,
            projected_limit_at: at,
        }
    }

    fn kinds(c: &[Change]) -> Vec<(EventKind, Option<&str>, Option<&str>)> {
        c.iter()
            .map(|c| (c.kind, c.old_state.as_deref(), c.new_state.as_deref()))
            .collect()
    }

    #[test]
    fn status_changes_both_ways_and_only_when_it_changes() {
        let up = changes(
            Some(state(Some("below"), None)),
            state(Some("warning"), None),
            NOW,
            90.0 * DAY,
        );
        assert_eq!(
            kinds(&up),
            [(EventKind::StatusChanged, Some("below"), Some("warning"))]
        );
        let down = changes(
            Some(state(Some("beyond"), None)),
            state(Some("warning"), None),
            NOW,
            90.0 * DAY,
        );
        assert_eq!(
            kinds(&down),
            [(EventKind::StatusChanged, Some("beyond"), Some("warning"))]
        );
        let same = changes(
            Some(state(Some("warning"), None)),
            state(Some("warning"), None),
            NOW,
            90.0 * DAY,
        );
        assert!(same.is_empty());
    }

    #[test]
    fn a_first_status_is_an_event_unless_below() {
        assert!(changes(None, state(Some("below"), None), NOW, 90.0 * DAY).is_empty());
        assert!(
            changes(
                Some(state(None, None)),
                state(Some("below"), None),
                NOW,
                90.0 * DAY
            )
            .is_empty()
        );
        let first = changes(None, state(Some("beyond"), None), NOW, 90.0 * DAY);
        assert_eq!(
            kinds(&first),
            [(EventKind::StatusChanged, None, Some("beyond"))]
        );
        // Losing every estimate is no status to report.
        assert!(
            changes(
                Some(state(Some("warning"), None)),
                state(None, None),
                NOW,
                1.0
            )
            .is_empty()
        );
    }

    #[test]
    fn the_limit_date_counts_when_it_first_enters_the_horizon() {
        let in_80_days = time::from_unix_s(NOW + 80.0 * DAY).unwrap();
        let in_100_days = time::from_unix_s(NOW + 100.0 * DAY).unwrap();
        let past = time::from_unix_s(NOW - 5.0 * DAY).unwrap();
        let h = 90.0 * DAY;
        // Outside, then inside: one event.
        let entered = changes(
            Some(state(Some("below"), Some(&in_100_days))),
            state(Some("below"), Some(&in_80_days)),
            NOW,
            h,
        );
        assert_eq!(
            kinds(&entered),
            [(
                EventKind::LimitWithinHorizon,
                Some("outside"),
                Some("within")
            )]
        );
        // Inside and still inside (the date moved): none.
        assert!(
            changes(
                Some(state(Some("below"), Some(&in_80_days))),
                state(Some("below"), Some(&past)),
                NOW,
                h
            )
            .is_empty()
        );
        // No date before, a date already past now: within.
        let none_before = changes(
            Some(state(Some("warning"), None)),
            state(Some("warning"), Some(&past)),
            NOW,
            h,
        );
        assert_eq!(
            kinds(&none_before),
            [(EventKind::LimitWithinHorizon, Some("none"), Some("within"))]
        );
        // Beyond the horizon: none; a shorter horizon changes that.
        assert!(changes(None, state(Some("below"), Some(&in_100_days)), NOW, h).is_empty());
        assert_eq!(
            changes(
                None,
                state(Some("below"), Some(&in_100_days)),
                NOW,
                120.0 * DAY
            )
            .len(),
            1
        );
    }

    #[test]
    fn the_horizon_is_measured_from_the_test_date() {
        let tested = "2026-09-01T08:00:00.000Z";
        let t = time::unix_s(tested).unwrap();
        assert_eq!(horizon_origin_s(Some(tested)), t);
        // A projected date 60 days after the test is within 90 days of it, though it is long
        // past when the recompute happens a year later: the event is the data's, not the clock's.
        let at = time::from_unix_s(t + 60.0 * DAY).unwrap();
        let c = changes(
            Some(state(Some("warning"), None)),
            state(Some("warning"), Some(&at)),
            horizon_origin_s(Some(tested)),
            90.0 * DAY,
        );
        assert_eq!(c.len(), 1);
        // 120 days after the test: not within 90 days of it.
        let later = time::from_unix_s(t + 120.0 * DAY).unwrap();
        assert!(
            changes(
                Some(state(Some("warning"), None)),
                state(Some("warning"), Some(&later)),
                horizon_origin_s(Some(tested)),
                90.0 * DAY,
            )
            .is_empty()
        );
        // Without a test: now.
        let now = time::now_ms() as f64 / 1000.0;
        assert!((horizon_origin_s(None) - now).abs() < 5.0);
    }

    #[test]
    fn both_at_once() {
        let soon = time::from_unix_s(NOW + 10.0 * DAY).unwrap();
        let c = changes(
            Some(state(Some("below"), None)),
            state(Some("warning"), Some(&soon)),
            NOW,
            90.0 * DAY,
        );
        assert_eq!(c.len(), 2);
        assert_eq!(c[0].kind, EventKind::StatusChanged);
        assert_eq!(c[1].kind, EventKind::LimitWithinHorizon);
    }
}
