//! Monte Carlo over misalignment seeds: the same shaft run with many generated misalignments.
//! (Types only so far; the units and assembly follow.)

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::request::SustainedRequest;

/// Seeds: a count (seeds `0..count`) or an explicit list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(untagged)]
pub enum SeedsInput {
    /// Seeds `0..count`.
    Count(u64),
    /// These seeds.
    List(Vec<u64>),
}

/// The same shaft over many misalignment seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MonteCarloRequest {
    /// The run (its own `misalignment` must be absent).
    pub run: SustainedRequest,
    /// Seeds.
    pub seeds: Option<SeedsInput>,
    /// RMS misalignment, m.
    pub rms_m: Option<f64>,
}

/// A normalised Monte Carlo study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NormalisedMonteCarlo {
    /// Seeds, in order.
    pub seeds: Vec<u64>,
}

/// The distribution over seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MonteCarloResult {
    /// Seeds run.
    pub seeds: Vec<u64>,
}
