//! Jobs: studies too large to answer at once (or sent with `"async": true`). A job is queued,
//! runs on the job pool (its own rayon threads, `jobs.max_running` jobs at a time), reports
//! its progress, and keeps its result; it can be cancelled. Records and results are kept in
//! the [`JobStore`] so that they outlive the process.
//!
//! **Retention.** Finished jobs are kept within the bounds of `[jobs]` (`keep_finished`
//! jobs, `keep_finished_s` seconds, `keep_finished_bytes` bytes of results; newest first),
//! checked at start-up, whenever a job is submitted and whenever one finishes; older ones are
//! removed from memory and from the store, so the data directory cannot grow without bound.
//! A job id carries a checksum ([`is_job_id`]), so the server can tell an id of the form it
//! issues whose job is no longer held (410 Gone) from one it never issued (404) without
//! keeping anything per pruned job.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use axum::body::Body;
use axum::http::{header, HeaderValue, Response, StatusCode};
use bytes::Bytes;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::config::JobSettings;
use super::metrics::{JobCounts, Metrics};
use super::problem::ApiError;
use super::state::AppState;
use super::store::{JobStore, Written};
use super::studies::{Plan, RunError, StudyContext, StudyKind, StudyPool};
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
    /// Bytes of the result JSON, once succeeded (absent in records of earlier versions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub result_bytes: Option<u64>,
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

/// How long finished jobs are kept (from `[jobs]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Retention {
    /// Most finished jobs kept (at least 1).
    pub count: usize,
    /// Finished jobs older than this (seconds since they finished) are removed; 0: no age
    /// bound.
    pub age_s: u64,
    /// Most bytes of finished results kept (the newest finished job is always kept); 0: no
    /// byte bound.
    pub bytes: u64,
}

impl Retention {
    /// The retention of `settings`.
    pub fn of(settings: &JobSettings) -> Self {
        Retention {
            count: settings.keep_finished.max(1),
            age_s: settings.keep_finished_s,
            bytes: settings.keep_finished_bytes,
        }
    }

    /// The ids of the finished jobs among `finished` (id, finished at, result bytes) to
    /// remove at time `now`: all but the newest within every bound.
    fn expired(&self, mut finished: Vec<(String, f64, u64)>, now: f64) -> Vec<String> {
        // Newest first; ties by id, so the choice is deterministic.
        finished.sort_by(|a, b| b.1.total_cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
        let mut bytes = 0u64;
        let mut expired = Vec::new();
        for (i, (id, at, size)) in finished.into_iter().enumerate() {
            bytes = bytes.saturating_add(size);
            let too_many = i >= self.count;
            let too_old = self.age_s > 0 && now - at > self.age_s as f64;
            let too_big = self.bytes > 0 && i > 0 && bytes > self.bytes;
            if too_many || too_old || too_big {
                expired.push(id);
            }
        }
        expired
    }
}

/// All jobs of this server.
pub struct Jobs {
    jobs: Mutex<HashMap<String, Arc<Job>>>,
    pool: StudyPool,
    store: Option<JobStore>,
    max_active: usize,
    retry_after_s: u64,
    retention: Retention,
    metrics: Arc<Metrics>,
}

fn now_unix_s() -> f64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64())
}

/// Hex digits of a job id: 24 of a hash of the study, the time, the process and a counter,
/// then 8 of a checksum of those 24 (see [`is_job_id`]).
const ID_BODY: usize = 24;
const ID_CHECK: usize = 8;

fn id_checksum(body: &str) -> String {
    let mut hasher = blake3::Hasher::new_derive_key("shaftslam job id checksum v1");
    hasher.update(body.as_bytes());
    hasher.finalize().to_hex()[..ID_CHECK].to_string()
}

/// A new job id for study `study_id`: unique (not the study id: the same study may be
/// submitted twice and cancelled separately) and carrying its checksum.
fn new_job_id(study_id: &str) -> String {
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let mut hasher = blake3::Hasher::new();
    hasher.update(study_id.as_bytes());
    hasher.update(&now_unix_s().to_le_bytes());
    hasher.update(&std::process::id().to_le_bytes());
    hasher.update(&COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed).to_le_bytes());
    let body = hasher.finalize().to_hex()[..ID_BODY].to_string();
    let check = id_checksum(&body);
    body + &check
}

/// Whether `id` has the form of a job id this service issues (32 lowercase hex digits whose
/// last 8 are the checksum of the first 24). A checksum, not a secret: it only tells a pruned
/// job (410) from a mistyped or foreign id (404); a random string passes with probability
/// 2⁻³².
pub fn is_job_id(id: &str) -> bool {
    id.len() == ID_BODY + ID_CHECK
        && id.bytes().all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
        && id_checksum(&id[..ID_BODY]) == id[ID_BODY..]
}

