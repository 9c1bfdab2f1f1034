//! The embedded job store (the default, one process): records in memory and, with
//! `jobs.data_dir`, in a redb file ([`super::store`]) so that they outlive the process; each
//! job runs whole on this process's job pool (its own rayon threads, `jobs.max_running` jobs
//! at a time).
//!
//! **Retention.** Finished jobs are kept within the bounds of `[jobs]` ([`Retention`]),
//! checked at start-up, whenever a job is submitted and whenever one finishes; older ones are
//! removed from memory and from the store, so the data directory cannot grow without bound.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use bytes::Bytes;

use super::record::now_unix_s;
use super::store::{JobStore, Written};
use super::{too_many_jobs, JobError, JobRecord, JobResult, JobSpec, JobState, JobStatus, Jobs, Retention};
use crate::service::cache::{BoxFuture, ResultCache};
use crate::service::config::JobSettings;
use crate::service::metrics::{JobCounts, Metrics};
use crate::service::problem::ApiError;
use crate::service::studies::{Plan, RunError, StudyPool};
use crate::studies::{Progress, StudyError};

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

/// The jobs of this process (cheap to clone).
#[derive(Clone)]
pub struct EmbeddedJobs(Arc<Inner>);

pub struct Inner {
    jobs: Mutex<HashMap<String, Arc<Job>>>,
    pool: StudyPool,
    store: Option<JobStore>,
    /// Where a succeeded job's result also goes, so the same study POSTed later is a hit.
    cache: Arc<dyn ResultCache>,
    max_active: usize,
    retry_after_s: u64,
    retention: Retention,
    metrics: Arc<Metrics>,
    /// One lock per study being run by a job: identical jobs run one after the other, and each
    /// after the first finds the first's result in the cache (see [`EmbeddedJobs::run`]).
    studies: Mutex<HashMap<String, Arc<tokio::sync::Mutex<()>>>>,
}

impl std::ops::Deref for EmbeddedJobs {
    type Target = Inner;
    fn deref(&self) -> &Inner {
        &self.0
    }
}

impl EmbeddedJobs {
    /// The jobs of a server, run on `pool` (whose admission bound is `jobs.max_running`), at
    /// most `settings.max_active` queued or running; records kept in `store` when given.
    /// Jobs the store holds as queued or running (the previous process stopped under them)
    /// are recorded as interrupted; finished jobs beyond the retention bounds are removed.
    pub fn new(
        settings: &JobSettings,
        pool: StudyPool,
        cache: Arc<dyn ResultCache>,
        metrics: Arc<Metrics>,
        store: Option<JobStore>,
    ) -> Self {
        let mut jobs = HashMap::new();
        let mut interrupted = Vec::new();
        if let Some(store) = &store {
            for mut record in store.records() {
                if !record.state.is_final() {
                    record.finish(JobState::Interrupted, None);
                    interrupted.push(record.clone());
                }
                jobs.insert(record.id.clone(), Arc::new(Job::new(record)));
            }
        }
        let jobs = EmbeddedJobs(Arc::new(Inner {
            jobs: Mutex::new(jobs),
            pool,
            store,
            cache,
            max_active: settings.max_active,
            retry_after_s: settings.retry_after_s,
            retention: Retention::of(settings),
            metrics,
            studies: Mutex::new(HashMap::new()),
        }));
        let expired = jobs.expire();
        if let Some(store) = &jobs.store {
            store.apply_now(&interrupted, expired);
        }
        jobs
    }
}

