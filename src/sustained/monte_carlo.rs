//! Monte Carlo over misalignment seeds: the same shaft run with many generated misalignments
//! of one RMS, and the distribution of what matters for design — the largest bunton force of
//! each run — with the fraction of runs whose lateral energy grows.
//!
//! One unit of work is one seed (one whole sustained run: its contacts depend on each other,
//! so a run is never split), so the shared work queue can spread the seeds over replicas
//! ([`Units`]); the result assembled from the units is the one-process result to the bit (each
//! run is deterministic and its [`SeedOutcome`] crosses JSON exactly).

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use utoipa::ToSchema;

use super::request::{
    Misalignment, MisalignmentInput, NormalisedSustained, SustainedLimits, SustainedModel, SustainedRequest,
    SustainedSettings,
};
use super::result::SustainedInputs;
use super::{simulate, SustainedError};
use crate::case::{DimensionlessParameters, FieldError, InvalidCase, Scales, ENGINE_VERSION};
use crate::studies::units::{Mismatch, Units};
use crate::studies::{Events, ProgressShare, StudyError};

/// Seeds: a count (the seeds `0..count`) or an explicit list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(
    untagged,
    expecting = "a count of seeds (an integer, 1 ≤ count ≤ 100000) or a list of seeds (non-negative integers)"
)]
pub enum SeedsInput {
    /// The seeds `0..count`.
    Count(u64),
    /// These seeds, in this order, each once.
    List(Vec<u64>),
}

/// The same shaft over many misalignment seeds.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MonteCarloRequest {
    /// The run, without `misalignment` (each seed supplies its own).
    #[schema(value_type = Option<MonteCarloRun>)]
    pub run: Option<SustainedRequest>,
    /// How many seeds (`0..count`) or which.
    #[schema(value_type = Option<SeedsInput>)]
    pub seeds: Option<SeedsInput>,
    /// RMS of the generated misalignment, m (0 ≤ rms_m ≤ the service's
    /// `max_misalignment_rms_m`, default limit 0.1).
    #[schema(example = 0.002, minimum = 0.0, maximum = 0.1)]
    pub rms_m: Option<f64>,
    /// Bins of the histogram of the largest bunton force (default 20; 1 ≤ bins ≤ 1000).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub histogram_bins: Option<u64>,
}

/// The schema of a Monte Carlo study's `run`: a sustained run's request as the library takes
/// it, under a name of its own. The route of a single run accepts one member more, `async`
/// (run as a job), and its body's schema says so under the name `SustainedRequest`; a run
/// inside a study is never a job of its own, so `async` there is an unknown field. Sharing one
/// name, one of the two schemas was lost from the OpenAPI document.
pub struct MonteCarloRun;

impl utoipa::PartialSchema for MonteCarloRun {
    /// The run's schema as it is; the service's OpenAPI document then removes `misalignment`
    /// and `convergence_check`, which the study refuses (`service::openapi`, `sustained_rules`:
    /// absent rather than null-only, which openapi-fetch types `never`, or `enum: [false,
    /// null]`, over which openapi-python-client dropped the whole component).
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        <SustainedRequest as utoipa::PartialSchema>::schema()
    }
}

impl ToSchema for MonteCarloRun {
    fn name() -> std::borrow::Cow<'static, str> {
        "MonteCarloRun".into()
    }

    fn schemas(schemas: &mut Vec<(String, utoipa::openapi::RefOr<utoipa::openapi::schema::Schema>)>) {
        <SustainedRequest as ToSchema>::schemas(schemas)
    }
}

/// Most seeds a Monte Carlo study may have (the service may lower it).
pub const MAX_SEEDS: usize = 100_000;

/// A normalised Monte Carlo study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NormalisedMonteCarlo {
    /// The run of the first seed; every seed's run differs only in its seed.
    pub base: NormalisedSustained,
    /// RMS misalignment, m.
    pub rms_m: f64,
    /// The seeds, in order.
    pub seeds: Vec<u64>,
    /// Histogram bins.
    pub histogram_bins: usize,
}

/// What one seed's run gave, or why it gave nothing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedOutcome {
    /// The seed.
    pub seed: u64,
    /// Largest bunton force of the run, N.
    pub max_bunton_force_n: f64,
    /// Largest contact force on the skip, N.
    pub max_skip_force_n: f64,
    /// Largest bending moment, N·m.
    pub max_bending_moment_n_m: f64,
    /// Contacts.
    pub contacts: usize,
    /// The run's regime classification.
    pub classification: String,
}

