//! Sustained slamming (sustained.md): the skip slamming from guide to guide up the shaft.
//!
//! After one slam the skip leaves the guide faster than it came, crosses its free play and
//! strikes the opposite guide, and so on. This module carries the single-event model of
//! model.md across many contacts: two guide strings A and B, each a chain of identical spans
//! whose contact force is the single-event law [`crate::engine::ForceLaw`] *as it is* (no
//! second implementation of the guide), the skip in free flight between contacts, and every
//! contact start and end located between steps.
//!
//! Pure computation: no I/O, no HTTP, no async, no global state; deterministic to the bit.
//!
//! Map: [`request`] (the document, validation, reduction through the case's own physical
//! reduction, id, cost) → [`shaft`] (guide face offsets per bunton level) → [`run`] (the
//! integrator: Taylor-series steps in contact (`taylor`; RKN6(4) for the exact guide,
//! Dormand–Prince 5(4) with a dashpot), exact free flight, located events) → `maxima` (each
//! contact's maxima between nodes, from their rates) → [`result`] (the SI document: contact
//! table, envelopes, regime, histories).
//!
//! Two levels of model: `corner` (one degree of freedom with the effective mass
//! `m_e = m·I_G/(I_G + m·l_1²)`, the thesis' model carried across contacts) and `rigid_skip`
//! (translation and rotation; the top and bottom plates, each with a face towards A and B).

pub mod assemble;
mod bernstein;
pub mod convergence;
mod maxima;
pub mod monte_carlo;
pub mod request;
pub mod result;
pub mod run;
mod segment;
pub mod shaft;
pub mod sides;
mod taylor;

use std::fmt;

/// `⌊x⌋` as an integer — the span a position lies on — as `x.floor() as i64` gives it
/// (saturating beyond `i64`, 0 for NaN), without the library call that `floor` is on
/// x86-64's baseline (no rounding instruction before SSE4.1): a step takes its plates' spans
/// several times.
#[inline(always)]
pub(crate) fn floor_to_i64(x: f64) -> i64 {
    let truncated = x as i64;
    truncated.saturating_sub(i64::from(truncated as f64 > x))
}

pub use monte_carlo::{MonteCarloRequest, MonteCarloResult, NormalisedMonteCarlo, SeedsInput};
pub use request::{
    InitialInput, Misalignment, MisalignmentInput, NormalisedSustained, SustainedCost, SustainedLimits,
    SustainedModel, SustainedPhysicalInput, SustainedRequest, SustainedSkipInput,
};
pub use result::{ContactTable, SustainedResult};
pub use run::Run;
pub use sides::{Face, Guide, Plate};

/// Why a valid run produced no result. Every bound has its own variant: a run that does not
/// finish within its bounds is an error naming the bound, never a truncated answer.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SustainedError {
    /// More contacts than `SustainedLimits::max_contacts`.
    TooManyContacts {
        /// The bound.
        max_contacts: usize,
        /// Hoisted distance reached, m.
        height_m: f64,
    },
    /// More attempted integration steps than `SustainedLimits::max_steps`.
    TooManySteps {
        /// The bound.
        max_steps: usize,
        /// Hoisted distance reached, m.
        height_m: f64,
    },
    /// More guide-sum work (Fourier terms evaluated) than the budget of 600 per allowed step.
    WorkBudgetExceeded {
        /// The budget, in Fourier terms evaluated.
        budget: u64,
        /// Hoisted distance reached, m.
        height_m: f64,
    },
    /// One contact lasted longer than `solver.max_spans` spans.
    ContactDidNotEnd {
        /// The bound, spans.
        max_spans: f64,
        /// Hoisted distance at the contact's start, m.
        start_height_m: f64,
    },
    /// Two plates loaded the same span of one guide at once: the single-load law of a span
    /// does not apply (sustained.md §3), so the run stops rather than pass it silently.
    TwoPlatesOnOneSpan {
        /// `"A"` or `"B"`.
        guide: String,
        /// The span.
        span: i64,
        /// Hoisted distance, m.
        height_m: f64,
    },
    /// A plate starts inside a (misaligned) guide: the top plate inside the guide opposite its
    /// first impact, or the bottom plate inside either.
    StartsInContact {
        /// `"top"` or `"bottom"`.
        plate: String,
        /// `"A"` or `"B"`.
        guide: String,
        /// Its penetration, m.
        penetration_m: f64,
    },
    /// The guides' offsets close the free play at a bunton level a plate passes: guide B's face
    /// reaches guide A's or beyond it (`C_A + C_B + e_A − e_B ≤ 0`), where no plate can pass
    /// between them.
    FreePlayClosed {
        /// The bunton level (0: the bunton below the first impact).
        level: i64,
        /// The free play there, m (≤ 0).
        free_play_m: f64,
    },
    /// A non-finite number appeared (a defect: reported rather than returned).
    NonFinite {
        /// What it was.
        what: String,
    },
    /// The convergence check's reference run (at a tenth of the tolerance) did not complete.
    ReferenceRun {
        /// Its tolerance.
        reference_tolerance: f64,
        /// Why.
        error: Box<SustainedError>,
    },
    /// The caller's progress callback asked to stop.
    Cancelled,
}

