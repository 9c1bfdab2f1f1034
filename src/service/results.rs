//! The compute-once pipeline every result goes through, single cases and studies alike:
//! cache lookup → single flight → (optionally) a claim shared with the other replicas →
//! compute → insert → metrics. Written once here; the routes only say how to compute.

use std::future::Future;
use std::sync::Arc;
use std::time::{Duration, Instant};

use bytes::Bytes;

use super::cache::ResultCache;
use super::metrics::Metrics;
use super::problem::ApiError;
use super::singleflight::SingleFlight;

/// How often a replica waiting for another's claimed computation looks for its result.
const CLAIM_POLL: Duration = Duration::from_millis(25);

/// The results of a server: its cache, the computations under way, and their counts.
pub struct Results {
    cache: Arc<dyn ResultCache>,
    flights: SingleFlight<Result<Bytes, ApiError>>,
    metrics: Arc<Metrics>,
}

impl Results {
    pub fn new(cache: Arc<dyn ResultCache>, metrics: Arc<Metrics>) -> Self {
        Results { cache, flights: SingleFlight::default(), metrics }
    }

    /// The cache behind the pipeline.
    pub fn cache(&self) -> &Arc<dyn ResultCache> {
        &self.cache
    }

    /// Computations under way in this process.
    pub fn in_flight(&self) -> usize {
        self.flights.in_flight()
    }

    /// The cached JSON of `id`, counted as a hit or a miss.
    pub async fn lookup(&self, id: &str) -> Option<Bytes> {
        let found = self.cache.get(id).await;
        let counter = if found.is_some() { &self.metrics.cache_hits } else { &self.metrics.cache_misses };
        counter.inc();
        found
    }

    /// The JSON of `id`, computed by `compute` once however many ask at once (in this process;
    /// with `claim`, also across the replicas sharing the cache: while another replica holds
    /// the claim, this one waits at most that long for its result instead of computing), and
    /// stored in the cache. Runs in a task of its own, so that a request that times out or is
    /// cancelled still leaves the result in the cache for the retry.
    pub async fn compute<F, Fut>(
        self: &Arc<Self>,
        id: String,
        claim: Option<Duration>,
        compute: F,
    ) -> Result<Bytes, ApiError>
    where
        F: FnOnce() -> Fut + Send + 'static,
        Fut: Future<Output = Result<Bytes, ApiError>> + Send,
    {
        let results = self.clone();
        let (json, computed) = tokio::spawn(async move {
            let results = &results;
            results.flights.run(&id, || results.compute_claimed(&id, claim, compute)).await
        })
        .await
        .map_err(|e| ApiError::internal(format!("the computation task failed: {e}")))?;
        if !computed {
            self.metrics.cache_coalesced.inc();
        }
        json
    }

    async fn compute_claimed<F, Fut>(
        &self,
        id: &str,
        claim: Option<Duration>,
        compute: F,
    ) -> Result<Bytes, ApiError>
    where
        F: FnOnce() -> Fut,
        Fut: Future<Output = Result<Bytes, ApiError>>,
    {
        // Another flight may have finished between our cache miss and joining the flights.
        if let Some(json) = self.cache.get(id).await {
            return Ok(json);
        }
        let claimed = match claim {
            None => None,
            Some(ttl) => {
                let deadline = Instant::now() + ttl;
                loop {
                    if let Some(claimed) = self.cache.claim(id, ttl).await {
                        break Some(claimed);
                    }
                    // Another replica computes it: wait for its result, at most as long as its
                    // claim can last (then compute here after all).
                    tokio::time::sleep(CLAIM_POLL).await;
                    if let Some(json) = self.cache.get(id).await {
                        self.metrics.cache_coalesced.inc();
                        return Ok(json);
                    }
                    if Instant::now() >= deadline {
                        break None;
                    }
                }
            }
        };
        let out = compute().await;
        if let Ok(json) = &out {
            self.cache.insert(id.to_string(), json.clone()).await;
        }
        if let Some(claimed) = claimed {
            claimed.release().await;
        }
        out
    }
}
