//! The committed openapi/openapi.json is exactly what the server serves.
//! Regenerate it with: SHAFTSLAM_UPDATE_OPENAPI=1 cargo test --release --test api_openapi

mod api_support;

use api_support::*;

#[tokio::test]
async fn committed_openapi_matches_served() {
    let s = start(settings()).await;
    let served = s.client.get(s.url("/openapi.json")).send().await.unwrap().text().await.unwrap();
    s.stop().await.unwrap();
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/openapi/openapi.json");
    if std::env::var_os("SHAFTSLAM_UPDATE_OPENAPI").is_some() {
        std::fs::write(path, &served).unwrap();
        return;
    }
    let committed = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        committed == served,
        "openapi/openapi.json differs from what the server serves; regenerate it with\n  \
         SHAFTSLAM_UPDATE_OPENAPI=1 cargo test --release --test api_openapi"
    );
}
