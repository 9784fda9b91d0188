//! The model's analysis, for engineers: which parameters the step response is sensitive to
//! (Tables 2.2/2.3) and how the poles move with leakage and with β_ps at the operating points
//! (Figs. 3.x), with the test pressure that shows leakage best. Both run as jobs.

use leptos::prelude::*;
use leptos_router::hooks::use_navigate;
use pumpwatch_core::analysis::{PoleStudy, SensitivityTable};
use pumpwatch_wire::jobs::{JobRequest, PolesJob, SensitivityJob};

use crate::{
    api,
    components::{
        plot::{Layer, Plot, Shape, Spec, colour},
        problem::ProblemView,
    },
    session::units,
};

#[component]
pub fn AnalysisPage() -> impl IntoView {
    let navigate = use_navigate();
    let problem = RwSignal::new(None::<api::Problem>);
    let all = RwSignal::new(false);
    let start = move |request: JobRequest| {
        let navigate = navigate.clone();
        leptos::task::spawn_local(async move {
            match api::start_job(&request).await {
                Ok(job) => navigate(&format!("/jobs/{}", job.id), Default::default()),
                Err(p) => problem.set(Some(p)),
            }
        });
    };
    let start2 = start.clone();
    view! {
        <section class="analysis-page">
            <h2>"Model analysis"</h2>
            <div class="forms">
                <div class="card stack">
                    <h4>"Sensitivities of the step response"</h4>
                    <p class="hint">"Relative sensitivities (∂F/∂p)·(p/F) of the Ps overshoot and rise time to the model's parameters, as in Tables 2.2 and 2.3."</p>
                    <label><input type="checkbox" id="all-parameters" bind:checked=all/>" all 19 parameters (Table 2.3)"</label>
                    <button id="start-sensitivity" data-action="start-sensitivity" on:click=move |_| start(JobRequest::Sensitivity(SensitivityJob {
                        features: Vec::new(),
                        all_parameters: all.get_untracked(),
                    }))>"Compute"</button>
                </div>
                <div class="card stack">
                    <h4>"Pole movement"</h4>
                    <p class="hint">"Poles of the linearised model as the leakage factor and β_ps vary, at Table 3.1's operating points; the point where leakage moves the dominant pole most per unit of bulk-modulus movement is the test pressure to use."</p>
                    <button id="start-poles" data-action="start-poles" on:click=move |_| start2(JobRequest::Poles(PolesJob { points: None }))>"Compute"</button>
                </div>
            </div>
            {move || problem.get().map(|p| view! { <ProblemView problem=p/> })}
            <p class="hint">"Results open on the job's page; earlier ones are in " <a href="/jobs">"Jobs"</a> "."</p>
        </section>
    }
}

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

/// The poles' trajectories as leakage (solid) and β_ps (dashed) vary, per operating point.
#[component]
pub fn PoleMap(study: PoleStudy) -> impl IntoView {
    let _ = units();
    let palette = [
        colour::BLUE,
        colour::ORANGE,
        colour::GREEN,
        colour::PURPLE,
        colour::RED,
    ];
    let mut layers = Vec::new();
    for (loci, dashed, what) in [
        (&study.leakage, false, "leakage"),
        (&study.beta_ps, true, "β_ps"),
    ] {
        for (n, locus) in loci.iter().enumerate() {
            let c = palette[n % palette.len()];
            let tracks = locus.poles.first().map_or(0, |p| p.len().min(3));
            for i in 0..tracks {
                layers.push(Layer::Line {
                    label: if i == 0 {
                        format!("{} ({what})", locus.point.name)
                    } else {
                        String::new()
                    },
                    colour: c,
                    points: locus
                        .poles
                        .iter()
                        .filter_map(|p| p.get(i).map(|p| (p.re_per_s, p.im_rad_s)))
                        .collect(),
                    dashed,
                });
            }
        }
    }
    let spec = Spec {
        x_desc: "Re λ (1/s)".into(),
        y_desc: "Im λ (rad/s)".into(),
        layers,
        x_unit: "1/s".into(),
        y_unit: "rad/s".into(),
        ..Spec::default()
    };
    let merit = study
        .merit
        .iter()
        .map(|m| {
            view! {
                <tr class:recommended=m.name == study.recommended>
                    <td>{m.name.clone()}</td>
                    <td class="num">{format!("{:.2} MPa", m.p_load_pa / 1e6)}</td>
                    <td class="num">{format!("{:.1}", m.leakage_travel_per_s)}</td>
                    <td class="num">{format!("{:.1}", m.beta_ps_travel_per_s)}</td>
                    <td class="num">{format!("{:.2}", m.ratio)}</td>
                </tr>
            }
        })
        .collect_view();
    view! {
        <Plot id="poles" title="Slowest poles as the leakage factor (solid) and β_ps (dashed) vary" spec/>
        <p data-recommended=study.recommended.clone()>{format!("Recommended test point: {}", study.recommended)}</p>
        <table class="merit">
            <thead><tr><th>"Point"</th><th>"Load pressure"</th><th>"|Δλ| per unit Y_rslope (1/s)"</th>
                <th>"|Δλ| per unit Y_bps (1/s)"</th><th>"Ratio (–)"</th></tr></thead>
            <tbody>{merit}</tbody>
        </table>
    }
}
