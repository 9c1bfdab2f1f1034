//! Concurrency behaviour of the HTTP service: single flight, a saturated pool, panics,
//! time limits and graceful shutdown. Simulations are held "running" with a gate, so nothing
//! here depends on timing.

mod api_support;

use std::sync::Arc;
use std::time::Duration;

use api_support::*;
use serde_json::Value;

#[tokio::test]
async fn identical_concurrent_requests_simulate_once() {
    let engine = Arc::new(GatedEngine::default());
    let s = Arc::new(start_with(settings(), engine.clone()).await);
    const N: usize = 8;
    let mut tasks = Vec::new();
    for _ in 0..N {
        let s = s.clone();
        tasks.push(tokio::spawn(async move {
            let res = s.post_json("/v1/simulations", &case(0.5, 10)).send().await.unwrap();
            assert_eq!(res.status(), 200);
            res.bytes().await.unwrap()
        }));
    }
    // All N requests are being handled (the metrics request itself is one more) and one
    // simulation has started.
    eventually("all requests in flight", || async {
        engine.entered() == 1 && s.metric("shaftslam_http_requests_in_flight").await >= (N + 1) as f64
    })
    .await;
    engine.open();
    let mut bodies = Vec::new();
    for t in tasks {
        bodies.push(t.await.unwrap());
    }
    assert!(bodies.iter().all(|b| b == &bodies[0]));
    assert_eq!(engine.entered(), 1);
    assert_eq!(s.metric("shaftslam_simulations_total{outcome=\"ok\"}").await, 1.0);
    // Every request looked the cache up once; the followers either waited for the flight
    // (coalesced) or, if they joined after it landed, found the result cached.
    let hits = s.metric("shaftslam_cache_hits_total").await;
    let misses = s.metric("shaftslam_cache_misses_total").await;
    assert_eq!(hits + misses, N as f64, "hits {hits}, misses {misses}");
}

#[tokio::test]
async fn saturated_pool_answers_503_then_recovers() {
    let engine = Arc::new(GatedEngine::default());
    let mut settings = settings();
    settings.pool.size = 1;
    settings.pool.queue = 0;
    settings.pool.retry_after_s = 2;
    let s = Arc::new(start_with(settings, engine.clone()).await);

    let held = {
        let s = s.clone();
        tokio::spawn(
            async move { s.post_json("/v1/simulations", &case(0.5, 0)).send().await.unwrap().status() },
        )
    };
    eventually("first simulation running", || async { engine.entered() == 1 }).await;
    assert_eq!(s.metric("shaftslam_blocking_pool_running").await, 1.0);

    let res = s.post_json("/v1/simulations", &case(0.6, 0)).send().await.unwrap();
    assert_eq!(res.status(), 503);
    assert_eq!(res.headers()["retry-after"], "2");
    assert_eq!(res.headers()["content-type"], "application/problem+json");
    let p: Value = res.json().await.unwrap();
    assert_eq!(p["type"], "urn:shaftslam:problem:busy");
    assert_eq!(s.metric("shaftslam_blocking_pool_rejected_total").await, 1.0);
    // Cheap endpoints still answer.
    let res = s.client.get(s.url("/healthz")).send().await.unwrap();
    assert_eq!(res.status(), 200);

    engine.open();
    assert_eq!(held.await.unwrap(), 200);
    let res = s.post_json("/v1/simulations", &case(0.6, 0)).send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert_eq!(s.metric("shaftslam_blocking_pool_running").await, 0.0);
}

