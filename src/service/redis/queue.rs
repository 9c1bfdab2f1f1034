//! The work queue of jobs' chunks: a Redis Stream with one consumer group that every
//! replica reads.
//!
//! Why Streams with a consumer group: it is Redis's own reliable queue. `XREADGROUP` hands
//! each entry to one consumer and keeps it *pending* until that consumer `XACK`s it; a
//! pending entry whose consumer stops touching it (idle for `redis.visibility_timeout_s`) is
//! taken over by another with `XAUTOCLAIM`. So a chunk is never lost with a replica, and
//! never handed to two live replicas at once; no protocol of our own runs between replicas.
//!
//! A job's chunks are entries `{job, chunk, start, end}` (a range of the study's units, see
//! [`crate::studies::units`]), all added with the job itself. A worker:
//! 1. takes an entry (a reclaimed stale one first, at most every half visibility timeout);
//! 2. checks the job still runs, checks its study again from the stored request (same id, or
//!    the job fails: replicas of different versions must not mix), marks it running;
//! 3. runs the range on this replica's job pool, meanwhile writing its progress, touching the
//!    entry (a heartbeat: `XCLAIM … JUSTID` resets its idle time) and cancelling it if the
//!    job is deleted or has ended (another chunk failed);
//! 4. writes the outputs, and whoever writes the last chunk's outputs assembles the result
//!    (every output is there, in order: the one-process result to the bit) and ends the job;
//! 5. acknowledges and deletes the entry.
//!
//! A chunk may run twice (its worker was too slow to heartbeat, or died after writing): the
//! outputs are the same, each write replaces the last, and only one assembly can end the job.

use std::sync::Arc;
use std::time::{Duration, Instant};

use redis::streams::{StreamAutoClaimReply, StreamId, StreamReadReply};

use super::jobs::{elapsed_of, failed, RedisJobs};
use super::Shared;
use crate::service::jobs::{JobRecord, JobState};
use crate::service::problem::ApiError;
use crate::service::studies::{Counted, Plan, PlanUnit, RunError, StudyRequest};
use crate::studies::{Progress, StudyError};

/// The consumer group of every replica.
const GROUP: &str = "workers";
/// How long a worker's read waits for an entry before it looks again.
const BLOCK: Duration = Duration::from_millis(1000);
/// How often a running chunk writes its progress and checks its job.
const TICK: Duration = Duration::from_millis(200);

/// The queue as one replica reads it.
struct Queue {
    /// The stream's key.
    stream: String,
    /// This replica's consumer name (unique per process).
    consumer: String,
}

/// What a worker needs to know of a chunk's job.
struct ChunkJob {
    record: JobRecord,
    spec: String,
    chunks: usize,
}

/// The job of `chunk`, unless it is gone or has ended.
async fn job_of(jobs: &RedisJobs, chunk: &Chunk) -> redis::RedisResult<Option<ChunkJob>> {
    let mut cmd = redis::cmd("HMGET");
    cmd.arg(jobs.job_key(&chunk.job)).arg("record").arg("spec").arg("chunks");
    let (record, spec, chunks): (Option<String>, Option<String>, Option<usize>) =
        jobs.shared.run("queue", &cmd).await?;
    let (Some(record), Some(spec), Some(chunks)) = (record, spec, chunks) else { return Ok(None) };
    let Ok(record) = serde_json::from_str::<JobRecord>(&record) else { return Ok(None) };
    Ok((!record.state.is_final()).then_some(ChunkJob { record, spec, chunks }))
}

/// Starts `workers` workers of this replica taking chunks from the queue onto the job pool,
/// until the server stops.
pub async fn start(jobs: &RedisJobs, workers: usize) {
    let host = std::env::var("HOSTNAME").unwrap_or_else(|_| "replica".into());
    let nonce = crate::service::jobs::record::now_unix_s().to_bits() % 1_000_000;
    let queue = Arc::new(Queue {
        stream: jobs.stream.clone(),
        consumer: format!("{host}-{}-{nonce}", std::process::id()),
    });
    queue.ensure_group(&jobs.shared).await;
    for worker in 0..workers.max(1) {
        tokio::spawn(work(jobs.clone(), queue.clone(), worker));
    }
}

/// One entry: a range of a job's units.
#[derive(Debug, Clone)]
pub struct Chunk {
    /// The stream entry's id.
    pub entry: String,
    pub job: String,
    pub index: usize,
    pub start: usize,
    pub end: usize,
}

