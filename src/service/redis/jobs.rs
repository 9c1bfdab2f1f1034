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
use crate::service::studies::{StudyPool, StudyRequest, WorkLimits};
use crate::studies::chunks;

/// Creates a job unless `jobs:active` already holds `max_active`. If another job of the same
/// study is queued or running (its id in the study's `leader` key), the new job *follows* it:
/// no chunks of its own, it ends with the leader (see [`RedisJobs::settle_followers`]).
/// Otherwise it leads: the study's key names it, and its chunks go on the stream, all at once.
/// Returns `{active jobs (negated if refused), the leader followed or ''}`.
const SUBMIT: &str = r#"
local active = redis.call('SCARD', KEYS[1])
if active >= tonumber(ARGV[1]) then return {-active, ''} end
redis.call('SADD', KEYS[1], ARGV[2])
local leader = redis.call('GET', KEYS[4])
if leader then
  local state = redis.call('HGET', ARGV[7] .. leader, 'state')
  if state == 'queued' or state == 'running' then
    redis.call('HSET', KEYS[2], 'state', ARGV[3], 'record', ARGV[4], 'spec', ARGV[5], 'chunks', 0, 'leader', leader)
    redis.call('SADD', ARGV[7] .. leader .. ':followers', ARGV[2])
    return {active + 1, leader}
  end
end
redis.call('SET', KEYS[4], ARGV[2])
redis.call('HSET', KEYS[2], 'state', ARGV[3], 'record', ARGV[4], 'spec', ARGV[5], 'chunks', ARGV[6])
local i = 8
local chunk = 0
while ARGV[i] do
  redis.call('XADD', KEYS[3], '*', 'job', ARGV[2], 'chunk', chunk, 'start', ARGV[i], 'end', ARGV[i + 1])
  chunk = chunk + 1
  i = i + 2
end
return {active + 1, ''}
"#;

/// Makes follower `ARGV[1]` the leader of its study (its leader was deleted): its `ARGV[2]`
/// chunks (ranges from ARGV[4]; ARGV[3] is the prefix of job keys) go on the stream, the study's key names it, the other followers (KEYS[4])
/// follow it. Returns 0 if the job is gone, has ended, or leads already.
const PROMOTE: &str = r#"
local state = redis.call('HGET', KEYS[1], 'state')
if state ~= 'queued' and state ~= 'running' then return 0 end
-- Promoted already (two replicas settling the same deleted leader): nothing to do.
if not redis.call('HGET', KEYS[1], 'leader') then return 0 end
redis.call('HDEL', KEYS[1], 'leader')
redis.call('HSET', KEYS[1], 'chunks', ARGV[2])
redis.call('SET', KEYS[2], ARGV[1])
for chunk = 0, tonumber(ARGV[2]) - 1 do
  local i = 4 + 2 * chunk
  redis.call('XADD', KEYS[3], '*', 'job', ARGV[1], 'chunk', chunk, 'start', ARGV[i], 'end', ARGV[i + 1])
end
for _, other in ipairs(redis.call('SMEMBERS', KEYS[4])) do
  if other ~= ARGV[1] then
    redis.call('HSET', ARGV[3] .. other, 'leader', ARGV[1])
    redis.call('SADD', KEYS[1] .. ':followers', other)
  end
end
return 1
"#;

