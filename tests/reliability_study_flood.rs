//! Overload by studies: the real server (real engine; one study thread admitting 2 synchronous
//! studies; one job thread, at most 4 jobs queued or running) is flooded with far more
//! concurrent large studies of all three kinds, synchronous and `"async": true`, than it
//! admits. The excess must be refused at once — synchronous studies with 503 + Retry-After
//! (`studies.retry_after_s`), jobs with 429 + Retry-After (`jobs.retry_after_s`) — while
//! `/healthz`, a cached single case and a cached study keep answering quickly; memory must
//! stay bounded; and afterwards the server must serve studies and jobs as before.
//!
//! Why two different statuses: a synchronous study refused is a momentarily full thread pool
//! (503, retry in a second, as for single cases); a job refused is a full job table, a limit
//! on how much one server holds for its clients, which frees only as jobs finish (429 with a
//! longer Retry-After). Both are documented in the OpenAPI document and README.
//!
//! Bounded: two floods of `SYNC + ASYNC` requests, each with a 60 s client timeout; the jobs
//! admitted are cancelled after each flood.

mod api_support;

use std::time::{Duration, Instant};

use api_support::*;
use serde_json::{json, Value};
use shaftslam::service::studies::StudyRequest;

/// Synchronous studies per flood (a third of each kind).
const SYNC: usize = 48;
/// `"async": true` studies per flood (a third of each kind).
const ASYNC: usize = 24;
/// Synchronous studies running or waiting at once (`studies.max_concurrent`).
const MAX_CONCURRENT: usize = 2;
/// Jobs queued or running at once (`jobs.max_active`).
const MAX_ACTIVE: usize = 4;

fn datum_base() -> Value {
    json!({"physical": {
        "effective_mass_kg": 6950.0, "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3,
        "midspan_stiffness_n_per_m": 427e3, "bunton_stiffness_n_per_m": 26_330e3,
        "axial_spring_stiffness_n_per_m": 49_145e3, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0
    }})
}

/// A large study of kind `i % 3`, distinct for every `i` (one `p` value is shifted by a
/// multiple of 1e-5, so no two share an id: no cache hits, no coalescing). Each is a few
/// thousand events, below `studies.max_sync_events` (checked), so without `async` it is
/// answered synchronously: about 0.3–1 s of the one study thread each.
fn study(i: usize) -> (&'static str, Value) {
    let p = json!([0.0, 0.3, 0.6, 0.8 + 1e-5 * i as f64]);
    match i % 3 {
        0 => (
            "/v1/studies/impact-sweep",
            json!({"base": datum_base(), "p_values": p, "xi0": {"start": 0.0, "stop": 0.998, "step": 0.002},
                   "compare_with": {}}),
        ),
        1 => (
            "/v1/studies/worst-case",
            json!({"base": datum_base(), "p_values": p, "search": {"scan_points": 400},
                   "targets": ["bunton_force", "rebound_velocity", "skip_force"], "compare_with": {}}),
        ),
        _ => (
            "/v1/studies/parametric",
            json!({"base": datum_base(), "parameter": "effective_mass_kg",
                   "values": {"start": 3000, "stop": 12000, "points": 20}, "p_values": p,
                   "targets": ["bunton_force"]}),
        ),
    }
}

/// Expected events of `body` posted to `path`, as the server computes it.
fn expected_events(path: &str, body: &Value, s: &TestServer) -> usize {
    let request = match path {
        "/v1/studies/impact-sweep" => {
            StudyRequest::ImpactSweep(serde_json::from_value(body.clone()).unwrap())
        }
        "/v1/studies/worst-case" => StudyRequest::WorstCase(serde_json::from_value(body.clone()).unwrap()),
        _ => StudyRequest::Parametric(serde_json::from_value(body.clone()).unwrap()),
    };
    request.normalise(&s.state.work_limits).unwrap().cost().expected_events
}

#[derive(Default, Debug)]
struct Flood {
    ok: usize,
    busy: usize,
    accepted: usize,
    too_many: usize,
    other: Vec<(bool, u16)>,
    /// Slowest refusal (503 or 429): the excess must not wait for a slot.
    slowest_refusal: Duration,
    /// Locations of the jobs accepted.
    jobs: Vec<String>,
}

