//! An API error as a person reads it: title, field, detail, and where in a file.

use leptos::prelude::*;
use pumpwatch_wire::Problem;

#[component]
pub fn ProblemView(problem: Problem) -> impl IntoView {
    view! {
        <div class="error" role="alert" data-problem=problem.status.to_string()>
            {problem.to_string()}
        </div>
    }
}
