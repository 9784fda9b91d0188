//! One step test: the estimate with its interval, class and warnings; the whole log's raw and
//! filtered signals with the step windows (drag to zoom; the server decimates every view); one
//! step beside the simulated response of the pump as estimated; the spectra with the shaft,
//! piston and cutoff frequencies marked; the original file, and the bench profile it was read
//! with.

use leptos::prelude::*;
use leptos_router::{
    components::A,
    hooks::{use_params_map, use_query_map},
};
use pumpwatch_core::{assessment::Assessment, log::Channel, oil::CELSIUS_ZERO_K};
use pumpwatch_wire::step_tests::{Spectra, StepTest};

use crate::{
    api, chart,
    components::{
        job_progress::JobProgress,
        plot::{Layer, Plot, Spec, colour},
        problem::ProblemView,
    },
    session::units,
    units::Quantity,
};

/// Buckets per channel for the signal charts: one per pixel of the drawing's width.
const POINTS: usize = crate::components::plot::WIDTH as usize;

fn quantity_of(c: Channel) -> Option<(Quantity, &'static str, &'static str)> {
    match c {
        Channel::Ps => Some((Quantity::Pressure, "Ps", "Pump outlet pressure")),
        Channel::Pcp => Some((Quantity::Pressure, "Pcp", "Control-piston pressure")),
        Channel::Phi => Some((Quantity::Angle, "φ", "Swashplate angle")),
        _ => None,
    }
}

#[component]
pub fn TestPage() -> impl IntoView {
    let params = use_params_map();
    let query = use_query_map();
    let id = move || params.with(|p| p.get("id").and_then(|v| v.parse::<i64>().ok()));
    let job = move || query.with(|q| q.get("job").and_then(|v| v.parse::<i64>().ok()));
    let test = LocalResource::new(move || async move {
        match id() {
            Some(id) => api::step_test(id).await,
            None => Err(api::Problem {
                title: "No such test".into(),
                ..api::Problem::default()
            }),
        }
    });
    // The test again once its assessment is in (a finished job's stream ends at once, so this
    // also runs when the page opens after the job; then the test has its assessment already).
    let on_end = Callback::new(move |_| {
        let assessed = test
            .get_untracked()
            .is_some_and(|t| t.is_ok_and(|t| t.assessment.is_some()));
        if !assessed {
            test.refetch();
        }
    });
    // Outside the test's view, so the job's progress is not started again when the test reloads;
    // it stays (at 100 %) once the job has finished.
    let job_card = move || {
        job().map(|j| {
            view! {
                <div class="card no-print">
                    <p>"Assessing the test: "<A href=format!("/jobs/{j}")>{format!("job {j}")}</A></p>
                    <JobProgress id=j on_end/>
                </div>
            }
        })
    };
    view! {
        <section class="test-page">
            {move || match test.get() {
                None => view! { <p class="hint loading">"Loading the test…"</p> }.into_any(),
                Some(Err(p)) => view! { <ProblemView problem=p/> }.into_any(),
                Some(Ok(t)) => view! { <TestHeader test=t.clone()/> }.into_any(),
            }}
            {job_card}
            {move || match test.get() {
                Some(Ok(t)) => view! {
                    {t.assessment.clone().map(|a| view! { <Estimate result=a.result/> })}
                    <Signals test_id=t.id/>
                    {t.assessment.as_ref().map(|a| view! { <StepOverlay test_id=t.id steps=a.result.steps.iter().map(|s| s.step).collect()/> })}
                    <SpectraView test_id=t.id/>
                }
                .into_any(),
                _ => ().into_any(),
            }}
        </section>
    }
}

