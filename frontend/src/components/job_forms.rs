//! The forms that start a training-set, training or calibration job, side by side; a job that
//! starts opens its page.

use leptos::prelude::*;
use leptos_router::hooks::use_navigate;
use pumpwatch_wire::jobs::JobRequest;

use crate::{
    api,
    components::{
        calibrate_form::CalibrateForm, dataset_form::DatasetForm, estimator_select::EstimatorList,
        problem::ProblemView, spread_form::SpreadForm, train_form::TrainForm,
    },
};

#[component]
pub fn JobForms(estimators: EstimatorList) -> impl IntoView {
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
