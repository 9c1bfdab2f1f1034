//! Overload: the real server (real engine, pool of 1 thread and a queue of 2) is flooded with
//! far more concurrent expensive, distinct cases than it admits. The excess must be refused at
//! once with 503 + Retry-After, `/healthz` and a cached result must keep answering quickly
//! during the flood, memory must stay bounded, and afterwards the server must serve as before.
//! Bounded: two floods of `FLOOD` requests, each request with a 60 s client timeout.

mod api_support;

use std::time::{Duration, Instant};

use api_support::*;
use serde_json::{json, Value};

/// Concurrent requests per flood.
const FLOOD: usize = 60;

/// An expensive case (about 0.3–1 s of one core in release): 1000 Fourier terms, Newmark at a
/// small step, 10 000 history points. Distinct `xi0` values give distinct ids (no cache hits,
/// no coalescing).
fn expensive(i: usize) -> Value {
    json!({
        "dimensionless": { "r": 61.663, "k_bar": 4.812, "p": 0.5, "v_bar": 0.3187,
                           "xi0": 0.05 + 0.9 * (i as f64) / 1000.0, "y_dot0": 3.41 },
        "solver": { "fourier_terms": 1000, "method": "newmark", "time_step": 1e-4 },
        "history": { "points": 10000 }
    })
}

struct Flood {
    ok: usize,
    busy: usize,
    other: Vec<u16>,
}

async fn flood(s: &TestServer, offset: usize) -> Flood {
    let mut tasks = Vec::new();
    for i in 0..FLOOD {
        let req = s.post_json("/v1/simulations", &expensive(offset + i)).timeout(Duration::from_secs(60));
        tasks.push(tokio::spawn(async move {
            let res = req.send().await.expect("every flood request is answered");
            let status = res.status().as_u16();
            let retry_after = res.headers().get("retry-after").map(|v| v.to_str().unwrap().to_string());
            let ctype = res.headers().get("content-type").map(|v| v.to_str().unwrap().to_string());
            let body = res.bytes().await.unwrap();
            (status, retry_after, ctype, body)
        }));
    }
    let mut out = Flood { ok: 0, busy: 0, other: Vec::new() };
    for t in tasks {
        let (status, retry_after, ctype, body) = t.await.unwrap();
        match status {
            200 => out.ok += 1,
            503 => {
                out.busy += 1;
                assert_eq!(retry_after.as_deref(), Some("1"), "503 carries Retry-After");
                assert_eq!(ctype.as_deref(), Some("application/problem+json"));
                let p: Value = serde_json::from_slice(&body).unwrap();
                assert_eq!(p["status"], 503);
            }
            other => out.other.push(other),
        }
    }
    out
}

/// Time of one GET that must answer 200.
async fn timed_get(s: &TestServer, path: &str) -> Duration {
    let start = Instant::now();
    let res = s.client.get(s.url(path)).send().await.unwrap();
    assert_eq!(res.status(), 200, "GET {path} during the flood");
    res.bytes().await.unwrap();
    start.elapsed()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn flood_of_expensive_cases_is_shed_and_the_server_stays_responsive() {
    let mut settings = settings();
    settings.pool.size = 1;
    settings.pool.queue = 2;
    settings.pool.retry_after_s = 1;
    let s = start(settings).await;

    // A cached result, to be fetched during the flood.
    let cached = s.post_json("/v1/simulations", &case(0.5, 200)).send().await.unwrap();
    assert_eq!(cached.status(), 200);
    let cached_id = cached.json::<Value>().await.unwrap()["id"].as_str().unwrap().to_string();
    let rss_before = rss_kib();

    // Flood, and while the pool is busy, time /healthz and the cached result.
    let flood_started = Instant::now();
    let (first, during) = tokio::join!(flood(&s, 0), async {
        eventually("the pool is busy", || async { s.metric("shaftslam_blocking_pool_running").await >= 1.0 })
            .await;
        let mut worst = Duration::ZERO;
        let mut peak_rss = 0;
        for _ in 0..5 {
            worst = worst.max(timed_get(&s, "/healthz").await);
            worst = worst.max(timed_get(&s, &format!("/v1/simulations/{cached_id}")).await);
            let post = Instant::now();
            let hit = s.post_json("/v1/simulations", &case(0.5, 200)).send().await.unwrap();
            assert_eq!(hit.status(), 200);
            assert_eq!(hit.headers()["x-cache"], "hit", "a cached case is answered from the cache");
            hit.bytes().await.unwrap();
            worst = worst.max(post.elapsed());
            peak_rss = peak_rss.max(rss_kib());
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        let still_busy = s.metric("shaftslam_blocking_pool_running").await >= 1.0;
        (worst, peak_rss, still_busy)
    });
    let flood_time = flood_started.elapsed();
    let (worst, peak_rss, still_busy) = during;
    let rss_after = rss_kib();
    println!(
        "flood of {FLOOD}: {} ok, {} busy (503), other {:?}, in {:.2} s; slowest healthz/cached \
         answer during it {:.1} ms (pool still busy after the probes: {still_busy}); \
         VmRSS before {rss_before} KiB, peak {peak_rss} KiB, after {rss_after} KiB",
        first.ok,
        first.busy,
        first.other,
        flood_time.as_secs_f64(),
        worst.as_secs_f64() * 1e3
    );
    assert!(first.other.is_empty(), "only 200 or 503: {:?}", first.other);
    assert_eq!(first.ok + first.busy, FLOOD);
    // Size 1 + queue 2 admit 3 at once; a few more may get in as slots free up.
    assert!(first.ok >= 3, "the admitted ones complete");
    assert!(first.busy >= FLOOD / 2, "most of the excess is refused: {} of {FLOOD}", first.busy);
    // Loose: this machine is shared and noisy; an answer queued behind simulations would take
    // whole seconds (each simulation holds the only pool thread for a large fraction of one).
    assert!(worst < Duration::from_millis(750), "healthz and cached answers stay quick: {worst:?}");
    // Bounded memory: only admitted work holds memory (3 results of 10 000 points, a few MB
    // each), not the refused excess.
    let growth = rss_after.saturating_sub(rss_before).max(peak_rss.saturating_sub(rss_before));
    assert!(growth < 256 * 1024, "memory grew by {growth} KiB");

    // Back to normal: nothing running or queued, and the server admits and computes again.
    eventually("the pool drains", || async {
        s.metric("shaftslam_blocking_pool_running").await == 0.0
            && s.metric("shaftslam_blocking_pool_queue_depth").await == 0.0
    })
    .await;
    let res = s.post_json("/v1/simulations", &expensive(999)).send().await.unwrap();
    assert_eq!(res.status(), 200, "a new expensive case after the flood");
    assert_eq!(res.headers()["x-cache"], "miss");
    res.bytes().await.unwrap();

    // A second flood behaves the same (nothing was left stuck by the first).
    let second = flood(&s, 500).await;
    println!("second flood of {FLOOD}: {} ok, {} busy, other {:?}", second.ok, second.busy, second.other);
    assert!(second.other.is_empty());
    assert!(second.ok >= 3 && second.busy >= FLOOD / 2);
    assert_eq!(s.metric("shaftslam_blocking_pool_rejected_total").await as usize, first.busy + second.busy);
    let rss_end = rss_kib();
    println!("VmRSS after both floods {rss_end} KiB");
    assert!(rss_end.saturating_sub(rss_before) < 256 * 1024);
    s.stop().await.unwrap();
}
