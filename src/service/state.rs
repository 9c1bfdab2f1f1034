//! What every handler shares.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use bytes::Bytes;

use super::cache::ResultCache;
use super::compute::Engine;
use super::config::Settings;
use super::domain::Limits;
use super::jobs::Jobs;
use super::metrics::Metrics;
use super::pool::BlockingPool;
use super::problem::ApiError;
use super::singleflight::SingleFlight;
use super::studies::StudyPool;
use crate::studies::StudyLimits;

/// Shared state of one server (cheap to clone).
#[derive(Clone)]
pub struct AppState(Arc<Inner>);

pub struct Inner {
    pub settings: Settings,
    pub limits: Limits,
    pub engine: Arc<dyn Engine>,
    pub cache: Arc<dyn ResultCache>,
    pub flights: SingleFlight<Result<Bytes, ApiError>>,
    pub pool: BlockingPool,
    /// Bounds of one study (from `[studies]`).
    pub study_limits: StudyLimits,
    /// The dedicated pool of synchronous studies.
    pub study_pool: StudyPool,
    /// Jobs (large or asynchronous studies).
    pub jobs: Jobs,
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
