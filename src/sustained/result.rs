//! The sustained-slamming result document (api-contract.md, "Sustained slamming"), SI.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::request::{Misalignment, NormalisedSustained, SustainedModel, SustainedSettings};
use super::sides::Guide;
use crate::case::{DimensionlessParameters, GuideModelInput, GuideShape, Scales};

/// The contact table, columnar: one entry per contact in every column, in order of start.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ContactTable {
    /// `"A"` or `"B"`.
    pub guide: Vec<String>,
    /// `"top"` or `"bottom"`.
    pub plate: Vec<String>,
    /// Hoisted distance since the first impact at the contact's start, m.
    pub start_height_m: Vec<f64>,
    /// Hoisted distance at its end, m (the run's end for a contact that had not ended).
    pub end_height_m: Vec<f64>,
    /// The span the plate was on at the start (span k lies between bunton levels k and k+1;
    /// level 0 is the bunton below the first impact).
    pub span: Vec<i64>,
    /// Normal velocity of the plate into the guide at the start, m/s.
    pub impact_velocity_m_s: Vec<f64>,
    /// Normal velocity of the plate away from the guide at the end, m/s (for a contact that
    /// had not ended, at the run's end: it may be negative, the plate still moving in).
    pub rebound_velocity_m_s: Vec<f64>,
    /// Largest contact force on the skip (guide plus dashpot), N.
    pub max_skip_force_n: Vec<f64>,
    /// Largest force on one bunton, N.
    pub max_bunton_force_n: Vec<f64>,
    /// The bunton level that carried it.
    pub bunton_level: Vec<i64>,
    /// Largest bending moment of the guide at the plate, N·m.
    pub max_bending_moment_n_m: Vec<f64>,
    /// Largest penetration of the plate into the guide's nominal (unloaded) face, m.
    pub max_penetration_m: Vec<f64>,
    /// Contact time, s (until the run's end for a contact that had not ended).
    pub contact_time_s: Vec<f64>,
    /// `false` for a contact still in progress when the run reached its hoisting distance: the
    /// run covers exactly that distance, so such a contact is cut there, with its maxima so far.
    pub ended: Vec<bool>,
}

impl ContactTable {
    /// Number of contacts.
    pub fn len(&self) -> usize {
        self.guide.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.guide.is_empty()
    }
}

/// Largest bunton force at each bunton level, per guide.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct BuntonEnvelope {
    /// Bunton level (0: the bunton below the first impact).
    pub level: Vec<i64>,
    /// Height of the level above level 0, m.
    pub height_m: Vec<f64>,
    /// Largest force on the level's bunton of guide A, N (0: never loaded).
    pub guide_a_max_bunton_force_n: Vec<f64>,
    /// The same for guide B, N.
    pub guide_b_max_bunton_force_n: Vec<f64>,
    /// The larger of the two, N.
    pub max_bunton_force_n: Vec<f64>,
}

/// Largest bending moment in each span, per guide.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SpanEnvelope {
    /// Span index (span k lies between levels k and k+1).
    pub span: Vec<i64>,
    /// Guide A, N·m.
    pub guide_a_max_bending_moment_n_m: Vec<f64>,
    /// Guide B, N·m.
    pub guide_b_max_bending_moment_n_m: Vec<f64>,
    /// The larger of the two, N·m.
    pub max_bending_moment_n_m: Vec<f64>,
}

/// Envelopes over the run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Envelopes {
    /// Per bunton level and guide.
    pub buntons: BuntonEnvelope,
    /// Per span and guide.
    pub spans: SpanEnvelope,
}

