//! Jobs in Redis: any replica answers for any job, with the live progress of whichever
//! replicas compute it, and a job outlives the replica that accepted it.
//!
//! Keys, under the prefix:
//! * `job:<id>` — a hash: `state`, `record` (the [`JobRecord`] JSON), `spec` (the study
//!   request, for the replicas that take its chunks), `chunks` (their number);
//! * `job:<id>:progress` — a hash, chunk → events done (the job's progress is the sum);
//! * `job:<id>:outputs` — a hash, chunk → its units' outputs (JSON), until assembled;
//! * `job:<id>:result` — the result JSON;
//! * `jobs:active` — the set of queued and running jobs (bounded by `jobs.max_active`);
//! * `jobs:finished` — a hash, id → `[finished at, result bytes, state]`, for retention.
//!
//! Every change of state is one Lua script, so it is atomic across replicas: a job moves
//! only from the states it may move from (a chunk finishing after a `DELETE` writes
//! nothing), and a record is never half-written.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use bytes::Bytes;
use serde::{Deserialize, Serialize};

use super::Shared;
use crate::service::cache::{BoxFuture, ResultCache};
use crate::service::config::JobSettings;
use crate::service::jobs::record::now_unix_s;
use crate::service::jobs::{
    too_many_jobs, JobError, JobRecord, JobResult, JobSpec, JobState, JobStatus, Jobs, Retention,
};
use crate::service::metrics::{JobCounts, Metrics, StudyLabels};
use crate::service::problem::ApiError;
use crate::service::studies::StudyPool;
use crate::studies::{chunks, StudyLimits};

/// Creates a job unless `jobs:active` already holds `max_active`: the record, its spec and
/// one stream entry per chunk, at once. Returns the number of active jobs, negated if
/// refused.
const SUBMIT: &str = r#"
local active = redis.call('SCARD', KEYS[1])
if active >= tonumber(ARGV[1]) then return -active end
redis.call('SADD', KEYS[1], ARGV[2])
redis.call('HSET', KEYS[2], 'state', ARGV[3], 'record', ARGV[4], 'spec', ARGV[5], 'chunks', ARGV[6])
local i = 7
local chunk = 0
while ARGV[i] do
  redis.call('XADD', KEYS[3], '*', 'job', ARGV[2], 'chunk', chunk, 'start', ARGV[i], 'end', ARGV[i + 1])
  chunk = chunk + 1
  i = i + 2
end
return active + 1
"#;

/// Moves a job to a new state if it is in one of the states given (comma-separated in
/// ARGV[1]): the new state and record; a final state also leaves `jobs:active` for
/// `jobs:finished`. Returns 1 if it moved, 0 if not (missing, or in another state).
const TRANSITION: &str = r#"
local state = redis.call('HGET', KEYS[1], 'state')
if not state then return 0 end
local allowed = false
for s in string.gmatch(ARGV[1], '[^,]+') do if s == state then allowed = true end end
if not allowed then return 0 end
redis.call('HSET', KEYS[1], 'state', ARGV[2], 'record', ARGV[3])
if ARGV[4] ~= '' then
  redis.call('SREM', KEYS[2], ARGV[5])
  redis.call('HSET', KEYS[3], ARGV[5], ARGV[4])
end
return 1
"#;

/// What `jobs:finished` holds per job: when it finished, its result's bytes, its state.
#[derive(Debug, Serialize, Deserialize)]
struct Finished(f64, u64, JobState);

/// The jobs of a deployment, in Redis (cheap to clone).
#[derive(Clone)]
pub struct RedisJobs(Arc<Inner>);

pub struct Inner {
    pub(super) shared: Shared,
    /// The job pool of this replica, on which it runs the chunks it takes.
    pub(super) pool: StudyPool,
    /// Where a succeeded job's result also goes.
    pub(super) cache: Arc<dyn ResultCache>,
    pub(super) metrics: Arc<Metrics>,
    /// To check a job's study again on the replica that takes its chunks.
    pub(super) study_limits: StudyLimits,
    pub(super) settings: JobSettings,
    retention: Retention,
    /// The key of the work queue's stream (see [`super::queue`]).
    pub(super) stream: String,
    /// Set when the server stops: this replica's workers take no more chunks.
    stopping: AtomicBool,
}

