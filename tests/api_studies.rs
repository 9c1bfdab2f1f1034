//! The synchronous study endpoints against the real server on 127.0.0.1:0.

mod api_support;

use api_support::*;
use serde_json::{json, Value};

fn datum_base() -> Value {
    json!({"physical": {
        "effective_mass_kg": 6950.0, "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3,
        "midspan_stiffness_n_per_m": 427e3, "bunton_stiffness_n_per_m": 26_330e3,
        "axial_spring_stiffness_n_per_m": 49_145e3, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0
    }})
}

#[tokio::test]
async fn datum_impact_sweep_json_csv_and_cache() {
    let s = start(settings()).await;
    let req = json!({"base": datum_base(), "amplification": true});
    let res = s.post_json("/v1/studies/impact-sweep", &req).send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert_eq!(res.headers()["content-type"], "application/json");
    assert_eq!(res.headers()["x-cache"], "miss");
    let etag = res.headers()["etag"].to_str().unwrap().to_string();
    let body: Value = res.json().await.unwrap();
    let id = body["id"].as_str().unwrap();
    assert_eq!(etag, format!("\"{id}\""));
    assert_eq!(body["events"], 80);
    assert_eq!(body["p"].as_array().unwrap().len(), 80);
    assert_eq!(body["summary"]["rebound_velocity"].as_array().unwrap().len(), 80);
    assert_eq!(body["summary_si"]["contact_time_s"].as_array().unwrap().len(), 80);
    assert!(body["amplification"].is_object());

    // The same study again: from the cache, same bytes.
    let res = s.post_json("/v1/studies/impact-sweep", &req).send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert_eq!(res.headers()["x-cache"], "hit");
    let again: Value = res.json().await.unwrap();
    assert_eq!(again, body);

    // A validator the client holds: 304.
    let res =
        s.post_json("/v1/studies/impact-sweep", &req).header("if-none-match", &etag).send().await.unwrap();
    assert_eq!(res.status(), 304);

    // CSV: a header and one row per event.
    let res =
        s.post_json("/v1/studies/impact-sweep", &req).header("accept", "text/csv").send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert!(res.headers()["content-type"].to_str().unwrap().starts_with("text/csv"));
    assert_eq!(res.headers()["etag"], format!("\"{id}.csv\"").as_str());
    let csv = res.text().await.unwrap();
    let lines: Vec<&str> = csv.lines().filter(|l| !l.is_empty() && !l.starts_with('#')).collect();
    assert!(lines[0].contains("xi0") && lines[0].contains("rebound_velocity"), "{}", lines[0]);
    assert_eq!(lines.len(), 81, "{csv}");
    s.stop().await.unwrap();
}

#[tokio::test]
async fn worst_case_and_parametric_answer_at_once_when_small() {
    let s = start(settings()).await;
    let req = json!({"base": datum_base(), "p_values": [0.0, 0.6], "targets": ["bunton_force"]});
    let res = s.post_json("/v1/studies/worst-case", &req).send().await.unwrap();
    assert_eq!(res.status(), 200);
    let body: Value = res.json().await.unwrap();
    assert_eq!(body["xi0"].as_array().unwrap().len(), 2);
    let xi0 = body["xi0"][0].as_f64().unwrap();
    assert!((0.0..1.0).contains(&xi0));
    // A higher axial load gives a higher worst bunton force (thesis table 4.1).
    assert!(body["value"][1].as_f64().unwrap() > body["value"][0].as_f64().unwrap());

    let req = json!({"base": datum_base(), "parameter": "effective_mass_kg",
                     "values": {"values": [4000.0, 8000.0]}, "p_values": [0.3],
                     "targets": ["bunton_force"], "search": {"scan_points": 20, "refine": 1}});
    let res = s.post_json("/v1/studies/parametric", &req).send().await.unwrap();
    assert_eq!(res.status(), 200, "{:?}", res.text().await);
    let res = s.post_json("/v1/studies/parametric", &req).send().await.unwrap();
    assert_eq!(res.headers()["x-cache"], "hit");
    let body: Value = res.json().await.unwrap();
    let v = body["value"].as_array().unwrap();
    assert_eq!(v.len(), 2);
    // A heavier skip hits harder.
    assert!(v[1].as_f64().unwrap() > v[0].as_f64().unwrap());
    let res = s.post_json("/v1/studies/parametric", &req).header("accept", "text/csv").send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert!(res.text().await.unwrap().lines().count() >= 3);
    s.stop().await.unwrap();
}

