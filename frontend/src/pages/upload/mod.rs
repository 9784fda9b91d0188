//! Upload a step-test log: choose (or register) the pump, drop the file, see what was read —
//! channels, units, rate, duration, the steps and why any was rejected — with a preview before
//! anything is stored; correct the channel mapping if the guess was wrong; upload with
//! progress, and land on the test page while the assessment runs. A file of several blocks of
//! rows lists them: preview one, then upload it alone or every block, one test each. The
//! mapping picks the file's columns by name from a list (with the unit written for each and
//! what its name says), the read options (time column, rate, date order) are fields, and what
//! was picked can be saved as a bench profile, or a saved profile chosen instead; every change
//! reads the file again, and the preview says which line was taken for the header and why.

mod new_pump;
mod preview;
mod profiles;
mod read_mapping;

use leptos::{ev::SubmitEvent, prelude::*};
use leptos_router::hooks::{use_navigate, use_query_map};
use pumpwatch_core::log::LogBlock;
use pumpwatch_wire::{auth::Permission, fleet::Fleet, pumps::Pump, step_tests::Inspection};

use crate::{
    api,
    components::{
        block_choice::BlockChoice,
        block_uploads::{BlockRun, BlockUploads, RunState},
        problem::ProblemView,
    },
    session::use_session,
};
use new_pump::NewPump;
use preview::Preview;
use profiles::{ProfileChoice, SaveProfile};
use read_mapping::{ReadFields, ReadMapping};

/// What the upload form holds and what it has read of the file.
#[derive(Clone, Copy)]
struct UploadState {
    fleet: LocalResource<Result<Fleet, api::Problem>>,
    pump_id: RwSignal<String>,
    file: RwSignal<Option<web_sys::File>, LocalStorage>,
    inspection: RwSignal<Option<Result<Inspection, api::Problem>>>,
    inspecting: RwSignal<bool>,
    read: ReadFields,
    /// The bench profile chosen ("" = none: the mapping is sent).
    profile_id: RwSignal<String>,
    tested_at: RwSignal<String>,
    operator: RwSignal<String>,
    oil_c: RwSignal<String>,
    progress: RwSignal<Option<f64>>,
    problem: RwSignal<Option<api::Problem>>,
    /// A file of several blocks: the blocks the inspection listed (empty for a file of one),
    /// the block previewed (and uploaded alone), whether to upload every block, and that upload.
    blocks: RwSignal<Vec<LogBlock>>,
    block: RwSignal<Option<usize>>,
    every: RwSignal<bool>,
    runs: RwSignal<Vec<BlockRun>>,
    busy: RwSignal<bool>,
    /// Only the newest inspection's answer is shown (a quick second choice overtakes the first).
    inspection_seq: StoredValue<u64>,
}

impl UploadState {
    fn new(pump_id: String) -> Self {
        Self {
            fleet: LocalResource::new(api::fleet),
            pump_id: RwSignal::new(pump_id),
            file: RwSignal::new_local(None),
            inspection: RwSignal::new(None),
            inspecting: RwSignal::new(false),
            read: ReadFields::new(),
            profile_id: RwSignal::new(String::new()),
            tested_at: RwSignal::new(String::new()),
            operator: RwSignal::new(String::new()),
            oil_c: RwSignal::new(String::new()),
            progress: RwSignal::new(None),
            problem: RwSignal::new(None),
            blocks: RwSignal::new(Vec::new()),
            block: RwSignal::new(None),
            every: RwSignal::new(false),
            runs: RwSignal::new(Vec::new()),
            busy: RwSignal::new(false),
            inspection_seq: StoredValue::new(0),
        }
    }

    /// The chosen pump's serial, which the inspection uses for the pump's type.
    fn serial(&self) -> Option<String> {
        let id: i64 = self.pump_id.get_untracked().parse().ok()?;
        self.fleet
            .get_untracked()
            .and_then(|f| f.ok())
            .and_then(|f| {
                f.pumps
                    .iter()
                    .find(|p| p.id == id)
                    .map(|p| p.serial.clone())
            })
    }