#[component]
fn TestHeader(test: StepTest) -> impl IntoView {
    let s = &test.summary;
    view! {
        <div class="title-row">
            <h2>{format!("Test of {} on {}", test.serial, chart::date_of(&test.tested_at))}</h2>
            <div class="actions">
                <A href=format!("/pumps/{}", test.pump_id) attr:class="button secondary">"Pump history"</A>
                <a class="button secondary" href=api::test_file_path(test.id) download=test.file_name.clone()>"Download the original"</a>
            </div>
        </div>
        <p class="hint">
            {format!("{} · {} samples at {:.0} Hz ({:.2} s) · {} bytes · SHA-256 {}…",
                test.file_name, s.samples, s.sample_rate_hz, s.duration_s, test.size_bytes, &test.sha256[..12.min(test.sha256.len())])}
            {test.oil_temperature_c.map(|c| format!(" · oil {c:.0} °C"))}
            {(!test.operator.is_empty()).then(|| format!(" · operator {}", test.operator))}
            {test.profile.as_ref().map(|p| view! {
                " · read with bench profile "
                <span data-profile=p.id.to_string() data-profile-version=p.version.to_string()>
                    {format!("“{}” (version {})", p.name, p.version)}
                </span>
            })}
        </p>
    }
}

#[component]
fn Estimate(result: Assessment) -> impl IntoView {
    move || {
        let u = units();
        let r = &result;
        // A class the interval does not decide is shown as inconclusive, not as a finding.
        let (class, class_label) = if r.class_decided {
            (
                format!("{:?}", r.class).to_lowercase(),
                r.class.label().to_owned(),
            )
        } else {
            (
                "inconclusive".to_owned(),
                format!(
                    "inconclusive — the interval spans more than one class (the estimate alone: {})",
                    r.class.label()
                ),
            )
        };
        let steps = r
            .steps
            .iter()
            .map(|s| {
                view! {
                    <tr>
                        <td class="num">{s.step}</td>
                        <td class="num">{format!("{:.3} s", s.onset_s)}</td>
                        <td class="num">{format!("{:.3}", s.prediction.value)}</td>
                        <td class="num">{format!("{:.3}–{:.3}", s.prediction.lower, s.prediction.upper)}</td>
                        <td>{if s.prediction.nominal_model { "the type's model, to within the noise: the thesis's estimator" } else { "the estimator" }}</td>
                    </tr>
                }
            })
            .collect_view();
        let warnings = r
            .warnings
            .iter()
            .map(|w| view! { <li>{w.to_string()}</li> })
            .collect_view();
        let basis = match (r.interval_basis, r.fleet_interval) {
            (pumpwatch_core::assessment::IntervalBasis::FleetSpread, Some(f)) => format!(
                "read at how far the type's {} pumps are from its model — their median prior distance {:.1} (–), ±{:.3} (–)",
                f.fleet.pumps, f.fleet.median_distance, f.half_width
            ),
            (pumpwatch_core::assessment::IntervalBasis::CalibratedOnLogs, _) => {
                "calibrated on labelled logs".into()
            }
            _ => "the estimator's own, cross-validated on simulated samples".into(),
        };
        view! {
            <div class="card estimate" data-estimate=format!("{:.4}", r.leakage_factor)>
                <p class="big">
                    "Leakage factor Y_rslope "
                    <strong>{format!("{:.3}", r.leakage_factor)}</strong>
                    {format!(" ({:.0} % interval {:.3}–{:.3})", r.level * 100.0, r.lower, r.upper)}
                </p>
                <p class="hint" data-interval-basis="">{format!("The interval: {basis}.")}</p>
                {r.normalised.map(|n| view! {
                    <p class="normalised" data-normalised=format!("{:.4}", n.leakage_factor)>
                        {format!("At the type's {:.0} °C: ", n.reference_temperature_k - CELSIUS_ZERO_K)}
                        <strong>{format!("{:.3}", n.leakage_factor)}</strong>
                        {format!(
                            " ({:.3}–{:.3}). The test ran at {:.1} °C, where the oil's viscosity is {:.2}× that at {:.0} °C; the class and the trend use this value.",
                            n.lower,
                            n.upper,
                            n.temperature_k - CELSIUS_ZERO_K,
                            n.viscosity_ratio,
                            n.reference_temperature_k - CELSIUS_ZERO_K
                        )}
                    </p>
                })}
                <dl class="facts">
                    <dt>"Service class"</dt><dd data-class=class.clone()>{class_label}</dd>
                    <dt>"R_slope"</dt><dd>{format!("{:.3e} m³/(s·Pa) ({:.3e}–{:.3e})", r.r_slope_m3_s_pa, r.r_slope_interval_m3_s_pa.0, r.r_slope_interval_m3_s_pa.1)}</dd>
                    <dt>{format!("Case drain at the operating pressure {}", u.pressure(r.operating_pressure_pa))}</dt>
                    <dd>{u.flow(r.case_drain_at_operating_m3_s)}</dd>
                    <dt>{format!("Case drain at the reference pressure {}", u.pressure(r.limit.reference_pressure_pa))}</dt>
                    <dd>{u.flow(r.case_drain_at_reference_m3_s)}</dd>
                    {r.normalised.map(|n| view! {
                        <dt>{format!("… at {:.0} °C", n.reference_temperature_k - CELSIUS_ZERO_K)}</dt>
                        <dd>{u.flow(n.case_drain_at_reference_m3_s)}</dd>
                    })}
                    <dt>"Steps used"</dt><dd>{format!("{} of {} found (spread {:.3})", r.steps.len(), r.steps_found, r.spread)}</dd>
                </dl>
                {(!r.warnings.is_empty()).then(|| view! { <ul class="warnings">{warnings}</ul> })}
                <table class="step-estimates">
                    <thead><tr><th>"Step"</th><th>"Onset"</th><th>"Y_rslope"</th><th>"Interval"</th><th>"Read by"</th></tr></thead>
                    <tbody>{steps}</tbody>
                </table>
            </div>
        }
    }
}

