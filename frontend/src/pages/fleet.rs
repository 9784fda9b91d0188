//! The fleet of any size at a glance: it opens on the summaries (sites as tiles with their
//! status counts, the flows against the limits, the next pumps to reach their limit), over a
//! table paged, filtered, searched and sorted by the server, the view in the address (so it can
//! be shared and survives a reload); each pump's flow charted when the filters leave few enough
//! pumps to read; exported for managers. At 768 px the table's rows become cards.

use leptos::prelude::*;
use leptos_router::{
    NavigateOptions,
    components::A,
    hooks::{use_navigate, use_query_map},
};
use pumpwatch_wire::{
    auth::Permission,
    fleet::{Fleet, FleetSummary, PumpSummary},
};

use crate::{
    api, chart,
    components::{
        limit_histogram::LimitHistogram,
        next_to_limit::NextToLimit,
        pager::Pager,
        plot::{Layer, Plot, Shape, Spec, colour},
        problem::ProblemView,
        site_tiles::SiteTiles,
        status::{StatusBadge, arrow},
    },
    fleet_view::{FleetView, PER_PAGE},
    session::{units, use_session},
    units::Quantity,
};

/// The most pumps charted one dot each (more cannot be read): the table's page.
const CHART_MAX: usize = PER_PAGE;

#[component]
pub fn FleetPage() -> impl IntoView {
    let query = use_query_map();
    let navigate = use_navigate();
    let view = Memo::new(move |_| query.with(|q| FleetView::from_query(|k| q.get(k))));
    let summary = LocalResource::new(api::fleet_summary);
    // The page of pumps, with the address of the view it answers.
    let page = LocalResource::new(move || {
        let v = view.get();
        async move { (v.href(), api::fleet_page(&v).await) }
    });
    // A new view: a new history entry, except while typing a search.
    let navigate = StoredValue::new_local(navigate);
    let go = Callback::new(move |(v, replace): (FleetView, bool)| {
        navigate.with_value(|navigate| {
            navigate(
                &v.href(),
                NavigateOptions {
                    replace,
                    scroll: false,
                    ..Default::default()
                },
            )
        })
    });
    let set = move |change: fn(&mut FleetView, String)| {
        move |value: String| {
            let mut v = view.get_untracked();
            change(&mut v, value);
            v.page = 1;
            go.run((v, false));
        }
    };
    let on_site = Callback::new(set(|v, s| v.site = s));
    let on_status = Callback::new(set(|v, s| v.status = s));
    let on_type = Callback::new(set(|v, s| v.pump_type_id = s.parse().ok()));
    let search = RwSignal::new(view.get_untracked().q);
    // Back and forward change the address: the search box follows.
    Effect::new(move || {
        let q = view.get().q;
        if search.get_untracked() != q {
            search.set(q);
        }
    });
    let on_search = Callback::new(move |text: String| {
        search.set(text.clone());
        let mut v = view.get_untracked();
        v.q = text;
        v.page = 1;
        go.run((v, true));
    });
    view! {
        <section class="fleet-page">
            <h2>"Fleet"</h2>
            <FleetSummarySection summary view on_site/>
            <FleetFilters summary view search on_search on_site on_status on_type/>
            <FleetTable page view go/>
        </section>
    }
}

