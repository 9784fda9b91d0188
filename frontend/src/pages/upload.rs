//! Upload a step-test log: choose (or register) the pump, drop the file, see what was read —
//! channels, units, rate, duration, the steps and why any was rejected — with a preview before
//! anything is stored; correct the channel mapping if the guess was wrong; upload with
//! progress, and land on the test page while the assessment runs. A file of several blocks of
//! rows lists them: preview one, then upload it alone or every block, one test each. The
//! mapping picks the file's columns by name from a list (with the unit written for each and
//! what its name says), the read options (time column, rate, date order) are fields, and what
//! was picked can be saved as a bench profile, or a saved profile chosen instead; every change
//! reads the file again, and the preview says which line was taken for the header and why.

use leptos::{ev::SubmitEvent, prelude::*};
use leptos_router::hooks::{use_navigate, use_query_map};
use pumpwatch_core::log::{Channel, FileColumn, LogBlock};
use pumpwatch_wire::{
    auth::Action,
    fleet::Fleet,
    profiles::{BenchProfile, ProfileBody},
    pumps::{Pump, PumpBody, PumpType},
    tests::{Inspection, Uploaded},
};

use crate::{
    api, chart,
    components::{
        block_choice::BlockChoice,
        block_uploads::{BlockRun, BlockUploads, RunState},
        plot::{Layer, Plot, Spec, colour},
        problem::ProblemView,
    },
    read_choice::{self, Pick, ReadChoice},
    session::{units, use_session},
    units::Quantity,
};

/// The channels a mapping may name, with their labels.
const MAPPED: [(Channel, &str); 3] = [
    (Channel::Ps, "Pump pressure Ps"),
    (Channel::Pcp, "Control-piston pressure Pcp"),
    (Channel::Phi, "Swash angle φ"),
];

