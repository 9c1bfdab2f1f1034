//! Several replicas sharing one Redis, as a portal runs them behind a load balancer — with the
//! real things: a `redis-server` of the test's own, the release binary started two or three
//! times, and nginx in front (tests/deploy_support). Each test has its own Redis and servers
//! on free loopback ports; the tests of this file run one at a time (two cores, several
//! servers each).
//!
//! What they hold to:
//! * a result computed on one replica is a hit on another, with the same bytes and ETag;
//! * any replica answers for any job, and a DELETE on one is seen by all;
//! * a large study is split over every replica's job pool, and its result is the one-process
//!   result to the byte;
//! * a replica killed (SIGKILL) while it holds a chunk loses nothing: another takes it over;
//! * Redis lost while serving: single cases are still answered, job routes 503 with
//!   Retry-After, /readyz says so, metrics count it; once Redis is back (AOF) service resumes
//!   and a job that was running finishes;
//! * an unreachable Redis at start-up is an error naming the URL.
#![cfg(target_os = "linux")]

mod deploy_support;

use std::time::{Duration, Instant};

use deploy_support::*;
use reqwest::StatusCode;
use serde_json::{json, Value};

static SERIAL: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

fn client() -> reqwest::Client {
    reqwest::Client::builder().timeout(Duration::from_secs(30)).build().unwrap()
}

/// A replica pointed at `redis`, with `extra` settings.
fn replica(redis: &Redis, extra: &[(&str, &str)]) -> Server {
    let mut vars = vec![
        ("SHAFTSLAM__REDIS__URL".to_string(), redis.url()),
        ("SHAFTSLAM__JOBS__THREADS".to_string(), "1".to_string()),
        ("SHAFTSLAM__STUDIES__THREADS".to_string(), "1".to_string()),
    ];
    vars.extend(extra.iter().map(|(k, v)| (k.to_string(), v.to_string())));
    Server::start_with_env(vars)
}

/// A single process without Redis: the reference every shared result must equal.
fn single_process() -> Server {
    Server::start_with_env([("SHAFTSLAM__JOBS__THREADS", "1"), ("SHAFTSLAM__STUDIES__THREADS", "1")])
}

fn datum_base() -> Value {
    json!({"physical": {"effective_mass_kg": 6950, "span_m": 6.1, "youngs_modulus_pa": 2.0e11,
        "area_m2": 7.213e-3, "midspan_stiffness_n_per_m": 427000, "bunton_stiffness_n_per_m": 2.633e7,
        "axial_spring_stiffness_n_per_m": 4.9145e7, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0}})
}

/// A parametric study of about `values × 4 × (scan + refinements)` events, as a job.
fn parametric(values: u32, scan_points: u32) -> Value {
    json!({"base": datum_base(), "parameter": "effective_mass_kg",
        "values": {"start": 3000, "stop": 12000, "points": values}, "p_values": [0, 0.3, 0.6, 0.9],
        "targets": ["bunton_force"], "search": {"scan_points": scan_points}, "async": true})
}

struct Answer {
    status: StatusCode,
    headers: reqwest::header::HeaderMap,
    body: Vec<u8>,
}

impl Answer {
    fn json(&self) -> Value {
        serde_json::from_slice(&self.body)
            .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&self.body)))
    }
    fn header(&self, name: &str) -> &str {
        self.headers.get(name).map_or("", |v| v.to_str().unwrap())
    }
}

async fn send(request: reqwest::RequestBuilder) -> Answer {
    let res = request.send().await.unwrap();
    Answer { status: res.status(), headers: res.headers().clone(), body: res.bytes().await.unwrap().to_vec() }
}

async fn post(url: String, body: &Value) -> Answer {
    send(client().post(url).json(body)).await
}

async fn get(url: String) -> Answer {
    send(client().get(url)).await
}

