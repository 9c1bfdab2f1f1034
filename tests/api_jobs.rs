//! Jobs: studies too large for a synchronous answer, or sent with `"async": true` — lifecycle,
//! progress, cancellation, limits, and persistence across a real restart of the server
//! process.

mod api_support;

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use api_support::*;
use serde_json::{json, Value};

fn datum_base() -> Value {
    json!({"physical": {
        "effective_mass_kg": 6950.0, "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3,
        "midspan_stiffness_n_per_m": 427e3, "bunton_stiffness_n_per_m": 26_330e3,
        "axial_spring_stiffness_n_per_m": 49_145e3, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0
    }})
}

/// A sweep of `p_count` × 1000 positions × 2 guides: 2000 events per `p` (p in [0, 0.9)).
fn big_sweep(p_count: usize) -> Value {
    let p: Vec<f64> = (0..p_count).map(|i| 0.9 * i as f64 / p_count as f64).collect();
    json!({"base": datum_base(), "p_values": p, "xi0": {"start": 0.0, "stop": 0.999, "step": 0.001},
           "compare_with": {}})
}

async fn status(client: &reqwest::Client, url: &str) -> Value {
    let res = client.get(url).send().await.unwrap();
    assert_eq!(res.status(), 200, "{url}");
    res.json().await.unwrap()
}

/// Polls the job at `url` until `cond` holds on its status (20 s at most); returns it.
async fn wait_for(client: &reqwest::Client, url: &str, what: &str, cond: impl Fn(&Value) -> bool) -> Value {
    let start = std::time::Instant::now();
    loop {
        let st = status(client, url).await;
        if cond(&st) {
            return st;
        }
        assert!(start.elapsed() < Duration::from_secs(60), "timed out waiting for {what}: {st}");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
}

fn state_is(s: &'static str) -> impl Fn(&Value) -> bool {
    move |st: &Value| st["state"] == s
}

#[tokio::test]
async fn async_flag_gives_a_job_whose_result_equals_the_synchronous_one() {
    let s = start(settings()).await;
    let req = json!({"base": datum_base(), "p_values": [0.0, 0.5], "async": true});
    let res = s.post_json("/v1/studies/impact-sweep", &req).send().await.unwrap();
    assert_eq!(res.status(), 202);
    let location = res.headers()["location"].to_str().unwrap().to_string();
    assert!(location.starts_with("/v1/jobs/"), "{location}");
    let accepted: Value = res.json().await.unwrap();
    assert_eq!(accepted["kind"], "impact-sweep");
    assert!(matches!(accepted["state"].as_str(), Some("queued" | "running")), "{accepted}");
    assert_eq!(accepted["progress"]["events_expected"], 40);

    let done = wait_for(&s.client, &s.url(&location), "success", state_is("succeeded")).await;
    assert_eq!(done["progress"]["events_done"], 40);
    assert_eq!(done["progress"]["fraction"], 1.0);
    let result_url = done["result_url"].as_str().unwrap();
    let res = s.client.get(s.url(result_url)).send().await.unwrap();
    assert_eq!(res.status(), 200);
    let result: Value = res.json().await.unwrap();
    assert_eq!(result["id"], done["study_id"]);
    assert_eq!(result["events"], 40);
    let csv = s.client.get(s.url(result_url)).header("accept", "text/csv").send().await.unwrap();
    assert_eq!(csv.status(), 200);
    assert_eq!(csv.text().await.unwrap().lines().filter(|l| !l.starts_with('#')).count(), 41);

    // The same study without the flag now comes from the cache, same document.
    let mut sync = req.clone();
    sync.as_object_mut().unwrap().remove("async");
    let res = s.post_json("/v1/studies/impact-sweep", &sync).send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert_eq!(res.headers()["x-cache"], "hit");
    assert_eq!(res.json::<Value>().await.unwrap(), result);

    // `?async=true` works too.
    let res = s
        .post_json("/v1/studies/worst-case?async=true", &json!({"base": datum_base(), "p_values": [0.3]}))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 202);

    // Unknown jobs: 404 problem.
    let res = s.client.get(s.url("/v1/jobs/nope")).send().await.unwrap();
    assert_eq!(res.status(), 404);
    assert_eq!(res.headers()["content-type"], "application/problem+json");
    s.stop().await.unwrap();
}

