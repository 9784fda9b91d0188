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

    /// GET `url` (owned, so a resource's future may build it in place).
    pub async fn get<T: DeserializeOwned>(url: impl Into<String>) -> Result<T, Problem> {
        let url = url.into();
        send(Request::get(&url), &url).await
    }

    pub async fn post<B: Serialize, T: DeserializeOwned>(
        url: &str,
        body: &B,
    ) -> Result<T, Problem> {
        send_json(Request::post(url), url, body).await
    }

    pub async fn patch<B: Serialize, T: DeserializeOwned>(
        url: &str,
        body: &B,
    ) -> Result<T, Problem> {
        send_json(Request::patch(url), url, body).await
    }

    /// A POST with a multipart form (no progress: for small bodies and the preview).
    pub async fn post_form<T: DeserializeOwned>(
        url: &str,
        form: web_sys::FormData,
    ) -> Result<T, Problem> {
        let request = Request::post(url).body(form).map_err(transport)?;
        let response = request.send().await.map_err(transport)?;
        answer(response, url).await
    }

    pub async fn me() -> Result<SessionInfo, Problem> {
        get("/api/auth/me").await
    }

    pub async fn login(username: String, password: String) -> Result<SessionInfo, Problem> {
        post("/api/auth/login", &LoginRequest { username, password }).await
    }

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

    /// Events, those not acknowledged first (see [`events_path`]).
    pub async fn events(
        site: Option<String>,
        pump_id: Option<i64>,
    ) -> Result<Vec<pumpwatch_wire::alerts::Event>, Problem> {
        get(events_path(site.as_deref(), pump_id, 500)).await
    }

    /// Acknowledge event `id` with `note`.
    pub async fn acknowledge_event(
        id: i64,
        note: String,
    ) -> Result<pumpwatch_wire::alerts::Event, Problem> {
        let body = pumpwatch_wire::alerts::Acknowledge { note };
        post(&format!("/api/events/{id}/acknowledge"), &body).await
    }

    /// Every alert subscription.
    pub async fn subscriptions() -> Result<Vec<pumpwatch_wire::alerts::Subscription>, Problem> {
        get("/api/subscriptions").await
    }

    pub async fn create_subscription(
        body: &pumpwatch_wire::alerts::NewSubscription,
    ) -> Result<pumpwatch_wire::alerts::Subscription, Problem> {
        post("/api/subscriptions", body).await
    }

    /// "Send a test" to subscription `id`.
    pub async fn test_subscription(id: i64) -> Result<pumpwatch_wire::alerts::TestSent, Problem> {
        post(
            &format!("/api/subscriptions/{id}/test"),
            &serde_json::json!({}),
        )
        .await
    }

    pub async fn pause_subscription(
        id: i64,
        paused: bool,
    ) -> Result<pumpwatch_wire::alerts::Subscription, Problem> {
        let body = pumpwatch_wire::alerts::Pause { paused };
        post(&format!("/api/subscriptions/{id}/pause"), &body).await
    }

    /// Subscription `id`'s delivery log, newest first.
    pub async fn deliveries(id: i64) -> Result<Vec<pumpwatch_wire::alerts::Delivery>, Problem> {
        get(format!("/api/subscriptions/{id}/deliveries")).await
    }

    /// Start a job.
    pub async fn start_job(request: &JobRequest) -> Result<Job, Problem> {
        post("/api/jobs", request).await
    }

    /// POST a multipart form with upload progress (0–1) reported to `on_progress`; resolves
    /// with the parsed answer (201 or 200) or the problem.
    pub async fn upload_with_progress<T: DeserializeOwned + 'static>(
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

    /// Follow a job's events: `on_progress` for each `progress`, `on_end` once with the finished
    /// job. Dropping the returned handle closes the stream.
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
