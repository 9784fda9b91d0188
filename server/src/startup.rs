//! Building the router and running the server: the database, the first admin, the job workers,
//! the demo fleet, and a graceful shutdown.

use std::{net::SocketAddr, sync::Arc, sync::atomic::Ordering, time::Duration};

use anyhow::Context as _;
use axum::{
    Extension, Router,
    extract::{DefaultBodyLimit, Request, State},
    middleware::{self, Next},
    response::{IntoResponse, Response},
};
use tokio::net::TcpListener;
use tower_http::{
    compression::{Compression, CompressionLevel},
    services::{ServeDir, ServeFile},
    trace::TraceLayer,
};

use crate::{
    auth::{password, secret},
    config::{MigrateStoreArgs, ServeArgs, WorkerArgs},
    db, demo,
    domain::Role,
    error::ApiError,
    jobs::runner,
    routes::{self, openapi},
    state::{AppState, Settings},
};

/// The whole HTTP surface: the API, `/healthz`, and the frontend for every other path
/// (unknown paths get `index.html`, so client-side routes survive a reload).
pub fn app(state: AppState) -> Router {
    let (router, mut doc) = routes::api().split_for_parts();
    openapi::annotate(&mut doc);
    let doc = openapi::to_json(&doc);
    let index = ServeFile::new(state.static_dir.join("index.html"));
    // The bundle's `.br`/`.gz` siblings (`cargo xtask frontend` writes them) are sent as they
    // are to a browser that takes them; anything else is compressed as it is sent (quality 5:
    // a 2 MB bundle without its siblings in tens of ms, not seconds).
    let frontend = ServeDir::new(&state.static_dir)
        .precompressed_br()
        .precompressed_gzip()
        .fallback(index);
    let frontend = Compression::new(frontend).quality(CompressionLevel::Precise(5));
    let frontend = Router::new()
        .fallback_service(frontend)
        .layer(middleware::map_response(static_cache));
    router
        .layer(Extension(openapi::Document(Arc::new(doc))))
        .layer(DefaultBodyLimit::max(state.settings.max_upload_bytes))
        .layer(middleware::from_fn_with_state(
            state.clone(),
            request_timeout,
        ))
        .fallback_service(frontend)
        .layer(TraceLayer::new_for_http())
        .with_state(state)
}

/// The frontend's files keep their names from build to build (`/pkg/frontend_bg.wasm`), so the
/// browser keeps them but asks each time whether they changed (`Last-Modified` → 304). Every
/// answer may differ by `Accept-Encoding` (ServeDir leaves `Vary` off a precompressed sibling):
/// a cache must not hand a `.br` answer to a client that did not ask for Brotli.
async fn static_cache(mut response: Response) -> Response {
    use axum::http::{HeaderValue, header};
    let headers = response.headers_mut();
    headers.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    let varies = headers
        .get_all(header::VARY)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|v| v.trim().eq_ignore_ascii_case("accept-encoding"));
    if !varies {
        headers.append(header::VARY, HeaderValue::from_static("accept-encoding"));
    }
    response
}

/// Answer 503 (problem+json) when a request takes longer than the timeout; event streams are
/// meant to last and are left alone.
async fn request_timeout(State(state): State<AppState>, request: Request, next: Next) -> Response {
    if request.uri().path().ends_with("/events") {
        return next.run(request).await;
    }
    let limit = state.settings.request_timeout;
    match tokio::time::timeout(limit, next.run(request)).await {
        Ok(response) => response,
        Err(_) => ApiError::Timeout(limit.as_secs_f64()).into_response(),
    }
}

/// Serve `app(state)` on `listener` until Ctrl-C or SIGTERM.
pub async fn run(listener: TcpListener, state: AppState) -> std::io::Result<()> {
    axum::serve(
        listener,
        app(state).into_make_service_with_connect_info::<SocketAddr>(),
    )
    .with_graceful_shutdown(shutdown_signal())
    .await
}

/// The first account on an empty database: `admin_user` with `admin_password`, or a generated
/// password printed once to the log.
pub async fn bootstrap_admin(
    pool: &db::Db,
    admin_user: &str,
    admin_password: Option<&str>,
) -> anyhow::Result<()> {
    if db::users::count(pool).await? > 0 {
        return Ok(());
    }
    let (password, generated) = match admin_password {
        Some(p) => {
            password::check_new(p).map_err(|m| anyhow::anyhow!("PUMPWATCH_ADMIN_PASSWORD {m}"))?;
            (p.to_owned(), false)
        }
        None => (secret::new_password(), true),
    };
    let hash = password::hash(&password)?;
    db::users::insert(pool, admin_user, Role::Admin, &hash).await?;
    if generated {
        tracing::warn!(
            "created the admin account {admin_user:?} with the generated password {password} \
             (shown once: sign in and change it, or set PUMPWATCH_ADMIN_PASSWORD on a new database)"
        );
    } else {
        tracing::info!(
            "created the admin account {admin_user:?} (password from PUMPWATCH_ADMIN_PASSWORD)"
        );
    }
    Ok(())
}

