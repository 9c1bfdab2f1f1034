//! The studies library as the service uses it: the three kinds of study and sustained-slamming
//! runs behind one plan type, the dedicated, bounded thread pools that run them (never the
//! simulation pool, never the async workers), and the case cache as the studies'
//! [`EventCache`].
//!
//! A sustained-slamming run is planned like a study of one unit: it is answered at once or
//! run as a job by the same rules, cached by its id, counted in the same metrics, and carried
//! by the shared work queue as a chunk of one unit — so the job machinery has one path.

use std::ops::Range;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use axum::http::StatusCode;

use bytes::Bytes;
use serde::{Deserialize, Serialize};
use tokio::sync::{oneshot, Semaphore};
use utoipa::ToSchema;

use super::cache::ResultCache;
use super::metrics::{EventSourceLabels, Metrics, OutcomeLabels, StudyLabels};
use super::problem::ApiError;
use crate::case::InvalidCase;
use crate::engine::Summary;
use crate::studies::{
    EventCache, Events, ImpactSweep, ImpactSweepRequest, ImpactSweepResult, Mismatch, ParametricRequest,
    ParametricResult, ParametricStudy, Progress, ProgressShare, StudyCost, StudyError, StudyLimits,
    UnitOutput, Units, WorstCaseRequest, WorstCaseResult, WorstCaseStudy,
};
use crate::sustained::monte_carlo::SeedOutcome;
use crate::sustained::{
    MonteCarloRequest, MonteCarloResult, NormalisedMonteCarlo, NormalisedSustained, SustainedError,
    SustainedLimits, SustainedRequest, SustainedResult,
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
    /// `POST /v1/sustained-slamming`: one sustained-slamming run.
    SustainedSlamming,
    /// `POST /v1/studies/sustained-monte-carlo`: the same run over many misalignment seeds.
    SustainedMonteCarlo,
}

impl StudyKind {
    /// The kind's name, as in documents and metric labels.
    pub fn name(self) -> &'static str {
        match self {
            StudyKind::ImpactSweep => "impact-sweep",
            StudyKind::WorstCase => "worst-case",
            StudyKind::Parametric => "parametric",
            StudyKind::SustainedSlamming => "sustained-slamming",
            StudyKind::SustainedMonteCarlo => "sustained-monte-carlo",
        }
    }

    /// CSV of a result of this kind from its JSON.
    pub fn csv(self) -> fn(&[u8]) -> Result<String, String> {
        match self {
            StudyKind::ImpactSweep => |j| csv_of::<ImpactSweepResult>(j, ImpactSweepResult::csv),
            StudyKind::WorstCase => |j| csv_of::<WorstCaseResult>(j, WorstCaseResult::csv),
            StudyKind::Parametric => |j| csv_of::<ParametricResult>(j, ParametricResult::csv),
            StudyKind::SustainedSlamming => |j| csv_of::<SustainedResult>(j, SustainedResult::contacts_csv),
            StudyKind::SustainedMonteCarlo => |j| csv_of::<MonteCarloResult>(j, MonteCarloResult::csv),
        }
    }
}

/// What a document held in the result cache is. The cache is shared by simulations, studies
/// and sustained runs (every id is a hash of its normalised request, so ids never collide),
/// and each resource answers only for its own documents: `GET /v1/simulations/{id}` with a
/// sustained run's id is a 404, not a parse failure. Told by shape — the members only that
/// kind of document has — without building the document (`IgnoredAny`). The one place the
/// shapes are told apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CachedDocument {
    /// A single event's [`crate::result::SimulationResult`].
    Simulation,
    /// A study's or sustained run's result.
    Study(StudyKind),
}

