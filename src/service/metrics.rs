//! Prometheus metrics of one server instance (its own registry, so several servers in one
//! process, as in the tests, do not mix their counts).

use std::time::Instant;

use axum::extract::{MatchedPath, Request, State};
use axum::middleware::Next;
use axum::response::Response;
use prometheus_client::encoding::EncodeLabelSet;
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::{exponential_buckets, Histogram};
use prometheus_client::registry::Registry;

use std::sync::Arc;

use super::cache::CacheStats;

/// Labels of the HTTP metrics.
#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct HttpLabels {
    pub method: String,
    /// Route template, e.g. `/v1/simulations/{id}`; `unmatched` for unknown paths.
    pub route: String,
    pub status: u16,
}

/// Labels of the simulation and chunk counters.
#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct OutcomeLabels {
    /// `ok`, `failed` (the engine reported an error), `panicked` (or, for chunks,
    /// `cancelled`).
    pub outcome: &'static str,
}

/// Labels of the study counter.
#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct StudyLabels {
    /// `impact-sweep`, `worst-case` or `parametric`.
    pub kind: &'static str,
    /// `ok`, `failed` (an event did not complete), `cancelled` or `panicked`.
    pub outcome: &'static str,
}

/// Labels of the study event counter.
#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct EventSourceLabels {
    /// `computed` (by the engine) or `cache` (a single case's cached result).
    pub source: &'static str,
}

/// Labels of the shared-store error counter.
#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct RedisLabels {
    /// `cache`, `jobs` or `queue`.
    pub purpose: &'static str,
}

/// Labels of the job gauge.
#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct JobStateLabels {
    /// `queued`, `running`, `succeeded`, `failed`, `cancelled` or `interrupted`.
    pub state: &'static str,
}

/// How many jobs the server holds in each state, at one moment.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct JobCounts {
    pub queued: u64,
    pub running: u64,
    pub succeeded: u64,
    pub failed: u64,
    pub cancelled: u64,
    pub interrupted: u64,
}

type HistogramFamily<L> = Family<L, Histogram, fn() -> Histogram>;

/// All metrics of the service.
pub struct Metrics {
    registry: Registry,
    pub http_requests: Family<HttpLabels, Counter>,
    pub http_duration: HistogramFamily<HttpLabels>,
    pub http_in_flight: Gauge,
    pub simulations: Family<OutcomeLabels, Counter>,
    pub simulation_duration: Histogram,
    pub cache_hits: Counter,
    pub cache_misses: Counter,
    pub cache_coalesced: Counter,
    cache_entries: Gauge,
    cache_bytes: Gauge,
    pub pool_queue_depth: Gauge,
    pub pool_running: Gauge,
    pub pool_rejected: Counter,
    pub studies: Family<StudyLabels, Counter>,
    pub study_events: Family<EventSourceLabels, Counter>,
    pub study_chunks: Family<OutcomeLabels, Counter>,
    pub redis_errors: Family<RedisLabels, Counter>,
    pub redis_up: Gauge,
    jobs: Family<JobStateLabels, Gauge>,
    job_queue_depth: Gauge,
    pub jobs_pruned: Counter,
}

fn latency_histogram() -> Histogram {
    // 50 µs .. ~1.6 s
    Histogram::new(exponential_buckets(0.000_05, 2.0, 16))
}

impl Default for Metrics {
    fn default() -> Self {
        Self::new()
    }
}

