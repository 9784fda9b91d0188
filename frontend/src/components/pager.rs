//! Previous / next through the pages of a list, with where we are.

use leptos::prelude::*;

#[component]
pub fn Pager(
    /// 1-based.
    page: usize,
    pages: usize,
    /// Rows on all pages.
    total: usize,
    on_page: Callback<usize>,
) -> impl IntoView {
    let go = move |p: usize| move |_| on_page.run(p);
    view! {
        <nav class="pager" data-page=page.to_string() data-pages=pages.to_string() aria-label="pages">
            <button data-action="first-page" disabled={page <= 1} on:click=go(1)>"« First"</button>
            <button data-action="previous-page" disabled={page <= 1} on:click=go(page.saturating_sub(1).max(1))>"‹ Previous"</button>
            <span class="where">{format!("Page {page} of {pages} · {total} pumps")}</span>
            <button data-action="next-page" disabled={page >= pages} on:click=go((page + 1).min(pages))>"Next ›"</button>
            <button data-action="last-page" disabled={page >= pages} on:click=go(pages)>"Last »"</button>
        </nav>
    }
}
