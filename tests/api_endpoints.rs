//! Every endpoint of the HTTP service, against the real server on 127.0.0.1:0.

mod api_support;

use std::io::Read;

use api_support::*;
use serde_json::{json, Value};

async fn problem(res: reqwest::Response, status: u16) -> Value {
    assert_eq!(res.status().as_u16(), status);
    assert_eq!(res.headers()["content-type"], "application/problem+json", "status {status}");
    let p: Value = res.json().await.unwrap();
    assert_eq!(p["status"], status);
    assert!(p["title"].is_string() && p["detail"].is_string() && p["type"].is_string(), "{p}");
    p
}

#[tokio::test]
async fn health_and_readiness() {
    let s = start(settings()).await;
    let res = s.client.get(s.url("/healthz")).send().await.unwrap();
    assert_eq!(res.status(), 200);
    let body: Value = res.json().await.unwrap();
    assert_eq!(body["status"], "ok");
    let res = s.client.get(s.url("/readyz")).send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert_eq!(res.json::<Value>().await.unwrap()["status"], "ready");
    s.stop().await.unwrap();
}

#[tokio::test]
async fn simulation_is_cached_by_id() {
    let s = start(settings()).await;
    let case = case(0.5, 50);
    let first = s.post_json("/v1/simulations", &case).send().await.unwrap();
    assert_eq!(first.status(), 200);
    assert_eq!(first.headers()["content-type"], "application/json");
    assert_eq!(first.headers()["x-cache"], "miss");
    let etag = first.headers()["etag"].to_str().unwrap().to_string();
    let location = first.headers()["location"].to_str().unwrap().to_string();
    let first_body = first.bytes().await.unwrap();
    let doc: Value = serde_json::from_slice(&first_body).unwrap();
    let id = doc["id"].as_str().unwrap();
    assert_eq!(etag, format!("\"{id}\""));
    assert_eq!(location, format!("/v1/simulations/{id}"));
    for key in [
        "rebound_position",
        "contact_time",
        "rebound_velocity",
        "max_displacement",
        "max_skip_force",
        "max_bunton_force",
        "max_bending_moment",
    ] {
        assert!(doc["summary"][key].is_number(), "summary.{key} in {doc}");
    }
    let history = doc["history"].as_object().expect("history");
    let len = history["tau"].as_array().unwrap().len();
    assert!(len > 0);
    for (k, v) in history {
        assert_eq!(v.as_array().unwrap().len(), len, "history.{k}");
    }

    // Same case again: a hit, byte for byte the same.
    let second = s.post_json("/v1/simulations", &case).send().await.unwrap();
    assert_eq!(second.status(), 200);
    assert_eq!(second.headers()["x-cache"], "hit");
    assert_eq!(second.headers()["etag"].to_str().unwrap(), etag);
    assert_eq!(second.bytes().await.unwrap(), first_body);

    // By id.
    let got = s.client.get(s.url(&location)).send().await.unwrap();
    assert_eq!(got.status(), 200);
    assert_eq!(got.headers()["x-cache"], "hit");
    assert_eq!(got.headers()["etag"].to_str().unwrap(), etag);
    assert_eq!(got.bytes().await.unwrap(), first_body);

    assert_eq!(s.metric("shaftslam_cache_misses_total").await, 1.0);
    assert_eq!(s.metric("shaftslam_cache_hits_total").await, 1.0);
    assert_eq!(s.metric("shaftslam_simulations_total{outcome=\"ok\"}").await, 1.0);
    assert_eq!(s.metric("shaftslam_cache_entries").await, 1.0);
    assert!(s.metric("shaftslam_cache_size_bytes").await >= first_body.len() as f64);
    s.stop().await.unwrap();
}

#[tokio::test]
async fn physical_case_has_si_summary() {
    let s = start(settings()).await;
    let res = s.post_json("/v1/simulations", &physical_case(0)).send().await.unwrap();
    assert_eq!(res.status(), 200);
    let doc: Value = res.json().await.unwrap();
    assert!(doc["summary_si"]["max_skip_force_n"].is_number(), "{doc}");
    assert!(doc["summary_si"]["contact_time_s"].is_number(), "{doc}");
    s.stop().await.unwrap();
}