/// Resampled histories over the run, columnar (evenly spaced in time, both ends included).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SustainedHistory {
    /// Time since the first impact, s.
    pub time_s: Vec<f64>,
    /// Hoisted distance since the first impact, m.
    pub height_m: Vec<f64>,
    /// Lateral displacement of the centre of gravity, towards guide A positive, m (corner: the
    /// top plate's lateral position).
    pub d_m: Vec<f64>,
    /// Rotation of the skip, rad (top towards A positive; corner: absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta_rad: Option<Vec<f64>>,
    /// Lateral position of the top plate, m.
    pub top_plate_y_m: Vec<f64>,
    /// Gap between the top plate and guide A's (misaligned, unloaded) face, m; negative: contact.
    pub top_gap_a_m: Vec<f64>,
    /// Gap to guide B, m.
    pub top_gap_b_m: Vec<f64>,
    /// Contact force of guide A on the top plate, N.
    pub top_force_a_n: Vec<f64>,
    /// Contact force of guide B on the top plate, N.
    pub top_force_b_n: Vec<f64>,
    /// Lateral position of the bottom plate, m (rigid skip only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bottom_plate_y_m: Option<Vec<f64>>,
    /// Gap between the bottom plate and guide A, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bottom_gap_a_m: Option<Vec<f64>>,
    /// Gap to guide B, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bottom_gap_b_m: Option<Vec<f64>>,
    /// Contact force of guide A on the bottom plate, N.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bottom_force_a_n: Option<Vec<f64>>,
    /// Contact force of guide B on the bottom plate, N.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bottom_force_b_n: Option<Vec<f64>>,
}

/// Impact velocity of contact n+1 against that of contact n.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ReturnMap {
    /// Impact velocity of contact n, m/s.
    pub impact_velocity_m_s: Vec<f64>,
    /// Impact velocity of contact n+1, m/s.
    pub next_impact_velocity_m_s: Vec<f64>,
}

/// Whether the lateral motion decays, stays bounded or grows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Regime {
    /// Lateral kinetic energy of the skip (`½m·ḋ² + ½I_G·θ̇²`; corner `½m_e·ẏ²`) at the end of
    /// each contact that ended (not those cut at the run's end: `contacts.ended`), J.
    pub kinetic_energy_j: Vec<f64>,
    /// Hoisted distance at the end of each of those contacts, m.
    pub end_height_m: Vec<f64>,
    /// Growth of the lateral kinetic energy per span: `exp(s) − 1` with `s` the least-squares
    /// slope of `ln E` against the hoisted distance in spans, over the whole run.
    pub growth_per_span: f64,
    /// The same over the last half of the run (by hoisted distance).
    pub last_half_growth_per_span: f64,
    /// Mean kinetic energy after the contacts of the last half, J.
    pub last_half_mean_j: f64,
    /// Largest kinetic energy after a contact of the last half, J.
    pub last_half_max_j: f64,
    /// Largest kinetic energy after any contact, J.
    pub max_j: f64,
    /// `"decaying"`, `"bounded"` or `"growing"`.
    pub classification: String,
    /// The rule the classification applied, in words.
    pub criterion: String,
    /// The return map of the impact velocities.
    pub return_map: ReturnMap,
}

/// How often two plates loaded adjacent spans of one guide at once (sustained.md §3): the
/// bunton between them is shared, which the single-span law does not couple.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct AdjacentSpanOverlaps {
    /// Number of times it began.
    pub count: usize,
    /// Hoisted distance over which it lasted, m.
    pub hoisted_distance_m: f64,
    /// That distance over the run's hoisted distance.
    pub fraction_of_run: f64,
}

/// Numerical effort and accuracy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SustainedAccuracy {
    /// The integrator in contact: `"taylor_14"` (the plates' Taylor series to order 14, each
    /// step as long as its last terms allow at the tolerance: undamped contacts on a Fourier
    /// guide), `"rkn6_4"` (the Runge–Kutta–Nyström pair RKN6(4)6FM of the single event:
    /// undamped contacts on the exact guide) or `"dormand_prince_5_4"` (with a dashpot, whose
    /// force depends on the velocity), with located contact starts and ends; free flight is
    /// exact.
    pub method: String,
    /// Local relative tolerance per step.
    pub tolerance: f64,
    /// Steps accepted.
    pub steps: usize,
    /// Steps rejected by the error control.
    pub rejected_steps: usize,
    /// Force-law solves.
    pub force_solves: usize,
    /// Sum of the accepted steps' local error estimates relative to the solution's scale.
    /// A measure of the integration, not a bound on the results: each contact's start
    /// depends on all before it, so in a growing (or chaotic) run late contacts can differ
    /// far more than this between tolerances. Rerun at a tighter `solver.tolerance` and
    /// compare, as docs/sustained-slamming.md ("How far one run can be trusted") does.
    pub estimated_relative_error: f64,
    /// Whether contact starts, ends and maxima were located between steps (always true).
    pub located_between_steps: bool,
}