impl Chunk {
    fn of(entry: &StreamId) -> Option<Chunk> {
        Some(Chunk {
            entry: entry.id.clone(),
            job: entry.get("job")?,
            index: entry.get("chunk")?,
            start: entry.get("start")?,
            end: entry.get("end")?,
        })
    }
}

impl Queue {
    /// Creates the consumer group (and the stream) unless it exists.
    pub async fn ensure_group(&self, shared: &Shared) {
        let mut cmd = redis::cmd("XGROUP");
        cmd.arg("CREATE").arg(&self.stream).arg(GROUP).arg("0").arg("MKSTREAM");
        match shared.run::<()>("queue", &cmd).await {
            Ok(()) => {}
            Err(e) if e.code() == Some("BUSYGROUP") => {}
            Err(e) => tracing::warn!(error = %e, "could not create the work queue's consumer group"),
        }
    }
}

/// One worker of this replica: takes chunks until the server stops.
async fn work(jobs: RedisJobs, queue: Arc<Queue>, worker: usize) {
    let visibility = Duration::from_secs(jobs.shared.settings.visibility_timeout_s);
    let mut reads = None;
    let mut last_claim: Option<Instant> = None;
    let mut backoff = Duration::from_millis(100);
    while !jobs.stopping() {
        let conn = match &mut reads {
            Some(conn) => conn,
            None => match jobs.shared.blocking_connection(BLOCK).await {
                Ok(conn) => reads.insert(conn),
                Err(_) => {
                    tokio::time::sleep(backoff).await;
                    backoff = (backoff * 2).min(Duration::from_secs(2));
                    continue;
                }
            },
        };
        let claim_due = last_claim.is_none_or(|at| at.elapsed() >= visibility / 2);
        let taken = if claim_due {
            last_claim = Some(Instant::now());
            reclaim(&jobs, &queue, visibility).await
        } else {
            Ok(None)
        };
        let taken = match taken {
            Ok(Some(chunk)) => Ok(Some(chunk)),
            Ok(None) => read(&queue, conn).await,
            Err(e) => Err(e),
        };
        match taken {
            Ok(Some(chunk)) => {
                backoff = Duration::from_millis(100);
                tracing::debug!(worker, job = %chunk.job, chunk = chunk.index, "chunk taken");
                run_chunk(&jobs, &queue, chunk).await;
            }
            Ok(None) => backoff = Duration::from_millis(100),
            Err(e) => {
                jobs.shared.record(!super::is_unreachable(&e), "queue");
                if e.code() == Some("NOGROUP") {
                    // Redis lost its data (no persistence): the group is made again.
                    queue.ensure_group(&jobs.shared).await;
                }
                tokio::time::sleep(backoff).await;
                backoff = (backoff * 2).min(Duration::from_secs(2));
            }
        }
    }
}

/// The next new entry for this replica, waiting at most [`BLOCK`].
async fn read(queue: &Queue, conn: &mut redis::aio::ConnectionManager) -> redis::RedisResult<Option<Chunk>> {
    let mut cmd = redis::cmd("XREADGROUP");
    cmd.arg("GROUP").arg(GROUP).arg(&queue.consumer).arg("COUNT").arg(1);
    cmd.arg("BLOCK").arg(BLOCK.as_millis() as u64).arg("STREAMS").arg(&queue.stream).arg(">");
    let reply: Option<StreamReadReply> = cmd.query_async(conn).await?;
    Ok(take_first(reply.into_iter().flat_map(|r| r.keys).flat_map(|k| k.ids)))
}

/// An entry another consumer took but has not touched for `visibility`, now this one's.
async fn reclaim(jobs: &RedisJobs, queue: &Queue, visibility: Duration) -> redis::RedisResult<Option<Chunk>> {
    let mut cmd = redis::cmd("XAUTOCLAIM");
    cmd.arg(&queue.stream).arg(GROUP).arg(&queue.consumer).arg(visibility.as_millis() as u64);
    cmd.arg("0-0").arg("COUNT").arg(1);
    let reply: StreamAutoClaimReply = jobs.shared.run("queue", &cmd).await?;
    let chunk = take_first(reply.claimed.into_iter());
    if let Some(chunk) = &chunk {
        tracing::warn!(job = %chunk.job, chunk = chunk.index, "took over a chunk whose replica stopped answering");
    }
    Ok(chunk)
}

fn take_first(mut entries: impl Iterator<Item = StreamId>) -> Option<Chunk> {
    let entry = entries.next()?;
    Some(Chunk::of(&entry).unwrap_or(Chunk {
        // A malformed entry: acknowledged and dropped by `run_chunk` (no such job).
        entry: entry.id,
        job: String::new(),
        index: 0,
        start: 0,
        end: 0,
    }))
}

