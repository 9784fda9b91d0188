//! Estimators: the trained ones with their cross-validation, compared two at a time, the one
//! active per pump type; for engineers, the forms that start training-set, training and
//! calibration jobs.

use leptos::{ev::SubmitEvent, prelude::*};
use leptos_router::hooks::use_navigate;
use pumpwatch_core::{
    estimator::{CvReport, Method, NoiseConfig, Recipe, TrainConfig},
    grid::Signal,
    rig::{Mismatch, NamedFamily, SpreadFamily},
};
use pumpwatch_wire::{
    auth::Action,
    estimators::{Dataset, EstimatorDetail, EstimatorSummary},
    jobs::{CalibrateJob, CalibrateSpreadJob, DatasetJob, JobRequest, TrainJob},
    pumps::{ActivateRequest, Activated, PumpType},
};

use crate::{
    api, chart,
    components::{
        plot::{Layer, Plot, Spec, colour},
        problem::ProblemView,
    },
    input::parse_count,
    session::use_session,
};

#[component]
pub fn EstimatorsPage() -> impl IntoView {
    let session = use_session();
    let estimators = LocalResource::new(|| api::get::<Vec<EstimatorSummary>>("/api/estimators"));
    let types = LocalResource::new(|| api::get::<Vec<PumpType>>("/api/pump-types"));
    let selected = RwSignal::new(None::<i64>);
    let compare = RwSignal::new(None::<i64>);
    let problem = RwSignal::new(None::<api::Problem>);
    let activate = move |type_id: i64, estimator_id: i64| {
        leptos::task::spawn_local(async move {
            let body = ActivateRequest {
                estimator_id,
                reassess: true,
            };
            match api::post::<_, Activated>(&format!("/api/pump-types/{type_id}/activate"), &body)
                .await
            {
                Ok(_) => {
                    problem.set(None);
                    estimators.refetch();
                    types.refetch();
                }
                Err(p) => problem.set(Some(p)),
            }
        });
    };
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
            let may = session.may(Action::Engineering);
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
                                        on:click=move |_| activate(tid, id)>{format!("Activate for {}", t.name)}</button>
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
            {move || problem.get().map(|p| view! { <ProblemView problem=p/> })}
            <div class="toolbar">
                <label>"Compare with "
                    <select id="compare" on:change=move |e| compare.set(event_target_value(&e).parse().ok())>
                        <option value="">"—"</option>
                        {options}
                    </select>
                </label>
            </div>
            {move || selected.get().map(|id| view! { <EstimatorView id compare=compare.get()/> })}
            {move || session.may(Action::Engineering).then(|| view! { <JobForms estimators/> })}
        </section>
    }
}

