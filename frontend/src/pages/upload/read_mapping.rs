//! How the upload reads the file: each channel's column by its name in the file and its unit,
//! the time column, the sample rate and the date order. Every change reads the file again.

use leptos::prelude::*;
use pumpwatch_core::log::{Channel, FileColumn};

use crate::read_choice::{self, Pick, ReadChoice};

/// The channels a mapping may name, with their labels.
const MAPPED: [(Channel, &str); 3] = [
    (Channel::Ps, "Pump pressure Ps"),
    (Channel::Pcp, "Control-piston pressure Pcp"),
    (Channel::Phi, "Swash angle φ"),
];

/// What the mapping holds, as picked: per channel a column by its header ("" = as guessed) and a
/// unit ("" = the file's); the read options; the file's columns as last read; and the error
/// shown under the mapping.
#[derive(Clone, Copy)]
pub struct ReadFields {
    mapping: [(RwSignal<String>, RwSignal<String>); 3],
    time_column: RwSignal<String>,
    rate_hz: RwSignal<String>,
    date_order: RwSignal<String>,
    pub columns: RwSignal<Vec<FileColumn>>,
    pub error: RwSignal<Option<String>>,
}

impl ReadFields {
    pub fn new() -> Self {
        Self {
            mapping: std::array::from_fn(|_| {
                (RwSignal::new(String::new()), RwSignal::new(String::new()))
            }),
            time_column: RwSignal::new(String::new()),
            rate_hz: RwSignal::new(String::new()),
            date_order: RwSignal::new(String::new()),
            columns: RwSignal::new(Vec::new()),
            error: RwSignal::new(None),
        }
    }

    /// What was picked, for `block`.
    pub fn choice(&self, block: Option<usize>) -> ReadChoice {
        ReadChoice {
            picks: MAPPED
                .iter()
                .zip(self.mapping)
                .map(|((channel, _), (col, unit))| {
                    (
                        *channel,
                        Pick {
                            column: col.get_untracked(),
                            unit: unit.get_untracked(),
                        },
                    )
                })
                .collect(),
            time_column: self.time_column.get_untracked(),
            rate_hz: self.rate_hz.get_untracked(),
            date_order: self.date_order.get_untracked(),
            block,
        }
    }

    /// The read options as the request sends them (`None`: nothing set), or `None` after
    /// showing why they are wrong under the mapping.
    pub fn checked_options(&self, block: Option<usize>) -> Option<Option<String>> {
        self.choice(block)
            .json()
            .map_err(|e| self.error.set(Some(e)))
            .ok()
    }
}

/// The mapping's fields; `on_change` reads the file again.
#[component]
pub fn ReadMapping(fields: ReadFields, on_change: Callback<()>) -> impl IntoView {
    let ReadFields {
        mapping,
        time_column,
        rate_hz,
        date_order,
        columns,
        error,
    } = fields;
    let inspect = move || on_change.run(());
    view! {
        <p class="hint">"Pick each channel's column by its name in the file, and its unit when the file gives none. Empty: as guessed."</p>
        <div class="grid3">
            {MAPPED.iter().zip(mapping).map(|((c, label), (col, unit))| {
                let channel = *c;
                view! {
                    <label for=format!("map-{}", c.name())>{*label}</label>
                    <select id=format!("map-{}", c.name()) on:change=move |e| {
                        col.set(event_target_value(&e));
                        inspect();
                    }>
                        <option value="" selected=move || col.get().is_empty()>{move || {
                            let guess = columns.with(|cs| read_choice::guessed_column(cs, channel).map(|g| g.header.clone()));
                            guess.map_or("— as guessed (none) —".to_owned(), |g| format!("— as guessed: {g} —"))
                        }}</option>
                        {move || columns.get().into_iter().map(|fc| {
                            let header = fc.header.clone();
                            let sel = { let h = header.clone(); move || col.get() == h };
                            view! { <option value=header selected=sel>{read_choice::column_label(&fc)}</option> }
                        }).collect_view()}
                    </select>
                    <select id=format!("unit-{}", c.name()) on:change=move |e| {
                        unit.set(event_target_value(&e));
                        inspect();
                    }>
                        <option value="" selected=move || unit.get().is_empty()>"the file's unit"</option>
                        {read_choice::units_for(channel).iter().map(|u| {
                            let sel = move || unit.get() == *u;
                            view! { <option value=*u selected=sel>{*u}</option> }
                        }).collect_view()}
                    </select>
                }
            }).collect_view()}
            <label for="time-column">"Time column"</label>
            <select id="time-column" on:change=move |e| { time_column.set(event_target_value(&e)); inspect(); }>
                <option value="" selected=move || time_column.get().is_empty()>"— the column named time —"</option>
                <option value="ignore" selected=move || time_column.get() == "ignore">"none: use the rate"</option>
                {move || columns.get().into_iter().map(|fc| {
                    let header = fc.header.clone();
                    let sel = { let h = header.clone(); move || time_column.get() == h };
                    view! { <option value=header selected=sel>{read_choice::column_label(&fc)}</option> }
                }).collect_view()}
            </select>
            <span></span>
            <label for="rate">"Sample rate"</label>
            <input id="rate" inputmode="decimal" placeholder="the file's" bind:value=rate_hz on:change=move |_| inspect()/>
            <span class="unit">"Hz"</span>
            <label for="date-order">"Date order"</label>
            <select id="date-order" on:change=move |e| { date_order.set(event_target_value(&e)); inspect(); }>
                <option value="" selected=move || date_order.get().is_empty()>"— decided by the dates —"</option>
                <option value="dmy" selected=move || date_order.get() == "dmy">"day/month/year"</option>
                <option value="mdy" selected=move || date_order.get() == "mdy">"month/day/year"</option>
            </select>
            <span></span>
        </div>
        <button type="button" class="secondary" id="preview-again" on:click=move |_| inspect()>"Preview again"</button>
        {move || error.get().map(|e| view! { <p class="error" role="alert">{e}</p> })}
    }
}