/// The largest values of the whole run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SustainedSummary {
    /// Number of contacts.
    pub contacts: usize,
    /// Largest contact force on the skip, N.
    pub max_skip_force_n: f64,
    /// Largest bunton force, N.
    pub max_bunton_force_n: f64,
    /// It as a fraction of the skip's weight `m·g` (g = 9.81 m/s²; the thesis quotes field
    /// values of 0.18 with rollers bottomed out and 0.46 with rollers backed off).
    pub max_bunton_force_over_weight: f64,
    /// Largest bending moment, N·m.
    pub max_bending_moment_n_m: f64,
    /// Largest impact velocity, m/s.
    pub max_impact_velocity_m_s: f64,
    /// Hoisted distance of the run, m: `spans` spans (a contact still open there is cut at it).
    pub hoisted_distance_m: f64,
}

/// The run's inputs in SI, as normalised (defaults filled in): what a report prints beside the
/// results, so that a result document says what it is the result of.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SustainedInputs {
    /// Skip mass, kg.
    pub mass_kg: f64,
    /// Skip moment of inertia about its centre of gravity, kg·m².
    pub inertia_kg_m2: f64,
    /// Top slipper plate above the centre of gravity, m.
    pub top_plate_above_cg_m: f64,
    /// Bottom slipper plate below the centre of gravity, m.
    pub bottom_plate_below_cg_m: f64,
    /// Effective mass at the top plate `m·I_G/(I_G + m·l_1²)`, kg.
    pub effective_mass_kg: f64,
    /// Free play to guide A, m.
    pub clearance_a_m: f64,
    /// Free play to guide B, m.
    pub clearance_b_m: f64,
    /// Hoisting speed, m/s.
    pub hoisting_speed_m_s: f64,
    /// Impact velocity of the top plate into its first guide, m/s.
    pub impact_velocity_m_s: f64,
    /// Hoisting distance asked for, spans.
    pub spans: f64,
    /// Bottom plate offset from the middle of its free play at the start, m.
    pub bottom_plate_offset_m: f64,
    /// Bottom plate lateral velocity at the start, m/s.
    pub bottom_plate_velocity_m_s: f64,
    /// Contact damping ratio ζ (0: the thesis' undamped model).
    pub contact_damping_ratio: f64,
    /// Guide misalignment.
    pub misalignment: Misalignment,
    /// The guide the top plate strikes first.
    pub first_impact_guide: Guide,
    /// Axial behaviour of the guides (`secondary_stiffening` or `linear`).
    pub guide_model: GuideModelInput,
    /// The guide's shape representation (Fourier terms, or the exact closed form).
    pub guide_shape: GuideShape,
}

impl SustainedInputs {
    /// The inputs of a normalised run: every choice that changes its result, as the run used it.
    pub fn of(case: &NormalisedSustained) -> SustainedInputs {
        SustainedInputs {
            mass_kg: case.skip.mass_kg,
            inertia_kg_m2: case.skip.inertia_kg_m2,
            top_plate_above_cg_m: case.skip.top_plate_above_cg_m,
            bottom_plate_below_cg_m: case.skip.bottom_plate_below_cg_m,
            effective_mass_kg: case.skip.effective_mass_kg,
            clearance_a_m: case.clearance_a_m,
            clearance_b_m: case.clearance_b_m,
            hoisting_speed_m_s: case.hoisting_speed_m_s,
            impact_velocity_m_s: case.impact_velocity_m_s,
            spans: case.spans,
            bottom_plate_offset_m: case.bottom_plate_offset_m,
            bottom_plate_velocity_m_s: case.bottom_plate_velocity_m_s,
            contact_damping_ratio: case.contact_damping_ratio,
            misalignment: case.misalignment.clone(),
            first_impact_guide: case.first_impact_guide,
            guide_model: case.span_law.guide_model,
            guide_shape: case.span_law.guide_shape,
        }
    }
}

