//! The studies library as the service uses it: the three kinds of study behind one plan type,
//! and the dedicated, bounded thread pool that runs synchronous studies (never the simulation
//! pool, never the async workers).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;

use bytes::Bytes;
use serde::{Deserialize, Serialize};
use tokio::sync::{oneshot, Semaphore};
use utoipa::ToSchema;

use crate::case::InvalidCase;
use crate::studies::{
    ImpactSweep, ImpactSweepRequest, ImpactSweepResult, ParametricRequest, ParametricResult, ParametricStudy,
    Progress, StudyCost, StudyError, StudyLimits, WorstCaseRequest, WorstCaseResult, WorstCaseStudy,
};

/// The kind of a study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "kebab-case")]
pub enum StudyKind {
    /// `POST /v1/studies/impact-sweep`.
    ImpactSweep,
    /// `POST /v1/studies/worst-case`.
    WorstCase,
    /// `POST /v1/studies/parametric`.
    Parametric,
}

impl StudyKind {
    /// CSV of a result of this kind from its JSON.
    pub fn csv(self) -> fn(&[u8]) -> Result<String, String> {
        match self {
            StudyKind::ImpactSweep => |j| csv_of::<ImpactSweepResult>(j, ImpactSweepResult::csv),
            StudyKind::WorstCase => |j| csv_of::<WorstCaseResult>(j, WorstCaseResult::csv),
            StudyKind::Parametric => |j| csv_of::<ParametricResult>(j, ParametricResult::csv),
        }
    }
}

fn csv_of<T: serde::de::DeserializeOwned>(json: &[u8], csv: fn(&T) -> String) -> Result<String, String> {
    let result: T =
        serde_json::from_slice(json).map_err(|e| format!("a stored study result does not parse: {e}"))?;
    Ok(csv(&result))
}

/// A checked study of any kind, ready to run.
#[derive(Debug, Clone)]
pub enum Plan {
    ImpactSweep(ImpactSweep),
    WorstCase(WorstCaseStudy),
    Parametric(ParametricStudy),
}

/// A study request of any kind (the body of the route of its kind).
#[derive(Debug, Clone)]
pub enum StudyRequest {
    ImpactSweep(ImpactSweepRequest),
    WorstCase(WorstCaseRequest),
    Parametric(ParametricRequest),
}

impl StudyRequest {
    /// Checks the request against `limits` (every problem at once).
    pub fn normalise(&self, limits: &StudyLimits) -> Result<Plan, InvalidCase> {
        Ok(match self {
            StudyRequest::ImpactSweep(r) => Plan::ImpactSweep(r.normalise(limits)?),
            StudyRequest::WorstCase(r) => Plan::WorstCase(r.normalise(limits)?),
            StudyRequest::Parametric(r) => Plan::Parametric(r.normalise(limits)?),
        })
    }
}

impl Plan {
    pub fn kind(&self) -> StudyKind {
        match self {
            Plan::ImpactSweep(_) => StudyKind::ImpactSweep,
            Plan::WorstCase(_) => StudyKind::WorstCase,
            Plan::Parametric(_) => StudyKind::Parametric,
        }
    }

    /// Stable id of the normalised study (the cache key).
    pub fn id(&self) -> String {
        match self {
            Plan::ImpactSweep(p) => p.id(),
            Plan::WorstCase(p) => p.id(),
            Plan::Parametric(p) => p.id(),
        }
    }

    /// Events the study needs, known before it runs.
    pub fn cost(&self) -> StudyCost {
        match self {
            Plan::ImpactSweep(p) => p.cost(),
            Plan::WorstCase(p) => p.cost(),
            Plan::Parametric(p) => p.cost(),
        }
    }

    /// Runs the study on the current thread pool (rayon), counting in `progress`; the result
    /// as JSON.
    pub fn run_json(&self, progress: &Progress) -> Result<Bytes, StudyError> {
        let json = match self {
            Plan::ImpactSweep(p) => serde_json::to_vec(&p.run_with(progress)?),
            Plan::WorstCase(p) => serde_json::to_vec(&p.run_with(progress)?),
            Plan::Parametric(p) => serde_json::to_vec(&p.run_with(progress)?),
        };
        Ok(Bytes::from(json.expect("a study result always serialises")))
    }
}

/// Why a study run on a pool returned no result.
#[derive(Debug, Clone)]
pub enum RunError {
    /// Every slot of the pool is taken.
    Busy,
    /// The study failed (an event, or cancelled).
    Study(StudyError),
    /// The study panicked (message).
    Panicked(String),
}

/// A rayon thread pool of its own, with an admission bound: at most `max_concurrent` studies
/// run or wait on it at once; beyond that a study is refused at once.
#[derive(Clone)]
pub struct StudyPool {
    pool: Arc<rayon::ThreadPool>,
    admitted: Arc<Semaphore>,
}

impl StudyPool {
    /// A pool of `threads` threads named `name-N`, admitting `max_concurrent` studies.
    pub fn new(name: &str, threads: usize, max_concurrent: usize) -> Self {
        let name = name.to_string();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .thread_name(move |i| format!("{name}-{i}"))
            .build()
            .expect("building a study thread pool");
        StudyPool { pool: Arc::new(pool), admitted: Arc::new(Semaphore::new(max_concurrent.max(1))) }
    }

    /// Runs `plan` on the pool, refusing at once when it is full. If the caller stops waiting
    /// the study still runs to its end (its result is dropped unless `then` keeps it).
    pub async fn run(&self, plan: Arc<Plan>, progress: Arc<Progress>) -> Result<Bytes, RunError> {
        let Ok(permit) = self.admitted.clone().try_acquire_owned() else {
            return Err(RunError::Busy);
        };
        self.run_admitted(plan, progress, permit).await
    }

    /// Waits for a slot of the pool (jobs queue here, in order).
    pub async fn wait_for_slot(&self) -> tokio::sync::OwnedSemaphorePermit {
        self.admitted.clone().acquire_owned().await.expect("the admission semaphore is never closed")
    }

    /// Runs `plan` on the pool under a permit already taken.
    pub async fn run_admitted(
        &self,
        plan: Arc<Plan>,
        progress: Arc<Progress>,
        permit: tokio::sync::OwnedSemaphorePermit,
    ) -> Result<Bytes, RunError> {
        let (tx, rx) = oneshot::channel();
        self.pool.spawn(move || {
            let out = catch_unwind(AssertUnwindSafe(|| plan.run_json(&progress)));
            drop(permit);
            let out = match out {
                Ok(Ok(json)) => Ok(json),
                Ok(Err(e)) => Err(RunError::Study(e)),
                Err(payload) => Err(RunError::Panicked(
                    payload
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| payload.downcast_ref::<String>().cloned())
                        .unwrap_or_else(|| "non-string panic payload".to_string()),
                )),
            };
            let _ = tx.send(out);
        });
        rx.await.unwrap_or_else(|_| Err(RunError::Panicked("the study thread went away".into())))
    }
}
