//! The form that calibrates an estimator's test interval on labelled rig logs.

use leptos::{ev::SubmitEvent, prelude::*};
use pumpwatch_core::rig::Mismatch;
use pumpwatch_wire::jobs::{CalibrateJob, JobRequest};

use crate::{
    components::estimator_select::{EstimatorList, EstimatorSelect},
    input::{field_error, parse_whole},
};

#[component]
pub fn CalibrateForm(estimators: EstimatorList, on_start: Callback<JobRequest>) -> impl IntoView {
    let defaults = CalibrateJob::new(0);
    let estimator = RwSignal::new(String::new());
    let logs = RwSignal::new(defaults.logs.to_string());
    let mismatch = RwSignal::new(defaults.mismatch);
    let error = RwSignal::new(None::<String>);
    let request = move || -> Result<JobRequest, String> {
        let estimator_id = estimator
            .get_untracked()
            .parse()
            .map_err(|_| "choose the estimator to calibrate".to_owned())?;
        let job = CalibrateJob {
            logs: parse_whole(&logs.get_untracked()).map_err(|e| format!("logs: {e}"))?,
            mismatch: mismatch.get_untracked(),
            ..CalibrateJob::new(estimator_id)
        };
        job.check().map_err(|e| field_error(&e, &[]))?;
        Ok(JobRequest::Calibrate(job))
    };
    let submit = move |ev: SubmitEvent| {
        ev.prevent_default();
        match request() {
            Ok(r) => {
                error.set(None);
                on_start.run(r);
            }
            Err(e) => error.set(Some(e)),
        }
    };
    view! {
        <form id="calibrate-job" class="card stack" on:submit=submit>
            <h4>"Calibrate the interval on rig logs"</h4>
            <label for="cal-estimator">"Estimator"</label>
            <EstimatorSelect id="cal-estimator" picked=estimator estimators/>
            <label for="cal-logs">"Labelled logs"</label>
            <input id="cal-logs" inputmode="numeric" bind:value=logs/>
            <label for="cal-mismatch">"Rig mismatch"</label>
            <select id="cal-mismatch" on:change=move |e| mismatch.set(match event_target_value(&e).as_str() {
                "none" => Mismatch::None,
                "harsh" => Mismatch::Harsh,
                _ => Mismatch::Typical,
            })>
                {[(Mismatch::Typical, "typical"), (Mismatch::None, "none"), (Mismatch::Harsh, "harsh")].map(|(m, label)| view! {
                    <option value=label selected=move || mismatch.get() == m>{label}</option>
                }).into_iter().collect_view()}
            </select>
            <button id="start-calibration" type="submit">"Calibrate"</button>
            {move || error.get().map(|e| view! { <p class="error" role="alert">{e}</p> })}
        </form>
    }
}