#[tokio::test]
async fn invalid_studies_name_the_field() {
    let s = start(settings()).await;
    // Out of range: pointer into the base and into the family.
    let mut base = datum_base();
    base["physical"]["span_m"] = json!(-6.1);
    let res = s
        .post_json("/v1/studies/impact-sweep", &json!({"base": base, "p_values": [0.0, 1.5]}))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 422);
    assert_eq!(res.headers()["content-type"], "application/problem+json");
    let p: Value = res.json().await.unwrap();
    let pointers: Vec<&str> =
        p["errors"].as_array().unwrap().iter().map(|e| e["pointer"].as_str().unwrap()).collect();
    assert!(pointers.contains(&"/base/physical/span_m"), "{pointers:?}");
    assert!(pointers.contains(&"/p_values/1"), "{pointers:?}");

    // A typo: unknown field, named by its pointer.
    let res = s
        .post_json("/v1/studies/worst-case", &json!({"base": datum_base(), "targetz": ["bunton_force"]}))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 422);
    let p: Value = res.json().await.unwrap();
    assert!(p["detail"].as_str().unwrap().contains("targetz"), "{p}");

    // Wrong type of the service-level flag.
    let res = s
        .post_json("/v1/studies/impact-sweep", &json!({"base": datum_base(), "async": "yes"}))
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 422);
    let p: Value = res.json().await.unwrap();
    assert_eq!(p["errors"][0]["pointer"], "/async");

    // A parametric study needs a physical base.
    let res = s
        .post_json(
            "/v1/studies/parametric",
            &json!({"base": {"dimensionless": {"r": 61.663, "k_bar": 4.812, "v_bar": 0.3187, "y_dot0": 3.41}},
                    "parameter": "span_m", "values": {"values": [5.0]}}),
        )
        .send()
        .await
        .unwrap();
    assert_eq!(res.status(), 422);
    s.stop().await.unwrap();
}

#[tokio::test]
async fn a_study_over_the_event_limit_is_refused() {
    let mut settings = settings();
    settings.studies.max_events = 1000;
    settings.studies.max_sync_events = 1000;
    let s = start(settings).await;
    // 4 p × 1000 positions = 4000 events > 1000.
    let req = json!({"base": datum_base(), "xi0": {"start": 0.0, "stop": 0.999, "step": 0.001}});
    let res = s.post_json("/v1/studies/impact-sweep", &req).send().await.unwrap();
    assert_eq!(res.status(), 422);
    let p: Value = res.json().await.unwrap();
    let e = &p["errors"][0];
    assert_eq!(e["pointer"], "");
    assert!(e["allowed"].as_str().unwrap().contains("1000"), "{p}");
    // The limits are in the served document.
    let doc = s.client.get(s.url("/openapi.json")).send().await.unwrap().text().await.unwrap();
    assert!(doc.contains("at most 1000 events"), "limits not described");
    s.stop().await.unwrap();
}

#[tokio::test]
async fn concurrent_synchronous_studies_are_bounded_and_single_cases_still_answer() {
    let mut settings = settings();
    settings.studies.max_concurrent = 1;
    settings.studies.threads = 1;
    let s = start(settings).await;
    // A study of several thousand events occupies the only slot for a while: long enough
    // (~0.1 s at ~20 µs per event) that a faster engine cannot finish it inside the 10 ms
    // below, as the 500-event study did once engine 0.6.0 was faster (a CI run failed so).
    let big = json!({"base": datum_base(), "xi0": {"start": 0.0, "stop": 0.99, "step": 0.002},
                     "p_values": [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8], "compare_with": {}});
    let url = s.url("/v1/studies/impact-sweep");
    let client = s.client.clone();
    let first = tokio::spawn({
        let big = big.clone();
        async move {
            client
                .post(url)
                .header("content-type", "application/json")
                .body(big.to_string())
                .send()
                .await
                .unwrap()
        }
    });
    // While it runs (single flight makes an identical request wait, so send a different one).
    // Until the big study is under way (it holds the slot from just after it joins the flight).
    let state = s.state.clone();
    eventually("the big study in flight", || {
        let n = state.results.in_flight();
        async move { n > 0 }
    })
    .await;
    tokio::time::sleep(std::time::Duration::from_millis(10)).await;
    let mut saw_busy = false;
    for i in 0..500 {
        // One event, a different one each time (a cached answer would not need the pool).
        let other =
            json!({"base": datum_base(), "xi0": {"values": [0.5]}, "p_values": [0.1 + 1e-4 * i as f64]});
        if first.is_finished() {
            break;
        }
        let res = s.post_json("/v1/studies/impact-sweep", &other).send().await.unwrap();
        if res.status() == 503 {
            assert!(res.headers().contains_key("retry-after"));
            saw_busy = true;
            // A single case is not held up by the study.
            let res = s.post_json("/v1/simulations", &case(0.31, 0)).send().await.unwrap();
            assert_eq!(res.status(), 200);
            break;
        }
        tokio::time::sleep(std::time::Duration::from_millis(2)).await;
    }
    assert_eq!(first.await.unwrap().status(), 200);
    assert!(saw_busy, "the second study was never refused while the first ran");
    s.stop().await.unwrap();
}

