//! A job form's choice of estimator, and how an estimator's method is named in lists.

use leptos::prelude::*;
use pumpwatch_core::estimator::Method;
use pumpwatch_wire::estimators::EstimatorSummary;

use crate::api;

/// The estimators a form offers: none while they load or when they failed.
pub type EstimatorList = LocalResource<Result<Vec<EstimatorSummary>, api::Problem>>;

/// A `<select>` of `estimators`: "—" until one is picked, then its id in `picked`.
#[component]
pub fn EstimatorSelect(
    id: &'static str,
    picked: RwSignal<String>,
    estimators: EstimatorList,
) -> impl IntoView {
    view! {
        <select id=id on:change=move |e| picked.set(event_target_value(&e))>
            <option value="">"—"</option>
            {move || estimator_options(estimators.get())}
        </select>
    }
}

/// The `<option>`s of a select of estimators (none while they load or when they failed).
pub fn estimator_options(
    list: Option<Result<Vec<EstimatorSummary>, api::Problem>>,
) -> impl IntoView {
    list.and_then(Result::ok)
        .unwrap_or_default()
        .into_iter()
        .map(|e| view! { <option value=e.id.to_string()>{format!("{} ({}, #{})", e.name, method_label(e.method), e.id)}</option> })
        .collect_view()
}

/// A method in a table cell or a list.
pub fn method_label(method: Method) -> &'static str {
    match method {
        Method::Pca => "PCA",
        Method::ModelFit => "model fit",
        Method::Plateau => "plateau baseline",
    }
}