impl std::ops::Deref for RedisJobs {
    type Target = Inner;
    fn deref(&self) -> &Inner {
        &self.0
    }
}

impl RedisJobs {
    /// The shared jobs (the workers that compute them are started by
    /// [`super::queue::start`]).
    pub fn new(
        shared: Shared,
        settings: &JobSettings,
        pool: StudyPool,
        cache: Arc<dyn ResultCache>,
        metrics: Arc<Metrics>,
        study_limits: StudyLimits,
    ) -> RedisJobs {
        RedisJobs(Arc::new(Inner {
            stream: shared.key(&["chunks"]),
            shared,
            pool,
            cache,
            metrics,
            study_limits,
            settings: settings.clone(),
            retention: Retention::of(settings),
            stopping: AtomicBool::new(false),
        }))
    }

    /// Whether the server is stopping.
    pub(super) fn stopping(&self) -> bool {
        self.stopping.load(Ordering::Relaxed)
    }

    pub(super) fn job_key(&self, id: &str) -> String {
        self.shared.key(&["job", id])
    }

    pub(super) fn keys_of(&self, id: &str) -> [String; 4] {
        let job = self.job_key(id);
        [format!("{job}:progress"), format!("{job}:outputs"), format!("{job}:result"), job]
    }

    fn unavailable(&self) -> ApiError {
        ApiError::store_unavailable("jobs", self.shared.settings.retry_after_s)
    }

    /// Fails fast while Redis is known to be down.
    fn check_up(&self) -> Result<(), ApiError> {
        if self.shared.is_up() {
            Ok(())
        } else {
            Err(self.unavailable())
        }
    }

    /// Moves job `record.id` from one of `from` to `record.state` (see [`TRANSITION`]).
    pub(super) async fn transition(&self, from: &[JobState], record: &JobRecord) -> Result<bool, ApiError> {
        let from = from.iter().map(|s| state_name(*s)).collect::<Vec<_>>().join(",");
        let finished = if record.state.is_final() {
            let at = record.finished_unix_s.unwrap_or_else(now_unix_s);
            serde_json::to_string(&Finished(at, record.result_bytes.unwrap_or(0), record.state))
                .expect("serialises")
        } else {
            String::new()
        };
        let script = redis::Script::new(TRANSITION);
        let mut invocation = script.key(self.job_key(&record.id));
        invocation
            .key(self.shared.key(&["jobs", "active"]))
            .key(self.shared.key(&["jobs", "finished"]))
            .arg(from)
            .arg(state_name(record.state))
            .arg(serde_json::to_string(record).expect("a record serialises"))
            .arg(finished)
            .arg(&record.id);
        let moved: i64 = self.shared.run("jobs", &invocation).await.map_err(|_| self.unavailable())?;
        Ok(moved == 1)
    }

    /// The record of job `id` and the events done over its chunks.
    pub(super) async fn record(&self, id: &str) -> Result<Option<(JobRecord, usize)>, ApiError> {
        let [progress, ..] = self.keys_of(id);
        let mut pipe = redis::pipe();
        pipe.cmd("HGET").arg(self.job_key(id)).arg("record").cmd("HVALS").arg(progress);
        let (record, done): (Option<String>, Vec<u64>) =
            self.shared.run("jobs", &pipe).await.map_err(|_| self.unavailable())?;
        let Some(record) = record else { return Ok(None) };
        let record: JobRecord = serde_json::from_str(&record)
            .map_err(|e| ApiError::internal(format!("job {id}: its stored record does not parse: {e}")))?;
        Ok(Some((record, done.iter().sum::<u64>() as usize)))
    }