#[tokio::test]
async fn etag_gives_304() {
    let s = start(settings()).await;
    let res = s.post_json("/v1/simulations", &case(0.4, 0)).send().await.unwrap();
    let etag = res.headers()["etag"].to_str().unwrap().to_string();
    let id: String = res.json::<Value>().await.unwrap()["id"].as_str().unwrap().into();
    let res = s
        .client
        .get(s.url(&format!("/v1/simulations/{id}")))
        .header("if-none-match", &etag)
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 304);
    assert_eq!(res.headers()["etag"].to_str().unwrap(), etag);
    assert!(res.bytes().await.unwrap().is_empty());
    let res = s
        .post_json("/v1/simulations", &case(0.4, 0))
        .header("if-none-match", format!("\"other\", {etag}"))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 304);
    // A different tag does not match.
    let res = s
        .client
        .get(s.url(&format!("/v1/simulations/{id}")))
        .header("if-none-match", "\"other\"")
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 200);
    s.stop().await.unwrap();
}

#[tokio::test]
async fn unknown_id_is_404_problem() {
    let s = start(settings()).await;
    let res = s.client.get(s.url("/v1/simulations/0123abcd")).send().await.unwrap();
    let p = problem(res, 404).await;
    assert!(p["detail"].as_str().unwrap().contains("evicted"), "{p}");
    let res = s.client.get(s.url("/no/such/path")).send().await.unwrap();
    problem(res, 404).await;
    s.stop().await.unwrap();
}

#[tokio::test]
async fn error_classes_are_problems() {
    let mut settings = settings();
    settings.server.body_limit_bytes = 2048;
    let s = start(settings).await;
    let sims = s.url("/v1/simulations");

    // 400: not JSON.
    let res = s
        .client
        .post(&sims)
        .header("content-type", "application/json")
        .body("{\"dimensionless\": {")
        .send()
        .await
        .unwrap();
    problem(res, 400).await;

    // 415: not declared JSON, or not declared at all.
    let body = serde_json::to_vec(&case(0.5, 0)).unwrap();
    let res =
        s.client.post(&sims).header("content-type", "text/plain").body(body.clone()).send().await.unwrap();
    problem(res, 415).await;
    let res = s.client.post(&sims).body(body).send().await.unwrap();
    problem(res, 415).await;

    // 413: over the body limit.
    let big = json!({ "dimensionless": { "r": 1.0 }, "pad": "x".repeat(4096) });
    let res = s.post_json("/v1/simulations", &big).send().await.unwrap();
    problem(res, 413).await;

    // 405: wrong method, with Allow.
    let res = s.client.delete(&sims).send().await.unwrap();
    assert!(res.headers().contains_key("allow"));
    problem(res, 405).await;

    // 406: neither JSON nor CSV acceptable.
    let res =
        s.post_json("/v1/simulations", &case(0.5, 0)).header("accept", "image/png").send().await.unwrap();
    problem(res, 406).await;

    // 422: out of range, with the field's pointer, value and allowed range.
    let mut bad = case(0.5, 0);
    bad["dimensionless"]["r"] = json!(-1.0);
    let res = s.post_json("/v1/simulations", &bad).send().await.unwrap();
    let p = problem(res, 422).await;
    let errors = p["errors"].as_array().expect("errors");
    let e = errors
        .iter()
        .find(|e| e["pointer"] == "/dimensionless/r")
        .unwrap_or_else(|| panic!("no /dimensionless/r in {p}"));
    assert_eq!(e["value"], -1.0);
    assert!(e["allowed"].as_str().is_some_and(|a| !a.is_empty()), "{e}");

    // 422: unknown field, with its pointer.
    let mut typo = case(0.5, 0);
    typo["dimensionless"]["xi_0"] = json!(0.5);
    let res = s.post_json("/v1/simulations", &typo).send().await.unwrap();
    let p = problem(res, 422).await;
    assert!(p["detail"].as_str().unwrap().contains("xi_0"), "{p}");
    assert!(p["errors"][0]["pointer"].as_str().unwrap().starts_with("/dimensionless"), "{p}");

    // 422: wrong type, with its pointer.
    let mut wrong = case(0.5, 0);
    wrong["dimensionless"]["p"] = json!("half");
    let res = s.post_json("/v1/simulations", &wrong).send().await.unwrap();
    let p = problem(res, 422).await;
    assert_eq!(p["errors"][0]["pointer"], "/dimensionless/p", "{p}");
    assert_eq!(p["errors"][0]["value"], "half", "{p}");
    // In the API's words (a number, not serde's f64), without a line and column.
    assert_eq!(p["errors"][0]["message"], "invalid type: string \"half\", expected a number", "{p}");

    // The failures were counted by route and status.
    assert_eq!(
        s.metric("shaftslam_http_requests_total{method=\"POST\",route=\"/v1/simulations\",status=\"422\"}")
            .await,
        3.0
    );
    s.stop().await.unwrap();
}