impl Jobs {
    /// The jobs of a server: `threads` threads at niceness `nice` running at most
    /// `settings.max_running` jobs at once, at most `settings.max_active` queued or running;
    /// records kept in `store` when given. Jobs the store holds as queued or running (the
    /// previous process stopped under them) are recorded as interrupted; finished jobs beyond
    /// the retention bounds are removed.
    pub fn new(
        settings: &JobSettings,
        threads: usize,
        nice: i32,
        context: StudyContext,
        store: Option<JobStore>,
    ) -> Self {
        let mut jobs = HashMap::new();
        let mut interrupted = Vec::new();
        if let Some(store) = &store {
            for mut record in store.records() {
                if !record.state.is_final() {
                    record.state = JobState::Interrupted;
                    record.finished_unix_s = Some(now_unix_s());
                    interrupted.push(record.clone());
                }
                jobs.insert(record.id.clone(), Arc::new(Job::new(record)));
            }
        }
        let metrics = context.metrics.clone();
        let jobs = Jobs {
            jobs: Mutex::new(jobs),
            pool: StudyPool::new("shaftslam-job", threads, nice, settings.max_running, context),
            store,
            max_active: settings.max_active,
            retry_after_s: settings.retry_after_s,
            retention: Retention::of(settings),
            metrics,
        };
        let expired = jobs.expire();
        if let Some(store) = &jobs.store {
            store.apply_now(&interrupted, expired);
        }
        jobs
    }

    /// Removes the finished jobs beyond the retention bounds, from memory and from the store.
    pub fn prune(&self) -> Written {
        let expired = self.expire();
        match &self.store {
            Some(store) if !expired.is_empty() => store.remove(expired),
            _ => Written::none(),
        }
    }

    /// Removes the finished jobs beyond the retention bounds from memory; their ids.
    fn expire(&self) -> Vec<String> {
        let now = now_unix_s();
        let mut map = self.jobs.lock().expect("jobs lock");
        let finished: Vec<(String, f64, u64)> = map
            .values()
            .filter_map(|job| {
                let r = job.record.lock().expect("job lock");
                r.state.is_final().then(|| {
                    (r.id.clone(), r.finished_unix_s.unwrap_or(r.created_unix_s), r.result_bytes.unwrap_or(0))
                })
            })
            .collect();
        let expired = self.retention.expired(finished, now);
        for id in &expired {
            map.remove(id);
        }
        if !expired.is_empty() {
            self.metrics.jobs_pruned.inc_by(expired.len() as u64);
            tracing::info!(jobs = expired.len(), "finished jobs removed by the retention bounds");
        }
        expired
    }

