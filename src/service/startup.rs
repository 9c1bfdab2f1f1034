//! Building the application, binding, serving, and shutting down gracefully.

use std::future::Future;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use axum::extract::DefaultBodyLimit;
use axum::http::{header, HeaderName, HeaderValue, Method, Request, StatusCode};
use axum::routing::{get, post};
use axum::Router;
use bytes::Bytes;
use tokio::net::TcpListener;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::compression::CompressionLayer;
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::limit::RequestBodyLimitLayer;
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::timeout::TimeoutLayer;
use tower_http::trace::{DefaultOnResponse, TraceLayer};
use tracing::Level;

use super::cache::{MemoryCache, ResultCache};
use super::compute::{Engine, ShaftslamEngine};
use super::config::{ServeArgs, Settings};
use super::jobs::embedded::EmbeddedJobs;
use super::jobs::store::{JobStore, StoreError};
use super::jobs::Jobs;
use super::metrics::{self, Metrics};
use super::pool::BlockingPool;
use super::problem::{self, ApiError};
use super::redis::cache::RedisCache;
use super::redis::jobs::RedisJobs;
use super::redis::{ConnectError, Shared};
use super::results::Results;
use super::state::{AppState, Inner};
use super::studies::{StudyContext, StudyPool, WorkLimits};
use super::{docs, openapi, routes, telemetry};

const X_REQUEST_ID: HeaderName = HeaderName::from_static("x-request-id");

/// The job store of `settings` (`jobs.data_dir`; an empty path: none, jobs in memory only).
pub fn open_store(settings: &Settings) -> Result<Option<JobStore>, StoreError> {
    let dir = &settings.jobs.data_dir;
    if dir.as_os_str().is_empty() {
        return Ok(None);
    }
    JobStore::open(dir).map(Some)
}

/// The state of a server with the given settings, engine and cache; the job store is opened
/// from the settings (panics if it cannot be: use [`state_with_store`] to handle that).
pub fn state_with(settings: Settings, engine: Arc<dyn Engine>, cache: Arc<dyn ResultCache>) -> AppState {
    let store = open_store(&settings).unwrap_or_else(|e| panic!("{e}"));
    state_with_store(settings, engine, cache, store)
}

/// The state of a single-process server (the embedded job store) with the given settings,
/// engine, cache and job store.
pub fn state_with_store(
    settings: Settings,
    engine: Arc<dyn Engine>,
    cache: Arc<dyn ResultCache>,
    store: Option<JobStore>,
) -> AppState {
    let metrics = Arc::new(Metrics::new());
    let job_pool = job_pool(&settings, &cache, &metrics);
    let jobs = EmbeddedJobs::new(&settings.jobs, job_pool, cache.clone(), metrics.clone(), store);
    state_of(settings, engine, cache, Arc::new(jobs), None, metrics)
}

/// The state of a replica of a multi-replica deployment: cache and jobs in the shared store
/// (`redis.url`), which must answer (the error names the URL).
pub async fn state_shared(settings: Settings, engine: Arc<dyn Engine>) -> Result<AppState, ConnectError> {
    let metrics = Arc::new(Metrics::new());
    let shared = Shared::connect(&settings.redis, metrics.clone()).await?;
    let cache: Arc<dyn ResultCache> = Arc::new(RedisCache::new(shared.clone()));
    let job_pool = job_pool(&settings, &cache, &metrics);
    let jobs = RedisJobs::new(
        shared.clone(),
        &settings.jobs,
        job_pool,
        cache.clone(),
        metrics.clone(),
        work_limits(&settings),
    );
    super::redis::queue::start(&jobs, settings.jobs.max_running).await;
    Ok(state_of(settings, engine, cache, Arc::new(jobs), Some(shared), metrics))
}

/// The pool jobs run on (whole, or chunk by chunk): `jobs.threads` at `jobs.nice`, at most
/// `jobs.max_running` at once.
fn job_pool(settings: &Settings, cache: &Arc<dyn ResultCache>, metrics: &Arc<Metrics>) -> StudyPool {
    let context = StudyContext { cache: cache.clone(), metrics: metrics.clone() };
    let admission = (settings.jobs.max_running, settings.jobs.retry_after_s);
    StudyPool::new("shaftslam-job", settings.job_threads(), settings.jobs.nice, admission, context)
}