/// `pumpwatch serve`: open and migrate the database, make the first admin, start the workers
/// (and the demo), bind, serve; at SIGINT/SIGTERM stop taking requests, let running jobs reach
/// a safe point (they park as queued), and end.
pub async fn serve(args: ServeArgs) -> anyhow::Result<()> {
    let pool = db::connect(&args.database)
        .await
        .with_context(|| format!("opening the database {}", args.database))?;
    bootstrap_admin(&pool, &args.admin_user, args.admin_password.as_deref()).await?;
    if !args.static_dir.join("index.html").is_file() {
        tracing::warn!(
            "no {}/index.html: the page will 404; `cargo xtask frontend` builds the bundle",
            args.static_dir.display()
        );
    }
    let listener = TcpListener::bind(args.addr)
        .await
        .with_context(|| format!("binding {}", args.addr))?;
    let addr = listener.local_addr()?;
    let mut settings = Settings::from(&args);
    // The links in alerts name the port actually bound (`--addr …:0` picks one).
    settings.alerts = args.alerts.settings(Some(addr));
    let state = AppState::with_settings(pool, args.static_dir.clone(), settings);
    let mut workers = runner::spawn_workers(&state, args.workers);
    if args.demo {
        let demo_state = state.clone();
        tokio::spawn(async move {
            if let Err(err) = demo::seed(&demo_state).await {
                tracing::error!(error = ?err, "seeding the demo fleet failed");
            }
        });
    }
    tracing::info!(backend = state.db.backend().name(), "store open");
    // Tests and scripts read the address from the end of this line: no fields after it.
    tracing::info!("listening on http://{addr}");
    run(listener, state.clone()).await?;
    stop(&state, &mut workers).await;
    Ok(())
}

/// `pumpwatch worker`: open and migrate the store, run `args.workers` job workers until SIGINT
/// or SIGTERM, then let running jobs reach a safe point (they park as queued) and end.
pub async fn work(args: WorkerArgs) -> anyhow::Result<()> {
    let pool = db::connect(&args.database)
        .await
        .with_context(|| format!("opening the database {}", args.database))?;
    let settings = Settings {
        job_lease: Duration::from_secs(args.job_lease_s.max(1)),
        alerts: args.alerts.settings(None),
        ..Settings::default()
    };
    let state = AppState::with_settings(pool, Default::default(), settings);
    let mut workers = runner::spawn_workers(&state, args.workers);
    tracing::info!(
        backend = state.db.backend().name(),
        workers = args.workers,
        worker = %state.worker_id,
        "running jobs"
    );
    shutdown_signal().await;
    stop(&state, &mut workers).await;
    Ok(())
}

/// `pumpwatch migrate-store`: copy `--from` into the empty `--to`, check it, and print each
/// table's row count and hash (the same on both stores).
pub async fn migrate_store(args: MigrateStoreArgs) -> anyhow::Result<()> {
    let from = db::connect(&args.from)
        .await
        .with_context(|| format!("opening the database {}", args.from))?;
    let to = db::connect(&args.to)
        .await
        .with_context(|| format!("opening the database {}", args.to))?;
    let sums = db::copy::copy_store(&from, &to).await?;
    println!("{:<14} {:>9}  sha256 of the rows", "table", "rows");
    for sum in &sums {
        println!("{:<14} {:>9}  {}", sum.table, sum.rows, sum.sha256);
    }
    println!(
        "copied {} rows of {} tables from {} to {}: counts and hashes agree",
        sums.iter().map(|s| s.rows).sum::<u64>(),
        sums.len(),
        from.backend().name(),
        to.backend().name()
    );
    from.close().await;
    to.close().await;
    Ok(())
}

/// Stop claiming, let running jobs park at their next safe point, close the store.
async fn stop(state: &AppState, workers: &mut tokio::task::JoinSet<()>) {
    tracing::info!("stopping: running jobs park at their next safe point");
    state.shutting_down.store(true, Ordering::SeqCst);
    state.job_queued.notify_waiters();
    let drained = tokio::time::timeout(Duration::from_secs(30), async {
        while workers.join_next().await.is_some() {}
    })
    .await;
    if drained.is_err() {
        tracing::warn!("jobs did not stop within 30 s; their leases will expire");
    }
    state.db.close().await;
    tracing::info!("stopped");
}

async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut signal) => {
                signal.recv().await;
            }
            Err(_) => std::future::pending().await,
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {},
        () = terminate => {},
    }
}
