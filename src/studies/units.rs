//! Studies cut into independent units of work, so that a study can be spread over many
//! processes and still give the result of one.
//!
//! Every study is a set of independent computations followed by an assembly of tables: an
//! impact sweep is its events (one unit each); worst-case and parametric studies are their
//! worst-case searches (one `find_worst` of one base at one `p` for one guide: a coarse scan
//! and its Brent refinements, which depend on each other and so stay together). [`Units`]
//! names them by index, runs any range of them, and assembles the study's result from all
//! their outputs, in order. A study's own `run_using` is exactly `assemble(run_units(all))`,
//! so a result assembled from units computed anywhere — other threads, other processes, a
//! unit recomputed after its worker died — is the one-process result to the bit: events are
//! deterministic, and the assembly sees the same outputs in the same order.
//!
//! Outputs are serialisable ([`UnitOutput`]): serde_json writes each `f64` in its shortest
//! round-trip form and, with the crate's `float_roundtrip` feature, reads it back to the same
//! bits (tested below).

use std::ops::Range;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::search::Search;
use super::{Events, StudyError};
use crate::engine::Summary;

/// What one unit computed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UnitOutput {
    /// One event's summary (a sweep's unit).
    Event(Summary),
    /// One worst-case search (worst-case and parametric studies).
    Search(Search),
}

/// Outputs that do not fit the study they are assembled into (wrong count or kind): never
/// produced by this crate's own units; a guard against outputs from elsewhere.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mismatch {
    /// Units the study has.
    pub expected: usize,
    /// Outputs given.
    pub given: usize,
}

impl std::fmt::Display for Mismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} unit outputs given for a study of {} units, or of the wrong kind",
            self.given, self.expected
        )
    }
}

impl std::error::Error for Mismatch {}

/// A study as independent units.
///
/// The unit's output is the implementation's own type, so that work defined elsewhere
/// (sustained slamming's Monte Carlo over seeds) can be cut into units without this module
/// knowing its types; the chapter-4 studies all use [`UnitOutput`]. A service that carries
/// units between processes needs `Unit` serialisable.
pub trait Units: Sync {
    /// The study's result.
    type Output;

    /// What one unit computes.
    type Unit: Send;

    /// The expected events of each unit, in order (their count is the number of units).
    fn unit_costs(&self) -> Vec<usize>;

    /// Computes unit `unit` with its events from `events`.
    fn run_unit(&self, unit: usize, events: &Events<'_>) -> Result<Self::Unit, StudyError>;

    /// The result from the outputs of every unit, in order.
    fn assemble(&self, outputs: Vec<Self::Unit>) -> Result<Self::Output, Mismatch>;

    /// Computes the units of `units`, in parallel on the current rayon pool, in order.
    fn run_units(&self, units: Range<usize>, events: &Events<'_>) -> Result<Vec<Self::Unit>, StudyError> {
        units.into_par_iter().map(|unit| self.run_unit(unit, events)).collect()
    }

    /// Computes every unit and assembles the result (what one process does).
    fn run_all(&self, events: &Events<'_>) -> Result<Self::Output, StudyError> {
        let outputs = self.run_units(0..self.unit_costs().len(), events)?;
        Ok(self.assemble(outputs).expect("a study's own units assemble"))
    }
}

/// Cuts units of the given costs into contiguous chunks of at least `events_per_chunk`
/// expected events each (the last may be smaller; a unit is never split).
pub fn chunks(costs: &[usize], events_per_chunk: usize) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let (mut start, mut events) = (0, 0);
    for (i, &cost) in costs.iter().enumerate() {
        events += cost;
        if events >= events_per_chunk.max(1) {
            out.push(start..i + 1);
            (start, events) = (i + 1, 0);
        }
    }
    if start < costs.len() {
        out.push(start..costs.len());
    }
    out
}

/// The outputs, each of the kind `pick` takes, when there are `expected` of them.
fn all_of<T>(
    outputs: Vec<UnitOutput>,
    expected: usize,
    pick: fn(UnitOutput) -> Option<T>,
) -> Result<Vec<T>, Mismatch> {
    let mismatch = Mismatch { expected, given: outputs.len() };
    if outputs.len() != expected {
        return Err(mismatch);
    }
    outputs.into_iter().map(|o| pick(o).ok_or_else(|| mismatch.clone())).collect()
}

/// The summaries of outputs that must all be events.
pub(crate) fn events_of(outputs: Vec<UnitOutput>, expected: usize) -> Result<Vec<Summary>, Mismatch> {
    all_of(outputs, expected, |o| match o {
        UnitOutput::Event(s) => Some(s),
        UnitOutput::Search(_) => None,
    })
}

/// The searches of outputs that must all be searches.
pub(crate) fn searches_of(outputs: Vec<UnitOutput>, expected: usize) -> Result<Vec<Search>, Mismatch> {
    all_of(outputs, expected, |o| match o {
        UnitOutput::Search(s) => Some(s),
        UnitOutput::Event(_) => None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_cover_every_unit_once_in_order() {
        let costs = [5, 5, 5, 20, 1, 1];
        let c = chunks(&costs, 10);
        assert_eq!(c, vec![0..2, 2..4, 4..6]);
        assert_eq!(chunks(&costs, 1).len(), costs.len());
        assert_eq!(chunks(&costs, 1000), vec![0..6]);
        assert!(chunks(&[], 10).is_empty());
    }

    #[test]
    fn outputs_cross_json_to_the_bit() {
        // Values whose shortest decimal form needs all 17 digits, and subnormal-adjacent ones.
        let awkward =
            [0.1 + 0.2, 1.0 / 3.0, std::f64::consts::PI * 1e-300, 2.2250738585072014e-308, 1e300 / 7.0];
        for (i, &v) in awkward.iter().enumerate() {
            let peak = crate::engine::Peak { value: v, tau: v * 1.5, xi: v / 3.0 };
            let summary = Summary {
                rebound_position: v,
                contact_time: v * 7.0,
                rebound_velocity: -v,
                rebound_velocity_ratio: v / 11.0,
                max_displacement: peak,
                max_skip_force: peak,
                max_bunton_force: peak,
                max_bending_moment: peak,
                max_tension: peak,
            };
            let json = serde_json::to_vec(&UnitOutput::Event(summary)).unwrap();
            let back: UnitOutput = serde_json::from_slice(&json).unwrap();
            let UnitOutput::Event(back) = back else { panic!("kind changed") };
            assert_eq!(
                back.rebound_velocity_ratio.to_bits(),
                summary.rebound_velocity_ratio.to_bits(),
                "{i}"
            );
            assert_eq!(back.max_tension.xi.to_bits(), summary.max_tension.xi.to_bits(), "{i}");
            assert_eq!(back, summary);
        }
    }
}
