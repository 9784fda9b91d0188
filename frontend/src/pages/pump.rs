//! One pump: its leakage history against the limits with the trend and projected limit date
//! (and a marker at each status change, from its alert events), its tests, its data (editable by engineers), and a one-page printable report.

use leptos::{ev::SubmitEvent, prelude::*};
use leptos_router::{components::A, hooks::use_params_map};
use pumpwatch_core::oil::CELSIUS_ZERO_K;
use pumpwatch_wire::{
    alerts::{Event, EventKind},
    auth::Permission,
    pumps::{History, PumpChange},
    step_tests::StepTest,
};

use crate::{
    api, chart,
    components::{
        plot::{Layer, Plot, Shape, Spec, XAxis, colour},
        problem::ProblemView,
        status::{StatusBadge, arrow},
    },
    session::{units, use_session},
    units::Quantity,
};

#[component]
pub fn PumpPage() -> impl IntoView {
    let params = use_params_map();
    let id = move || params.with(|p| p.get("id").and_then(|v| v.parse::<i64>().ok()));
    let history = LocalResource::new(move || async move {
        match id() {
            Some(id) => api::pump_history(id).await,
            None => Err(api::Problem {
                title: "No such pump".into(),
                ..api::Problem::default()
            }),
        }
    });
    let tests = LocalResource::new(move || async move {
        match id() {
            Some(id) => api::tests_of_pump(id).await,
            None => Ok(Vec::new()),
        }
    });
    view! {
        <section class="pump-page">
            {move || match history.get() {
                None => view! { <p class="hint loading">"Loading the pump…"</p> }.into_any(),
                Some(Err(p)) => view! { <ProblemView problem=p/> }.into_any(),
                Some(Ok(h)) => view! { <PumpView history=h tests on_saved=Callback::new(move |()| history.refetch())/> }.into_any(),
            }}
        </section>
    }
}