#[tokio::test]
async fn csv_history() {
    let s = start(settings()).await;
    let res =
        s.post_json("/v1/simulations", &case(0.5, 20)).header("accept", "text/csv").send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert!(res.headers()["content-type"].to_str().unwrap().starts_with("text/csv"));
    assert!(res.headers()["etag"].to_str().unwrap().ends_with(".csv\""));
    let text = res.text().await.unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    assert!(header.contains(&"tau") && header.contains(&"displacement"), "{}", lines[0]);
    assert!(lines.len() > 2);
    for l in &lines[1..] {
        assert_eq!(l.split(',').count(), header.len(), "{l}");
        for c in l.split(',') {
            if !c.is_empty() {
                c.parse::<f64>().unwrap_or_else(|_| panic!("cell {c:?}"));
            }
        }
    }
    // JSON of the same case has one row per history point.
    let doc: Value =
        s.post_json("/v1/simulations", &case(0.5, 20)).send().await.unwrap().json().await.unwrap();
    assert_eq!(lines.len() - 1, doc["history"]["tau"].as_array().unwrap().len());

    // Physical: SI columns too.
    let res =
        s.post_json("/v1/simulations", &physical_case(20)).header("accept", "text/csv").send().await.unwrap();
    assert_eq!(res.status(), 200);
    let text = res.text().await.unwrap();
    let phys_header = text.lines().next().unwrap().split(',').count();
    assert!(phys_header > header.len(), "{}", text.lines().next().unwrap());

    // Summary only: one summary row.
    let res =
        s.post_json("/v1/simulations", &case(0.5, 0)).header("accept", "text/csv").send().await.unwrap();
    let text = res.text().await.unwrap();
    assert_eq!(text.lines().count(), 2, "{text}");
    assert!(text.starts_with("rebound_position"), "{text}");
    s.stop().await.unwrap();
}

#[tokio::test]
async fn gzip_and_brotli() {
    let s = start(settings()).await;
    let plain = s.post_json("/v1/simulations", &case(0.5, 200)).send().await.unwrap().bytes().await.unwrap();
    let res = s
        .post_json("/v1/simulations", &case(0.5, 200))
        .header("accept-encoding", "gzip")
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 200);
    assert_eq!(res.headers()["content-encoding"], "gzip");
    let compressed = res.bytes().await.unwrap();
    assert!(compressed.len() < plain.len());
    let mut out = Vec::new();
    flate2::read::GzDecoder::new(&compressed[..]).read_to_end(&mut out).unwrap();
    assert_eq!(out, plain);

    let res =
        s.post_json("/v1/simulations", &case(0.5, 200)).header("accept-encoding", "br").send().await.unwrap();
    assert_eq!(res.headers()["content-encoding"], "br");
    let compressed = res.bytes().await.unwrap();
    let mut out = Vec::new();
    brotli::Decompressor::new(&compressed[..], 4096).read_to_end(&mut out).unwrap();
    assert_eq!(out, plain);
    s.stop().await.unwrap();
}