/// The whole log (or the span zoomed into), raw as a min–max band and filtered as a line.
#[component]
fn Signals(test_id: i64) -> impl IntoView {
    let span = RwSignal::new(None::<(f64, f64)>);
    let data = LocalResource::new(move || {
        let s = span.get();
        async move {
            // One request: the filtered channels with the raw ones beside them.
            let mut filtered = api::test_signals(test_id, s, POINTS).await?;
            let raw = filtered
                .raw
                .take()
                .unwrap_or_else(|| filtered.channels.clone());
            Ok::<_, api::Problem>((raw, filtered))
        }
    });
    let steps = LocalResource::new(move || api::test_steps(test_id));
    let shift = move |by: f64| {
        if let Some(Ok((_, raw))) = data.get_untracked() {
            let (a, b) = (raw.from_s, raw.to_s);
            let w = b - a;
            let (mut a, mut b) = (a + by * w, b + by * w);
            if a < 0.0 {
                b -= a;
                a = 0.0;
            }
            if b > raw.duration_s {
                a -= b - raw.duration_s;
                b = raw.duration_s;
            }
            span.set(Some((a.max(0.0), b)));
        }
    };
    let zoom_out = move |_| {
        if let Some(Ok((_, raw))) = data.get_untracked() {
            let (a, b) = (raw.from_s, raw.to_s);
            let mid = (a + b) / 2.0;
            let w = (b - a) * 2.0;
            if w >= raw.duration_s {
                span.set(None);
            } else {
                span.set(Some((
                    (mid - w / 2.0).max(0.0),
                    (mid + w / 2.0).min(raw.duration_s),
                )));
            }
        }
    };
    let on_select = Callback::new(move |(a, b): (f64, f64)| span.set(Some((a, b))));
    let charts = move || {
        let (raw, filtered) = match data.get() {
            None => return view! { <p class="hint loading">"Loading the signals…"</p> }.into_any(),
            Some(Err(p)) => return view! { <ProblemView problem=p/> }.into_any(),
            Some(Ok(d)) => d,
        };
        let u = units();
        let windows: Vec<Layer> = steps
            .get()
            .and_then(|s| s.ok())
            .map(|s| {
                s.steps
                    .iter()
                    .filter(|s| s.rejection.is_none())
                    .map(|s| Layer::Span {
                        x0: s.window_start_s,
                        x1: s.window_end_s,
                    })
                    .collect()
            })
            .unwrap_or_default();
        let cutoff = filtered
            .cutoff_hz
            .map(|c| format!("zero-phase low-pass at {c:.0} Hz"))
            .unwrap_or_else(|| "unfiltered".into());
        raw.iter()
            .filter_map(|c| {
                let (q, symbol, title) = quantity_of(c.channel)?;
                let band = chart::bucket_band(&c.buckets, q, u);
                let mut layers = windows.clone();
                layers.push(Layer::Band {
                    label: "raw (min–max)".into(),
                    colour: colour::GREY,
                    points: band,
                });
                if let Some(f) = filtered.channels.iter().find(|f| f.channel == c.channel) {
                    layers.push(Layer::Line {
                        label: format!("filtered, {cutoff}"),
                        colour: colour::BLUE,
                        points: chart::bucket_middles(&f.buckets, q, u),
                        dashed: false,
                    });
                }
                let spec = Spec {
                    x_desc: "t (s)".into(),
                    y_desc: format!("{symbol} ({})", q.unit(u)),
                    layers,
                    x_range: Some((filtered.from_s, filtered.to_s)),
                    x_unit: "s".into(),
                    y_unit: q.unit(u).into(),
                    ..Spec::default()
                };
                let id = chart::channel_chart_id("signals", c.channel);
                Some(view! { <Plot id title=title.to_owned() spec on_select/> })
            })
            .collect_view()
            .into_any()
    };
    view! {
        <h3>"Signals"</h3>
        <div class="toolbar">
            <span class="hint">"Drag across a chart to zoom; step windows are shaded. "</span>
            <button class="secondary" id="pan-left" on:click=move |_| shift(-0.5)>"◀ earlier"</button>
            <button class="secondary" id="pan-right" on:click=move |_| shift(0.5)>"later ▶"</button>
            <button class="secondary" id="zoom-out" on:click=zoom_out>"Zoom out"</button>
            <button class="secondary" id="zoom-reset" on:click=move |_| span.set(None)>"Whole log"</button>
        </div>
        <div class="charts">{charts}</div>
    }
}

