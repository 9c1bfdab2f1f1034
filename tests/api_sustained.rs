//! `POST /v1/sustained-slamming` against the real server on loopback: the answer is the
//! library's run to the byte, cached by its id, CSV of the contact table, bad input named by
//! field, a run beyond its bound refused naming the bound, and long runs as jobs through the
//! same machinery as studies.

mod api_support;

use std::time::Duration;

use api_support::*;
use serde_json::{json, Value};
use shaftslam::sustained::{SustainedLimits, SustainedRequest};

/// The datum skip of sustained.md §6 over `spans` spans, with a seeded misalignment.
fn datum_skip(spans: f64) -> Value {
    json!({ "physical": {
        "skip": { "mass_kg": 20000, "inertia_kg_m2": 2.5e5, "top_plate_above_cg_m": 6.0, "bottom_plate_below_cg_m": 6.0 },
        "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3,
        "midspan_stiffness_n_per_m": 427000, "bunton_stiffness_n_per_m": 2.633e7,
        "axial_spring_stiffness_n_per_m": 4.9145e7, "axial_load_ratio": 0.3,
        "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0, "impact_position": 0.5,
        "clearance_a_m": 0.01, "clearance_b_m": 0.01 },
      "model": "rigid_skip",
      "spans": spans,
      "misalignment": { "rms_m": 0.002, "seed": 7 },
      "history": { "points": 50 } })
}

/// The library's own answer for `request`, serialised as the service serialises results.
fn library_bytes(request: &Value) -> Vec<u8> {
    let request: SustainedRequest = serde_json::from_value(request.clone()).unwrap();
    let run = request.normalise(&SustainedLimits::default()).unwrap();
    let result = shaftslam::sustained::simulate(&run, &|_| true).unwrap();
    serde_json::to_vec(&result).unwrap()
}

#[tokio::test]
async fn a_run_is_the_librarys_to_the_byte_and_cached_by_its_id() {
    let s = start(settings()).await;
    let request = datum_skip(6.0);
    let res = s.post_json("/v1/sustained-slamming", &request).send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert_eq!(res.headers()["x-cache"], "miss");
    let etag = res.headers()["etag"].to_str().unwrap().to_string();
    let body = res.bytes().await.unwrap();
    assert_eq!(body.as_ref(), library_bytes(&request).as_slice());
    let doc: Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(etag, format!("\"{}\"", doc["id"].as_str().unwrap()));
    let contacts = doc["contacts"]["guide"].as_array().unwrap().len();
    assert!(contacts >= 6, "six spans of the datum skip have several contacts: {contacts}");

    // Again: from the cache, the same bytes.
    let res = s.post_json("/v1/sustained-slamming", &request).send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert_eq!(res.headers()["x-cache"], "hit");
    let location = res.headers()["location"].to_str().unwrap().to_string();
    assert_eq!(location, format!("/v1/studies/{}", doc["id"].as_str().unwrap()));
    assert_eq!(res.bytes().await.unwrap(), body);
    // Where `Location` says, the same document.
    let res = s.client.get(s.url(&location)).send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert_eq!(res.bytes().await.unwrap(), body);
    // A query parameter of the wrong kind is named, not a bare "Bad Request".
    for (query, named) in [("async=maybe", "async"), ("foo=1", "foo")] {
        let res = s.post_json(&format!("/v1/sustained-slamming?{query}"), &request).send().await.unwrap();
        assert_eq!(res.status(), 400);
        let problem: Value = res.json().await.unwrap();
        assert!(problem["detail"].as_str().unwrap().contains(named), "{problem}");
    }
    assert_eq!(s.metric("shaftslam_studies_total{kind=\"sustained-slamming\",outcome=\"ok\"}").await, 1.0);

    // CSV: the contact table, a header and one line per contact.
    let res =
        s.post_json("/v1/sustained-slamming", &request).header("accept", "text/csv").send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert!(res.headers()["content-type"].to_str().unwrap().starts_with("text/csv"));
    let csv = res.text().await.unwrap();
    let lines: Vec<&str> = csv.lines().filter(|l| !l.starts_with('#')).collect();
    assert!(lines[0].starts_with("guide,plate,start_height_m"), "{}", lines[0]);
    assert_eq!(lines.len(), contacts + 1);
}

