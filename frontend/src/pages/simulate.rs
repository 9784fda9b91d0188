//! The simulation page: factors in, the step-test transient out.

use leptos::prelude::*;
use pumpwatch_core::params::Factors;
use pumpwatch_wire::simulate::SimulateRequest;

use crate::{
    api,
    components::{
        factors_form::FactorsForm, problem::ProblemView, transient_charts::TransientCharts,
    },
};

#[component]
pub fn SimulatePage() -> impl IntoView {
    let run = Action::new_local(|request: &SimulateRequest| {
        let request = request.clone();
        async move { api::simulate(&request).await }
    });
    let result = run.value();
    let on_submit = Callback::new(move |factors: Factors| {
        run.dispatch_local(SimulateRequest::new(factors));
    });

    view! {
        <section class="simulate">
            <h2>"Step test simulation"</h2>
            <p class="lead">
                "The load orifice steps at t = 50 ms (load pressure about 3.5 → 16 MPa). "
                "Scale the pump's leakage and bulk moduli, then simulate."
            </p>
            <FactorsForm on_submit pending=run.pending().into()/>
            <div class="results" aria-live="polite">
                {move || match result.get() {
                    None => view! { <p class="hint">"No run yet."</p> }.into_any(),
                    Some(Err(problem)) => view! { <ProblemView problem/> }.into_any(),
                    Some(Ok(response)) => view! { <TransientCharts response/> }.into_any(),
                }}
            </div>
        </section>
    }
}
