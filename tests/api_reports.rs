//! Reports and the CSV operations, against the real server on 127.0.0.1:0: the report of a
//! computed case (ids, engine version, inputs with units, plots, nothing external), 404 and
//! 409 problems, the report of a study job, and the OpenAPI document listing them.

mod api_support;

use std::time::Duration;

use api_support::*;
use serde_json::{json, Value};

async fn problem(res: reqwest::Response, status: u16) -> Value {
    assert_eq!(res.status().as_u16(), status);
    assert_eq!(res.headers()["content-type"], "application/problem+json", "status {status}");
    let p: Value = res.json().await.unwrap();
    assert_eq!(p["status"], status);
    assert!(p["detail"].is_string(), "{p}");
    p
}

/// What the HTML references outside itself: any address, any `src`/`href` attribute whose
/// value is not a `data:` URI, a CSS `url(`/`@import`, a script.
///
/// A `data:` URI is the document's own bytes, so it fetches nothing and stays the same when
/// the report is saved or mailed: the report's `<link rel="icon" href="data:,">` (an empty
/// icon) is allowed by it, and it keeps the browser from asking the server for /favicon.ico.
/// Every other value — `http:`, `https:`, `//host`, a relative or absolute path — is external.
fn external_references(html: &str) -> Vec<String> {
    let mut found: Vec<String> = ["http://", "https://", "url(", "@import", "<script"]
        .into_iter()
        .filter(|needle| html.contains(needle))
        .map(String::from)
        .collect();
    for attribute in [" src=", " href="] {
        for (at, _) in html.match_indices(attribute) {
            let value = &html[at + attribute.len()..];
            let value = value.strip_prefix(['"', '\'']).unwrap_or(value);
            if !value.starts_with("data:") {
                found.push(html[at..(at + attribute.len() + 40).min(html.len())].to_string());
            }
        }
    }
    found
}

