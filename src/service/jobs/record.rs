//! What a job is, independent of where it is kept: its states, its record, the status
//! clients see, its id, and how long finished jobs are kept. Shared by the embedded and the
//! Redis job stores, so both answer the same documents and apply the same retention.

use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::service::config::JobSettings;
use crate::service::metrics::JobCounts;
use crate::service::studies::StudyKind;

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

    /// Counts one job in this state.
    pub fn count_in(self, counts: &mut JobCounts) {
        let n = match self {
            JobState::Queued => &mut counts.queued,
            JobState::Running => &mut counts.running,
            JobState::Succeeded => &mut counts.succeeded,
            JobState::Failed => &mut counts.failed,
            JobState::Cancelled => &mut counts.cancelled,
            JobState::Interrupted => &mut counts.interrupted,
        };
        *n += 1;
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

impl JobRecord {
    /// The record of a job just submitted for study `plan` (its id fresh).
    pub fn queued(plan: &crate::service::studies::Plan) -> Self {
        let cost = plan.cost();
        let study_id = plan.id();
        JobRecord {
            id: new_job_id(&study_id),
            kind: plan.kind(),
            study_id,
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
        }
    }

    /// The status clients see: the record, with the live count of events done and the time
    /// spent so far while running (`live`: events done, seconds running).
    pub fn status(self, live: Option<(usize, f64)>) -> JobStatus {
        let running = self.state == JobState::Running;
        let (done, elapsed) = match live {
            Some(live) if running => live,
            _ => (self.events_done, self.elapsed_s),
        };
        let expected = self.events_expected.max(1);
        let fraction =
            if self.state == JobState::Succeeded { 1.0 } else { (done as f64 / expected as f64).min(1.0) };
        let estimated_remaining_s = (running && done > 0)
            .then(|| elapsed * (self.events_expected.saturating_sub(done)) as f64 / done as f64);
        JobStatus {
            url: format!("/v1/jobs/{}", self.id),
            result_url: (self.state == JobState::Succeeded).then(|| format!("/v1/jobs/{}/result", self.id)),
            id: self.id,
            kind: self.kind,
            study_id: self.study_id,
            state: self.state,
            created_unix_s: self.created_unix_s,
            started_unix_s: self.started_unix_s,
            finished_unix_s: self.finished_unix_s,
            progress: JobProgress {
                events_done: done,
                events_expected: self.events_expected,
                events_max: self.events_max,
                fraction,
                elapsed_s: elapsed,
                estimated_remaining_s,
            },
            error: self.error,
        }
    }

    /// Ends the job in `state` (with `error` when it failed), now.
    pub fn finish(&mut self, state: JobState, error: Option<JobError>) {
        let now = now_unix_s();
        // A job ended from outside its run (cancelled) has no measured time: the wall clock's.
        if let (Some(started), true) = (self.started_unix_s, self.elapsed_s == 0.0) {
            self.elapsed_s = (now - started).max(0.0);
        }
        self.state = state;
        self.error = error;
        self.finished_unix_s = Some(now);
    }
}

impl JobError {
    /// The summary of the problem a failed job's study would have been answered with.
    pub fn of(problem: &crate::service::problem::ApiError) -> Self {
        JobError {
            status: problem.status.as_u16(),
            title: problem.problem.title.clone(),
            detail: problem.problem.detail.clone(),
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
    pub(crate) fn expired(&self, mut finished: Vec<(String, f64, u64)>, now: f64) -> Vec<String> {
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

/// Now, in seconds since the Unix epoch.
pub(crate) fn now_unix_s() -> f64 {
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
pub(crate) fn new_job_id(study_id: &str) -> String {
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
