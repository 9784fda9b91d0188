//! What the reader made of an uploaded file before anything is stored: the file, its channels
//! and units, the steps found, the header line taken and why, and each channel as read with the
//! step windows shaded.

use leptos::prelude::*;
use pumpwatch_core::log::Channel;
use pumpwatch_wire::step_tests::Inspection;

use crate::{
    chart,
    components::plot::{Layer, Plot, Spec, colour},
    session::units,
    units::Quantity,
};

/// What the reader made of the file.
#[component]
pub fn Preview(inspection: Inspection) -> impl IntoView {
    let Inspection {
        log,
        analysis,
        steps_found,
        steps_usable,
        preview,
    } = inspection;
    let format = match log.format {
        pumpwatch_core::log::LogFormat::Delimited => "",
        pumpwatch_core::log::LogFormat::LabviewLvm => " (a LabVIEW measurement file)",
        pumpwatch_core::log::LogFormat::CatmanAscii => " (an HBM catman ASCII export)",
    };
    let of_blocks = match log.block {
        Some(k) if !log.blocks.is_empty() => format!("Block {k} of {} of ", log.blocks.len()),
        _ => String::new(),
    };
    let summary = format!(
        "{of_blocks}{}{format}: {} samples at {:.0} Hz, {:.2} s; {} steps found, {} usable",
        log.file_name, log.samples, log.sample_rate_hz, log.duration_s, steps_found, steps_usable
    );
    let shown_block = log.block.map(|k| k.to_string());
    let channels = log
        .channels
        .iter()
        .map(|c| {
            view! {
                <tr><td>{c.channel.name()}</td><td class="num">{c.column}</td><td>{c.header.clone()}</td>
                <td>{c.unit_read.clone()}</td><td>{c.si_unit.clone()}</td></tr>
            }
        })
        .collect_view();
    let warnings = log
        .warnings
        .iter()
        .map(|w| view! { <li>{w.clone()}</li> })
        .collect_view();
    let steps = analysis.steps.clone();
    let no_steps = steps.is_empty();
    let step_rows = move || {
        let u = units();
        steps
            .iter()
            .map(|s| {
                let verdict = match &s.rejection {
                    None => "used".to_owned(),
                    Some(r) => r.to_string(),
                };
                view! {
                    <tr class:rejected=s.rejection.is_some()>
                        <td class="num">{s.number}</td>
                        <td>{format!("{:?}", s.direction).to_lowercase()}</td>
                        <td class="num">{format!("{:.3} s", s.onset_s)}</td>
                        <td class="num">{match s.levels.measured() {
                            Some((before, after)) => format!("{} → {}", u.pressure(before), u.pressure(after)),
                            None => "not measured: too few samples around the step".into(),
                        }}</td>
                        <td>{verdict}</td>
                    </tr>
                }
            })
            .collect_view()
    };
    let chart = move || {
        let u = units();
        let layers: Vec<Layer> = analysis
            .steps
            .iter()
            .filter(|s| s.rejection.is_none())
            .map(|s| Layer::Span {
                x0: s.window_start_s,
                x1: s.window_end_s,
            })
            .collect();
        let mut charts = Vec::new();
        for c in &preview {
            let q = match c.channel {
                Channel::Ps | Channel::Pcp | Channel::LoadPressure => Quantity::Pressure,
                Channel::Phi => Quantity::Angle,
                _ => continue,
            };
            let band = chart::bucket_band(&c.buckets, q, u);
            let middle = chart::bucket_middles(&c.buckets, q, u);
            let mut l = layers.clone();
            l.push(Layer::Band {
                label: "min–max per bucket".into(),
                colour: colour::BLUE,
                points: band,
            });
            l.push(Layer::Line {
                label: c.channel.name().into(),
                colour: colour::BLUE,
                points: middle,
                dashed: false,
            });
            let spec = Spec {
                x_desc: "t (s)".into(),
                y_desc: format!("{} ({})", c.channel.name(), q.unit(u)),
                layers: l,
                x_unit: "s".into(),
                y_unit: q.unit(u).into(),
                ..Spec::default()
            };
            let id = chart::channel_chart_id("preview", c.channel);
            charts.push(view! { <Plot id title=format!("{} as read, step windows shaded", c.channel.name()) spec/> });
        }
        charts.collect_view()
    };
    view! {
        <div class="preview" data-preview-block=shown_block>
            <p data-log-summary="">{summary}</p>
            {log.header_reason.clone().map(|why| view! { <p class="hint" data-header-reason="">{format!("Header: {why}")}</p> })}
            <table class="channels">
                <thead><tr><th>"Channel"</th><th>"Column"</th><th>"Header"</th><th>"Unit read"</th><th>"Stored as"</th></tr></thead>
                <tbody>{channels}</tbody>
            </table>
            {(!log.warnings.is_empty()).then(|| view! { <ul class="warnings">{warnings}</ul> })}
            {if no_steps {
                view! { <p class="hint" data-no-steps="">"No load step found in this log: it can be looked at here, not assessed."</p> }.into_any()
            } else {
                view! {
                    <table class="steps">
                        <thead><tr><th>"Step"</th><th>"Direction"</th><th>"Onset"</th><th>"Ps before → after"</th><th>"Verdict"</th></tr></thead>
                        <tbody>{step_rows}</tbody>
                    </table>
                }.into_any()
            }}
            <div class="charts">{chart}</div>
        </div>
    }
}
