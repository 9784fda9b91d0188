//! A pump's status as a colour and a word, and its trend as an arrow.

use leptos::prelude::*;
use pumpwatch_core::fleet::Direction;

pub fn status_word(status: &str) -> &'static str {
    match status {
        "below" => "Below",
        "warning" => "Warning",
        "beyond" => "Beyond",
        _ => "No data",
    }
}

#[component]
pub fn StatusBadge(#[prop(into)] status: String) -> impl IntoView {
    let word = status_word(&status);
    view! { <span class=format!("status status-{status}") data-status=status>{word}</span> }
}

/// ↗ rising, → steady, ↘ falling (by the trend's confidence interval).
pub fn arrow(direction: Direction) -> (&'static str, &'static str) {
    match direction {
        Direction::Rising => ("↗", "rising"),
        Direction::Steady => ("→", "steady"),
        Direction::Falling => ("↘", "falling"),
    }
}