#[tokio::test]
async fn bad_input_names_each_field_and_its_range() {
    let s = start(settings()).await;
    let mut request = datum_skip(6.0);
    request["physical"]["clearance_a_m"] = json!(-0.01);
    request["physical"]["skip"]["mass_kg"] = json!(0);
    request["misalignment"] = json!({ "rms_m": 0.002 });
    let res = s.post_json("/v1/sustained-slamming", &request).send().await.unwrap();
    assert_eq!(res.status(), 422);
    assert_eq!(res.headers()["content-type"], "application/problem+json");
    let problem: Value = res.json().await.unwrap();
    let errors = problem["errors"].as_array().unwrap();
    for pointer in ["/physical/clearance_a_m", "/physical/skip/mass_kg", "/misalignment/seed"] {
        let e = errors.iter().find(|e| e["pointer"] == pointer);
        let e = e.unwrap_or_else(|| panic!("{pointer} not named: {problem}"));
        assert!(!e["allowed"].as_str().unwrap().is_empty(), "{e}");
    }

    // More spans than [sustained] max_spans: refused before any work, naming the field.
    let res = s.post_json("/v1/sustained-slamming", &datum_skip(5000.0)).send().await.unwrap();
    assert_eq!(res.status(), 422);
    let problem: Value = res.json().await.unwrap();
    assert_eq!(problem["errors"][0]["pointer"], "/spans", "{problem}");

    // A convergence check whose reference tolerance would be below the smallest allowed.
    let mut request = datum_skip(6.0);
    request["convergence_check"] = json!(true);
    request["solver"] = json!({ "tolerance": 1e-13 });
    let res = s.post_json("/v1/sustained-slamming", &request).send().await.unwrap();
    assert_eq!(res.status(), 422);
    let problem: Value = res.json().await.unwrap();
    assert_eq!(problem["errors"][0]["pointer"], "/convergence_check", "{problem}");
    // (Its title names no kind of request: the same problem answers cases, studies and runs.)
    assert_eq!(problem["title"], "Invalid input", "{problem}");

    // An unknown member, with its pointer.
    let mut request = datum_skip(6.0);
    request["physical"]["clearance_c_m"] = json!(0.01);
    let res = s.post_json("/v1/sustained-slamming", &request).send().await.unwrap();
    assert_eq!(res.status(), 422, "{}", res.text().await.unwrap());

    // A misspelt `async`: the members the route accepts are listed, `async` among them (the
    // body's parser takes `async` off before the request's own, which lists only its fields).
    let mut request = datum_skip(6.0);
    request["asynch"] = json!(true);
    let res = s.post_json("/v1/sustained-slamming", &request).send().await.unwrap();
    assert_eq!(res.status(), 422);
    let problem: Value = res.json().await.unwrap();
    assert_eq!(problem["errors"][0]["pointer"], "/asynch", "{problem}");
    for text in [&problem["errors"][0]["message"], &problem["detail"]] {
        let text = text.as_str().unwrap();
        assert!(text.contains("expected one of `physical`") && text.contains(", `async`"), "{text}");
    }
    // Unknown members deeper down are the request's alone.
    let mut request = datum_skip(6.0);
    request["physical"]["asynch"] = json!(true);
    let problem: Value =
        s.post_json("/v1/sustained-slamming", &request).send().await.unwrap().json().await.unwrap();
    assert!(!problem["detail"].as_str().unwrap().contains("`async`"), "{problem}");

    // A seed beyond 2⁶⁴ − 1 (JSON reads it as a floating-point number): the range is said.
    let mut request = datum_skip(6.0);
    request["misalignment"]["seed"] = serde_json::from_str::<Value>("18446744073709551616").unwrap();
    let problem: Value =
        s.post_json("/v1/sustained-slamming", &request).send().await.unwrap().json().await.unwrap();
    assert_eq!(problem["errors"][0]["pointer"], "/misalignment/seed", "{problem}");
    assert!(problem["detail"].as_str().unwrap().contains("0 ≤ n ≤ 18446744073709551615"), "{problem}");
}