#[tokio::test]
async fn cors_preflight_and_simple_requests() {
    let mut settings = settings();
    settings.cors.allowed_origins = vec!["https://portal.example".into()];
    let s = start(settings).await;
    let res = s
        .client
        .request(reqwest::Method::OPTIONS, s.url("/v1/simulations"))
        .header("origin", "https://portal.example")
        .header("access-control-request-method", "POST")
        .header("access-control-request-headers", "content-type")
        .send()
        .await
        .unwrap();
    assert!(res.status().is_success(), "{}", res.status());
    let h = res.headers();
    assert_eq!(h["access-control-allow-origin"], "https://portal.example");
    assert!(h["access-control-allow-methods"].to_str().unwrap().contains("POST"));
    assert!(h["access-control-allow-headers"].to_str().unwrap().contains("content-type"));

    let res = s
        .post_json("/v1/simulations", &case(0.5, 0))
        .header("origin", "https://portal.example")
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 200);
    assert_eq!(res.headers()["access-control-allow-origin"], "https://portal.example");
    let exposed = res.headers()["access-control-expose-headers"].to_str().unwrap().to_ascii_lowercase();
    assert!(exposed.contains("etag") && exposed.contains("x-cache"), "{exposed}");

    // Another origin gets no CORS grant.
    let res = s
        .client
        .request(reqwest::Method::OPTIONS, s.url("/v1/simulations"))
        .header("origin", "https://elsewhere.example")
        .header("access-control-request-method", "POST")
        .send()
        .await
        .unwrap();
    assert!(!res.headers().contains_key("access-control-allow-origin"));
    s.stop().await.unwrap();
}

#[tokio::test]
async fn force_deflection_curve() {
    let s = start(settings()).await;
    let res = s.post_json("/v1/force-deflection", &force_deflection_request()).send().await.unwrap();
    assert_eq!(res.status(), 200);
    let doc: Value = res.json().await.unwrap();
    let curves = doc["curves"].as_array().expect("curves");
    assert!(!curves.is_empty(), "{doc}");
    let n = curves[0]["displacement"].as_array().unwrap().len();
    assert_eq!(n, 21, "{doc}");
    for c in curves {
        assert!(c["model"].is_string());
        assert_eq!(c["force"].as_array().unwrap().len(), n);
    }

    let res = s
        .post_json("/v1/force-deflection", &force_deflection_request())
        .header("accept", "text/csv")
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 200);
    let text = res.text().await.unwrap();
    assert_eq!(text.lines().count(), n + 1, "{text}");
    assert!(text.starts_with("secondary_stiffening.displacement,"), "{text}");

    let res = s.post_json("/v1/force-deflection", &json!({ "nonsense": 1 })).send().await.unwrap();
    problem(res, 422).await;
    s.stop().await.unwrap();
}

