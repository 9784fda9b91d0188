//! A job's live progress: a bar fed by the job's Server-Sent Events, its state and message,
//! and a callback when it ends.

use leptos::prelude::*;
use pumpwatch_wire::jobs::Job;

use crate::{api, chart};

#[component]
pub fn JobProgress(
    id: i64,
    /// Called once with the finished job.
    #[prop(optional)]
    on_end: Option<Callback<Job>>,
) -> impl IntoView {
    let state = RwSignal::new("queued".to_owned());
    let progress = RwSignal::new(0.0);
    let message = RwSignal::new(String::new());
    let error = RwSignal::new(None::<String>);
    let stream = api::follow_job(
        id,
        move |p| {
            state.set(p.state);
            progress.set(p.progress);
            message.set(p.message);
        },
        move |job: Job| {
            state.set(job.state.clone());
            progress.set(job.progress);
            message.set(job.message.clone());
            error.set(job.error.clone());
            if let Some(cb) = on_end {
                cb.run(job);
            }
        },
    );
    // The stream lives as long as the view.
    let stream = StoredValue::new_local(stream);
    on_cleanup(move || stream.update_value(|s| drop(s.take())));
    view! {
        <div class="job-progress" data-job-state=move || state.get() data-job-id=id.to_string()>
            <progress data-job-progress="" max="1" value=move || progress.get().to_string()></progress>
            <span class="state">{move || state.get()}</span>
            " "
            <span class="percent">{move || format!("{:.0} %", progress.get() * 100.0)}</span>
            " "
            <span class="message">{move || message.get()}</span>
            {move || error.get().map(|e| view! { <p class="error" role="alert">{e}</p> })}
        </div>
    }
}

/// `"12.3 s"` between two RFC 3339 times.
pub fn duration(job: &Job) -> String {
    match (
        job.started_at.as_deref().and_then(chart::unix_s),
        job.finished_at.as_deref().and_then(chart::unix_s),
    ) {
        (Some(a), Some(b)) => format!("{:.1} s", b - a),
        (Some(_), None) => "running".into(),
        _ => "–".into(),
    }
}