/// Identical jobs queued behind one another: the first computes the study, the others take
/// its result from the cache when their turn comes (each of 16 identical jobs used to compute
/// it again; found by a review).
#[tokio::test]
async fn an_identical_job_queued_behind_another_is_answered_from_its_result() {
    let mut settings = settings();
    settings.jobs.max_running = 1;
    let s = start(settings).await;
    let mut req = big_sweep(2);
    req["async"] = true.into();
    let mut locations = Vec::new();
    for _ in 0..3 {
        let res = s.post_json("/v1/studies/impact-sweep", &req).send().await.unwrap();
        assert_eq!(res.status(), 202, "the first is still running: each is a job");
        locations.push(res.headers()["location"].to_str().unwrap().to_string());
    }
    let mut results = Vec::new();
    for (i, location) in locations.iter().enumerate() {
        let done = wait_for(&s.client, &s.url(location), "success", state_is("succeeded")).await;
        // Only the first computed its events.
        let computed = done["progress"]["events_done"].as_u64().unwrap();
        assert_eq!(computed, if i == 0 { 4000 } else { 0 }, "job {i}: {done}");
        assert_eq!(done["progress"]["fraction"], 1.0);
        let res = s.client.get(s.url(done["result_url"].as_str().unwrap())).send().await.unwrap();
        results.push(res.bytes().await.unwrap());
    }
    assert!(results.iter().all(|r| r == &results[0]), "the same document, to the byte");
    s.stop().await.unwrap();
}

#[tokio::test]
async fn a_large_study_becomes_a_job_that_reports_progress_and_can_be_cancelled() {
    let mut settings = settings();
    settings.studies.max_sync_events = 1000;
    settings.jobs.max_running = 1;
    let s = start(settings).await;

    // 20 × 2000 = 40 000 events: well over the synchronous bound, a few seconds of work.
    let res = s.post_json("/v1/studies/impact-sweep", &big_sweep(20)).send().await.unwrap();
    assert_eq!(res.status(), 202);
    let first = s.url(res.headers()["location"].to_str().unwrap());
    // A second one waits its turn (one job runs at a time).
    let res = s.post_json("/v1/studies/impact-sweep", &big_sweep(19)).send().await.unwrap();
    assert_eq!(res.status(), 202);
    let second = s.url(res.headers()["location"].to_str().unwrap());

    let running = wait_for(&s.client, &first, "progress", |st| {
        st["state"] == "running"
            && st["progress"]["events_done"].as_u64().unwrap() > 0
            && st["progress"]["estimated_remaining_s"].is_number()
    })
    .await;
    let p = &running["progress"];
    assert_eq!(p["events_expected"], 40_000);
    assert!(p["elapsed_s"].as_f64().unwrap() > 0.0);
    assert!(p["fraction"].as_f64().unwrap() < 1.0);
    assert_eq!(status(&s.client, &second).await["state"], "queued");
    assert_eq!(s.metric("shaftslam_job_queue_depth").await, 1.0);
    assert_eq!(s.metric("shaftslam_jobs{state=\"queued\"}").await, 1.0);
    assert_eq!(s.metric("shaftslam_jobs{state=\"running\"}").await, 1.0);
    // No result yet: 409.
    let res = s.client.get(format!("{first}/result")).send().await.unwrap();
    assert_eq!(res.status(), 409);

    // Delete the queued one: cancelled and forgotten at once.
    let res = s.client.delete(&second).send().await.unwrap();
    assert_eq!(res.status(), 200);
    let queued: Value = res.json().await.unwrap();
    assert_eq!(queued["state"], "cancelled");
    assert_eq!(queued["progress"]["elapsed_s"], 0.0, "it never started: {queued}");
    // Delete the running one: its last status says cancelled; the study stops before its
    // next event, in the background.
    let res = s.client.delete(&first).send().await.unwrap();
    assert_eq!(res.status(), 200);
    let last: Value = res.json().await.unwrap();
    assert_eq!(last["state"], "cancelled", "{last}");
    assert!(last["result_url"].is_null());
    // The time it ran is kept (it once read 0 once cancelled).
    assert!(last["progress"]["elapsed_s"].as_f64().unwrap() >= p["elapsed_s"].as_f64().unwrap(), "{last}");

    // Deleted means gone: every route of both ids answers 410, a second DELETE too.
    for url in [first.clone(), format!("{first}/result"), second.clone()] {
        assert_eq!(s.client.get(&url).send().await.unwrap().status(), 410, "GET {url}");
    }
    assert_eq!(s.client.delete(&first).send().await.unwrap().status(), 410);
    assert_eq!(s.metric("shaftslam_job_queue_depth").await, 0.0);
    assert_eq!(s.metric("shaftslam_jobs{state=\"running\"}").await, 0.0);
    assert_eq!(s.metric("shaftslam_jobs{state=\"cancelled\"}").await, 0.0);
    // Only the running one ran, and it stopped short: counted once as cancelled.
    eventually_metric(&s, "shaftslam_studies_total{kind=\"impact-sweep\",outcome=\"cancelled\"}", 1.0).await;
    let done = s.metric("shaftslam_study_events_total{source=\"computed\"}").await;
    assert!(done > 0.0 && done < 40_000.0, "{done}");
    s.stop().await.unwrap();
}

