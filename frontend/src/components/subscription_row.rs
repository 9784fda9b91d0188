//! One alert subscription: where it goes, its filter, its messages by state; "send a test",
//! pause or resume, and its delivery log.

use leptos::prelude::*;
use pumpwatch_wire::alerts::{Channel, Subscription};

use crate::{api, chart, components::problem::ProblemView};

#[component]
pub fn SubscriptionRow(subscription: Subscription, on_changed: Callback<()>) -> impl IntoView {
    let s = subscription;
    let id = s.id;
    let test = Action::new_local(move |_: &()| async move { api::test_subscription(id).await });
    let pause = Action::new_local(move |paused: &bool| {
        let paused = *paused;
        async move { api::pause_subscription(id, paused).await }
    });
    Effect::new(move || {
        if let Some(Ok(_)) = pause.value().get() {
            on_changed.run(());
        }
    });
    let show_log = RwSignal::new(false);
    let log = LocalResource::new(move || async move {
        // Read again when a test was sent.
        let _ = test.value().get();
        if show_log.get() {
            api::deliveries(id).await.map(Some)
        } else {
            Ok(None)
        }
    });
    let paused = s.paused;
    let channel = match s.channel {
        Channel::Webhook => "webhook",
        Channel::Email => "e-mail",
    };
    let filter = format!(
        "{}; {}{}",
        s.site.clone().unwrap_or_else(|| "every site".into()),
        s.kinds
            .as_ref()
            .map(|k| k
                .iter()
                .map(|k| k.describe())
                .collect::<Vec<_>>()
                .join(", "))
            .unwrap_or_else(|| "every event".into()),
        if s.digest { "; daily digest" } else { "" }
    );
    view! {
        <li class="subscription" data-subscription-id=id.to_string()>
            <strong>{s.name.clone()}</strong> " — " {channel} " " <code>{s.target.clone()}</code>
            <span class="hint">" (" {filter} ")"</span>
            <span class="counts" data-failed=s.failed.to_string()>
                {format!(" {} delivered, {} pending, {} failed", s.delivered, s.pending, s.failed)}
                {paused.then_some(" — paused")}
            </span>
            <div class="actions">
                <button class="secondary small" data-action="send-test"
                    disabled=move || test.pending().get()
                    on:click=move |_| { test.dispatch_local(()); show_log.set(true); }>"Send a test"</button>
                <button class="secondary small" data-action="pause"
                    on:click=move |_| { pause.dispatch_local(!paused); }>{if paused { "Resume" } else { "Pause" }}</button>
                <button class="secondary small" data-action="deliveries"
                    on:click=move |_| show_log.update(|v| *v = !*v)>"Delivery log"</button>
            </div>
            {move || match test.value().get() {
                Some(Ok(sent)) => Some(view! { <p class="hint" data-test-sent=sent.job_id.to_string()>{format!("Test queued (job {}).", sent.job_id)}</p> }.into_any()),
                Some(Err(p)) => Some(view! { <ProblemView problem=p/> }.into_any()),
                None => None,
            }}
            {move || match log.get() {
                None => Some(view! { <p class="hint loading">"Loading the log…"</p> }.into_any()),
                Some(Err(p)) => Some(view! { <ProblemView problem=p/> }.into_any()),
                Some(Ok(None)) => None,
                Some(Ok(Some(rows))) => Some(view! {
                    <table class="deliveries">
                        <thead><tr><th>"Queued"</th><th>"Kind"</th><th>"State"</th><th>"Attempts"</th><th>"Code"</th><th>"Last error"</th></tr></thead>
                        <tbody>
                            {rows.into_iter().map(|d| view! {
                                <tr data-state=d.state.clone()>
                                    <td>{chart::date_of(&d.created_at)}</td>
                                    <td>{d.kind.clone()}</td>
                                    <td>{d.state.clone()}</td>
                                    <td class="num">{d.attempts}</td>
                                    <td class="num">{d.status_code.map_or("–".into(), |c| c.to_string())}</td>
                                    <td>{d.error.clone().unwrap_or_default()}</td>
                                </tr>
                            }).collect_view()}
                        </tbody>
                    </table>
                }.into_any()),
            }}
        </li>
    }
}
