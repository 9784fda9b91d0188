//! The fleet's sites as tiles, each with its pumps' counts by status; a tile filters the table.

use leptos::prelude::*;
use pumpwatch_wire::fleet::GroupSummary;

#[component]
pub fn SiteTiles(
    sites: Vec<GroupSummary>,
    /// The site the table shows ("" = all).
    #[prop(into)]
    selected: Signal<String>,
    /// Called with the tile's site, or "" when the selected tile is chosen again.
    on_pick: Callback<String>,
) -> impl IntoView {
    let tiles = sites
        .into_iter()
        .map(|g| {
            let name = g.name.clone();
            let c = g.counts;
            let pressed = {
                let name = name.clone();
                move || selected.with(|s| *s == name)
            };
            let pick = {
                let name = name.clone();
                move |_| {
                    let again = selected.with_untracked(|s| *s == name);
                    on_pick.run(if again { String::new() } else { name.clone() });
                }
            };
            let part = |n: usize, class: &'static str, word: &'static str| {
                (n > 0).then(|| view! { <span class=class>{format!("{n} {word}")}</span> })
            };
            view! {
                <li>
                    <button class="site-tile" data-site=name.clone() aria-pressed=move || pressed().to_string() on:click=pick>
                        <span class="site-name">{name.clone()}</span>
                        <span class="site-total">{format!("{} pumps", c.total)}</span>
                        <span class="site-counts">
                            {part(c.beyond, "status-beyond", "beyond")}
                            {part(c.warning, "status-warning", "warning")}
                            {part(c.below, "status-below", "below")}
                            {part(c.no_data, "muted", "no data")}
                        </span>
                    </button>
                </li>
            }
        })
        .collect_view();
    view! { <ul class="site-tiles" data-site-tiles="">{tiles}</ul> }
}
