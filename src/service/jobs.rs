//! Jobs: studies too large to answer at once (or sent with `"async": true`). A job is queued,
//! runs on the job pool (its own rayon threads, `jobs.max_running` jobs at a time), reports
//! its progress, and keeps its result; it can be cancelled. Records and results are kept in
//! the [`JobStore`] so that they outlive the process.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use axum::body::Body;
use axum::http::{header, HeaderValue, Response, StatusCode};
use bytes::Bytes;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::problem::ApiError;
use super::state::AppState;
use super::store::JobStore;
use super::studies::{Plan, RunError, StudyKind, StudyPool};
use crate::studies::{Progress, StudyError};

/// Where a job is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum JobState {
    /// Waiting for a free job slot.
    Queued,
    /// Computing.
    Running,
    /// Done; the result is at `result_url`.
    Succeeded,
    /// One of its events did not complete (see `error`).
    Failed,
    /// Cancelled by `DELETE /v1/jobs/{id}`.
    Cancelled,
    /// The server stopped while the job was queued or running; it will not finish. Submit
    /// the study again (a finished identical study is answered from the cache).
    Interrupted,
}

impl JobState {
    pub fn is_final(self) -> bool {
        !matches!(self, JobState::Queued | JobState::Running)
    }
}

/// Progress of a job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct JobProgress {
    /// Events finished.
    pub events_done: usize,
    /// Events the study is expected to need (exact for sweeps; for worst-case searches an
    /// estimate that real runs usually stay well below).
    pub events_expected: usize,
    /// Events the study needs at most.
    pub events_max: usize,
    /// `events_done / events_expected`, at most 1 (1 when succeeded).
    pub fraction: f64,
    /// Seconds spent running so far (or in all, once finished).
    pub elapsed_s: f64,
    /// Estimated seconds until done, from the rate so far (absent before the first event and
    /// once finished).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub estimated_remaining_s: Option<f64>,
}

/// Why a job failed, as a problem summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct JobError {
    /// The HTTP status the study would have been answered with.
    pub status: u16,
    /// Short summary.
    pub title: String,
    /// What went wrong.
    pub detail: String,
}

/// The persistent record of a job (what `GET /v1/jobs/{id}` reports, without live progress).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobRecord {
    pub id: String,
    pub kind: StudyKind,
    pub study_id: String,
    pub state: JobState,
    pub created_unix_s: f64,
    pub started_unix_s: Option<f64>,
    pub finished_unix_s: Option<f64>,
    pub events_done: usize,
    pub events_expected: usize,
    pub events_max: usize,
    pub elapsed_s: f64,
    pub error: Option<JobError>,
}

/// The status of a job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(example = json!({
    "id": "5f0c3a9e2b7d41c8a6e1f0b2c3d4e5f6", "kind": "parametric",
    "study_id": "9a1b…", "state": "running", "created_unix_s": 1.8e9,
    "progress": { "events_done": 1200, "events_expected": 3700, "events_max": 9000,
                  "fraction": 0.324, "elapsed_s": 0.21, "estimated_remaining_s": 0.44 },
    "url": "/v1/jobs/5f0c3a9e2b7d41c8a6e1f0b2c3d4e5f6"
}))]
pub struct JobStatus {
    /// The job's id.
    pub id: String,
    /// The kind of study.
    pub kind: StudyKind,
    /// The id of the study (its result's `id`; the cache key).
    pub study_id: String,
    /// Where the job is in its life.
    pub state: JobState,
    /// When it was submitted (seconds since the Unix epoch).
    pub created_unix_s: f64,
    /// When it started running.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub started_unix_s: Option<f64>,
    /// When it ended (succeeded, failed, cancelled or interrupted).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub finished_unix_s: Option<f64>,
    /// Events done and to do, time spent and estimated.
    pub progress: JobProgress,
    /// This status.
    pub url: String,
    /// The result (JSON, or CSV with `Accept: text/csv`), once succeeded.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub result_url: Option<String>,
    /// Why it failed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<JobError>,
}

/// A job held by this server.
struct Job {
    record: Mutex<JobRecord>,
    progress: Arc<Progress>,
    /// Set while running.
    started: Mutex<Option<Instant>>,
    /// The result, once succeeded (also in the store, when there is one).
    result: Mutex<Option<Bytes>>,
}

impl Job {
    fn new(record: JobRecord) -> Self {
        Job {
            record: Mutex::new(record),
            progress: Arc::new(Progress::new()),
            started: Mutex::new(None),
            result: Mutex::new(None),
        }
    }
}