impl CachedDocument {
    /// The kind of cached `json`; `None` for anything that is none of them.
    pub fn of(json: &[u8]) -> Option<CachedDocument> {
        #[derive(Deserialize)]
        struct Shape {
            p_values: Option<serde::de::IgnoredAny>,
            parameter: Option<serde::de::IgnoredAny>,
            xi0_values: Option<serde::de::IgnoredAny>,
            search: Option<serde::de::IgnoredAny>,
            contacts: Option<serde::de::IgnoredAny>,
            fraction_growing: Option<serde::de::IgnoredAny>,
            summary: Option<serde::de::IgnoredAny>,
            accuracy: Option<serde::de::IgnoredAny>,
        }
        let shape: Shape = serde_json::from_slice(json).ok()?;
        let kind = if shape.p_values.is_some() {
            match (shape.parameter.is_some(), shape.xi0_values.is_some(), shape.search.is_some()) {
                (true, _, _) => StudyKind::Parametric,
                (false, true, _) => StudyKind::ImpactSweep,
                (false, false, true) => StudyKind::WorstCase,
                _ => return None,
            }
        } else {
            // Sustained slamming: a run has its contact table, a Monte Carlo study its fraction;
            // a single event has neither, but a summary and an accuracy (so has a run).
            match (shape.contacts.is_some(), shape.fraction_growing.is_some()) {
                (true, false) => StudyKind::SustainedSlamming,
                (false, true) => StudyKind::SustainedMonteCarlo,
                (false, false) if shape.summary.is_some() && shape.accuracy.is_some() => {
                    return Some(CachedDocument::Simulation)
                }
                _ => return None,
            }
        };
        Some(CachedDocument::Study(kind))
    }
}

impl StudyKind {
    /// The printable report of a result of this kind from its JSON.
    pub fn report(self) -> fn(&[u8], &str) -> Result<String, String> {
        match self {
            StudyKind::ImpactSweep | StudyKind::WorstCase | StudyKind::Parametric => |j, date| {
                let doc = crate::report::StudyDocument::from_json(j)?;
                Ok(crate::report::study(&doc, date))
            },
            StudyKind::SustainedSlamming => {
                |j, date| parsed::<SustainedResult>(j).map(|r| crate::report::sustained(&r, date))
            }
            StudyKind::SustainedMonteCarlo => {
                |j, date| parsed::<MonteCarloResult>(j).map(|r| crate::report::monte_carlo(&r, date))
            }
        }
    }
}

fn parsed<T: serde::de::DeserializeOwned>(json: &[u8]) -> Result<T, String> {
    serde_json::from_slice(json).map_err(|e| format!("a stored result does not parse: {e}"))
}

fn csv_of<T: serde::de::DeserializeOwned>(json: &[u8], csv: fn(&T) -> String) -> Result<String, String> {
    let result: T =
        serde_json::from_slice(json).map_err(|e| format!("a stored study result does not parse: {e}"))?;
    Ok(csv(&result))
}

/// The bounds every planned piece of work is checked against (`[studies]`, `[sustained]`).
#[derive(Debug, Clone, Copy)]
pub struct WorkLimits {
    /// Bounds of one study.
    pub studies: StudyLimits,
    /// Bounds of one sustained-slamming run.
    pub sustained: SustainedLimits,
}

/// A checked study of any kind, ready to run.
#[derive(Debug, Clone)]
pub enum Plan {
    ImpactSweep(ImpactSweep),
    WorstCase(WorstCaseStudy),
    Parametric(ParametricStudy),
    SustainedSlamming(Box<NormalisedSustained>),
    SustainedMonteCarlo(Box<NormalisedMonteCarlo>),
}

/// What one unit of a plan computed, as the shared work queue carries it between processes
/// (JSON; every `f64` crosses to the bit, see [`crate::studies::units`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanUnit {
    /// A unit of a chapter-4 study.
    Study(UnitOutput),
    /// A whole sustained-slamming run (its plan's only unit).
    SustainedSlamming(Box<SustainedResult>),
    /// One seed's run of a Monte Carlo study.
    SustainedSeed(SeedOutcome),
}

/// A sustained-slamming run's size in single events (the library's estimate).
fn sustained_events(run: &NormalisedSustained) -> usize {
    run.cost().events
}

/// Runs `run`, its progress counted in `events`' progress as a share of `total` events, and
/// stopped by its cancellation.
fn run_sustained(
    run: &NormalisedSustained,
    total: usize,
    events: &Events<'_>,
) -> Result<PlanUnit, StudyError> {
    let progress = events.progress();
    let share = ProgressShare::new(progress, total);
    let outcome = crate::sustained::simulate(run, &|fraction| share.reach(fraction));
    match outcome {
        Ok(result) => {
            share.finish();
            Ok(PlanUnit::SustainedSlamming(Box::new(result)))
        }
        Err(SustainedError::Cancelled) => Err(StudyError::Cancelled { events_done: progress.events_done() }),
        Err(e) => Err(StudyError::Run { model_limit: e.is_model_limit(), detail: e.to_string() }),
    }
}

