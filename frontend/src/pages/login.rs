//! Sign in; afterwards back to the page that asked (`?next=`).

use leptos::{ev::SubmitEvent, prelude::*};
use leptos_router::hooks::use_query_map;

use crate::{api, components::problem::ProblemView, session::use_session};

#[component]
pub fn LoginPage() -> impl IntoView {
    let session = use_session();
    let query = use_query_map();
    let username = RwSignal::new(String::new());
    let password = RwSignal::new(String::new());
    let sign_in = Action::new_local(|(username, password): &(String, String)| {
        api::login(username.clone(), password.clone())
    });
    Effect::new(move || {
        if let Some(Ok(info)) = sign_in.value().get() {
            session.info.set(Some(info));
            session.checked.set(true);
            // A full load: every page starts from a known session.
            let next = api::safe_next(query.get_untracked().get("next").as_deref());
            if let Some(w) = web_sys::window() {
                let _ = w.location().assign(&next);
            }
        }
    });
    // Until the next page has loaded after a sign-in, or the problem is in.
    let pending = move || sign_in.pending().get() || matches!(sign_in.value().get(), Some(Ok(_)));
    let submit = move |ev: SubmitEvent| {
        ev.prevent_default();
        sign_in.dispatch_local((username.get_untracked(), password.get_untracked()));
    };
    view! {
        <section class="login card">
            <h2>"Sign in"</h2>
            <form on:submit=submit>
                <label for="username">"User name"</label>
                <input id="username" name="username" autocomplete="username" required bind:value=username/>
                <label for="password">"Password"</label>
                <input id="password" name="password" type="password" autocomplete="current-password"
                    required bind:value=password/>
                <button id="sign-in" type="submit" disabled=pending>
                    {move || if pending() { "Signing in…" } else { "Sign in" }}
                </button>
            </form>
            {move || match sign_in.value().get() {
                Some(Err(p)) => Some(view! { <ProblemView problem=p/> }),
                _ => None,
            }}
        </section>
    }
}