#[tokio::test]
async fn finished_jobs_beyond_the_retention_bound_are_gone_410_unknown_ids_404() {
    let mut settings = settings();
    settings.jobs.keep_finished = 1;
    let s = start(settings).await;
    let submit = |p: f64| {
        let body = json!({"base": datum_base(), "p_values": [p], "xi0": {"values": [0.5]}, "async": true});
        s.post_json("/v1/studies/impact-sweep", &body).send()
    };
    let res = submit(0.1).await.unwrap();
    let first = s.url(res.headers()["location"].to_str().unwrap());
    wait_for(&s.client, &first, "success", state_is("succeeded")).await;
    assert_eq!(s.metric("shaftslam_jobs{state=\"succeeded\"}").await, 1.0);
    let res = submit(0.2).await.unwrap();
    let second = s.url(res.headers()["location"].to_str().unwrap());
    wait_for(&s.client, &second, "success", state_is("succeeded")).await;

    // The first is pruned (at the latest when the second finished): 410 problem everywhere.
    for (method, url) in
        [("GET", first.clone()), ("GET", format!("{first}/result")), ("DELETE", first.clone())]
    {
        let req = if method == "GET" { s.client.get(&url) } else { s.client.delete(&url) };
        let res = req.send().await.unwrap();
        assert_eq!(res.status(), 410, "{method} {url}");
        assert_eq!(res.headers()["content-type"], "application/problem+json");
        let p: Value = res.json().await.unwrap();
        assert_eq!(p["type"], "urn:shaftslam:problem:job-gone", "{p}");
        assert!(p["detail"].as_str().unwrap().contains("jobs.keep_finished"), "{p}");
    }
    assert_eq!(s.metric("shaftslam_jobs_pruned_total").await, 1.0);
    assert_eq!(s.metric("shaftslam_jobs{state=\"succeeded\"}").await, 1.0);
    // The newest is kept.
    let res = s.client.get(format!("{second}/result")).send().await.unwrap();
    assert_eq!(res.status(), 200);
    // An id this service never issued is 404, also one of the right length.
    for id in ["nope", "5f0c3a9e2b7d41c8a6e1f0b2c3d4e5f6"] {
        let res = s.client.get(s.url(&format!("/v1/jobs/{id}"))).send().await.unwrap();
        assert_eq!(res.status(), 404, "{id}");
    }
    s.stop().await.unwrap();
}