/// A study request of any kind (the body of the route of its kind). Serialisable, so that a
/// job's study can be handed to another replica, which normalises it again (and checks that
/// it gets the same study id).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "kind", content = "request", rename_all = "kebab-case")]
pub enum StudyRequest {
    ImpactSweep(ImpactSweepRequest),
    WorstCase(WorstCaseRequest),
    Parametric(ParametricRequest),
    SustainedSlamming(SustainedRequest),
    SustainedMonteCarlo(MonteCarloRequest),
}

impl StudyRequest {
    /// Checks the request against `limits` (every problem at once).
    pub fn normalise(&self, limits: &WorkLimits) -> Result<Plan, InvalidCase> {
        Ok(match self {
            StudyRequest::ImpactSweep(r) => Plan::ImpactSweep(r.normalise(&limits.studies)?),
            StudyRequest::WorstCase(r) => Plan::WorstCase(r.normalise(&limits.studies)?),
            StudyRequest::Parametric(r) => Plan::Parametric(r.normalise(&limits.studies)?),
            StudyRequest::SustainedSlamming(r) => Plan::SustainedSlamming(Box::new(
                crate::sustained::normalise(r, &limits.sustained).map_err(|errors| InvalidCase { errors })?,
            )),
            StudyRequest::SustainedMonteCarlo(r) => {
                Plan::SustainedMonteCarlo(Box::new(r.normalise(&limits.sustained)?))
            }
        })
    }
}

impl Plan {
    pub fn kind(&self) -> StudyKind {
        match self {
            Plan::ImpactSweep(_) => StudyKind::ImpactSweep,
            Plan::WorstCase(_) => StudyKind::WorstCase,
            Plan::Parametric(_) => StudyKind::Parametric,
            Plan::SustainedSlamming(_) => StudyKind::SustainedSlamming,
            Plan::SustainedMonteCarlo(_) => StudyKind::SustainedMonteCarlo,
        }
    }

    /// Stable id of the normalised study (the cache key).
    pub fn id(&self) -> String {
        match self {
            Plan::ImpactSweep(p) => p.id(),
            Plan::WorstCase(p) => p.id(),
            Plan::Parametric(p) => p.id(),
            Plan::SustainedSlamming(p) => p.id(),
            Plan::SustainedMonteCarlo(p) => p.id(),
        }
    }

    /// Events the study needs, known before it runs.
    pub fn cost(&self) -> StudyCost {
        match self {
            Plan::ImpactSweep(p) => p.cost(),
            Plan::WorstCase(p) => p.cost(),
            Plan::Parametric(p) => p.cost(),
            Plan::SustainedSlamming(p) => StudyCost::exact(sustained_events(p)),
            Plan::SustainedMonteCarlo(p) => StudyCost::exact(p.unit_costs().iter().sum()),
        }
    }

    /// Runs the study on the current thread pool (rayon), its events from `events`; the
    /// result as JSON.
    pub fn run_json(&self, events: Events<'_>) -> Result<Bytes, StudyError> {
        let outputs = self.run_units(0..self.unit_costs().len(), events)?;
        Ok(self.assemble_json(outputs).expect("a study's own units assemble"))
    }

    /// The expected events of each of the study's units (see [`crate::studies::units`]).
    pub fn unit_costs(&self) -> Vec<usize> {
        match self {
            Plan::ImpactSweep(p) => p.unit_costs(),
            Plan::WorstCase(p) => p.unit_costs(),
            Plan::Parametric(p) => p.unit_costs(),
            Plan::SustainedSlamming(p) => vec![sustained_events(p)],
            Plan::SustainedMonteCarlo(p) => p.unit_costs(),
        }
    }

