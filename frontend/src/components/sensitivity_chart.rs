//! A sensitivity study's chart: per response feature, the parameters sorted by the size of
//! their relative sensitivity (Tables 2.2/2.3).

use leptos::prelude::*;
use pumpwatch_core::analysis::SensitivityTable;

use crate::components::plot::{Layer, Plot, Shape, Spec, colour};

/// Per feature, the parameters sorted by the size of their sensitivity.
#[component]
pub fn SensitivityChart(table: SensitivityTable) -> impl IntoView {
    let charts = table
        .features
        .iter()
        .enumerate()
        .map(|(j, feature)| {
            let mut rows: Vec<(String, f64)> = table
                .rows
                .iter()
                .map(|r| (r.parameter.symbol().to_owned(), r.sensitivity[j]))
                .collect();
            rows.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
            let mut layers: Vec<Layer> = rows
                .iter()
                .enumerate()
                .map(|(i, (_, s))| Layer::Line {
                    label: String::new(),
                    colour: if *s >= 0.0 { colour::BLUE } else { colour::RED },
                    points: vec![(i as f64, 0.0), (i as f64, *s)],
                    dashed: false,
                })
                .collect();
            layers.push(Layer::Markers {
                label: "relative sensitivity".into(),
                colour: colour::BLUE,
                shape: Shape::Circle,
                points: rows.iter().enumerate().map(|(i, (_, s))| (i as f64, *s)).collect(),
            });
            let spec = Spec {
                x_desc: "parameter (largest first)".into(),
                y_desc: format!("sensitivity of {} (–)", feature.name()),
                layers,
                x_range: Some((-0.5, rows.len() as f64 - 0.5)),
                categories: rows.iter().map(|r| r.0.clone()).collect(),
                y_unit: "–".into(),
                ..Spec::default()
            };
            let base = format!("{:.4} {}", table.base[j], table.units[j]);
            view! { <Plot id=format!("sensitivity-{}", feature.name()) title=format!("{} (base {base})", feature.name()) spec/> }
        })
        .collect_view();
    view! { <div class="charts" data-sensitivity="">{charts}</div> }
}