#[tokio::test]
async fn jobs_are_bounded_in_number_and_size() {
    let mut settings = settings();
    settings.studies.max_sync_events = 1000;
    settings.studies.max_events = 30_000;
    settings.jobs.max_active = 1;
    let s = start(settings).await;
    let res = s.post_json("/v1/studies/impact-sweep", &big_sweep(10)).send().await.unwrap();
    assert_eq!(res.status(), 202);
    let first = s.url(res.headers()["location"].to_str().unwrap());
    // A second active job is refused with Retry-After.
    let res = s.post_json("/v1/studies/impact-sweep", &big_sweep(3)).send().await.unwrap();
    assert_eq!(res.status(), 429);
    assert_eq!(res.headers()["retry-after"], "10");
    let p: Value = res.json().await.unwrap();
    assert_eq!(p["type"], "urn:shaftslam:problem:too-many-jobs");
    // Too large for any job: 422 before anything runs (20 × 2000 events > 30 000).
    let res = s.post_json("/v1/studies/impact-sweep", &big_sweep(20)).send().await.unwrap();
    assert_eq!(res.status(), 422);
    let p: Value = res.json().await.unwrap();
    assert_eq!(p["errors"][0]["pointer"], "", "{p}");
    assert_eq!(p["errors"][0]["value"], 40_000, "{p}");
    // Once the first is gone (here: deleted), another is accepted.
    assert_eq!(s.client.delete(&first).send().await.unwrap().status(), 200);
    let res = s.post_json("/v1/studies/impact-sweep", &big_sweep(1)).send().await.unwrap();
    assert_eq!(res.status(), 202);
    s.stop().await.unwrap();
}

/// Waits (bounded) until metric `name` reads `value`: a deleted running study is counted
/// when it actually stops, just after the DELETE is answered.
async fn eventually_metric(s: &TestServer, name: &str, value: f64) {
    for _ in 0..200 {
        if s.metric(name).await == value {
            return;
        }
        tokio::time::sleep(std::time::Duration::from_millis(25)).await;
    }
    panic!("{name} never reached {value}: {}", s.metric(name).await);
}

/// The real `shaftslam serve` process on a free loopback port with data directory `dir`.
struct Process {
    child: Child,
    base: String,
}

fn spawn_server(dir: &std::path::Path) -> Process {
    spawn_server_with(dir, &[])
}

fn spawn_server_with(dir: &std::path::Path, env: &[(&str, &str)]) -> Process {
    let mut child = Command::new(env!("CARGO_BIN_EXE_shaftslam"))
        .args(["serve", "--bind", "127.0.0.1:0"])
        .envs(env.iter().copied())
        .env("SHAFTSLAM__LOG__FORMAT", "json")
        .env("SHAFTSLAM__JOBS__DATA_DIR", dir)
        .env("SHAFTSLAM__STUDIES__MAX_SYNC_EVENTS", "1000")
        .env_remove("RUST_LOG")
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("starting shaftslam serve");
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut sent = false;
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if !sent {
                if let Ok(v) = serde_json::from_str::<Value>(&line) {
                    if let Some(addr) = v["addr"].as_str() {
                        let _ = tx.send(addr.to_string());
                        sent = true;
                    }
                }
            }
        }
    });
    let addr = rx.recv_timeout(Duration::from_secs(30)).expect("the server logs its address");
    Process { child, base: format!("http://{addr}") }
}