/// The distribution of the largest bunton force over the seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MonteCarloResult {
    /// Stable id of the normalised study.
    pub id: String,
    /// Engine version.
    pub engine_version: String,
    /// The model level of every run.
    pub model: SustainedModel,
    /// RMS of the generated misalignment, m.
    pub rms_m: f64,
    /// The inputs of every seed's run, SI, defaults filled in: the same for all seeds but the
    /// misalignment's seed (`misalignment` here is the first seed's).
    pub inputs: SustainedInputs,
    /// The single-event parameters of the first impact with `m_e`.
    pub parameters: DimensionlessParameters,
    /// SI scales with `m_e`.
    pub scales: Scales,
    /// Numerical settings of every run.
    pub settings: SustainedSettings,
    /// The seeds run, in order.
    pub seeds: Vec<u64>,
    /// Each seed's largest bunton force, N (in the order of `seeds`).
    pub max_bunton_force_n: Vec<f64>,
    /// Each seed's regime classification.
    pub classification: Vec<String>,
    /// Quantiles of the largest bunton force: probabilities and values (N), linear
    /// interpolation between order statistics.
    pub quantiles: Quantiles,
    /// Histogram of the largest bunton force.
    pub histogram: Histogram,
    /// Fraction of the runs classified `growing`.
    pub fraction_growing: f64,
    /// Mean of the largest bunton force, N.
    pub mean_max_bunton_force_n: f64,
}

/// Quantiles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Quantiles {
    /// Probabilities.
    pub probability: Vec<f64>,
    /// Values, N.
    pub value_n: Vec<f64>,
}

/// A histogram: `counts[i]` runs in `[edges[i], edges[i+1])` (the last bin closed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Histogram {
    /// Bin edges, N.
    pub edges_n: Vec<f64>,
    /// Runs per bin.
    pub counts: Vec<usize>,
}

