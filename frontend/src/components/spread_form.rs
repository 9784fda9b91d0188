//! The form that gives a PCA estimator test intervals read at its type's fleet, from
//! simulated rig tests at a family of spreads (no labelled log needed).

use leptos::{ev::SubmitEvent, prelude::*};
use pumpwatch_core::rig::SpreadFamily;
use pumpwatch_wire::jobs::{CalibrateSpreadJob, JobRequest};

use crate::{
    components::estimator_select::{EstimatorList, EstimatorSelect},
    input::{field_error, parse_whole},
};

const LABELS: [(&str, &str); 2] = [
    ("tests_per_scale", "simulated tests per spread"),
    ("min_pumps", "pumps"),
];

#[component]
pub fn SpreadForm(estimators: EstimatorList, on_start: Callback<JobRequest>) -> impl IntoView {
    let defaults = CalibrateSpreadJob::new(0);
    let estimator = RwSignal::new(String::new());
    let tests = RwSignal::new(defaults.tests_per_scale.to_string());
    let pumps = RwSignal::new(defaults.min_pumps.to_string());
    let error = RwSignal::new(None::<String>);
    let request = move || -> Result<JobRequest, String> {
        let estimator_id = estimator
            .get_untracked()
            .parse()
            .map_err(|_| "choose the estimator to give intervals by the fleet".to_owned())?;
        let job = CalibrateSpreadJob {
            tests_per_scale: parse_whole(&tests.get_untracked())
                .map_err(|e| format!("simulated tests per spread: {e}"))?,
            min_pumps: parse_whole(&pumps.get_untracked()).map_err(|e| format!("pumps: {e}"))?,
            ..CalibrateSpreadJob::new(estimator_id)
        };
        job.check().map_err(|e| field_error(&e, &LABELS))?;
        Ok(JobRequest::CalibrateSpread(job))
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
        <form id="spread-job" class="card stack" on:submit=submit>
            <h4>"Intervals by the fleet (simulated, no labelled logs)"</h4>
            <label for="spread-estimator">"PCA estimator"</label>
            <EstimatorSelect id="spread-estimator" picked=estimator estimators/>
            <label for="spread-tests">{format!("Simulated tests at each of {} spreads (from half the rig's typical one through typical and harsh to past harsh)", SpreadFamily::DEFAULT_POSITIONS.len())}</label>
            <input id="spread-tests" inputmode="numeric" bind:value=tests/>
            <label for="spread-pumps">"Pumps of a type with a test before its fleet sets the interval"</label>
            <input id="spread-pumps" inputmode="numeric" bind:value=pumps/>
            <button id="start-spread" type="submit">"Simulate"</button>
            {move || error.get().map(|e| view! { <p class="error" role="alert">{e}</p> })}
        </form>
    }
}