#[test]
fn only_data_uris_pass_as_self_contained() {
    let page = |head: &str| format!("<html><head>{head}</head><body><svg></svg></body></html>");
    assert!(external_references(&page(r#"<link rel="icon" href="data:,">"#)).is_empty());
    for external in [
        r#"<link rel="icon" href="/favicon.ico">"#,
        r#"<link rel="icon" href="favicon.ico">"#,
        r#"<link rel="stylesheet" href="//example.org/a.css">"#,
        r#"<link rel="stylesheet" href="https://example.org/a.css">"#,
        r#"<img src='logo.png'>"#,
        r#"<img src=logo.png>"#,
        "<style>@import 'a.css';</style>",
        "<style>body { background: url(a.png) }</style>",
    ] {
        assert!(!external_references(&page(external)).is_empty(), "{external}");
    }
}

async fn report_of(s: &TestServer, path: &str) -> (reqwest::header::HeaderMap, String) {
    let res = s.client.get(s.url(path)).send().await.unwrap();
    assert_eq!(res.status(), 200, "{path}");
    let headers = res.headers().clone();
    assert_eq!(headers["content-type"], "text/html; charset=utf-8");
    (headers, res.text().await.unwrap())
}

#[tokio::test]
async fn report_of_a_physical_case_is_self_contained_with_inputs_and_plots() {
    let s = start(settings()).await;
    let res = s.post_json("/v1/simulations", &physical_case(100)).send().await.unwrap();
    assert_eq!(res.status(), 200);
    let doc: Value = res.json().await.unwrap();
    let id = doc["id"].as_str().unwrap().to_string();
    // The result echoes the case as given (the report's inputs).
    assert_eq!(doc["inputs"]["physical"]["span_m"], physical_case(100)["physical"]["span_m"]);

    let (headers, html) = report_of(&s, &format!("/v1/simulations/{id}/report")).await;
    assert_eq!(headers["etag"].to_str().unwrap(), format!("W/\"{id}.html\""));
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(html.contains(&id), "the id is printed");
    let engine_version = doc["engine_version"].as_str().unwrap();
    assert!(html.contains(engine_version), "the engine version is printed");
    for (member, unit) in [("span_m", "m"), ("youngs_modulus_pa", "Pa"), ("bunton_stiffness_n_per_m", "N/m")]
    {
        assert!(
            html.contains(&format!("<td>{member}</td>")) && html.contains(&format!("<td>{unit}</td>")),
            "input {member} with unit {unit}"
        );
    }
    assert!(html.contains("@page { size: A4"), "laid out for A4");
    // Five quantities against position and time.
    assert_eq!(html.matches("<svg").count(), 10, "ten plots");
    assert!(html.contains("Max bunton force") && html.contains("Estimated relative error"));
    let external = external_references(&html);
    assert!(external.is_empty(), "the report references {external:?}");

    // The weak ETag revalidates.
    let res = s
        .client
        .get(s.url(&format!("/v1/simulations/{id}/report")))
        .header("if-none-match", format!("W/\"{id}.html\""))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 304);
    s.stop().await.unwrap();
}

#[tokio::test]
async fn report_of_a_dimensionless_summary_only_case_says_there_are_no_histories() {
    let s = start(settings()).await;
    let res = s.post_json("/v1/simulations", &case(0.3, 0)).send().await.unwrap();
    let doc: Value = res.json().await.unwrap();
    let id = doc["id"].as_str().unwrap();
    let (_, html) = report_of(&s, &format!("/v1/simulations/{id}/report")).await;
    assert_eq!(html.matches("<svg").count(), 0);
    assert!(html.contains("No histories"), "{html}");
    assert!(html.contains("dimensionless parameters"));
    s.stop().await.unwrap();
}

#[tokio::test]
async fn unknown_results_are_404_problems_saying_how_to_recompute() {
    let s = start(settings()).await;
    let unknown = "0".repeat(64);
    for path in [
        format!("/v1/simulations/{unknown}/report"),
        format!("/v1/simulations/{unknown}/csv"),
        format!("/v1/studies/{unknown}"),
        format!("/v1/studies/{unknown}/csv"),
        format!("/v1/studies/{unknown}/report"),
    ] {
        let p = problem(s.client.get(s.url(&path)).send().await.unwrap(), 404).await;
        assert!(p["detail"].as_str().unwrap().contains("POST"), "{path}: {p}");
    }
    let p = problem(s.client.get(s.url("/v1/jobs/not-a-job/report")).send().await.unwrap(), 404).await;
    assert_eq!(p["status"], 404);
    // A study's id is not a simulation's (and the other way round).
    let res = s.post_json("/v1/simulations", &case(0.5, 0)).send().await.unwrap();
    let id = res.json::<Value>().await.unwrap()["id"].as_str().unwrap().to_string();
    problem(s.client.get(s.url(&format!("/v1/studies/{id}/report"))).send().await.unwrap(), 404).await;
    s.stop().await.unwrap();
}

#[tokio::test]
async fn csv_operations_answer_csv_and_accept_still_negotiates() {
    let s = start(settings()).await;
    let res = s.post_json("/v1/simulations", &case(0.5, 20)).send().await.unwrap();
    let id = res.json::<Value>().await.unwrap()["id"].as_str().unwrap().to_string();
    let res = s.client.get(s.url(&format!("/v1/simulations/{id}/csv"))).send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert!(res.headers()["content-type"].to_str().unwrap().starts_with("text/csv"));
    assert_eq!(res.headers()["etag"].to_str().unwrap(), format!("\"{id}.csv\""));
    let csv = res.text().await.unwrap();
    let negotiated = s
        .client
        .get(s.url(&format!("/v1/simulations/{id}")))
        .header("accept", "text/csv")
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert_eq!(csv, negotiated, "the CSV operation and Accept: text/csv give the same CSV");
    assert_eq!(csv.lines().filter(|l| !l.starts_with('#')).count(), 21);

    // A synchronous study: JSON, CSV and report by its id.
    let req = json!({"base": {"dimensionless": {"r": 61.663, "k_bar": 4.812, "v_bar": 0.3187, "y_dot0": 3.41}},
                     "p_values": [0.0, 0.5], "xi0": {"start": 0.0, "stop": 0.9, "step": 0.1}});
    let res = s.post_json("/v1/studies/impact-sweep", &req).send().await.unwrap();
    assert_eq!(res.status(), 200);
    let sweep: Value = res.json().await.unwrap();
    let study = sweep["id"].as_str().unwrap();
    let got: Value =
        s.client.get(s.url(&format!("/v1/studies/{study}"))).send().await.unwrap().json().await.unwrap();
    assert_eq!(got, sweep);
    let res = s.client.get(s.url(&format!("/v1/studies/{study}/csv"))).send().await.unwrap();
    assert!(res.headers()["content-type"].to_str().unwrap().starts_with("text/csv"));
    assert_eq!(res.text().await.unwrap().lines().filter(|l| !l.starts_with('#')).count(), 21);
    let (_, html) = report_of(&s, &format!("/v1/studies/{study}/report")).await;
    assert_eq!(html.matches("<svg").count(), 6, "six families of curves");
    assert!(html.contains("p = 0.5"));
    assert!(external_references(&html).is_empty());
    s.stop().await.unwrap();
}

#[tokio::test]
async fn report_of_a_study_job_once_it_has_finished() {
    let s = start(settings()).await;
    let req = json!({"base": {"physical": {
        "effective_mass_kg": 6950.0, "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3,
        "midspan_stiffness_n_per_m": 427e3, "bunton_stiffness_n_per_m": 26_330e3,
        "axial_spring_stiffness_n_per_m": 49_145e3, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0}},
        "p_values": [0.0, 0.3, 0.6], "targets": ["bunton_force", "rebound_velocity"], "async": true});
    let res = s.post_json("/v1/studies/worst-case", &req).send().await.unwrap();
    assert_eq!(res.status(), 202);
    let location = res.headers()["location"].to_str().unwrap().to_string();
    let report = format!("{location}/report");
    let start = std::time::Instant::now();
    loop {
        let res = s.client.get(s.url(&report)).send().await.unwrap();
        if res.status() == 200 {
            let html = res.text().await.unwrap();
            assert!(html.contains("Worst-case report"));
            let status: Value = s.client.get(s.url(&location)).send().await.unwrap().json().await.unwrap();
            assert_eq!(status["state"], "succeeded");
            assert!(html.contains(status["study_id"].as_str().unwrap()), "the study id is printed");
            // Two targets, each value and position against p.
            assert_eq!(html.matches("<svg").count(), 4);
            assert!(html.contains("bunton force") && html.contains("kN"));
            assert!(external_references(&html).is_empty());
            let csv = s.client.get(s.url(&format!("{location}/result/csv"))).send().await.unwrap();
            assert!(csv.headers()["content-type"].to_str().unwrap().starts_with("text/csv"));
            break;
        }
        // Until then: 409, saying to poll.
        let p = problem(res, 409).await;
        assert!(p["detail"].as_str().unwrap().contains("poll"), "{p}");
        assert!(start.elapsed() < Duration::from_secs(60), "the job did not finish");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    s.stop().await.unwrap();
}

#[tokio::test]
async fn openapi_lists_the_report_and_csv_operations_with_one_media_type_each() {
    let s = start(settings()).await;
    let doc: Value = s.client.get(s.url("/openapi.json")).send().await.unwrap().json().await.unwrap();
    for (path, media) in [
        ("/v1/simulations/{id}/report", "text/html"),
        ("/v1/jobs/{id}/report", "text/html"),
        ("/v1/studies/{id}/report", "text/html"),
        ("/v1/simulations/{id}/csv", "text/csv"),
        ("/v1/jobs/{id}/result/csv", "text/csv"),
        ("/v1/studies/{id}/csv", "text/csv"),
        ("/v1/simulations/{id}", "application/json"),
        ("/v1/jobs/{id}/result", "application/json"),
        ("/v1/studies/{id}", "application/json"),
    ] {
        let content = doc["paths"][path]["get"]["responses"]["200"]["content"]
            .as_object()
            .unwrap_or_else(|| panic!("{path}"));
        assert_eq!(content.keys().collect::<Vec<_>>(), vec![media], "{path}");
    }
    // That every other operation's 200 has one media type too: api_openapi,
    // `every_answer_documents_one_media_type`.
    s.stop().await.unwrap();
}
