//! The server's JSON API as the browser calls it: the paths (plain, tested natively) and, on
//! wasm32, a typed client over the bodies of [`pumpwatch_wire`] — the same types the server
//! serialises, so a renamed member fails to compile here too.

pub use pumpwatch_wire::{
    Problem, auth::*, estimators::*, fleet::*, jobs::*, pumps::*, step_tests::*,
};

/// `/api/tests/{id}/channels` for a span (`None`: the whole log), `points` buckets per channel.
pub fn channels_path(
    test_id: i64,
    span_s: Option<(f64, f64)>,
    points: usize,
    filtered: bool,
) -> String {
    let mut path = format!("/api/tests/{test_id}/channels?points={points}");
    if let Some((from, to)) = span_s {
        path += &format!("&from_s={from}&to_s={to}");
    }
    if filtered {
        path += "&filtered=true";
    }
    path
}

/// [`channels_path`] filtered, with the raw channels' buckets beside the filtered ones (`raw`):
/// the one request of a chart that draws both.
pub fn signals_path(test_id: i64, span_s: Option<(f64, f64)>, points: usize) -> String {
    channels_path(test_id, span_s, points, true) + "&with_raw=true"
}

/// `/api/tests/{id}/simulated`, for one step or the first usable one.
pub fn simulated_path(test_id: i64, step: Option<usize>) -> String {
    match step {
        Some(n) => format!("/api/tests/{test_id}/simulated?step={n}"),
        None => format!("/api/tests/{test_id}/simulated"),
    }
}

/// `/api/tests?pump_id=…`: a pump's tests.
pub fn tests_of_pump_path(pump_id: i64) -> String {
    format!("/api/tests?pump_id={pump_id}")
}

/// `/api/events?…`: events of a site or a pump (`None`: all), at most `limit`.
pub fn events_path(site: Option<&str>, pump_id: Option<i64>, limit: usize) -> String {
    let mut path = format!("/api/events?limit={limit}");
    if let Some(site) = site {
        path += "&site=";
        for b in site.bytes() {
            match b {
                b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' | b'~' => {
                    path.push(b as char)
                }
                _ => path += &format!("%{b:02X}"),
            }
        }
    }
    if let Some(id) = pump_id {
        path += &format!("&pump_id={id}");
    }
    path
}

/// `/api/tests/{id}/file`: the original log, as uploaded (a download link).
pub fn test_file_path(test_id: i64) -> String {
    format!("/api/tests/{test_id}/file")
}

/// `/api/pumps/{id}/history.csv`: a pump's history as CSV (a download link).
pub fn history_csv_path(pump_id: i64) -> String {
    format!("/api/pumps/{pump_id}/history.csv")
}

/// Where sign-in sends the user afterwards: a path of this app, never another site.
pub fn safe_next(next: Option<&str>) -> String {
    match next {
        Some(n) if n.starts_with('/') && !n.starts_with("//") && !n.starts_with("/login") => {
            n.to_owned()
        }
        _ => "/".to_owned(),
    }
}

#[cfg(target_arch = "wasm32")]
pub use client::*;

#[cfg(target_arch = "wasm32")]
mod client {
    use gloo_net::http::{Request, RequestBuilder, Response};
    use serde::{Serialize, de::DeserializeOwned};
    use wasm_bindgen::{JsCast, closure::Closure};

    use super::*;
    use crate::fleet_view::FleetView;
    use pumpwatch_wire::{
        profiles::{BenchProfile, ProfileBody},
        simulate::{SimulateRequest, SimulateResponse},
    };

    fn transport(e: impl std::fmt::Display) -> Problem {
        Problem::transport(e.to_string())
    }

    /// A lost session sends the user to sign in, and back here afterwards.
    fn to_sign_in() {
        let Some(window) = web_sys::window() else {
            return;
        };
        let location = window.location();
        let here = format!(
            "{}{}",
            location.pathname().unwrap_or_default(),
            location.search().unwrap_or_default()
        );
        if !here.starts_with("/login") {
            let next = js_sys_encode(&here);
            let _ = location.assign(&format!("/login?next={next}"));
        }
    }

