//! "Every block, one test each": the uploads of a file's blocks one after another, each with its
//! progress and its answer — the test stored (new, or the one already stored for that block) or
//! the problem, with its line and column — and at the end the tally.

use leptos::prelude::*;
use leptos_router::components::A;
use pumpwatch_wire::{Problem, step_tests::Uploaded};

use crate::{blocks::Tally, components::problem::ProblemView};

/// Where one block's upload stands.
#[derive(Debug, Clone)]
pub enum RunState {
    Waiting,
    /// Sending, 0–1 of the bytes.
    Sending(f64),
    Stored(Box<Uploaded>),
    Failed(Problem),
}

/// One block of an "every block" upload.
#[derive(Debug, Clone)]
pub struct BlockRun {
    /// 1-based.
    pub block: usize,
    pub state: RunState,
}

impl BlockRun {
    fn finished(&self) -> bool {
        matches!(self.state, RunState::Stored(_) | RunState::Failed(_))
    }
}

#[component]
pub fn BlockUploads(runs: RwSignal<Vec<BlockRun>>) -> impl IntoView {
    let rows = move || {
        runs.get()
            .into_iter()
            .map(|r| {
                let (state, cell) = match r.state {
                    RunState::Waiting => ("waiting", view! { <span class="hint">"waiting"</span> }.into_any()),
                    RunState::Sending(p) => (
                        "sending",
                        view! {
                            <progress max="1" value=p.to_string()></progress>
                            <span class="hint">{format!(" {:.0} % sent", p * 100.0)}</span>
                        }
                        .into_any(),
                    ),
                    RunState::Stored(up) => {
                        let id = up.test.id;
                        let what = if up.duplicate {
                            "already stored: "
                        } else {
                            "new: "
                        };
                        (
                            if up.duplicate { "duplicate" } else { "created" },
                            view! {
                                <span>{what}<A href=format!("/tests/{id}")>{format!("test #{id}")}</A></span>
                                {up.test.summary.block.map(|b| view! { <span class="hint">{format!(" (block {b} of the file)")}</span> })}
                            }
                            .into_any(),
                        )
                    }
                    RunState::Failed(p) => ("failed", view! { <ProblemView problem=p/> }.into_any()),
                };
                view! {
                    <tr data-block-run=r.block.to_string() data-state=state>
                        <td class="num">{r.block}</td>
                        <td>{cell}</td>
                    </tr>
                }
            })
            .collect_view()
    };
    let tally = move || {
        let runs = runs.get();
        if runs.is_empty() || !runs.iter().all(BlockRun::finished) {
            return None;
        }
        let mut t = Tally::default();
        for r in &runs {
            t.count(match &r.state {
                RunState::Stored(up) => Some(up.duplicate),
                _ => None,
            });
        }
        let class = if t.failed > 0 { "error" } else { "done" };
        Some(view! {
            <p class=class data-block-tally="" data-created=t.created.to_string()
                data-duplicates=t.duplicates.to_string() data-failed=t.failed.to_string()>
                {format!("Done: {}.", t.describe())}
                {(t.duplicates > 0).then_some(" A block already stored for this pump answers its existing test, linked above.")}
            </p>
        })
    };
    view! {
        <div class="block-uploads" id="block-uploads">
            <h3>"Every block, one test each"</h3>
            <p class="hint">
                "The blocks are uploaded one after another. A block that fails is reported here with its problem, and the next block is still uploaded."
            </p>
            <div class="table-wrap">
                <table class="block-runs">
                    <thead><tr><th class="num">"Block"</th><th>"Upload"</th></tr></thead>
                    <tbody>{rows}</tbody>
                </table>
            </div>
            {tally}
        </div>
    }
}
