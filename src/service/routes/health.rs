//! `GET /healthz` (liveness) and `GET /readyz` (readiness).

use std::sync::atomic::Ordering;

use axum::extract::State;
use axum::http::StatusCode;
use axum::Json;
use serde::Serialize;
use utoipa::ToSchema;

use crate::service::problem::{ApiError, Problem};
use crate::service::state::AppState;

/// Status of the process.
#[derive(Debug, Serialize, ToSchema)]
pub struct Health {
    /// `ok` (liveness), `ready` (readiness), or `degraded` (ready, but the shared store is
    /// unreachable: single cases are answered, job routes answer 503).
    #[schema(example = "ok")]
    pub status: &'static str,
    /// Version of the engine that computes results (part of every result id).
    pub engine_version: &'static str,
    /// In a multi-replica deployment (`redis.url`), whether the shared store answers: `up` or
    /// `unreachable`. Absent for a single process.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shared_store: Option<&'static str>,
}

/// Liveness: the process is up and answering.
#[utoipa::path(get, path = "/healthz", tag = "operations", operation_id = "healthz",
    responses((status = 200, description = "Alive.", body = Health)))]
pub async fn healthz() -> Json<Health> {
    Json(Health { status: "ok", engine_version: crate::service::domain::ENGINE_VERSION, shared_store: None })
}

/// Readiness: the server accepts work (503 once shutdown has begun).
///
/// A replica whose shared store (Redis) is unreachable stays ready, with `status: degraded`:
/// it still answers single cases, and taking every replica out of the load balancer when
/// Redis goes would turn a partial outage into a total one. Monitor `shared_store` (or the
/// `shaftslam_redis_up` metric) to alert on it.
#[utoipa::path(get, path = "/readyz", tag = "operations", operation_id = "readyz",
    responses(
        (status = 200, description = "Ready.", body = Health),
        (status = 503, description = "Shutting down.", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn readyz(State(state): State<AppState>) -> Result<Json<Health>, ApiError> {
    if state.ready.load(Ordering::Relaxed) {
        let shared_store = state.shared.as_ref().map(|s| if s.is_up() { "up" } else { "unreachable" });
        let status = if shared_store == Some("unreachable") { "degraded" } else { "ready" };
        Ok(Json(Health { status, engine_version: crate::service::domain::ENGINE_VERSION, shared_store }))
    } else {
        Err(ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "shutting-down",
            "Shutting down",
            "the server is finishing in-flight requests and will exit",
        ))
    }
}