/// Polls job `id` on `base` until it has ended; its last status.
async fn finished(base: &str, id: &str, within: Duration) -> Value {
    let start = Instant::now();
    loop {
        let status = get(format!("{base}/v1/jobs/{id}")).await;
        assert_eq!(status.status, StatusCode::OK, "{}", String::from_utf8_lossy(&status.body));
        let status = status.json();
        let state = status["state"].as_str().unwrap().to_string();
        if !matches!(state.as_str(), "queued" | "running") {
            return status;
        }
        assert!(start.elapsed() < within, "job {id} not finished within {within:?}: {status}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// Submits `study` (with `"async": true`) to `base`; the job id.
async fn submit(base: &str, study: &Value) -> String {
    let answer = post(format!("{base}/v1/studies/parametric"), study).await;
    assert_eq!(answer.status, StatusCode::ACCEPTED, "{}", String::from_utf8_lossy(&answer.body));
    answer.json()["id"].as_str().unwrap().to_string()
}

/// The result bytes of `study` computed by one process without Redis.
async fn one_process_result(study: &Value) -> Vec<u8> {
    let alone = single_process();
    let id = submit(&alone.base(), study).await;
    assert_eq!(finished(&alone.base(), &id, Duration::from_secs(120)).await["state"], "succeeded");
    let result = get(alone.url(&format!("/v1/jobs/{id}/result"))).await;
    assert_eq!(result.status, StatusCode::OK);
    result.body
}

/// A counter's value in a replica's metrics (0 when absent).
async fn metric(server: &Server, name: &str) -> f64 {
    let text = String::from_utf8(get(server.url("/metrics")).await.body).unwrap();
    text.lines()
        .filter(|l| l.starts_with(name))
        .filter_map(|l| l.rsplit(' ').next()?.parse::<f64>().ok())
        .sum()
}

/// A counter summed over `servers`.
async fn summed(servers: &[Server], name: &str) -> f64 {
    let mut sum = 0.0;
    for server in servers {
        sum += metric(server, name).await;
    }
    sum
}

#[tokio::test(flavor = "multi_thread")]
async fn a_result_computed_on_one_replica_is_a_hit_on_another() {
    let _serial = SERIAL.lock().await;
    let redis = Redis::start();
    let (a, b) = (replica(&redis, &[]), replica(&redis, &[]));
    let case = json!({"dimensionless": {"r": 61.663, "k_bar": 4.812, "p": 0.5, "v_bar": 0.3187, "xi0": 0.5, "y_dot0": 3.41}});
    let first = post(a.url("/v1/simulations"), &case).await;
    assert_eq!((first.status, first.header("x-cache")), (StatusCode::OK, "miss"));
    let second = post(b.url("/v1/simulations"), &case).await;
    assert_eq!((second.status, second.header("x-cache")), (StatusCode::OK, "hit"));
    assert_eq!(second.body, first.body, "the same bytes on every replica");
    assert_eq!(second.header("etag"), first.header("etag"));
    let id = first.json()["id"].as_str().unwrap().to_string();
    let fetched = get(b.url(&format!("/v1/simulations/{id}"))).await;
    assert_eq!((fetched.status, fetched.body.clone()), (StatusCode::OK, first.body.clone()));
    // A synchronous study: the same.
    let sweep = json!({"base": datum_base(), "p_values": [0, 0.6]});
    let on_a = post(a.url("/v1/studies/impact-sweep"), &sweep).await;
    let on_b = post(b.url("/v1/studies/impact-sweep"), &sweep).await;
    assert_eq!((on_a.status, on_a.header("x-cache")), (StatusCode::OK, "miss"));
    assert_eq!((on_b.status, on_b.header("x-cache")), (StatusCode::OK, "hit"));
    assert_eq!(on_a.body, on_b.body);
    // The entries carry the TTL an operator's `volatile-lru` eviction needs.
    let key = format!("shaftslam:result:{id}");
    let ttl = redis.cmd(&["TTL", &key]).as_int().unwrap();
    assert!(ttl > 0 && ttl <= 86_400, "TTL of {key}: {ttl}");
}

#[tokio::test(flavor = "multi_thread")]
async fn identical_studies_on_two_replicas_are_computed_once() {
    let _serial = SERIAL.lock().await;
    let redis = Redis::start();
    let (a, b) = (replica(&redis, &[]), replica(&redis, &[]));
    // ~3 000 events, answered at once (under studies.max_sync_events), sent to both at once.
    let mut study = parametric(16, 20);
    study.as_object_mut().unwrap().remove("async");
    let (on_a, on_b) = tokio::join!(
        post(a.url("/v1/studies/parametric"), &study),
        post(b.url("/v1/studies/parametric"), &study)
    );
    assert_eq!((on_a.status, on_b.status), (StatusCode::OK, StatusCode::OK));
    assert_eq!(on_a.body, on_b.body);
    let runs = metric(&a, "shaftslam_studies_total").await + metric(&b, "shaftslam_studies_total").await;
    assert_eq!(runs, 1.0, "one replica computed it, the other waited for its result");
}

#[tokio::test(flavor = "multi_thread")]
async fn any_replica_answers_for_any_job() {
    let _serial = SERIAL.lock().await;
    let redis = Redis::start();
    let servers: Vec<Server> = (0..3).map(|_| replica(&redis, &[])).collect();
    let (a, b, c) = (&servers[0], &servers[1], &servers[2]);
    let study = parametric(8, 20);
    let id = submit(&a.base(), &study).await;
    let status = finished(&b.base(), &id, Duration::from_secs(60)).await;
    assert_eq!(status["state"], "succeeded", "{status}");
    assert_eq!(status["progress"]["fraction"], 1.0);
    let result = get(c.url(&format!("/v1/jobs/{id}/result"))).await;
    assert_eq!(result.status, StatusCode::OK);
    assert_eq!(result.header("etag"), format!("\"{}\"", status["study_id"].as_str().unwrap()));
    assert_eq!(result.body, one_process_result(&study).await, "the one-process result to the byte");
    // The same study POSTed again on any replica is a hit on its id.
    let mut again = study.clone();
    again.as_object_mut().unwrap().remove("async");
    let hit = post(b.url("/v1/studies/parametric"), &again).await;
    assert_eq!((hit.status, hit.header("x-cache")), (StatusCode::OK, "hit"));
    assert_eq!(hit.body, result.body);

    // A long job submitted on A, seen running on B, deleted on C: gone everywhere.
    let long = submit(&a.base(), &parametric(60, 200)).await;
    let start = Instant::now();
    loop {
        let s = get(b.url(&format!("/v1/jobs/{long}"))).await.json();
        if s["state"] == "running" && s["progress"]["events_done"].as_u64().unwrap() > 0 {
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(30), "never seen running: {s}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let deleted = send(client().delete(c.url(&format!("/v1/jobs/{long}")))).await;
    assert_eq!(deleted.status, StatusCode::OK);
    assert_eq!(deleted.json()["state"], "cancelled");
    for server in &servers {
        assert_eq!(get(server.url(&format!("/v1/jobs/{long}"))).await.status, StatusCode::GONE);
    }
    // The replicas stop its chunks: nothing of it is left pending on the queue for long.
    let start = Instant::now();
    loop {
        let pending = redis.cmd(&["XLEN", "shaftslam:chunks"]).as_int().unwrap();
        if pending == 0 {
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(20), "{pending} chunks of a deleted job still queued");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn a_large_study_is_split_over_three_replicas() {
    let _serial = SERIAL.lock().await;
    let redis = Redis::start();
    // Small chunks (a few searches each), so that the three replicas all take some.
    let servers: Vec<Server> =
        (0..3).map(|_| replica(&redis, &[("SHAFTSLAM__REDIS__CHUNK_EVENTS", "150")])).collect();
    let study = parametric(40, 20);
    let id = submit(&servers[0].base(), &study).await;
    let status = finished(&servers[1].base(), &id, Duration::from_secs(120)).await;
    assert_eq!(status["state"], "succeeded", "{status}");
    for (i, server) in servers.iter().enumerate() {
        let chunks = metric(server, "shaftslam_study_chunks_total{outcome=\"ok\"}").await;
        assert!(chunks >= 1.0, "replica {i} computed no chunk");
    }
    let result = get(servers[2].url(&format!("/v1/jobs/{id}/result"))).await;
    assert_eq!(result.body, one_process_result(&study).await, "the one-process result to the byte");
    let ended: f64 = summed(&servers, "shaftslam_studies_total{kind=\"parametric\",outcome=\"ok\"}").await;
    assert_eq!(ended, 1.0, "the replica that assembled it counted the study once");
    let done = status["progress"]["events_done"].as_u64().unwrap();
    assert_eq!(done, result.json()["events"].as_u64().unwrap(), "progress is the sum over chunks");
}

#[tokio::test(flavor = "multi_thread")]
async fn a_replica_killed_holding_a_chunk_loses_nothing() {
    let _serial = SERIAL.lock().await;
    let redis = Redis::start();
    let settings =
        [("SHAFTSLAM__REDIS__CHUNK_EVENTS", "4000"), ("SHAFTSLAM__REDIS__VISIBILITY_TIMEOUT_S", "2")];
    let a = replica(&redis, &settings);
    let mut b = replica(&redis, &settings);
    let study = parametric(40, 200);
    let id = submit(&a.base(), &study).await;
    // Kill B while it holds a chunk: its consumer (named after its pid) has one pending.
    let needle = format!("-{}-", b.pid().unwrap());
    let start = Instant::now();
    loop {
        let pending = format!("{:?}", redis.cmd(&["XPENDING", "shaftslam:chunks", "workers"]));
        if pending.contains(&needle) {
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(30), "B never took a chunk: {pending}");
        std::thread::sleep(Duration::from_millis(5));
    }
    b.kill9();
    let status = finished(&a.base(), &id, Duration::from_secs(180)).await;
    assert_eq!(status["state"], "succeeded", "{status}");
    // (Its log reaches the test through a pipe and a reader thread: waited for, not read once.)
    let took_over = tokio::task::block_in_place(|| {
        a.wait_for_line(Duration::from_secs(20), |l| l.contains("took over a chunk")).is_some()
    });
    assert!(took_over, "A took B's chunk over");
    let result = get(a.url(&format!("/v1/jobs/{id}/result"))).await;
    assert_eq!(result.body, one_process_result(&study).await, "the one-process result to the byte");
}

#[tokio::test(flavor = "multi_thread")]
async fn redis_lost_while_serving_is_answered_then_recovered() {
    let _serial = SERIAL.lock().await;
    let mut redis = Redis::start_aof();
    let a = replica(&redis, &[("SHAFTSLAM__REDIS__CHUNK_EVENTS", "2000")]);
    let b = replica(&redis, &[("SHAFTSLAM__REDIS__CHUNK_EVENTS", "2000")]);
    let small = parametric(4, 20);
    let done_id = submit(&a.base(), &small).await;
    assert_eq!(finished(&a.base(), &done_id, Duration::from_secs(60)).await["state"], "succeeded");
    let study = parametric(40, 200);
    let running = submit(&a.base(), &study).await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    redis.stop();

    // Single cases are still answered, computed.
    let case = json!({"dimensionless": {"r": 61.663, "k_bar": 4.812, "p": 0.3, "v_bar": 0.3187, "xi0": 0.25, "y_dot0": 3.41}});
    let answer = post(b.url("/v1/simulations"), &case).await;
    assert_eq!((answer.status, answer.header("x-cache")), (StatusCode::OK, "miss"));
    // Job routes: 503 with Retry-After, on every replica, for every route.
    for url in [b.url(&format!("/v1/jobs/{done_id}")), a.url(&format!("/v1/jobs/{done_id}/result"))] {
        let answer = get(url).await;
        assert_eq!(
            answer.status,
            StatusCode::SERVICE_UNAVAILABLE,
            "{}",
            String::from_utf8_lossy(&answer.body)
        );
        assert_eq!(answer.header("content-type"), "application/problem+json");
        assert!(!answer.header("retry-after").is_empty());
    }
    let refused = post(b.url("/v1/studies/parametric"), &small).await;
    assert_eq!(refused.status, StatusCode::SERVICE_UNAVAILABLE);
    // Readiness says so (still 200: single cases are served), and the metrics count it.
    let ready = get(a.url("/readyz")).await;
    assert_eq!(ready.status, StatusCode::OK);
    assert_eq!(
        (ready.json()["status"].clone(), ready.json()["shared_store"].clone()),
        (json!("degraded"), json!("unreachable"))
    );
    assert!(metric(&a, "shaftslam_redis_errors_total").await >= 1.0);
    assert_eq!(metric(&a, "shaftslam_redis_up").await, 0.0);

    // Redis back, with its append-only file: service resumes, the running job finishes.
    redis.start_again();
    let start = Instant::now();
    while get(a.url("/readyz")).await.json()["status"] != "ready"
        || get(b.url("/readyz")).await.json()["status"] != "ready"
    {
        assert!(start.elapsed() < Duration::from_secs(20), "the replicas did not see Redis back");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let kept = get(b.url(&format!("/v1/jobs/{done_id}/result"))).await;
    assert_eq!(kept.status, StatusCode::OK, "a finished job survived the restart");
    let status = finished(&b.base(), &running, Duration::from_secs(180)).await;
    assert_eq!(status["state"], "succeeded", "{status}");
    let result = get(a.url(&format!("/v1/jobs/{running}/result"))).await;
    assert_eq!(result.body, one_process_result(&study).await, "nothing half-written: the one-process result");
}

#[tokio::test(flavor = "multi_thread")]
async fn the_same_flows_through_nginx() {
    let _serial = SERIAL.lock().await;
    let redis = Redis::start();
    let servers: Vec<Server> = (0..2).map(|_| replica(&redis, &[])).collect();
    let nginx = Nginx::start(&servers.iter().map(|s| s.addr()).collect::<Vec<_>>());
    let case = json!({"dimensionless": {"r": 61.663, "k_bar": 4.812, "p": 0.7, "v_bar": 0.3187, "xi0": 0.4, "y_dot0": 3.41}});
    let first = post(nginx.url("/v1/simulations"), &case).await;
    let second = post(nginx.url("/v1/simulations"), &case).await;
    assert_eq!((first.header("x-cache"), second.header("x-cache")), ("miss", "hit"));
    assert_eq!(first.body, second.body);
    let id = submit(&nginx.base(), &parametric(8, 20)).await;
    let status = finished(&nginx.base(), &id, Duration::from_secs(60)).await;
    assert_eq!(status["state"], "succeeded");
    assert_eq!(get(nginx.url(&format!("/v1/jobs/{id}/result"))).await.status, StatusCode::OK);
    assert_eq!(send(client().delete(nginx.url(&format!("/v1/jobs/{id}")))).await.status, StatusCode::OK);
    assert_eq!(get(nginx.url(&format!("/v1/jobs/{id}"))).await.status, StatusCode::GONE);
    // Round robin reached both replicas.
    for server in &servers {
        assert!(metric(server, "shaftslam_http_requests_total").await >= 2.0);
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn an_unreachable_redis_at_start_up_is_an_error_naming_it() {
    let _serial = SERIAL.lock().await;
    let url = format!("redis://127.0.0.1:{}/0", free_port());
    let failure = Server::builder()
        .env("SHAFTSLAM__REDIS__URL", url.clone())
        .try_start()
        .err()
        .expect("must not start");
    let text = failure.to_string();
    assert!(text.contains(&url) && text.contains("unreachable"), "{text}");
    assert!(failure.status.is_some_and(|s| !s.success()), "{text}");
}

#[tokio::test(flavor = "multi_thread")]
async fn retention_holds_for_the_shared_jobs() {
    let _serial = SERIAL.lock().await;
    let redis = Redis::start();
    let keep_one = [("SHAFTSLAM__JOBS__KEEP_FINISHED", "1")];
    let (a, b) = (replica(&redis, &keep_one), replica(&redis, &keep_one));
    let first = submit(&a.base(), &parametric(3, 20)).await;
    assert_eq!(finished(&a.base(), &first, Duration::from_secs(60)).await["state"], "succeeded");
    let second = submit(&b.base(), &parametric(4, 20)).await;
    assert_eq!(finished(&b.base(), &second, Duration::from_secs(60)).await["state"], "succeeded");
    // One finished job is kept: the older one is gone on every replica, with all it held.
    for server in [&a, &b] {
        assert_eq!(get(server.url(&format!("/v1/jobs/{first}"))).await.status, StatusCode::GONE);
        assert_eq!(get(server.url(&format!("/v1/jobs/{second}/result"))).await.status, StatusCode::OK);
    }
    let leftover =
        redis.cmd(&["EXISTS", &format!("shaftslam:job:{first}"), &format!("shaftslam:job:{first}:result")]);
    assert_eq!(leftover.as_int(), Some(0));
    assert!(
        metric(&a, "shaftslam_jobs_pruned_total").await + metric(&b, "shaftslam_jobs_pruned_total").await
            >= 1.0
    );
    // The metrics count the shared jobs by state, the same on every replica.
    assert_eq!(metric(&a, "shaftslam_jobs{state=\"succeeded\"}").await, 1.0);
    assert_eq!(metric(&b, "shaftslam_jobs{state=\"succeeded\"}").await, 1.0);
}

#[tokio::test(flavor = "multi_thread")]
async fn a_study_whose_event_fails_fails_its_job_on_every_replica() {
    let _serial = SERIAL.lock().await;
    let redis = Redis::start();
    // Three integrator steps end no event: every event of the study fails.
    let starved = [("SHAFTSLAM__LIMITS__MAX_STEPS", "3"), ("SHAFTSLAM__REDIS__CHUNK_EVENTS", "100")];
    let (a, b) = (replica(&redis, &starved), replica(&redis, &starved));
    let id = submit(&a.base(), &parametric(6, 20)).await;
    let status = finished(&b.base(), &id, Duration::from_secs(60)).await;
    assert_eq!(status["state"], "failed", "{status}");
    assert_eq!(status["error"]["status"], 422, "{status}");
    assert!(status["error"]["detail"].as_str().unwrap().contains("failed"), "{status}");
    let result = get(a.url(&format!("/v1/jobs/{id}/result"))).await;
    assert_eq!(result.status, StatusCode::CONFLICT);
    // Its other chunks stop: nothing of it stays on the queue.
    let start = Instant::now();
    while redis.cmd(&["XLEN", "shaftslam:chunks"]).as_int() != Some(0) {
        assert!(start.elapsed() < Duration::from_secs(20), "chunks of a failed job still queued");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn identical_jobs_on_two_replicas_compute_the_study_once() {
    let _serial = SERIAL.lock().await;
    let redis = Redis::start();
    let (a, b) = (replica(&redis, &[]), replica(&redis, &[]));
    let servers = [a, b];
    let study = parametric(40, 100);
    // The second job follows the first: it is a job of its own (its own id, cancellable on its
    // own), but the study is computed once.
    let first = submit(&servers[0].base(), &study).await;
    let second = submit(&servers[1].base(), &study).await;
    assert_ne!(first, second);
    let s1 = finished(&servers[1].base(), &first, Duration::from_secs(120)).await;
    let s2 = finished(&servers[0].base(), &second, Duration::from_secs(120)).await;
    assert_eq!((s1["state"].as_str(), s2["state"].as_str()), (Some("succeeded"), Some("succeeded")));
    let r1 = get(servers[0].url(&format!("/v1/jobs/{first}/result"))).await;
    let r2 = get(servers[1].url(&format!("/v1/jobs/{second}/result"))).await;
    assert_eq!(r1.body, r2.body);
    let events = r1.json()["events"].as_f64().unwrap();
    let computed = summed(&servers, "shaftslam_study_events_total{source=\"computed\"}").await;
    assert_eq!(computed, events, "the study's events were computed once");
    assert_eq!(s2["progress"]["events_done"], s1["progress"]["events_done"]);

    // Deleting the job that computes leaves its follower to compute the study itself.
    let study = parametric(40, 101);
    let leader = submit(&servers[0].base(), &study).await;
    let follower = submit(&servers[1].base(), &study).await;
    let deleted = send(client().delete(servers[1].url(&format!("/v1/jobs/{leader}")))).await;
    assert_eq!(deleted.json()["state"], "cancelled", "the leader was still computing");
    // (Logged before the DELETE answers, but read through a pipe and a reader thread.)
    let promoted = tokio::task::block_in_place(|| {
        servers[1]
            .wait_for_line(Duration::from_secs(20), |l| l.contains("takes over the study of a deleted job"))
            .is_some()
    });
    assert!(promoted, "the follower was promoted");
    let status = finished(&servers[0].base(), &follower, Duration::from_secs(120)).await;
    assert_eq!(status["state"], "succeeded", "{status}");
    let result = get(servers[0].url(&format!("/v1/jobs/{follower}/result"))).await;
    assert_eq!(result.body, one_process_result(&study).await, "the one-process result to the byte");
}

/// Submits `body` (with `"async": true`) to `path` on `base`; the job id.
async fn submit_to(base: &str, path: &str, body: &Value) -> String {
    let answer = post(format!("{base}{path}"), body).await;
    assert_eq!(answer.status, StatusCode::ACCEPTED, "{}", String::from_utf8_lossy(&answer.body));
    answer.json()["id"].as_str().unwrap().to_string()
}

/// The datum skip of sustained.md §6 over a few spans (no misalignment of its own).
fn datum_skip_run(spans: f64) -> Value {
    json!({ "physical": {
        "skip": { "mass_kg": 20000, "inertia_kg_m2": 2.5e5, "top_plate_above_cg_m": 6.0, "bottom_plate_below_cg_m": 6.0 },
        "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3,
        "midspan_stiffness_n_per_m": 427000, "bunton_stiffness_n_per_m": 2.633e7,
        "axial_spring_stiffness_n_per_m": 4.9145e7, "axial_load_ratio": 0.3,
        "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0, "impact_position": 0.5,
        "clearance_a_m": 0.01, "clearance_b_m": 0.01 },
      "spans": spans, "history": { "points": 20 } })
}

#[tokio::test(flavor = "multi_thread")]
async fn sustained_runs_and_their_monte_carlo_go_through_the_shared_queue() {
    let _serial = SERIAL.lock().await;
    let redis = Redis::start();
    // Chunks of about one seed each, so that both replicas take some.
    let servers: Vec<Server> =
        (0..2).map(|_| replica(&redis, &[("SHAFTSLAM__REDIS__CHUNK_EVENTS", "1")])).collect();
    let study = json!({ "run": datum_skip_run(3.0), "seeds": 8, "rms_m": 0.002, "async": true });
    let path = "/v1/studies/sustained-monte-carlo";
    let id = submit_to(&servers[0].base(), path, &study).await;
    let status = finished(&servers[1].base(), &id, Duration::from_secs(120)).await;
    assert_eq!(status["state"], "succeeded", "{status}");
    assert_eq!(status["kind"], "sustained-monte-carlo");
    let result = get(servers[1].url(&format!("/v1/jobs/{id}/result"))).await;
    let chunks = summed(&servers, "shaftslam_study_chunks_total{outcome=\"ok\"}").await;
    assert!(chunks >= 8.0, "one seed per chunk: {chunks}");

    let alone = single_process();
    let alone_id = submit_to(&alone.base(), path, &study).await;
    assert_eq!(finished(&alone.base(), &alone_id, Duration::from_secs(120)).await["state"], "succeeded");
    let expected = get(alone.url(&format!("/v1/jobs/{alone_id}/result"))).await;
    assert_eq!(result.body, expected.body, "the one-process Monte Carlo to the byte");

    // One run as a job on one replica, its result read on the other.
    let mut run = datum_skip_run(3.0);
    run["async"] = json!(true);
    let id = submit_to(&servers[1].base(), "/v1/sustained-slamming", &run).await;
    let status = finished(&servers[0].base(), &id, Duration::from_secs(120)).await;
    assert_eq!(status["state"], "succeeded", "{status}");
    assert_eq!(status["progress"]["fraction"], 1.0, "{status}");
    let result = get(servers[0].url(&format!("/v1/jobs/{id}/result"))).await;
    let alone_id = submit_to(&alone.base(), "/v1/sustained-slamming", &run).await;
    assert_eq!(finished(&alone.base(), &alone_id, Duration::from_secs(120)).await["state"], "succeeded");
    let expected = get(alone.url(&format!("/v1/jobs/{alone_id}/result"))).await;
    assert_eq!(result.body, expected.body, "the one-process run to the byte");
}