    /// Computes the units `units` on the current thread pool.
    pub fn run_units(&self, units: Range<usize>, events: Events<'_>) -> Result<Vec<PlanUnit>, StudyError> {
        let study = |outputs: Vec<UnitOutput>| outputs.into_iter().map(PlanUnit::Study).collect();
        Ok(match self {
            Plan::ImpactSweep(p) => study(p.run_units(units, &events)?),
            Plan::WorstCase(p) => study(p.run_units(units, &events)?),
            Plan::Parametric(p) => study(p.run_units(units, &events)?),
            Plan::SustainedSlamming(p) => {
                units.map(|_| run_sustained(p, sustained_events(p), &events)).collect::<Result<_, _>>()?
            }
            Plan::SustainedMonteCarlo(p) => {
                p.run_units(units, &events)?.into_iter().map(PlanUnit::SustainedSeed).collect()
            }
        })
    }

    /// The result JSON assembled from the outputs of every unit, in order.
    pub fn assemble_json(&self, outputs: Vec<PlanUnit>) -> Result<Bytes, Mismatch> {
        let mismatch = Mismatch { expected: self.unit_costs().len(), given: outputs.len() };
        let json = match self {
            Plan::ImpactSweep(p) => serde_json::to_vec(&p.assemble(study_units(outputs, &mismatch)?)?),
            Plan::WorstCase(p) => serde_json::to_vec(&p.assemble(study_units(outputs, &mismatch)?)?),
            Plan::Parametric(p) => serde_json::to_vec(&p.assemble(study_units(outputs, &mismatch)?)?),
            Plan::SustainedSlamming(_) => match <[PlanUnit; 1]>::try_from(outputs) {
                Ok([PlanUnit::SustainedSlamming(result)]) => serde_json::to_vec(&result),
                _ => return Err(mismatch),
            },
            Plan::SustainedMonteCarlo(p) => {
                let seeds = outputs
                    .into_iter()
                    .map(|o| match o {
                        PlanUnit::SustainedSeed(seed) => Ok(seed),
                        _ => Err(mismatch.clone()),
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                serde_json::to_vec(&p.assemble(seeds)?)
            }
        };
        Ok(Bytes::from(json.expect("a study result always serialises")))
    }
}

/// The outputs of a chapter-4 study's units (every one must be one).
fn study_units(outputs: Vec<PlanUnit>, mismatch: &Mismatch) -> Result<Vec<UnitOutput>, Mismatch> {
    outputs
        .into_iter()
        .map(|o| match o {
            PlanUnit::Study(unit) => Ok(unit),
            PlanUnit::SustainedSlamming(_) | PlanUnit::SustainedSeed(_) => Err(mismatch.clone()),
        })
        .collect()
}

/// Why a study run on a pool returned no result.
#[derive(Debug, Clone)]
pub enum RunError {
    /// Every slot of the pool is taken (`max_concurrent` studies; retry after that many
    /// seconds).
    Busy { max_concurrent: usize, retry_after_s: u64 },
    /// The study failed (an event, or cancelled).
    Study(StudyError),
    /// The study panicked (message).
    Panicked(String),
}

impl RunError {
    /// The problem a request for the study is answered with (and a failed job reports).
    pub fn into_problem(self) -> ApiError {
        match self {
            RunError::Busy { max_concurrent, retry_after_s } => ApiError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "busy",
                "Server busy",
                format!(
                    "{max_concurrent} studies are already running or waiting (studies.max_concurrent); \
                     retry later, or send the study with \"async\": true to run it as a job"
                ),
            )
            .with_retry_after(retry_after_s),
            RunError::Study(e) => study_problem(e),
            RunError::Panicked(msg) => {
                tracing::error!(panic = %msg, "a study panicked");
                ApiError::internal(
                    "the study failed unexpectedly (it panicked); this is a bug, please report the \
                     request. The server keeps serving.",
                )
            }
        }
    }
}

/// The problem of a failed study.
fn study_problem(e: StudyError) -> ApiError {
    match e {
        StudyError::Invalid(invalid) => ApiError::invalid_case(invalid),
        e @ StudyError::Event { .. } => ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "study-event-failed",
            "A study event did not complete",
            e.to_string(),
        ),
        e @ StudyError::Cancelled { .. } => {
            ApiError::new(StatusCode::CONFLICT, "study-cancelled", "Study cancelled", e.to_string())
        }
        e @ StudyError::Run { model_limit: true, .. } => ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "model-not-applicable",
            "The model does not apply to this run",
            e.to_string(),
        ),
        e @ StudyError::Run { model_limit: false, .. } => ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "run-not-completed",
            "The run did not complete within its bounds",
            e.to_string(),
        ),
    }
}