/// Acknowledges and deletes `chunk`'s entry: done with, here or for good.
async fn done_with(jobs: &RedisJobs, chunk: &Chunk) {
    let mut pipe = redis::pipe();
    pipe.cmd("XACK").arg(&jobs.stream).arg(GROUP).arg(&chunk.entry).ignore();
    pipe.cmd("XDEL").arg(&jobs.stream).arg(&chunk.entry).ignore();
    let _: Result<(), _> = jobs.shared.run("queue", &pipe).await;
}

/// The plan of a job, checked again from its stored request: it must be the study the job was
/// accepted for.
fn plan_of(jobs: &RedisJobs, spec: &str, study_id: &str) -> Result<Plan, ApiError> {
    let request: StudyRequest = serde_json::from_str(spec)
        .map_err(|e| ApiError::internal(format!("a job's stored study does not parse here: {e}")))?;
    let plan = request.normalise(&jobs.work_limits).map_err(ApiError::invalid_case)?;
    if plan.id() != study_id {
        return Err(ApiError::internal(
            "a replica of another engine version or other study limits took this job's chunk; \
             run every replica of a deployment at the same version and settings",
        ));
    }
    Ok(plan)
}

async fn run_chunk(jobs: &RedisJobs, queue: &Queue, chunk: Chunk) {
    let mut job = match job_of(jobs, &chunk).await {
        Ok(Some(job)) => job,
        Ok(None) => return done_with(jobs, &chunk).await, // deleted, ended, or malformed
        Err(_) => return, // Redis away: the entry stays pending and is taken again later
    };
    let plan = match plan_of(jobs, &job.spec, &job.record.study_id) {
        Ok(plan) => Arc::new(plan),
        Err(problem) => {
            let _ = jobs.finish(&failed(job.record, &problem, 0)).await;
            return done_with(jobs, &chunk).await;
        }
    };
    if job.record.state == JobState::Queued {
        job.record.state = JobState::Running;
        job.record.started_unix_s = Some(crate::service::jobs::record::now_unix_s());
        if !matches!(jobs.transition(&[JobState::Queued], &job.record).await, Ok(true)) {
            // Another chunk's replica marked it running first: its start time is the job's.
            match job_of(jobs, &chunk).await {
                Ok(Some(fresh)) => job = fresh,
                Ok(None) => return done_with(jobs, &chunk).await,
                Err(_) => return,
            }
        }
    }
    let permit = jobs.pool.wait_for_slot().await;
    let progress = Arc::new(Progress::new());
    let range = chunk.start..chunk.end;
    let run =
        jobs.pool.run_work(plan.clone(), progress.clone(), permit, Counted::Chunk, move |plan, events| {
            plan.run_units(range, events)
        });
    tokio::pin!(run);
    let [progress_key, outputs_key, result_key, _] = jobs.keys_of(&chunk.job);
    let visibility = Duration::from_secs(jobs.shared.settings.visibility_timeout_s);
    let mut ticks = tokio::time::interval(TICK);
    let mut touched = Instant::now();
    let outcome = loop {
        tokio::select! {
            out = &mut run => break out,
            _ = ticks.tick() => {
                if jobs.stopping() {
                    progress.cancel();
                }
                let mut pipe = redis::pipe();
                pipe.cmd("HSET").arg(&progress_key).arg(chunk.index).arg(progress.events_done()).ignore();
                pipe.cmd("HGET").arg(jobs.job_key(&chunk.job)).arg("state");
                if touched.elapsed() >= visibility / 3 {
                    touched = Instant::now();
                    pipe.cmd("XCLAIM").arg(&queue.stream).arg(GROUP).arg(&queue.consumer)
                        .arg(0).arg(&chunk.entry).arg("JUSTID").ignore();
                }
                if let Ok((state,)) = jobs.shared.run::<(Option<String>,)>("queue", &pipe).await {
                    // Deleted, or ended by another chunk's failure: stop before the next event.
                    if !matches!(state.as_deref(), Some("queued" | "running")) {
                        progress.cancel();
                    }
                }
            }
        }
    };
    let outputs = match outcome {
        Ok(outputs) => outputs,
        Err(RunError::Study(StudyError::Cancelled { .. })) => {
            if !jobs.stopping() {
                done_with(jobs, &chunk).await; // the job is gone
            }
            return; // stopping: left pending, another replica takes it
        }
        Err(e) => {
            let done = progress.events_done();
            let _ = jobs.finish(&failed(job.record, &e.into_problem(), done)).await;
            return done_with(jobs, &chunk).await;
        }
    };
    // The outputs, then how many chunks have theirs: the one that completes the set assembles.
    let json = serde_json::to_vec(&outputs).expect("unit outputs serialise");
    let mut pipe = redis::pipe();
    pipe.atomic();
    pipe.cmd("HSET").arg(&progress_key).arg(chunk.index).arg(progress.events_done()).ignore();
    pipe.cmd("HSET").arg(&outputs_key).arg(chunk.index).arg(json).ignore();
    pipe.cmd("HLEN").arg(&outputs_key);
    let written = retry(jobs, || async { jobs.shared.run::<(usize,)>("queue", &pipe).await }).await;
    let Some((complete,)) = written else { return }; // Redis away too long: taken again later
    if complete == job.chunks {
        assemble(jobs, &chunk, plan, (&outputs_key, &progress_key, &result_key)).await;
    }
    done_with(jobs, &chunk).await;
}