impl Inner {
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
    fn counts_now(&self) -> JobCounts {
        let mut counts = JobCounts::default();
        for job in self.jobs.lock().expect("jobs lock").values() {
            job.record.lock().expect("job lock").state.count_in(&mut counts);
        }
        counts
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
    fn status_now(&self, id: &str) -> Option<JobStatus> {
        let job = self.get(id)?;
        let record = job.record.lock().expect("job lock").clone();
        let elapsed = job.started.lock().expect("job lock").map(|start| start.elapsed().as_secs_f64());
        Some(record.status(elapsed.map(|e| (job.progress.events_done(), e))))
    }
}

impl Jobs for EmbeddedJobs {
    fn submit(&self, spec: JobSpec) -> BoxFuture<'_, Result<JobStatus, ApiError>> {
        Box::pin(async move {
            let record = JobRecord::queued(&spec.plan);
            let id = record.id.clone();
            let job = Arc::new(Job::new(record.clone()));
            self.prune().committed().await;
            let written = {
                // Count and insert under one lock, so the bound holds under concurrent submissions.
                let mut map = self.jobs.lock().expect("jobs lock");
                let active =
                    map.values().filter(|j| !j.record.lock().expect("job lock").state.is_final()).count();
                if active >= self.max_active {
                    return Err(too_many_jobs(active, self.retry_after_s));
                }
                map.insert(id.clone(), job.clone());
                self.persist(&record)
            };
            // The id is answered only once its record is durable.
            written.committed().await;
            let jobs = self.clone();
            tokio::spawn(async move { jobs.run(job, spec.plan).await });
            Ok(self.status_now(&id).expect("just inserted"))
        })
    }

    fn status<'a>(&'a self, id: &'a str) -> BoxFuture<'a, Result<Option<JobStatus>, ApiError>> {
        Box::pin(async move { Ok(self.status_now(id)) })
    }

    /// The result, read from the store on a blocking thread when this process did not compute
    /// it.
    fn result<'a>(&'a self, id: &'a str) -> BoxFuture<'a, Result<Option<JobResult>, ApiError>> {
        Box::pin(async move {
            let Some(job) = self.get(id) else { return Ok(None) };
            let record = job.record.lock().expect("job lock").clone();
            let mut out =
                JobResult { kind: record.kind, state: record.state, study_id: record.study_id, json: None };
            if record.state != JobState::Succeeded {
                return Ok(Some(out));
            }
            let held = job.result.lock().expect("job lock").clone();
            out.json = match (held, &self.store) {
                (Some(json), _) => Some(json),
                (None, Some(store)) => {
                    let (store, id) = (store.clone(), id.to_string());
                    tokio::task::spawn_blocking(move || store.result(&id)).await.ok().flatten()
                }
                (None, None) => None,
            };
            Ok(Some(out))
        })
    }

    /// Deletes job `id`: a queued or running one is cancelled first (a running study stops
    /// before its next event, in the background), then the job is forgotten, in memory and in
    /// the store, so that its id answers 410 Gone from now on.
    fn delete<'a>(&'a self, id: &'a str) -> BoxFuture<'a, Result<Option<JobStatus>, ApiError>> {
        Box::pin(async move {
            let Some(job) = self.get(id) else { return Ok(None) };
            {
                let mut record = job.record.lock().expect("job lock");
                if !record.state.is_final() {
                    job.progress.cancel();
                    record.events_done = job.progress.events_done();
                    record.finish(JobState::Cancelled, None);
                }
            }
            let Some(status) = self.status_now(id) else { return Ok(None) };
            // No lock is held here (the map is locked before a job's record elsewhere, so
            // holding the record while taking the map could deadlock against `expire`). The
            // order of the store's queue is still right: `run` checks the state under the
            // record's lock before it stores a result, so either it stored it before the
            // critical section above (and the state we saw was final) or it sees `cancelled`
            // and writes nothing.
            self.jobs.lock().expect("jobs lock").remove(id);
            let written = match &self.store {
                Some(store) => store.remove(vec![id.to_string()]),
                None => Written::none(),
            };
            written.committed().await;
            Ok(Some(status))
        })
    }