    /// Removes job `id` and everything it holds.
    async fn remove(&self, ids: &[String]) -> Result<(), ApiError> {
        if ids.is_empty() {
            return Ok(());
        }
        let mut pipe = redis::pipe();
        pipe.atomic();
        for id in ids {
            pipe.cmd("DEL").arg(&self.keys_of(id)[..]).ignore();
            pipe.cmd("SREM").arg(self.shared.key(&["jobs", "active"])).arg(id).ignore();
            pipe.cmd("HDEL").arg(self.shared.key(&["jobs", "finished"])).arg(id).ignore();
        }
        self.shared.run::<()>("jobs", &pipe).await.map_err(|_| self.unavailable())
    }

    /// Removes the finished jobs beyond the retention bounds (the same rule as the embedded
    /// store's).
    pub(super) async fn prune(&self) -> Result<(), ApiError> {
        let finished: HashMap<String, String> = self
            .shared
            .run("jobs", &redis::cmd("HGETALL").arg(self.shared.key(&["jobs", "finished"])).to_owned())
            .await
            .map_err(|_| self.unavailable())?;
        let finished = finished
            .into_iter()
            .filter_map(|(id, f)| {
                serde_json::from_str::<Finished>(&f).ok().map(|Finished(at, b, _)| (id, at, b))
            })
            .collect();
        let expired = self.retention.expired(finished, now_unix_s());
        if !expired.is_empty() {
            self.remove(&expired).await?;
            self.metrics.jobs_pruned.inc_by(expired.len() as u64);
            tracing::info!(jobs = expired.len(), "finished jobs removed by the retention bounds");
        }
        Ok(())
    }

    /// Ends job `record` (running or queued) in its final state; false if it had already
    /// ended or was deleted.
    /// The replica that ends a job counts its study in `studies{kind, outcome}` (its chunks
    /// are counted by the replicas that ran them, in `study_chunks`).
    pub(super) async fn finish(&self, record: &JobRecord) -> Result<bool, ApiError> {
        let moved = self.transition(&[JobState::Queued, JobState::Running], record).await?;
        if moved {
            let outcome = if record.state == JobState::Succeeded { "ok" } else { "failed" };
            self.metrics.studies.get_or_create(&StudyLabels { kind: record.kind.name(), outcome }).inc();
        }
        let _ = self.prune().await;
        Ok(moved)
    }
}

/// A state's name, as in documents.
fn state_name(state: JobState) -> &'static str {
    match state {
        JobState::Queued => "queued",
        JobState::Running => "running",
        JobState::Succeeded => "succeeded",
        JobState::Failed => "failed",
        JobState::Cancelled => "cancelled",
        JobState::Interrupted => "interrupted",
    }
}

/// Seconds a running job has run, by the clock of the replica asking.
pub(super) fn elapsed_of(record: &JobRecord) -> f64 {
    record.started_unix_s.map_or(0.0, |start| (now_unix_s() - start).max(0.0))
}