#[tokio::test]
async fn metrics_docs_and_request_ids() {
    let s = start(settings()).await;
    s.post_json("/v1/simulations", &case(0.5, 0)).send().await.unwrap();
    let res = s.client.get(s.url("/metrics")).send().await.unwrap();
    assert_eq!(res.status(), 200);
    let text = res.text().await.unwrap();
    for name in [
        "shaftslam_http_requests_total{method=\"POST\",route=\"/v1/simulations\",status=\"200\"} 1",
        "shaftslam_http_request_duration_seconds_bucket{",
        "shaftslam_simulations_total{outcome=\"ok\"} 1",
        "shaftslam_simulation_duration_seconds_count 1",
        "shaftslam_cache_hits_total 0",
        "shaftslam_cache_misses_total 1",
        "shaftslam_cache_size_bytes",
        "shaftslam_cache_entries",
        "shaftslam_blocking_pool_queue_depth 0",
        "shaftslam_blocking_pool_rejected_total 0",
    ] {
        assert!(text.contains(name), "{name} missing from\n{text}");
    }

    let res = s.client.get(s.url("/docs")).send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert!(res.headers()["content-type"].to_str().unwrap().starts_with("text/html"));
    let page = res.text().await.unwrap();
    assert!(page.contains("swagger-ui-bundle.js") && page.contains("openapi.json"));
    assert!(!page.contains("http://") && !page.contains("https://"), "the page loads nothing from elsewhere");
    for asset in ["/docs/swagger-ui-bundle.js", "/docs/swagger-ui.css"] {
        let res = s.client.get(s.url(asset)).send().await.unwrap();
        assert_eq!(res.status(), 200, "{asset}");
        assert!(res.bytes().await.unwrap().len() > 10_000, "{asset}");
    }

    let res = s.client.get(s.url("/openapi.json")).send().await.unwrap();
    assert_eq!(res.status(), 200);
    let doc: Value = res.json().await.unwrap();
    assert!(doc["openapi"].as_str().unwrap().starts_with("3."));
    assert!(doc["paths"]["/v1/simulations"]["post"].is_object());

    // Request ids: echoed when given, generated when not.
    let res = s.client.get(s.url("/healthz")).header("x-request-id", "abc-123").send().await.unwrap();
    assert_eq!(res.headers()["x-request-id"], "abc-123");
    let res = s.client.get(s.url("/healthz")).send().await.unwrap();
    assert!(!res.headers()["x-request-id"].is_empty());
    s.stop().await.unwrap();
}

#[tokio::test]
async fn cache_is_bounded_by_bytes() {
    let mut settings = settings();
    // Smaller than one 200-point result: nothing of that size is kept.
    settings.cache.max_bytes = 4096;
    let s = start(settings).await;
    let res = s.post_json("/v1/simulations", &case(0.5, 200)).send().await.unwrap();
    assert_eq!(res.status(), 200);
    let location = res.headers()["location"].to_str().unwrap().to_string();
    assert!(res.bytes().await.unwrap().len() > 4096);
    let res = s.client.get(s.url(&location)).send().await.unwrap();
    let p = problem(res, 404).await;
    assert!(p["detail"].as_str().unwrap().contains("evicted"), "{p}");
    assert!(s.metric("shaftslam_cache_size_bytes").await <= 4096.0);
    // The same case computes again (a miss), with the same id.
    let res = s.post_json("/v1/simulations", &case(0.5, 200)).send().await.unwrap();
    assert_eq!(res.headers()["x-cache"], "miss");
    assert_eq!(res.headers()["location"].to_str().unwrap(), location);
    s.stop().await.unwrap();
}

/// Studies share the result cache (and the form of their ids) with single cases; a study's id
/// under `/v1/simulations/{id}` is not a simulation result and must be 404, not the study
/// document (found by schemathesis' stateful phase: a 200 that violated `SimulationResult`).
#[tokio::test]
async fn a_study_id_is_not_a_simulation() {
    let s = start(settings()).await;
    let mut base = case(0.5, 0);
    base.as_object_mut().unwrap().remove("history");
    base["dimensionless"].as_object_mut().unwrap().remove("xi0");
    base["dimensionless"].as_object_mut().unwrap().remove("p");
    let res = s.post_json("/v1/studies/impact-sweep", &json!({"base": base})).send().await.unwrap();
    assert_eq!(res.status(), 200);
    let id = res.json::<Value>().await.unwrap()["id"].as_str().unwrap().to_string();
    let res = s.client.get(s.url(&format!("/v1/simulations/{id}"))).send().await.unwrap();
    let body = problem(res, 404).await;
    assert_eq!(body["status"], 404);
    // A simulation is still found by its id.
    let res = s.post_json("/v1/simulations", &case(0.5, 0)).send().await.unwrap();
    let id = res.json::<Value>().await.unwrap()["id"].as_str().unwrap().to_string();
    let res = s.client.get(s.url(&format!("/v1/simulations/{id}"))).send().await.unwrap();
    assert_eq!(res.status(), 200);
}
