//! Register a pump met at the bench, from the upload form: for a test of a pump the fleet does
//! not hold yet.

use leptos::prelude::*;
use pumpwatch_wire::pumps::{Pump, PumpBody};

use crate::{api, components::problem::ProblemView};

#[component]
pub fn NewPump(on_created: Callback<Pump>) -> impl IntoView {
    let types = LocalResource::new(api::pump_types);
    let serial = RwSignal::new(String::new());
    let site = RwSignal::new(String::new());
    let type_id = RwSignal::new(String::new());
    let create = Action::new_local(|body: &PumpBody| {
        let body = body.clone();
        async move { api::create_pump(&body).await }
    });
    Effect::new(move || {
        if let Some(Ok(p)) = create.value().get() {
            on_created.run(p);
        }
    });
    let register = move |_| {
        create.dispatch_local(PumpBody {
            serial: serial.get_untracked(),
            pump_type_id: type_id.get_untracked().parse().unwrap_or(0),
            site: site.get_untracked(),
            location: String::new(),
            installed_on: None,
            limits: None,
            notes: String::new(),
        });
    };
    view! {
        <details class="new-pump">
            <summary>"Register a new pump"</summary>
            <div class="grid3">
                <label for="new-serial">"Serial"</label><input id="new-serial" bind:value=serial/><span></span>
                <label for="new-site">"Site"</label><input id="new-site" bind:value=site/><span></span>
                <label for="new-type">"Type"</label>
                <select id="new-type" on:change=move |e| type_id.set(event_target_value(&e))>
                    <option value="">"— type —"</option>
                    {move || types.get().and_then(|t| t.ok()).unwrap_or_default().into_iter().map(|t| view! {
                        <option value=t.id.to_string()>{t.name.clone()}</option>
                    }).collect_view()}
                </select>
                <span></span>
            </div>
            <button type="button" class="secondary" id="create-pump" on:click=register>"Register"</button>
            {move || match create.value().get() {
                Some(Err(p)) => Some(view! { <ProblemView problem=p/> }),
                _ => None,
            }}
        </details>
    }
}