impl Metrics {
    pub fn new() -> Self {
        let mut registry = Registry::with_prefix("shaftslam");
        let http_requests = Family::<HttpLabels, Counter>::default();
        let http_duration: HistogramFamily<HttpLabels> = Family::new_with_constructor(latency_histogram);
        let http_in_flight = Gauge::default();
        let simulations = Family::<OutcomeLabels, Counter>::default();
        let simulation_duration = latency_histogram();
        let cache_hits = Counter::default();
        let cache_misses = Counter::default();
        let cache_coalesced = Counter::default();
        let cache_entries = Gauge::default();
        let cache_bytes = Gauge::default();
        let pool_queue_depth = Gauge::default();
        let pool_running = Gauge::default();
        let pool_rejected = Counter::default();
        let studies = Family::<StudyLabels, Counter>::default();
        let study_events = Family::<EventSourceLabels, Counter>::default();
        let study_chunks = Family::<OutcomeLabels, Counter>::default();
        let redis_errors = Family::<RedisLabels, Counter>::default();
        let redis_up = Gauge::default();
        let jobs = Family::<JobStateLabels, Gauge>::default();
        let job_queue_depth = Gauge::default();
        let jobs_pruned = Counter::default();
        registry.register(
            "http_requests",
            "HTTP requests answered, by method, route and status",
            http_requests.clone(),
        );
        registry.register(
            "http_request_duration_seconds",
            "Time to answer an HTTP request (until the response head), by method, route and status",
            http_duration.clone(),
        );
        registry.register(
            "http_requests_in_flight",
            "HTTP requests being handled now",
            http_in_flight.clone(),
        );
        registry.register("simulations", "Simulations run by the engine, by outcome", simulations.clone());
        registry.register(
            "simulation_duration_seconds",
            "Time one simulation took on the blocking pool, serialisation included",
            simulation_duration.clone(),
        );
        registry.register(
            "cache_hits",
            "Simulation requests answered from the result cache",
            cache_hits.clone(),
        );
        registry.register(
            "cache_misses",
            "Simulation requests that were not in the result cache",
            cache_misses.clone(),
        );
        registry.register(
            "cache_coalesced",
            "Cache misses that waited for an identical simulation already running (single flight)",
            cache_coalesced.clone(),
        );
        registry.register("cache_entries", "Results held in the cache", cache_entries.clone());
        registry.register("cache_size_bytes", "Bytes of result JSON held in the cache", cache_bytes.clone());
        registry.register(
            "blocking_pool_queue_depth",
            "Simulations admitted and waiting for a blocking-pool thread",
            pool_queue_depth.clone(),
        );
        registry.register(
            "blocking_pool_running",
            "Simulations running on the blocking pool",
            pool_running.clone(),
        );
        registry.register(
            "blocking_pool_rejected",
            "Requests refused with 503 because the blocking pool and its queue were full",
            pool_rejected.clone(),
        );
        registry.register(
            "studies",
            "Studies run (not answered from the cache), synchronously or as jobs, by kind and outcome",
            studies.clone(),
        );
        registry.register(
            "study_events",
            "Events of the studies run, by source: computed by the engine, or a single case's cached result",
            study_events.clone(),
        );
        registry.register(
            "study_chunks",
            "Chunks of jobs' studies this replica took from the shared work queue and ran, by outcome",
            study_chunks.clone(),
        );
        registry.register(
            "redis_errors",
            "Commands to the shared store (Redis) that failed, by what they were for",
            redis_errors.clone(),
        );
        registry.register(
            "redis_up",
            "1 while the last command to the shared store (Redis) succeeded, 0 after a failure; absent meaning: no Redis configured (always 0)",
            redis_up.clone(),
        );
        registry.register("jobs", "Jobs held by this server, by state", jobs.clone());
        registry.register("job_queue_depth", "Jobs waiting for a job slot", job_queue_depth.clone());
        registry.register(
            "jobs_pruned",
            "Finished jobs removed by the retention bounds (jobs.keep_finished*)",
            jobs_pruned.clone(),
        );
        Metrics {
            registry,
            http_requests,
            http_duration,
            http_in_flight,
            simulations,
            simulation_duration,
            cache_hits,
            cache_misses,
            cache_coalesced,
            cache_entries,
            cache_bytes,
            pool_queue_depth,
            pool_running,
            pool_rejected,
            studies,
            study_events,
            study_chunks,
            redis_errors,
            redis_up,
            jobs,
            job_queue_depth,
            jobs_pruned,
        }
    }

    /// The metrics in Prometheus/OpenMetrics text format.
    pub fn render(&self, cache: CacheStats, jobs: JobCounts) -> String {
        self.cache_entries.set(cache.entries as i64);
        self.cache_bytes.set(cache.bytes as i64);
        for (state, n) in [
            ("queued", jobs.queued),
            ("running", jobs.running),
            ("succeeded", jobs.succeeded),
            ("failed", jobs.failed),
            ("cancelled", jobs.cancelled),
            ("interrupted", jobs.interrupted),
        ] {
            self.jobs.get_or_create(&JobStateLabels { state }).set(n as i64);
        }
        self.job_queue_depth.set(jobs.queued as i64);
        let mut out = String::with_capacity(8192);
        prometheus_client::encoding::text::encode(&mut out, &self.registry)
            .expect("writing to a String cannot fail");
        out
    }
}

/// Content type of [`Metrics::render`].
pub const METRICS_CONTENT_TYPE: &str = "application/openmetrics-text; version=1.0.0; charset=utf-8";

/// Route-level middleware: copies the matched route template into the response, where the
/// outer [`track`] middleware finds it.
pub async fn tag_route(req: Request, next: Next) -> Response {
    let matched = req.extensions().get::<MatchedPath>().cloned();
    let mut res = next.run(req).await;
    if let Some(m) = matched {
        res.extensions_mut().insert(m);
    }
    res
}

/// Outer middleware: counts and times every request.
pub async fn track(State(metrics): State<Arc<Metrics>>, req: Request, next: Next) -> Response {
    let start = Instant::now();
    let method = req.method().as_str().to_string();
    metrics.http_in_flight.inc();
    let _in_flight = DecOnDrop(&metrics.http_in_flight);
    let res = next.run(req).await;
    let route = res.extensions().get::<MatchedPath>().map_or("unmatched", |m| m.as_str()).to_string();
    let labels = HttpLabels { method, route, status: res.status().as_u16() };
    metrics.http_duration.get_or_create(&labels).observe(start.elapsed().as_secs_f64());
    metrics.http_requests.get_or_create(&labels).inc();
    res
}

/// Decrements a gauge when dropped (also when the request is cancelled).
pub struct DecOnDrop<'a>(pub &'a Gauge);

impl Drop for DecOnDrop<'_> {
    fn drop(&mut self) {
        self.0.dec();
    }
}