impl Drop for Process {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[tokio::test]
async fn jobs_survive_real_restarts_and_killed_or_stopped_jobs_report_interrupted() {
    let dir = temp_dir("restart");
    let client = client();
    let post = |base: &str, body: Value| {
        client
            .post(format!("{base}/v1/studies/impact-sweep"))
            .header("content-type", "application/json")
            .body(body.to_string())
    };

    let mut server = spawn_server(&dir);
    // A job that finishes.
    let res = post(&server.base, json!({"base": datum_base(), "p_values": [0.0, 0.9], "async": true}))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 202);
    let finished = res.headers()["location"].to_str().unwrap().to_string();
    let done =
        wait_for(&client, &format!("{}{finished}", server.base), "success", state_is("succeeded")).await;
    let result_before: Value = client
        .get(format!("{}{}", server.base, done["result_url"].as_str().unwrap()))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    // A job that is still running when the process dies (30 × 2000 events).
    let res = post(&server.base, big_sweep(30)).send().await.unwrap();
    assert_eq!(res.status(), 202);
    let running = res.headers()["location"].to_str().unwrap().to_string();
    wait_for(&client, &format!("{}{running}", server.base), "running", |st| {
        st["state"] == "running" && st["progress"]["events_done"].as_u64().unwrap() > 0
    })
    .await;
    // Kill the process (SIGKILL: no chance to write anything more).
    server.child.kill().unwrap();
    server.child.wait().unwrap();
    drop(server);

    let server = spawn_server(&dir);
    let st = status(&client, &format!("{}{finished}", server.base)).await;
    assert_eq!(st["state"], "succeeded");
    let res =
        client.get(format!("{}{}", server.base, st["result_url"].as_str().unwrap())).send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert_eq!(res.json::<Value>().await.unwrap(), result_before);
    let st = status(&client, &format!("{}{running}", server.base)).await;
    assert_eq!(st["state"], "interrupted", "{st}");
    assert!(st["finished_unix_s"].is_number());
    let res = client.get(format!("{}{running}/result", server.base)).send().await.unwrap();
    assert_eq!(res.status(), 409);

    // A graceful stop (SIGTERM) while a job runs: recorded as interrupted at once.
    let mut server = server;
    let res = post(&server.base, big_sweep(29)).send().await.unwrap();
    assert_eq!(res.status(), 202);
    let stopped = res.headers()["location"].to_str().unwrap().to_string();
    wait_for(&client, &format!("{}{stopped}", server.base), "running", |st| {
        st["state"] == "running" && st["progress"]["events_done"].as_u64().unwrap() > 0
    })
    .await;
    let term = Command::new("kill").args(["-TERM", &server.child.id().to_string()]).status().unwrap();
    assert!(term.success());
    let exit = server.child.wait().unwrap();
    assert!(exit.success(), "{exit:?}");
    drop(server);
    let server = spawn_server(&dir);
    let st = status(&client, &format!("{}{stopped}", server.base)).await;
    assert_eq!(st["state"], "interrupted", "{st}");
    assert!(st["progress"]["events_done"].as_u64().unwrap() > 0, "{st}");
    assert_eq!(status(&client, &format!("{}{finished}", server.base)).await["state"], "succeeded");
    drop(server);

    // Restarted with room for one finished job: the newest (the stopped one) is kept, the
    // others are removed from the store for good (410 on the next start, too).
    let server = spawn_server_with(&dir, &[("SHAFTSLAM__JOBS__KEEP_FINISHED", "1")]);
    assert_eq!(status(&client, &format!("{}{stopped}", server.base)).await["state"], "interrupted");
    for gone in [&finished, &running] {
        let res = client.get(format!("{}{gone}", server.base)).send().await.unwrap();
        assert_eq!(res.status(), 410, "{gone}");
    }
    drop(server);
    let server = spawn_server(&dir);
    let res = client.get(format!("{}{finished}", server.base)).send().await.unwrap();
    assert_eq!(res.status(), 410);
    assert_eq!(status(&client, &format!("{}{stopped}", server.base)).await["state"], "interrupted");
    drop(server);
    let _ = std::fs::remove_dir_all(&dir);
}
