//! `GET /metrics` and `GET /openapi.json`.

use axum::body::Body;
use axum::extract::State;
use axum::http::{header, HeaderValue, Response};

use crate::service::metrics::METRICS_CONTENT_TYPE;
use crate::service::state::AppState;

/// Prometheus metrics (OpenMetrics text): request counts and latencies by route and status,
/// simulations run, cache hits/misses/size, blocking-pool queue depth, studies run by kind and
/// outcome, study events by source, jobs by state, job queue depth, jobs pruned.
#[utoipa::path(get, path = "/metrics", tag = "operations", operation_id = "metrics",
    responses((status = 200, description = "The metrics.", body = String,
               content_type = "application/openmetrics-text")))]
pub async fn metrics(State(state): State<AppState>) -> Response<Body> {
    let text = state.metrics.render(state.results.cache().stats().await, state.jobs.counts().await);
    let mut res = Response::new(Body::from(text));
    res.headers_mut().insert(header::CONTENT_TYPE, HeaderValue::from_static(METRICS_CONTENT_TYPE));
    res
}

/// This OpenAPI document.
#[utoipa::path(get, path = "/openapi.json", tag = "operations", operation_id = "openapi",
    responses((status = 200, description = "The OpenAPI 3.1 document of this API.",
               body = Object, content_type = "application/json")))]
pub async fn openapi(State(state): State<AppState>) -> Response<Body> {
    let mut res = Response::new(Body::from(state.openapi_json.clone()));
    res.headers_mut().insert(header::CONTENT_TYPE, HeaderValue::from_static("application/json"));
    res
}