/// All jobs of this server.
pub struct Jobs {
    jobs: Mutex<HashMap<String, Arc<Job>>>,
    pool: StudyPool,
    store: Option<JobStore>,
    max_active: usize,
    retry_after_s: u64,
}

fn now_unix_s() -> f64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64())
}

impl Jobs {
    /// The jobs of a server: `threads` threads running at most `max_running` jobs at once,
    /// at most `max_active` queued or running; records kept in `store` when given. Jobs the
    /// store holds as queued or running (the previous process stopped under them) are
    /// recorded as interrupted.
    pub fn new(
        threads: usize,
        max_running: usize,
        max_active: usize,
        retry_after_s: u64,
        store: Option<JobStore>,
    ) -> Self {
        let mut jobs = HashMap::new();
        if let Some(store) = &store {
            for mut record in store.records() {
                if !record.state.is_final() {
                    record.state = JobState::Interrupted;
                    record.finished_unix_s = Some(now_unix_s());
                    store.put_record(&record);
                }
                jobs.insert(record.id.clone(), Arc::new(Job::new(record)));
            }
        }
        Jobs {
            jobs: Mutex::new(jobs),
            pool: StudyPool::new("shaftslam-job", threads, max_running),
            store,
            max_active,
            retry_after_s,
        }
    }

    /// Jobs queued or running.
    pub fn active(&self) -> usize {
        self.jobs
            .lock()
            .expect("jobs lock")
            .values()
            .filter(|j| !j.record.lock().expect("job lock").state.is_final())
            .count()
    }

    fn get(&self, id: &str) -> Option<Arc<Job>> {
        self.jobs.lock().expect("jobs lock").get(id).cloned()
    }

    fn persist(&self, record: &JobRecord) {
        if let Some(store) = &self.store {
            store.put_record(record);
        }
    }

    /// The status of job `id`.
    pub fn status(&self, id: &str) -> Option<JobStatus> {
        let job = self.get(id)?;
        let record = job.record.lock().expect("job lock").clone();
        let running = record.state == JobState::Running;
        let done = if running { job.progress.events_done() } else { record.events_done };
        let elapsed = match *job.started.lock().expect("job lock") {
            Some(start) if running => start.elapsed().as_secs_f64(),
            _ => record.elapsed_s,
        };
        let expected = record.events_expected.max(1);
        let fraction =
            if record.state == JobState::Succeeded { 1.0 } else { (done as f64 / expected as f64).min(1.0) };
        let estimated_remaining_s = (running && done > 0)
            .then(|| elapsed * (record.events_expected.saturating_sub(done)) as f64 / done as f64);
        Some(JobStatus {
            url: format!("/v1/jobs/{}", record.id),
            result_url: (record.state == JobState::Succeeded)
                .then(|| format!("/v1/jobs/{}/result", record.id)),
            id: record.id,
            kind: record.kind,
            study_id: record.study_id,
            state: record.state,
            created_unix_s: record.created_unix_s,
            started_unix_s: record.started_unix_s,
            finished_unix_s: record.finished_unix_s,
            progress: JobProgress {
                events_done: done,
                events_expected: record.events_expected,
                events_max: record.events_max,
                fraction,
                elapsed_s: elapsed,
                estimated_remaining_s,
            },
            error: record.error,
        })
    }

    /// The kind and the result JSON of a succeeded job (the store's copy when it has one).
    pub fn result(&self, id: &str) -> Option<(StudyKind, JobState, Option<Bytes>)> {
        let job = self.get(id)?;
        let record = job.record.lock().expect("job lock").clone();
        let json = if record.state == JobState::Succeeded {
            let held = job.result.lock().expect("job lock").clone();
            held.or_else(|| self.store.as_ref().and_then(|s| s.result(id)))
        } else {
            None
        };
        Some((record.kind, record.state, json))
    }

    /// Asks job `id` to stop. A queued job is cancelled at once, a running one before its
    /// next event. Returns its state after the request, `None` when unknown.
    pub fn cancel(&self, id: &str) -> Option<JobState> {
        let job = self.get(id)?;
        let mut record = job.record.lock().expect("job lock");
        match record.state {
            JobState::Queued => {
                job.progress.cancel();
                record.state = JobState::Cancelled;
                record.finished_unix_s = Some(now_unix_s());
                self.persist(&record);
            }
            JobState::Running => job.progress.cancel(),
            _ => {}
        }
        Some(record.state)
    }