impl Jobs for RedisJobs {
    fn submit(&self, spec: JobSpec) -> BoxFuture<'_, Result<JobStatus, ApiError>> {
        Box::pin(async move {
            self.check_up()?;
            let _ = self.prune().await;
            let record = JobRecord::queued(&spec.plan);
            let ranges = chunks(&spec.plan.unit_costs(), self.shared.settings.chunk_events);
            let script = redis::Script::new(SUBMIT);
            let mut invocation = script.key(self.shared.key(&["jobs", "active"]));
            invocation
                .key(self.job_key(&record.id))
                .key(self.stream.clone())
                .arg(self.settings.max_active)
                .arg(&record.id)
                .arg(state_name(record.state))
                .arg(serde_json::to_string(&record).expect("a record serialises"))
                .arg(serde_json::to_string(&spec.request).expect("a request serialises"))
                .arg(ranges.len());
            for range in &ranges {
                invocation.arg(range.start).arg(range.end);
            }
            let active: i64 = self.shared.run("jobs", &invocation).await.map_err(|_| self.unavailable())?;
            if active < 0 {
                return Err(too_many_jobs((-active) as usize, self.settings.retry_after_s));
            }
            tracing::info!(job = %record.id, study = %record.study_id, chunks = ranges.len(), "job queued");
            Ok(record.status(None))
        })
    }

    fn status<'a>(&'a self, id: &'a str) -> BoxFuture<'a, Result<Option<JobStatus>, ApiError>> {
        Box::pin(async move {
            self.check_up()?;
            Ok(self.record(id).await?.map(|(record, done)| {
                let elapsed = elapsed_of(&record);
                record.status(Some((done, elapsed)))
            }))
        })
    }

    fn result<'a>(&'a self, id: &'a str) -> BoxFuture<'a, Result<Option<JobResult>, ApiError>> {
        Box::pin(async move {
            self.check_up()?;
            let Some((record, _)) = self.record(id).await? else { return Ok(None) };
            let json = if record.state == JobState::Succeeded {
                let [_, _, result, _] = self.keys_of(id);
                let json: Option<Vec<u8>> = self
                    .shared
                    .run("jobs", &redis::cmd("GET").arg(result).to_owned())
                    .await
                    .map_err(|_| self.unavailable())?;
                json.map(Bytes::from)
            } else {
                None
            };
            Ok(Some(JobResult { kind: record.kind, state: record.state, study_id: record.study_id, json }))
        })
    }

    /// Cancels job `id` if it has not finished (the replicas computing its chunks see its
    /// record go and stop before their next event), then removes it.
    fn delete<'a>(&'a self, id: &'a str) -> BoxFuture<'a, Result<Option<JobStatus>, ApiError>> {
        Box::pin(async move {
            self.check_up()?;
            let Some((mut record, done)) = self.record(id).await? else { return Ok(None) };
            if !record.state.is_final() {
                record.events_done = done;
                record.elapsed_s = elapsed_of(&record);
                record.finish(JobState::Cancelled, None);
                self.transition(&[JobState::Queued, JobState::Running], &record).await?;
            }
            self.remove(&[id.to_string()]).await?;
            Ok(Some(record.status(None)))
        })
    }

    fn counts(&self) -> BoxFuture<'_, JobCounts> {
        Box::pin(async move {
            let mut counts = JobCounts::default();
            if !self.shared.is_up() {
                return counts;
            }
            let active: Vec<String> = self
                .shared
                .run("jobs", &redis::cmd("SMEMBERS").arg(self.shared.key(&["jobs", "active"])).to_owned())
                .await
                .unwrap_or_default();
            let mut pipe = redis::pipe();
            for id in &active {
                pipe.cmd("HGET").arg(self.job_key(id)).arg("state");
            }
            let states: Vec<Option<String>> = if active.is_empty() {
                Vec::new()
            } else {
                self.shared.run("jobs", &pipe).await.unwrap_or_default()
            };
            for state in states.into_iter().flatten() {
                if let Ok(state) = serde_json::from_value::<JobState>(serde_json::Value::String(state)) {
                    state.count_in(&mut counts);
                }
            }
            let finished: Vec<String> = self
                .shared
                .run("jobs", &redis::cmd("HVALS").arg(self.shared.key(&["jobs", "finished"])).to_owned())
                .await
                .unwrap_or_default();
            for f in finished {
                if let Ok(Finished(_, _, state)) = serde_json::from_str(&f) {
                    state.count_in(&mut counts);
                }
            }
            counts
        })
    }

    /// Stops taking chunks and abandons the ones running here: they stay pending on the
    /// queue, and another replica takes them after the visibility timeout. Jobs are not
    /// interrupted: the other replicas finish them.
    fn shut_down(&self) -> BoxFuture<'_, ()> {
        Box::pin(async move { self.stopping.store(true, Ordering::Relaxed) })
    }
}

/// A job's failure as its record says it.
pub(super) fn failed(mut record: JobRecord, problem: &ApiError, done: usize) -> JobRecord {
    record.events_done = done;
    record.elapsed_s = elapsed_of(&record);
    record.finish(JobState::Failed, Some(JobError::of(problem)));
    record
}