    /// Percent-encode a path for a query value.
    fn js_sys_encode(text: &str) -> String {
        let mut out = String::new();
        for b in text.bytes() {
            match b {
                b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' | b'~' | b'/' => {
                    out.push(b as char)
                }
                _ => out += &format!("%{b:02X}"),
            }
        }
        out
    }

    async fn problem_of(response: Response) -> Problem {
        let status = response.status();
        let mut p = response
            .json::<Problem>()
            .await
            .unwrap_or_else(|_| Problem {
                title: format!("HTTP {status}"),
                ..Problem::default()
            });
        p.status = status;
        p
    }

    async fn answer<T: DeserializeOwned>(response: Response, url: &str) -> Result<T, Problem> {
        if response.ok() {
            response.json::<T>().await.map_err(transport)
        } else {
            if response.status() == 401 && !url.ends_with("/auth/login") {
                to_sign_in();
            }
            Err(problem_of(response).await)
        }
    }

    async fn send<T: DeserializeOwned>(request: RequestBuilder, url: &str) -> Result<T, Problem> {
        let response = request.send().await.map_err(transport)?;
        answer(response, url).await
    }

    async fn send_json<B: Serialize, T: DeserializeOwned>(
        request: RequestBuilder,
        url: &str,
        body: &B,
    ) -> Result<T, Problem> {
        let response = request
            .json(body)
            .map_err(transport)?
            .send()
            .await
            .map_err(transport)?;
        answer(response, url).await
    }

    /// GET `url`.
    async fn get<T: DeserializeOwned>(url: impl Into<String>) -> Result<T, Problem> {
        let url = url.into();
        send(Request::get(&url), &url).await
    }

    /// POST `body` as JSON to `url`.
    async fn post<B: Serialize, T: DeserializeOwned>(url: &str, body: &B) -> Result<T, Problem> {
        send_json(Request::post(url), url, body).await
    }

    /// PATCH `url` with `body` as JSON.
    async fn patch<B: Serialize, T: DeserializeOwned>(url: &str, body: &B) -> Result<T, Problem> {
        send_json(Request::patch(url), url, body).await
    }

    /// A POST with a multipart form (no progress: for small bodies and the preview).
    async fn post_form<T: DeserializeOwned>(
        url: &str,
        form: web_sys::FormData,
    ) -> Result<T, Problem> {
        let request = Request::post(url).body(form).map_err(transport)?;
        let response = request.send().await.map_err(transport)?;
        answer(response, url).await
    }

    /// `GET /api/auth/me`: who is signed in.
    pub async fn me() -> Result<SessionInfo, Problem> {
        get("/api/auth/me").await
    }

    /// `POST /api/auth/login`: sign in.
    pub async fn login(username: String, password: String) -> Result<SessionInfo, Problem> {
        post("/api/auth/login", &LoginRequest { username, password }).await
    }

    /// `POST /api/auth/logout`: sign out (a session already gone is no problem).
    pub async fn logout() -> Result<(), Problem> {
        let response = Request::post("/api/auth/logout")
            .send()
            .await
            .map_err(transport)?;
        if response.ok() || response.status() == 401 {
            Ok(())
        } else {
            Err(problem_of(response).await)
        }
    }

    /// `GET /api/users`: every account.
    pub async fn users() -> Result<Vec<User>, Problem> {
        get("/api/users").await
    }

    /// `POST /api/users`: create an account.
    pub async fn create_user(body: &NewUser) -> Result<User, Problem> {
        post("/api/users", body).await
    }

    /// `PATCH /api/users/{id}`: change an account's role or disable it.
    pub async fn patch_user(id: i64, change: &UserChange) -> Result<User, Problem> {
        patch(&format!("/api/users/{id}"), change).await
    }

    /// `GET /api/fleet/summary`: the fleet's counts, groups and histogram.
    pub async fn fleet_summary() -> Result<FleetSummary, Problem> {
        get("/api/fleet/summary").await
    }

    /// `GET /api/fleet`: the fleet's pumps, unfiltered.
    pub async fn fleet() -> Result<Fleet, Problem> {
        get("/api/fleet").await
    }

    /// `GET /api/fleet?…`: the page of pumps a fleet view shows (see [`FleetView::api_path`]).
    pub async fn fleet_page(view: &FleetView) -> Result<Fleet, Problem> {
        get(view.api_path()).await
    }

    /// `GET /api/pumps/{id}`: one pump.
    pub async fn pump(id: i64) -> Result<Pump, Problem> {
        get(format!("/api/pumps/{id}")).await
    }

    /// `POST /api/pumps`: register a pump.
    pub async fn create_pump(body: &PumpBody) -> Result<Pump, Problem> {
        post("/api/pumps", body).await
    }

    /// `PATCH /api/pumps/{id}`: change a pump's data.
    pub async fn patch_pump(id: i64, change: &PumpChange) -> Result<Pump, Problem> {
        patch(&format!("/api/pumps/{id}"), change).await
    }

    /// `GET /api/pumps/{id}/history`: a pump's leakage history, trend and events.
    pub async fn pump_history(id: i64) -> Result<History, Problem> {
        get(format!("/api/pumps/{id}/history")).await
    }

    /// `GET /api/pump-types`: every pump type.
    pub async fn pump_types() -> Result<Vec<PumpType>, Problem> {
        get("/api/pump-types").await
    }

    /// `POST /api/pump-types/{id}/activate`: make an estimator the type's active one.
    pub async fn activate_estimator(
        type_id: i64,
        body: &ActivateRequest,
    ) -> Result<Activated, Problem> {
        post(&format!("/api/pump-types/{type_id}/activate"), body).await
    }

    /// `GET /api/estimators`: every estimator.
    pub async fn estimators() -> Result<Vec<EstimatorSummary>, Problem> {
        get("/api/estimators").await
    }

    /// `GET /api/estimators/{id}`: one estimator with its cross-validation.
    pub async fn estimator(id: i64) -> Result<EstimatorDetail, Problem> {
        get(format!("/api/estimators/{id}")).await
    }

    /// `GET /api/datasets`: every training set.
    pub async fn datasets() -> Result<Vec<Dataset>, Problem> {
        get("/api/datasets").await
    }

    /// `GET /api/tests?pump_id=…`: a pump's tests (see [`tests_of_pump_path`]).
    pub async fn tests_of_pump(pump_id: i64) -> Result<Vec<StepTest>, Problem> {
        get(tests_of_pump_path(pump_id)).await
    }

    /// `GET /api/tests/{id}`: one step test with its assessment.
    pub async fn step_test(id: i64) -> Result<StepTest, Problem> {
        get(format!("/api/tests/{id}")).await
    }

    /// `GET /api/tests/{id}/channels`: filtered and raw channels (see [`signals_path`]).
    pub async fn test_signals(
        test_id: i64,
        span_s: Option<(f64, f64)>,
        points: usize,
    ) -> Result<Channels, Problem> {
        get(signals_path(test_id, span_s, points)).await
    }

    /// `GET /api/tests/{id}/steps`: a test's steps and why any was rejected.
    pub async fn test_steps(test_id: i64) -> Result<Steps, Problem> {
        get(format!("/api/tests/{test_id}/steps")).await
    }

    /// `GET /api/tests/{id}/simulated`: one step beside the model (see [`simulated_path`]).
    pub async fn test_simulated(test_id: i64, step: Option<usize>) -> Result<Simulated, Problem> {
        get(simulated_path(test_id, step)).await
    }

    /// `GET /api/tests/{id}/spectra`: amplitude spectra of the raw and filtered signals.
    pub async fn test_spectra(test_id: i64) -> Result<Spectra, Problem> {
        get(format!("/api/tests/{test_id}/spectra")).await
    }

    /// `POST /api/logs/inspect`: read a log as the form says, without storing it.
    pub async fn inspect_log(form: web_sys::FormData) -> Result<Inspection, Problem> {
        post_form("/api/logs/inspect", form).await
    }

    /// `POST /api/tests`: upload a log, with upload progress (0–1) to `on_progress`.
    pub async fn upload_test(
        form: web_sys::FormData,
        on_progress: impl Fn(f64) + 'static,
    ) -> Result<Uploaded, Problem> {
        upload_with_progress("/api/tests", form, on_progress).await
    }

    /// `GET /api/bench-profiles`: the saved bench profiles.
    pub async fn bench_profiles() -> Result<Vec<BenchProfile>, Problem> {
        get("/api/bench-profiles").await
    }

    /// `POST /api/bench-profiles`: save a bench profile.
    pub async fn create_bench_profile(body: &ProfileBody) -> Result<BenchProfile, Problem> {
        post("/api/bench-profiles", body).await
    }

    /// `POST /api/simulate`: the step-test transient for a pump's factors.
    pub async fn simulate(request: &SimulateRequest) -> Result<SimulateResponse, Problem> {
        post("/api/simulate", request).await
    }

    /// `GET /api/events?…`: events, those not acknowledged first (see [`events_path`]).
    pub async fn events(
        site: Option<String>,
        pump_id: Option<i64>,
    ) -> Result<Vec<pumpwatch_wire::alerts::Event>, Problem> {
        get(events_path(site.as_deref(), pump_id, 500)).await
    }

    /// `POST /api/events/{id}/acknowledge`: acknowledge event `id` with `note`.
    pub async fn acknowledge_event(
        id: i64,
        note: String,
    ) -> Result<pumpwatch_wire::alerts::Event, Problem> {
        let body = pumpwatch_wire::alerts::Acknowledge { note };
        post(&format!("/api/events/{id}/acknowledge"), &body).await
    }

    /// `GET /api/subscriptions`: every alert subscription.
    pub async fn subscriptions() -> Result<Vec<pumpwatch_wire::alerts::Subscription>, Problem> {
        get("/api/subscriptions").await
    }

    /// `POST /api/subscriptions`: subscribe to alerts.
    pub async fn create_subscription(
        body: &pumpwatch_wire::alerts::NewSubscription,
    ) -> Result<pumpwatch_wire::alerts::Subscription, Problem> {
        post("/api/subscriptions", body).await
    }

    /// `POST /api/subscriptions/{id}/test`: "send a test" to subscription `id`.
    pub async fn test_subscription(id: i64) -> Result<pumpwatch_wire::alerts::TestSent, Problem> {
        post(
            &format!("/api/subscriptions/{id}/test"),
            &serde_json::json!({}),
        )
        .await
    }

    /// `POST /api/subscriptions/{id}/pause`: pause or resume subscription `id`.
    pub async fn pause_subscription(
        id: i64,
        paused: bool,
    ) -> Result<pumpwatch_wire::alerts::Subscription, Problem> {
        let body = pumpwatch_wire::alerts::Pause { paused };
        post(&format!("/api/subscriptions/{id}/pause"), &body).await
    }

    /// `GET /api/subscriptions/{id}/deliveries`: subscription `id`'s delivery log, newest first.
    pub async fn deliveries(id: i64) -> Result<Vec<pumpwatch_wire::alerts::Delivery>, Problem> {
        get(format!("/api/subscriptions/{id}/deliveries")).await
    }

    /// `GET /api/jobs?limit=…`: the newest `limit` jobs.
    pub async fn jobs(limit: usize) -> Result<Vec<Job>, Problem> {
        get(format!("/api/jobs?limit={limit}")).await
    }

    /// `GET /api/jobs/{id}`: one job.
    pub async fn job(id: i64) -> Result<Job, Problem> {
        get(format!("/api/jobs/{id}")).await
    }

    /// `POST /api/jobs`: start a job.
    pub async fn start_job(request: &JobRequest) -> Result<Job, Problem> {
        post("/api/jobs", request).await
    }

    /// `POST /api/jobs/{id}/cancel`: cancel a queued or running job.
    pub async fn cancel_job(id: i64) -> Result<Job, Problem> {
        post(&format!("/api/jobs/{id}/cancel"), &serde_json::json!({})).await
    }

    /// POST a multipart form with upload progress (0–1) reported to `on_progress`; resolves
    /// with the parsed answer (201 or 200) or the problem.
    async fn upload_with_progress<T: DeserializeOwned + 'static>(
        url: &str,
        form: web_sys::FormData,
        on_progress: impl Fn(f64) + 'static,
    ) -> Result<T, Problem> {
        let xhr = web_sys::XmlHttpRequest::new().map_err(|e| transport(format!("{e:?}")))?;
        xhr.open("POST", url)
            .map_err(|e| transport(format!("{e:?}")))?;
        let progress =
            Closure::<dyn Fn(web_sys::ProgressEvent)>::new(move |e: web_sys::ProgressEvent| {
                if e.length_computable() && e.total() > 0.0 {
                    on_progress(e.loaded() / e.total());
                }
            });
        if let Ok(upload) = xhr.upload() {
            upload.set_onprogress(Some(progress.as_ref().unchecked_ref()));
        }
        let (tx, rx) = futures_channel::oneshot::channel::<()>();
        let tx = std::cell::RefCell::new(Some(tx));
        let done = Closure::<dyn Fn()>::new(move || {
            if let Some(tx) = tx.borrow_mut().take() {
                let _ = tx.send(());
            }
        });
        xhr.set_onloadend(Some(done.as_ref().unchecked_ref()));
        xhr.send_with_opt_form_data(Some(&form))
            .map_err(|e| transport(format!("{e:?}")))?;
        let _ = rx.await;
        drop((progress, done));
        let status = xhr.status().unwrap_or(0);
        let text = xhr.response_text().ok().flatten().unwrap_or_default();
        if status == 0 {
            return Err(Problem::transport("the upload did not reach the server"));
        }
        if (200..300).contains(&status) {
            serde_json::from_str(&text).map_err(transport)
        } else {
            if status == 401 {
                to_sign_in();
            }
            let mut p: Problem = serde_json::from_str(&text).unwrap_or_else(|_| Problem {
                title: format!("HTTP {status}"),
                ..Problem::default()
            });
            p.status = status;
            Err(p)
        }
    }

    /// `GET /api/jobs/{id}/events` (an event stream): `on_progress` for each `progress`, `on_end`
    /// once with the finished job. Dropping the returned handle closes the stream.
    pub fn follow_job(
        id: i64,
        on_progress: impl Fn(JobProgress) + 'static,
        on_end: impl Fn(Job) + 'static,
    ) -> Option<JobStream> {
        let source = web_sys::EventSource::new(&format!("/api/jobs/{id}/events")).ok()?;
        let progress =
            Closure::<dyn Fn(web_sys::MessageEvent)>::new(move |e: web_sys::MessageEvent| {
                if let Some(text) = e.data().as_string()
                    && let Ok(p) = serde_json::from_str::<JobProgress>(&text)
                {
                    on_progress(p);
                }
            });
        let closer = source.clone();
        let end = Closure::<dyn Fn(web_sys::MessageEvent)>::new(move |e: web_sys::MessageEvent| {
            // The stream ends after `end`; without close() the browser would reconnect.
            closer.close();
            if let Some(text) = e.data().as_string()
                && let Ok(job) = serde_json::from_str::<Job>(&text)
            {
                on_end(job);
            }
        });
        source
            .add_event_listener_with_callback("progress", progress.as_ref().unchecked_ref())
            .ok()?;
        source
            .add_event_listener_with_callback("end", end.as_ref().unchecked_ref())
            .ok()?;
        Some(JobStream {
            source,
            _closures: (progress, end),
        })
    }

    /// A stream's message handler, kept alive as long as the stream.
    type Handler = Closure<dyn Fn(web_sys::MessageEvent)>;

    /// An open job event stream.
    pub struct JobStream {
        source: web_sys::EventSource,
        /// The progress and end handlers.
        _closures: (Handler, Handler),
    }

    impl std::fmt::Debug for JobStream {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("JobStream")
        }
    }

    impl Drop for JobStream {
        fn drop(&mut self) {
            self.source.close();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channel_paths_carry_the_span_points_and_filter() {
        assert_eq!(
            channels_path(7, None, 1200, false),
            "/api/tests/7/channels?points=1200"
        );
        assert_eq!(
            channels_path(7, Some((1.5, 2.25)), 800, true),
            "/api/tests/7/channels?points=800&from_s=1.5&to_s=2.25&filtered=true"
        );
        assert_eq!(
            signals_path(7, None, 960),
            "/api/tests/7/channels?points=960&filtered=true&with_raw=true"
        );
        assert_eq!(simulated_path(3, Some(2)), "/api/tests/3/simulated?step=2");
        assert_eq!(simulated_path(3, None), "/api/tests/3/simulated");
    }

    #[test]
    fn download_paths_name_the_test_and_the_pump() {
        assert_eq!(test_file_path(12), "/api/tests/12/file");
        assert_eq!(history_csv_path(4), "/api/pumps/4/history.csv");
        assert_eq!(tests_of_pump_path(4), "/api/tests?pump_id=4");
    }

    #[test]
    fn event_paths_encode_the_site() {
        assert_eq!(events_path(None, None, 50), "/api/events?limit=50");
        assert_eq!(
            events_path(Some("Plant A & B"), Some(4), 10),
            "/api/events?limit=10&site=Plant%20A%20%26%20B&pump_id=4"
        );
    }

    #[test]
    fn sign_in_returns_only_to_paths_of_this_app() {
        assert_eq!(safe_next(Some("/pumps/3")), "/pumps/3");
        assert_eq!(safe_next(Some("//evil.example")), "/");
        assert_eq!(safe_next(Some("https://evil.example")), "/");
        assert_eq!(safe_next(Some("/login?next=/x")), "/");
        assert_eq!(safe_next(None), "/");
    }
}