impl fmt::Display for SustainedError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SustainedError::TooManyContacts { max_contacts, height_m } => write!(
                f,
                "the run needed more than {max_contacts} contacts (bound: max_contacts_per_span × spans, at most \
                 max_contacts; reached {height_m:.3} m); \
                 it was abandoned rather than truncated"
            ),
            SustainedError::TooManySteps { max_steps, height_m } => write!(
                f,
                "the run needed more than {max_steps} integration steps (bound: max_steps_per_span × spans, at most \
                 max_steps; reached {height_m:.3} m); \
                 it was abandoned rather than truncated"
            ),
            SustainedError::WorkBudgetExceeded { budget, height_m } => write!(
                f,
                "the run needed more guide-sum work than its budget of {budget} Fourier terms (bound work_budget, \
                 600 per allowed step; reached {height_m:.3} m); it was abandoned rather than truncated"
            ),
            SustainedError::ContactDidNotEnd { max_spans, start_height_m } => write!(
                f,
                "a contact begun at {start_height_m:.3} m lasted more than {max_spans} spans (bound solver.max_spans)"
            ),
            SustainedError::TwoPlatesOnOneSpan { guide, span, height_m } => write!(
                f,
                "both plates loaded span {span} of guide {guide} at once (at {height_m:.3} m): the single-load law of \
                 a span does not apply there; the run was stopped. Plates closer together than a span \
                 (physical/skip/top_plate_above_cg_m + bottom_plate_below_cg_m < physical/span_m) can do this"
            ),
            SustainedError::StartsInContact { plate, guide, penetration_m } => write!(
                f,
                "the {plate} plate starts {} m inside guide {guide} (misalignment larger than its free play)",
                crate::numbers::six_significant(*penetration_m)
            ),
            SustainedError::FreePlayClosed { level, free_play_m } => write!(
                f,
                "the guides' offsets close the free play at bunton level {level}: guide B's face is {} m past \
                 guide A's there (the clearances plus guide A's offset less guide B's), so no plate can pass \
                 between them (misalignment larger than the clearances allow)",
                crate::numbers::six_significant(-free_play_m)
            ),
            SustainedError::NonFinite { what } => {
                write!(f, "the computation produced a non-finite {what}; no result is returned")
            }
            SustainedError::ReferenceRun { reference_tolerance, error } => write!(
                f,
                "the convergence check's reference run (the same case at tolerance {reference_tolerance:e}) did not \
                 complete: {error}"
            ),
            SustainedError::Cancelled => write!(f, "the run was cancelled"),
        }
    }
}

impl std::error::Error for SustainedError {}

impl SustainedError {
    /// Whether the run met a limit of the model rather than a bound of its work: the inputs
    /// must change (the skip's geometry, the misalignment), not the bounds.
    pub fn is_model_limit(&self) -> bool {
        match self {
            SustainedError::TwoPlatesOnOneSpan { .. }
            | SustainedError::StartsInContact { .. }
            | SustainedError::FreePlayClosed { .. } => true,
            SustainedError::ReferenceRun { error, .. } => error.is_model_limit(),
            _ => false,
        }
    }
}

