//! The app shell: the router, the header (who is signed in, the units, the pages a role may
//! open) and the sign-in guard around every page but the sign-in page.

use leptos::prelude::*;
use leptos_router::{
    components::{A, Route, Router, Routes},
    hooks::use_location,
    path,
};
use pumpwatch_wire::auth::Permission;

use crate::{
    api,
    components::units_picker::UnitsPicker,
    pages::{
        alerts::AlertsPage, analysis::AnalysisPage, estimators::EstimatorsPage, fleet::FleetPage,
        job::JobPage, jobs::JobsPage, login::LoginPage, pump::PumpPage, simulate::SimulatePage,
        step_test::TestPage, upload::UploadPage, users::UsersPage,
    },
    session::{Session, use_session},
};

#[component]
pub fn App() -> impl IntoView {
    let session = Session::new();
    provide_context(session);
    // Who is signed in: asked once; a 401 sends the browser to the sign-in page (api.rs).
    let on_login_page = web_sys::window()
        .and_then(|w| w.location().pathname().ok())
        .is_some_and(|p| p.starts_with("/login"));
    if on_login_page {
        session.checked.set(true);
    } else {
        leptos::task::spawn_local(async move {
            if let Ok(info) = api::me().await {
                session.info.set(Some(info));
            }
            session.checked.set(true);
        });
    }

    view! {
        <Router>
            <Header/>
            <main>
                <Routes fallback=|| view! { <NotFound/> }>
                    <Route path=path!("/login") view=LoginPage/>
                    <Route path=path!("/") view=|| view! { <Guard><FleetPage/></Guard> }/>
                    <Route path=path!("/pumps/:id") view=|| view! { <Guard><PumpPage/></Guard> }/>
                    <Route path=path!("/upload") view=|| view! { <Guard><UploadPage/></Guard> }/>
                    <Route path=path!("/tests/:id") view=|| view! { <Guard><TestPage/></Guard> }/>
                    <Route path=path!("/estimators") view=|| view! { <Guard><EstimatorsPage/></Guard> }/>
                    <Route path=path!("/jobs") view=|| view! { <Guard><JobsPage/></Guard> }/>
                    <Route path=path!("/jobs/:id") view=|| view! { <Guard><JobPage/></Guard> }/>
                    <Route path=path!("/analysis") view=|| view! { <Guard><AnalysisPage/></Guard> }/>
                    <Route path=path!("/simulate") view=|| view! { <Guard><SimulatePage/></Guard> }/>
                    <Route path=path!("/users") view=|| view! { <Guard><UsersPage/></Guard> }/>
                    <Route path=path!("/alerts") view=|| view! { <Guard><AlertsPage/></Guard> }/>
                </Routes>
            </main>
        </Router>
    }
}

/// Its children once someone is signed in; "loading" until the check answers.
#[component]
fn Guard(children: ChildrenFn) -> impl IntoView {
    let session = use_session();
    move || {
        if session.info.with(Option::is_some) {
            children().into_any()
        } else if session.checked.get() {
            view! { <p class="hint">"Signed out. " <a href="/login">"Sign in"</a></p> }.into_any()
        } else {
            view! { <p class="hint loading">"Loading…"</p> }.into_any()
        }
    }
}

#[component]
fn Header() -> impl IntoView {
    let session = use_session();
    let location = use_location();
    // Signed out on the server or not (its problem is not shown), the session ends here.
    let sign_out = Action::new_local(|_: &()| api::logout());
    Effect::new(move || {
        if sign_out.value().with(Option::is_some) {
            session.info.set(None);
            if let Some(w) = web_sys::window() {
                let _ = w.location().assign("/login");
            }
        }
    });
    let nav = move || {
        session.info.with(Option::is_some).then(|| {
            let current = location.pathname.get();
            let link = move |href: &'static str, text: &'static str| {
                let active = if href == "/" {
                    current == "/" || current.starts_with("/pumps")
                } else {
                    current.starts_with(href)
                };
                view! { <A href=href attr:class=if active { "active" } else { "" }>{text}</A> }
            };
            view! {
                <nav aria-label="Pages">
                    {link("/", "Fleet")}
                    {session.may(Permission::Upload).then(|| link("/upload", "Upload"))}
                    {link("/estimators", "Estimators")}
                    {link("/jobs", "Jobs")}
                    {link("/alerts", "Alerts")}
                    {session.may(Permission::Engineering).then(|| link("/analysis", "Analysis"))}
                    {link("/simulate", "Simulate")}
                    {session.may(Permission::Admin).then(|| link("/users", "Users"))}
                </nav>
            }
        })
    };
    view! {
        <header class="masthead">
            <h1><a class="brand" href="/">"PumpWatch"</a></h1>
            {nav}
            <div class="who">
                <UnitsPicker/>
                {move || session.info.get().map(|info| view! {
                    <span data-user=info.user.username.clone()>
                        <strong>{info.user.username.clone()}</strong>
                        " (" {info.user.role.as_str()} ")"
                    </span>
                    <button id="sign-out" class="link" on:click=move |_| { sign_out.dispatch_local(()); }>"Sign out"</button>
                })}
            </div>
        </header>
    }
}

#[component]
fn NotFound() -> impl IntoView {
    view! {
        <section>
            <h2>"Not found"</h2>
            <p>"There is no page at this address. " <a href="/">"Back to the fleet"</a></p>
        </section>
    }
}