/// One step, measured, beside the model with the step's estimated leakage.
#[component]
fn StepOverlay(test_id: i64, steps: Vec<usize>) -> impl IntoView {
    let step = RwSignal::new(steps.first().copied());
    let sim = LocalResource::new(move || {
        let s = step.get();
        async move { api::test_simulated(test_id, s).await }
    });
    let chart = move || {
        let s = match sim.get() {
            None => {
                return view! { <p class="hint loading">"Simulating the estimated pump…"</p> }
                    .into_any();
            }
            Some(Err(p)) => return view! { <ProblemView problem=p/> }.into_any(),
            Some(Ok(s)) => s,
        };
        let u = units();
        let t_ms: Vec<f64> = s.grid_t_s.iter().map(|t| t * 1e3).collect();
        let mut out = Vec::new();
        for (q, symbol, id, measured, model) in [
            (
                Quantity::Pressure,
                "Ps",
                "step",
                s.measured.sample.ps_pa.clone(),
                s.ps_pa.clone(),
            ),
            (
                Quantity::Angle,
                "φ",
                "step-phi",
                s.measured.sample.phi_rad.clone(),
                s.phi_rad.clone(),
            ),
        ] {
            let mut layers = Vec::new();
            if let Some(m) = measured {
                layers.push(Layer::Line {
                    label: "measured (filtered)".into(),
                    colour: colour::GREY,
                    points: t_ms
                        .iter()
                        .copied()
                        .zip(m.iter().map(|v| q.display(u, *v)))
                        .collect(),
                    dashed: false,
                });
            }
            layers.push(Layer::Line {
                label: format!("model at Y_rslope = {:.3}", s.leakage_factor),
                colour: colour::BLUE,
                points: t_ms
                    .iter()
                    .copied()
                    .zip(model.iter().map(|v| q.display(u, *v)))
                    .collect(),
                dashed: false,
            });
            let spec = Spec {
                x_desc: "t after the window start (ms)".into(),
                y_desc: format!("{symbol} ({})", q.unit(u)),
                layers,
                x_unit: "ms".into(),
                y_unit: q.unit(u).into(),
                ..Spec::default()
            };
            out.push(view! { <Plot id=id title=format!("Step {}: {symbol}, measured and simulated", s.step) spec/> });
        }
        out.collect_view().into_any()
    };
    view! {
        <h3>"One step against the model"</h3>
        <label>"Step "
            <select id="overlay-step" on:change=move |e| step.set(event_target_value(&e).parse().ok())>
                {steps.iter().map(|n| view! { <option value=n.to_string()>{format!("step {n}")}</option> }).collect_view()}
            </select>
        </label>
        <div class="charts">{chart}</div>
    }
}

