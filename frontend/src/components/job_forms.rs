//! The forms that start a training-set, training or calibration job, side by side; a job that
//! starts opens its page.

use leptos::prelude::*;
use leptos_router::hooks::use_navigate;
use pumpwatch_wire::jobs::{Job, JobRequest};

use crate::{
    api,
    components::{
        calibrate_form::CalibrateForm, dataset_form::DatasetForm, estimator_select::EstimatorList,
        problem::ProblemView, spread_form::SpreadForm, train_form::TrainForm,
    },
};

/// Starting a job as the dashboard's forms do: the request posted, and the job's page opened once
/// it is queued (its value holds the problem when it is refused).
pub fn use_start_job() -> Action<JobRequest, Result<Job, api::Problem>> {
    let navigate = use_navigate();
    let start = Action::new_local(|request: &JobRequest| {
        let request = request.clone();
        async move { api::start_job(&request).await }
    });
    Effect::new(move || {
        if let Some(Ok(job)) = start.value().get() {
            navigate(&format!("/jobs/{}", job.id), Default::default());
        }
    });
    start
}

#[component]
pub fn JobForms(estimators: EstimatorList) -> impl IntoView {
    let start = use_start_job();
    let on_start = Callback::new(move |request: JobRequest| {
        start.dispatch_local(request);
    });
    view! {
        <h3>"Start a job"</h3>
        <div class="forms">
            <TrainForm on_start/>
            <DatasetForm on_start/>
            <CalibrateForm estimators on_start/>
            <SpreadForm estimators on_start/>
        </div>
        {move || match start.value().get() {
            Some(Err(p)) => Some(view! { <ProblemView problem=p/> }),
            _ => None,
        }}
    }
}