fn state_of(
    settings: Settings,
    engine: Arc<dyn Engine>,
    cache: Arc<dyn ResultCache>,
    jobs: Arc<dyn Jobs>,
    shared: Option<Shared>,
    metrics: Arc<Metrics>,
) -> AppState {
    let pool = BlockingPool::new(settings.pool_size(), settings.pool.queue, metrics.clone());
    let study_pool = StudyPool::new(
        "shaftslam-study",
        settings.study_threads(),
        settings.studies.nice,
        (settings.studies.max_concurrent, settings.studies.retry_after_s),
        StudyContext { cache: cache.clone(), metrics: metrics.clone() },
    );
    AppState::new(Inner {
        limits: settings.engine_limits(),
        work_limits: work_limits(&settings),
        study_pool,
        jobs,
        shared,
        openapi_json: Bytes::from(openapi::json(&settings)),
        engine,
        results: Arc::new(Results::new(cache, metrics.clone())),
        pool,
        metrics,
        ready: AtomicBool::new(true),
        settings,
    })
}

/// The state of a server with the real engine: shared (`redis.url`) or single-process
/// (in-memory cache, embedded job store).
pub async fn state(settings: Settings) -> Result<AppState, ServeError> {
    if settings.redis.enabled() {
        return state_shared(settings, Arc::new(ShaftslamEngine)).await.map_err(|e| {
            ServeError::Io("connecting to the shared store".into(), std::io::Error::other(e.0))
        });
    }
    let store = open_store(&settings)
        .map_err(|e| ServeError::Io("opening the job store".into(), std::io::Error::other(e.to_string())))?;
    let idle = match settings.cache.idle_timeout_s {
        0 => None,
        s => Some(Duration::from_secs(s)),
    };
    let cache = Arc::new(MemoryCache::new(settings.cache.max_bytes, idle));
    Ok(state_with_store(settings, Arc::new(ShaftslamEngine), cache, store))
}

/// The whole HTTP application: routes and middleware.
pub fn router(state: AppState) -> Router {
    let s = &state.settings;
    let api = Router::new()
        .route("/v1/simulations", post(routes::simulations::create))
        .route("/v1/simulations/{id}", get(routes::simulations::get))
        .route("/v1/simulations/{id}/csv", get(routes::simulations::get_csv))
        .route("/v1/simulations/{id}/report", get(routes::simulations::report))
        .route("/v1/studies/impact-sweep", post(routes::studies::impact_sweep))
        .route("/v1/studies/worst-case", post(routes::studies::worst_case))
        .route("/v1/studies/parametric", post(routes::studies::parametric))
        .route("/v1/studies/{id}", get(routes::studies::get))
        .route("/v1/studies/{id}/csv", get(routes::studies::get_csv))
        .route("/v1/studies/{id}/report", get(routes::studies::report))
        .route("/v1/sustained-slamming", post(routes::sustained::create))
        .route("/v1/studies/sustained-monte-carlo", post(routes::sustained::monte_carlo))
        .route("/v1/jobs/{id}", get(routes::jobs::get).delete(routes::jobs::delete))
        .route("/v1/jobs/{id}/result", get(routes::jobs::result))
        .route("/v1/jobs/{id}/result/csv", get(routes::jobs::result_csv))
        .route("/v1/jobs/{id}/report", get(routes::jobs::report))
        .route("/v1/force-deflection", post(routes::force_deflection::create))
        .route("/healthz", get(routes::health::healthz))
        .route("/readyz", get(routes::health::readyz))
        .route("/metrics", get(routes::meta::metrics))
        .route("/openapi.json", get(routes::meta::openapi))
        .merge(docs::router())
        .merge(routes::frontend::router())
        // The time limit and the panic catcher are per route, inside the route's tag, so that
        // their 503 and 500 answers are counted under the route that gave them (outside the
        // router the tag is lost with the dropped handler: they counted as `unmatched`).
        // The fallback's 404 needs neither.
        .route_layer(TimeoutLayer::with_status_code(
            StatusCode::SERVICE_UNAVAILABLE,
            Duration::from_millis(s.server.request_timeout_ms),
        ))
        .route_layer(CatchPanicLayer::custom(|_| {
            use axum::response::IntoResponse;
            ApiError::internal("the request handler panicked; the server keeps serving").into_response()
        }))
        .route_layer(axum::middleware::from_fn(metrics::tag_route))
        .fallback(not_found)
        .layer(DefaultBodyLimit::disable())
        .with_state(state.clone());
    let metrics = state.metrics.clone();

    let trace = TraceLayer::new_for_http()
        .make_span_with(|req: &Request<_>| {
            let id = req.headers().get(&X_REQUEST_ID).and_then(|v| v.to_str().ok()).unwrap_or("");
            tracing::info_span!("request", method = %req.method(), uri = %req.uri(), request_id = %id)
        })
        .on_request(())
        .on_response(DefaultOnResponse::new().level(Level::INFO));

    // Router::layer: the last layer added is the outermost.
    let api = api
        .layer(RequestBodyLimitLayer::new(s.server.body_limit_bytes))
        .layer(axum::middleware::from_fn(problem::problemify))
        .layer(CompressionLayer::new().gzip(true).br(true));
    let api = match cors(s) {
        Some(cors) => api.layer(cors),
        None => api,
    };
    api.layer(axum::middleware::from_fn_with_state(metrics, metrics::track))
        .layer(PropagateRequestIdLayer::new(X_REQUEST_ID))
        .layer(trace)
        .layer(SetRequestIdLayer::new(X_REQUEST_ID, MakeRequestUuid))
}

