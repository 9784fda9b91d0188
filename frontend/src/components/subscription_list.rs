//! The alert subscriptions, each with its actions and log, and the form for a new one.

use leptos::prelude::*;

use crate::{
    api,
    components::{
        problem::ProblemView, subscription_form::SubscriptionForm,
        subscription_row::SubscriptionRow,
    },
};

#[component]
pub fn Subscriptions() -> impl IntoView {
    let list = LocalResource::new(api::subscriptions);
    let changed = Callback::new(move |()| list.refetch());
    let created = Callback::new(move |_| list.refetch());
    view! {
        <h3>"Subscriptions"</h3>
        {move || match list.get() {
            None => view! { <p class="hint loading">"Loading the subscriptions…"</p> }.into_any(),
            Some(Err(p)) => view! { <ProblemView problem=p/> }.into_any(),
            Some(Ok(subs)) if subs.is_empty() => view! { <p class="hint">"Nobody is told yet."</p> }.into_any(),
            Some(Ok(subs)) => view! {
                <ul class="subscriptions">
                    {subs.into_iter().map(|subscription| view! { <SubscriptionRow subscription on_changed=changed/> }).collect_view()}
                </ul>
            }.into_any(),
        }}
        <SubscriptionForm on_created=created/>
    }
}
