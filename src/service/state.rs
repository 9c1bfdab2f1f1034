//! What every handler shares.
//!
//! What is process-local and what is shared: the engine, the simulation pool, the study and
//! job pools, the single flights and the metrics are always this process's own. The result
//! cache and the jobs are behind traits ([`ResultCache`](super::cache::ResultCache),
//! [`Jobs`]): in memory and in the embedded store by default, in Redis — shared by every
//! replica — with `[redis] url` (ARCHITECTURE.md, "Deployment").

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use bytes::Bytes;

use super::compute::Engine;
use super::config::Settings;
use super::domain::Limits;
use super::jobs::Jobs;
use super::metrics::Metrics;
use super::pool::BlockingPool;
use super::redis::Shared;
use super::results::Results;
use super::studies::StudyPool;
use crate::service::studies::WorkLimits;

/// Shared state of one server (cheap to clone).
#[derive(Clone)]
pub struct AppState(Arc<Inner>);

pub struct Inner {
    pub settings: Settings,
    pub limits: Limits,
    pub engine: Arc<dyn Engine>,
    /// The result cache and the computations under way.
    pub results: Arc<Results>,
    pub pool: BlockingPool,
    /// Bounds of one study or sustained run (from `[studies]`, `[sustained]`).
    pub work_limits: WorkLimits,
    /// The dedicated pool of synchronous studies.
    pub study_pool: StudyPool,
    /// Jobs (large or asynchronous studies).
    pub jobs: Arc<dyn Jobs>,
    /// The link to the shared store, in a multi-replica deployment.
    pub shared: Option<Shared>,
    pub metrics: Arc<Metrics>,
    /// The OpenAPI document as served at /openapi.json.
    pub openapi_json: Bytes,
    /// False once shutdown has begun (readiness).
    pub ready: AtomicBool,
}

impl std::ops::Deref for AppState {
    type Target = Inner;
    fn deref(&self) -> &Inner {
        &self.0
    }
}

impl AppState {
    pub fn new(inner: Inner) -> Self {
        AppState(Arc::new(inner))
    }
}
