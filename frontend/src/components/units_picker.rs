//! The display-unit choice in the header: pressure, flow, angle.

use leptos::prelude::*;

use crate::{
    session::use_session,
    units::{AngleUnit, FlowUnit, PressureUnit},
};

#[component]
pub fn UnitsPicker() -> impl IntoView {
    let session = use_session();
    let units = session.units;
    let pressure = move |e: leptos::ev::Event| {
        let i: usize = event_target_value(&e).parse().unwrap_or(0);
        let mut u = units.get_untracked();
        u.pressure = PressureUnit::ALL[i.min(2)];
        session.set_units(u);
    };
    let flow = move |e: leptos::ev::Event| {
        let i: usize = event_target_value(&e).parse().unwrap_or(0);
        let mut u = units.get_untracked();
        u.flow = FlowUnit::ALL[i.min(1)];
        session.set_units(u);
    };
    let angle = move |e: leptos::ev::Event| {
        let i: usize = event_target_value(&e).parse().unwrap_or(0);
        let mut u = units.get_untracked();
        u.angle = AngleUnit::ALL[i.min(1)];
        session.set_units(u);
    };
    view! {
        <span class="units" title="Display units">
            <select id="unit-pressure" aria-label="Pressure unit" on:change=pressure>
                {PressureUnit::ALL.iter().enumerate().map(|(i, u)| view! {
                    <option value=i.to_string() selected=move || units.get().pressure == *u>{u.symbol()}</option>
                }).collect_view()}
            </select>
            <select id="unit-flow" aria-label="Flow unit" on:change=flow>
                {FlowUnit::ALL.iter().enumerate().map(|(i, u)| view! {
                    <option value=i.to_string() selected=move || units.get().flow == *u>{u.symbol()}</option>
                }).collect_view()}
            </select>
            <select id="unit-angle" aria-label="Angle unit" on:change=angle>
                {AngleUnit::ALL.iter().enumerate().map(|(i, u)| view! {
                    <option value=i.to_string() selected=move || units.get().angle == *u>{u.symbol()}</option>
                }).collect_view()}
            </select>
        </span>
    }
}
