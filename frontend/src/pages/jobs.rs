//! Every job with its state, duration and error; cancel for engineers.

use leptos::prelude::*;
use leptos_router::components::A;
use pumpwatch_wire::auth::Permission;

use crate::{
    api, chart,
    components::{job_progress::duration, problem::ProblemView},
    session::use_session,
};

#[component]
pub fn JobsPage() -> impl IntoView {
    let session = use_session();
    let jobs = LocalResource::new(|| api::jobs(200));
    let cancel = Action::new_local(|id: &i64| api::cancel_job(*id));
    // A failed cancel's problem stays shown (the next failure replaces it).
    let problem = RwSignal::new(None::<api::Problem>);
    Effect::new(move || match cancel.value().get() {
        Some(Ok(_)) => jobs.refetch(),
        Some(Err(p)) => problem.set(Some(p)),
        None => {}
    });
    let rows = move || match jobs.get() {
        None => view! { <tr><td colspan="8" class="hint">"Loading jobs…"</td></tr> }.into_any(),
        Some(Err(p)) => view! { <tr><td colspan="8"><ProblemView problem=p/></td></tr> }.into_any(),
        Some(Ok(list)) if list.is_empty() => {
            view! { <tr><td colspan="8" class="hint">"No jobs yet."</td></tr> }.into_any()
        }
        Some(Ok(list)) => {
            let may = session.may(Permission::Engineering);
            list.into_iter()
                .map(|j| {
                    let id = j.id;
                    let open = !j.is_finished();
                    view! {
                        <tr data-job-id=id.to_string() data-state=j.state.clone()>
                            <td><A href=format!("/jobs/{id}")>{format!("#{id}")}</A></td>
                            <td>{j.kind.clone()}</td>
                            <td class=format!("job-{}", j.state)>{j.state.clone()}</td>
                            <td class="num">{format!("{:.0} %", j.progress * 100.0)}</td>
                            <td>{chart::date_of(&j.created_at)}</td>
                            <td class="num">{duration(&j)}</td>
                            <td>{j.error.clone().unwrap_or_else(|| j.message.clone())}</td>
                            <td>{(may && open).then(|| view! {
                                <button class="secondary small" data-action="cancel-job" on:click=move |_| { cancel.dispatch_local(id); }>"Cancel"</button>
                            })}</td>
                        </tr>
                    }
                })
                .collect_view()
                .into_any()
        }
    };
    view! {
        <section class="jobs-page">
            <div class="title-row">
                <h2>"Jobs"</h2>
                <button class="secondary" on:click=move |_| jobs.refetch()>"Refresh"</button>
            </div>
            {move || problem.get().map(|p| view! { <ProblemView problem=p/> })}
            <div class="table-wrap">
                <table class="jobs">
                    <thead><tr><th>"Job"</th><th>"Kind"</th><th>"State"</th><th>"Progress"</th><th>"Queued"</th>
                        <th>"Took"</th><th>"Message or error"</th><th></th></tr></thead>
                    <tbody>{rows}</tbody>
                </table>
            </div>
        </section>
    }
}
