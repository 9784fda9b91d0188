//! The form that trains an estimator on a stored training set. It starts at the recommended
//! recipe (core's `Recipe`), so a user who keeps its defaults trains the default estimator.

use leptos::{ev::SubmitEvent, prelude::*};
use pumpwatch_core::{
    estimator::{Method, NoiseConfig, Recipe, TrainConfig},
    grid::Signal,
};
use pumpwatch_wire::jobs::{JobRequest, TrainJob};

use crate::{
    api,
    input::{field_error, parse_whole},
};

/// The request's fields by the form's labels, for its errors.
const LABELS: [(&str, &str); 3] = [
    ("config.folds", "folds"),
    ("config.max_pcs", "components"),
    ("config.signals", "signals"),
];

/// What the form holds, as typed.
#[derive(Clone, Copy)]
struct TrainFields {
    dataset: RwSignal<String>,
    method: RwSignal<Method>,
    folds: RwSignal<String>,
    max_pcs: RwSignal<String>,
    signals: [RwSignal<bool>; 3],
    noise: RwSignal<&'static str>,
    local: RwSignal<bool>,
    /// Blend the plateau baseline in at the recipe's weight.
    blend: RwSignal<bool>,
    name: RwSignal<String>,
}

/// The noise augmentations the form offers, by the value of their `<option>`.
fn noise_choice(noise: Option<NoiseConfig>) -> &'static str {
    match noise {
        Some(n) if n == NoiseConfig::wide_offsets() => "wide",
        Some(n) if n == NoiseConfig::default() => "model",
        _ => "none",
    }
}

impl TrainFields {
    /// The recommended recipe for all three signals.
    fn recommended() -> Self {
        let config = Recipe::recommended(&Signal::ALL).train_config();
        Self {
            dataset: RwSignal::new(String::new()),
            method: RwSignal::new(Method::default()),
            folds: RwSignal::new(config.folds.to_string()),
            max_pcs: RwSignal::new(config.max_pcs.to_string()),
            signals: std::array::from_fn(|i| {
                RwSignal::new(config.signals.contains(&Signal::ALL[i]))
            }),
            noise: RwSignal::new(noise_choice(config.noise)),
            local: RwSignal::new(config.local.is_some()),
            blend: RwSignal::new(config.plateau_weight.is_some()),
            name: RwSignal::new(String::new()),
        }
    }

    /// The job the form asks for, checked as the server will check it.
    fn request(&self) -> Result<JobRequest, String> {
        let dataset_id: i64 = self
            .dataset
            .get_untracked()
            .parse()
            .map_err(|_| "choose a training set".to_owned())?;
        let signals: Vec<Signal> = Signal::ALL
            .iter()
            .zip(self.signals)
            .filter(|(_, on)| on.get_untracked())
            .map(|(s, _)| *s)
            .collect();
        let method = self.method.get_untracked();
        let config = if method == Method::Plateau {
            // Folds, components, noise and local experts do not apply to it.
            TrainConfig {
                signals,
                ..TrainConfig::default()
            }
        } else {
            TrainConfig {
                signals,
                folds: parse_whole(&self.folds.get_untracked())
                    .map_err(|e| format!("folds: {e}"))?,
                max_pcs: parse_whole(&self.max_pcs.get_untracked())
                    .map_err(|e| format!("components: {e}"))?,
                noise: match self.noise.get_untracked() {
                    "model" => Some(NoiseConfig::default()),
                    "wide" => Some(NoiseConfig::wide_offsets()),
                    _ => None,
                },
                local: self.local.get_untracked().then(Default::default),
                plateau_weight: self.blend.get_untracked().then_some(Recipe::PLATEAU_WEIGHT),
                ..TrainConfig::default()
            }
        };
        let name = self.name.get_untracked();
        let job = TrainJob {
            dataset_id,
            name: (!name.trim().is_empty()).then(|| name.trim().to_owned()),
            config,
            method,
        };
        job.check().map_err(|e| match e.field.as_str() {
            "config.signals" if method == Method::Plateau => {
                "the plateau baseline reads the pump pressure and the swash angle: tick Ps and Phi under Signals".to_owned()
            }
            _ => field_error(&e, &LABELS),
        })?;
        Ok(JobRequest::Train(job))
    }
}