    fn counts(&self) -> BoxFuture<'_, JobCounts> {
        Box::pin(async move { self.counts_now() })
    }

    /// Marks every queued or running job as interrupted and stops it (the process ends before
    /// they can finish); resolves once the store has the records.
    fn shut_down(&self) -> BoxFuture<'_, ()> {
        Box::pin(async move {
            let jobs: Vec<_> = self.jobs.lock().expect("jobs lock").values().cloned().collect();
            let mut writes = Vec::new();
            for job in jobs {
                let mut record = job.record.lock().expect("job lock");
                if !record.state.is_final() {
                    job.progress.cancel();
                    record.events_done = job.progress.events_done();
                    record.finish(JobState::Interrupted, None);
                    writes.push(self.persist(&record));
                }
            }
            for written in writes {
                written.committed().await;
            }
        })
    }
}

/// Where a job's result comes from: the cache (an identical job computed it), or the pool,
/// under a slot.
enum Source {
    Cached(Bytes),
    Slot(tokio::sync::OwnedSemaphorePermit),
}

impl EmbeddedJobs {
    async fn run(&self, job: Arc<Job>, plan: Arc<Plan>) {
        // Identical jobs one after the other: the same study queued twice (16 identical jobs
        // computed it 16 times) waits for the first, whose result is then the cache's, and
        // takes no slot of the pool.
        let study_id = plan.id();
        let study = {
            let mut studies = self.studies.lock().expect("studies lock");
            studies.entry(study_id.clone()).or_default().clone()
        };
        let computing = study.lock().await;
        let source = match self.cache.get(&study_id).await {
            Some(json) => Source::Cached(json),
            None => Source::Slot(self.pool.wait_for_slot().await),
        };
        self.run_locked(&job, plan, source).await;
        drop(computing);
        let mut studies = self.studies.lock().expect("studies lock");
        // (The map's reference and ours: no other job of this study waits.)
        if studies.get(&study_id).is_some_and(|s| Arc::ptr_eq(s, &study) && Arc::strong_count(s) == 2) {
            studies.remove(&study_id);
        }
    }

    /// [`EmbeddedJobs::run`] under its study's lock, from `source`.
    async fn run_locked(&self, job: &Arc<Job>, plan: Arc<Plan>, source: Source) {
        {
            let mut record = job.record.lock().expect("job lock");
            if record.state != JobState::Queued {
                return; // cancelled or interrupted while queued
            }
            record.state = JobState::Running;
            record.started_unix_s = Some(now_unix_s());
            *job.started.lock().expect("job lock") = Some(Instant::now());
            drop(self.persist(&record));
        }
        let study_id = plan.id();
        let (out, from_cache) = match source {
            Source::Cached(json) => (Ok(json), true),
            Source::Slot(permit) => (self.pool.run_admitted(plan, job.progress.clone(), permit).await, false),
        };
        let elapsed = job.started.lock().expect("job lock").map_or(0.0, |s| s.elapsed().as_secs_f64());
        let mut result_written = Written::none();
        if let (Ok(json), false) = (&out, from_cache) {
            self.cache.insert(study_id, json.clone()).await;
        }
        let written = {
            let mut record = job.record.lock().expect("job lock");
            if record.state != JobState::Running {
                return; // deleted, or interrupted by shutdown, meanwhile: nothing more to write
            }
            if let Ok(json) = &out {
                *job.result.lock().expect("job lock") = Some(json.clone());
                if let Some(store) = &self.store {
                    result_written = store.put_result(&record.id, json.clone());
                }
            }
            record.events_done = job.progress.events_done();
            record.elapsed_s = elapsed;
            match out {
                Ok(json) => {
                    record.result_bytes = Some(json.len() as u64);
                    record.finish(JobState::Succeeded, None);
                }
                Err(RunError::Study(StudyError::Cancelled { .. })) => {
                    record.finish(JobState::Cancelled, None)
                }
                Err(e) => record.finish(JobState::Failed, Some(JobError::of(&e.into_problem()))),
            }
            self.persist(&record)
        };
        result_written.committed().await;
        written.committed().await;
        self.prune().committed().await;
    }
}