/// The summary-only single case of the datum base at `(p, ξ0)`.
fn single_case_of_datum(p: f64, xi0: f64) -> Value {
    let mut physical = datum_base()["physical"].clone();
    physical["axial_load_ratio"] = json!(p);
    physical["impact_position"] = json!(xi0);
    json!({"physical": physical, "history": {"points": 0}})
}

#[tokio::test]
async fn study_events_reuse_cached_single_cases_and_do_not_fill_the_case_cache() {
    let s = start(settings()).await;
    // A single case first: it is one event of the sweep below.
    let res = s.post_json("/v1/simulations", &single_case_of_datum(0.3, 0.25)).send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert_eq!(res.headers()["x-cache"], "miss");
    let single: Value = res.json().await.unwrap();

    let sweep = json!({"base": datum_base(), "p_values": [0.3], "xi0": {"values": [0.25, 0.5, 0.75]}});
    let res = s.post_json("/v1/studies/impact-sweep", &sweep).send().await.unwrap();
    assert_eq!(res.status(), 200);
    let study: Value = res.json().await.unwrap();
    assert_eq!(s.metric("shaftslam_study_events_total{source=\"cache\"}").await, 1.0);
    assert_eq!(s.metric("shaftslam_study_events_total{source=\"computed\"}").await, 2.0);
    assert_eq!(s.metric("shaftslam_studies_total{kind=\"impact-sweep\",outcome=\"ok\"}").await, 1.0);
    // The row of that event is the single case's summary, number for number.
    for (column, value) in single["summary"].as_object().unwrap() {
        if column != "locations" {
            assert_eq!(study["summary"][column][0], *value, "{column}");
        }
    }
    assert_eq!(study["events"], 3, "events counts the study's events, cached or not");

    // The same study on a server that had no single case: the same document.
    let fresh = start(settings()).await;
    let res = fresh.post_json("/v1/studies/impact-sweep", &sweep).send().await.unwrap();
    assert_eq!(res.json::<Value>().await.unwrap(), study);
    assert_eq!(fresh.metric("shaftslam_study_events_total{source=\"cache\"}").await, 0.0);
    assert_eq!(fresh.metric("shaftslam_study_events_total{source=\"computed\"}").await, 3.0);
    // Studies only read the case cache: a single case of one of its other events is computed.
    let res = fresh.post_json("/v1/simulations", &single_case_of_datum(0.3, 0.5)).send().await.unwrap();
    assert_eq!(res.headers()["x-cache"], "miss");
    // A worst-case search looks its events up too: its scan at p = 0.3 over 0, 0.25, 0.5,
    // 0.75 meets the single case at 0.5.
    let worst = json!({"base": datum_base(), "p_values": [0.3], "targets": ["bunton_force"],
                       "search": {"scan_points": 4, "refine": 1}});
    let res = fresh.post_json("/v1/studies/worst-case", &worst).send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert_eq!(fresh.metric("shaftslam_study_events_total{source=\"cache\"}").await, 1.0);
    assert_eq!(fresh.metric("shaftslam_studies_total{kind=\"worst-case\",outcome=\"ok\"}").await, 1.0);
    // The comparison guide's events are never looked up, the study's own guide's are: one
    // more hit (ξ0 = 0.5) of 2 + 2 events.
    let compared = json!({"base": datum_base(), "p_values": [0.3], "xi0": {"values": [0.25, 0.5]},
                          "compare_with": {}});
    let res = fresh.post_json("/v1/studies/impact-sweep", &compared).send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert_eq!(fresh.metric("shaftslam_study_events_total{source=\"cache\"}").await, 2.0);
    assert_eq!(fresh.metric("shaftslam_studies_total{kind=\"impact-sweep\",outcome=\"ok\"}").await, 2.0);
    fresh.stop().await.unwrap();
    s.stop().await.unwrap();
}