#[tokio::test]
async fn queued_requests_wait_their_turn() {
    let engine = Arc::new(GatedEngine::default());
    let mut settings = settings();
    settings.pool.size = 1;
    settings.pool.queue = 2;
    let s = Arc::new(start_with(settings, engine.clone()).await);
    let mut tasks = Vec::new();
    for i in 0..3 {
        let s = s.clone();
        tasks.push(tokio::spawn(async move {
            s.post_json("/v1/simulations", &case(0.3 + 0.1 * i as f64, 0)).send().await.unwrap().status()
        }));
    }
    eventually("two queued", || async {
        engine.entered() == 1 && s.metric("shaftslam_blocking_pool_queue_depth").await == 2.0
    })
    .await;
    // Pool and queue full: the fourth is refused.
    let res = s.post_json("/v1/simulations", &case(0.9, 0)).send().await.unwrap();
    assert_eq!(res.status(), 503);
    engine.open();
    for t in tasks {
        assert_eq!(t.await.unwrap(), 200);
    }
    assert_eq!(s.metric("shaftslam_blocking_pool_queue_depth").await, 0.0);
}

#[tokio::test]
async fn a_panicking_simulation_is_a_500_and_the_server_keeps_serving() {
    let s = start_with(settings(), Arc::new(PanicOnceEngine::default())).await;
    let res = s.post_json("/v1/simulations", &case(0.5, 0)).send().await.unwrap();
    assert_eq!(res.status(), 500);
    assert_eq!(res.headers()["content-type"], "application/problem+json");
    assert_eq!(s.metric("shaftslam_simulations_total{outcome=\"panicked\"}").await, 1.0);
    let panicked = "shaftslam_http_requests_total{method=\"POST\",route=\"/v1/simulations\",status=\"500\"}";
    assert_eq!(s.metric(panicked).await, 1.0);
    // The failure was not cached: the same case now computes.
    let res = s.post_json("/v1/simulations", &case(0.5, 0)).send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert_eq!(res.headers()["x-cache"], "miss");
    s.stop().await.unwrap();
}

#[tokio::test]
async fn a_request_over_the_time_limit_is_a_503_problem() {
    let engine = Arc::new(GatedEngine::default());
    let mut settings = settings();
    settings.server.request_timeout_ms = 300;
    let s = start_with(settings, engine.clone()).await;
    let res = s.post_json("/v1/simulations", &case(0.5, 0)).send().await.unwrap();
    assert_eq!(res.status(), 503);
    assert_eq!(res.headers()["content-type"], "application/problem+json");
    assert!(res.headers().contains_key("retry-after"));
    // Counted under its route, not as an unknown path.
    let timed_out = "shaftslam_http_requests_total{method=\"POST\",route=\"/v1/simulations\",status=\"503\"}";
    assert_eq!(s.metric(timed_out).await, 1.0);
    engine.open();
    // The simulation finished in the background and was cached.
    eventually("result cached", || async {
        s.metric("shaftslam_cache_entries").await >= 1.0
            || s.metric("shaftslam_simulations_total{outcome=\"ok\"}").await == 1.0
    })
    .await;
    s.stop().await.unwrap();
}

#[tokio::test]
async fn graceful_shutdown_finishes_the_request_in_flight() {
    let engine = Arc::new(GatedEngine::default());
    let mut s = start_with(settings(), engine.clone()).await;
    let in_flight = {
        let req = s.post_json("/v1/simulations", &case(0.5, 10));
        tokio::spawn(async move { req.send().await })
    };
    eventually("simulation running", || async { engine.entered() == 1 }).await;
    let handle = s.take_handle();
    s.begin_shutdown();

    // No new connections are taken once shutdown has begun.
    let fresh =
        reqwest::Client::builder().pool_max_idle_per_host(0).timeout(Duration::from_secs(2)).build().unwrap();
    let url = s.url("/healthz");
    eventually("listener closed", || {
        let (fresh, url) = (fresh.clone(), url.clone());
        async move { fresh.get(&url).send().await.is_err() }
    })
    .await;
    assert!(!handle.is_finished(), "the server waits for the request in flight");

    engine.open();
    let res = in_flight.await.unwrap().unwrap();
    assert_eq!(res.status(), 200);
    let doc: Value = res.json().await.unwrap();
    assert!(doc["id"].is_string());
    tokio::time::timeout(Duration::from_secs(20), handle)
        .await
        .expect("the server exits after the last request")
        .unwrap()
        .unwrap();
}
