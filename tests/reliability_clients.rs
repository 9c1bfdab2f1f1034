//! Slow and broken clients against the real server, over raw TCP where a well-behaved HTTP
//! client cannot misbehave enough: slow request heads and slow bodies are cut off by the
//! header read timeout and the request timeout; a client that disconnects mid-simulation
//! leaves no simulation running (it ends by itself, bounded by the step budget, and its
//! result is cached); oversized, truncated and deeply nested JSON get problems, no crash.

mod api_support;

use std::time::{Duration, Instant};

use api_support::*;
use serde_json::{json, Value};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

fn addr(s: &TestServer) -> String {
    s.base.trim_start_matches("http://").to_string()
}

/// Reads until the server closes the connection (or `limit` passes); returns what was read
/// and when the connection ended (None: still open at `limit`).
async fn read_until_closed(
    mut stream: tokio::net::tcp::OwnedReadHalf,
    limit: Duration,
) -> (Vec<u8>, Option<Instant>) {
    let mut out = Vec::new();
    let mut buf = [0u8; 4096];
    let deadline = tokio::time::Instant::now() + limit;
    loop {
        match tokio::time::timeout_at(deadline, stream.read(&mut buf)).await {
            Ok(Ok(0)) | Ok(Err(_)) => return (out, Some(Instant::now())),
            Ok(Ok(n)) => out.extend_from_slice(&buf[..n]),
            Err(_) => return (out, None),
        }
    }
}

fn quick_settings() -> shaftslam::service::Settings {
    let mut s = settings();
    s.server.header_read_timeout_ms = 1000;
    s.server.request_timeout_ms = 1500;
    s
}

