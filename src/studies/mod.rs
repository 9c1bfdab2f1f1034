//! Studies: many slamming events of one base case (model.md §8, thesis chapter 4).
//!
//! * [`sweep`] — impact-position sweeps: every summary over a grid of `ξ0` for a family of `p`
//!   (thesis figs 4.1–4.11).
//! * [`worst_case`] — the impact position maximising a chosen result, found by a coarse scan
//!   and a bracketing refinement to a stated tolerance.
//! * [`parametric`] — one physical parameter varied over a range, each point at its worst
//!   impact position, for a family of `p` (figs 4.20–4.31).
//! * [`amplification`] — results at `p` over results at `p = 0` (tables 4.1–4.5), and the
//!   comparison with the linear guide with a continuity factor (figs 4.12–4.19).
//!
//! Every study follows the pattern of a single case: a request document (serde, unknown fields
//! rejected) is *normalised* against [`StudyLimits`] — all bad fields reported at once with JSON
//! pointers — into a plan whose [`StudyCost`] is known before anything runs (so a service can
//! choose between answering at once and running a job), and the plan is *run*, spreading the
//! events over the rayon thread pool (`run`, or `run_with` a [`Progress`] that counts events and
//! can cancel, or `run_using` [`Events`] that also look each event up in an [`EventCache`]).
//! Events are pure, so results are deterministic and in a fixed order whatever the number of
//! threads and whatever was cached. Results are columnar tables (JSON) with a CSV form, and carry a
//! stable id of the normalised study.

pub mod amplification;
pub mod base;
pub(crate) mod csv;
pub mod events;
pub mod parametric;
pub mod search;
pub mod sweep;
pub mod table;
pub mod units;
pub mod worst_case;

use std::fmt;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use serde::{Deserialize, Serialize};
use serde_json::json;
use utoipa::ToSchema;

use crate::case::{DimensionlessParameters, InvalidCase, Limits, Problems, ENGINE_VERSION};
use crate::engine::EventError;

pub use amplification::{ComparisonInput, ComparisonModel, SDRC_CONTINUITY_FACTOR};
pub use base::{NormalisedBase, StudyBase, Target, DEFAULT_P_VALUES};
pub use events::{EventCache, Events};
pub use parametric::{ParametricParameter, ParametricRequest, ParametricResult, ParametricStudy};
pub use search::{find_worst, SearchInput, SearchSettings};
pub use sweep::{ImpactSweep, ImpactSweepRequest, ImpactSweepResult, Xi0GridInput};
pub use table::{RatioTable, SummaryTable, SummaryTableSi};
pub use units::{chunks, Mismatch, UnitOutput, Units};
pub use worst_case::{WorstCaseRequest, WorstCaseResult, WorstCaseStudy};

/// Bounds on the work of one study, set by whoever runs it (the service from its
/// configuration).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StudyLimits {
    /// The limits of each constituent event.
    pub case: Limits,
    /// Most events one study may need (its [`StudyCost::max_events`]). At 20–50 µs per event
    /// on one core the default, 1 000 000, is 20–50 s of one core: room for a 1000-seed
    /// sustained-slamming Monte Carlo of 100 spans (~630 000 events' worth).
    pub max_events: usize,
    /// Most values in a `p` family.
    pub max_p_values: usize,
    /// Most impact positions in a sweep grid.
    pub max_grid_points: usize,
    /// Most values of the varied parameter in a parametric study.
    pub max_parameter_values: usize,
    /// Most points of a worst-case coarse scan.
    pub max_scan_points: usize,
}

impl Default for StudyLimits {
    fn default() -> Self {
        StudyLimits {
            case: Limits::default(),
            max_events: 1_000_000,
            max_p_values: 32,
            max_grid_points: 10_001,
            max_parameter_values: 200,
            max_scan_points: 10_000,
        }
    }
}

/// What a study will cost, known before it runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct StudyCost {
    /// Events the study needs at most (exact for sweeps; for searches it counts every
    /// refinement at its iteration cap).
    pub max_events: usize,
    /// Events the study is expected to need (exact for sweeps; for searches a refinement is
    /// counted at the golden-section count, which Brent's method rarely exceeds).
    pub expected_events: usize,
}

impl StudyCost {
    /// The cost of `n` exactly known events.
    pub fn exact(n: usize) -> Self {
        StudyCost { max_events: n, expected_events: n }
    }
}

