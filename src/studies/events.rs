//! The events of a study: how each one is obtained — counted in a [`Progress`], stopped by
//! its cancellation, and, when the caller gives an [`EventCache`], looked up there before it
//! is computed.
//!
//! The library knows nothing of where summaries are cached; a service implements
//! [`EventCache`] over its own case cache. The key is the id a single case would have:
//! [`NormalisedBase::case_at`]`(p, ξ0)`[`.id()`](crate::case::NormalisedCase::id), a hash of
//! the whole normalised case (parameters, guide model, guide series, integrator and tolerance,
//! bounds, SI scales, and `history.points = 0`) and the engine version. A cached summary is
//! therefore one for *exactly* the event the study would compute: same inputs, same engine,
//! same (deterministic) numbers, so a study's result does not depend on what was cached.
//!
//! Only events of the study's own guide are looked up. Events of the comparison guide
//! (linear, continuity factor) are computed in the comparison guide's scales and converted
//! back; no single case has their id, so they are always computed.
//!
//! Without a cache nothing is hashed: the plain `run` of a study costs what it did before.

use super::amplification::ComparisonModel;
use super::base::NormalisedBase;
use super::Progress;
use crate::engine::{self, EventError, Parameters, Summary};

/// Summaries of single-event cases, by case id (see the module documentation for the key).
///
/// Called from the study's worker threads, once per event of the study's guide, before the
/// event is computed; it must be cheap compared with an event (~50–80 µs). Studies only
/// *read*: see [`Events`] for why they do not store what they compute.
pub trait EventCache: Sync {
    /// The summary of the single-event case whose [`NormalisedCase::id`] is `case_id`, if
    /// held.
    ///
    /// [`NormalisedCase::id`]: crate::case::NormalisedCase::id
    fn summary(&self, case_id: &str) -> Option<Summary>;
}

/// Where a study's events come from: its [`Progress`] (counting and cancellation) and an
/// optional [`EventCache`].
///
/// Read-only on purpose. What a service caches for a single case is its whole result
/// document, and that needs more than a study has (the integrator's effort and error
/// estimate, histories); a study of 400 000 events storing each would also evict the single
/// cases clients ask for again, for events nobody asks for singly (most worst-case events sit
/// at refinement points like ξ0 = 0.4172…). A repeated study is a hit on its own id instead.
#[derive(Clone, Copy)]
pub struct Events<'a> {
    progress: &'a Progress,
    cache: Option<&'a dyn EventCache>,
}

impl<'a> Events<'a> {
    /// Every event computed, counted in `progress`.
    pub fn new(progress: &'a Progress) -> Self {
        Events { progress, cache: None }
    }

    /// Events looked up in `cache` first (a hit counts in `progress` like a computed event).
    pub fn with_cache(progress: &'a Progress, cache: &'a dyn EventCache) -> Self {
        Events { progress, cache: Some(cache) }
    }

    /// The progress the events are counted in.
    pub fn progress(&self) -> &'a Progress {
        self.progress
    }

    /// One event of `base` at `(p, ξ0)`: the study's guide, or the comparison guide (in the
    /// base's scales). `Err(None)`: the study was cancelled before the event started.
    pub(crate) fn event(
        &self,
        base: &NormalisedBase,
        (p, xi0): (f64, f64),
        comparison: Option<&ComparisonModel>,
    ) -> Result<Summary, Option<EventError>> {
        if self.progress.is_cancelled() {
            return Err(None);
        }
        let cached = match (self.cache, comparison) {
            (Some(cache), None) => cache.summary(&base.case_at(p, xi0).id()),
            _ => None,
        };
        let summary = match cached {
            Some(summary) => Ok(summary),
            None => {
                let parameters = Parameters { p, xi0, ..Parameters::from(base.parameters) };
                let settings = &base.engine_settings;
                match comparison {
                    None => engine::simulate_event(&parameters, settings).map(|e| e.summary),
                    Some(model) => model.simulate(&parameters, settings),
                }
            }
        };
        self.progress.count_event();
        summary.map_err(Some)
    }
}
