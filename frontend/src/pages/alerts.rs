//! Alerts: the recent events per site, those not acknowledged first (acknowledged with a note
//! by anyone signed in), and — for managers, engineers and admins — the subscriptions that send
//! them by webhook or e-mail, with "send a test" and each one's delivery log.

use std::collections::BTreeMap;

use leptos::prelude::*;
use pumpwatch_wire::{alerts::Event, auth::Permission};

use crate::{
    api,
    components::{event_row::EventRow, problem::ProblemView, subscription_list::Subscriptions},
    session::use_session,
};

#[component]
pub fn AlertsPage() -> impl IntoView {
    let session = use_session();
    let events = LocalResource::new(|| api::events(None, None));
    let refetch = Callback::new(move |()| events.refetch());
    let by_site = move || match events.get() {
        None => view! { <p class="hint loading">"Loading the events…"</p> }.into_any(),
        Some(Err(p)) => view! { <ProblemView problem=p/> }.into_any(),
        Some(Ok(list)) if list.is_empty() => {
            view! { <p class="hint">"No events yet: every pump is as it was."</p> }.into_any()
        }
        Some(Ok(list)) => {
            let mut sites: BTreeMap<String, Vec<Event>> = BTreeMap::new();
            for e in list {
                sites.entry(e.site.clone()).or_default().push(e);
            }
            sites
                .into_iter()
                .map(|(site, events)| {
                    let open = events.iter().filter(|e| e.acknowledged_at.is_none()).count();
                    view! {
                        <h3 data-site=site.clone()>{site.clone()} <span class="hint">{format!(" {open} open of {}", events.len())}</span></h3>
                        <div class="table-wrap">
                            <table class="events">
                                <thead><tr>
                                    <th>"Tested"</th><th>"Pump"</th><th>"Event"</th><th>"What"</th>
                                    <th>"Estimate"</th><th>"Acknowledged"</th>
                                </tr></thead>
                                <tbody>
                                    {events.into_iter().map(|event| view! { <EventRow event on_acknowledged=refetch/> }).collect_view()}
                                </tbody>
                            </table>
                        </div>
                    }
                })
                .collect_view()
                .into_any()
        }
    };
    view! {
        <section class="alerts">
            <h2>"Alerts"</h2>
            <p class="lead">"Status changes, limit dates within the horizon and tests that could not be assessed, per site; those not acknowledged first."</p>
            {by_site}
            {move || session.may(Permission::Alerts).then(|| view! { <Subscriptions/> })}
        </section>
    }
}
