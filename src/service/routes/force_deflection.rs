//! `POST /v1/force-deflection`.

use axum::body::Body;
use axum::extract::rejection::BytesRejection;
use axum::extract::State;
use axum::http::{HeaderMap, Response};
use bytes::Bytes;

use crate::service::body;
use crate::service::csv;
use crate::service::domain::{ForceDeflectionCurve, ForceDeflectionRequest};
use crate::service::negotiate;
use crate::service::problem::{ApiError, Problem};
use crate::service::state::AppState;

use super::{pool_error, represent};

/// The static force–deflection curves of the guide at a load point.
///
/// One curve per guide model (secondary stiffening, linear, linear with continuity factor),
/// each columnar: one array per quantity, all of the same length. `Accept: text/csv` gives
/// one row per point, the columns of each curve prefixed by its model.
#[utoipa::path(
    post,
    path = "/v1/force-deflection",
    tag = "guide",
    operation_id = "forceDeflection",
    request_body(content = ForceDeflectionRequest, content_type = "application/json",
                 description = "The guide and where on it to load. Unknown fields are rejected."),
    responses(
        (status = 200, description = "The curve.",
         content((ForceDeflectionCurve = "application/json"), (String = "text/csv"))),
        (status = 400, description = "The body is not JSON.", body = Problem, content_type = "application/problem+json"),
        (status = 406, description = "`Accept` allows neither JSON nor CSV.", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "The body exceeds the server's limit.", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "The body is not declared `application/json`.", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid input, each offending field named in `errors`.", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "Busy; retry after `Retry-After` seconds.", body = Problem, content_type = "application/problem+json",
         headers(("retry-after" = u64, description = "Seconds to wait before retrying."))),
    )
)]
pub async fn create(
    State(state): State<AppState>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response<Body>, ApiError> {
    let format = negotiate::format(&headers)?;
    let req: ForceDeflectionRequest = body::parse_document(&headers, body)?;
    let engine = state.engine.clone();
    let limits = state.limits;
    let json = state
        .pool
        .run(move || {
            engine.force_deflection(&req, &limits).map(|c: ForceDeflectionCurve| serde_json::to_vec(&c))
        })
        .await
        .map_err(|e| pool_error(&state, e))?
        .map_err(ApiError::invalid_case)?
        .map_err(|e| ApiError::internal(format!("the curve could not be serialised: {e}")))?;
    represent(&state, format, Bytes::from(json), csv::force_deflection).await
}