/// Sends `SYNC` synchronous and `ASYNC` asynchronous distinct studies at once.
async fn flood(s: &TestServer, offset: usize) -> Flood {
    let mut tasks = Vec::new();
    for n in 0..SYNC + ASYNC {
        let is_async = n >= SYNC;
        let (path, mut body) = study(offset + n);
        if is_async {
            body["async"] = json!(true);
        }
        let req = s.post_json(path, &body).timeout(Duration::from_secs(60));
        tasks.push(tokio::spawn(async move {
            let start = Instant::now();
            let res = req.send().await.expect("every flood request is answered");
            let status = res.status().as_u16();
            let header = |name: &str| res.headers().get(name).map(|v| v.to_str().unwrap().to_string());
            let (retry_after, ctype, location) =
                (header("retry-after"), header("content-type"), header("location"));
            let body = res.bytes().await.unwrap();
            (is_async, status, retry_after, ctype, location, body, start.elapsed())
        }));
    }
    let mut out = Flood::default();
    for t in tasks {
        let (is_async, status, retry_after, ctype, location, body, took) = t.await.unwrap();
        let refused = |retry: &str, out: &mut Flood| {
            assert_eq!(retry_after.as_deref(), Some(retry), "{status} carries Retry-After");
            assert_eq!(ctype.as_deref(), Some("application/problem+json"));
            let p: Value = serde_json::from_slice(&body).unwrap();
            assert_eq!(p["status"], status);
            out.slowest_refusal = out.slowest_refusal.max(took);
        };
        match (is_async, status) {
            (false, 200) => out.ok += 1,
            (false, 503) => {
                out.busy += 1;
                refused("1", &mut out);
            }
            (true, 202) => {
                out.accepted += 1;
                out.jobs.push(location.expect("202 carries Location"));
            }
            (true, 429) => {
                out.too_many += 1;
                refused("10", &mut out);
            }
            other => out.other.push(other),
        }
    }
    out
}

/// Time of one request that must answer 200 (with `x-cache: hit` when `hit`).
async fn timed(req: reqwest::RequestBuilder, hit: bool) -> Duration {
    let start = Instant::now();
    let res = req.send().await.unwrap();
    assert_eq!(res.status(), 200, "a probe during the flood");
    if hit {
        assert_eq!(res.headers()["x-cache"], "hit", "answered from the cache");
    }
    res.bytes().await.unwrap();
    start.elapsed()
}