#[component]
fn PumpView(
    history: History,
    tests: LocalResource<Result<Vec<StepTest>, api::Problem>>,
    on_saved: Callback<()>,
) -> impl IntoView {
    let session = use_session();
    let p = history.pump.clone();
    let id = p.id;
    let summary = {
        let p = p.clone();
        move || {
            let u = units();
            let flow = p.case_drain_ref_m3_s.map_or("–".into(), |f| u.flow(f));
            let estimate = match (p.leakage_factor, p.leakage_lower, p.leakage_upper) {
                (Some(v), Some(lo), Some(hi)) => format!("{v:.3} (interval {lo:.3}–{hi:.3})"),
                _ => "no estimate yet".into(),
            };
            let trend = p.trend.map(|t| {
                let (a, word) = arrow(t.direction);
                format!("{a} {word}, {}", u.flow_per_month(t.slope_m3_s_per_s))
            });
            view! {
                <dl class="facts">
                    <dt>"Status"</dt><dd><StatusBadge status=p.status.clone()/></dd>
                    <dt>"Latest leakage factor Y_rslope"</dt><dd data-latest-estimate="">{estimate}</dd>
                    <dt>{format!("Case drain at {}", u.pressure(p.limits.reference_pressure_pa))}</dt><dd>{flow}</dd>
                    <dt>"Warning / service limit"</dt>
                    <dd>{format!("{} / {}", u.flow(p.limits.warning_m3_s), u.flow(p.limits.limit_m3_s))}
                        {p.limit_overridden.then_some(" (this pump's own)")}</dd>
                    <dt>"Trend"</dt><dd>{trend.unwrap_or_else(|| "fewer than three tests".into())}</dd>
                    <dt>"Reaches the warning level"</dt><dd>{p.projected_warning_at.as_deref().map(chart::date_of).unwrap_or_else(|| "–".into())}</dd>
                    <dt>"Reaches the service limit"</dt><dd data-projected-limit="">{p.projected_limit_at.as_deref().map(chart::date_of).unwrap_or_else(|| "–".into())}</dd>
                    <dt>"Site / location"</dt><dd>{format!("{} / {}", p.site, if p.location.is_empty() { "–" } else { &p.location })}</dd>
                    <dt>"Type"</dt><dd>{p.pump_type.clone()}</dd>
                </dl>
            }
        }
    };
    let events = LocalResource::new(move || api::events(None, Some(id)));
    let chart = {
        let h = history.clone();
        move || {
            let events = events.get().and_then(Result::ok).unwrap_or_default();
            history_chart(&h, &events)
        }
    };
    let test_rows = move || match tests.get() {
        None => view! { <tr><td colspan="6" class="hint">"Loading…"</td></tr> }.into_any(),
        Some(Err(p)) => view! { <tr><td colspan="6"><ProblemView problem=p/></td></tr> }.into_any(),
        Some(Ok(list)) if list.is_empty() => {
            view! { <tr><td colspan="6" class="hint">"No tests yet."</td></tr> }.into_any()
        }
        Some(Ok(list)) => {
            let u = units();
            list.into_iter()
                .rev()
                .map(|t| {
                    // At the type's reference oil temperature where the test could be normalised
                    // (what the class and the trend use), else as measured.
                    let estimate = t.assessment.as_ref().map_or("pending".into(), |a| match &a.result.normalised {
                        Some(n) => format!(
                            "{:.3} ({:.2}–{:.2}) at {:.0} °C",
                            n.leakage_factor,
                            n.lower,
                            n.upper,
                            n.reference_temperature_k - CELSIUS_ZERO_K
                        ),
                        None => format!("{:.3} ({:.2}–{:.2})", a.result.leakage_factor, a.result.lower, a.result.upper),
                    });
                    let flow = t.assessment.as_ref().map_or("–".into(), |a| {
                        u.flow(a.result.normalised.map_or(a.result.case_drain_at_reference_m3_s, |n| n.case_drain_at_reference_m3_s))
                    });
                    view! {
                        <tr data-test-id=t.id.to_string()>
                            <td><A href=format!("/tests/{}", t.id)>{chart::date_of(&t.tested_at)}</A></td>
                            <td>{t.file_name.clone()}</td>
                            <td>{if t.operator.is_empty() { "–".to_owned() } else { t.operator.clone() }}</td>
                            <td class="num">{t.oil_temperature_c.map_or("–".into(), |c| format!("{c:.0} °C"))}</td>
                            <td class="num">{estimate}</td>
                            <td class="num">{flow}</td>
                        </tr>
                    }
                })
                .collect_view()
                .into_any()
        }
    };
    let print = move |_| {
        if let Some(w) = web_sys::window() {
            let _ = w.print();
        }
    };
    view! {
        <div class="title-row">
            <h2>"Pump " <span data-serial=p.serial.clone()>{p.serial.clone()}</span></h2>
            <div class="actions no-print">
                <button class="secondary" id="print-report" on:click=print>"Print report"</button>
                {session.may(Permission::Export).then(|| view! {
                    <a class="button secondary" data-action="export-history" href=api::history_csv_path(id)
                        download=format!("{}-history.csv", p.serial)>"History CSV"</a>
                })}
                {session.may(Permission::Upload).then(|| view! {
                    <A href=format!("/upload?pump={id}") attr:class="button">"Upload a test"</A>
                })}
            </div>
        </div>
        {summary}
        {chart}
        <h3>"Tests"</h3>
        <div class="table-wrap">
            <table class="tests">
                <thead><tr>
                    <th>"Tested"</th><th>"File"</th><th>"Operator"</th><th>"Oil"</th>
                    <th>"Leakage factor (interval)"</th><th>"Case drain at ref."</th>
                </tr></thead>
                <tbody>{test_rows}</tbody>
            </table>
        </div>
        {session.may(Permission::EditPumps).then(|| view! { <EditPump id notes=String::new() site=p.site.clone() location=p.location.clone() on_saved/> })}
    }
}

/// A vertical marker at each status change, coloured by the new status, at its test's date.
fn status_markers(events: &[Event]) -> Vec<Layer> {
    events
        .iter()
        .filter(|e| e.kind == EventKind::StatusChanged)
        .filter_map(|e| {
            let x = chart::unix_s(e.tested_at.as_deref()?)?;
            let new = e.new_state.clone().unwrap_or_default();
            let colour = match new.as_str() {
                "beyond" => colour::RED,
                "warning" => colour::ORANGE,
                _ => colour::GREEN,
            };
            Some(Layer::Marker {
                label: format!("→ {new}"),
                colour,
                x,
            })
        })
        .collect()
}