/// The case cache as a study sees it: each event of the study's guide is looked up by the id
/// the same single case would have, and a hit is read back from the cached result document
/// (see [`crate::studies::events`] for why the key is exact and why studies only read).
///
/// The cache is asynchronous and the study's events run on rayon threads, so a lookup blocks
/// its rayon thread on the runtime's handle (never an async worker). For the in-memory cache
/// that is a hash-map lookup; with hashing the event's case it costs about 6 % of an event
/// when nothing is cached (BENCHMARKS.md). A cache across the network would want a batched
/// lookup instead.
struct CaseCacheEvents {
    cache: Arc<dyn ResultCache>,
    runtime: tokio::runtime::Handle,
    metrics: Arc<Metrics>,
    hits: AtomicU64,
}

impl EventCache for CaseCacheEvents {
    fn summary(&self, case_id: &str) -> Option<Summary> {
        let json = self.runtime.block_on(self.cache.get(case_id))?;
        let summary = crate::result::engine_summary_of_document(&json, case_id);
        if summary.is_some() {
            self.hits.fetch_add(1, Ordering::Relaxed);
            self.metrics.study_events.get_or_create(&EventSourceLabels { source: "cache" }).inc();
        }
        summary
    }
}

/// What every study run needs besides its plan: the case cache its events look up, and the
/// metrics it counts in.
#[derive(Clone)]
pub struct StudyContext {
    pub cache: Arc<dyn ResultCache>,
    pub metrics: Arc<Metrics>,
}

/// A rayon thread pool of its own, with an admission bound: at most `max_concurrent` studies
/// run or wait on it at once; beyond that a study is refused at once.
#[derive(Clone)]
pub struct StudyPool {
    pool: Arc<rayon::ThreadPool>,
    admitted: Arc<Semaphore>,
    max_concurrent: usize,
    retry_after_s: u64,
    context: StudyContext,
}

/// How a run on a [`StudyPool`] is counted in the metrics when it ends.
#[derive(Debug, Clone, Copy)]
pub enum Counted {
    /// A whole study of this kind (`studies{kind, outcome}`).
    Study(StudyKind),
    /// A chunk of a job's study, taken from the shared work queue (`study_chunks{outcome}`).
    Chunk,
}

impl StudyPool {
    /// A pool of `threads` threads named `name-N` at niceness `nice` (see
    /// [`lower_priority`]), admitting `max_concurrent` studies (a study refused for that is
    /// told to retry after `retry_after_s`).
    pub fn new(
        name: &str,
        threads: usize,
        nice: i32,
        (max_concurrent, retry_after_s): (usize, u64),
        context: StudyContext,
    ) -> Self {
        let name = name.to_string();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .thread_name(move |i| format!("{name}-{i}"))
            .start_handler(move |_| lower_priority(nice))
            .build()
            .expect("building a study thread pool");
        let max_concurrent = max_concurrent.max(1);
        StudyPool {
            pool: Arc::new(pool),
            admitted: Arc::new(Semaphore::new(max_concurrent)),
            max_concurrent,
            retry_after_s,
            context,
        }
    }

    /// Runs `plan` on the pool, refusing at once when it is full. If the caller stops waiting
    /// the study still runs to its end (its result is dropped unless `then` keeps it).
    pub async fn run(&self, plan: Arc<Plan>, progress: Arc<Progress>) -> Result<Bytes, RunError> {
        let Ok(permit) = self.admitted.clone().try_acquire_owned() else {
            return Err(RunError::Busy {
                max_concurrent: self.max_concurrent,
                retry_after_s: self.retry_after_s,
            });
        };
        self.run_admitted(plan, progress, permit).await
    }

    /// Waits for a slot of the pool (jobs queue here, in order).
    pub async fn wait_for_slot(&self) -> tokio::sync::OwnedSemaphorePermit {
        self.admitted.clone().acquire_owned().await.expect("the admission semaphore is never closed")
    }

    /// Runs `plan` on the pool under a permit already taken (see [`StudyPool::run_work`]).
    pub async fn run_admitted(
        &self,
        plan: Arc<Plan>,
        progress: Arc<Progress>,
        permit: tokio::sync::OwnedSemaphorePermit,
    ) -> Result<Bytes, RunError> {
        let kind = plan.kind();
        self.run_work(plan, progress, permit, Counted::Study(kind), |plan, events| plan.run_json(events))
            .await
    }

