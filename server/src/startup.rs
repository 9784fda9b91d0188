//! Building the router and running the server.

use anyhow::Context as _;
use axum::{
    Router,
    routing::{get, post},
};
use tokio::net::TcpListener;
use tower_http::{
    services::{ServeDir, ServeFile},
    trace::TraceLayer,
};

use crate::{config::ServeArgs, db, routes, state::AppState};

/// The whole HTTP surface: the API, `/healthz`, and the frontend for every other path
/// (unknown paths get `index.html`, so client-side routes survive a reload).
pub fn app(state: AppState) -> Router {
    let index = ServeFile::new(state.static_dir.join("index.html"));
    let frontend = ServeDir::new(&state.static_dir).fallback(index);
    let api = Router::new()
        .route("/simulate", post(routes::simulate::simulate))
        .fallback(routes::api_not_found);
    Router::new()
        .route("/healthz", get(routes::health::healthz))
        .nest("/api", api)
        .fallback_service(frontend)
        .layer(TraceLayer::new_for_http())
        .with_state(state)
}

/// Serve `app(state)` on `listener` until Ctrl-C or SIGTERM.
pub async fn run(listener: TcpListener, state: AppState) -> std::io::Result<()> {
    axum::serve(listener, app(state))
        .with_graceful_shutdown(shutdown_signal())
        .await
}

/// `pumpwatch serve`: open and migrate the database, bind, serve.
pub async fn serve(args: ServeArgs) -> anyhow::Result<()> {
    let db = db::connect(&args.database)
        .await
        .with_context(|| format!("opening the database {}", args.database))?;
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
    tracing::info!("listening on http://{addr}");
    run(listener, AppState::new(db, args.static_dir)).await?;
    tracing::info!("stopped");
    Ok(())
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
