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
    /// `ok` (liveness) or `ready` (readiness).
    #[schema(example = "ok")]
    pub status: &'static str,
    /// Version of the engine that computes results (part of every result id).
    pub engine_version: &'static str,
}

/// Liveness: the process is up and answering.
#[utoipa::path(get, path = "/healthz", tag = "operations", operation_id = "healthz",
    responses((status = 200, description = "Alive.", body = Health)))]
pub async fn healthz() -> Json<Health> {
    Json(Health { status: "ok", engine_version: crate::service::domain::ENGINE_VERSION })
}

/// Readiness: the server accepts work (503 once shutdown has begun).
#[utoipa::path(get, path = "/readyz", tag = "operations", operation_id = "readyz",
    responses(
        (status = 200, description = "Ready.", body = Health),
        (status = 503, description = "Shutting down.", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn readyz(State(state): State<AppState>) -> Result<Json<Health>, ApiError> {
    if state.ready.load(Ordering::Relaxed) {
        Ok(Json(Health { status: "ready", engine_version: crate::service::domain::ENGINE_VERSION }))
    } else {
        Err(ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "shutting-down",
            "Shutting down",
            "the server is finishing in-flight requests and will exit",
        ))
    }
}