/// A shaft whose guides close a plate's free play at the start is refused before any work, at
/// its field, as a job too (it had been accepted, and the job failed as `model-not-applicable`
/// once it ran).
#[tokio::test]
async fn a_misalignment_closing_the_free_play_at_the_start_is_refused_at_its_field() {
    let s = start(settings()).await;
    // The first seed whose shaft, at 50 mm RMS against 10 mm clearances, closes the free play
    // at the start (found with the library's own check, so the test does not hang on a guess).
    let with_seed = |seed: u64| {
        let mut request = datum_skip(6.0);
        request["misalignment"] = json!({ "rms_m": 0.05, "seed": seed });
        request
    };
    let refused = (0..100)
        .map(with_seed)
        .find(|request| {
            let request: SustainedRequest = serde_json::from_value(request.clone()).unwrap();
            let case = request.normalise(&SustainedLimits::default()).unwrap();
            shaftslam::sustained::run::check_start(&case).is_err()
        })
        .expect("a 50 mm RMS closes a 20 mm free play at the start for some seed below 100");
    for asynchronous in [false, true] {
        let mut request = refused.clone();
        request["async"] = json!(asynchronous);
        let res = s.post_json("/v1/sustained-slamming", &request).send().await.unwrap();
        assert_eq!(res.status(), 422, "async {asynchronous}");
        assert_eq!(res.headers()["content-type"], "application/problem+json");
        let problem: Value = res.json().await.unwrap();
        assert_eq!(problem["title"], "Invalid input", "{problem}");
        let error = &problem["errors"][0];
        assert_eq!(error["pointer"], "/misalignment/rms_m", "{problem}");
        assert_eq!(error["value"], json!(0.05), "{problem}");
        assert!(error["message"].as_str().unwrap().contains("inside guide"), "{problem}");
        assert!(error["allowed"].as_str().unwrap().contains("clear of both at the start"), "{problem}");
    }
    // No job was made.
    for state in ["queued", "running", "succeeded", "failed"] {
        assert_eq!(s.metric(&format!("shaftslam_jobs{{state=\"{state}\"}}")).await, 0.0, "{state}");
    }
}

#[tokio::test]
async fn a_checked_run_carries_its_check_and_counts_both_runs_work() {
    let s = start(settings()).await;
    let plain = datum_skip(3.0);
    let mut checked = plain.clone();
    checked["convergence_check"] = json!(true);
    let res = s.post_json("/v1/sustained-slamming", &checked).send().await.unwrap();
    assert_eq!(res.status(), 200);
    let body = res.bytes().await.unwrap();
    assert_eq!(body.as_ref(), library_bytes(&checked).as_slice());
    let result: Value = serde_json::from_slice(&body).unwrap();
    assert!(result["convergence_check"]["verdict"].as_str().unwrap().starts_with("Converged"), "{result}");
    // The check's run counts against the same bounds as the run: its expected work is the
    // run's times 2.2 (a tenth of the tolerance takes 10^(1/14) ≈ 1.18× the steps).
    let cost = |document: &Value| {
        let request: shaftslam::sustained::SustainedRequest =
            serde_json::from_value(document.clone()).unwrap();
        request.normalise(&SustainedLimits::default()).unwrap().cost().expected_force_solves
    };
    assert!((cost(&checked) / cost(&plain) - 2.2).abs() < 1e-12);
    s.stop().await.unwrap();
}

#[tokio::test]
async fn a_run_beyond_its_contact_bound_is_refused_naming_the_bound() {
    let mut settings = settings();
    settings.sustained.max_contacts = 3;
    let s = start(settings).await;
    let res = s.post_json("/v1/sustained-slamming", &datum_skip(6.0)).send().await.unwrap();
    assert_eq!(res.status(), 422);
    let problem: Value = res.json().await.unwrap();
    let detail = problem["detail"].as_str().unwrap();
    assert!(detail.contains("max_contacts") && detail.contains('3'), "{problem}");
    assert!(!detail.contains("NaN"), "{problem}");
}

#[tokio::test]
async fn a_long_run_is_a_job_whose_result_is_the_synchronous_one() {
    let s = start(settings()).await;
    let mut request = datum_skip(12.0);
    request["async"] = json!(true);
    let res = s.post_json("/v1/sustained-slamming", &request).send().await.unwrap();
    assert_eq!(res.status(), 202);
    let location = res.headers()["location"].to_str().unwrap().to_string();
    let accepted: Value = res.json().await.unwrap();
    assert_eq!(accepted["kind"], "sustained-slamming");

    let start = std::time::Instant::now();
    let done = loop {
        let st: Value = s.client.get(s.url(&location)).send().await.unwrap().json().await.unwrap();
        if st["state"] == "succeeded" {
            break st;
        }
        assert!(matches!(st["state"].as_str(), Some("queued" | "running")), "{st}");
        assert!(start.elapsed() < Duration::from_secs(60), "the job did not finish: {st}");
        tokio::time::sleep(Duration::from_millis(10)).await;
    };
    assert_eq!(done["progress"]["fraction"], 1.0, "{done}");
    let result_url = done["result_url"].as_str().unwrap();
    let body = s.client.get(s.url(result_url)).send().await.unwrap().bytes().await.unwrap();
    request.as_object_mut().unwrap().remove("async");
    assert_eq!(body.as_ref(), library_bytes(&request).as_slice());
    let csv = s.client.get(s.url(result_url)).header("accept", "text/csv").send().await.unwrap();
    assert_eq!(csv.status(), 200);
    assert!(csv.text().await.unwrap().contains("max_bunton_force_n"));

    // The same run synchronously is now a hit on the job's result.
    let res = s.post_json("/v1/sustained-slamming", &request).send().await.unwrap();
    assert_eq!(res.headers()["x-cache"], "hit");
    assert_eq!(res.bytes().await.unwrap(), body);
}