    /// Runs `work` on `plan` on the pool under a permit already taken: a whole study or a
    /// chunk of its units. Its events are looked up in the case cache where that is cheap
    /// ([`ResultCache::event_lookups`]); a panic is caught and answered; the run is counted in
    /// the metrics as `counted` (and its events in `study_events`) when it ends, whatever its
    /// outcome.
    pub async fn run_work<T: Send + 'static>(
        &self,
        plan: Arc<Plan>,
        progress: Arc<Progress>,
        permit: tokio::sync::OwnedSemaphorePermit,
        counted: Counted,
        work: impl FnOnce(&Plan, Events<'_>) -> Result<T, StudyError> + Send + 'static,
    ) -> Result<T, RunError> {
        let (tx, rx) = oneshot::channel();
        let lookups = self.context.cache.event_lookups();
        let cache = CaseCacheEvents {
            cache: self.context.cache.clone(),
            runtime: tokio::runtime::Handle::current(),
            metrics: self.context.metrics.clone(),
            hits: AtomicU64::new(0),
        };
        self.pool.spawn(move || {
            let events = if lookups { Events::with_cache(&progress, &cache) } else { Events::new(&progress) };
            let out = catch_unwind(AssertUnwindSafe(|| work(&plan, events)));
            drop(permit);
            let out = match out {
                Ok(Ok(value)) => Ok(value),
                Ok(Err(e)) => Err(RunError::Study(e)),
                Err(payload) => Err(RunError::Panicked(
                    payload
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| payload.downcast_ref::<String>().cloned())
                        .unwrap_or_else(|| "non-string panic payload".to_string()),
                )),
            };
            count_run(&cache, counted, &progress, out.as_ref().err());
            let _ = tx.send(out);
        });
        rx.await.unwrap_or_else(|_| Err(RunError::Panicked("the study thread went away".into())))
    }
}

/// Counts a finished run: by kind (or as a chunk) and outcome, and its events by where they
/// came from.
fn count_run(cache: &CaseCacheEvents, counted: Counted, progress: &Progress, error: Option<&RunError>) {
    let metrics = &cache.metrics;
    let outcome = match error {
        None => "ok",
        Some(RunError::Study(StudyError::Cancelled { .. })) => "cancelled",
        Some(RunError::Panicked(_)) => "panicked",
        Some(_) => "failed",
    };
    match counted {
        Counted::Study(kind) => {
            metrics.studies.get_or_create(&StudyLabels { kind: kind.name(), outcome }).inc()
        }
        Counted::Chunk => metrics.study_chunks.get_or_create(&OutcomeLabels { outcome }).inc(),
    };
    let computed = (progress.events_done() as u64).saturating_sub(cache.hits.load(Ordering::Relaxed));
    metrics.study_events.get_or_create(&EventSourceLabels { source: "computed" }).inc_by(computed);
}

/// Lowers the calling thread's scheduling priority to niceness `nice` (Linux; 0 leaves it).
///
/// Why: on a machine with few cores, a study's threads and the threads answering single
/// cases share the same cores, and the kernel's fair scheduler splits them evenly — a single
/// case waited behind a study's events (BENCHMARKS.md, "single cases while a study runs").
/// At niceness 10 a study thread weighs about a tenth of a normal thread: it still uses every
/// core that is idle, but yields promptly to a single case that wakes up. Raising niceness
/// needs no privilege. On Linux `setpriority(PRIO_PROCESS, 0, …)` applies to the calling
/// thread only; elsewhere it would renice the whole process, so it is not called there.
pub fn lower_priority(nice: i32) {
    if nice == 0 {
        return;
    }
    #[cfg(target_os = "linux")]
    {
        // SAFETY: setpriority only reads its integer arguments; `who = 0` is the calling thread.
        let rc = unsafe { libc::setpriority(libc::PRIO_PROCESS, 0, nice) };
        if rc != 0 {
            tracing::warn!(nice, error = %std::io::Error::last_os_error(), "could not lower a study thread's priority");
        }
    }
    #[cfg(not(target_os = "linux"))]
    tracing::debug!(nice, "thread niceness is only set on Linux");
}