/// The unit-free parameters a study shares over all its rows (the ones it does not vary).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct StudyParameters {
    /// Bunton to guide stiffness `k_b/k_g`.
    pub r: f64,
    /// `EA/(k_a l)`; `null`: no axial springs.
    pub k_bar: Option<f64>,
    /// Hoisting speed `v_s/(ω l)`.
    pub v_bar: f64,
    /// Impact velocity `(u_0/ω)·sqrt(A/I)`.
    pub y_dot0: f64,
}

impl StudyParameters {
    /// The shared parameters of a base's dimensionless parameters.
    pub(crate) fn of(p: &DimensionlessParameters) -> Self {
        StudyParameters { r: p.r, k_bar: p.k_bar, v_bar: p.v_bar, y_dot0: p.y_dot0 }
    }
}

/// Why a valid study produced no result.
#[derive(Debug, Clone, PartialEq)]
pub enum StudyError {
    /// The request is invalid; every offending field is named.
    Invalid(InvalidCase),
    /// One constituent event could not be completed; the study is not returned partially.
    Event {
        /// Axial load ratio of the event.
        p: f64,
        /// Impact position of the event.
        xi0: f64,
        /// Value of the varied parameter (parametric studies).
        parameter_value: Option<f64>,
        /// Whether the event was of the comparison guide.
        comparison: bool,
        /// What went wrong.
        error: EventError,
    },
    /// The study was cancelled through its [`Progress`].
    Cancelled {
        /// Events finished before it stopped.
        events_done: usize,
    },
    /// A unit of work defined outside this module (a sustained-slamming run, one seed of a
    /// Monte Carlo study) did not complete: its own error, as text (this module does not know
    /// its type).
    Run {
        /// What went wrong, naming the bound or input it concerns.
        detail: String,
        /// The run met a limit of the model (not a bound of its work): its inputs, not its
        /// bounds, must change.
        model_limit: bool,
    },
}

impl fmt::Display for StudyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StudyError::Invalid(invalid) => invalid.fmt(f),
            StudyError::Event { p, xi0, parameter_value, comparison, error } => {
                write!(f, "the event at p = {p}, xi0 = {xi0}")?;
                if let Some(v) = parameter_value {
                    write!(f, ", parameter value {v}")?;
                }
                if *comparison {
                    write!(f, " (comparison guide)")?;
                }
                write!(f, " failed: {error}")
            }
            StudyError::Cancelled { events_done } => {
                write!(f, "the study was cancelled after {events_done} events")
            }
            StudyError::Run { detail, .. } => f.write_str(detail),
        }
    }
}

impl std::error::Error for StudyError {}

/// The progress of a running study, shared with whoever watches it (a job's status) and able
/// to stop it. Every event counts once when it finishes (a long unit's events count as it goes,
/// see `ProgressShare`); a cancelled study stops before its next event and returns
/// [`StudyError::Cancelled`].
#[derive(Debug, Default)]
pub struct Progress {
    done: AtomicUsize,
    cancelled: AtomicBool,
}

impl Progress {
    /// A fresh counter.
    pub fn new() -> Self {
        Progress::default()
    }

    /// Events finished so far (compare with the study's [`StudyCost`]).
    pub fn events_done(&self) -> usize {
        self.done.load(Ordering::Relaxed)
    }

    /// Asks the study to stop; events already running finish, no new one starts.
    pub fn cancel(&self) {
        self.cancelled.store(true, Ordering::Relaxed);
    }

    /// Whether [`Progress::cancel`] was called.
    pub fn is_cancelled(&self) -> bool {
        self.cancelled.load(Ordering::Relaxed)
    }

    /// One more event finished.
    pub(crate) fn count_event(&self) {
        self.count_events(1);
    }

    /// `count` more events finished.
    pub(crate) fn count_events(&self, count: usize) {
        self.done.fetch_add(count, Ordering::Relaxed);
    }
}

/// A share of a study's [`Progress`]: the `total` events one long unit of work stands for (a
/// sustained-slamming run, estimated in single events), counted as the unit's own fraction
/// done moves from 0 to 1. A job of a few long runs then shows its progress move while a run
/// goes up the shaft, not only when one finishes.
pub(crate) struct ProgressShare<'a> {
    progress: &'a Progress,
    total: usize,
    counted: std::cell::Cell<usize>,
}

impl<'a> ProgressShare<'a> {
    /// A share of `total` events of `progress`, none counted yet.
    pub(crate) fn new(progress: &'a Progress, total: usize) -> Self {
        ProgressShare { progress, total, counted: std::cell::Cell::new(0) }
    }