fn history_chart(h: &History, events: &[Event]) -> impl IntoView + use<> {
    let u = units();
    let q = Quantity::Flow;
    let f = |m3_s: f64| q.display(u, m3_s);
    let mut layers = Vec::new();
    let points: Vec<(f64, f64)> = h
        .estimates
        .iter()
        .filter_map(|e| Some((chart::unix_s(&e.tested_at)?, f(e.case_drain_ref_m3_s))))
        .collect();
    let band: Vec<(f64, f64, f64)> = h
        .estimates
        .iter()
        .filter_map(|e| {
            Some((
                chart::unix_s(&e.tested_at)?,
                f(e.case_drain_ref_lower_m3_s),
                f(e.case_drain_ref_upper_m3_s),
            ))
        })
        .collect();
    if !band.is_empty() {
        layers.push(Layer::Band {
            label: "interval".into(),
            colour: colour::BLUE,
            points: band,
        });
    }
    let limits = h.pump.limits;
    layers.push(Layer::Level {
        label: "warning".into(),
        colour: colour::ORANGE,
        y: f(limits.warning_m3_s),
    });
    layers.push(Layer::Level {
        label: "service limit".into(),
        colour: colour::RED,
        y: f(limits.limit_m3_s),
    });
    layers.extend(status_markers(events));
    let first = points.first().map(|p| p.0);
    let last = points.last().map(|p| p.0);
    let projected = h.pump.projected_limit_at.as_deref().and_then(chart::unix_s);
    if let (Some(t), Some(t0), Some(t1)) = (h.trend, first, last) {
        let end = projected.unwrap_or(t1).max(t1);
        let at = |t_s: f64| f(t.intercept_m3_s + t.slope_m3_s_per_s * t_s);
        layers.push(Layer::Line {
            label: "trend (Theil–Sen)".into(),
            colour: colour::GREY,
            points: vec![(t0, at(t0)), (end, at(end))],
            dashed: true,
        });
    }
    if let Some(t) = projected {
        layers.push(Layer::Marker {
            label: format!("limit {}", chart::date(t)),
            colour: colour::RED,
            x: t,
        });
    }
    layers.push(Layer::Line {
        label: "estimate".into(),
        colour: colour::BLUE,
        points: points.clone(),
        dashed: false,
    });
    let measured: Vec<(f64, f64)> = h
        .leakage_tests
        .iter()
        .filter_map(|l| Some((chart::unix_s(&l.tested_at)?, f(l.case_drain_ref_m3_s))))
        .collect();
    if !measured.is_empty() {
        layers.push(Layer::Markers {
            label: "measured (steady-state test)".into(),
            colour: colour::PURPLE,
            shape: Shape::Triangle,
            points: measured,
        });
    }
    let end = projected
        .into_iter()
        .chain(last)
        .fold(f64::NEG_INFINITY, f64::max);
    let x_range = first.map(|t0| {
        let t1 = if end > t0 { end } else { t0 + 86_400.0 };
        let pad = (t1 - t0) * 0.04;
        (t0 - pad, t1 + pad)
    });
    let spec = Spec {
        x_desc: "test date".into(),
        y_desc: format!(
            "case drain at {} ({})",
            u.pressure(limits.reference_pressure_pa),
            q.unit(u)
        ),
        x_axis: XAxis::Date,
        layers,
        x_range,
        y_unit: q.unit(u).into(),
        wide: true,
        ..Spec::default()
    };
    view! { <Plot id="history" title="Leakage history" spec/> }
}

/// The pump's data, for engineers and admins.
#[component]
fn EditPump(
    id: i64,
    notes: String,
    site: String,
    location: String,
    on_saved: Callback<()>,
) -> impl IntoView {
    let _ = notes;
    let pump = LocalResource::new(move || api::pump(id));
    let site = RwSignal::new(site);
    let location = RwSignal::new(location);
    let notes = RwSignal::new(String::new());
    Effect::new(move || {
        if let Some(Ok(p)) = pump.get() {
            notes.set(p.notes.clone());
        }
    });
    let save = Action::new_local(move |change: &PumpChange| {
        let change = change.clone();
        async move { api::patch_pump(id, &change).await }
    });
    // "Saved." once a save succeeded, also after a later one failed.
    let saved = RwSignal::new(false);
    Effect::new(move || {
        if let Some(Ok(_)) = save.value().get() {
            saved.set(true);
            on_saved.run(());
        }
    });
    let submit = move |ev: SubmitEvent| {
        ev.prevent_default();
        save.dispatch_local(PumpChange {
            site: Some(site.get_untracked()),
            location: Some(location.get_untracked()),
            notes: Some(notes.get_untracked()),
            ..PumpChange::default()
        });
    };
    view! {
        <details class="card no-print" data-action="edit-pump">
            <summary>"Edit this pump's data"</summary>
            <form class="stack" on:submit=submit>
                <label for="pump-site">"Site"</label>
                <input id="pump-site" required bind:value=site/>
                <label for="pump-location">"Machine / location"</label>
                <input id="pump-location" bind:value=location/>
                <label for="pump-notes">"Notes"</label>
                <textarea id="pump-notes" rows="3" bind:value=notes></textarea>
                <button type="submit">"Save"</button>
                {move || saved.get().then(|| view! { <span class="hint">" Saved."</span> })}
            </form>
            {move || match save.value().get() {
                Some(Err(p)) => Some(view! { <ProblemView problem=p/> }),
                _ => None,
            }}
        </details>
    }
}
