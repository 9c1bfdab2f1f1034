//! The front-end at `/` in a real browser: Debian's Chromium, headless, against the real
//! server on 127.0.0.1:0 (its own data directory).
//!
//! The browser is driven by `frontend/tests/browser.mjs` with playwright-core, installed by
//! `npm ci` in `frontend/` (pinned in its package-lock.json, which the front-end build needs
//! anyway), rather than by a Rust CDP or WebDriver crate: playwright-core is the most widely
//! kept driver of Chromium, it waits for page conditions itself (no sleeps), takes the
//! screenshots and reads the network log that the byte budget needs, it uses the system's
//! Chromium without downloading a browser, and it adds nothing to the crate's Rust build
//! (a CDP crate would add a large dependency tree to every `cargo test` build on two cores).
//!
//! Chromium is started with the flags that keep it from any outside connection
//! (`--disable-background-networking`, `--disable-component-update`, `--disable-sync`, …) and
//! a fresh profile directory; the script aborts and reports any request to another host.
//! On a failed step it saves a screenshot under `target/frontend-browser/`.
//!
//! Needs `/usr/bin/chromium` (Debian's `chromium`; `.ci/run` installs it) and Node.js; when
//! `frontend/node_modules` is missing the test runs `npm ci` there itself (the pinned lock,
//! from the npm registry), so `cargo test --release` needs no front-end set-up of its own.

mod api_support;

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Longest the whole browser run may take; far above its ~20 s here.
const BROWSER_TIME_LIMIT: Duration = Duration::from_secs(240);

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn chromium() -> PathBuf {
    let path = std::env::var_os("SHAFTSLAM_CHROMIUM")
        .map(PathBuf::from)
        .unwrap_or_else(|| "/usr/bin/chromium".into());
    assert!(
        path.exists(),
        "{} not found: the browser test needs Debian's chromium (apt-get install chromium; .ci/run installs it)",
        path.display()
    );
    path
}

/// The browser driver installed in `frontend/node_modules`, by `npm ci` if it is not yet.
fn check_node_modules() {
    let driver = repo().join("frontend/node_modules/playwright-core/package.json");
    if driver.exists() {
        return;
    }
    let status = Command::new("npm")
        .args(["ci", "--no-audit", "--no-fund"])
        .current_dir(repo().join("frontend"))
        .stdin(Stdio::null())
        .status();
    assert!(
        matches!(&status, Ok(s) if s.success()) && driver.exists(),
        "frontend/node_modules/playwright-core is missing and `npm ci` in frontend/ did not install it \
         ({status:?}): the browser test needs Node.js and npm (apt-get install nodejs npm)"
    );
}

/// Runs `command` to its end or `limit`, whichever is first; on the limit its whole process
/// group (node and the Chromium it started) is killed. Returns (success, stdout + stderr).
fn run_bounded(mut command: Command, limit: Duration) -> (bool, String) {
    use std::os::unix::process::CommandExt;
    let mut child = command
        .process_group(0)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("node starts (Node.js is needed for the browser test)");
    let mut stdout = child.stdout.take().unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let out = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stdout.read_to_string(&mut s);
        s
    });
    let err = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("waiting for node") {
            break Some(status);
        }
        if start.elapsed() > limit {
            let group = format!("-{}", child.id());
            let _ = Command::new("kill").args(["-KILL", "--", &group]).status();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let text = format!("{}{}", out.join().unwrap(), err.join().unwrap());
    match status {
        Some(s) => (s.success(), text),
        None => (false, format!("{text}\n(killed after {limit:?})")),
    }
}

/// The page and its assets without a browser: content types, validators, compression.
#[tokio::test]
async fn the_front_end_is_served_compiled_in() {
    let server = api_support::start(api_support::settings()).await;
    let res = server.client.get(server.url("/")).header("accept-encoding", "br, gzip").send().await.unwrap();
    assert_eq!(res.status(), 200);
    assert_eq!(res.headers()["content-type"], "text/html; charset=utf-8");
    assert!(res.headers().contains_key("content-encoding"), "the page is compressed");
    let etag = res.headers()["etag"].to_str().unwrap().to_owned();
    let again = server.client.get(server.url("/")).header("if-none-match", &etag).send().await.unwrap();
    assert_eq!(again.status(), 304);
    for (path, kind) in [
        ("/assets/app.js", "text/javascript; charset=utf-8"),
        ("/assets/app.css", "text/css; charset=utf-8"),
        ("/assets/uplot-LICENSE.txt", "text/plain; charset=utf-8"),
    ] {
        let res = server.client.get(server.url(path)).send().await.unwrap();
        assert_eq!(res.status(), 200, "{path}");
        assert_eq!(res.headers()["content-type"], kind, "{path}");
        assert_eq!(res.headers()["cache-control"], "no-cache", "{path}");
    }

    let res = server.client.get(server.url("/")).send().await.unwrap();
    let page = res.text().await.unwrap();
    assert!(page.contains(r#"src="assets/app.js""#) && page.contains(r#"href="assets/app.css""#), "{page}");
    // What the page loads (scripts, stylesheets, icons) is its own: no address with a host.
    for tag in
        page.split('<').filter(|t| t.starts_with("script") || t.starts_with("link") || t.starts_with("img"))
    {
        let tag = &tag[..tag.find('>').unwrap_or(tag.len())];
        assert!(
            !tag.contains("=\"http") && !tag.contains("=\"//"),
            "the page loads from another host: <{tag}>"
        );
    }
    server.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_front_end_works_in_chromium() {
    let chromium = chromium();
    check_node_modules();
    let mut settings = api_support::settings();
    settings.jobs.data_dir = api_support::temp_dir("frontend-browser");
    let server = api_support::start(settings).await;

    let out = repo().join("target/frontend-browser");
    let _ = std::fs::remove_dir_all(&out);
    let mut node = Command::new("node");
    node.current_dir(repo())
        .arg(Path::new("frontend/tests/browser.mjs"))
        .args(["--base", &server.base, "--out"])
        .arg(&out)
        .arg("--chromium")
        .arg(&chromium);
    let (ok, text) =
        tokio::task::spawn_blocking(move || run_bounded(node, BROWSER_TIME_LIMIT)).await.unwrap();
    println!("{text}");
    server.stop().await.unwrap();
    assert!(ok, "the browser run failed (screenshots in target/frontend-browser/):\n{text}");
    assert!(!text.contains("FAILED"), "{text}");
}
