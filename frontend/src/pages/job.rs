//! One job: live progress, what was asked, and what it made — a training set, an estimator
//! as its method has it (a PCA estimator's cross-validation, a model fit's settings, a plateau
//! baseline's line), a sensitivity table or a pole map.

use leptos::prelude::*;
use leptos_router::{components::A, hooks::use_params_map};
use pumpwatch_core::analysis::{PoleStudy, SensitivityTable};
use pumpwatch_wire::jobs::Job;

use crate::{
    api,
    components::{
        estimator_detail::EstimatorDetailView,
        job_progress::{JobProgress, duration},
        pole_map::PoleMap,
        problem::ProblemView,
        sensitivity_chart::SensitivityChart,
    },
};

#[component]
pub fn JobPage() -> impl IntoView {
    let params = use_params_map();
    let id = move || params.with(|p| p.get("id").and_then(|v| v.parse::<i64>().ok()));
    let job = LocalResource::new(move || async move {
        match id() {
            Some(id) => api::job(id).await,
            None => Err(api::Problem {
                title: "No such job".into(),
                ..api::Problem::default()
            }),
        }
    });
    let on_end = Callback::new(move |_| job.refetch());
    view! {
        <section class="job-page">
            {move || match job.get() {
                None => view! { <p class="hint loading">"Loading the job…"</p> }.into_any(),
                Some(Err(p)) => view! { <ProblemView problem=p/> }.into_any(),
                Some(Ok(j)) => view! { <JobView job=j on_end/> }.into_any(),
            }}
        </section>
    }
}

#[component]
fn JobView(job: Job, on_end: Callback<Job>) -> impl IntoView {
    let request = serde_json::to_string_pretty(&job.request).unwrap_or_default();
    let finished = job.is_finished();
    let result = job.result.clone();
    let estimator_id = result
        .as_ref()
        .and_then(|r| r.get("estimator_id"))
        .and_then(|v| v.as_i64());
    let dataset_id = result
        .as_ref()
        .and_then(|r| r.get("dataset_id"))
        .and_then(|v| v.as_i64());
    let test_id = result
        .as_ref()
        .and_then(|r| r.get("test_id"))
        .and_then(|v| v.as_i64());
    let made = match job.kind.as_str() {
        "sensitivity" => result
            .clone()
            .and_then(|r| serde_json::from_value::<SensitivityTable>(r).ok())
            .map(|table| view! { <SensitivityChart table/> }.into_any()),
        "poles" => result
            .clone()
            .and_then(|r| serde_json::from_value::<PoleStudy>(r).ok())
            .map(|study| view! { <PoleMap study/> }.into_any()),
        _ => None,
    };
    view! {
        <div class="title-row">
            <h2>{format!("Job #{}: {}", job.id, job.kind)}</h2>
            <A href="/jobs" attr:class="button secondary">"All jobs"</A>
        </div>
        {if finished {
            view! {
                <div class="job-progress" data-job-state=job.state.clone() data-job-id=job.id.to_string()>
                    <progress data-job-progress="" max="1" value=job.progress.to_string()></progress>
                    <span class="state">{job.state.clone()}</span>
                    {format!(" {:.0} % · took {} · {}", job.progress * 100.0, duration(&job), job.message)}
                    {job.error.clone().map(|e| view! { <p class="error" role="alert">{e}</p> })}
                </div>
            }
            .into_any()
        } else {
            view! { <JobProgress id=job.id on_end/> }.into_any()
        }}
        <details>
            <summary>"What was asked"</summary>
            <pre>{request}</pre>
        </details>
        {dataset_id.map(|d| view! { <p>{format!("Made training set #{d}: ")}<A href="/estimators">"train an estimator on it"</A></p> })}
        {test_id.map(|t| view! { <p><A href=format!("/tests/{t}")>{format!("Test #{t}")}</A></p> })}
        {estimator_id.map(|e| view! { <MadeEstimator id=e/> })}
        {made}
    }
}

#[component]
fn MadeEstimator(id: i64) -> impl IntoView {
    let detail = LocalResource::new(move || api::estimator(id));
    move || match detail.get() {
        None => view! { <p class="hint loading">"Loading the estimator…"</p> }.into_any(),
        Some(Err(p)) => view! { <ProblemView problem=p/> }.into_any(),
        Some(Ok(d)) => view! { <EstimatorDetailView detail=d other=None/> }.into_any(),
    }
}