    /// Read the file again as the form now says, and show the preview.
    fn inspect(self) {
        let Some(f) = self.file.get_untracked() else {
            return;
        };
        let Some(options) = self.read.checked_options(self.block.get_untracked()) else {
            return;
        };
        self.read.error.set(None);
        let serial = self.serial();
        self.inspecting.set(true);
        self.inspection_seq.update_value(|n| *n += 1);
        let seq = self.inspection_seq.get_value();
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
                    &self.profile_id.get_untracked(),
                    options,
                    self.block.get_untracked(),
                );
                let _ = form.append_with_str("points", "1200");
                api::inspect_log(form).await
            }
            .await;
            if self.inspection_seq.get_value() != seq {
                return;
            }
            self.took(&result);
            self.inspection.set(Some(result));
            self.inspecting.set(false);
        });
    }

    /// What an inspection's answer tells the form: the file's columns and blocks.
    fn took(&self, result: &Result<Inspection, api::Problem>) {
        match result {
            Ok(i) => {
                self.read.columns.set(i.log.columns.clone());
                // A file of one block lists none; a mapping problem keeps the list it had.
                if self.blocks.with_untracked(|b| *b != i.log.blocks) {
                    self.blocks.set(i.log.blocks.clone());
                }
                self.block
                    .set(i.log.block.filter(|_| !i.log.blocks.is_empty()));
                if i.log.blocks.is_empty() {
                    self.every.set(false);
                }
            }
            // A header that names no channel needed: its columns, to pick from.
            Err(p) if !p.columns.is_empty() => self.read.columns.set(p.columns.clone()),
            Err(_) => {}
        }
    }

    /// A new file chosen: forget the last one's reading and read it.
    fn choose(self, files: Option<web_sys::FileList>) {
        if let Some(f) = files.and_then(|l| l.get(0)) {
            self.file.set(Some(f));
            self.inspection.set(None);
            self.problem.set(None);
            self.blocks.set(Vec::new());
            self.block.set(None);
            self.every.set(false);
            self.runs.set(Vec::new());
            self.inspect();
        }
    }

    /// The upload's form for one block (`None`: a file of one), or `None` after showing why not.
    fn upload_form(&self, f: &web_sys::File, block: Option<usize>) -> Option<web_sys::FormData> {
        let id = self.pump_id.get_untracked();
        if id.is_empty() {
            self.problem.set(Some(api::Problem {
                title: "Choose the pump first".into(),
                field: Some("pump".into()),
                ..api::Problem::default()
            }));
            return None;
        }
        let options = self.read.checked_options(block)?;
        let Ok(form) = web_sys::FormData::new() else {
            self.problem
                .set(Some(api::Problem::transport("no FormData in this browser")));
            return None;
        };
        let _ = form.append_with_blob_and_filename("file", f, &f.name());
        let _ = form.append_with_str("pump_id", &id);
        for (name, value) in [
            ("tested_at", self.tested_at.get_untracked()),
            ("operator", self.operator.get_untracked()),
            (
                "oil_temperature_c",
                self.oil_c.get_untracked().replace(',', "."),
            ),
        ] {
            if !value.trim().is_empty() {
                let _ = form.append_with_str(name, value.trim());
            }
        }
        append_read(&form, &self.profile_id.get_untracked(), options, block);
        Some(form)
    }

    /// Every block, one after another: each a normal upload with its block; a failure is shown
    /// in its row and the next block is still sent.
    fn upload_every(self, f: web_sys::File, n: usize) {
        // Check the pump and the mapping once, before anything is sent.
        if self.upload_form(&f, Some(1)).is_none() {
            return;
        }
        self.problem.set(None);
        self.runs.set(
            (1..=n)
                .map(|k| BlockRun {
                    block: k,
                    state: RunState::Waiting,
                })
                .collect(),
        );
        self.busy.set(true);
        let runs = self.runs;
        let set = move |k: usize, state: RunState| {
            runs.update(|rs| {
                if let Some(r) = rs.iter_mut().find(|r| r.block == k) {
                    r.state = state;
                }
            })
        };
        leptos::task::spawn_local(async move {
            for k in 1..=n {
                let Some(form) = self.upload_form(&f, Some(k)) else {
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
                let answer = api::upload_test(form, move |p| set(k, RunState::Sending(p))).await;
                set(
                    k,
                    match answer {
                        Ok(up) => RunState::Stored(Box::new(up)),
                        Err(p) => RunState::Failed(p),
                    },
                );
            }
            self.busy.set(false);
        });
    }

    /// Upload the file (or the block shown, or every block), and open the stored test.
    fn upload(self, open: impl Fn(String) + 'static) {
        let Some(f) = self.file.get_untracked() else {
            return;
        };
        let n = self.blocks.with_untracked(Vec::len);
        if n > 0 && self.every.get_untracked() {
            self.upload_every(f, n);
            return;
        }
        self.runs.set(Vec::new());
        let Some(form) = self.upload_form(&f, self.block.get_untracked().filter(|_| n > 0)) else {
            return;
        };
        self.progress.set(Some(0.0));
        self.busy.set(true);
        self.problem.set(None);
        let progress = self.progress;
        leptos::task::spawn_local(async move {
            match api::upload_test(form, move |p| progress.set(Some(p))).await {
                Ok(up) => open(match up.job_id {
                    Some(job) => format!("/tests/{}?job={job}", up.test.id),
                    None => format!("/tests/{}", up.test.id),
                }),
                Err(p) => {
                    self.progress.set(None);
                    self.busy.set(false);
                    self.problem.set(Some(p));
                }
            }
        });
    }

    /// The upload button's words: one test, one block, or one test per block.
    fn upload_label(&self) -> String {
        let n = self.blocks.with(Vec::len);
        match (n, self.every.get(), self.block.get()) {
            (0, _, _) => "Upload".to_owned(),
            (n, true, _) => format!("Upload {n} tests, one per block"),
            (_, false, Some(k)) => format!("Upload block {k}"),
            (_, false, None) => "Upload".to_owned(),
        }
    }
}

