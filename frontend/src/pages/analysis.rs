//! The model's analysis, for engineers: which parameters the step response is sensitive to
//! (Tables 2.2/2.3) and how the poles move with leakage and with β_ps at the operating points
//! (Figs. 3.x), with the test pressure that shows leakage best. Both run as jobs.

use leptos::prelude::*;
use pumpwatch_wire::jobs::{JobRequest, PolesJob, SensitivityJob};

use crate::components::{job_forms::use_start_job, problem::ProblemView};

#[component]
pub fn AnalysisPage() -> impl IntoView {
    let all = RwSignal::new(false);
    let start = use_start_job();
    view! {
        <section class="analysis-page">
            <h2>"Model analysis"</h2>
            <div class="forms">
                <div class="card stack">
                    <h4>"Sensitivities of the step response"</h4>
                    <p class="hint">"Relative sensitivities (∂F/∂p)·(p/F) of the Ps overshoot and rise time to the model's parameters, as in Tables 2.2 and 2.3."</p>
                    <label><input type="checkbox" id="all-parameters" bind:checked=all/>" all 19 parameters (Table 2.3)"</label>
                    <button id="start-sensitivity" data-action="start-sensitivity" on:click=move |_| { start.dispatch_local(JobRequest::Sensitivity(SensitivityJob {
                        features: Vec::new(),
                        all_parameters: all.get_untracked(),
                    })); }>"Compute"</button>
                </div>
                <div class="card stack">
                    <h4>"Pole movement"</h4>
                    <p class="hint">"Poles of the linearised model as the leakage factor and β_ps vary, at Table 3.1's operating points; the point where leakage moves the dominant pole most per unit of bulk-modulus movement is the test pressure to use."</p>
                    <button id="start-poles" data-action="start-poles" on:click=move |_| { start.dispatch_local(JobRequest::Poles(PolesJob { points: None })); }>"Compute"</button>
                </div>
            </div>
            {move || match start.value().get() {
                Some(Err(p)) => Some(view! { <ProblemView problem=p/> }),
                _ => None,
            }}
            <p class="hint">"Results open on the job's page; earlier ones are in " <a href="/jobs">"Jobs"</a> "."</p>
        </section>
    }
}
