//! Accounts, for admins: who may sign in with which role; create, change the role, disable.

use leptos::{ev::SubmitEvent, prelude::*};
use pumpwatch_wire::auth::{NewUser, Role, UserChange};

use crate::{api, chart, components::problem::ProblemView, session::use_session};

#[component]
pub fn UsersPage() -> impl IntoView {
    let session = use_session();
    let users = LocalResource::new(api::users);
    // The last change's or creation's problem, cleared by the next that succeeds.
    let problem = RwSignal::new(None::<api::Problem>);
    let change = Action::new_local(|(id, body): &(i64, UserChange)| {
        let (id, body) = (*id, body.clone());
        async move { api::patch_user(id, &body).await }
    });
    Effect::new(move || match change.value().get() {
        Some(Ok(_)) => {
            problem.set(None);
            users.refetch();
        }
        Some(Err(p)) => problem.set(Some(p)),
        None => {}
    });
    let me = move || session.info.with(|i| i.as_ref().map(|i| i.user.id));
    let rows = move || {
        match users.get() {
        None => view! { <tr><td colspan="5" class="hint">"Loading accounts…"</td></tr> }.into_any(),
        Some(Err(p)) => view! { <tr><td colspan="5"><ProblemView problem=p/></td></tr> }.into_any(),
        Some(Ok(list)) => list
            .into_iter()
            .map(|u| {
                let id = u.id;
                let disabled = u.disabled_at.is_some();
                let is_me = me() == Some(id);
                let on_role = move |ev: leptos::ev::Event| {
                    if let Ok(role) = event_target_value(&ev).parse::<Role>() {
                        change.dispatch_local((id, UserChange { role: Some(role), ..UserChange::default() }));
                    }
                };
                view! {
                    <tr data-username=u.username.clone()>
                        <td>{u.username.clone()}</td>
                        <td>
                            <select aria-label=format!("role of {}", u.username) on:change=on_role disabled=is_me>
                                {Role::ALL.into_iter().map(|r| view! {
                                    <option value=r.as_str() selected=r == u.role>{r.as_str()}</option>
                                }).collect_view()}
                            </select>
                        </td>
                        <td>{chart::date_of(&u.created_at)}</td>
                        <td>{u.disabled_at.as_deref().map(chart::date_of).map(|d| format!("disabled {d}")).unwrap_or_else(|| "active".into())}</td>
                        <td>{(!is_me).then(|| view! {
                            <button class="secondary small" data-action="toggle-user"
                                on:click=move |_| { change.dispatch_local((id, UserChange { disabled: Some(!disabled), ..UserChange::default() })); }>
                                {if disabled { "Enable" } else { "Disable" }}
                            </button>
                        })}</td>
                    </tr>
                }
            })
            .collect_view()
            .into_any(),
    }
    };

    let username = RwSignal::new(String::new());
    let password = RwSignal::new(String::new());
    let role = RwSignal::new(Role::Technician);
    let create = Action::new_local(|body: &NewUser| {
        let body = body.clone();
        async move { api::create_user(&body).await }
    });
    Effect::new(move || match create.value().get() {
        Some(Ok(_)) => {
            problem.set(None);
            username.set(String::new());
            password.set(String::new());
            users.refetch();
        }
        Some(Err(p)) => problem.set(Some(p)),
        None => {}
    });
    let submit = move |ev: SubmitEvent| {
        ev.prevent_default();
        create.dispatch_local(NewUser {
            username: username.get_untracked(),
            role: role.get_untracked(),
            password: password.get_untracked(),
        });
    };
    view! {
        <section class="users-page">
            <h2>"Accounts"</h2>
            {move || problem.get().map(|p| view! { <ProblemView problem=p/> })}
            <div class="table-wrap">
                <table class="users">
                    <thead><tr><th>"User"</th><th>"Role"</th><th>"Created"</th><th>"State"</th><th></th></tr></thead>
                    <tbody>{rows}</tbody>
                </table>
            </div>
            <form class="card inline-form" id="new-user" on:submit=submit>
                <h3>"New account"</h3>
                <label for="new-username">"User name"</label>
                <input id="new-username" required bind:value=username/>
                <label for="new-role">"Role"</label>
                <select id="new-role" on:change=move |ev| {
                    if let Ok(r) = event_target_value(&ev).parse::<Role>() { role.set(r) }
                }>
                    {Role::ALL.into_iter().map(|r| view! { <option value=r.as_str()>{r.as_str()}</option> }).collect_view()}
                </select>
                <label for="new-password">"Password (at least 10 characters)"</label>
                <input id="new-password" type="password" autocomplete="new-password" minlength="10" required bind:value=password/>
                <button type="submit">"Create"</button>
            </form>
        </section>
    }
}
