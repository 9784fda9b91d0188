//! The fleet's case-drain flows against the limits: pumps per tenth of each one's own service
//! limit, stacked by status (plain HTML bars: no chart library for a dozen bars).

use leptos::prelude::*;
use pumpwatch_wire::fleet::HistogramBin;

#[component]
pub fn LimitHistogram(bins: Vec<HistogramBin>) -> impl IntoView {
    let counts: Vec<usize> = bins
        .iter()
        .map(|b| b.below + b.warning + b.beyond)
        .collect();
    let most = counts.iter().copied().max().unwrap_or(0).max(1);
    let pct = |n: usize| format!("height: {:.1}%", 100.0 * n as f64 / most as f64);
    let bars = bins
        .iter()
        .zip(&counts)
        .map(|(b, &n)| {
            let range = match b.to {
                Some(to) => format!("{:.0}–{:.0} %", b.from * 100.0, to * 100.0),
                None => format!("≥ {:.0} %", b.from * 100.0),
            };
            let title = format!(
                "{range} of the service limit: {n} pumps ({} below, {} warning, {} beyond)",
                b.below, b.warning, b.beyond
            );
            let class = if b.from == 1.0 { "bar at-limit" } else { "bar" };
            view! {
                <div class=class title=title data-from=b.from.to_string() data-count=n.to_string()>
                    <span class="n">{(n > 0).then(|| n.to_string())}</span>
                    <span class="seg beyond" style=pct(b.beyond)></span>
                    <span class="seg warning" style=pct(b.warning)></span>
                    <span class="seg below" style=pct(b.below)></span>
                </div>
            }
        })
        .collect_view();
    let labels = bins
        .iter()
        .map(|b| {
            let tenth = (b.from * 10.0).round() as i64;
            let text = match b.to {
                None => format!("≥{:.0}", b.from * 100.0),
                Some(_) if tenth % 5 == 0 => format!("{:.0}", b.from * 100.0),
                Some(_) => String::new(),
            };
            view! { <span>{text}</span> }
        })
        .collect_view();
    view! {
        <figure class="histogram" data-chart="histogram">
            <figcaption>"Case-drain flow at the reference pressure, % of each pump's service limit"</figcaption>
            <div class="bars">{bars}</div>
            <div class="bar-labels">{labels}</div>
        </figure>
    }
}
