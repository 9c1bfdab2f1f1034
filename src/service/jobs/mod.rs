//! Jobs: studies too large to answer at once (or sent with `"async": true`). A job is queued,
//! runs, reports its progress, keeps its result for a while, and can be deleted (cancelled
//! first if it has not finished).
//!
//! [`Jobs`] is what the routes see. Two implementations:
//!
//! * [`embedded::EmbeddedJobs`] (the default): records in memory and in a redb file in
//!   `jobs.data_dir` ([`store`]), each job run whole on this process's job pool. A job
//!   running when the process stops is `interrupted`.
//! * [`crate::service::redis::jobs::RedisJobs`] (`[redis] url`): records, progress, cancellation
//!   and results in Redis, and each job cut into chunks on a shared work queue that every
//!   replica's job pool takes from; any replica answers for any job, and a job outlives the
//!   replica that accepted it.
//!
//! Both share [`record`]: the documents, the job ids and the retention rule.

pub mod embedded;
pub mod record;
pub mod store;

use std::sync::Arc;

use bytes::Bytes;

use super::cache::BoxFuture;
use super::metrics::JobCounts;
use super::problem::ApiError;
use super::studies::{Plan, StudyKind, StudyRequest};

pub use record::{is_job_id, JobError, JobProgress, JobRecord, JobState, JobStatus, Retention};

/// A study to run as a job: the checked plan, and the request it came from (what another
/// replica needs to check the same plan again).
#[derive(Debug, Clone)]
pub struct JobSpec {
    pub plan: Arc<Plan>,
    pub request: StudyRequest,
}

/// What `GET /v1/jobs/{id}/result` needs of a job.
#[derive(Debug, Clone)]
pub struct JobResult {
    pub kind: StudyKind,
    pub state: JobState,
    pub study_id: String,
    /// The result JSON, when the job succeeded (and the result is still held).
    pub json: Option<Bytes>,
}

/// The jobs of a server, wherever they are kept. Every method answers `Err` with the problem
/// to send (429 when too many jobs are active, 503 when the shared store is unreachable);
/// `Ok(None)` means no job with that id is held (the route tells 404 from 410).
pub trait Jobs: Send + Sync + 'static {
    /// Accepts `spec` as a job; its status once its record is durable.
    fn submit(&self, spec: JobSpec) -> BoxFuture<'_, Result<JobStatus, ApiError>>;
    /// The status of job `id`, with live progress.
    fn status<'a>(&'a self, id: &'a str) -> BoxFuture<'a, Result<Option<JobStatus>, ApiError>>;
    /// The result of job `id`.
    fn result<'a>(&'a self, id: &'a str) -> BoxFuture<'a, Result<Option<JobResult>, ApiError>>;
    /// Deletes job `id` (cancelling it first if it has not finished); its last status.
    fn delete<'a>(&'a self, id: &'a str) -> BoxFuture<'a, Result<Option<JobStatus>, ApiError>>;
    /// How many jobs are in each state (for the metrics; zeros when the store is unreachable).
    fn counts(&self) -> BoxFuture<'_, JobCounts>;
    /// The server is stopping: what it runs itself cannot finish. Resolves once that is
    /// recorded.
    fn shut_down(&self) -> BoxFuture<'_, ()>;
}

/// The 429 of a server holding `active` unfinished jobs, its most.
pub(crate) fn too_many_jobs(active: usize, retry_after_s: u64) -> ApiError {
    ApiError::new(
        axum::http::StatusCode::TOO_MANY_REQUESTS,
        "too-many-jobs",
        "Too many jobs",
        format!(
            "{active} jobs are queued or running, the most this server holds (jobs.max_active); retry later"
        ),
    )
    .with_retry_after(retry_after_s)
}
