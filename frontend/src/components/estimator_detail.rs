//! An estimator as its method has it: a PCA estimator's cross-validation, its local experts and
//! nominal branch; a model fit's settings; a plateau baseline's line and interval; the intervals
//! calibrated on labelled logs or read at the fleet. The estimators page and a training job's
//! page both show it.

use leptos::prelude::*;
use pumpwatch_core::estimator::Method;
use pumpwatch_wire::estimators::{
    EstimatorDetail, EstimatorSummary, ModelFitSummary, PlateauSummary, SpreadSummary,
};

use crate::{
    components::cv_charts::CvCharts,
    units::{fixed, percent},
};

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
    let spread = d.spread_calibration.as_ref().map(spread_intervals);
    let range = format!(
        "Training range of Y_rslope: {}.",
        d.target_range
            .map(|(a, b)| format!("{a:.2} to {b:.2} (–)"))
            .unwrap_or_else(|| "–".into())
    );
    let plateau = d.plateau.map(|p| plateau_facts(&p, s));
    let model_fit = d.model_fit.as_ref().map(model_fit_facts);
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
            let blend = training.plateau_weight.map(|w| {
                format!(
                    " Plateau baseline blended in: {:.0} % of each step's estimate (the rest this estimator's), its line fitted on the same set.",
                    100.0 * w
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
                <p class="hint">{format!("Rule: {}.", cv.rule)}{experts}{branch}{blend}</p>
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

/// The test intervals read at the fleet: the half-width per spread of the type's pumps.
fn spread_intervals(c: &SpreadSummary) -> impl IntoView + use<> {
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
}

/// A plateau baseline's line and interval.
fn plateau_facts(p: &PlateauSummary, s: &EstimatorSummary) -> impl IntoView + use<> {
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
}

/// A model fit's parameters, signals, iterations and simulated interval.
fn model_fit_facts(m: &ModelFitSummary) -> impl IntoView + use<> {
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
}
