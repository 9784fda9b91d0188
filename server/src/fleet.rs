//! Keeping `pump_health` true: after anything that changes a pump's estimates or limits, its
//! health is recomputed (by `core::fleet`) in the same transaction, and the events the change
//! implies (`crate::alerts`) are recorded with their messages in it too.
//!
//! [`snapshot`]: the fleet kept in memory between changes, indexed for pages and summaries.

pub mod snapshot;

use crate::db::Tx;
use pumpwatch_core::{
    fleet::{self, Observation},
    params::PumpParams,
};

use crate::{
    alerts::{
        self, AlertSettings,
        detect::{self, HealthState},
    },
    db::{self, events::NewEvent, pump_health::HealthValues},
    domain::time,
    pipeline,
};

/// Level of the trend's confidence interval.
pub const TREND_LEVEL: f64 = 0.9;

/// The case-drain flow at `reference_pa` of a pump whose leakage conductance is `r_slope`, m³/s.
pub fn case_drain_at(params: &PumpParams, r_slope_m3_s_pa: f64, reference_pa: f64) -> f64 {
    PumpParams {
        r_slope_m3_s_pa,
        ..params.clone()
    }
    .case_drain_flow_m3_s(reference_pa)
}

/// Recompute and store pump `pump_id`'s health, and record the events its change implies (a
/// status change, the projected limit date entering the horizon) with their messages. Returns
/// how many delivery jobs were queued (the caller wakes the workers after commit when any).
pub async fn recompute(
    tx: &mut Tx,
    pump_id: i64,
    alert_settings: &AlertSettings,
) -> anyhow::Result<usize> {
    let pump = db::pumps::find(&mut *tx, pump_id)
        .await?
        .ok_or_else(|| anyhow::anyhow!("pump {pump_id} vanished"))?;
    let pump_type = db::pump_types::find(&mut *tx, pump.pump_type_id)
        .await?
        .ok_or_else(|| anyhow::anyhow!("pump type {} vanished", pump.pump_type_id))?;
    let params = pipeline::type_params(&pump_type)?;
    let limits = pipeline::effective_limits(&pump, &pump_type);
    let history = db::assessments::history(&mut *tx, pump_id).await?;
    let mut observations = Vec::with_capacity(history.len());
    for h in &history {
        let t_s = time::unix_s(&h.tested_at).ok_or_else(|| {
            anyhow::anyhow!("test {} has a damaged time {:?}", h.test_id, h.tested_at)
        })?;
        observations.push(Observation {
            t_s,
            case_drain_m3_s: case_drain_at(
                &params,
                h.r_slope_m3_s_pa,
                limits.reference_pressure_pa,
            ),
        });
    }
    let health = fleet::health(&observations, &limits, TREND_LEVEL)?;
    let latest = history.last();
    let values = HealthValues {
        observations: history.len() as i64,
        latest_test_id: latest.map(|h| h.test_id),
        latest_tested_at: latest.map(|h| h.tested_at.clone()),
        leakage_factor: latest.map(|h| h.leakage_factor),
        leakage_lower: latest.map(|h| h.leakage_lower),
        leakage_upper: latest.map(|h| h.leakage_upper),
        case_drain_ref_m3_s: health.latest.map(|o| o.case_drain_m3_s),
        status: health.status.map(|s| s.as_str().to_owned()),
        trend_json: health
            .trend
            .as_ref()
            .map(serde_json::to_string)
            .transpose()?,
        trend_direction: health
            .trend
            .as_ref()
            .map(|t| serde_json::to_value(t.direction))
            .transpose()?
            .and_then(|v| v.as_str().map(str::to_owned)),
        projected_limit_at: health.projected_limit_t_s.and_then(time::from_unix_s),
        projected_warning_at: health.projected_warning_t_s.and_then(time::from_unix_s),
    };
    let before = db::pump_health::stored(&mut *tx, pump_id).await?;
    db::pump_health::upsert(&mut *tx, pump_id, &values, &time::now_text()).await?;
    let changes = detect::changes(
        before.as_ref().map(|b| HealthState {
            status: b.status.as_deref(),
            projected_limit_at: b.projected_limit_at.as_deref(),
        }),
        HealthState {
            status: values.status.as_deref(),
            projected_limit_at: values.projected_limit_at.as_deref(),
        },
        detect::horizon_origin_s(latest.map(|h| h.tested_at.as_str())),
        alert_settings.horizon.as_secs_f64(),
    );
    let events: Vec<NewEvent> = changes
        .into_iter()
        .map(|c| NewEvent {
            pump_id,
            kind: c.kind.as_str(),
            old_state: c.old_state,
            new_state: c.new_state,
            test_id: latest.map(|h| h.test_id),
            assessment_id: latest.map(|h| h.assessment_id),
            estimator_id: latest.map(|h| h.estimator_id),
            tested_at: latest.map(|h| h.tested_at.clone()),
            leakage_factor: values.leakage_factor,
            case_drain_ref_m3_s: values.case_drain_ref_m3_s,
            reference_pressure_pa: Some(limits.reference_pressure_pa),
            warning_m3_s: Some(limits.warning_m3_s),
            limit_m3_s: Some(limits.limit_m3_s),
            projected_limit_at: values.projected_limit_at.clone(),
            detail: String::new(),
            dedup_key: None,
        })
        .collect();
    if events.is_empty() {
        return Ok(0);
    }
    Ok(alerts::record(tx, alert_settings, &events).await?.jobs)
}
