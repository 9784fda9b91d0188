//! A pole study's map: the slowest poles' trajectories as leakage and β_ps vary, per operating
//! point, and the test point that shows leakage best.

use leptos::prelude::*;
use pumpwatch_core::analysis::PoleStudy;

use crate::{
    components::plot::{Layer, Plot, Spec, colour},
    session::units,
};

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