/// Cancels every job of `flood` and waits until none is active.
async fn cancel_jobs(s: &TestServer, flood: &Flood) {
    for job in &flood.jobs {
        let res = s.client.delete(s.url(job)).send().await.unwrap();
        assert!(matches!(res.status().as_u16(), 200 | 202), "DELETE {job}: {}", res.status());
    }
    eventually("every job has ended", || async {
        let c = s.state.jobs.counts().await;
        c.queued + c.running == 0
    })
    .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn flood_of_large_studies_is_shed_and_the_server_stays_responsive() {
    let mut settings = settings();
    settings.pool.size = 1;
    settings.studies.threads = 1;
    settings.studies.max_concurrent = MAX_CONCURRENT;
    settings.studies.retry_after_s = 1;
    settings.jobs.threads = 1;
    settings.jobs.max_running = 1;
    settings.jobs.max_active = MAX_ACTIVE;
    settings.jobs.retry_after_s = 10;
    let s = start(settings).await;

    // Every flood study is large but synchronous by size (so `async` alone decides).
    let max_sync = s.state.settings.studies.max_sync_events;
    for i in 0..3 {
        let (path, body) = study(i);
        let events = expected_events(path, &body, &s);
        println!("{path}: {events} events expected");
        assert!((1000..max_sync).contains(&events), "{path}: {events} events");
    }

    // A cached single case and a cached study, to be fetched during the flood.
    let cached_case = case(0.5, 200);
    assert_eq!(s.post_json("/v1/simulations", &cached_case).send().await.unwrap().status(), 200);
    let cached_study = json!({"base": datum_base(), "p_values": [0.0, 0.5]});
    assert_eq!(s.post_json("/v1/studies/impact-sweep", &cached_study).send().await.unwrap().status(), 200);
    let rss_before = rss_kib();

    let flood_started = Instant::now();
    let (first, during) = tokio::join!(flood(&s, 0), async {
        eventually("a study is running", || async { s.state.results.in_flight() > 0 }).await;
        let (mut health, mut cached) = (Duration::ZERO, Duration::ZERO);
        let mut peak_rss = 0;
        for _ in 0..5 {
            health = health.max(timed(s.client.get(s.url("/healthz")), false).await);
            cached = cached.max(timed(s.post_json("/v1/simulations", &cached_case), true).await);
            cached = cached.max(timed(s.post_json("/v1/studies/impact-sweep", &cached_study), true).await);
            peak_rss = peak_rss.max(rss_kib());
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        let still_busy = s.state.results.in_flight() > 0;
        (health, cached, peak_rss, still_busy)
    });
    let flood_time = flood_started.elapsed();
    let (health, cached, peak_rss, still_busy) = during;
    let rss_after = rss_kib();
    println!(
        "flood of {SYNC} sync + {ASYNC} async studies: {} ok, {} busy (503); {} jobs accepted (202), \
         {} refused (429); other {:?}; in {:.2} s; slowest refusal {:.1} ms; slowest /healthz during \
         it {:.1} ms, slowest cached case/study {:.1} ms (a study still running after the probes: \
         {still_busy}); VmRSS before {rss_before} KiB, peak {peak_rss} KiB, after {rss_after} KiB",
        first.ok,
        first.busy,
        first.accepted,
        first.too_many,
        first.other,
        flood_time.as_secs_f64(),
        first.slowest_refusal.as_secs_f64() * 1e3,
        health.as_secs_f64() * 1e3,
        cached.as_secs_f64() * 1e3,
    );
    assert!(first.other.is_empty(), "sync: only 200 or 503; async: only 202 or 429: {:?}", first.other);
    assert_eq!(first.ok + first.busy, SYNC);
    assert_eq!(first.accepted + first.too_many, ASYNC);
    // 2 admitted at once; a few more get in as the admitted ones finish during the flood.
    assert!(first.ok >= MAX_CONCURRENT, "the admitted studies complete");
    assert!(first.busy >= SYNC / 2, "most of the synchronous excess is refused: {} of {SYNC}", first.busy);
    assert!(first.accepted >= MAX_ACTIVE, "the job table fills");
    assert!(
        first.too_many >= ASYNC / 2,
        "most of the asynchronous excess is refused: {} of {ASYNC}",
        first.too_many
    );
    // Loose bounds for a shared, noisy machine. A refusal that waited for a slot, or a probe
    // queued behind a study, would take whole seconds (each study holds its thread that long).
    assert!(first.slowest_refusal < Duration::from_secs(2), "refused at once: {:?}", first.slowest_refusal);
    assert!(health < Duration::from_millis(750), "healthz stays quick: {health:?}");
    assert!(cached < Duration::from_millis(750), "cached answers stay quick: {cached:?}");
    // Bounded memory: only admitted studies hold memory (their results, a few hundred KB
    // each, are cached), not the refused excess.
    let growth = rss_after.saturating_sub(rss_before).max(peak_rss.saturating_sub(rss_before));
    assert!(growth < 256 * 1024, "memory grew by {growth} KiB");

    // Back to normal: the admitted jobs are cancelled (or have finished), nothing is in
    // flight, and a fresh study of each kind, synchronous and as a job, is served.
    cancel_jobs(&s, &first).await;
    eventually("no study in flight", || async { s.state.results.in_flight() == 0 }).await;
    for i in 0..3 {
        let (path, body) = study(900 + i);
        let res = s.post_json(path, &body).send().await.unwrap();
        assert_eq!(res.status(), 200, "a fresh {path} after the flood");
        assert_eq!(res.headers()["x-cache"], "miss");
        res.bytes().await.unwrap();
    }
    let mut small = json!({"base": datum_base(), "p_values": [0.0, 0.45], "async": true});
    let res = s.post_json("/v1/studies/impact-sweep", &small).send().await.unwrap();
    assert_eq!(res.status(), 202, "a fresh job after the flood");
    let location = res.headers()["location"].to_str().unwrap().to_string();
    let start = Instant::now();
    loop {
        let st: Value = s.client.get(s.url(&location)).send().await.unwrap().json().await.unwrap();
        if st["state"] == "succeeded" {
            break;
        }
        assert!(matches!(st["state"].as_str(), Some("queued" | "running")), "{st}");
        assert!(start.elapsed() < Duration::from_secs(30), "the fresh job finishes: {st}");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    small.as_object_mut().unwrap().remove("async");
    let res = s.post_json("/v1/studies/impact-sweep", &small).send().await.unwrap();
    assert_eq!(res.headers()["x-cache"], "hit", "the job's result is cached");

    // A second flood behaves like the first (no slot or job count was left taken).
    let second = flood(&s, 500).await;
    println!(
        "second flood: {} ok, {} busy; {} accepted, {} refused; other {:?}",
        second.ok, second.busy, second.accepted, second.too_many, second.other
    );
    assert!(second.other.is_empty());
    assert!(second.ok >= MAX_CONCURRENT && second.busy >= SYNC / 2);
    assert!(second.accepted >= MAX_ACTIVE && second.too_many >= ASYNC / 2);
    cancel_jobs(&s, &second).await;
    let rss_end = rss_kib();
    println!("VmRSS after both floods {rss_end} KiB");
    assert!(rss_end.saturating_sub(rss_before) < 256 * 1024);
    s.stop().await.unwrap();
}
