//! HTTP/2 without TLS (h2c, prior knowledge) against the real server on 127.0.0.1:0.
//!
//! Off (the default, `http2.enabled = false`): an h2c client is refused cleanly — its
//! connection is closed at the preface, at once, with no frame sent, and HTTP/1 keeps working.
//! On: requests are served with the configured limits, and a client that stalls is cut off —
//! one that stops answering (not even pings) by the keep-alive ping timeout, whether idle or
//! in the middle of a header block; one that stalls its request body by the request timeout
//! (503), as in HTTP/1. Raw frames where the client must misbehave, the `h2` crate otherwise.

mod api_support;

use std::time::{Duration, Instant};

use api_support::*;
use bytes::Bytes;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

const PREFACE: &[u8] = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n";
const HEADERS: u8 = 0x1;
const SETTINGS: u8 = 0x4;
const PING: u8 = 0x6;
const GOAWAY: u8 = 0x7;

/// One HTTP/2 frame: 9-byte header (length, type, flags, stream id), then the payload.
fn frame(kind: u8, flags: u8, stream: u32, payload: &[u8]) -> Vec<u8> {
    let len = payload.len() as u32;
    let mut f = vec![(len >> 16) as u8, (len >> 8) as u8, len as u8, kind, flags];
    f.extend_from_slice(&stream.to_be_bytes());
    f.extend_from_slice(payload);
    f
}

fn address(s: &TestServer) -> String {
    s.base.trim_start_matches("http://").to_string()
}

/// A raw connection that has sent the HTTP/2 preface and an empty SETTINGS frame.
async fn raw_h2(s: &TestServer) -> TcpStream {
    let mut tcp = TcpStream::connect(address(s)).await.unwrap();
    tcp.write_all(PREFACE).await.unwrap();
    tcp.write_all(&frame(SETTINGS, 0, 0, &[])).await.unwrap();
    tcp
}

/// Reads until the server closes the connection (at most `limit`): the frame types received
/// and when the connection was closed. The client never answers anything, not even pings.
async fn read_until_closed(stream: &mut TcpStream, limit: Duration) -> (Vec<u8>, Duration) {
    let start = Instant::now();
    let mut bytes = Vec::new();
    let mut buf = [0u8; 4096];
    loop {
        match tokio::time::timeout(limit.saturating_sub(start.elapsed()), stream.read(&mut buf)).await {
            Err(_) => panic!("the connection is still open after {limit:?}"),
            Ok(Ok(0)) | Ok(Err(_)) => break,
            Ok(Ok(n)) => bytes.extend_from_slice(&buf[..n]),
        }
    }
    let closed = start.elapsed();
    let mut kinds = Vec::new();
    let mut at = 0;
    while at + 9 <= bytes.len() {
        let len =
            (usize::from(bytes[at]) << 16) | (usize::from(bytes[at + 1]) << 8) | usize::from(bytes[at + 2]);
        kinds.push(bytes[at + 3]);
        at += 9 + len;
    }
    (kinds, closed)
}

/// An h2c connection with the `h2` crate (which answers pings while its connection is polled).
async fn h2_client(s: &TestServer) -> Result<h2::client::SendRequest<Bytes>, h2::Error> {
    let tcp = TcpStream::connect(address(s)).await.unwrap();
    let (client, conn) = h2::client::handshake(tcp).await?;
    tokio::spawn(async move {
        let _ = conn.await;
    });
    client.ready().await
}

/// A request over h2: its status and body.
async fn h2_request(
    client: &mut h2::client::SendRequest<Bytes>,
    req: http::Request<()>,
    body: Option<&[u8]>,
) -> Result<(http::StatusCode, Vec<u8>), h2::Error> {
    let (response, mut send) = client.send_request(req, body.is_none())?;
    if let Some(body) = body {
        send.send_data(Bytes::copy_from_slice(body), true)?;
    }
    let response = response.await?;
    let status = response.status();
    let mut recv = response.into_body();
    let mut out = Vec::new();
    while let Some(chunk) = recv.data().await {
        let chunk = chunk?;
        let _ = recv.flow_control().release_capacity(chunk.len());
        out.extend_from_slice(&chunk);
    }
    Ok((status, out))
}

fn get(s: &TestServer, path: &str) -> http::Request<()> {
    http::Request::get(s.url(path)).body(()).unwrap()
}

fn post_json(s: &TestServer, path: &str) -> http::Request<()> {
    http::Request::post(s.url(path)).header("content-type", "application/json").body(()).unwrap()
}

