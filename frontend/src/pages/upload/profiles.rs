//! Bench profiles on the upload form: choose a saved one (its read options are used instead of
//! the mapping), or save what was picked as a new one.

use leptos::prelude::*;
use pumpwatch_wire::profiles::{BenchProfile, ProfileBody};

use super::read_mapping::ReadFields;
use crate::{api, components::problem::ProblemView};

/// The saved profiles, refetched after one is saved.
pub type Profiles = LocalResource<Result<Vec<BenchProfile>, api::Problem>>;

/// The profile chosen (its id in `profile_id`, "" = none: the mapping is sent); `on_change`
/// reads the file again.
#[component]
pub fn ProfileChoice(
    profiles: Profiles,
    profile_id: RwSignal<String>,
    on_change: Callback<()>,
) -> impl IntoView {
    view! {
        <div class="profile-choice grid3">
            <label for="profile">"Bench profile"</label>
            <select id="profile" on:change=move |e| {
                profile_id.set(event_target_value(&e));
                on_change.run(());
            }>
                <option value="" selected=move || profile_id.get().is_empty()>"— none: read as mapped below —"</option>
                {move || profiles.get().and_then(|p| p.ok()).unwrap_or_default().into_iter().map(|p| {
                    let id = p.id.to_string();
                    let sel = { let id = id.clone(); move || profile_id.get() == id };
                    view! { <option value=id selected=sel>{format!("{} (version {})", p.profile.name, p.version)}</option> }
                }).collect_view()}
            </select>
            <span class="hint">{move || (!profile_id.get().is_empty()).then_some("the profile's read options are used, not the mapping below")}</span>
        </div>
    }
}

/// Save the mapping and read options (for the block shown) and the oil temperature typed as a
/// new profile, and choose it.
#[component]
pub fn SaveProfile(
    fields: ReadFields,
    block: RwSignal<Option<usize>>,
    oil_c: RwSignal<String>,
    profiles: Profiles,
    profile_id: RwSignal<String>,
) -> impl IntoView {
    let name = RwSignal::new(String::new());
    let save = Action::new_local(|body: &ProfileBody| {
        let body = body.clone();
        async move { api::create_bench_profile(&body).await }
    });
    Effect::new(move || {
        if let Some(Ok(p)) = save.value().get() {
            profiles.refetch();
            profile_id.set(p.id.to_string());
        }
    });
    let submit = move |_| {
        let read_options = match fields.choice(block.get_untracked()).options() {
            Ok(o) => o,
            Err(e) => {
                fields.error.set(Some(e));
                return;
            }
        };
        save.dispatch_local(ProfileBody {
            name: name.get_untracked(),
            site: None,
            pump_type_id: None,
            read_options,
            oil_temperature_c: oil_c.get_untracked().replace(',', ".").trim().parse().ok(),
            speed_rpm: None,
        });
    };
    view! {
        <div class="save-profile grid3">
            <label for="profile-name">"Save as a bench profile"</label>
            <input id="profile-name" placeholder="profile name" bind:value=name/>
            <button type="button" class="secondary" id="save-profile" on:click=submit>"Save profile"</button>
        </div>
        {move || save.value().get().map(|r| match r {
            Ok(p) => view! { <p class="hint" id="profile-saved">{format!("Saved as profile “{}”, version {}", p.profile.name, p.version)}</p> }.into_any(),
            Err(p) => view! { <ProblemView problem=p/> }.into_any(),
        })}
    }
}