#[component]
pub fn UploadPage() -> impl IntoView {
    let session = use_session();
    let query = use_query_map();
    let navigate = use_navigate();
    let fleet = LocalResource::new(|| api::get::<Fleet>("/api/fleet"));
    let pump_id = RwSignal::new(query.get_untracked().get("pump").unwrap_or_default());
    let file = RwSignal::new_local(None::<web_sys::File>);
    let inspection = RwSignal::new(None::<Result<Inspection, api::Problem>>);
    let inspecting = RwSignal::new(false);
    // The mapping: a column by its header ("" = as guessed) and a unit ("" = the file's) per
    // channel; the read options; the columns of the file as last read.
    let mapping: [(RwSignal<String>, RwSignal<String>); 3] =
        std::array::from_fn(|_| (RwSignal::new(String::new()), RwSignal::new(String::new())));
    let time_column = RwSignal::new(String::new());
    let rate_hz = RwSignal::new(String::new());
    let date_order = RwSignal::new(String::new());
    let columns = RwSignal::new(Vec::<FileColumn>::new());
    let mapping_error = RwSignal::new(None::<String>);
    // Bench profiles: the one chosen (its id, "" = none: the mapping above is sent), and saving
    // what was picked as a new one.
    let profiles = LocalResource::new(|| api::get::<Vec<BenchProfile>>("/api/bench-profiles"));
    let profile_id = RwSignal::new(String::new());
    let profile_name = RwSignal::new(String::new());
    let profile_saved = RwSignal::new(None::<Result<BenchProfile, api::Problem>>);
    let tested_at = RwSignal::new(String::new());
    let operator = RwSignal::new(String::new());
    let oil_c = RwSignal::new(String::new());
    let progress = RwSignal::new(None::<f64>);
    let upload_problem = RwSignal::new(None::<api::Problem>);
    // A file of several blocks: the blocks the inspection listed (empty for a file of one), the
    // block previewed (and uploaded alone), whether to upload every block, and that upload.
    let blocks = RwSignal::new(Vec::<LogBlock>::new());
    let block = RwSignal::new(None::<usize>);
    let every = RwSignal::new(false);
    let runs = RwSignal::new(Vec::<BlockRun>::new());
    let busy = RwSignal::new(false);
    // Only the newest inspection's answer is shown (a quick second choice overtakes the first).
    let inspection_seq = StoredValue::new(0_u64);

    let serial_of = move |id: &str| -> Option<String> {
        let id: i64 = id.parse().ok()?;
        fleet.get().and_then(|f| f.ok()).and_then(|f| {
            f.pumps
                .iter()
                .find(|p| p.id == id)
                .map(|p| p.serial.clone())
        })
    };

    // What was picked, for a block.
    let choice = move |block: Option<usize>| ReadChoice {
        picks: MAPPED
            .iter()
            .zip(mapping)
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
        time_column: time_column.get_untracked(),
        rate_hz: rate_hz.get_untracked(),
        date_order: date_order.get_untracked(),
        block,
    };
    // The read options from the mapping fields and the block; None when nothing was set.
    let read_options = move |block: Option<usize>| choice(block).json();
    // The mapping and block as read options, or the error shown under the mapping (and `None`).
    let checked_options = move |block: Option<usize>| {
        read_options(block)
            .map_err(|e| mapping_error.set(Some(e)))
            .ok()
    };

    let inspect = move || {
        let Some(f) = file.get_untracked() else {
            return;
        };
        let Some(options) = checked_options(block.get_untracked()) else {
            return;
        };
        mapping_error.set(None);
        let serial = serial_of(&pump_id.get_untracked());
        inspecting.set(true);
        inspection_seq.update_value(|n| *n += 1);
        let seq = inspection_seq.get_value();
        leptos::task::spawn_local(async move {
            let result = async {
                let form =
                    web_sys::FormData::new().map_err(|_| api::Problem::transport("no FormData"))?;
                form.append_with_blob_and_filename("file", &f, &f.name())
                    .map_err(|_| api::Problem::transport("could not attach the file"))?;
                if let Some(s) = serial {
                    let _ = form.append_with_str("serial", &s);
                }
                append_read(
                    &form,
                    &profile_id.get_untracked(),
                    options,
                    block.get_untracked(),
                );
                let _ = form.append_with_str("points", "1200");
                api::post_form::<Inspection>("/api/logs/inspect", form).await
            }
            .await;
            if inspection_seq.get_value() != seq {
                return;
            }
            if let Ok(i) = &result {
                columns.set(i.log.columns.clone());
                // A file of one block lists none; a mapping problem keeps the list it had.
                if blocks.with_untracked(|b| *b != i.log.blocks) {
                    blocks.set(i.log.blocks.clone());
                }
                block.set(i.log.block.filter(|_| !i.log.blocks.is_empty()));
                if i.log.blocks.is_empty() {
                    every.set(false);
                }
            } else if let Err(p) = &result
                && !p.columns.is_empty()
            {
                // A header that names no channel needed: its columns, to pick from.
                columns.set(p.columns.clone());
            }
            inspection.set(Some(result));
            inspecting.set(false);
        });
    };
    let pick_block = Callback::new(move |k: usize| {
        block.set(Some(k));
        upload_problem.set(None);
        inspect();
    });

    let choose = move |files: Option<web_sys::FileList>| {
        if let Some(f) = files.and_then(|l| l.get(0)) {
            file.set(Some(f));
            inspection.set(None);
            upload_problem.set(None);
            blocks.set(Vec::new());
            block.set(None);
            every.set(false);
            runs.set(Vec::new());
            inspect();
        }
    };
    let on_file = move |e: leptos::ev::Event| {
        let input: web_sys::HtmlInputElement = event_target(&e);
        choose(input.files());
    };
    let dragging = RwSignal::new(false);
    let on_drop = move |e: leptos::ev::DragEvent| {
        e.prevent_default();
        dragging.set(false);
        choose(e.data_transfer().and_then(|d| d.files()));
    };

    // The upload's form for one block (`None`: a file of one), or `None` after showing why not.
    let upload_form = move |f: &web_sys::File, block: Option<usize>| -> Option<web_sys::FormData> {
        let id = pump_id.get_untracked();
        if id.is_empty() {
            upload_problem.set(Some(api::Problem {
                title: "Choose the pump first".into(),
                field: Some("pump".into()),
                ..api::Problem::default()
            }));
            return None;
        }
        let options = checked_options(block)?;
        let Ok(form) = web_sys::FormData::new() else {
            upload_problem.set(Some(api::Problem::transport("no FormData in this browser")));
            return None;
        };
        let _ = form.append_with_blob_and_filename("file", f, &f.name());
        let _ = form.append_with_str("pump_id", &id);
        for (name, value) in [
            ("tested_at", tested_at.get_untracked()),
            ("operator", operator.get_untracked()),
            ("oil_temperature_c", oil_c.get_untracked().replace(',', ".")),
        ] {
            if !value.trim().is_empty() {
                let _ = form.append_with_str(name, value.trim());
            }
        }
        append_read(&form, &profile_id.get_untracked(), options, block);
        Some(form)
    };

    // Save what was picked (the mapping and read options, the block shown) as a bench profile.
    let save_profile = move |_| {
        let options = match choice(block.get_untracked()).options() {
            Ok(o) => o,
            Err(e) => {
                mapping_error.set(Some(e));
                return;
            }
        };
        let oil = oil_c.get_untracked().replace(',', ".").trim().parse().ok();
        let body = ProfileBody {
            name: profile_name.get_untracked(),
            site: None,
            pump_type_id: None,
            read_options: options,
            oil_temperature_c: oil,
            speed_rpm: None,
        };
        leptos::task::spawn_local(async move {
            let answer = api::post::<_, BenchProfile>("/api/bench-profiles", &body).await;
            if let Ok(p) = &answer {
                profiles.refetch();
                profile_id.set(p.id.to_string());
            }
            profile_saved.set(Some(answer));
        });
    };

    // Every block, one after another: each a normal upload with its block; a failure is shown
    // in its row and the next block is still sent.
    let upload_every = move |f: web_sys::File, n: usize| {
        // Check the pump and the mapping once, before anything is sent.
        if upload_form(&f, Some(1)).is_none() {
            return;
        }
        upload_problem.set(None);
        runs.set(
            (1..=n)
                .map(|k| BlockRun {
                    block: k,
                    state: RunState::Waiting,
                })
                .collect(),
        );
        busy.set(true);
        let set = move |k: usize, state: RunState| {
            runs.update(|rs| {
                if let Some(r) = rs.iter_mut().find(|r| r.block == k) {
                    r.state = state;
                }
            })
        };
        leptos::task::spawn_local(async move {
            for k in 1..=n {
                let Some(form) = upload_form(&f, Some(k)) else {
                    set(
                        k,
                        RunState::Failed(api::Problem {
                            title: "The form changed during the upload".into(),
                            ..api::Problem::default()
                        }),
                    );
                    continue;
                };
                set(k, RunState::Sending(0.0));
                let answer = api::upload_with_progress::<Uploaded>("/api/tests", form, move |p| {
                    set(k, RunState::Sending(p))
                })
                .await;
                set(
                    k,
                    match answer {
                        Ok(up) => RunState::Stored(Box::new(up)),
                        Err(p) => RunState::Failed(p),
                    },
                );
            }
            busy.set(false);
        });
    };

    let submit = {
        let navigate = navigate.clone();
        move |ev: SubmitEvent| {
            ev.prevent_default();
            let Some(f) = file.get_untracked() else {
                return;
            };
            let n = blocks.with_untracked(Vec::len);
            if n > 0 && every.get_untracked() {
                upload_every(f, n);
                return;
            }
            runs.set(Vec::new());
            let Some(form) = upload_form(&f, block.get_untracked().filter(|_| n > 0)) else {
                return;
            };
            progress.set(Some(0.0));
            busy.set(true);
            upload_problem.set(None);
            let navigate = navigate.clone();
            leptos::task::spawn_local(async move {
                match api::upload_with_progress::<Uploaded>("/api/tests", form, move |p| {
                    progress.set(Some(p))
                })
                .await
                {
                    Ok(up) => {
                        let to = match up.job_id {
                            Some(job) => format!("/tests/{}?job={job}", up.test.id),
                            None => format!("/tests/{}", up.test.id),
                        };
                        navigate(&to, Default::default());
                    }
                    Err(p) => {
                        progress.set(None);
                        busy.set(false);
                        upload_problem.set(Some(p));
                    }
                }
            });
        }
    };

    let pump_choice = move || match fleet.get() {
        None => view! { <p class="hint loading">"Loading pumps…"</p> }.into_any(),
        Some(Err(p)) => view! { <ProblemView problem=p/> }.into_any(),
        Some(Ok(f)) => {
            let selected = pump_id.get_untracked();
            view! {
                <label for="pump">"Pump"</label>
                <select id="pump" required on:change=move |e| {
                    pump_id.set(event_target_value(&e));
                    if file.get_untracked().is_some() { inspect(); }
                }>
                    <option value="" selected=selected.is_empty()>"— choose the pump —"</option>
                    {f.pumps.into_iter().map(|p| {
                        let id = p.id.to_string();
                        let sel = id == selected;
                        view! { <option value=id selected=sel>{format!("{} — {}", p.serial, p.site)}</option> }
                    }).collect_view()}
                </select>
            }
            .into_any()
        }
    };

    view! {
        <section class="upload-page">
            <h2>"Upload a step test"</h2>
            <form class="card stack" on:submit=submit>
                {pump_choice}
                {session.may(Action::CreatePumps).then(|| view! {
                    <NewPump on_created=Callback::new(move |p: Pump| {
                        fleet.refetch();
                        pump_id.set(p.summary.id.to_string());
                    })/>
                })}
                <div
                    class="drop"
                    class:dragging=move || dragging.get()
                    on:dragover=move |e: leptos::ev::DragEvent| { e.prevent_default(); dragging.set(true); }
                    on:dragleave=move |_| dragging.set(false)
                    on:drop=on_drop
                >
                    <label for="log-file">"Drop the log here, or choose it: "</label>
                    <input id="log-file" type="file" accept=".csv,.txt,.tsv,.lvm,.dat,.asc" on:change=on_file/>
                    {move || file.get().map(|f| view! { <p class="hint">{format!("{} ({} kB)", f.name(), (f.size() / 1024.0).round())}</p> })}
                </div>
                {move || inspecting.get().then(|| view! { <p class="hint loading">"Reading the log…"</p> })}
                {move || {
                    let list = blocks.get();
                    (!list.is_empty()).then(|| view! { <BlockChoice blocks=list block every on_pick=pick_block/> })
                }}
                {move || inspection.get().map(|r| match r {
                    Err(p) => view! { <ProblemView problem=p/> }.into_any(),
                    Ok(i) => view! { <Preview inspection=i/> }.into_any(),
                })}
                <div class="profile-choice grid3">
                    <label for="profile">"Bench profile"</label>
                    <select id="profile" on:change=move |e| {
                        profile_id.set(event_target_value(&e));
                        if file.get_untracked().is_some() { inspect(); }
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
                <details class="mapping" open=move || matches!(inspection.get(), Some(Err(_))) || !columns.with(Vec::is_empty)>
                    <summary>"Channel mapping and read options"</summary>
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
                    {move || mapping_error.get().map(|e| view! { <p class="error" role="alert">{e}</p> })}
                    {session.may(Action::Engineering).then(|| view! {
                        <div class="save-profile grid3">
                            <label for="profile-name">"Save as a bench profile"</label>
                            <input id="profile-name" placeholder="profile name" bind:value=profile_name/>
                            <button type="button" class="secondary" id="save-profile" on:click=save_profile>"Save profile"</button>
                        </div>
                        {move || profile_saved.get().map(|r| match r {
                            Ok(p) => view! { <p class="hint" id="profile-saved">{format!("Saved as profile “{}”, version {}", p.profile.name, p.version)}</p> }.into_any(),
                            Err(p) => view! { <ProblemView problem=p/> }.into_any(),
                        })}
                    })}
                </details>
                <div class="grid3">
                    <label for="tested-at">"Tested on"</label>
                    <input id="tested-at" type="date" bind:value=tested_at/>
                    <span class="hint">"default: now"</span>
                    <label for="operator">"Operator"</label>
                    <input id="operator" bind:value=operator/>
                    <span></span>
                    <label for="oil">"Oil temperature"</label>
                    <input id="oil" inputmode="decimal" bind:value=oil_c/>
                    <span class="unit">"°C"</span>
                </div>
                <button id="upload" type="submit"
                    disabled=move || file.get().is_none() || busy.get()
                        || !matches!(inspection.get(), Some(Ok(_)))>
                    {move || {
                        let n = blocks.with(Vec::len);
                        match (n, every.get(), block.get()) {
                            (0, _, _) => "Upload".to_owned(),
                            (n, true, _) => format!("Upload {n} tests, one per block"),
                            (_, false, Some(k)) => format!("Upload block {k}"),
                            (_, false, None) => "Upload".to_owned(),
                        }
                    }}
                </button>
                {move || progress.get().map(|p| view! {
                    <progress id="upload-progress" max="1" value=p.to_string()></progress>
                    <span class="hint">{format!(" {:.0} % sent", p * 100.0)}</span>
                })}
                {move || upload_problem.get().map(|p| view! { <ProblemView problem=p/> })}
                {move || runs.with(|r| !r.is_empty()).then(|| view! { <BlockUploads runs/> })}
            </form>
        </section>
    }
}

/// What the reader made of the file.
#[component]
fn Preview(inspection: Inspection) -> impl IntoView {
    let Inspection {
        log,
        analysis,
        steps_found,
        steps_usable,
        preview,
    } = inspection;
    let format = match log.format {
        pumpwatch_core::log::LogFormat::Delimited => "",
        pumpwatch_core::log::LogFormat::LabviewLvm => " (a LabVIEW measurement file)",
        pumpwatch_core::log::LogFormat::CatmanAscii => " (an HBM catman ASCII export)",
    };
    let of_blocks = match log.block {
        Some(k) if !log.blocks.is_empty() => format!("Block {k} of {} of ", log.blocks.len()),
        _ => String::new(),
    };
    let summary = format!(
        "{of_blocks}{}{format}: {} samples at {:.0} Hz, {:.2} s; {} steps found, {} usable",
        log.file_name, log.samples, log.sample_rate_hz, log.duration_s, steps_found, steps_usable
    );
    let shown_block = log.block.map(|k| k.to_string());
    let channels = log
        .channels
        .iter()
        .map(|c| {
            view! {
                <tr><td>{c.channel.name()}</td><td class="num">{c.column}</td><td>{c.header.clone()}</td>
                <td>{c.unit_read.clone()}</td><td>{c.si_unit.clone()}</td></tr>
            }
        })
        .collect_view();
    let warnings = log
        .warnings
        .iter()
        .map(|w| view! { <li>{w.clone()}</li> })
        .collect_view();
    let steps = analysis.steps.clone();
    let no_steps = steps.is_empty();
    let step_rows = move || {
        let u = units();
        steps
            .iter()
            .map(|s| {
                let verdict = match &s.rejection {
                    None => "used".to_owned(),
                    Some(r) => r.to_string(),
                };
                view! {
                    <tr class:rejected=s.rejection.is_some()>
                        <td class="num">{s.number}</td>
                        <td>{format!("{:?}", s.direction).to_lowercase()}</td>
                        <td class="num">{format!("{:.3} s", s.onset_s)}</td>
                        <td class="num">{match s.levels.measured() {
                            Some((before, after)) => format!("{} → {}", u.pressure(before), u.pressure(after)),
                            None => "not measured: too few samples around the step".into(),
                        }}</td>
                        <td>{verdict}</td>
                    </tr>
                }
            })
            .collect_view()
    };
    let chart = move || {
        let u = units();
        let layers: Vec<Layer> = analysis
            .steps
            .iter()
            .filter(|s| s.rejection.is_none())
            .map(|s| Layer::Span {
                x0: s.window_start_s,
                x1: s.window_end_s,
            })
            .collect();
        let mut charts = Vec::new();
        for c in &preview {
            let q = match c.channel {
                Channel::Ps | Channel::Pcp | Channel::LoadPressure => Quantity::Pressure,
                Channel::Phi => Quantity::Angle,
                _ => continue,
            };
            let b = &c.buckets;
            let band = b
                .t_s
                .iter()
                .zip(b.min.iter().zip(&b.max))
                .map(|(&t, (&lo, &hi))| (t, q.display(u, lo), q.display(u, hi)))
                .collect();
            // The band alone reads faintly at a glance; the line through the buckets' middles
            // carries the shape, the band the extremes a bucket hides.
            let middle = b
                .t_s
                .iter()
                .zip(b.min.iter().zip(&b.max))
                .map(|(&t, (&lo, &hi))| (t, q.display(u, 0.5 * (lo + hi))))
                .collect();
            let mut l = layers.clone();
            l.push(Layer::Band {
                label: "min–max per bucket".into(),
                colour: colour::BLUE,
                points: band,
            });
            l.push(Layer::Line {
                label: c.channel.name().into(),
                colour: colour::BLUE,
                points: middle,
                dashed: false,
            });
            let spec = Spec {
                x_desc: "t (s)".into(),
                y_desc: format!("{} ({})", c.channel.name(), q.unit(u)),
                layers: l,
                x_unit: "s".into(),
                y_unit: q.unit(u).into(),
                ..Spec::default()
            };
            let id = chart::channel_chart_id("preview", c.channel);
            charts.push(view! { <Plot id title=format!("{} as read, step windows shaded", c.channel.name()) spec/> });
        }
        charts.collect_view()
    };
    view! {
        <div class="preview" data-preview-block=shown_block>
            <p data-log-summary="">{summary}</p>
            {log.header_reason.clone().map(|why| view! { <p class="hint" data-header-reason="">{format!("Header: {why}")}</p> })}
            <table class="channels">
                <thead><tr><th>"Channel"</th><th>"Column"</th><th>"Header"</th><th>"Unit read"</th><th>"Stored as"</th></tr></thead>
                <tbody>{channels}</tbody>
            </table>
            {(!log.warnings.is_empty()).then(|| view! { <ul class="warnings">{warnings}</ul> })}
            {if no_steps {
                view! { <p class="hint" data-no-steps="">"No load step found in this log: it can be looked at here, not assessed."</p> }.into_any()
            } else {
                view! {
                    <table class="steps">
                        <thead><tr><th>"Step"</th><th>"Direction"</th><th>"Onset"</th><th>"Ps before → after"</th><th>"Verdict"</th></tr></thead>
                        <tbody>{step_rows}</tbody>
                    </table>
                }.into_any()
            }}
            <div class="charts">{chart}</div>
        </div>
    }
}

/// Register a pump met at the bench.
#[component]
fn NewPump(on_created: Callback<Pump>) -> impl IntoView {
    let types = LocalResource::new(|| api::get::<Vec<PumpType>>("/api/pump-types"));
    let serial = RwSignal::new(String::new());
    let site = RwSignal::new(String::new());
    let type_id = RwSignal::new(String::new());
    let problem = RwSignal::new(None::<api::Problem>);
    let create = move |_| {
        let body = PumpBody {
            serial: serial.get_untracked(),
            pump_type_id: type_id.get_untracked().parse().unwrap_or(0),
            site: site.get_untracked(),
            location: String::new(),
            installed_on: None,
            limits: None,
            notes: String::new(),
        };
        leptos::task::spawn_local(async move {
            match api::post::<_, Pump>("/api/pumps", &body).await {
                Ok(p) => {
                    problem.set(None);
                    on_created.run(p);
                }
                Err(p) => problem.set(Some(p)),
            }
        });
    };
    view! {
        <details class="new-pump">
            <summary>"Register a new pump"</summary>
            <div class="grid3">
                <label for="new-serial">"Serial"</label><input id="new-serial" bind:value=serial/><span></span>
                <label for="new-site">"Site"</label><input id="new-site" bind:value=site/><span></span>
                <label for="new-type">"Type"</label>
                <select id="new-type" on:change=move |e| type_id.set(event_target_value(&e))>
                    <option value="">"— type —"</option>
                    {move || types.get().and_then(|t| t.ok()).unwrap_or_default().into_iter().map(|t| view! {
                        <option value=t.id.to_string()>{t.name.clone()}</option>
                    }).collect_view()}
                </select>
                <span></span>
            </div>
            <button type="button" class="secondary" id="create-pump" on:click=create>"Register"</button>
            {move || problem.get().map(|p| view! { <ProblemView problem=p/> })}
        </details>
    }
}

/// The form's read fields: the profile (and the block shown) when one is chosen, else the read
/// options picked.
fn append_read(
    form: &web_sys::FormData,
    profile: &str,
    options: Option<String>,
    block: Option<usize>,
) {
    if profile.is_empty() {
        if let Some(o) = options {
            let _ = form.append_with_str("read_options", &o);
        }
    } else {
        let _ = form.append_with_str("profile", profile);
        if let Some(k) = block {
            let _ = form.append_with_str("block", &k.to_string());
        }
    }
}
