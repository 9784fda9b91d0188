//! The four model factors and the Simulate button.

use leptos::{ev::SubmitEvent, prelude::*};

use pumpwatch_core::params::Factors;

use crate::input::parse_factor;

/// (input id, label, what it scales)
const FIELDS: [(&str, &str, &str); 4] = [
    (
        "r_slope",
        "Leakage factor Y_rslope",
        "pump leakage conductance R_slope",
    ),
    ("beta_ps", "β_ps factor", "bulk modulus, pump volume"),
    ("beta_l", "β_l factor", "bulk modulus, load volume"),
    ("beta_cp", "β_cp factor", "bulk modulus, control piston"),
];

#[component]
pub fn FactorsForm(
    /// Called with the parsed factors when the form is submitted.
    on_submit: Callback<Factors>,
    /// A run is in flight: the button is disabled.
    pending: Signal<bool>,
) -> impl IntoView {
    let texts: [RwSignal<String>; 4] = std::array::from_fn(|_| RwSignal::new("1.0".to_owned()));
    let error = RwSignal::new(None::<String>);

    let submit = move |ev: SubmitEvent| {
        ev.prevent_default();
        let mut values = [0.0; 4];
        for (i, (_, label, _)) in FIELDS.iter().enumerate() {
            match parse_factor(&texts[i].get_untracked()) {
                Ok(v) => values[i] = v,
                Err(e) => {
                    error.set(Some(format!("{label}: {e}")));
                    return;
                }
            }
        }
        error.set(None);
        let [r_slope, beta_ps, beta_l, beta_cp] = values;
        on_submit.run(Factors {
            r_slope,
            beta_ps,
            beta_l,
            beta_cp,
        });
    };

    let rows = FIELDS
        .iter()
        .zip(texts)
        .map(|(&(id, label, help), text)| {
            view! {
                <label for=id>{label}</label>
                <input id=id name=id type="number" min="0.1" max="10" step="0.05" required
                    bind:value=text/>
                <span class="unit">"× nominal"</span>
                <span class="help">{help}</span>
            }
        })
        .collect_view();

    view! {
        <form class="factors" on:submit=submit>
            <div class="grid">{rows}</div>
            <button type="submit" id="simulate" disabled=move || pending.get()>
                {move || if pending.get() { "Simulating…" } else { "Simulate" }}
            </button>
            {move || error.get().map(|e| view! { <p class="error" role="alert">{e}</p> })}
        </form>
    }
}