#[component]
pub fn TrainForm(on_start: Callback<JobRequest>) -> impl IntoView {
    let datasets = LocalResource::new(api::datasets);
    let fields = TrainFields::recommended();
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
    let dataset = fields.dataset;
    let dataset_options = move || {
        let list = datasets.get().and_then(|d| d.ok()).unwrap_or_default();
        if dataset.get_untracked().is_empty()
            && let Some(d) = list.last()
        {
            dataset.set(d.id.to_string());
        }
        list.into_iter()
            .rev()
            .map(|d| view! { <option value=d.id.to_string()>{format!("{} — {} samples (#{})", d.name, d.samples, d.id)}</option> })
            .collect_view()
    };
    let TrainFields {
        method,
        folds,
        max_pcs,
        signals,
        noise,
        local,
        blend,
        name,
        ..
    } = fields;
    let plateau = move || method.get() == Method::Plateau;
    view! {
        <form id="train-job" class="card stack" on:submit=submit>
            <h4>"Train an estimator"</h4>
            <label for="dataset">"Training set"</label>
            <select id="dataset" on:change=move |e| dataset.set(event_target_value(&e))>{dataset_options}</select>
            <label for="method">"Method"</label>
            <select id="method" on:change=move |e| {
                if let Ok(m) = event_target_value(&e).parse() {
                    method.set(m);
                }
            }>
                {[Method::Pca, Method::ModelFit, Method::Plateau].map(|m| view! {
                    <option value=m.name() selected=move || method.get() == m>{method_option(m)}</option>
                }).into_iter().collect_view()}
            </select>
            <span class="help" id="method-hint">{move || method_hint(method.get())}</span>
            <fieldset>
                <legend>"Signals"</legend>
                {Signal::ALL.iter().zip(signals).map(|(s, on)| view! {
                    <label><input type="checkbox" id=format!("signal-{s:?}").to_lowercase() bind:checked=on/>{format!(" {s:?}")}</label>
                }).collect_view()}
            </fieldset>
            <label for="folds">"Cross-validation folds"</label>
            <input id="folds" inputmode="numeric" bind:value=folds disabled=plateau/>
            <label for="max-pcs">"Most components tried"</label>
            <input id="max-pcs" inputmode="numeric" bind:value=max_pcs disabled=plateau/>
            <label for="noise">"Noise augmentation"</label>
            <select id="noise" on:change=move |e| noise.set(match event_target_value(&e).as_str() {
                "model" => "model",
                "wide" => "wide",
                _ => "none",
            }) disabled=plateau>
                <option value="none" selected=move || noise.get() == "none">"none (clean transients)"</option>
                <option value="model" selected=move || noise.get() == "model">{format!("MODEL.md's: {}", describe_noise(&NoiseConfig::default()))}</option>
                <option value="wide" selected=move || noise.get() == "wide">{format!("wide offsets: {} (recommended with the harsh spread)", describe_noise(&NoiseConfig::wide_offsets()))}</option>
            </select>
            <label><input type="checkbox" id="local" bind:checked=local disabled=plateau/>" 8 local experts (recommended with nuisance draws)"</label>
            <label><input type="checkbox" id="plateau-blend" bind:checked=blend disabled=plateau/>{format!(" Blend in the plateau baseline ({:.0} % of each step's estimate; recommended: it holds on pumps unlike the training set's, needs Ps and Phi)", 100.0 * Recipe::PLATEAU_WEIGHT)}</label>
            <label for="train-name">"Name"</label>
            <input id="train-name" placeholder=move || default_name(method.get()) bind:value=name/>
            <button id="start-job" type="submit">"Train"</button>
            {move || error.get().map(|e| view! { <p class="error" role="alert">{e}</p> })}
        </form>
    }
}

/// A method as the form's `<select>` offers it.
fn method_option(method: Method) -> &'static str {
    match method {
        Method::Pca => "PCA (the thesis's estimator)",
        Method::ModelFit => "model fit (slow)",
        Method::Plateau => "plateau baseline (Ps and Phi only)",
    }
}

/// A noise augmentation in words, with units (P_s's and φ's; P_cp's are P_s's in both recipes).
fn describe_noise(n: &NoiseConfig) -> String {
    format!(
        "gain σ {:.0} %, offsets ±{:.2} MPa and ±{:.2}°, noise σ {:.2} MPa and {:.2}°",
        100.0 * n.gain_sigma.ps,
        n.bias_half_width.ps / 1e6,
        n.bias_half_width.phi.to_degrees(),
        n.noise_sigma.ps / 1e6,
        n.noise_sigma.phi.to_degrees()
    )
}

/// What the server names an estimator of `method` when the form leaves the name blank.
fn default_name(method: Method) -> &'static str {
    match method {
        Method::Pca => "default: k = K on training set N",
        Method::ModelFit => "default: model fit from k = K on training set N",
        Method::Plateau => "default: plateau baseline on training set N",
    }
}

/// What training with `method` does, in one line.
fn method_hint(method: Method) -> &'static str {
    match method {
        Method::Pca => {
            "PCA of the time windows and least squares (thesis Ch. 4), its components chosen by cross-validation."
        }
        Method::ModelFit => {
            "Trains the PCA estimator below, then fits the pump model (Levenberg–Marquardt) from its estimate: about 8 s more to build (100 simulated steps) and ~0.6 s per 10-step test, against ~0.1 s."
        }
        Method::Plateau => {
            "Reads the leakage off the steady plateaus of Ps and Phi only, through the flow balance; folds, components, noise and local experts do not apply."
        }
    }
}
