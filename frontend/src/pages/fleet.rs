//! The fleet at a glance: every pump's latest estimate, status, trend and projected limit date;
//! sorted, filtered and searched here, charted against the limits, exported for managers.

use leptos::prelude::*;
use leptos_router::components::A;
use pumpwatch_wire::{
    auth::Action,
    fleet::{Fleet, PumpSummary},
};

use crate::{
    api, chart,
    components::{
        plot::{Layer, Plot, Shape, Spec, colour},
        problem::ProblemView,
        status::{StatusBadge, arrow},
    },
    session::{units, use_session},
    units::Quantity,
};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum SortKey {
    Serial,
    Site,
    Type,
    Status,
    Flow,
    LastTest,
    Projected,
}

fn status_rank(s: &str) -> u8 {
    match s {
        "beyond" => 0,
        "warning" => 1,
        "below" => 2,
        _ => 3,
    }
}

fn sorted(mut pumps: Vec<PumpSummary>, key: SortKey, descending: bool) -> Vec<PumpSummary> {
    let flow = |p: &PumpSummary| p.case_drain_ref_m3_s.unwrap_or(f64::NEG_INFINITY);
    pumps.sort_by(|a, b| {
        let o = match key {
            SortKey::Serial => a.serial.cmp(&b.serial),
            SortKey::Site => a.site.cmp(&b.site).then(a.serial.cmp(&b.serial)),
            SortKey::Type => a.pump_type.cmp(&b.pump_type).then(a.serial.cmp(&b.serial)),
            SortKey::Status => status_rank(&a.status)
                .cmp(&status_rank(&b.status))
                .then(flow(b).total_cmp(&flow(a))),
            SortKey::Flow => flow(a).total_cmp(&flow(b)),
            SortKey::LastTest => a.latest_tested_at.cmp(&b.latest_tested_at),
            SortKey::Projected => match (&a.projected_limit_at, &b.projected_limit_at) {
                (Some(x), Some(y)) => x.cmp(y),
                (Some(_), None) => std::cmp::Ordering::Less,
                (None, Some(_)) => std::cmp::Ordering::Greater,
                (None, None) => a.serial.cmp(&b.serial),
            },
        };
        if descending { o.reverse() } else { o }
    });
    pumps
}

#[component]
pub fn FleetPage() -> impl IntoView {
    let session = use_session();
    let fleet = LocalResource::new(|| api::get::<Fleet>("/api/fleet"));
    let search = RwSignal::new(String::new());
    let site = RwSignal::new(String::new());
    let status = RwSignal::new(String::new());
    let pump_type = RwSignal::new(String::new());
    let sort = RwSignal::new((SortKey::Status, false));

    let header = move |key: SortKey, text: &'static str| {
        let click = move |_| {
            sort.update(|(k, desc)| {
                if *k == key {
                    *desc = !*desc;
                } else {
                    *k = key;
                    *desc = false;
                }
            })
        };
        view! {
            <th aria-sort=move || match sort.get() {
                (k, false) if k == key => "ascending",
                (k, true) if k == key => "descending",
                _ => "none",
            }>
                <button class="sort" on:click=click>{text}</button>
            </th>
        }
    };

    let body = move || {
        let fleet = match fleet.get() {
            None => return view! { <p class="hint loading">"Loading the fleet…"</p> }.into_any(),
            Some(Err(p)) => return view! { <ProblemView problem=p/> }.into_any(),
            Some(Ok(f)) => f,
        };
        if fleet.pumps.is_empty() {
            return view! {
                <p class="hint">"No pumps yet. Register one when you upload its first test."</p>
            }
            .into_any();
        }
        let sites: Vec<String> = fleet.counts.by_site.keys().cloned().collect();
        let types: Vec<String> = fleet.counts.by_type.keys().cloned().collect();
        let c = fleet.counts.all.clone();
        let all = fleet.pumps.clone();
        let rows = move || {
            let q = search.get().trim().to_lowercase();
            let (key, desc) = sort.get();
            let u = units();
            let shown: Vec<PumpSummary> = all
                .iter()
                .filter(|p| q.is_empty() || p.serial.to_lowercase().contains(&q))
                .filter(|p| site.with(|s| s.is_empty() || *s == p.site))
                .filter(|p| status.with(|s| s.is_empty() || *s == p.status))
                .filter(|p| pump_type.with(|t| t.is_empty() || *t == p.pump_type))
                .cloned()
                .collect();
            let shown = sorted(shown, key, desc);
            if shown.is_empty() {
                return view! { <tr><td colspan="9" class="hint">"No pump matches."</td></tr> }
                    .into_any();
            }
            shown
                .into_iter()
                .map(|p| {
                    let estimate = match (p.leakage_factor, p.leakage_lower, p.leakage_upper) {
                        (Some(v), Some(lo), Some(hi)) => format!("{v:.3} ({lo:.2}–{hi:.2})"),
                        _ => "–".into(),
                    };
                    let flow = p.case_drain_ref_m3_s.map_or("–".into(), |f| u.flow(f));
                    let at = u.pressure(p.limits.reference_pressure_pa);
                    let (arrow_text, arrow_word) =
                        p.trend.map(|t| arrow(t.direction)).unwrap_or(("", "no trend"));
                    let projected = p.projected_limit_at.as_deref().map(chart::date_of);
                    let serial = p.serial.clone();
                    view! {
                        <tr data-serial=p.serial.clone() data-pump-id=p.id.to_string()>
                            <td><A href=format!("/pumps/{}", p.id)>{serial}</A></td>
                            <td>{p.pump_type.clone()}</td>
                            <td>{p.site.clone()}</td>
                            <td>{p.latest_tested_at.as_deref().map(chart::date_of).unwrap_or_else(|| "–".into())}</td>
                            <td class="num">{estimate}</td>
                            <td class="num" title=format!("at {at}")>{flow}</td>
                            <td><StatusBadge status=p.status.clone()/></td>
                            <td class="trend" title=arrow_word aria-label=arrow_word>{arrow_text}</td>
                            <td>{projected.unwrap_or_else(|| "–".into())}</td>
                        </tr>
                    }
                })
                .collect_view()
                .into_any()
        };
        let chart_pumps = fleet.pumps.clone();
        let chart = move || fleet_chart(&chart_pumps);
        let option = |v: String| view! { <option value=v.clone()>{v.clone()}</option> };
        view! {
            <p class="counts" data-counts="">
                {format!("{} pumps", c.total)} " · "
                <span class="status-below">{format!("{} below", c.below)}</span> " · "
                <span class="status-warning">{format!("{} warning", c.warning)}</span> " · "
                <span class="status-beyond">{format!("{} beyond the limit", c.beyond)}</span> " · "
                {format!("{} without data", c.no_data)}
            </p>
            <div class="filters">
                <label>"Serial " <input id="search" type="search" placeholder="PW-10…" bind:value=search/></label>
                <label>"Site "
                    <select id="filter-site" on:change=move |e| site.set(event_target_value(&e))>
                        <option value="">"all"</option>
                        {sites.into_iter().map(option).collect_view()}
                    </select>
                </label>
                <label>"Status "
                    <select id="filter-status" on:change=move |e| status.set(event_target_value(&e))>
                        <option value="">"all"</option>
                        <option value="beyond">"beyond"</option>
                        <option value="warning">"warning"</option>
                        <option value="below">"below"</option>
                        <option value="no_data">"no data"</option>
                    </select>
                </label>
                <label>"Type "
                    <select id="filter-type" on:change=move |e| pump_type.set(event_target_value(&e))>
                        <option value="">"all"</option>
                        {types.into_iter().map(option).collect_view()}
                    </select>
                </label>
                {session.may(Action::Export).then(|| view! {
                    <a class="button" data-action="export-csv" href="/api/fleet.csv" download="fleet.csv">"Export CSV"</a>
                })}
            </div>
            <div class="table-wrap">
                <table class="fleet">
                    <thead><tr>
                        {header(SortKey::Serial, "Serial")}
                        {header(SortKey::Type, "Type")}
                        {header(SortKey::Site, "Site")}
                        {header(SortKey::LastTest, "Last test")}
                        <th>"Leakage factor (interval)"</th>
                        {header(SortKey::Flow, "Case drain at ref.")}
                        {header(SortKey::Status, "Status")}
                        <th>"Trend"</th>
                        {header(SortKey::Projected, "Limit reached")}
                    </tr></thead>
                    <tbody>{rows}</tbody>
                </table>
            </div>
            {chart}
        }
        .into_any()
    };
    view! {
        <section class="fleet-page">
            <h2>"Fleet"</h2>
            {body}
        </section>
    }
}

