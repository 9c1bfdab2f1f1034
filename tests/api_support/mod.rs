//! Shared by the `api_*` tests: boots the real application on 127.0.0.1:0 and talks to it
//! over HTTP with reqwest.
#![allow(dead_code)]

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use serde_json::{json, Value};
use shaftslam::service::cache::MemoryCache;
use shaftslam::service::compute::{Engine, ShaftslamEngine};
use shaftslam::service::domain::{
    ForceDeflectionCurve, ForceDeflectionRequest, InvalidCase, Limits, NormalisedCase, SimulationError,
    SimulationResult,
};
use shaftslam::service::startup;
use shaftslam::service::state::AppState;
use shaftslam::service::Settings;
use tokio::sync::oneshot;
use tokio::task::JoinHandle;

/// A running server.
pub struct TestServer {
    pub base: String,
    pub client: reqwest::Client,
    pub state: AppState,
    shutdown: Option<oneshot::Sender<()>>,
    handle: Option<JoinHandle<std::io::Result<()>>>,
}

/// Settings for tests: the defaults, quiet, jobs in memory only (no data directory; the
/// persistence tests set one of their own).
pub fn settings() -> Settings {
    let mut s = Settings::defaults();
    s.jobs.data_dir = Default::default();
    s
}

/// A fresh, empty directory under the system's temporary directory.
pub fn temp_dir(what: &str) -> std::path::PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let dir = std::env::temp_dir().join(format!(
        "shaftslam-test-{what}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::SeqCst)
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub async fn start(settings: Settings) -> TestServer {
    start_with(settings, Arc::new(ShaftslamEngine)).await
}

pub async fn start_with(settings: Settings, engine: Arc<dyn Engine>) -> TestServer {
    let cache = Arc::new(MemoryCache::new(settings.cache.max_bytes, None));
    let state = startup::state_with(settings, engine, cache);
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (tx, rx) = oneshot::channel::<()>();
    let handle = tokio::spawn(startup::serve(listener, state.clone(), async move {
        let _ = rx.await;
    }));
    TestServer {
        base: format!("http://{addr}"),
        client: client(),
        state,
        shutdown: Some(tx),
        handle: Some(handle),
    }
}

/// A client without automatic decompression (tests look at the raw encoding).
pub fn client() -> reqwest::Client {
    reqwest::Client::builder().no_gzip().no_brotli().timeout(Duration::from_secs(30)).build().unwrap()
}

impl TestServer {
    pub fn url(&self, path: &str) -> String {
        format!("{}{}", self.base, path)
    }

    pub fn post_json(&self, path: &str, body: &Value) -> reqwest::RequestBuilder {
        self.client
            .post(self.url(path))
            .header("content-type", "application/json")
            .body(serde_json::to_vec(body).unwrap())
    }

    /// The value of one metric sample, e.g. `shaftslam_simulations_total{outcome="ok"}`
    /// (0 when absent).
    pub async fn metric(&self, sample: &str) -> f64 {
        let text = self.client.get(self.url("/metrics")).send().await.unwrap().text().await.unwrap();
        metric_in(&text, sample)
    }

    /// Starts the graceful shutdown.
    pub fn begin_shutdown(&mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
    }

    /// Shuts down and waits for the server to end.
    pub async fn stop(mut self) -> std::io::Result<()> {
        self.begin_shutdown();
        let handle = self.handle.take().unwrap();
        tokio::time::timeout(Duration::from_secs(20), handle).await.expect("server stops").unwrap()
    }

    pub fn take_handle(&mut self) -> JoinHandle<std::io::Result<()>> {
        self.handle.take().unwrap()
    }
}

pub fn metric_in(text: &str, sample: &str) -> f64 {
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .find_map(|l| {
            let (name, value) = l.rsplit_once(' ')?;
            (name == sample).then(|| value.parse().unwrap())
        })
        .unwrap_or(0.0)
}

/// Resident memory of this process (the server and the test's client share it), in KiB: VmRSS
/// from /proc (0 where there is none). The overload tests measure memory with it.
pub fn rss_kib() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0)
}

/// Polls `cond` every 10 ms until it holds, failing after 20 s.
pub async fn eventually<F, Fut>(what: &str, mut cond: F)
where
    F: FnMut() -> Fut,
    Fut: std::future::Future<Output = bool>,
{
    let start = Instant::now();
    while !cond().await {
        assert!(start.elapsed() < Duration::from_secs(20), "timed out waiting: {what}");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

/// The dimensionless datum case (api-contract.md) with `points` history points and impact
/// position `xi0`.
pub fn case(xi0: f64, points: usize) -> Value {
    json!({
        "dimensionless": { "r": 61.663, "k_bar": 4.812, "p": 0.5, "v_bar": 0.3187,
                           "xi0": xi0, "y_dot0": 3.41 },
        "history": { "points": points }
    })
}

/// The physical datum shaft (api-contract.md).
pub fn physical_case(points: usize) -> Value {
    json!({
        "physical": {
            "effective_mass_kg": 6950,
            "span_m": 6.1,
            "youngs_modulus_pa": 2.0e11,
            "area_m2": 7.213e-3,
            "second_moment_m4": 1.0096e-5,
            "bunton_stiffness_n_per_m": 2.633e7,
            "axial_spring_stiffness_n_per_m": 4.9145e7,
            "axial_load_ratio": 0.5,
            "hoisting_speed_m_s": 15.24,
            "impact_velocity_m_s": 1.0,
            "impact_position": 0.5
        },
        "history": { "points": points }
    })
}

/// A valid force–deflection request.
pub fn force_deflection_request() -> Value {
    json!({ "dimensionless": { "r": 61.663, "k_bar": 4.812, "p": 0.5 }, "xi": 0.5, "points": 21 })
}

/// The real engine behind a gate: each simulation waits until the gate is opened, so a test
/// can hold simulations "running" for as long as it needs.
#[derive(Default)]
pub struct GatedEngine {
    open: Mutex<bool>,
    cv: Condvar,
    pub entered: AtomicUsize,
}

impl GatedEngine {
    pub fn open(&self) {
        *self.open.lock().unwrap() = true;
        self.cv.notify_all();
    }

    pub fn entered(&self) -> usize {
        self.entered.load(Ordering::SeqCst)
    }
}

impl Engine for GatedEngine {
    fn simulate(&self, case: &NormalisedCase) -> Result<SimulationResult, SimulationError> {
        self.entered.fetch_add(1, Ordering::SeqCst);
        let mut open = self.open.lock().unwrap();
        while !*open {
            open = self.cv.wait(open).unwrap();
        }
        drop(open);
        ShaftslamEngine.simulate(case)
    }

    fn force_deflection(
        &self,
        req: &ForceDeflectionRequest,
        limits: &Limits,
    ) -> Result<ForceDeflectionCurve, InvalidCase> {
        ShaftslamEngine.force_deflection(req, limits)
    }
}

/// The real engine, except that its first simulation panics.
#[derive(Default)]
pub struct PanicOnceEngine {
    panicked: AtomicBool,
}

impl Engine for PanicOnceEngine {
    fn simulate(&self, case: &NormalisedCase) -> Result<SimulationResult, SimulationError> {
        if !self.panicked.swap(true, Ordering::SeqCst) {
            panic!("deliberate test panic");
        }
        ShaftslamEngine.simulate(case)
    }

    fn force_deflection(
        &self,
        req: &ForceDeflectionRequest,
        limits: &Limits,
    ) -> Result<ForceDeflectionCurve, InvalidCase> {
        ShaftslamEngine.force_deflection(req, limits)
    }
}
