//! A PCA estimator's cross-validation charts (Figs. 4.5–4.7).

use leptos::prelude::*;
use pumpwatch_core::estimator::CvReport;

use crate::{
    components::plot::{Layer, Plot, Spec, colour},
    units::percent,
};

/// A PCA estimator's cross-validation (Figs. 4.5–4.7): RMSE against the number of components,
/// the variance per component, the top components' correlation with the leakage factor, and
/// the interval's coverage against its nominal level (0–1); with a second curve for comparison.
#[component]
pub fn CvCharts(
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
