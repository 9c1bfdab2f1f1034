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
            Category::Data => {
                let message = plain_message(&inner);
                ApiError::new(
                    StatusCode::UNPROCESSABLE_ENTITY,
                    "invalid-document",
                    "Request body does not match the schema",
                    format!("{message} (at {})", display_pointer(&pointer)),
                )
                .with_errors(vec![FieldError {
                    value: serde_json::from_slice::<serde_json::Value>(&bytes)
                        .ok()
                        .and_then(|doc| doc.pointer(&pointer).cloned())
                        .unwrap_or(serde_json::Value::Null),
                    pointer,
                    allowed: "see the schema in /openapi.json".to_string(),
                    message,
                }])
            }
            _ => ApiError::malformed_json(format!("the request body is not valid JSON: {inner}")),
        }
    })?;
    de.end()
        .map_err(|e| ApiError::malformed_json(format!("trailing characters after the JSON document: {e}")))?;
    Ok(value)
}

/// [`parse`], and refuses a document that gives an array where the type is an object.
///
/// serde's derived `Deserialize` of a struct also accepts a JSON array of its fields in
/// declaration order (`deny_unknown_fields` does not prevent it), so `[{"r": ...}]` would be
/// taken as a case although the OpenAPI schema says every document and sub-document is an
/// object. The check compares the raw JSON with the parsed value serialised back: wherever the
/// latter is an object, the former must be one too.
pub fn parse_document<T: DeserializeOwned + serde::Serialize>(
    headers: &HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<T, ApiError> {
    let bytes = body.as_ref().ok().cloned();
    let value: T = parse(headers, body)?;
    let raw = bytes.and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok());
    let typed = serde_json::to_value(&value).ok();
    if let (Some(raw), Some(typed)) = (raw, typed) {
        if let Some((pointer, found)) = not_an_object(&raw, &typed, String::new()) {
            let message = "invalid type: array, expected an object".to_string();
            return Err(ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "invalid-document",
                "Request body does not match the schema",
                format!("{message} (at {})", display_pointer(&pointer)),
            )
            .with_errors(vec![FieldError {
                value: found,
                pointer,
                allowed: "a JSON object; see the schema in /openapi.json".to_string(),
                message,
            }]));
        }
    }
    Ok(value)
}

/// The JSON pointer and value of the first place where `raw` has an array and `typed` an object.
fn not_an_object(
    raw: &serde_json::Value,
    typed: &serde_json::Value,
    at: String,
) -> Option<(String, serde_json::Value)> {
    use serde_json::Value;
    match (raw, typed) {
        (Value::Array(_), Value::Object(_)) => Some((at, raw.clone())),
        (Value::Object(r), Value::Object(t)) => t.iter().find_map(|(k, tv)| {
            let rv = r.get(k)?;
            not_an_object(rv, tv, format!("{at}/{}", k.replace('~', "~0").replace('/', "~1")))
        }),
        (Value::Array(r), Value::Array(t)) => {
            r.iter().zip(t).enumerate().find_map(|(i, (rv, tv))| not_an_object(rv, tv, format!("{at}/{i}")))
        }
        _ => None,
    }
}

/// serde's message for a document of the wrong shape, in the words of the API: its Rust type
/// names said as JSON ones (`expected f64` → `expected a number`), and without its line and
/// column, which the JSON pointer beside it replaces.
fn plain_message(error: &serde_json::Error) -> String {
    let text = error.to_string();
    let text = match text.rfind(" at line ") {
        Some(at) if error.line() > 0 => &text[..at],
        _ => &text[..],
    };
    let mut text = text.to_string();
    for (rust, json) in [
        ("expected f64", "expected a number"),
        ("expected f32", "expected a number"),
        // (The bounds said, since the commonest miss is a seed beyond 2⁶⁴ − 1, which JSON
        // reads as a floating-point number.)
        ("expected u64", "expected a whole number 0 ≤ n ≤ 18446744073709551615"),
        ("expected u32", "expected a whole number 0 ≤ n ≤ 4294967295"),
        ("expected usize", "expected a whole number 0 ≤ n ≤ 18446744073709551615"),
        ("expected i64", "expected a whole number"),
        ("expected a boolean", "expected true or false"),
    ] {
        if let Some(at) = text.find(rust) {
            if !text[at + rust.len()..].starts_with(|c: char| c.is_alphanumeric()) {
                text.replace_range(at..at + rust.len(), json);
            }
        }
    }
    text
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
