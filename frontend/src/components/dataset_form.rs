//! The form that simulates a training set. It starts at the recommended recipe's set (core's
//! `Recipe`): its spread, its size and its nominal pump's samples.

use leptos::{ev::SubmitEvent, prelude::*};
use pumpwatch_core::{estimator::Recipe, grid::Signal, rig::Mismatch};
use pumpwatch_wire::jobs::{DatasetJob, JobRequest};

use crate::input::{field_error, parse_whole};

const LABELS: [(&str, &str); 2] = [
    ("samples", "samples"),
    ("nominal_samples", "nominal pump's samples"),
];

/// The spreads the form offers, by the value of their `<option>`.
fn nuisance_choice(level: Mismatch) -> &'static str {
    match level {
        Mismatch::None => "none",
        Mismatch::Typical => "typical",
        Mismatch::Harsh => "harsh",
    }
}

/// What the form holds, as typed.
#[derive(Clone, Copy)]
struct DatasetFields {
    samples: RwSignal<String>,
    seed: RwSignal<String>,
    nuisance: RwSignal<&'static str>,
    nominal_samples: RwSignal<String>,
}

impl DatasetFields {
    fn recommended() -> Self {
        let recipe = Recipe::recommended(&Signal::ALL);
        Self {
            samples: RwSignal::new(Recipe::SAMPLES.to_string()),
            seed: RwSignal::new("1".to_owned()),
            nuisance: RwSignal::new(nuisance_choice(recipe.nuisance)),
            nominal_samples: RwSignal::new(recipe.nominal_samples.to_string()),
        }
    }

    fn request(&self) -> Result<JobRequest, String> {
        let samples =
            parse_whole(&self.samples.get_untracked()).map_err(|e| format!("samples: {e}"))?;
        let seed = self
            .seed
            .get_untracked()
            .trim()
            .parse::<u64>()
            .map_err(|_| "seed: a whole number".to_owned())?;
        let nominal_samples = parse_whole(&self.nominal_samples.get_untracked())
            .map_err(|e| format!("nominal pump's samples: {e}"))?;
        let job = DatasetJob {
            name: None,
            pump_type_id: None,
            samples,
            seed,
            ranges: None,
            nuisance: match self.nuisance.get_untracked() {
                "typical" => Some(Mismatch::Typical),
                "harsh" => Some(Mismatch::Harsh),
                _ => None,
            },
            nominal_samples,
        };
        job.check().map_err(|e| field_error(&e, &LABELS))?;
        Ok(JobRequest::Dataset(job))
    }
}

#[component]
pub fn DatasetForm(on_start: Callback<JobRequest>) -> impl IntoView {
    let fields = DatasetFields::recommended();
    let error = RwSignal::new(None::<String>);
    let submit = move |ev: SubmitEvent| {
        ev.prevent_default();
        match fields.request() {
            Ok(r) => {
                error.set(None);
                on_start.run(r);
            }
            Err(e) => error.set(Some(e)),
        }
    };
    let DatasetFields {
        samples,
        seed,
        nuisance,
        nominal_samples,
    } = fields;
    view! {
        <form id="dataset-job" class="card stack" on:submit=submit>
            <h4>"Make a training set"</h4>
            <label for="samples">"Samples (Table 4.2's box)"</label>
            <input id="samples" inputmode="numeric" bind:value=samples/>
            <label for="seed">"Seed"</label>
            <input id="seed" inputmode="numeric" bind:value=seed/>
            <label for="nuisance">"What else real pumps vary"</label>
            <select id="nuisance" on:change=move |e| nuisance.set(match event_target_value(&e).as_str() {
                "typical" => "typical",
                "harsh" => "harsh",
                _ => "none",
            })>
                <option value="none" selected=move || nuisance.get() == "none">"nothing (the thesis's set)"</option>
                <option value="typical" selected=move || nuisance.get() == "typical">"the rig's typical spread (recommended for pressures-only estimators)"</option>
                <option value="harsh" selected=move || nuisance.get() == "harsh">"the rig's harsh spread (recommended with the swash angle)"</option>
            </select>
            <label for="nominal-samples">"Samples of the nominal pump besides (with a spread; 3000 recommended with the swash angle)"</label>
            <input id="nominal-samples" inputmode="numeric" bind:value=nominal_samples/>
            <button id="start-dataset" type="submit">"Simulate"</button>
            {move || error.get().map(|e| view! { <p class="error" role="alert">{e}</p> })}
        </form>
    }
}