/// Moves a job to a new state if it is in one of the states given (comma-separated in
/// ARGV[1]): the new state and record; a final state also leaves `jobs:active` for
/// `jobs:finished`, and the study's `leader` key (KEYS[4]) if it named this job. Returns 1 if
/// it moved, 0 if not (missing, or in another state).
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
  if redis.call('GET', KEYS[4]) == ARGV[5] then redis.call('DEL', KEYS[4]) end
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
    pub(super) work_limits: WorkLimits,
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
        work_limits: WorkLimits,
    ) -> RedisJobs {
        RedisJobs(Arc::new(Inner {
            stream: shared.key(&["chunks"]),
            shared,
            pool,
            cache,
            metrics,
            work_limits,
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
            .key(self.leader_key(&record.study_id))
            .arg(from)
            .arg(state_name(record.state))
            .arg(serde_json::to_string(record).expect("a record serialises"))
            .arg(finished)
            .arg(&record.id);
        let moved: i64 = self.shared.run("jobs", &invocation).await.map_err(|_| self.unavailable())?;
        Ok(moved == 1)
    }

    /// The key naming the job that computes study `study_id` for every job of that study.
    fn leader_key(&self, study_id: &str) -> String {
        self.shared.key(&["study", study_id, "leader"])
    }

    /// The record of job `id`, the events done over its chunks, and the job it follows (if it
    /// is a follower).
    async fn stored(&self, id: &str) -> Result<Option<(JobRecord, usize, Option<String>)>, ApiError> {
        let [progress, ..] = self.keys_of(id);
        let mut pipe = redis::pipe();
        pipe.cmd("HMGET").arg(self.job_key(id)).arg("record").arg("leader").cmd("HVALS").arg(progress);
        let ((record, leader), done): ((Option<String>, Option<String>), Vec<u64>) =
            self.shared.run("jobs", &pipe).await.map_err(|_| self.unavailable())?;
        let Some(record) = record else { return Ok(None) };
        let record: JobRecord = serde_json::from_str(&record)
            .map_err(|e| ApiError::internal(format!("job {id}: its stored record does not parse: {e}")))?;
        Ok(Some((record, done.iter().sum::<u64>() as usize, leader)))
    }

    /// The record of job `id` as clients see it, and the events done: a follower's are its
    /// leader's, and it runs while its leader runs.
    pub(super) async fn record(&self, id: &str) -> Result<Option<(JobRecord, usize)>, ApiError> {
        let Some((mut record, done, leader)) = self.stored(id).await? else { return Ok(None) };
        let Some(leader) = leader.filter(|_| !record.state.is_final()) else {
            return Ok(Some((record, done)));
        };
        let Some((lead, lead_done, _)) = self.stored(&leader).await? else { return Ok(Some((record, done))) };
        if lead.state.is_final() {
            // The leader ended but its followers were not settled (its replica died between
            // the two steps): settle them now, and read this one again.
            self.settle_followers(&lead).await?;
            return Ok(self.stored(id).await?.map(|(record, done, _)| (record, done)));
        }
        if lead.state == JobState::Running {
            record.state = JobState::Running;
            record.started_unix_s = lead.started_unix_s;
        }
        Ok(Some((record, lead_done)))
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
            self.settle_followers(record).await?;
        }
        let _ = self.prune().await;
        Ok(moved)
    }

    /// The jobs following `leader`, which has just ended: they succeed with its result or
    /// fail with its error; if it was cancelled (deleted), the first of them that is still
    /// waiting takes over and computes the study, the others follow it.
    pub(super) async fn settle_followers(&self, leader: &JobRecord) -> Result<(), ApiError> {
        let followers_key = format!("{}:followers", self.job_key(&leader.id));
        let followers: Vec<String> = self
            .shared
            .run("jobs", &redis::cmd("SMEMBERS").arg(&followers_key).to_owned())
            .await
            .map_err(|_| self.unavailable())?;
        if followers.is_empty() {
            return Ok(());
        }
        let result: Option<Vec<u8>> = if leader.state == JobState::Succeeded {
            let [_, _, result, _] = self.keys_of(&leader.id);
            self.shared
                .run("jobs", &redis::cmd("GET").arg(result).to_owned())
                .await
                .map_err(|_| self.unavailable())?
        } else {
            None
        };
        for (i, id) in followers.iter().enumerate() {
            let Some((mut record, _, _)) = self.stored(id).await? else { continue };
            if record.state.is_final() {
                continue;
            }
            match (leader.state, &result) {
                (JobState::Succeeded, Some(json)) => {
                    let [_, _, result_key, _] = self.keys_of(id);
                    let _: () = self
                        .shared
                        .run("jobs", &redis::cmd("SET").arg(result_key).arg(json.as_slice()).to_owned())
                        .await
                        .map_err(|_| self.unavailable())?;
                    record.events_done = leader.events_done;
                    record.started_unix_s = leader.started_unix_s;
                    record.elapsed_s = leader.elapsed_s;
                    record.result_bytes = Some(json.len() as u64);
                    record.finish(JobState::Succeeded, None);
                }
                (JobState::Failed, _) => {
                    record.events_done = leader.events_done;
                    record.finish(JobState::Failed, leader.error.clone());
                }
                _ => {
                    // The leader was deleted (or its result is gone): this follower leads now.
                    self.promote(id, &followers_key, &followers[i..]).await?;
                    break;
                }
            }
            self.transition(&[JobState::Queued, JobState::Running], &record).await?;
        }
        let _: Result<(), _> =
            self.shared.run("jobs", &redis::cmd("DEL").arg(&followers_key).to_owned()).await;
        Ok(())
    }

    /// Makes follower `id` compute its study (see [`PROMOTE`]); `others` follow it.
    async fn promote(&self, id: &str, followers_key: &str, others: &[String]) -> Result<(), ApiError> {
        let Some((record, _, _)) = self.stored(id).await? else { return Ok(()) };
        let (_, spec, _): (Option<String>, Option<String>, Option<String>) = self
            .shared
            .run(
                "jobs",
                &redis::cmd("HMGET").arg(self.job_key(id)).arg("record").arg("spec").arg("chunks").to_owned(),
            )
            .await
            .map_err(|_| self.unavailable())?;
        let request: StudyRequest = serde_json::from_str(spec.as_deref().unwrap_or(""))
            .map_err(|e| ApiError::internal(format!("job {id}: its stored study does not parse: {e}")))?;
        let plan = request.normalise(&self.work_limits).map_err(ApiError::invalid_case)?;
        let ranges = chunks(&plan.unit_costs(), self.shared.settings.chunk_events);
        let script = redis::Script::new(PROMOTE);
        let mut invocation = script.key(self.job_key(id));
        invocation.key(self.leader_key(&record.study_id)).key(self.stream.clone()).key(followers_key);
        invocation.arg(id).arg(ranges.len()).arg(self.job_key(""));
        for range in &ranges {
            invocation.arg(range.start).arg(range.end);
        }
        let _: i64 = self.shared.run("jobs", &invocation).await.map_err(|_| self.unavailable())?;
        tracing::info!(job = %id, followers = others.len() - 1, chunks = ranges.len(), "job takes over the study of a deleted job");
        Ok(())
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
                .key(self.leader_key(&record.study_id))
                .arg(self.settings.max_active)
                .arg(&record.id)
                .arg(state_name(record.state))
                .arg(serde_json::to_string(&record).expect("a record serialises"))
                .arg(serde_json::to_string(&spec.request).expect("a request serialises"))
                .arg(ranges.len())
                .arg(self.job_key(""));
            for range in &ranges {
                invocation.arg(range.start).arg(range.end);
            }
            let (active, leader): (i64, String) =
                self.shared.run("jobs", &invocation).await.map_err(|_| self.unavailable())?;
            if active < 0 {
                return Err(too_many_jobs((-active) as usize, self.settings.retry_after_s));
            }
            if leader.is_empty() {
                tracing::info!(job = %record.id, study = %record.study_id, chunks = ranges.len(), "job queued");
            } else {
                tracing::info!(job = %record.id, study = %record.study_id, %leader, "job follows the job computing its study");
            }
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
                if self.transition(&[JobState::Queued, JobState::Running], &record).await? {
                    // Its followers are not cancelled with it: one of them computes the study.
                    self.settle_followers(&record).await?;
                }
            }
            if let Some((_, _, Some(leader))) = self.stored(id).await? {
                let followers = format!("{}:followers", self.job_key(&leader));
                let _: () = self
                    .shared
                    .run("jobs", &redis::cmd("SREM").arg(followers).arg(id).to_owned())
                    .await
                    .map_err(|_| self.unavailable())?;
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
