//! Errors as RFC 9457 problem details (`application/problem+json`).

use axum::body::Body;
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use utoipa::ToSchema;

use super::domain::FieldError;

/// Media type of every error body.
pub const PROBLEM_JSON: &str = "application/problem+json";

/// An RFC 9457 problem document.
#[derive(Debug, Clone, Serialize, ToSchema)]
#[schema(example = json!({
    "type": "urn:shaftslam:problem:invalid-case",
    "title": "Invalid input",
    "status": 422,
    "detail": "1 field of the case is out of range",
    "errors": [{ "pointer": "/physical/span_m", "value": -6.1, "allowed": "> 0",
                 "message": "span_m must be positive" }]
}))]
pub struct Problem {
    /// URI reference naming the kind of problem: `about:blank` for plain HTTP errors,
    /// `urn:shaftslam:problem:<kind>` for the service's own kinds.
    #[serde(rename = "type")]
    pub type_: String,
    /// Short summary of the kind of problem.
    pub title: String,
    /// The HTTP status code.
    pub status: u16,
    /// What went wrong with this request, in words.
    pub detail: String,
    /// For invalid input: each offending field (JSON pointer into the request body), its value
    /// and the allowed range.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub errors: Option<Vec<FieldError>>,
}

/// An error answer: a problem plus the status and headers that go with it.
#[derive(Debug, Clone)]
pub struct ApiError {
    pub status: StatusCode,
    pub problem: Box<Problem>,
    pub retry_after_s: Option<u64>,
}

impl ApiError {
    /// A problem of the service's own kind `kind` (`urn:shaftslam:problem:<kind>`).
    pub fn new(status: StatusCode, kind: &str, title: &str, detail: impl Into<String>) -> Self {
        ApiError {
            status,
            problem: Box::new(Problem {
                type_: format!("urn:shaftslam:problem:{kind}"),
                title: title.to_string(),
                status: status.as_u16(),
                detail: detail.into(),
                errors: None,
            }),
            retry_after_s: None,
        }
    }

    /// A plain HTTP problem (`about:blank`, title = reason phrase).
    pub fn plain(status: StatusCode, detail: impl Into<String>) -> Self {
        ApiError {
            status,
            problem: Box::new(Problem {
                type_: "about:blank".to_string(),
                title: status.canonical_reason().unwrap_or("Error").to_string(),
                status: status.as_u16(),
                detail: detail.into(),
                errors: None,
            }),
            retry_after_s: None,
        }
    }

    pub fn with_errors(mut self, errors: Vec<FieldError>) -> Self {
        self.problem.errors = Some(errors);
        self
    }

    pub fn with_retry_after(mut self, seconds: u64) -> Self {
        self.retry_after_s = Some(seconds);
        self
    }

    pub fn malformed_json(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, "malformed-json", "Malformed JSON", detail)
    }

    pub fn unsupported_media_type(found: Option<&str>) -> Self {
        let detail = match found {
            Some(ct) => format!("the body must be JSON (Content-Type: application/json), not {ct}"),
            None => "the body must be JSON: send Content-Type: application/json".to_string(),
        };
        Self::plain(StatusCode::UNSUPPORTED_MEDIA_TYPE, detail)
    }

    pub fn not_acceptable(detail: impl Into<String>) -> Self {
        Self::plain(StatusCode::NOT_ACCEPTABLE, detail)
    }

    pub fn busy(retry_after_s: u64) -> Self {
        Self::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "busy",
            "Server busy",
            "all simulation threads are busy and the wait queue is full; retry later",
        )
        .with_retry_after(retry_after_s)
    }

    pub fn internal(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", "Internal error", detail)
    }

    /// 422 for a case, study, run or curve with out-of-range fields, each named in `errors`
    /// (the type keeps its name, `invalid-case`; the title says what it is of any request).
    pub fn invalid_case(e: super::domain::InvalidCase) -> Self {
        let n = e.errors.len();
        ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "invalid-case",
            "Invalid input",
            format!(
                "{n} field{} of the request {} out of range",
                if n == 1 { "" } else { "s" },
                if n == 1 { "is" } else { "are" }
            ),
        )
        .with_errors(e.errors)
    }

    /// 503 with `Retry-After` while a shared store the answer needs (Redis) is unreachable.
    pub fn store_unavailable(what: &str, retry_after_s: u64) -> Self {
        ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "store-unavailable",
            "Shared store unavailable",
            format!(
                "{what} live in the shared store (Redis), which this replica cannot reach now; \
                 retry later (single cases are still computed)"
            ),
        )
        .with_retry_after(retry_after_s)
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = serde_json::to_vec(&self.problem).expect("a problem serialises");
        let mut res = Response::new(Body::from(body));
        *res.status_mut() = self.status;
        res.headers_mut().insert(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
        if let Some(s) = self.retry_after_s {
            res.headers_mut().insert(header::RETRY_AFTER, HeaderValue::from(s));
        }
        res
    }
}

/// Middleware: turns any error answer that is not yet a problem document (axum's 405, the body
/// limit's 413, the timeout's 503, ...) into one, keeping status and headers.
pub async fn problemify(req: axum::extract::Request, next: axum::middleware::Next) -> Response {
    let res = next.run(req).await;
    let status = res.status();
    if !(status.is_client_error() || status.is_server_error()) {
        return res;
    }
    let is_problem = res
        .headers()
        .get(header::CONTENT_TYPE)
        .is_some_and(|v| v.as_bytes().starts_with(PROBLEM_JSON.as_bytes()));
    if is_problem {
        return res;
    }
    let detail = match status {
        StatusCode::METHOD_NOT_ALLOWED => {
            "this path does not accept that method; the Allow header lists those it does".to_string()
        }
        StatusCode::PAYLOAD_TOO_LARGE => {
            "the request body is larger than this server accepts (server.body_limit_bytes)".to_string()
        }
        StatusCode::SERVICE_UNAVAILABLE => {
            "the request took longer than this server allows (server.request_timeout_ms)".to_string()
        }
        StatusCode::NOT_FOUND => "no such path".to_string(),
        _ => status.canonical_reason().unwrap_or("error").to_string(),
    };
    let (mut parts, _) = res.into_parts();
    let mut problem = ApiError::plain(status, detail).into_response();
    parts.headers.remove(header::CONTENT_LENGTH);
    parts.headers.remove(header::CONTENT_TYPE);
    if status == StatusCode::SERVICE_UNAVAILABLE && !parts.headers.contains_key(header::RETRY_AFTER) {
        parts.headers.insert(header::RETRY_AFTER, HeaderValue::from_static("1"));
    }
    for (name, value) in parts.headers.iter() {
        problem.headers_mut().append(name.clone(), value.clone());
    }
    // The extensions too: the matched route the metrics count the answer under is one.
    problem.extensions_mut().extend(parts.extensions);
    problem
}
