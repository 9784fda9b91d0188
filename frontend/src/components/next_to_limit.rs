//! The pumps whose trend reaches their service limit soonest, within the summary's horizon.

use leptos::prelude::*;
use leptos_router::components::A;
use pumpwatch_wire::fleet::PumpBrief;

use crate::{
    chart,
    components::status::{StatusBadge, arrow},
    session::units,
};

#[component]
pub fn NextToLimit(pumps: Vec<PumpBrief>, total: usize, horizon_days: f64) -> impl IntoView {
    let u = units();
    let heading = format!(
        "Next to reach the limit: {total} pump{} within {horizon_days:.0} days",
        if total == 1 { "" } else { "s" }
    );
    if pumps.is_empty() {
        return view! {
            <section class="next-to-limit" data-next-to-limit="0">
                <h3>{heading}</h3>
                <p class="hint">"No pump's trend reaches its limit within the horizon."</p>
            </section>
        }
        .into_any();
    }
    let rows = pumps
        .into_iter()
        .map(|p| {
            let (arrow_text, word) = p.trend.map(arrow).unwrap_or(("", "no trend"));
            let serial = p.serial.clone();
            view! {
                <tr data-serial=p.serial>
                    <td><A href=format!("/pumps/{}", p.id)>{serial}</A></td>
                    <td>{p.site.clone()}</td>
                    <td>{p.projected_limit_at.as_deref().map(chart::date_of).unwrap_or_default()}</td>
                    <td class="num">{p.case_drain_ref_m3_s.map_or("–".into(), |f| u.flow(f))}</td>
                    <td class="num">{p.limit_fraction.map_or("–".into(), |f| format!("{:.0} %", f * 100.0))}</td>
                    <td><StatusBadge status=p.status.clone()/></td>
                    <td class="trend" title=word aria-label=word>{arrow_text}</td>
                </tr>
            }
        })
        .collect_view();
    view! {
        <section class="next-to-limit" data-next-to-limit=total.to_string()>
            <h3>{heading}</h3>
            <div class="table-wrap">
                <table class="next">
                    <thead><tr>
                        <th>"Serial"</th><th>"Site"</th><th>"Limit reached"</th>
                        <th class="num">"Case drain"</th><th class="num">"Of limit"</th>
                        <th>"Status"</th><th>"Trend"</th>
                    </tr></thead>
                    <tbody>{rows}</tbody>
                </table>
            </div>
        </section>
    }
    .into_any()
}
