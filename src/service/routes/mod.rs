//! HTTP handlers, one module per resource.

pub mod force_deflection;
pub mod frontend;
pub mod health;
pub mod jobs;
pub mod meta;
pub mod simulations;
pub mod studies;
pub mod sustained;

use axum::body::Body;
use axum::http::{header, HeaderName, HeaderValue, Response, StatusCode};
use bytes::Bytes;

use super::csv;
use super::negotiate::Format;
use super::pool::PoolError;
use super::problem::ApiError;
use super::state::AppState;

/// Converts a pool failure into its problem.
pub(crate) fn pool_error(state: &AppState, e: PoolError) -> ApiError {
    match e {
        PoolError::Busy => ApiError::busy(state.settings.pool.retry_after_s),
        PoolError::Panicked(msg) => {
            tracing::error!(panic = %msg, "a computation panicked");
            ApiError::internal(
                "the computation failed unexpectedly (it panicked); this is a bug in the \
                 engine, please report the case. The server keeps serving.",
            )
        }
    }
}

/// A JSON or CSV answer from a result's JSON bytes. CSV conversion runs on the blocking pool.
pub(crate) async fn represent(
    state: &AppState,
    format: Format,
    json: Bytes,
    to_csv: fn(&[u8]) -> Result<String, String>,
) -> Result<Response<Body>, ApiError> {
    let (content_type, body) = match format {
        Format::Json => ("application/json", Body::from(json)),
        Format::Csv => {
            let csv = state
                .pool
                .run(move || to_csv(&json))
                .await
                .map_err(|e| pool_error(state, e))?
                .map_err(ApiError::internal)?;
            (csv::TEXT_CSV, Body::from(csv))
        }
    };
    let mut res = Response::new(body);
    res.headers_mut().insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    res.headers_mut().insert(header::VARY, HeaderValue::from_static("accept"));
    Ok(res)
}

/// Name of the header that tells whether the answer came from the cache.
pub const X_CACHE: HeaderName = HeaderName::from_static("x-cache");

/// Sets `ETag` and `x-cache` on a result's answer.
pub(crate) fn decorate(res: &mut Response<Body>, tag: &str, hit: bool) {
    if let Ok(v) = HeaderValue::from_str(tag) {
        res.headers_mut().insert(header::ETAG, v);
    }
    res.headers_mut().insert(X_CACHE, HeaderValue::from_static(if hit { "hit" } else { "miss" }));
}

/// 304 Not Modified with its validator.
pub(crate) fn not_modified(etag: &str) -> Response<Body> {
    let mut res = Response::new(Body::empty());
    *res.status_mut() = StatusCode::NOT_MODIFIED;
    if let Ok(v) = HeaderValue::from_str(etag) {
        res.headers_mut().insert(header::ETAG, v);
    }
    res.headers_mut().insert(header::VARY, HeaderValue::from_static("accept"));
    res
}

/// The strong entity tag of result `id` in `format` (JSON and CSV differ).
pub(crate) fn etag(id: &str, format: Format) -> String {
    match format {
        Format::Json => format!("\"{id}\""),
        Format::Csv => format!("\"{id}.csv\""),
    }
}
