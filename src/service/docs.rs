//! Interactive API docs at `/docs`: Swagger UI, whose assets are compiled into the binary
//! (vendored from the `swagger-ui-dist` npm package, see assets/swagger-ui/), so the page
//! works offline and loads nothing from elsewhere.

use axum::http::{header, HeaderValue};
use axum::response::{IntoResponse, Redirect, Response};
use axum::routing::get;
use axum::Router;

const BUNDLE_JS: &[u8] = include_bytes!("assets/swagger-ui/swagger-ui-bundle.js");
const CSS: &[u8] = include_bytes!("assets/swagger-ui/swagger-ui.css");

/// The page. Relative URLs, so it also works behind a path prefix. `validatorUrl: null` keeps
/// Swagger UI from calling its online validator.
const PAGE: &str = r##"<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>shaftslam API</title>
<link rel="stylesheet" href="docs/swagger-ui.css">
</head>
<body>
<div id="swagger-ui"></div>
<script src="docs/swagger-ui-bundle.js"></script>
<script>
window.addEventListener("load", function () {
  window.ui = SwaggerUIBundle({
    url: "openapi.json",
    dom_id: "#swagger-ui",
    deepLinking: true,
    validatorUrl: null,
    tryItOutEnabled: true,
    displayRequestDuration: true
  });
});
</script>
</body>
</html>
"##;

/// Routes of the docs (stateless).
pub fn router<S: Clone + Send + Sync + 'static>() -> Router<S> {
    Router::new()
        .route("/docs", get(page))
        .route("/docs/", get(|| async { Redirect::permanent("/docs") }))
        .route("/docs/swagger-ui-bundle.js", get(bundle))
        .route("/docs/swagger-ui.css", get(css))
}

async fn page() -> Response {
    asset("text/html; charset=utf-8", PAGE.as_bytes(), "no-cache")
}

async fn bundle() -> Response {
    asset("text/javascript; charset=utf-8", BUNDLE_JS, "public, max-age=86400")
}

async fn css() -> Response {
    asset("text/css; charset=utf-8", CSS, "public, max-age=86400")
}

fn asset(content_type: &'static str, body: &'static [u8], cache: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, HeaderValue::from_static(content_type)),
            (header::CACHE_CONTROL, HeaderValue::from_static(cache)),
        ],
        body,
    )
        .into_response()
}