fn cors(s: &Settings) -> Option<CorsLayer> {
    let origins = &s.cors.allowed_origins;
    if origins.is_empty() {
        return None;
    }
    let allow = if origins.iter().any(|o| o == "*") {
        AllowOrigin::any()
    } else {
        AllowOrigin::list(origins.iter().filter_map(|o| HeaderValue::from_str(o).ok()))
    };
    Some(
        CorsLayer::new()
            .allow_origin(allow)
            .allow_methods([Method::GET, Method::POST, Method::DELETE, Method::OPTIONS])
            .allow_headers([header::CONTENT_TYPE, header::ACCEPT, header::IF_NONE_MATCH, X_REQUEST_ID])
            .expose_headers([
                header::ETAG,
                header::LOCATION,
                header::RETRY_AFTER,
                HeaderName::from_static("x-cache"),
                X_REQUEST_ID,
            ])
            .max_age(Duration::from_secs(s.cors.max_age_s)),
    )
}

async fn not_found(uri: axum::http::Uri) -> ApiError {
    ApiError::plain(
        StatusCode::NOT_FOUND,
        format!("no such path: {}; the API is described at /docs and /openapi.json", uri.path()),
    )
}

/// Serves `router` on `listener` until `shutdown` completes, then stops accepting, lets
/// in-flight requests finish (at most `grace`), and returns.
///
/// The accept loop is hyper-util's, not `axum::serve`, because `axum::serve` sets no timer and
/// so no header read timeout: a client trickling its request head would hold a connection
/// forever. Here HTTP/1 request heads must arrive within `server.header_read_timeout_ms`.
///
/// HTTP/2 (h2c, prior knowledge) is served only with `http2.enabled`; otherwise the
/// connection speaks HTTP/1 only and an HTTP/2 preface ends it. HTTP/2 has no header read
/// timeout, so there keep-alive pings (`http2.keep_alive_*`) cut off a client that stalls or
/// vanishes, and the streams and header list of one connection are bounded.
pub async fn serve(
    listener: TcpListener,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    use hyper_util::rt::{TokioExecutor, TokioIo, TokioTimer};
    use hyper_util::server::conn::auto::Builder;
    use hyper_util::service::TowerToHyperService;
    use tower::ServiceExt;

    let grace = Duration::from_secs(state.settings.server.shutdown_grace_s);
    let header_timeout = Duration::from_millis(state.settings.server.header_read_timeout_ms.max(1));
    let h2 = state.settings.http2.clone();
    let app = router(state.clone());
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    // Every connection task holds a clone of `open_rx`; `open_tx.closed()` = all ended.
    let (open_tx, open_rx) = tokio::sync::watch::channel(());
    let signal = async move {
        shutdown.await;
        state.ready.store(false, Ordering::Relaxed);
        // Jobs cannot finish once the process ends: say so now (a crash is caught at the next
        // start instead).
        state.jobs.shut_down().await;
        tracing::info!("shutting down: no new connections, finishing in-flight requests");
    };
    tokio::pin!(signal);
    loop {
        let (stream, _peer) = tokio::select! {
            _ = &mut signal => break,
            accepted = listener.accept() => match accepted {
                Ok(a) => a,
                Err(e) => {
                    // Out of file descriptors and the like: keep serving the open ones.
                    tracing::warn!(error = %e, "accept failed");
                    tokio::time::sleep(Duration::from_millis(100)).await;
                    continue;
                }
            },
        };
        let service = TowerToHyperService::new(
            app.clone().map_request(|req: Request<hyper::body::Incoming>| req.map(axum::body::Body::new)),
        );
        let mut stop = stop_rx.clone();
        let open = open_rx.clone();
        let h2 = h2.clone();
        tokio::spawn(async move {
            let mut builder = Builder::new(TokioExecutor::new());
            if !h2.enabled {
                builder = builder.http1_only();
            }
            builder.http1().timer(TokioTimer::new()).header_read_timeout(header_timeout);
            builder
                .http2()
                .timer(TokioTimer::new())
                .max_concurrent_streams(h2.max_concurrent_streams)
                .keep_alive_interval(Duration::from_millis(h2.keep_alive_interval_ms))
                .keep_alive_timeout(Duration::from_millis(h2.keep_alive_timeout_ms))
                .max_header_list_size(h2.max_header_list_bytes);
            // Not `serve_connection_with_upgrades`: the API has no upgrades, and in hyper-util
            // 0.1.22 that path switches to HTTP/2 at a preface even with `http1_only`.
            let conn = builder.serve_connection(TokioIo::new(stream), service);
            tokio::pin!(conn);
            let mut stopping = false;
            loop {
                tokio::select! {
                    res = conn.as_mut() => {
                        if let Err(e) = res {
                            tracing::debug!(error = %e, "connection ended with an error");
                        }
                        break;
                    }
                    _ = stop.changed(), if !stopping => {
                        stopping = true;
                        conn.as_mut().graceful_shutdown();
                    }
                }
            }
            drop(open);
        });
    }
    drop(listener);
    let _ = stop_tx.send(true);
    drop(open_rx);
    tokio::select! {
        _ = open_tx.closed() => Ok(()),
        _ = tokio::time::sleep(grace) => {
            tracing::warn!(grace_s = grace.as_secs(), "in-flight requests did not finish in time; exiting anyway");
            Ok(())
        }
    }
}