/// Normalises a run's request (`SustainedRequest::normalise`) and checks that the run can
/// start ([`run::check_start`]): a misalignment that closes the free play at a bunton level
/// the plates pass, or a plate's free play at the start — the top plate touching its first
/// guide would already be inside the other, or the bottom plate (at the middle of its free
/// play plus `bottom_plate_offset_m`) inside either — is a problem of the field that made it,
/// answered with the request's other problems' form,
/// rather than a run that is refused once it begins (as a job, after it was accepted). The
/// service and the command line take a run through this; a Monte Carlo study checks every
/// seed's shaft in its own normalisation, at its `rms_m`.
pub fn normalise(
    request: &SustainedRequest,
    limits: &SustainedLimits,
) -> Result<NormalisedSustained, Vec<crate::case::FieldError>> {
    let case = request.normalise(limits)?;
    match run::check_start(&case) {
        Ok(()) => Ok(case),
        Err(error) => Err(vec![start_problem(&case, &error)]),
    }
}

/// The field a shaft that fails [`run::check_start`] is blamed on: the misalignment where
/// there is one (its RMS, or the table of the guide a plate would be inside — at the level
/// where the free play closes), else the bottom plate's offset (straight guides close no free
/// play).
fn start_problem(case: &NormalisedSustained, error: &SustainedError) -> crate::case::FieldError {
    let (guide, level) = match error {
        SustainedError::StartsInContact { guide, .. } => (guide.as_str(), None),
        SustainedError::FreePlayClosed { level, .. } => ("B", Some(*level)),
        _ => ("", None),
    };
    let allowed = format!(
        "guides that leave the free play open at every bunton level the plates pass and each plate clear of \
         both at the start (clearances {} m and {} m: the top plate touching guide {} clear of the other, the \
         bottom plate at the middle of its free play plus bottom_plate_offset_m clear of either)",
        case.clearance_a_m,
        case.clearance_b_m,
        case.first_impact_guide.name()
    );
    let (pointer, value) = match &case.misalignment {
        Misalignment::Generated { rms_m, .. } => {
            ("/misalignment/rms_m".to_string(), serde_json::json!(rms_m))
        }
        Misalignment::Table { first_level, a_m, b_m } => {
            let (name, values) = if guide == "A" { ("a_m", a_m) } else { ("b_m", b_m) };
            match level.map(|level| (level - first_level) as usize).filter(|&i| i < values.len()) {
                Some(i) => (format!("/misalignment/{name}/{i}"), serde_json::json!(values[i])),
                None => (format!("/misalignment/{name}"), serde_json::json!(values)),
            }
        }
        Misalignment::None => {
            ("/initial/bottom_plate_offset_m".to_string(), serde_json::json!(case.bottom_plate_offset_m))
        }
    };
    crate::case::FieldError { pointer, value, allowed, message: error.to_string() }
}

/// Runs `case` and assembles its result document.
///
/// `progress` is called now and then (at least once per contact) with the fraction of the
/// hoisting distance done, in `[0, 1]`; when it returns `false` the run stops with
/// [`SustainedError::Cancelled`]. Deterministic: the same case gives a bit-identical result on
/// any thread. With `settings.convergence_check` the case is run again at a tenth of its
/// tolerance and the result carries the comparison ([`convergence`]).
pub fn simulate(
    case: &NormalisedSustained,
    progress: &dyn Fn(f64) -> bool,
) -> Result<SustainedResult, SustainedError> {
    if !case.settings.convergence_check {
        let run = run::run(case, progress)?;
        return assemble::result(case, &run);
    }
    // The progress over both runs, by their expected shares of the work.
    let share = 1.0 / request::CONVERGENCE_CHECK_COST;
    let run = run::run(case, &|f| progress(f * share))?;
    let mut result = assemble::result(case, &run)?;
    let check = convergence::check(case, &result, &|f| progress(share + (1.0 - share) * f))?;
    result.convergence_check = Some(check);
    Ok(result)
}

#[cfg(test)]
mod tests {
    use super::floor_to_i64;

    #[test]
    fn the_span_of_a_position_is_its_floor() {
        for x in
            [-1e300, -3.5, -1.0, -0.5, -0.0, 0.0, 1e-300, 0.999_999_999_999_999_9, 1.0, 2.7, 4.5e15, 1e300]
        {
            assert_eq!(floor_to_i64(x), x.floor() as i64, "{x}");
        }
        assert_eq!(floor_to_i64(f64::NAN), 0);
        assert_eq!(floor_to_i64(f64::NEG_INFINITY), i64::MIN);
        assert_eq!(floor_to_i64(f64::INFINITY), i64::MAX);
    }
}