#[component]
pub fn UploadPage() -> impl IntoView {
    let session = use_session();
    let query = use_query_map();
    let navigate = use_navigate();
    let state = UploadState::new(query.get_untracked().get("pump").unwrap_or_default());
    let profiles = LocalResource::new(api::bench_profiles);
    let reinspect = Callback::new(move |()| state.inspect());
    let pick_block = Callback::new(move |k: usize| {
        state.block.set(Some(k));
        state.problem.set(None);
        state.inspect();
    });
    let dragging = RwSignal::new(false);
    let submit = move |ev: SubmitEvent| {
        ev.prevent_default();
        let navigate = navigate.clone();
        state.upload(move |to| navigate(&to, Default::default()));
    };
    let UploadState {
        file,
        inspection,
        inspecting,
        read,
        profile_id,
        tested_at,
        operator,
        oil_c,
        progress,
        problem,
        blocks,
        block,
        every,
        runs,
        busy,
        ..
    } = state;
    view! {
        <section class="upload-page">
            <h2>"Upload a step test"</h2>
            <form class="card stack" on:submit=submit>
                <PumpChoice state/>
                {session.may(Permission::CreatePumps).then(|| view! {
                    <NewPump on_created=Callback::new(move |p: Pump| {
                        state.fleet.refetch();
                        state.pump_id.set(p.summary.id.to_string());
                    })/>
                })}
                <div
                    class="drop"
                    class:dragging=move || dragging.get()
                    on:dragover=move |e: leptos::ev::DragEvent| { e.prevent_default(); dragging.set(true); }
                    on:dragleave=move |_| dragging.set(false)
                    on:drop=move |e: leptos::ev::DragEvent| {
                        e.prevent_default();
                        dragging.set(false);
                        state.choose(e.data_transfer().and_then(|d| d.files()));
                    }
                >
                    <label for="log-file">"Drop the log here, or choose it: "</label>
                    <input id="log-file" type="file" accept=".csv,.txt,.tsv,.lvm,.dat,.asc" on:change=move |e| {
                        let input: web_sys::HtmlInputElement = event_target(&e);
                        state.choose(input.files());
                    }/>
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
                <ProfileChoice profiles profile_id on_change=reinspect/>
                <details class="mapping" open=move || matches!(inspection.get(), Some(Err(_))) || !read.columns.with(Vec::is_empty)>
                    <summary>"Channel mapping and read options"</summary>
                    <ReadMapping fields=read on_change=reinspect/>
                    {session.may(Permission::Engineering).then(|| view! {
                        <SaveProfile fields=read block oil_c profiles profile_id/>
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
                    {move || state.upload_label()}
                </button>
                {move || progress.get().map(|p| view! {
                    <progress id="upload-progress" max="1" value=p.to_string()></progress>
                    <span class="hint">{format!(" {:.0} % sent", p * 100.0)}</span>
                })}
                {move || problem.get().map(|p| view! { <ProblemView problem=p/> })}
                {move || runs.with(|r| !r.is_empty()).then(|| view! { <BlockUploads runs/> })}
            </form>
        </section>
    }
}

/// The pump the test is of, from the fleet; a change reads the file again (the pump's type
/// decides the model the steps are compared with).
#[component]
fn PumpChoice(state: UploadState) -> impl IntoView {
    move || match state.fleet.get() {
        None => view! { <p class="hint loading">"Loading pumps…"</p> }.into_any(),
        Some(Err(p)) => view! { <ProblemView problem=p/> }.into_any(),
        Some(Ok(f)) => {
            let selected = state.pump_id.get_untracked();
            view! {
                <label for="pump">"Pump"</label>
                <select id="pump" required on:change=move |e| {
                    state.pump_id.set(event_target_value(&e));
                    if state.file.get_untracked().is_some() { state.inspect(); }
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
