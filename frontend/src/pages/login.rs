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
    let pending = RwSignal::new(false);
    let problem = RwSignal::new(None::<api::Problem>);
    let submit = move |ev: SubmitEvent| {
        ev.prevent_default();
        pending.set(true);
        let next = api::safe_next(query.get_untracked().get("next").as_deref());
        leptos::task::spawn_local(async move {
            match api::login(username.get_untracked(), password.get_untracked()).await {
                Ok(info) => {
                    session.info.set(Some(info));
                    session.checked.set(true);
                    // A full load: every page starts from a known session.
                    if let Some(w) = web_sys::window() {
                        let _ = w.location().assign(&next);
                    }
                }
                Err(p) => {
                    problem.set(Some(p));
                    pending.set(false);
                }
            }
        });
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
                <button id="sign-in" type="submit" disabled=move || pending.get()>
                    {move || if pending.get() { "Signing in…" } else { "Sign in" }}
                </button>
            </form>
            {move || problem.get().map(|p| view! { <ProblemView problem=p/> })}
        </section>
    }
}