    /// Marks every queued or running job as interrupted and stops it (graceful shutdown: the
    /// process ends before they can finish).
    pub fn interrupt_all(&self) {
        let jobs: Vec<_> = self.jobs.lock().expect("jobs lock").values().cloned().collect();
        for job in jobs {
            let mut record = job.record.lock().expect("job lock");
            if !record.state.is_final() {
                job.progress.cancel();
                record.events_done = job.progress.events_done();
                record.state = JobState::Interrupted;
                record.finished_unix_s = Some(now_unix_s());
                self.persist(&record);
            }
        }
    }
}

/// Accepts `plan` as a job: 202 with `Location`, or 429 when too many jobs are active.
pub async fn submit(state: &AppState, plan: Plan) -> Result<Response<Body>, ApiError> {
    let jobs = &state.jobs;
    let cost = plan.cost();
    let id = {
        let mut hasher = blake3::Hasher::new();
        hasher.update(plan.id().as_bytes());
        hasher.update(&now_unix_s().to_le_bytes());
        hasher.update(&std::process::id().to_le_bytes());
        static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        hasher.update(&COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed).to_le_bytes());
        hasher.finalize().to_hex()[..32].to_string()
    };
    let record = JobRecord {
        id: id.clone(),
        kind: plan.kind(),
        study_id: plan.id(),
        state: JobState::Queued,
        created_unix_s: now_unix_s(),
        started_unix_s: None,
        finished_unix_s: None,
        events_done: 0,
        events_expected: cost.expected_events,
        events_max: cost.max_events,
        elapsed_s: 0.0,
        error: None,
    };
    let job = Arc::new(Job::new(record.clone()));
    {
        // Count and insert under one lock, so the bound holds under concurrent submissions.
        let mut map = jobs.jobs.lock().expect("jobs lock");
        let active = map.values().filter(|j| !j.record.lock().expect("job lock").state.is_final()).count();
        if active >= jobs.max_active {
            return Err(ApiError::new(
                StatusCode::TOO_MANY_REQUESTS,
                "too-many-jobs",
                "Too many jobs",
                format!(
                    "{active} jobs are queued or running, the most this server holds (jobs.max_active); \
                     retry later"
                ),
            )
            .with_retry_after(jobs.retry_after_s));
        }
        map.insert(id.clone(), job.clone());
    }
    jobs.persist(&record);
    let st = state.clone();
    tokio::spawn(async move { run(st, job, plan).await });
    let status = jobs.status(&id).expect("just inserted");
    let mut res = Response::new(Body::from(serde_json::to_vec(&status).expect("a status serialises")));
    *res.status_mut() = StatusCode::ACCEPTED;
    res.headers_mut().insert(header::CONTENT_TYPE, HeaderValue::from_static("application/json"));
    if let Ok(v) = HeaderValue::from_str(&status.url) {
        res.headers_mut().insert(header::LOCATION, v);
    }
    Ok(res)
}

async fn run(state: AppState, job: Arc<Job>, plan: Plan) {
    let jobs = &state.jobs;
    let permit = jobs.pool.wait_for_slot().await;
    {
        let mut record = job.record.lock().expect("job lock");
        if record.state != JobState::Queued {
            return; // cancelled or interrupted while queued
        }
        record.state = JobState::Running;
        record.started_unix_s = Some(now_unix_s());
        *job.started.lock().expect("job lock") = Some(Instant::now());
        jobs.persist(&record);
    }
    let study_id = plan.id();
    let out = jobs.pool.run_admitted(Arc::new(plan), job.progress.clone(), permit).await;
    let elapsed = job.started.lock().expect("job lock").map_or(0.0, |s| s.elapsed().as_secs_f64());
    if let Ok(json) = &out {
        *job.result.lock().expect("job lock") = Some(json.clone());
        if let Some(store) = &jobs.store {
            store.put_result(&job.record.lock().expect("job lock").id, json);
        }
        state.cache.insert(study_id, json.clone()).await;
    }
    let mut record = job.record.lock().expect("job lock");
    if record.state != JobState::Running {
        return; // interrupted by shutdown meanwhile
    }
    record.events_done = job.progress.events_done();
    record.elapsed_s = elapsed;
    record.finished_unix_s = Some(now_unix_s());
    match out {
        Ok(_) => record.state = JobState::Succeeded,
        Err(RunError::Study(StudyError::Cancelled { .. })) => record.state = JobState::Cancelled,
        Err(e) => {
            let problem = super::routes::studies::run_error(&state, e);
            record.state = JobState::Failed;
            record.error = Some(JobError {
                status: problem.status.as_u16(),
                title: problem.problem.title.clone(),
                detail: problem.problem.detail.clone(),
            });
        }
    }
    jobs.persist(&record);
}
