//! One alert event as a table row: when, which pump, what happened, the estimate; while it is
//! not acknowledged, a note and the button that acknowledges it.

use leptos::prelude::*;
use leptos_router::components::A;
use pumpwatch_wire::alerts::{Event, EventKind};

use crate::{api, chart, components::problem::ProblemView, session::units};

/// What happened, in words: "below → warning".
pub fn what(e: &Event) -> String {
    let state = |s: &Option<String>| s.clone().unwrap_or_else(|| "none".into());
    match e.kind {
        EventKind::StatusChanged => format!("{} → {}", state(&e.old_state), state(&e.new_state)),
        EventKind::LimitWithinHorizon => format!(
            "limit projected for {}",
            e.projected_limit_at
                .as_deref()
                .map(chart::date_of)
                .unwrap_or_else(|| "?".into())
        ),
        EventKind::NotAssessable => format!("not assessable: {}", e.detail),
    }
}

#[component]
pub fn EventRow(event: Event, on_acknowledged: Callback<()>) -> impl IntoView {
    let id = event.id;
    let note = RwSignal::new(String::new());
    let acknowledge = Action::new_local(move |note: &String| {
        let note = note.clone();
        async move { api::acknowledge_event(id, note).await }
    });
    Effect::new(move || {
        if let Some(Ok(_)) = acknowledge.value().get() {
            on_acknowledged.run(());
        }
    });
    let u = units();
    let estimate = match (event.leakage_factor, event.case_drain_ref_m3_s) {
        (Some(y), Some(q)) => format!("Y_rslope {y:.3}, {}", u.flow(q)),
        (Some(y), None) => format!("Y_rslope {y:.3}"),
        _ => "–".into(),
    };
    let open = event.acknowledged_at.is_none();
    let state_class = format!(
        "event event-{} {}",
        event.new_state.clone().unwrap_or_default(),
        if open { "open" } else { "acknowledged" }
    );
    let acked = event.acknowledged_at.as_deref().map(|at| {
        format!(
            "acknowledged {} by {}{}",
            chart::date_of(at),
            event.acknowledged_by.clone().unwrap_or_default(),
            event
                .ack_note
                .as_deref()
                .filter(|n| !n.is_empty())
                .map(|n| format!(": {n}"))
                .unwrap_or_default()
        )
    });
    let when = chart::date_of(event.tested_at.as_deref().unwrap_or(&event.created_at));
    let what = what(&event);
    let serial = event.serial.clone();
    let pump_href = format!("/pumps/{}", event.pump_id);
    let kind = event.kind.describe();
    view! {
        <tr class=state_class data-event-id=id.to_string() data-open=open.to_string()>
            <td>{when}</td>
            <td><A href=pump_href>{serial}</A></td>
            <td>{kind}</td>
            <td>{what}</td>
            <td class="num">{estimate}</td>
            <td>
                {match acked {
                    Some(text) => view! { <span class="hint">{text}</span> }.into_any(),
                    None => view! {
                        <form class="ack" on:submit=move |ev| {
                            ev.prevent_default();
                            acknowledge.dispatch_local(note.get_untracked());
                        }>
                            <input aria-label="note" placeholder="note (what was done)" maxlength="1000" bind:value=note/>
                            <button type="submit" class="small" data-action="acknowledge"
                                disabled=move || acknowledge.pending().get()>"Acknowledge"</button>
                        </form>
                    }.into_any(),
                }}
                {move || match acknowledge.value().get() {
                    Some(Err(p)) => Some(view! { <ProblemView problem=p/> }),
                    _ => None,
                }}
            </td>
        </tr>
    }
}