/// Resolves on SIGINT (Ctrl-C) or SIGTERM.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = term => {},
    }
}

/// Errors that stop `shaftslam serve`.
#[derive(Debug)]
pub enum ServeError {
    Config(super::config::ConfigError),
    Io(String, std::io::Error),
}

impl std::fmt::Display for ServeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ServeError::Config(e) => write!(f, "{e}"),
            ServeError::Io(what, e) => write!(f, "{what}: {e}"),
        }
    }
}

impl std::error::Error for ServeError {}

/// `shaftslam serve`: loads settings, starts the runtime, serves until SIGTERM/SIGINT.
pub fn run(args: &ServeArgs) -> Result<(), ServeError> {
    let settings = Settings::load(args).map_err(ServeError::Config)?;
    telemetry::init(&settings.log);
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(settings.worker_threads())
        .thread_name("shaftslam-worker")
        .enable_all()
        .build()
        .map_err(|e| ServeError::Io("starting the runtime".into(), e))?;
    runtime.block_on(async move {
        // The state first: a shared store that does not answer stops the start before the
        // port is bound or "serving" is logged.
        let bind = settings.server.bind.clone();
        let (workers, pool, queue) = (settings.worker_threads(), settings.pool_size(), settings.pool.queue);
        let shared = settings.redis.enabled();
        let state = state(settings).await?;
        let listener =
            TcpListener::bind(&bind).await.map_err(|e| ServeError::Io(format!("binding {bind}"), e))?;
        let addr = listener.local_addr().map_or_else(|_| bind.clone(), |a: SocketAddr| a.to_string());
        tracing::info!(
            addr = %addr,
            workers,
            pool,
            queue,
            shared_store = shared,
            engine_version = super::domain::ENGINE_VERSION,
            "shaftslam serving; API docs at /docs"
        );
        serve(listener, state, shutdown_signal()).await.map_err(|e| ServeError::Io("serving".into(), e))
    })?;
    tracing::info!("stopped");
    Ok(())
}

/// The `serve` subcommand of the `shaftslam` binary: parses `args` (after `serve`), runs the
/// server and maps the outcome to an exit code.
pub fn serve_command(args: &[String]) -> std::process::ExitCode {
    use clap::Parser;

    #[derive(Parser)]
    #[command(name = "shaftslam serve", about = "Serve the HTTP API", version)]
    struct Cli {
        #[command(flatten)]
        args: ServeArgs,
    }

    let cli = Cli::parse_from(std::iter::once("shaftslam serve".to_string()).chain(args.iter().cloned()));
    match run(&cli.args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("shaftslam serve: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// The bounds of the work one request may plan, from the settings.
fn work_limits(settings: &Settings) -> WorkLimits {
    WorkLimits { studies: settings.study_limits(), sustained: settings.sustained_limits() }
}
