//! Content negotiation (`Accept`), request media type (`Content-Type`) and `If-None-Match`.

use axum::http::{header, HeaderMap};

use super::problem::ApiError;

/// Representation of an answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Json,
    Csv,
}

/// Picks JSON or CSV from the `Accept` header (JSON when absent or indifferent). 406 when the
/// client accepts neither.
pub fn format(headers: &HeaderMap) -> Result<Format, ApiError> {
    let Some(accept) =
        headers.get(header::ACCEPT).and_then(|v| v.to_str().ok()).filter(|v| !v.trim().is_empty())
    else {
        return Ok(Format::Json);
    };
    let json = quality(accept, "application", "json");
    let csv = quality(accept, "text", "csv");
    if json <= 0.0 && csv <= 0.0 {
        return Err(ApiError::not_acceptable(format!(
            "answers are application/json or text/csv; Accept was {accept:?}"
        )));
    }
    Ok(if csv > json { Format::Csv } else { Format::Json })
}

/// The quality the `Accept` header gives to `kind/sub`: that of the most specific range that
/// matches it, 0 if none does.
fn quality(accept: &str, kind: &str, sub: &str) -> f32 {
    let mut best: Option<(u8, f32)> = None;
    for range in accept.split(',') {
        let mut parts = range.split(';');
        let media = parts.next().unwrap_or("").trim().to_ascii_lowercase();
        let mut q = 1.0_f32;
        for p in parts {
            if let Some(v) = p.trim().strip_prefix("q=") {
                q = v.trim().parse().unwrap_or(0.0);
            }
        }
        let (t, s) = media.split_once('/').unwrap_or((media.as_str(), ""));
        let specificity = if t == kind && s == sub {
            3
        } else if t == kind && s == "*" {
            2
        } else if t == "*" && s == "*" {
            1
        } else {
            continue;
        };
        if best.is_none_or(|(spec, _)| specificity > spec) {
            best = Some((specificity, q));
        }
    }
    best.map_or(0.0, |(_, q)| q)
}

/// Whether the request body is declared JSON (`application/json` or `application/*+json`).
pub fn require_json(headers: &HeaderMap) -> Result<(), ApiError> {
    let ct = headers.get(header::CONTENT_TYPE).map(|v| v.to_str().unwrap_or("?"));
    let Some(ct) = ct else {
        return Err(ApiError::unsupported_media_type(None));
    };
    let essence = ct.split(';').next().unwrap_or("").trim().to_ascii_lowercase();
    let ok =
        essence == "application/json" || (essence.starts_with("application/") && essence.ends_with("+json"));
    if ok {
        Ok(())
    } else {
        Err(ApiError::unsupported_media_type(Some(ct)))
    }
}

/// Whether `If-None-Match` matches the entity tag `etag` (given with its quotes).
pub fn if_none_match(headers: &HeaderMap, etag: &str) -> bool {
    headers
        .get_all(header::IF_NONE_MATCH)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .map(|t| t.trim())
        .any(|t| t == "*" || t.strip_prefix("W/").unwrap_or(t) == etag)
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::http::HeaderValue;

    fn accept(v: &str) -> Result<Format, ApiError> {
        let mut h = HeaderMap::new();
        h.insert(header::ACCEPT, HeaderValue::from_str(v).unwrap());
        format(&h)
    }

    #[test]
    fn accept_negotiation() {
        assert_eq!(format(&HeaderMap::new()).unwrap(), Format::Json);
        assert_eq!(accept("*/*").unwrap(), Format::Json);
        assert_eq!(accept("text/csv").unwrap(), Format::Csv);
        assert_eq!(accept("text/*").unwrap(), Format::Csv);
        assert_eq!(accept("application/json, text/csv").unwrap(), Format::Json);
        assert_eq!(accept("application/json;q=0.5, text/csv").unwrap(), Format::Csv);
        assert_eq!(accept("text/csv;q=0, */*").unwrap(), Format::Json);
        assert!(accept("image/png").is_err());
    }

    #[test]
    fn etag_matching() {
        let mut h = HeaderMap::new();
        h.insert(header::IF_NONE_MATCH, HeaderValue::from_static("\"a\", W/\"b\""));
        assert!(if_none_match(&h, "\"a\""));
        assert!(if_none_match(&h, "\"b\""));
        assert!(!if_none_match(&h, "\"c\""));
    }
}
