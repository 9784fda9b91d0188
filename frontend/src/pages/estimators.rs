//! Estimators: the trained ones with their cross-validation, compared two at a time, the one
//! active per pump type; for engineers, the forms that start training-set, training and
//! calibration jobs.

use leptos::prelude::*;
use pumpwatch_core::estimator::Method;
use pumpwatch_wire::{auth::Permission, estimators::EstimatorSummary, pumps::ActivateRequest};

use crate::{
    api, chart,
    components::{
        estimator_detail::EstimatorDetailView,
        estimator_select::{estimator_options, method_label},
        job_forms::JobForms,
        problem::ProblemView,
    },
    session::use_session,
    units::fixed,
};

#[component]
pub fn EstimatorsPage() -> impl IntoView {
    let session = use_session();
    let estimators = LocalResource::new(api::estimators);
    let types = LocalResource::new(api::pump_types);
    let selected = RwSignal::new(None::<i64>);
    let compare = RwSignal::new(None::<i64>);
    let activate = Action::new_local(|(type_id, estimator_id): &(i64, i64)| {
        let type_id = *type_id;
        let body = ActivateRequest {
            estimator_id: *estimator_id,
            reassess: true,
        };
        async move { api::activate_estimator(type_id, &body).await }
    });
    Effect::new(move || {
        if let Some(Ok(_)) = activate.value().get() {
            estimators.refetch();
            types.refetch();
        }
    });
    let table = move || match estimators.get() {
        None => view! { <p class="hint loading">"Loading estimators…"</p> }.into_any(),
        Some(Err(p)) => view! { <ProblemView problem=p/> }.into_any(),
        Some(Ok(list)) if list.is_empty() => view! {
            <p class="hint">"No estimator yet: make a training set, then train one."</p>
        }
        .into_any(),
        Some(Ok(list)) => {
            if selected.get_untracked().is_none() {
                selected.set(list.first().map(|e| e.id));
            }
            let type_list = types.get().and_then(|t| t.ok()).unwrap_or_default();
            let may = session.may(Permission::Engineering);
            let footnote = list.iter().any(|e| e.method != Method::Pca).then(|| {
                view! {
                    <p class="hint">"* A model fit's k and CV RMSE are those of the PCA estimator it starts from; a plateau baseline has no components, and its RMSE is on its training set."</p>
                }
            });
            let rows = list
                .into_iter()
                .map(|e| {
                    let id = e.id;
                    let active: Vec<String> = type_list
                        .iter()
                        .filter(|t| e.active_for.contains(&t.id))
                        .map(|t| t.name.clone())
                        .collect();
                    let activations = may.then(|| {
                        type_list
                            .iter()
                            .filter(|t| !e.active_for.contains(&t.id))
                            .map(|t| {
                                let tid = t.id;
                                view! {
                                    <button class="secondary small" data-action="activate"
                                        on:click=move |_| { activate.dispatch_local((tid, id)); }>{format!("Activate for {}", t.name)}</button>
                                }
                            })
                            .collect_view()
                    });
                    view! {
                        <tr data-estimator-id=id.to_string() class:selected=move || selected.get() == Some(id)>
                            <td><button class="link" on:click=move |_| selected.set(Some(id))>{e.name.clone()}</button></td>
                            <td data-method=e.method.name() title=e.method.describe()>{method_label(e.method)}</td>
                            <td>{e.signals.join(", ")}</td>
                            <td class="num">{if e.method == Method::Plateau { "–".to_owned() } else { e.k.to_string() }}</td>
                            <td class="num" title=rmse_note(e.method)>{fixed(e.cv_rmse, 4)}{(e.method != Method::Pca).then_some("*")}</td>
                            <td class="num" title=interval_note(&e)>{interval_label(&e)}</td>
                            <td>{match (e.calibrated, e.fleet_min_pumps) {
                                (true, _) => "on labelled logs".to_owned(),
                                (false, Some(n)) => format!("the type's fleet, from {n} pumps"),
                                (false, None) => "simulated only".to_owned(),
                            }}</td>
                            <td>{if active.is_empty() { "–".to_owned() } else { active.join(", ") }}</td>
                            <td>{chart::date_of(&e.created_at)}</td>
                            <td>{activations}</td>
                        </tr>
                    }
                })
                .collect_view();
            view! {
                <div class="table-wrap">
                    <table class="estimators">
                        <thead><tr>
                            <th>"Name"</th><th>"Method"</th><th>"Signals"</th><th>"k"</th><th>"CV RMSE (–)"</th>
                            <th>"Test interval (–)"</th><th>"Interval from"</th><th>"Active for"</th><th>"Made"</th><th></th>
                        </tr></thead>
                        <tbody>{rows}</tbody>
                    </table>
                </div>
                {footnote}
            }
            .into_any()
        }
    };
    let options = move || estimator_options(estimators.get());
    view! {
        <section class="estimators-page">
            <h2>"Estimators"</h2>
            {table}
            {move || match activate.value().get() {
                Some(Err(p)) => Some(view! { <ProblemView problem=p/> }),
                _ => None,
            }}
            <div class="toolbar">
                <label>"Compare with "
                    <select id="compare" on:change=move |e| compare.set(event_target_value(&e).parse().ok())>
                        <option value="">"—"</option>
                        {options}
                    </select>
                </label>
            </div>
            {move || selected.get().map(|id| view! { <EstimatorView id compare=compare.get()/> })}
            {move || session.may(Permission::Engineering).then(|| view! { <JobForms estimators/> })}
        </section>
    }
}

#[component]
fn EstimatorView(id: i64, compare: Option<i64>) -> impl IntoView {
    let detail = LocalResource::new(move || api::estimator(id));
    let other = LocalResource::new(move || async move {
        match compare {
            Some(c) if c != id => api::estimator(c).await.map(Some),
            _ => Ok(None),
        }
    });
    move || match (detail.get(), other.get()) {
        (Some(Ok(d)), o) => {
            let o = o.and_then(|o| o.ok()).flatten();
            view! { <EstimatorDetailView detail=d other=o/> }.into_any()
        }
        (Some(Err(p)), _) => view! { <ProblemView problem=p/> }.into_any(),
        (None, _) => view! { <p class="hint loading">"Loading…"</p> }.into_any(),
    }
}

/// A test's interval as the list states it: one half-width, or the range a PCA estimator with
/// local experts moves in.
fn interval_label(e: &EstimatorSummary) -> String {
    match e.interval_half_width_narrowest {
        Some(n) => format!("±{n:.3}–{:.3}", e.interval_half_width),
        None => format!("±{:.3}", e.interval_half_width),
    }
}

fn interval_note(e: &EstimatorSummary) -> &'static str {
    if e.interval_half_width_narrowest.is_some() {
        "Its local experts' intervals, blended at the estimate: narrower for a tight pump than for a worn one"
    } else {
        "Half-width of a whole test's interval"
    }
}

/// What an estimator list's RMSE is, for a method that has no cross-validation of its own.
fn rmse_note(method: Method) -> &'static str {
    match method {
        Method::Pca => "cross-validated RMSE of Y_rslope at k",
        Method::ModelFit => "cross-validated RMSE of the PCA estimator it starts from",
        Method::Plateau => "RMSE on its training set (a plateau baseline has no cross-validation)",
    }
}