#[tokio::test]
async fn a_monte_carlo_study_is_the_librarys_and_bounded_like_a_study() {
    use shaftslam::studies::{Events, Progress, Units};
    let s = start(settings()).await;
    let mut run = datum_skip(4.0);
    run.as_object_mut().unwrap().remove("misalignment");
    run.as_object_mut().unwrap().remove("history");
    let request = json!({ "run": run, "seeds": 3, "rms_m": 0.002 });
    let res = s.post_json("/v1/studies/sustained-monte-carlo", &request).send().await.unwrap();
    assert_eq!(res.status(), 200);
    let body = res.bytes().await.unwrap();
    let library: shaftslam::sustained::MonteCarloRequest = serde_json::from_value(request.clone()).unwrap();
    let study = library.normalise(&SustainedLimits::default()).unwrap();
    let expected = study.run_all(&Events::new(&Progress::new())).unwrap();
    assert_eq!(body.as_ref(), serde_json::to_vec(&expected).unwrap().as_slice());

    // As a job: the same bytes; CSV one line per seed.
    let mut job = request.clone();
    job["async"] = json!(true);
    job["seeds"] = json!([5, 6]);
    let res = s.post_json("/v1/studies/sustained-monte-carlo", &job).send().await.unwrap();
    assert_eq!(res.status(), 202);
    let location = res.headers()["location"].to_str().unwrap().to_string();
    let start = std::time::Instant::now();
    let done = loop {
        let st: Value = s.client.get(s.url(&location)).send().await.unwrap().json().await.unwrap();
        if st["state"] == "succeeded" {
            break st;
        }
        assert!(start.elapsed() < Duration::from_secs(60), "the job did not finish: {st}");
        tokio::time::sleep(Duration::from_millis(10)).await;
    };
    assert_eq!(done["kind"], "sustained-monte-carlo");
    let url = s.url(done["result_url"].as_str().unwrap());
    let csv = s.client.get(&url).header("accept", "text/csv").send().await.unwrap().text().await.unwrap();
    let lines: Vec<&str> = csv.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(lines.len(), 3, "{csv}");
    assert!(lines[1].starts_with("5,") && lines[2].starts_with("6,"), "{csv}");

    // The Monte Carlo, 1000 seeds of 100 spans, is within the default bounds: a job
    // (202), cancelled here by DELETE.
    let mut thousand = request.clone();
    thousand["seeds"] = json!(1000);
    thousand["run"]["spans"] = json!(100);
    let res = s.post_json("/v1/studies/sustained-monte-carlo", &thousand).send().await.unwrap();
    assert_eq!(res.status(), 202, "{}", res.text().await.unwrap());
    let location = res.headers()["location"].to_str().unwrap().to_string();
    assert_eq!(s.client.delete(s.url(&location)).send().await.unwrap().status(), 200);

    // `async` belongs to the route's body, not to the study's run (which is never a job of its
    // own): there it is an unknown field, named at its pointer.
    let mut nested = request.clone();
    nested["run"]["async"] = json!(true);
    let res = s.post_json("/v1/studies/sustained-monte-carlo", &nested).send().await.unwrap();
    assert_eq!(res.status(), 422);
    let problem: Value = res.json().await.unwrap();
    assert_eq!(problem["errors"][0]["pointer"], "/run/async", "{problem}");

    // More work than studies.max_events: refused before any work, pointer "".
    let mut huge = request.clone();
    huge["seeds"] = json!(100_000);
    huge["run"]["spans"] = json!(1000);
    let res = s.post_json("/v1/studies/sustained-monte-carlo", &huge).send().await.unwrap();
    assert_eq!(res.status(), 422);
    let problem: Value = res.json().await.unwrap();
    assert_eq!(problem["errors"][0]["pointer"], "", "{problem}");
}