    /// How many jobs are in each state.
    pub fn counts(&self) -> JobCounts {
        let mut counts = JobCounts::default();
        for job in self.jobs.lock().expect("jobs lock").values() {
            let n = match job.record.lock().expect("job lock").state {
                JobState::Queued => &mut counts.queued,
                JobState::Running => &mut counts.running,
                JobState::Succeeded => &mut counts.succeeded,
                JobState::Failed => &mut counts.failed,
                JobState::Cancelled => &mut counts.cancelled,
                JobState::Interrupted => &mut counts.interrupted,
            };
            *n += 1;
        }
        counts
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

    /// Hands `record` to the store (call it under the job's lock, so a job's writes are
    /// queued in the order of its states).
    fn persist(&self, record: &JobRecord) -> Written {
        match &self.store {
            Some(store) => store.put_record(record),
            None => Written::none(),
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

    /// The kind and the result JSON of a succeeded job (read from the store, on a blocking
    /// thread, when this process did not compute it).
    pub async fn result(&self, id: &str) -> Option<(StudyKind, JobState, Option<Bytes>)> {
        let job = self.get(id)?;
        let record = job.record.lock().expect("job lock").clone();
        if record.state != JobState::Succeeded {
            return Some((record.kind, record.state, None));
        }
        let held = job.result.lock().expect("job lock").clone();
        let json = match (held, &self.store) {
            (Some(json), _) => Some(json),
            (None, Some(store)) => {
                let (store, id) = (store.clone(), id.to_string());
                tokio::task::spawn_blocking(move || store.result(&id)).await.ok().flatten()
            }
            (None, None) => None,
        };
        Some((record.kind, record.state, json))
    }

    /// Deletes job `id`: a queued or running one is cancelled first (a running study stops
    /// before its next event, in the background), then the job is forgotten, in memory and in
    /// the store, so that its id answers 410 Gone from now on — DELETE removes the resource,
    /// as clients (and schemathesis' use-after-free check) expect. Returns the job's last
    /// status (state `cancelled` if it had not finished).
    pub async fn delete(&self, id: &str) -> Option<JobStatus> {
        let job = self.get(id)?;
        {
            let mut record = job.record.lock().expect("job lock");
            if !record.state.is_final() {
                job.progress.cancel();
                record.events_done = job.progress.events_done();
                record.state = JobState::Cancelled;
                record.finished_unix_s = Some(now_unix_s());
            }
        }
        let status = self.status(id)?;
        // No lock is held here (the map is locked before a job's record elsewhere, so holding
        // the record while taking the map could deadlock against `expire`). The order of the
        // store's queue is still right: `run` checks the state under the record's lock before
        // it stores a result, so either it stored it before the critical section above (and
        // the state we saw was final) or it sees `cancelled` and writes nothing.
        self.jobs.lock().expect("jobs lock").remove(id);
        let written = match &self.store {
            Some(store) => store.remove(vec![id.to_string()]),
            None => Written::none(),
        };
        written.committed().await;
        Some(status)
    }

    /// Marks every queued or running job as interrupted and stops it (graceful shutdown: the
    /// process ends before they can finish); resolves once the store has the records.
    pub async fn interrupt_all(&self) {
        let jobs: Vec<_> = self.jobs.lock().expect("jobs lock").values().cloned().collect();
        let mut writes = Vec::new();
        for job in jobs {
            let mut record = job.record.lock().expect("job lock");
            if !record.state.is_final() {
                job.progress.cancel();
                record.events_done = job.progress.events_done();
                record.state = JobState::Interrupted;
                record.finished_unix_s = Some(now_unix_s());
                writes.push(self.persist(&record));
            }
        }
        for written in writes {
            written.committed().await;
        }
    }
}

/// Accepts `plan` as a job: 202 with `Location`, or 429 when too many jobs are active.
pub async fn submit(state: &AppState, plan: Plan) -> Result<Response<Body>, ApiError> {
    let jobs = &state.jobs;
    let cost = plan.cost();
    let id = new_job_id(&plan.id());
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
        result_bytes: None,
    };
    let job = Arc::new(Job::new(record.clone()));
    jobs.prune().committed().await;
    let written = {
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
        jobs.persist(&record)
    };
    // The id is answered only once its record is durable.
    written.committed().await;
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
        drop(jobs.persist(&record));
    }
    let study_id = plan.id();
    let out = jobs.pool.run_admitted(Arc::new(plan), job.progress.clone(), permit).await;
    let elapsed = job.started.lock().expect("job lock").map_or(0.0, |s| s.elapsed().as_secs_f64());
    let mut result_written = Written::none();
    if let Ok(json) = &out {
        state.cache.insert(study_id, json.clone()).await;
    }
    let written = {
        let mut record = job.record.lock().expect("job lock");
        if record.state != JobState::Running {
            return; // deleted, or interrupted by shutdown, meanwhile: nothing more to write
        }
        if let Ok(json) = &out {
            *job.result.lock().expect("job lock") = Some(json.clone());
            if let Some(store) = &jobs.store {
                result_written = store.put_result(&record.id, json.clone());
            }
        }
        record.events_done = job.progress.events_done();
        record.elapsed_s = elapsed;
        record.finished_unix_s = Some(now_unix_s());
        match out {
            Ok(json) => {
                record.state = JobState::Succeeded;
                record.result_bytes = Some(json.len() as u64);
            }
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
        jobs.persist(&record)
    };
    result_written.committed().await;
    written.committed().await;
    jobs.prune().committed().await;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn job_ids_carry_a_checksum() {
        let id = new_job_id("some study");
        assert_eq!(id.len(), 32);
        assert!(is_job_id(&id), "{id}");
        assert_ne!(new_job_id("some study"), id, "ids are unique");
        let mut wrong = id.clone().into_bytes();
        wrong[3] = if wrong[3] == b'0' { b'1' } else { b'0' };
        assert!(!is_job_id(std::str::from_utf8(&wrong).unwrap()));
        assert!(!is_job_id("5f0c3a9e2b7d41c8a6e1f0b2c3d4e5f6"));
        assert!(!is_job_id(&id.to_uppercase()));
        assert!(!is_job_id(&id[..31]));
        assert!(!is_job_id(""));
    }

    fn finished(id: &str, at: f64, bytes: u64) -> (String, f64, u64) {
        (id.to_string(), at, bytes)
    }

    #[test]
    fn retention_keeps_the_newest_within_every_bound() {
        let all = || vec![finished("a", 100.0, 10), finished("b", 300.0, 10), finished("c", 200.0, 10)];
        let keep = |count, age_s, bytes| Retention { count, age_s, bytes };
        let mut by_count = keep(2, 0, 0).expired(all(), 1000.0);
        by_count.sort();
        assert_eq!(by_count, ["a"]);
        let mut by_age = keep(10, 750, 0).expired(all(), 1000.0);
        by_age.sort();
        assert_eq!(by_age, ["a", "c"]);
        let mut by_bytes = keep(10, 0, 15).expired(all(), 1000.0);
        by_bytes.sort();
        assert_eq!(by_bytes, ["a", "c"]);
        // The newest is kept whatever its size.
        assert_eq!(keep(10, 0, 5).expired(all(), 1000.0).len(), 2);
        assert!(keep(10, 0, 0).expired(all(), 1000.0).is_empty());
    }
}
