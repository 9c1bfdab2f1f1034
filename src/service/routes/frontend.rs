//! The browser front-end at `/`: a page, one script and one stylesheet built from `frontend/`
//! (TypeScript, bundled with uPlot by `scripts/frontend-build.sh`) and committed under
//! `assets/frontend/`. They are compiled into the binary, as Swagger UI is (`docs.rs`), so
//! `shaftslam serve` needs no Node.js and the page works offline, loading nothing from
//! another host.
//!
//! These routes are left out of the OpenAPI document: they are not part of the API a client
//! programs against (their bodies are HTML, JavaScript and CSS that change with every
//! front-end build), and generated clients would only gain meaningless operations.
//!
//! Caching: every asset answers `Cache-Control: no-cache` with a strong `ETag` (a BLAKE3 hash
//! of its bytes), so a browser revalidates and gets `304 Not Modified` while the binary is the
//! same, and never runs a script of an older build against a newer page. The compression layer
//! of the router compresses them (gzip or brotli, as the browser accepts).

use std::sync::LazyLock;

use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Redirect, Response};
use axum::routing::get;
use axum::Router;

use crate::service::negotiate::if_none_match;

/// One compiled-in file with its content type and entity tag.
struct Asset {
    content_type: &'static str,
    body: &'static [u8],
    etag: LazyLock<String>,
}

macro_rules! asset {
    ($content_type:expr, $path:expr) => {{
        const BODY: &[u8] = include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/frontend/", $path));
        Asset {
            content_type: $content_type,
            body: BODY,
            etag: LazyLock::new(|| format!("\"{}\"", &blake3::hash(BODY).to_hex()[..32])),
        }
    }};
}

static INDEX: Asset = asset!("text/html; charset=utf-8", "index.html");
static SCRIPT: Asset = asset!("text/javascript; charset=utf-8", "app.js");
static STYLE: Asset = asset!("text/css; charset=utf-8", "app.css");
static UPLOT_LICENSE: Asset = asset!("text/plain; charset=utf-8", "uplot-LICENSE.txt");

/// Routes of the front-end (stateless).
pub fn router<S: Clone + Send + Sync + 'static>() -> Router<S> {
    Router::new()
        .route("/", get(|h: HeaderMap| async move { serve(&INDEX, &h) }))
        .route("/index.html", get(|| async { Redirect::permanent("/") }))
        .route("/assets/app.js", get(|h: HeaderMap| async move { serve(&SCRIPT, &h) }))
        .route("/assets/app.css", get(|h: HeaderMap| async move { serve(&STYLE, &h) }))
        .route("/assets/uplot-LICENSE.txt", get(|h: HeaderMap| async move { serve(&UPLOT_LICENSE, &h) }))
}

/// The asset, or 304 when the browser already holds these bytes.
fn serve(asset: &Asset, request: &HeaderMap) -> Response {
    let etag = HeaderValue::from_str(&asset.etag).expect("a hex entity tag is a valid header value");
    let headers = [
        (header::CONTENT_TYPE, HeaderValue::from_static(asset.content_type)),
        (header::CACHE_CONTROL, HeaderValue::from_static("no-cache")),
        (header::ETAG, etag),
        (header::X_CONTENT_TYPE_OPTIONS, HeaderValue::from_static("nosniff")),
    ];
    if if_none_match(request, &asset.etag) {
        return (StatusCode::NOT_MODIFIED, headers).into_response();
    }
    (headers, asset.body).into_response()
}