#[tokio::test]
async fn runs_and_monte_carlo_studies_have_printable_reports() {
    let s = start(settings()).await;
    let request = datum_skip(6.0);
    let doc: Value =
        s.post_json("/v1/sustained-slamming", &request).send().await.unwrap().json().await.unwrap();
    let id = doc["id"].as_str().unwrap();

    // By id like any study result: JSON, CSV and the report.
    let again = s.client.get(s.url(&format!("/v1/studies/{id}"))).send().await.unwrap();
    assert_eq!(again.status(), 200);
    let csv = s.client.get(s.url(&format!("/v1/studies/{id}/csv"))).send().await.unwrap();
    assert_eq!(csv.status(), 200);
    assert!(csv.text().await.unwrap().starts_with("guide,plate,"));
    let res = s.client.get(s.url(&format!("/v1/studies/{id}/report"))).send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert!(res.headers()["content-type"].to_str().unwrap().starts_with("text/html"));
    let html = res.text().await.unwrap();
    assert!(html.contains("Sustained slamming report") && html.contains(id), "title and id");
    for what in [
        "paths against height",
        "Plates across the free play",
        "Envelope per bunton level",
        "Return map",
        "Criterion",
    ] {
        assert!(html.contains(what), "{what}");
    }
    assert_eq!(html.matches("<svg").count(), 6, "paths, the free play, buntons, spans, return map, energy");
    assert!(html.contains("<circle"), "contacts and the return map are drawn as dots");
    assert!(!html.contains("http://") && !html.contains("https://"), "self-contained");
    let contacts = doc["contacts"]["guide"].as_array().unwrap().len();
    assert!(html.contains(&format!("<td>{contacts}</td>")), "the number of contacts is printed");

    // A Monte Carlo job's report.
    let mut run = datum_skip(3.0);
    run.as_object_mut().unwrap().remove("misalignment");
    let study = json!({ "run": run, "seeds": 4, "rms_m": 0.002, "async": true });
    let res = s.post_json("/v1/studies/sustained-monte-carlo", &study).send().await.unwrap();
    assert_eq!(res.status(), 202);
    let location = res.headers()["location"].to_str().unwrap().to_string();
    let start = std::time::Instant::now();
    loop {
        let st: Value = s.client.get(s.url(&location)).send().await.unwrap().json().await.unwrap();
        if st["state"] == "succeeded" {
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(60), "{st}");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let res = s.client.get(s.url(&format!("{location}/report"))).send().await.unwrap();
    assert_eq!(res.status(), 200);
    let html = res.text().await.unwrap();
    assert!(html.contains("Monte Carlo report") && html.contains("Quantiles"), "{}", &html[..200]);
    assert_eq!(html.matches("<svg").count(), 2);
    // What was computed: the RMS, the seeds and the shaft, in the result and its report.
    let result: Value =
        s.client.get(s.url(&format!("{location}/result"))).send().await.unwrap().json().await.unwrap();
    assert_eq!(result["rms_m"], 0.002);
    assert_eq!(result["model"], "rigid_skip");
    assert_eq!(result["inputs"]["spans"], 3.0);
    assert_eq!(result["inputs"]["misalignment"], json!({ "kind": "generated", "rms_m": 0.002, "seed": 0 }));
    for what in ["Misalignment RMS", "0 to 3 (4 seeds)", "Skip mass m", "Free play to guides A, B", "2 mm"] {
        assert!(html.contains(what), "{what}");
    }
}

/// The result cache holds simulations, studies and runs under one key space; each resource
/// answers only for its own documents. A run has a `summary` and an `accuracy` like a single
/// event, and schemathesis once found `GET /v1/simulations/{run id}/report` answering 500
/// (the run's document parsed as a simulation's): every such cross lookup is a 404 problem.
#[tokio::test]
async fn a_runs_id_is_unknown_to_the_simulation_resource_and_a_cases_to_the_study_resource() {
    let s = start(settings()).await;
    let run: Value =
        s.post_json("/v1/sustained-slamming", &datum_skip(3.0)).send().await.unwrap().json().await.unwrap();
    let run_id = run["id"].as_str().unwrap();
    let event: Value =
        s.post_json("/v1/simulations", &case(0.0, 20)).send().await.unwrap().json().await.unwrap();
    let event_id = event["id"].as_str().unwrap();

    for path in [
        format!("/v1/simulations/{run_id}"),
        format!("/v1/simulations/{run_id}/csv"),
        format!("/v1/simulations/{run_id}/report"),
        format!("/v1/studies/{event_id}"),
        format!("/v1/studies/{event_id}/csv"),
        format!("/v1/studies/{event_id}/report"),
    ] {
        let res = s.client.get(s.url(&path)).send().await.unwrap();
        assert_eq!(res.status(), 404, "{path}");
        assert_eq!(res.headers()["content-type"], "application/problem+json", "{path}");
    }
    // And each under its own resource.
    for path in [format!("/v1/studies/{run_id}/report"), format!("/v1/simulations/{event_id}/report")] {
        assert_eq!(s.client.get(s.url(&path)).send().await.unwrap().status(), 200, "{path}");
    }
}