#[tokio::test]
async fn a_client_trickling_its_request_head_is_cut_off() {
    let s = start(quick_settings()).await;
    let stream = TcpStream::connect(addr(&s)).await.unwrap();
    let (read, mut write) = stream.into_split();
    let start = Instant::now();
    let reader = tokio::spawn(read_until_closed(read, Duration::from_secs(15)));
    write.write_all(b"POST /v1/simulations HTTP/1.1\r\nhost: x\r\n").await.unwrap();
    // One header byte every 100 ms, for at most 10 s: never a complete head.
    for b in b"x-slow: ".iter().chain([b'a'; 92].iter()).take(100) {
        if reader.is_finished() || write.write_all(&[*b]).await.is_err() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let (_bytes, closed) = reader.await.unwrap();
    let closed = closed.expect("the server closed the connection");
    let after = closed - start;
    println!("slow head: connection closed after {:.2} s", after.as_secs_f64());
    assert!(after >= Duration::from_millis(900), "not before the timeout: {after:?}");
    assert!(after < Duration::from_secs(6), "cut off near the 1 s header timeout: {after:?}");
    // And the server still serves.
    assert_eq!(s.client.get(s.url("/healthz")).send().await.unwrap().status(), 200);
    s.stop().await.unwrap();
}

#[tokio::test]
async fn an_idle_connection_that_never_sends_a_request_is_closed() {
    let s = start(quick_settings()).await;
    let stream = TcpStream::connect(addr(&s)).await.unwrap();
    let (read, _write) = stream.into_split();
    let start = Instant::now();
    let (_bytes, closed) = read_until_closed(read, Duration::from_secs(15)).await;
    let after = closed.expect("closed") - start;
    println!("silent connection closed after {:.2} s", after.as_secs_f64());
    assert!(after < Duration::from_secs(6), "{after:?}");
    s.stop().await.unwrap();
}

#[tokio::test]
async fn a_client_trickling_its_body_gets_503_at_the_request_timeout() {
    let s = start(quick_settings()).await;
    let stream = TcpStream::connect(addr(&s)).await.unwrap();
    let (read, mut write) = stream.into_split();
    let start = Instant::now();
    let reader = tokio::spawn(read_until_closed(read, Duration::from_secs(15)));
    write
        .write_all(
            b"POST /v1/simulations HTTP/1.1\r\nhost: x\r\ncontent-type: application/json\r\n\
              content-length: 1000\r\nconnection: close\r\n\r\n{",
        )
        .await
        .unwrap();
    for _ in 0..100 {
        if reader.is_finished() || write.write_all(b" ").await.is_err() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let (bytes, closed) = reader.await.unwrap();
    let text = String::from_utf8_lossy(&bytes);
    let after = closed.expect("the server ended the exchange") - start;
    println!("slow body: answered and closed after {:.2} s", after.as_secs_f64());
    assert!(text.starts_with("HTTP/1.1 503"), "503 at the request timeout: {text}");
    assert!(text.to_ascii_lowercase().contains("retry-after:"), "{text}");
    assert!(text.contains("application/problem+json"), "{text}");
    assert!(after < Duration::from_secs(6), "{after:?}");
    s.stop().await.unwrap();
}

/// An expensive case (Newmark at a small step, 1000 Fourier terms): runs for a good fraction
/// of a second, long enough to disconnect in the middle of it.
fn expensive() -> Value {
    json!({
        "dimensionless": { "r": 61.663, "k_bar": 4.812, "p": 0.5, "v_bar": 0.3187, "xi0": 0.37, "y_dot0": 3.41 },
        "solver": { "fourier_terms": 1000, "method": "newmark", "time_step": 1e-4 },
        "history": { "points": 10000 }
    })
}

#[tokio::test]
async fn a_client_that_disconnects_mid_simulation_leaks_nothing() {
    let s = start(settings()).await;
    let body = serde_json::to_vec(&expensive()).unwrap();
    let mut stream = TcpStream::connect(addr(&s)).await.unwrap();
    let head = format!(
        "POST /v1/simulations HTTP/1.1\r\nhost: x\r\ncontent-type: application/json\r\ncontent-length: {}\r\n\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes()).await.unwrap();
    stream.write_all(&body).await.unwrap();
    eventually("the simulation is running", || async {
        s.metric("shaftslam_blocking_pool_running").await == 1.0
    })
    .await;
    let gone = Instant::now();
    drop(stream); // the client goes away mid-simulation
                  // The detached computation ends by itself (every simulation is bounded by the engine's
                  // step budget, limits.max_steps), frees its thread and leaves its result in the cache.
    eventually("the simulation ends", || async {
        s.metric("shaftslam_blocking_pool_running").await == 0.0
            && s.metric("shaftslam_simulations_total{outcome=\"ok\"}").await == 1.0
    })
    .await;
    println!("disconnected client: its simulation ended {:.2} s later", gone.elapsed().as_secs_f64());
    let again = s.post_json("/v1/simulations", &expensive()).send().await.unwrap();
    assert_eq!(again.status(), 200);
    assert_eq!(again.headers()["x-cache"], "hit", "the abandoned result was kept");
    s.stop().await.unwrap();
}

async fn post_raw(s: &TestServer, body: Vec<u8>) -> (u16, String, Value) {
    let res = s
        .client
        .post(s.url("/v1/simulations"))
        .header("content-type", "application/json")
        .body(body)
        .send()
        .await
        .unwrap();
    let status = res.status().as_u16();
    let ctype =
        res.headers().get("content-type").map(|v| v.to_str().unwrap().to_string()).unwrap_or_default();
    let body: Value = res.json().await.unwrap_or(Value::Null);
    (status, ctype, body)
}

#[tokio::test]
async fn oversized_truncated_and_deeply_nested_json_get_problems() {
    let s = start(settings()).await;
    let limit = s.state.settings.server.body_limit_bytes;

    // Oversized: 413 (a well-formed case padded past the limit).
    let mut big = serde_json::to_string(&case(0.5, 0)).unwrap();
    big.insert_str(1, &" ".repeat(limit + 1));
    let (status, ctype, p) = post_raw(&s, big.into_bytes()).await;
    assert_eq!((status, ctype.as_str()), (413, "application/problem+json"));
    assert_eq!(p["status"], 413);

    // Truncated: 400.
    let whole = serde_json::to_string(&case(0.5, 0)).unwrap();
    for cut in [1, whole.len() / 3, whole.len() - 1] {
        let (status, ctype, p) = post_raw(&s, whole.as_bytes()[..cut].to_vec()).await;
        assert_eq!((status, ctype.as_str()), (400, "application/problem+json"), "cut at {cut}");
        assert_eq!(p["status"], 400);
    }

    // Deeply nested, within the body limit: serde_json stops at depth 128 (400), or the
    // document type refuses the first wrong value (422). No stack overflow either way.
    let depth = limit / 2 - 16;
    let arrays = format!("{}{}", "[".repeat(depth), "]".repeat(depth));
    let objects = format!("{}1{}", "{\"a\":".repeat(depth / 5), "}".repeat(depth / 5));
    let in_field =
        format!("{{\"dimensionless\": {{\"r\": {}{}}}}}", "[".repeat(depth - 32), "]".repeat(depth - 32));
    let unclosed = "[".repeat(limit - 1);
    for (what, doc) in
        [("arrays", arrays), ("objects", objects), ("in a field", in_field), ("unclosed", unclosed)]
    {
        let (status, ctype, p) = post_raw(&s, doc.into_bytes()).await;
        assert!(status == 400 || status == 422, "{what}: {status}");
        assert_eq!(ctype, "application/problem+json", "{what}");
        println!("deeply nested {what}: {status} {}", p["detail"]);
    }
    assert_eq!(s.client.get(s.url("/healthz")).send().await.unwrap().status(), 200);

    // A body shorter than its Content-Length, then the client stops sending: the exchange
    // ends (no hang, no 5xx).
    let mut stream = TcpStream::connect(addr(&s)).await.unwrap();
    stream
        .write_all(b"POST /v1/simulations HTTP/1.1\r\nhost: x\r\ncontent-type: application/json\r\ncontent-length: 500\r\n\r\n{\"dimensionless\":")
        .await
        .unwrap();
    stream.shutdown().await.unwrap();
    let (read, _write) = stream.into_split();
    let (bytes, closed) = read_until_closed(read, Duration::from_secs(40)).await;
    let text = String::from_utf8_lossy(&bytes);
    assert!(closed.is_some(), "the connection ends");
    assert!(!text.starts_with("HTTP/1.1 5"), "{text}");
    s.stop().await.unwrap();
}

#[test]
fn serde_json_stops_recursing_at_its_limit() {
    let nested = |d: usize| format!("{}{}", "[".repeat(d), "]".repeat(d));
    let deepest =
        (1..1000).take_while(|&d| serde_json::from_str::<Value>(&nested(d)).is_ok()).last().unwrap();
    println!("serde_json parses arrays nested {deepest} deep, not {}", deepest + 1);
    assert!((100..=128).contains(&deepest), "{deepest}");
    let err = serde_json::from_str::<Value>(&nested(deepest + 1)).unwrap_err();
    assert!(err.to_string().contains("recursion limit exceeded"), "{err}");
    assert!(err.is_syntax(), "classified as syntax: the service answers 400");
}

#[tokio::test]
async fn arrays_in_place_of_objects_are_refused() {
    // serde's derived structs accept positional arrays; the schema says objects (found by
    // schemathesis: `"history": [null, null]` was answered 200).
    let s = start(settings()).await;
    let datum = json!({"r": 61.663, "k_bar": 4.812, "p": 0.5, "v_bar": 0.3187, "xi0": 0.5, "y_dot0": 3.41});
    for (doc, pointer) in [
        (json!([datum]), ""),
        (json!({"dimensionless": [61.663, 4.812, 0.5, 0.3187, 0.5, 3.41]}), "/dimensionless"),
        (json!({"dimensionless": datum, "history": [null, null]}), "/history"),
        (json!({"dimensionless": datum, "solver": [3]}), "/solver"),
    ] {
        let (status, ctype, p) = post_raw(&s, serde_json::to_vec(&doc).unwrap()).await;
        assert_eq!((status, ctype.as_str()), (422, "application/problem+json"), "{doc}");
        assert_eq!(p["errors"][0]["pointer"], pointer, "{p}");
    }
    let fd = s
        .post_json("/v1/force-deflection", &json!([{"r": 61.663, "k_bar": 4.812, "p": 0.5}, 0.5]))
        .send()
        .await
        .unwrap();
    assert_eq!(fd.status(), 422);
    s.stop().await.unwrap();
}