/// Assembles the result of `chunk`'s job from every chunk's outputs and ends the job.
async fn assemble(
    jobs: &RedisJobs,
    chunk: &Chunk,
    plan: Arc<Plan>,
    (outputs_key, progress_key, result_key): (&str, &str, &str),
) {
    let read = retry(jobs, || async {
        let mut pipe = redis::pipe();
        pipe.cmd("HGETALL").arg(outputs_key).cmd("HVALS").arg(progress_key);
        jobs.shared.run::<(Vec<(usize, Vec<u8>)>, Vec<u64>)>("queue", &pipe).await
    })
    .await;
    let Some((mut parts, done)) = read else { return };
    let done = done.iter().sum::<u64>() as usize;
    let Ok(Some(job)) = job_of(jobs, chunk).await else { return };
    parts.sort_by_key(|(index, _)| *index);
    let mut outputs = Vec::new();
    for (_, part) in &parts {
        match serde_json::from_slice::<Vec<PlanUnit>>(part) {
            Ok(part) => outputs.extend(part),
            Err(e) => {
                let problem = ApiError::internal(format!("a chunk's stored outputs do not parse: {e}"));
                let _ = jobs.finish(&failed(job.record, &problem, done)).await;
                return;
            }
        }
    }
    let study_id = job.record.study_id.clone();
    // Assembly is a few table copies: on a blocking thread all the same, never on a worker.
    let assembled = tokio::task::spawn_blocking(move || plan.assemble_json(outputs)).await;
    let json = match assembled {
        Ok(Ok(json)) => json,
        Ok(Err(mismatch)) => {
            let _ = jobs.finish(&failed(job.record, &ApiError::internal(mismatch.to_string()), done)).await;
            return;
        }
        Err(e) => {
            let problem = ApiError::internal(format!("assembling the result failed: {e}"));
            let _ = jobs.finish(&failed(job.record, &problem, done)).await;
            return;
        }
    };
    // The result first, then the record that points to it: a record never says "succeeded"
    // before its result can be read.
    let stored = retry(jobs, || async {
        jobs.shared.run::<()>("queue", &redis::cmd("SET").arg(result_key).arg(json.as_ref()).to_owned()).await
    })
    .await;
    if stored.is_none() {
        return;
    }
    jobs.cache.insert(study_id, json.clone()).await;
    let mut record = job.record;
    record.events_done = done;
    record.elapsed_s = elapsed_of(&record);
    record.result_bytes = Some(json.len() as u64);
    record.finish(JobState::Succeeded, None);
    if let Ok(true) = jobs.finish(&record).await {
        let _: Result<(), _> = jobs.shared.run("queue", &redis::cmd("DEL").arg(outputs_key).to_owned()).await;
        tracing::info!(job = %record.id, events = done, "job succeeded");
    }
}

/// `op` until it succeeds, for at most the visibility timeout (after which another replica
/// takes the chunk over anyway); `None` if it never did.
async fn retry<T, F, Fut>(jobs: &RedisJobs, mut op: F) -> Option<T>
where
    F: FnMut() -> Fut,
    Fut: std::future::Future<Output = redis::RedisResult<T>>,
{
    let deadline = Instant::now() + Duration::from_secs(jobs.shared.settings.visibility_timeout_s);
    let mut wait = Duration::from_millis(100);
    loop {
        match op().await {
            Ok(value) => return Some(value),
            Err(e) if Instant::now() >= deadline || jobs.stopping() => {
                tracing::warn!(error = %e, "giving up on a write to the shared store; the chunk will be taken again");
                return None;
            }
            Err(_) => {
                tokio::time::sleep(wait).await;
                wait = (wait * 2).min(Duration::from_secs(1));
            }
        }
    }
}