impl MonteCarloRequest {
    /// Checks everything; every problem is reported (the run's under `/run`).
    pub fn normalise(&self, limits: &SustainedLimits) -> Result<NormalisedMonteCarlo, InvalidCase> {
        let mut errors: Vec<FieldError> = Vec::new();
        let mut push = |pointer: &str, value: Value, allowed: &str, message: &str| {
            errors.push(FieldError {
                pointer: pointer.to_string(),
                value,
                allowed: allowed.to_string(),
                message: message.to_string(),
            })
        };
        let max = limits.max_misalignment_rms_m;
        let rms = match self.rms_m {
            Some(r) if r.is_finite() && (0.0..=max).contains(&r) => {
                Some(crate::numbers::fold_negative_zero(r))
            }
            Some(r) => {
                push("/rms_m", json!(r), &format!("0 ≤ rms_m ≤ {max}"), "out of range");
                None
            }
            None => {
                push("/rms_m", Value::Null, &format!("0 ≤ rms_m ≤ {max}"), "required");
                None
            }
        };
        let seeds: Option<Vec<u64>> = match &self.seeds {
            Some(SeedsInput::Count(n)) if *n >= 1 && *n <= MAX_SEEDS as u64 => Some((0..*n).collect()),
            Some(SeedsInput::List(list)) if !list.is_empty() && list.len() <= MAX_SEEDS => {
                // A seed given twice is one shaft counted twice: the distribution would weigh
                // it double (a list is a sample of shafts, each drawn once).
                let mut first_at = std::collections::HashMap::with_capacity(list.len());
                let repeated = list
                    .iter()
                    .enumerate()
                    .find_map(|(i, &seed)| first_at.insert(seed, i).map(|first| (first, i, seed)));
                match repeated {
                    None => Some(list.clone()),
                    Some((first, i, seed)) => {
                        push(
                            &format!("/seeds/{i}"),
                            json!(seed),
                            "distinct seeds (each seed is one shaft)",
                            &format!("seed {seed} is given twice, at /seeds/{first} and /seeds/{i}"),
                        );
                        None
                    }
                }
            }
            other => {
                push(
                    "/seeds",
                    serde_json::to_value(other).unwrap_or(Value::Null),
                    &format!("a count 1 ≤ seeds ≤ {MAX_SEEDS}, or a list of 1 to {MAX_SEEDS} seeds"),
                    if other.is_none() { "required" } else { "out of range" },
                );
                None
            }
        };
        let bins = match self.histogram_bins {
            None => Some(20),
            Some(b) if (1..=1000).contains(&b) => Some(b as usize),
            Some(b) => {
                push("/histogram_bins", json!(b), "1 ≤ histogram_bins ≤ 1000", "out of range");
                None
            }
        };
        let base = match &self.run {
            None => {
                push("/run", Value::Null, "a sustained-slamming request", "required");
                None
            }
            Some(run) => {
                if run.misalignment.is_some() {
                    push(
                        "/run/misalignment",
                        serde_json::to_value(&run.misalignment).unwrap_or(Value::Null),
                        "absent (the study generates each seed's misalignment from rms_m)",
                        "given twice",
                    );
                }
                if let Some(true) = run.convergence_check {
                    push(
                        "/run/convergence_check",
                        json!(true),
                        "false or absent",
                        "a study's runs are not checked one by one (its answer is the distribution over the seeds); \
                         check one seed's run on its own with POST /v1/sustained-slamming",
                    );
                }
                let mut run = run.clone();
                // (Refused above: its own checks against the tolerance would only repeat it.)
                run.convergence_check = None;
                let first = seeds.as_ref().and_then(|s| s.first().copied()).unwrap_or(0);
                run.misalignment = Some(MisalignmentInput {
                    rms_m: Some(rms.unwrap_or(0.0)),
                    seed: Some(first),
                    ..Default::default()
                });
                match run.normalise(limits) {
                    Ok(n) => Some(n),
                    Err(run_errors) => {
                        for mut e in run_errors {
                            if !e.pointer.starts_with("/misalignment") {
                                e.pointer = format!("/run{}", e.pointer);
                                errors.push(e);
                            }
                        }
                        None
                    }
                }
            }
        };
        match (base, rms, seeds, bins) {
            (Some(base), Some(rms_m), Some(seeds), Some(histogram_bins)) if errors.is_empty() => {
                let study = NormalisedMonteCarlo { base, rms_m, seeds, histogram_bins };
                // The studies' bound on work per request, in their unit (single events), before
                // the seeds' shafts are looked at: that look visits every bunton level of every
                // seed, so its own work follows the study's size.
                let events = study.unit_costs().iter().sum::<usize>();
                if events > limits.max_study_events {
                    return Err(InvalidCase {
                        errors: vec![FieldError {
                            pointer: String::new(),
                            value: json!(events),
                            allowed: format!("at most {} events per study", limits.max_study_events),
                            message: "the Monte Carlo study needs more work (in single events' worth) than \
                                      this service computes in one study; use fewer seeds or spans"
                                .into(),
                        }],
                    });
                }
                // Every seed's shaft must let the run start (a guide reaching into a plate's
                // free play is an invalid start). Checked here for all seeds — a few
                // microseconds each — rather than failing the whole study at that seed.
                for unit in 0..study.seeds.len() {
                    if let Err(e) = super::run::check_start(&study.case_of(unit)) {
                        let c = &study.base;
                        return Err(InvalidCase {
                            errors: vec![FieldError {
                                pointer: "/rms_m".to_string(),
                                value: json!(rms_m),
                                allowed: format!(
                                    "an RMS at which no seed's guides close the free play at a bunton level \
                                     the plates pass or reach into a plate's at the start (clearances {} m \
                                     and {} m)",
                                    c.clearance_a_m, c.clearance_b_m
                                ),
                                message: format!("seed {}: {e}", study.seeds[unit]),
                            }],
                        });
                    }
                }
                Ok(study)
            }
            _ => Err(InvalidCase { errors }),
        }
    }
}

impl NormalisedMonteCarlo {
    /// Stable id: BLAKE3 of the engine version, a kind tag and the canonical JSON, hex.
    pub fn id(&self) -> String {
        let mut hasher = blake3::Hasher::new();
        hasher.update(ENGINE_VERSION.as_bytes());
        hasher.update(b"\nsustained-monte-carlo\n");
        hasher.update(&serde_json::to_vec(self).expect("a normalised study always serialises"));
        hasher.finalize().to_hex().to_string()
    }

    /// The run of seed number `unit`.
    pub fn case_of(&self, unit: usize) -> NormalisedSustained {
        let mut case = self.base.clone();
        case.misalignment = Misalignment::Generated { rms_m: self.rms_m, seed: self.seeds[unit] };
        case
    }

    /// Expected work of one seed in single events (see [`super::request::SustainedCost`]).
    fn seed_cost(&self) -> usize {
        self.base.cost().events
    }
}