#[component]
fn EstimatorView(id: i64, compare: Option<i64>) -> impl IntoView {
    let detail =
        LocalResource::new(move || api::get::<EstimatorDetail>(format!("/api/estimators/{id}")));
    let other = LocalResource::new(move || async move {
        match compare {
            Some(c) if c != id => api::get::<EstimatorDetail>(format!("/api/estimators/{c}"))
                .await
                .map(Some),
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

/// An estimator as its method has it: a PCA estimator's cross-validation; a model fit's
/// settings and the cross-validation of the PCA estimator it starts from; a plateau baseline's
/// line and interval. With a second estimator's CV curve for comparison, when it has one.
#[component]
pub fn EstimatorDetailView(
    detail: EstimatorDetail,
    other: Option<EstimatorDetail>,
) -> impl IntoView {
    let d = &detail;
    let s = &d.summary;
    let heading = match (s.method, &d.cv) {
        (Method::Pca, Some(cv)) => format!(
            "{} — k = {} of {} samples, CV RMSE {} (–)",
            s.name,
            cv.chosen_k,
            cv.samples,
            fixed(s.cv_rmse, 4)
        ),
        (m, _) => format!("{} — {}", s.name, m.describe()),
    };
    let cal = d.log_calibration.as_ref().map(|c| {
        format!(
            " Log calibration: ±{:.3} (–) at {} from {} labelled logs ({}; their bias {:+.3} (–), RMSE {:.3} (–)).",
            c.half_width,
            percent(c.level),
            c.logs,
            c.description,
            c.bias,
            c.rmse
        )
    });
    let spread = d.spread_calibration.as_ref().map(|c| {
        let rows = c
            .points
            .iter()
            .zip(&c.spreads)
            .map(|(p, spread)| {
                view! {
                    <tr>
                        <td>{spread.clone()}</td>
                        <td class="num">{format!("{:.2}", p.median_distance)}</td>
                        <td class="num">{format!("±{:.3}", p.half_width)}</td>
                        <td class="num">{p.tests}</td>
                    </tr>
                }
            })
            .collect_view();
        view! {
            <div class="spread" data-spread-points=c.points.len().to_string()>
                <h4>"Intervals by the fleet"</h4>
                <p class="hint">{format!(
                    "A test's {} interval is read at how far its type's pumps are from the model: the median, over the type's pumps, of each test's prior distance (the model fit's Σ((θ − μ)/σ)² of its nuisance parameters, –), once {} pumps have one; until then the estimator's own. No labelled log is needed; a calibration on labelled logs goes first. From {}.",
                    percent(c.level),
                    c.min_pumps,
                    c.description
                )}</p>
                <table>
                    <thead><tr><th>"Spread"</th><th>"Median distance (–)"</th><th>"Half-width (–)"</th><th>"Simulated tests"</th></tr></thead>
                    <tbody>{rows}</tbody>
                </table>
            </div>
        }
    });
    let range = format!(
        "Training range of Y_rslope: {}.",
        d.target_range
            .map(|(a, b)| format!("{a:.2} to {b:.2} (–)"))
            .unwrap_or_else(|| "–".into())
    );
    let plateau = d.plateau.map(|p| {
        view! {
            <dl class="facts" data-plateau="">
                <dt>"Reads"</dt>
                <dd>{format!("the steady plateaus of {} through the flow balance (no components, no cross-validation)", s.signals.join(" and "))}</dd>
                <dt>"Line"</dt>
                <dd>"Y_rslope = a + b · r, r the flow-balance ratio (–)"</dd>
                <dt>"Intercept a"</dt><dd>{format!("{:.4} (–)", p.line.0)}</dd>
                <dt>"Slope b"</dt><dd>{format!("{:.4} (–)", p.line.1)}</dd>
                <dt>"Interval"</dt>
                <dd>{format!("±{:.3} (–) at {}", p.interval_half_width, percent(p.interval_level))}</dd>
                <dt>"RMSE on the training set"</dt><dd>{format!("{} (–)", fixed(s.cv_rmse, 4))}</dd>
            </dl>
        }
    });
    let model_fit = d.model_fit.as_ref().map(|m| {
        let interval = m.simulated_interval.map_or_else(
            || "none: not simulated".to_owned(),
            |(hw, level)| {
                format!(
                    "±{hw:.3} (–) at {} for a whole test, from simulated steps",
                    percent(level)
                )
            },
        );
        view! {
            <dl class="facts" data-model-fit="">
                <dt>"Parameters fitted (factors on the nominal, –)"</dt><dd>{m.parameters.join(", ")}</dd>
                <dt>"Signals fitted"</dt><dd>{m.signals.join(", ")}</dd>
                <dt>"Most iterations"</dt>
                <dd>{format!("{} Levenberg–Marquardt iterations per step", m.max_iterations)}</dd>
                <dt>"Simulated interval"</dt><dd>{interval}</dd>
            </dl>
        }
    });
    let pca = match (&d.cv, &d.training) {
        (Some(cv), Some(training)) => {
            let experts = training.local.map(|l| {
                let widths = s.interval_half_width_narrowest.map_or_else(String::new, |n| {
                    format!(
                        " A test's interval is their blend at its estimate: ±{n:.3} (–) where the experts' errors are smallest, up to ±{:.3} (–).",
                        s.interval_half_width
                    )
                });
                format!(
                    " Local experts: {} over bands of ±{:.2} (–), blended by the global estimate.{widths}",
                    l.experts, l.half_width
                )
            });
            let branch = d.nominal_branch.map(|b| {
                format!(
                    " Nominal branch: steps that are the type's model to within the noise are read by the thesis's estimator, trained on {} samples of the nominal pump (k = {}, CV RMSE {} (–), interval ±{:.3} (–)).",
                    b.samples, b.k, fixed(b.cv_rmse, 4), b.interval_half_width
                )
            });
            let starts_from = (s.method != Method::Pca).then(|| {
                view! {
                    <h4>{format!(
                        "The PCA estimator it starts from — k = {} of {} samples, CV RMSE {} (–)",
                        s.k,
                        cv.samples,
                        fixed(s.cv_rmse, 4)
                    )}</h4>
                }
            });
            let other_cv = other.as_ref().and_then(|o| {
                o.cv.clone().map(|cv| {
                    let label = if o.summary.method == Method::Pca {
                        format!("{} ({})", o.summary.name, o.summary.signals.join(", "))
                    } else {
                        format!("{}: the PCA estimator it starts from", o.summary.name)
                    };
                    (label, cv)
                })
            });
            let label = if s.method == Method::Pca {
                format!("{} ({})", s.name, s.signals.join(", "))
            } else {
                format!("{}: the PCA estimator it starts from", s.name)
            };
            Some(view! {
                {starts_from}
                <p class="hint">{format!("Rule: {}.", cv.rule)}{experts}{branch}</p>
                <CvCharts label cv=cv.clone() interval_level=training.interval_level other=other_cv/>
            })
        }
        _ => None,
    };
    let no_curve = other
        .as_ref()
        .filter(|o| o.cv.is_none() || d.cv.is_none())
        .map(|o| {
            let whose = if d.cv.is_none() { &s.name } else { &o.summary.name };
            format!("Nothing to compare on the charts: {whose} is a plateau baseline, with no cross-validation curve.")
        });
    view! {
        <div class="estimator-detail" data-method=s.method.name()>
            <h3>{heading}</h3>
            <p class="hint">{range}{cal}</p>
            {spread}
            {plateau}
            {model_fit}
            {pca}
            {no_curve.map(|n| view! { <p class="hint">{n}</p> })}
        </div>
    }
}

/// A PCA estimator's cross-validation (Figs. 4.5–4.7): RMSE against the number of components,
/// the variance per component, the top components' correlation with the leakage factor, and
/// the interval's coverage against its nominal level (0–1); with a second curve for comparison.
#[component]
fn CvCharts(
    label: String,
    cv: CvReport,
    interval_level: f64,
    other: Option<(String, CvReport)>,
) -> impl IntoView {
    let curve = |cv: &CvReport| -> Vec<(f64, f64)> {
        cv.points.iter().map(|p| (p.k as f64, p.rmse)).collect()
    };
    let mut layers = vec![
        Layer::Band {
            label: "± standard error".into(),
            colour: colour::BLUE,
            points: cv
                .points
                .iter()
                .map(|p| (p.k as f64, p.rmse - p.rmse_se, p.rmse + p.rmse_se))
                .collect(),
        },
        Layer::Line {
            label,
            colour: colour::BLUE,
            points: curve(&cv),
            dashed: false,
        },
        Layer::Marker {
            label: format!("chosen k = {}", cv.chosen_k),
            colour: colour::GREEN,
            x: cv.chosen_k as f64,
        },
    ];
    if let Some((label, o)) = &other {
        layers.push(Layer::Line {
            label: label.clone(),
            colour: colour::ORANGE,
            points: curve(o),
            dashed: true,
        });
    }
    let rmse = Spec {
        x_desc: "principal components k".into(),
        y_desc: "CV RMSE of Y_rslope (–)".into(),
        y_log: true,
        layers,
        x_unit: "".into(),
        y_unit: "–".into(),
        ..Spec::default()
    };
    let bars = |values: &[f64], label: &str, c| Layer::Markers {
        label: label.into(),
        colour: c,
        shape: crate::components::plot::Shape::Circle,
        points: values
            .iter()
            .take(40)
            .enumerate()
            .map(|(i, v)| ((i + 1) as f64, *v))
            .collect(),
    };
    let variance = Spec {
        x_desc: "component".into(),
        y_desc: "explained variance (–)".into(),
        y_log: true,
        layers: vec![bars(
            &cv.explained_variance_ratio,
            "fraction of variance",
            colour::BLUE,
        )],
        y_unit: "–".into(),
        ..Spec::default()
    };
    let correlation = Spec {
        x_desc: "component (variance order)".into(),
        y_desc: "|correlation| with Y_rslope (–)".into(),
        layers: vec![bars(&cv.correlations, "|r|", colour::PURPLE)],
        y_range: Some((0.0, 1.0)),
        y_unit: "–".into(),
        ..Spec::default()
    };
    let coverage = Spec {
        x_desc: "principal components k".into(),
        y_desc: "interval coverage (–)".into(),
        layers: vec![
            Layer::Line {
                label: "held-out samples inside the interval".into(),
                colour: colour::BLUE,
                points: cv
                    .points
                    .iter()
                    .map(|p| (p.k as f64, p.interval_coverage))
                    .collect(),
                dashed: false,
            },
            Layer::Level {
                label: format!("nominal {}", percent(interval_level)),
                colour: colour::GREY,
                y: interval_level,
            },
        ],
        y_range: Some((0.0, 1.05)),
        y_unit: "–".into(),
        ..Spec::default()
    };
    view! {
        <div class="charts">
            <Plot id="cv" title="Cross-validated RMSE against the number of components" spec=rmse/>
            <Plot id="variance" title="Variance per component" spec=variance/>
            <Plot id="correlation" title="Top components' correlation with the leakage factor" spec=correlation/>
            <Plot id="coverage" title="Interval coverage" spec=coverage/>
        </div>
    }
}

/// Start a training-set, training or calibration job.
#[component]
fn JobForms(
    estimators: LocalResource<Result<Vec<EstimatorSummary>, api::Problem>>,
) -> impl IntoView {
    let navigate = use_navigate();
    let datasets = LocalResource::new(|| api::get::<Vec<Dataset>>("/api/datasets"));
    let problem = RwSignal::new(None::<api::Problem>);
    let start = {
        let navigate = navigate.clone();
        move |request: JobRequest| {
            let navigate = navigate.clone();
            leptos::task::spawn_local(async move {
                match api::start_job(&request).await {
                    Ok(job) => navigate(&format!("/jobs/{}", job.id), Default::default()),
                    Err(p) => problem.set(Some(p)),
                }
            });
        }
    };
    // Training.
    let dataset = RwSignal::new(String::new());
    let method = RwSignal::new(Method::Pca);
    let folds = RwSignal::new("10".to_owned());
    let max_pcs = RwSignal::new("40".to_owned());
    let signals: [RwSignal<bool>; 3] = std::array::from_fn(|_| RwSignal::new(true));
    // The forms start at the recommended recipe for all three signals (core's
    // `Recipe::recommended`): a user who keeps the defaults trains the default estimator.
    let recipe = Recipe::recommended(&Signal::ALL);
    let noise = RwSignal::new(
        if recipe.noise == NoiseConfig::wide_offsets() {
            "wide"
        } else if recipe.noise == NoiseConfig::default() {
            "model"
        } else {
            "none"
        }
        .to_owned(),
    );
    let local = RwSignal::new(true);
    let train_name = RwSignal::new(String::new());
    let form_error = RwSignal::new(None::<String>);
    let train = {
        let start = start.clone();
        move |ev: SubmitEvent| {
            ev.prevent_default();
            let chosen: Vec<Signal> = Signal::ALL
                .iter()
                .zip(signals)
                .filter(|(_, on)| on.get_untracked())
                .map(|(s, _)| *s)
                .collect();
            let parsed = (|| -> Result<JobRequest, String> {
                let dataset_id: i64 = dataset
                    .get_untracked()
                    .parse()
                    .map_err(|_| "choose a training set".to_owned())?;
                if chosen.is_empty() {
                    return Err("choose at least one signal".into());
                }
                let method = method.get_untracked();
                if method == Method::Plateau {
                    if !(chosen.contains(&Signal::Ps) && chosen.contains(&Signal::Phi)) {
                        return Err("the plateau baseline reads the pump pressure and the swash angle: tick Ps and Phi under Signals".into());
                    }
                    // Folds, components, noise and local experts do not apply to it.
                    return Ok(JobRequest::Train(TrainJob {
                        dataset_id,
                        name: train_job_name(train_name.get_untracked()),
                        config: TrainConfig {
                            signals: chosen,
                            ..TrainConfig::default()
                        },
                        method,
                    }));
                }
                let config = TrainConfig {
                    signals: chosen,
                    folds: parse_count(&folds.get_untracked(), 2, 50)
                        .map_err(|e| format!("folds: {e}"))?,
                    max_pcs: parse_count(&max_pcs.get_untracked(), 1, 400)
                        .map_err(|e| format!("components: {e}"))?,
                    noise: match noise.get_untracked().as_str() {
                        "model" => Some(NoiseConfig::default()),
                        "wide" => Some(NoiseConfig::wide_offsets()),
                        _ => None,
                    },
                    local: local.get_untracked().then(Default::default),
                    ..TrainConfig::default()
                };
                Ok(JobRequest::Train(TrainJob {
                    dataset_id,
                    name: train_job_name(train_name.get_untracked()),
                    config,
                    method,
                }))
            })();
            match parsed {
                Ok(r) => {
                    form_error.set(None);
                    start(r);
                }
                Err(e) => form_error.set(Some(e)),
            }
        }
    };
    // Training set.
    let samples = RwSignal::new("3000".to_owned());
    let seed = RwSignal::new("1".to_owned());
    let nuisance = RwSignal::new(format!("{:?}", recipe.nuisance).to_lowercase());
    let nominal_samples = RwSignal::new(recipe.nominal_samples.to_string());
    let make_dataset = {
        let start = start.clone();
        move |ev: SubmitEvent| {
            ev.prevent_default();
            match (
                parse_count(
                    &samples.get_untracked(),
                    20,
                    pumpwatch_wire::jobs::MAX_DATASET_SAMPLES,
                ),
                seed.get_untracked().trim().parse::<u64>(),
                parse_count(
                    &nominal_samples.get_untracked(),
                    0,
                    pumpwatch_wire::jobs::MAX_DATASET_SAMPLES,
                ),
            ) {
                (Ok(samples), Ok(seed), Ok(nominal_samples)) => {
                    start(JobRequest::Dataset(DatasetJob {
                        name: None,
                        pump_type_id: None,
                        samples,
                        seed,
                        ranges: None,
                        nuisance: match nuisance.get_untracked().as_str() {
                            "typical" => Some(Mismatch::Typical),
                            "harsh" => Some(Mismatch::Harsh),
                            _ => None,
                        },
                        nominal_samples,
                    }))
                }
                (Err(e), _, _) => form_error.set(Some(format!("samples: {e}"))),
                (_, Err(_), _) => form_error.set(Some("seed: a whole number".into())),
                (_, _, Err(e)) => form_error.set(Some(format!("nominal pump's samples: {e}"))),
            }
        }
    };
    // Calibration.
    let cal_estimator = RwSignal::new(String::new());
    let cal_logs = RwSignal::new("40".to_owned());
    let cal_mismatch = RwSignal::new("typical".to_owned());
    let calibrate = {
        let start = start.clone();
        move |ev: SubmitEvent| {
            ev.prevent_default();
            let Ok(estimator_id) = cal_estimator.get_untracked().parse() else {
                form_error.set(Some("choose the estimator to calibrate".into()));
                return;
            };
            let logs = match parse_count(&cal_logs.get_untracked(), 9, 500) {
                Ok(n) => n,
                Err(e) => {
                    form_error.set(Some(format!("logs: {e}")));
                    return;
                }
            };
            let mismatch = match cal_mismatch.get_untracked().as_str() {
                "none" => Mismatch::None,
                "harsh" => Mismatch::Harsh,
                _ => Mismatch::Typical,
            };
            start(JobRequest::Calibrate(CalibrateJob {
                estimator_id,
                logs,
                mismatch,
                seed: 20_000,
                level: 0.9,
                pump_type_id: None,
                name: None,
            }));
        }
    };
    // Intervals by the fleet.
    let spread_estimator = RwSignal::new(String::new());
    let spread_tests = RwSignal::new("200".to_owned());
    let spread_pumps = RwSignal::new("20".to_owned());
    let calibrate_spread = move |ev: SubmitEvent| {
        ev.prevent_default();
        let Ok(estimator_id) = spread_estimator.get_untracked().parse() else {
            form_error.set(Some(
                "choose the estimator to give intervals by the fleet".into(),
            ));
            return;
        };
        let tests_per_scale = match parse_count(&spread_tests.get_untracked(), 10, 1000) {
            Ok(n) => n,
            Err(e) => {
                form_error.set(Some(format!("simulated tests per spread: {e}")));
                return;
            }
        };
        let min_pumps = match parse_count(&spread_pumps.get_untracked(), 1, 10_000) {
            Ok(n) => n,
            Err(e) => {
                form_error.set(Some(format!("pumps: {e}")));
                return;
            }
        };
        start(JobRequest::CalibrateSpread(CalibrateSpreadJob {
            estimator_id,
            family: NamedFamily::RigLevels,
            scales: SpreadFamily::DEFAULT_POSITIONS.to_vec(),
            tests_per_scale,
            min_pumps,
            seed: 100_000,
            level: 0.9,
            pump_type_id: None,
            name: None,
        }));
    };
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
    let estimator_options = move || estimator_options(estimators.get());
    let plateau = move || method.get() == Method::Plateau;
    view! {
        <h3>"Start a job"</h3>
        <div class="forms">
            <form id="train-job" class="card stack" on:submit=train>
                <h4>"Train an estimator"</h4>
                <label for="dataset">"Training set"</label>
                <select id="dataset" on:change=move |e| dataset.set(event_target_value(&e))>{dataset_options}</select>
                <label for="method">"Method"</label>
                <select id="method" on:change=move |e| {
                    if let Ok(m) = event_target_value(&e).parse() {
                        method.set(m);
                    }
                }>
                    <option value=Method::Pca.name()>"PCA (the thesis's estimator)"</option>
                    <option value=Method::ModelFit.name()>"model fit (slow)"</option>
                    <option value=Method::Plateau.name()>"plateau baseline (Ps and Phi only)"</option>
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
                <select id="noise" on:change=move |e| noise.set(event_target_value(&e)) disabled=plateau>
                    <option value="none" selected=move || noise.get() == "none">"none (clean transients)"</option>
                    <option value="model" selected=move || noise.get() == "model">{format!("MODEL.md's: {}", describe_noise(&NoiseConfig::default()))}</option>
                    <option value="wide" selected=move || noise.get() == "wide">{format!("wide offsets: {} (recommended with the harsh spread)", describe_noise(&NoiseConfig::wide_offsets()))}</option>
                </select>
                <label><input type="checkbox" id="local" bind:checked=local disabled=plateau/>" 8 local experts (recommended with nuisance draws)"</label>
                <label for="train-name">"Name"</label>
                <input id="train-name" placeholder=move || default_name(method.get()) bind:value=train_name/>
                <button id="start-job" type="submit">"Train"</button>
            </form>
            <form id="dataset-job" class="card stack" on:submit=make_dataset>
                <h4>"Make a training set"</h4>
                <label for="samples">"Samples (Table 4.2's box)"</label>
                <input id="samples" inputmode="numeric" bind:value=samples/>
                <label for="seed">"Seed"</label>
                <input id="seed" inputmode="numeric" bind:value=seed/>
                <label for="nuisance">"What else real pumps vary"</label>
                <select id="nuisance" on:change=move |e| nuisance.set(event_target_value(&e))>
                    <option value="none" selected=move || nuisance.get() == "none">"nothing (the thesis's set)"</option>
                    <option value="typical" selected=move || nuisance.get() == "typical">"the rig's typical spread (recommended for pressures-only estimators)"</option>
                    <option value="harsh" selected=move || nuisance.get() == "harsh">"the rig's harsh spread (recommended with the swash angle)"</option>
                </select>
                <label for="nominal-samples">"Samples of the nominal pump besides (with a spread; 3000 recommended with the swash angle)"</label>
                <input id="nominal-samples" inputmode="numeric" bind:value=nominal_samples/>
                <button id="start-dataset" type="submit">"Simulate"</button>
            </form>
            <form id="calibrate-job" class="card stack" on:submit=calibrate>
                <h4>"Calibrate the interval on rig logs"</h4>
                <label for="cal-estimator">"Estimator"</label>
                {estimator_select("cal-estimator", cal_estimator, estimator_options)}
                <label for="cal-logs">"Labelled logs"</label>
                <input id="cal-logs" inputmode="numeric" bind:value=cal_logs/>
                <label for="cal-mismatch">"Rig mismatch"</label>
                <select id="cal-mismatch" on:change=move |e| cal_mismatch.set(event_target_value(&e))>
                    <option value="typical">"typical"</option>
                    <option value="none">"none"</option>
                    <option value="harsh">"harsh"</option>
                </select>
                <button id="start-calibration" type="submit">"Calibrate"</button>
            </form>
            <form id="spread-job" class="card stack" on:submit=calibrate_spread>
                <h4>"Intervals by the fleet (simulated, no labelled logs)"</h4>
                <label for="spread-estimator">"PCA estimator"</label>
                {estimator_select("spread-estimator", spread_estimator, estimator_options)}
                <label for="spread-tests">{format!("Simulated tests at each of {} spreads (from half the rig's typical one through typical and harsh to past harsh)", SpreadFamily::DEFAULT_POSITIONS.len())}</label>
                <input id="spread-tests" inputmode="numeric" bind:value=spread_tests/>
                <label for="spread-pumps">"Pumps of a type with a test before its fleet sets the interval"</label>
                <input id="spread-pumps" inputmode="numeric" bind:value=spread_pumps/>
                <button id="start-spread" type="submit">"Simulate"</button>
            </form>
        </div>
        {move || form_error.get().map(|e| view! { <p class="error" role="alert">{e}</p> })}
        {move || problem.get().map(|p| view! { <ProblemView problem=p/> })}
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

/// A job form's choice of estimator: none until one is picked, then its id in `picked`.
fn estimator_select(
    id: &'static str,
    picked: RwSignal<String>,
    options: impl IntoView + 'static,
) -> impl IntoView {
    view! {
        <select id=id on:change=move |e| picked.set(event_target_value(&e))>
            <option value="">"—"</option>
            {options}
        </select>
    }
}

/// The `<option>`s of a select of estimators (none while they load or when they failed).
fn estimator_options(list: Option<Result<Vec<EstimatorSummary>, api::Problem>>) -> impl IntoView {
    list.and_then(Result::ok)
        .unwrap_or_default()
        .into_iter()
        .map(|e| view! { <option value=e.id.to_string()>{format!("{} ({}, #{})", e.name, method_label(e.method), e.id)}</option> })
        .collect_view()
}

/// The name a training job is given: the form's, or the server's default when it is blank.
fn train_job_name(name: String) -> Option<String> {
    let name = name.trim();
    (!name.is_empty()).then(|| name.to_owned())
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

/// A method in a table cell or a list.
fn method_label(method: Method) -> &'static str {
    match method {
        Method::Pca => "PCA",
        Method::ModelFit => "model fit",
        Method::Plateau => "plateau baseline",
    }
}

/// What an estimator list's RMSE is, for a method that has no cross-validation of its own.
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

fn rmse_note(method: Method) -> &'static str {
    match method {
        Method::Pca => "cross-validated RMSE of Y_rslope at k",
        Method::ModelFit => "cross-validated RMSE of the PCA estimator it starts from",
        Method::Plateau => "RMSE on its training set (a plateau baseline has no cross-validation)",
    }
}

/// `value` with `decimals` digits, or "–" when it is not a number (a missing RMSE).
fn fixed(value: f64, decimals: usize) -> String {
    if value.is_finite() {
        format!("{value:.decimals$}")
    } else {
        "–".to_owned()
    }
}

/// A level (0–1) as a percentage: "90 %", "97.5 %".
fn percent(level: f64) -> String {
    let p = level * 100.0;
    if (p - p.round()).abs() < 0.05 {
        format!("{p:.0} %")
    } else {
        format!("{p:.1} %")
    }
}
