//! Reading a JSON request body into a document type, with errors that name the field.

use axum::extract::rejection::BytesRejection;
use axum::http::{HeaderMap, StatusCode};
use bytes::Bytes;
use serde::de::DeserializeOwned;
use serde_json::error::Category;

use super::domain::FieldError;
use super::negotiate;
use super::problem::ApiError;

/// Parses a JSON body: 415 unless declared JSON, 413 when too large, 400 when not JSON at all,
/// 422 when JSON of the wrong shape (with the JSON pointer of the offending field).
pub fn parse<T: DeserializeOwned>(
    headers: &HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<T, ApiError> {
    negotiate::require_json(headers)?;
    let bytes = body.map_err(|rejection| {
        let status = rejection.status();
        if status == StatusCode::PAYLOAD_TOO_LARGE {
            ApiError::plain(
                status,
                "the request body is larger than this server accepts (server.body_limit_bytes)",
            )
        } else {
            ApiError::plain(status, rejection.body_text())
        }
    })?;
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(ApiError::malformed_json("the request body is empty"));
    }
    let mut de = serde_json::Deserializer::from_slice(&bytes);
    let value: T = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let pointer = pointer(e.path());
        let inner = e.into_inner();
        match inner.classify() {
            Category::Data => ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "invalid-document",
                "Request body does not match the schema",
                format!("{inner} (at {})", display_pointer(&pointer)),
            )
            .with_errors(vec![FieldError {
                value: serde_json::from_slice::<serde_json::Value>(&bytes)
                    .ok()
                    .and_then(|doc| doc.pointer(&pointer).cloned())
                    .unwrap_or(serde_json::Value::Null),
                pointer,
                allowed: "see the schema in /openapi.json".to_string(),
                message: inner.to_string(),
            }]),
            _ => ApiError::malformed_json(format!("the request body is not valid JSON: {inner}")),
        }
    })?;
    de.end()
        .map_err(|e| ApiError::malformed_json(format!("trailing characters after the JSON document: {e}")))?;
    Ok(value)
}

fn display_pointer(p: &str) -> &str {
    if p.is_empty() {
        "the document root"
    } else {
        p
    }
}

/// RFC 6901 JSON pointer of a serde path.
fn pointer(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut out = String::new();
    for segment in path.iter() {
        if matches!(segment, Segment::Unknown) {
            continue;
        }
        out.push('/');
        match segment {
            Segment::Seq { index } => out.push_str(&index.to_string()),
            Segment::Map { key } => out.push_str(&key.replace('~', "~0").replace('/', "~1")),
            Segment::Enum { variant } => out.push_str(&variant.replace('~', "~0").replace('/', "~1")),
            Segment::Unknown => {}
        }
    }
    out
}
