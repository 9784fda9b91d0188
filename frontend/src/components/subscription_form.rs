//! A new alert subscription: a webhook (URL and signing secret) or an e-mail address, filtered
//! by site and event kinds, at once or as a daily digest.

use leptos::{ev::SubmitEvent, prelude::*};
use pumpwatch_wire::alerts::{Channel, EventKind, NewSubscription, Subscription};

use crate::{api, components::problem::ProblemView};

#[component]
pub fn SubscriptionForm(on_created: Callback<Subscription>) -> impl IntoView {
    let name = RwSignal::new(String::new());
    let email = RwSignal::new(false);
    let target = RwSignal::new(String::new());
    let secret = RwSignal::new(String::new());
    let site = RwSignal::new(String::new());
    let digest = RwSignal::new(false);
    let kinds = EventKind::ALL.map(|k| (k, RwSignal::new(true)));
    let create = Action::new_local(|body: &NewSubscription| {
        let body = body.clone();
        async move { api::create_subscription(&body).await }
    });
    Effect::new(move || {
        if let Some(Ok(s)) = create.value().get() {
            on_created.run(s);
            name.set(String::new());
            target.set(String::new());
            secret.set(String::new());
        }
    });
    let submit = move |ev: SubmitEvent| {
        ev.prevent_default();
        let chosen: Vec<EventKind> = kinds
            .iter()
            .filter(|(_, on)| on.get_untracked())
            .map(|(k, _)| *k)
            .collect();
        let is_email = email.get_untracked();
        let site = site.get_untracked();
        create.dispatch_local(NewSubscription {
            name: name.get_untracked(),
            channel: if is_email {
                Channel::Email
            } else {
                Channel::Webhook
            },
            target: target.get_untracked(),
            secret: (!is_email).then(|| secret.get_untracked()),
            site: (!site.trim().is_empty()).then_some(site),
            pump_type_id: None,
            kinds: (chosen.len() < EventKind::ALL.len()).then_some(chosen),
            digest: digest.get_untracked(),
        });
    };
    view! {
        <details class="card" data-action="new-subscription">
            <summary>"New subscription"</summary>
            <form class="stack" on:submit=submit>
                <label for="sub-name">"Name"</label>
                <input id="sub-name" required maxlength="100" bind:value=name/>
                <fieldset>
                    <legend>"Channel"</legend>
                    <label><input type="radio" name="sub-channel" checked=move || !email.get()
                        on:change=move |_| email.set(false)/>" Webhook"</label>
                    <label><input type="radio" name="sub-channel" checked=move || email.get()
                        on:change=move |_| email.set(true)/>" E-mail"</label>
                </fieldset>
                <label for="sub-target">{move || if email.get() { "E-mail address" } else { "URL (https:// or http://)" }}</label>
                <input id="sub-target" required bind:value=target/>
                {move || (!email.get()).then(|| view! {
                    <label for="sub-secret">"Signing secret (16–200 characters)"</label>
                    <input id="sub-secret" type="password" minlength="16" maxlength="200" bind:value=secret/>
                })}
                <label for="sub-site">"Only the site (empty: every site)"</label>
                <input id="sub-site" maxlength="100" bind:value=site/>
                <fieldset>
                    <legend>"Events"</legend>
                    {kinds.map(|(k, on)| view! {
                        <label><input type="checkbox" data-kind=k.as_str() bind:checked=on/>" " {k.describe()}</label>
                    }).into_iter().collect_view()}
                </fieldset>
                <label><input type="checkbox" id="sub-digest" bind:checked=digest/>" One daily digest instead of a message per event"</label>
                <button type="submit" disabled=move || create.pending().get()>"Subscribe"</button>
            </form>
            {move || match create.value().get() {
                Some(Err(p)) => Some(view! { <ProblemView problem=p/> }),
                _ => None,
            }}
        </details>
    }
}