/// The summaries of the fleet: counts, the site tiles (picking one filters by it), the flows
/// against the limits, the next pumps to reach theirs.
#[component]
fn FleetSummarySection(
    summary: LocalResource<Result<FleetSummary, api::Problem>>,
    view: Memo<FleetView>,
    on_site: Callback<String>,
) -> impl IntoView {
    move || {
        let s = match summary.get() {
            None => {
                return view! { <p class="hint loading">"Loading the fleet's summary…"</p> }
                    .into_any();
            }
            Some(Err(p)) => return view! { <ProblemView problem=p/> }.into_any(),
            Some(Ok(s)) => s,
        };
        if s.all.counts.total == 0 {
            return view! {
                <p class="hint">"No pumps yet. Register one when you upload its first test."</p>
            }
            .into_any();
        }
        let c = s.all.counts.clone();
        let site = Signal::derive(move || view.get().site);
        view! {
            <section class="fleet-summary" data-summary=s.snapshot.clone().unwrap_or_default()>
                <p class="counts" data-counts="">
                    {format!("{} pumps", c.total)} " · "
                    <span class="status-beyond">{format!("{} beyond the limit", c.beyond)}</span> " · "
                    <span class="status-warning">{format!("{} warning", c.warning)}</span> " · "
                    <span class="status-below">{format!("{} below", c.below)}</span> " · "
                    {format!("{} without data", c.no_data)}
                </p>
                <SiteTiles sites=s.by_site.clone() selected=site on_pick=on_site/>
                <div class="summary-row">
                    <LimitHistogram bins=s.all.histogram.clone()/>
                    <NextToLimit pumps=s.next_to_limit.clone() total=s.next_to_limit_total horizon_days={s.horizon_s / 86_400.0}/>
                </div>
            </section>
        }
        .into_any()
    }
}

/// The serial search and the site, status and type filters; the CSV export for those who may.
#[component]
fn FleetFilters(
    summary: LocalResource<Result<FleetSummary, api::Problem>>,
    view: Memo<FleetView>,
    search: RwSignal<String>,
    on_search: Callback<String>,
    on_site: Callback<String>,
    on_status: Callback<String>,
    on_type: Callback<String>,
) -> impl IntoView {
    let session = use_session();
    let option = move |value: String, text: String, current: fn(&FleetView) -> String| {
        let v = value.clone();
        view! { <option value=value prop:selected=move || current(&view.get()) == v>{text}</option> }
    };
    let site_options = move || {
        summary.get().and_then(Result::ok).map(|s| {
            s.by_site
                .into_iter()
                .map(|g| option(g.name.clone(), g.name, |v| v.site.clone()))
                .collect_view()
        })
    };
    let type_options = move || {
        summary.get().and_then(Result::ok).map(|s| {
            s.by_type
                .into_iter()
                .filter_map(|g| Some((g.pump_type_id?, g.name)))
                .map(|(id, name)| {
                    option(id.to_string(), name, |v| {
                        v.pump_type_id.map(|t| t.to_string()).unwrap_or_default()
                    })
                })
                .collect_view()
        })
    };
    let status_option = move |value: &'static str, text: &'static str| {
        option(value.into(), text.into(), |v| v.status.clone())
    };
    view! {
        <div class="filters">
            <label>"Serial " <input id="search" type="search" placeholder="PW-10…" prop:value=search on:input=move |e| on_search.run(event_target_value(&e))/></label>
            <label>"Site "
                <select id="filter-site" on:change=move |e| on_site.run(event_target_value(&e))>
                    <option value="" prop:selected=move || view.get().site.is_empty()>"all"</option>
                    {site_options}
                </select>
            </label>
            <label>"Status "
                <select id="filter-status" on:change=move |e| on_status.run(event_target_value(&e))>
                    {status_option("", "all")}
                    {status_option("beyond", "beyond")}
                    {status_option("warning", "warning")}
                    {status_option("below", "below")}
                    {status_option("no_data", "no data")}
                </select>
            </label>
            <label>"Type "
                <select id="filter-type" on:change=move |e| on_type.run(event_target_value(&e))>
                    <option value="" prop:selected=move || view.get().pump_type_id.is_none()>"all"</option>
                    {type_options}
                </select>
            </label>
            {session.may(Permission::Export).then(|| view! {
                <a class="button" data-action="export-csv" href=move || view.get().csv_path() download="fleet.csv">"Export CSV"</a>
            })}
        </div>
    }
}