#[tokio::test]
async fn h2c_is_refused_cleanly_when_http2_is_off() {
    let s = start(settings()).await;
    assert!(!s.state.settings.http2.enabled, "HTTP/2 is off by default");

    // Raw: the preface and an empty SETTINGS frame. The server closes the connection without
    // sending anything (no HTTP/1 error page an h2 client would misread, no hang until the
    // 10 s header read timeout).
    let mut tcp = raw_h2(&s).await;
    let (kinds, closed) = read_until_closed(&mut tcp, Duration::from_secs(5)).await;
    println!(
        "h2c preface with HTTP/2 off: closed after {:.1} ms, frames {kinds:?}",
        closed.as_secs_f64() * 1e3
    );
    assert!(kinds.is_empty(), "nothing is sent back: {kinds:?}");

    // A real h2 client gets an error at once, not a hang.
    let outcome = tokio::time::timeout(Duration::from_secs(5), async {
        let mut client = h2_client(&s).await?;
        h2_request(&mut client, get(&s, "/healthz"), None).await
    })
    .await
    .expect("the h2 client is answered (with an error) within 5 s");
    assert!(outcome.is_err(), "an h2c request must fail when HTTP/2 is off: {outcome:?}");

    // HTTP/1.1 is served as before.
    assert_eq!(s.client.get(s.url("/healthz")).send().await.unwrap().status(), 200);
    s.stop().await.unwrap();
}

#[tokio::test]
async fn h2c_when_enabled_is_served_with_its_stream_limit() {
    let mut settings = settings();
    settings.http2.enabled = true;
    settings.http2.max_concurrent_streams = 8;
    let s = start(settings).await;
    let mut client = h2_client(&s).await.expect("h2c handshake");
    let (status, _) = h2_request(&mut client, get(&s, "/healthz"), None).await.unwrap();
    assert_eq!(status, 200);
    let body = serde_json::to_vec(&case(0.5, 0)).unwrap();
    let (status, body) =
        h2_request(&mut client, post_json(&s, "/v1/simulations"), Some(&body)).await.unwrap();
    assert_eq!(status, 200);
    let result: serde_json::Value = serde_json::from_slice(&body).unwrap();
    assert!(result["summary"]["max_bunton_force"].as_f64().unwrap() > 0.0);
    // The server's SETTINGS have been applied by now: at most 8 streams at once.
    assert_eq!(client.current_max_send_streams(), 8);
    // HTTP/1.1 still works beside it.
    assert_eq!(s.client.get(s.url("/healthz")).send().await.unwrap().status(), 200);
    s.stop().await.unwrap();
}

#[tokio::test]
async fn stalled_http2_clients_are_cut_off() {
    let mut settings = settings();
    settings.http2.enabled = true;
    settings.http2.keep_alive_interval_ms = 500;
    settings.http2.keep_alive_timeout_ms = 500;
    settings.server.request_timeout_ms = 1500;
    let s = start(settings).await;
    // Closed within interval + timeout (1 s) of the last frame; bound loose for a busy machine.
    let limit = Duration::from_secs(10);

    // Preface and SETTINGS, then silence: pinged, no answer, closed.
    let mut tcp = raw_h2(&s).await;
    let (kinds, closed) = read_until_closed(&mut tcp, limit).await;
    println!("idle h2c client that answers nothing: frames {kinds:?}, closed after {closed:?}");
    assert!(kinds.contains(&PING), "the server pinged before closing: {kinds:?}");
    assert_eq!(kinds.last(), Some(&GOAWAY), "and said goodbye: {kinds:?}");

    // The start of a request's header block (END_HEADERS not set), and no CONTINUATION ever:
    // the request never reaches the service; the pings close the connection all the same.
    let mut tcp = raw_h2(&s).await;
    // Flags 0 (no END_HEADERS). HPACK: indexed :method POST (3), indexed :scheme http (6);
    // the rest never comes.
    tcp.write_all(&frame(HEADERS, 0, 1, &[0x83, 0x86])).await.unwrap();
    let (kinds, closed) = read_until_closed(&mut tcp, limit).await;
    println!("h2c client stalled inside a header block: frames {kinds:?}, closed after {closed:?}");
    assert!(kinds.contains(&PING), "the server pinged before closing: {kinds:?}");
    assert_eq!(kinds.last(), Some(&GOAWAY), "and said goodbye: {kinds:?}");
    assert!(!kinds.contains(&HEADERS), "no response to a request never completed: {kinds:?}");

    // A live client (the h2 crate answers pings) that sends a request head and then never
    // its body: the request timeout answers 503 with Retry-After, as in HTTP/1.
    let mut client = h2_client(&s).await.expect("h2c handshake");
    let start = Instant::now();
    let (response, _body_never_sent) = client.send_request(post_json(&s, "/v1/simulations"), false).unwrap();
    let response = tokio::time::timeout(limit, response).await.expect("answered in time").unwrap();
    let took = start.elapsed();
    println!("h2c request whose body never comes: {} after {took:?}", response.status());
    assert_eq!(response.status(), 503);
    assert!(response.headers().contains_key("retry-after"));
    assert!(took >= Duration::from_millis(1400), "answered by the request timeout: {took:?}");
    // The connection itself stays usable.
    let (status, _) = h2_request(&mut client, get(&s, "/healthz"), None).await.unwrap();
    assert_eq!(status, 200);
    s.stop().await.unwrap();
}