impl MonteCarloResult {
    /// The result as CSV: one line per seed (seed, largest bunton force, classification).
    pub fn csv(&self) -> String {
        let mut csv = crate::studies::csv::Csv::default();
        csv.text("seed", self.seeds.iter().map(|s| s.to_string()))
            .numbers("max_bunton_force_n", &self.max_bunton_force_n)
            .text("classification", self.classification.iter().cloned());
        csv.finish()
    }
}

/// Quantile `probability` of sorted `values` (linear between order statistics).
fn quantile(sorted: &[f64], probability: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let position = probability * (sorted.len() - 1) as f64;
    let below = position.floor() as usize;
    let above = (below + 1).min(sorted.len() - 1);
    sorted[below] + (sorted[above] - sorted[below]) * (position - below as f64)
}

impl Units for NormalisedMonteCarlo {
    type Output = MonteCarloResult;
    type Unit = SeedOutcome;

    fn unit_costs(&self) -> Vec<usize> {
        vec![self.seed_cost(); self.seeds.len()]
    }

    fn run_unit(&self, unit: usize, events: &Events<'_>) -> Result<SeedOutcome, StudyError> {
        let progress = events.progress();
        if progress.is_cancelled() {
            return Err(StudyError::Cancelled { events_done: progress.events_done() });
        }
        let case = self.case_of(unit);
        let seed = self.seeds[unit];
        // The seed's events count as its run goes up the shaft (see [`ProgressShare`]).
        let share = ProgressShare::new(progress, self.seed_cost());
        let result = simulate(&case, &|fraction| share.reach(fraction)).map_err(|error| match error {
            SustainedError::Cancelled => StudyError::Cancelled { events_done: progress.events_done() },
            error => StudyError::Run {
                model_limit: error.is_model_limit(),
                detail: format!("the sustained-slamming run of misalignment seed {seed} failed: {error}"),
            },
        })?;
        share.finish();
        Ok(SeedOutcome {
            seed,
            max_bunton_force_n: result.summary.max_bunton_force_n,
            max_skip_force_n: result.summary.max_skip_force_n,
            max_bending_moment_n_m: result.summary.max_bending_moment_n_m,
            contacts: result.summary.contacts,
            classification: result.regime.classification,
        })
    }

    fn assemble(&self, outputs: Vec<SeedOutcome>) -> Result<MonteCarloResult, Mismatch> {
        let mismatch = Mismatch { expected: self.seeds.len(), given: outputs.len() };
        if outputs.len() != self.seeds.len() {
            return Err(mismatch);
        }
        let mut outcomes = Vec::with_capacity(outputs.len());
        for (output, &seed) in outputs.into_iter().zip(&self.seeds) {
            if output.seed != seed {
                return Err(mismatch);
            }
            outcomes.push(output);
        }
        let forces: Vec<f64> = outcomes.iter().map(|o| o.max_bunton_force_n).collect();
        let mut sorted = forces.clone();
        sorted.sort_by(f64::total_cmp);
        let probability = vec![0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99, 1.0];
        let value_n = probability.iter().map(|&p| quantile(&sorted, p)).collect();
        let (low, high) = (sorted[0], sorted[sorted.len() - 1]);
        let bins = self.histogram_bins;
        let width = (high - low) / bins as f64;
        let edges_n: Vec<f64> =
            (0..=bins).map(|i| if i == bins { high } else { low + width * i as f64 }).collect();
        let mut counts = vec![0usize; bins];
        for &f in &forces {
            let index = if width > 0.0 { (((f - low) / width) as usize).min(bins - 1) } else { 0 };
            counts[index] += 1;
        }
        let growing = outcomes.iter().filter(|o| o.classification == "growing").count();
        Ok(MonteCarloResult {
            id: self.id(),
            engine_version: ENGINE_VERSION.to_string(),
            model: self.base.model,
            rms_m: self.rms_m,
            inputs: SustainedInputs::of(&self.case_of(0)),
            parameters: self.base.first_impact,
            scales: self.base.scales,
            settings: self.base.settings,
            seeds: self.seeds.clone(),
            mean_max_bunton_force_n: forces.iter().sum::<f64>() / forces.len() as f64,
            max_bunton_force_n: forces,
            classification: outcomes.into_iter().map(|o| o.classification).collect(),
            quantiles: Quantiles { probability, value_n },
            histogram: Histogram { edges_n, counts },
            fraction_growing: growing as f64 / self.seeds.len() as f64,
        })
    }
}