    /// Counts the share's events up to `fraction` of it (never back; anything outside `[0, 1]`,
    /// NaN included, is clamped into it) and says whether the study goes on (not cancelled):
    /// the progress callback of a sustained run.
    pub(crate) fn reach(&self, fraction: f64) -> bool {
        let due = if fraction >= 1.0 { self.total } else { (fraction.max(0.0) * self.total as f64) as usize };
        let due = due.min(self.total);
        if due > self.counted.get() {
            self.progress.count_events(due - self.counted.get());
            self.counted.set(due);
        }
        !self.progress.is_cancelled()
    }

    /// Counts the rest of the share: the unit has finished.
    pub(crate) fn finish(&self) {
        self.reach(1.0);
    }
}

impl StudyError {
    /// The error of a failed or cancelled event (see [`Events`]).
    pub(crate) fn of_event(
        failure: Option<EventError>,
        (p, xi0): (f64, f64),
        comparison: bool,
        progress: &Progress,
    ) -> Self {
        match failure {
            Some(error) => StudyError::Event { p, xi0, parameter_value: None, comparison, error },
            None => StudyError::Cancelled { events_done: progress.events_done() },
        }
    }

    /// The same error, naming the varied parameter's value.
    pub(crate) fn at_parameter_value(self, value: f64) -> Self {
        match self {
            StudyError::Event { p, xi0, comparison, error, .. } => {
                StudyError::Event { p, xi0, parameter_value: Some(value), comparison, error }
            }
            other => other,
        }
    }
}

impl From<InvalidCase> for StudyError {
    fn from(invalid: InvalidCase) -> Self {
        StudyError::Invalid(invalid)
    }
}

/// Stable id of a normalised study: BLAKE3 of the engine version, the study's kind and the
/// plan's canonical JSON, hex. Two requests that mean the same study get the same id, on any
/// machine, until the engine version changes (the service caches studies by it).
pub(crate) fn study_id(kind: &str, plan: &impl Serialize) -> String {
    let mut hasher = blake3::Hasher::new();
    hasher.update(ENGINE_VERSION.as_bytes());
    hasher.update(b"\n");
    hasher.update(kind.as_bytes());
    hasher.update(b"\n");
    hasher.update(&serde_json::to_vec(plan).expect("a normalised study always serialises"));
    hasher.finalize().to_hex().to_string()
}

/// Reports a study whose cost exceeds the limit (pointer: the whole request).
pub(crate) fn check_cost(cost: StudyCost, limits: &StudyLimits, problems: &mut Problems) {
    if cost.max_events > limits.max_events {
        problems.push(
            "",
            json!(cost.max_events),
            format!("at most {} events per study", limits.max_events),
            "the study needs more events than this service computes in one study; \
             use fewer p values, impact positions, parameter values, targets or scan points",
        );
    }
}

/// The checked study, unless it or its cost (over `limits.max_events`, pointer `""`) has a
/// problem: the common end of every request's normalisation.
pub(crate) fn checked<T>(
    study: Option<T>,
    cost: impl Fn(&T) -> StudyCost,
    limits: &StudyLimits,
    mut problems: Problems,
) -> Result<T, InvalidCase> {
    if let Some(study) = &study {
        check_cost(cost(study), limits, &mut problems);
    }
    problems.into_result(study)
}

/// A boolean option with a default.
pub(crate) fn flag(value: Option<bool>) -> bool {
    value.unwrap_or(false)
}

/// Values of a configurable list: the count check shared by grids and parameter ranges.
pub(crate) fn count_in_range(
    pointer: &str,
    count: usize,
    max: usize,
    what: &str,
    problems: &mut Problems,
) -> bool {
    if count == 0 || count > max {
        problems.push(pointer, json!(count), format!("1 to {max} {what}"), format!("wrong number of {what}"));
        false
    } else {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::{Progress, ProgressShare};

    /// A share counts its events as the fraction moves, never back and never beyond its
    /// total (NaN and out-of-range fractions clamped), all of them once finished, and passes
    /// a cancellation on.
    #[test]
    fn a_share_counts_its_events_as_the_fraction_moves() {
        let progress = Progress::new();
        progress.count_events(3); // an earlier unit's
        let share = ProgressShare::new(&progress, 10);
        assert!(share.reach(0.46));
        assert_eq!(progress.events_done(), 3 + 4);
        for fraction in [0.2, f64::NAN, -1.0] {
            share.reach(fraction);
            assert_eq!(progress.events_done(), 3 + 4, "fraction {fraction}");
        }
        share.reach(7.0);
        assert_eq!(progress.events_done(), 3 + 10);
        share.finish();
        assert_eq!(progress.events_done(), 3 + 10);
        let other = ProgressShare::new(&progress, 5);
        progress.cancel();
        assert!(!other.reach(0.5));
        other.finish();
        assert_eq!(progress.events_done(), 3 + 10 + 5);
    }
}