/// The page of pumps the view selects, sortable by its headers and paged; each pump's flow
/// charted when few enough are left to read.
#[component]
fn FleetTable(
    page: LocalResource<(String, Result<Fleet, api::Problem>)>,
    view: Memo<FleetView>,
    go: Callback<(FleetView, bool)>,
) -> impl IntoView {
    let header = move |key: &'static str, text: &'static str| {
        view! {
            <th aria-sort=move || {
                let v = view.get();
                match (v.sort == key, v.descending) {
                    (true, false) => "ascending",
                    (true, true) => "descending",
                    _ => "none",
                }
            }>
                <button class="sort" data-sort=key on:click=move |_| go.run((view.get_untracked().sorted_by(key), false))>{text}</button>
            </th>
        }
    };
    let head = move || {
        view! {
            <thead><tr>
                {header("serial", "Serial")}
                {header("type", "Type")}
                {header("site", "Site")}
                {header("last_test", "Last test")}
                <th>"Leakage factor (interval)"</th>
                {header("leakage", "Case drain at ref.")}
                {header("status", "Status")}
                <th>"Trend"</th>
                {header("projected", "Limit reached")}
            </tr></thead>
        }
    };

    move || {
        let (href, fleet) = match page.get() {
            None => return view! { <p class="hint loading">"Loading the fleet…"</p> }.into_any(),
            Some((_, Err(p))) => return view! { <ProblemView problem=p/> }.into_any(),
            Some((href, Ok(f))) => (href, f),
        };
        let v = view.get_untracked();
        let pages = FleetView::pages(fleet.total);
        let on_page = Callback::new(move |p: usize| {
            let mut v = view.get_untracked();
            v.page = p;
            go.run((v, false));
        });
        let chart = if fleet.total == 0 {
            None
        } else if fleet.total <= CHART_MAX && fleet.pumps.len() == fleet.total {
            Some(fleet_chart(&fleet.pumps).into_any())
        } else {
            Some(
                view! {
                    <p class="hint" data-chart-hidden="">
                        {format!(
                            "Each pump's flow is charted when the filters leave at most {CHART_MAX} pumps (these leave {}).",
                            fleet.total
                        )}
                    </p>
                }
                .into_any(),
            )
        };
        view! {
            <div class="fleet-list" data-fleet-view=href data-total=fleet.total.to_string()>
                <div class="table-wrap">
                    <table class="fleet">
                        {head()}
                        <tbody>{rows(fleet.pumps)}</tbody>
                    </table>
                </div>
                {(pages > 1 || v.page > 1).then(|| view! { <Pager page=v.page pages total=fleet.total on_page/> })}
                {chart}
            </div>
        }
        .into_any()
    }
}

/// The table's rows (each cell labelled, for the card view).
fn rows(pumps: Vec<PumpSummary>) -> AnyView {
    if pumps.is_empty() {
        return view! { <tr><td colspan="9" class="hint">"No pump matches."</td></tr> }.into_any();
    }
    let u = units();
    pumps
        .into_iter()
        .map(|p| {
            let estimate = match (p.leakage_factor, p.leakage_lower, p.leakage_upper) {
                (Some(v), Some(lo), Some(hi)) => format!("{v:.3} ({lo:.2}–{hi:.2})"),
                _ => "–".into(),
            };
            let flow = p.case_drain_ref_m3_s.map_or("–".into(), |f| u.flow(f));
            let at = u.pressure(p.limits.reference_pressure_pa);
            let (arrow_text, arrow_word) = p.trend.map(|t| arrow(t.direction)).unwrap_or(("", "no trend"));
            let projected = p.projected_limit_at.as_deref().map(chart::date_of);
            let serial = p.serial.clone();
            view! {
                <tr data-serial=p.serial data-pump-id=p.id.to_string()>
                    <td data-label="Serial"><A href=format!("/pumps/{}", p.id)>{serial}</A></td>
                    <td data-label="Type">{p.pump_type.clone()}</td>
                    <td data-label="Site">{p.site.clone()}</td>
                    <td data-label="Last test">{p.latest_tested_at.as_deref().map(chart::date_of).unwrap_or_else(|| "–".into())}</td>
                    <td data-label="Leakage factor" class="num">{estimate}</td>
                    <td data-label="Case drain" class="num" title=format!("at {at}")>{flow}</td>
                    <td data-label="Status"><StatusBadge status=p.status.clone()/></td>
                    <td data-label="Trend" class="trend" title=arrow_word aria-label=arrow_word>{arrow_text} " " <span class="trend-word">{arrow_word}</span></td>
                    <td data-label="Limit reached">{projected.unwrap_or_else(|| "–".into())}</td>
                </tr>
            }
        })
        .collect_view()
        .into_any()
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