/// Where the ripple frequencies came from, in words.
fn source_words(s: &Spectra) -> &'static str {
    use pumpwatch_core::signal::FrequencySource;
    match s.frequencies.source {
        FrequencySource::Speed => "from the shaft speed",
        FrequencySource::Spectrum => "from the strongest ripple line of Ps",
        FrequencySource::Nominal => "the pump type's nominal speed",
    }
}

/// Amplitude spectra of the raw and filtered signals (the thesis's Figs. 5.2–5.7).
#[component]
fn SpectraView(test_id: i64) -> impl IntoView {
    let spectra = LocalResource::new(move || api::test_spectra(test_id));
    let charts = move || {
        let s = match spectra.get() {
            None => {
                return view! { <p class="hint loading">"Computing the spectra…"</p> }.into_any();
            }
            Some(Err(p)) => return view! { <ProblemView problem=p/> }.into_any(),
            Some(Ok(s)) => s,
        };
        let u = units();
        let m = s.markers;
        // A log sampled far below the pump's lines (a bench's 2 Hz export) has a spectrum
        // that reaches neither: drawing its axis out to the piston line would show nothing.
        let nyquist = s
            .spectra
            .iter()
            .filter_map(|c| c.raw.freq_hz.last().copied())
            .fold(0.0, f64::max);
        if nyquist < m.shaft_hz {
            return view! {
                <p class="hint" data-spectra-below-shaft="">{format!(
                    "Sampled at {:.1} Hz, this log's spectrum reaches {nyquist:.2} Hz only: below the shaft line ({:.1} Hz), so none is drawn.",
                    2.0 * nyquist, m.shaft_hz
                )}</p>
            }
            .into_any();
        }
        let f_max = (m.piston_hz * 2.5)
            .max(m.cutoff_hz.unwrap_or(0.0) * 1.5)
            .max(50.0);
        s.spectra
            .iter()
            .filter_map(|c| {
                let (q, symbol, title) = quantity_of(c.channel)?;
                let line = |spec: &pumpwatch_core::signal::Spectrum| -> Vec<(f64, f64)> {
                    spec.freq_hz
                        .iter()
                        .zip(&spec.amplitude)
                        .filter(|(f, _)| **f > 0.0 && **f <= f_max)
                        .map(|(&f, &a)| (f, q.display(u, a).abs()))
                        .collect()
                };
                let mut layers = vec![
                    Layer::Line {
                        label: "raw".into(),
                        colour: colour::GREY,
                        points: line(&c.raw),
                        dashed: false,
                    },
                    Layer::Line {
                        label: "filtered".into(),
                        colour: colour::BLUE,
                        points: line(&c.filtered),
                        dashed: false,
                    },
                    Layer::Marker {
                        label: format!("shaft {:.1} Hz", m.shaft_hz),
                        colour: colour::GREEN,
                        x: m.shaft_hz,
                    },
                    Layer::Marker {
                        label: format!("piston {:.0} Hz", m.piston_hz),
                        colour: colour::ORANGE,
                        x: m.piston_hz,
                    },
                ];
                if let Some(cut) = m.cutoff_hz {
                    layers.push(Layer::Marker {
                        label: format!("cutoff {cut:.0} Hz"),
                        colour: colour::RED,
                        x: cut,
                    });
                }
                let spec = Spec {
                    x_desc: "f (Hz)".into(),
                    y_desc: format!("|{symbol}| ({})", q.unit(u)),
                    y_log: true,
                    layers,
                    x_range: Some((0.0, f_max)),
                    x_unit: "Hz".into(),
                    y_unit: q.unit(u).into(),
                    ..Spec::default()
                };
                Some(view! { <Plot id=format!("spectrum-{}", c.channel.name()) title=format!("{title}: amplitude spectrum") spec/> })
            })
            .collect_view()
            .into_any()
    };
    view! {
        <h3>"Spectra"</h3>
        <p class="hint">{move || spectra.get().and_then(|s| s.ok()).map(|s| format!(
            "Shaft {:.1} Hz and piston {:.0} Hz ({}); {}.",
            s.markers.shaft_hz, s.markers.piston_hz, source_words(&s),
            if s.markers.cutoff_hz.is_some() { "the low-pass cutoff sits below the piston line" } else { "no low-pass filter was applied" }))}</p>
        <div class="charts">{charts}</div>
    }
}
