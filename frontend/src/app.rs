//! The app shell: header and the one page there is so far.

use leptos::prelude::*;

use crate::pages::simulate::SimulatePage;

#[component]
pub fn App() -> impl IntoView {
    view! {
        <header class="masthead">
            <h1>"PumpWatch"</h1>
            <p class="tagline">"Leakage monitoring for load-sensing axial piston pumps"</p>
        </header>
        <main>
            <SimulatePage/>
        </main>
    }
}