/// Each pump's latest case-drain flow at its reference pressure against the limits.
fn fleet_chart(pumps: &[PumpSummary]) -> impl IntoView + use<> {
    let u = units();
    let flow = Quantity::Flow;
    // (status, points, colour) per status.
    type Group = (String, Vec<(f64, f64)>, plotters::style::RGBColor);
    let mut by_status: [Group; 3] = [
        ("below".into(), vec![], colour::GREEN),
        ("warning".into(), vec![], colour::ORANGE),
        ("beyond".into(), vec![], colour::RED),
    ];
    let mut warning = Vec::new();
    let mut limit = Vec::new();
    let mut names = Vec::new();
    for (i, p) in pumps.iter().enumerate() {
        let x = i as f64;
        names.push(p.serial.clone());
        warning.push((x, flow.display(u, p.limits.warning_m3_s)));
        limit.push((x, flow.display(u, p.limits.limit_m3_s)));
        if let Some(f) = p.case_drain_ref_m3_s
            && let Some(group) = by_status.iter_mut().find(|g| g.0 == p.status)
        {
            group.1.push((x, flow.display(u, f)));
        }
    }
    let mut layers = Vec::new();
    let same_limits = pumps.windows(2).all(|w| w[0].limits == w[1].limits);
    if same_limits && let Some(p) = pumps.first() {
        layers.push(Layer::Level {
            label: "warning".into(),
            colour: colour::ORANGE,
            y: flow.display(u, p.limits.warning_m3_s),
        });
        layers.push(Layer::Level {
            label: "service limit".into(),
            colour: colour::RED,
            y: flow.display(u, p.limits.limit_m3_s),
        });
    } else {
        layers.push(Layer::Markers {
            label: "warning".into(),
            colour: colour::ORANGE,
            shape: Shape::Cross,
            points: warning,
        });
        layers.push(Layer::Markers {
            label: "service limit".into(),
            colour: colour::RED,
            shape: Shape::Cross,
            points: limit,
        });
    }
    for (status, points, c) in by_status {
        if !points.is_empty() {
            layers.push(Layer::Markers {
                label: status,
                colour: c,
                shape: Shape::Circle,
                points,
            });
        }
    }
    let reference = pumps
        .first()
        .map(|p| u.pressure(p.limits.reference_pressure_pa))
        .unwrap_or_default();
    let spec = Spec {
        x_desc: "pump".into(),
        y_desc: format!("case drain at {reference} ({})", flow.unit(u)),
        layers,
        x_range: Some((-0.5, pumps.len() as f64 - 0.5)),
        categories: names,
        y_unit: flow.unit(u).into(),
        wide: true,
        ..Spec::default()
    };
    view! { <Plot id="fleet" title="Latest case-drain flow per pump against its limits" spec/> }
}