/// The result of a sustained-slamming run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SustainedResult {
    /// Stable id of the normalised request and engine version.
    pub id: String,
    /// Engine version that computed it.
    pub engine_version: String,
    /// The model level.
    pub model: SustainedModel,
    /// The inputs, SI, defaults filled in.
    pub inputs: SustainedInputs,
    /// The single-event parameters of the first impact with `m_e`.
    pub parameters: DimensionlessParameters,
    /// SI scales with `m_e`.
    pub scales: Scales,
    /// Numerical settings used.
    pub settings: SustainedSettings,
    /// The largest values.
    pub summary: SustainedSummary,
    /// One row per contact.
    pub contacts: ContactTable,
    /// Envelopes per bunton level and per span.
    pub envelopes: Envelopes,
    /// Energy trend and classification.
    pub regime: Regime,
    /// Adjacent-span sharing of a bunton.
    pub adjacent_span_overlaps: AdjacentSpanOverlaps,
    /// Resampled histories (absent when `history.points` is 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub history: Option<SustainedHistory>,
    /// Effort and accuracy.
    pub accuracy: SustainedAccuracy,
    /// The run compared with itself at a tenth of its tolerance (present when
    /// `convergence_check` was asked for): how many contacts agree, where the first that does
    /// not begins, and whether the largest bunton force and the classification are the same.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub convergence_check: Option<ConvergenceCheck>,
    /// Notes about valid but questionable inputs and approximations met.
    pub warnings: Vec<String>,
}

impl SustainedResult {
    /// The contact table as CSV (header line, one line per contact; numbers in shortest
    /// round-trip form, as the studies' CSV).
    pub fn contacts_csv(&self) -> String {
        let c = &self.contacts;
        let mut csv = crate::studies::csv::Csv::default();
        csv.text("guide", c.guide.iter().cloned())
            .text("plate", c.plate.iter().cloned())
            .numbers("start_height_m", &c.start_height_m)
            .numbers("end_height_m", &c.end_height_m)
            .text("span", c.span.iter().map(|s| s.to_string()))
            .numbers("impact_velocity_m_s", &c.impact_velocity_m_s)
            .numbers("rebound_velocity_m_s", &c.rebound_velocity_m_s)
            .numbers("max_skip_force_n", &c.max_skip_force_n)
            .numbers("max_bunton_force_n", &c.max_bunton_force_n)
            .text("bunton_level", c.bunton_level.iter().map(|s| s.to_string()))
            .numbers("max_bending_moment_n_m", &c.max_bending_moment_n_m)
            .numbers("max_penetration_m", &c.max_penetration_m)
            .numbers("contact_time_s", &c.contact_time_s)
            .text("ended", c.ended.iter().map(|e| e.to_string()));
        csv.finish()
    }
}

// Filled in by `sustained::convergence`, whose module documentation gives the rule.
/// The run compared with itself at a tenth of its tolerance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ConvergenceCheck {
    /// The reference run's tolerance (the run's over 10).
    pub reference_tolerance: f64,
    /// The relative difference beyond which two contacts differ (0.01): same guide and plate,
    /// start heights within this fraction of a span, rebound velocities and largest bunton
    /// forces within this fraction of the larger (velocities below the impact velocity within
    /// this fraction of it, forces within this fraction of the run's largest bunton force).
    pub threshold: f64,
    /// Contacts of the reference run (this run's are `summary.contacts`).
    pub reference_contacts: usize,
    /// Contacts from the first on that agree with the reference's.
    pub agreeing_contacts: usize,
    /// Hoisted distance at the start of the first contact that does not agree, m: the run's
    /// horizon, beyond which its contacts depend on the tolerance. Absent when every contact
    /// agrees (and both runs have as many).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub horizon_height_m: Option<f64>,
    /// The largest relative difference of a rebound velocity or largest bunton force over the
    /// agreeing contacts: how closely they agree.
    pub agreeing_max_difference: f64,
    /// The reference run's largest bunton force, N.
    pub reference_max_bunton_force_n: f64,
    /// Its relative difference from this run's.
    pub max_bunton_force_difference: f64,
    /// The reference run's regime classification.
    pub reference_classification: String,
    /// Whether it is this run's.
    pub classification_agrees: bool,
    /// The largest bunton force (within the threshold) and the classification agree: the run's
    /// summary figures stand, whether or not every contact does.
    pub summary_agrees: bool,
    /// Every contact agrees, and so does the summary (`summary_agrees`).
    pub converged: bool,
    /// The comparison in words (what a report and the page print).
    pub verdict: String,
}
