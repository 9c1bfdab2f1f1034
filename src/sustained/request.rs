//! The sustained-slamming request document (api-contract.md, "Sustained slamming") and its
//! normalisation.
//!
//! Like [`crate::case::Case`], every field is optional at the serde level so that
//! [`SustainedRequest::normalise`] — not the JSON parser — decides what is missing and reports
//! *every* problem at once with its JSON pointer, value and allowed range. The guide, bunton
//! and axial-load part of the physical input goes through the very reduction single cases use
//! (`case::reduce_structure`), so a span means the same thing here as in `shaftslam run`.

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use utoipa::ToSchema;

use super::sides::Guide;
use crate::case::{
    self, DimensionlessParameters, FieldError, GuideModelInput, GuideShape, HistoryInput, MethodInput,
    PhysicalInput, Problems, SamplingInput, Scales, SolverInput,
};
use crate::engine::{self, domain, force::beta_from_k_bar, ForceLaw, GuideSeries};

/// A sustained-slamming run: the datum skip of sustained.md §6 is the example.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "physical": {
        "skip": { "mass_kg": 20000.0, "inertia_kg_m2": 2.5e5, "top_plate_above_cg_m": 6.0, "bottom_plate_below_cg_m": 6.0 },
        "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3,
        "midspan_stiffness_n_per_m": 427000.0, "bunton_stiffness_n_per_m": 2.633e7,
        "axial_spring_stiffness_n_per_m": 4.9145e7, "axial_load_ratio": 0.0,
        "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0, "impact_position": 0.5,
        "clearance_a_m": 0.01, "clearance_b_m": 0.01 },
    "model": "rigid_skip",
    "spans": 100
}))]
pub struct SustainedRequest {
    /// The skip, the guides and the hoisting, in SI units.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub physical: Option<SustainedPhysicalInput>,
    /// `rigid_skip` (default: translation and rotation, four plate faces) or `corner` (one
    /// degree of freedom, the top plate with the effective mass, thesis eq. 2.7).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<SustainedModel>,
    /// Hoisting distance in spans from the first impact (0 < spans ≤ the service's
    /// `max_spans`, default limit 1000), or give `duration_s`. The run covers exactly this
    /// distance: a contact still in progress there is cut at it (`contacts.ended` false).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 100.0, exclusive_minimum = 0.0, maximum = 1000.0)]
    pub spans: Option<f64>,
    /// Hoisting time from the first impact, s, instead of `spans`: the run covers
    /// `duration_s × hoisting_speed_m_s / span_m` spans and is that run (same id, same result).
    /// Give `spans` or `duration_s`, not both; the same bound as `spans` applies
    /// (`max_spans` spans at the run's hoisting speed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 40.0, exclusive_minimum = 0.0)]
    pub duration_s: Option<f64>,
    /// The guide the top plate strikes first: `"A"` (default) or `"B"`, on the same shaft (the
    /// same misalignment). With straight guides and equal clearances `"B"` is the mirror image
    /// of `"A"`; the mirror-symmetry check of sustained.md §5 also swaps the clearances and
    /// swaps and negates the misalignment tables.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_impact_guide: Option<Guide>,
    /// Start of the bottom plate (rigid skip only). Default: centred in its free play, at rest.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial: Option<InitialInput>,
    /// Damping ratio ζ of a dashpot in parallel with each contact, `c_d = 2ζ·sqrt(k_g·m_e)`
    /// (default 0: the thesis' undamped model); 0 ≤ ζ ≤ 10.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 0.0, minimum = 0.0, maximum = 10.0)]
    pub contact_damping_ratio: Option<f64>,
    /// Guide misalignment. Absent: straight guides.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub misalignment: Option<MisalignmentInput>,
    /// Axial behaviour of the guide, as for a case.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guide_model: Option<GuideModelInput>,
    /// Numerical choices, as for a case: `fourier_terms`, `tolerance` (default 1e-8 here),
    /// `max_spans` (spans one contact may last, default 10). Only the adaptive method.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solver: Option<SolverInput>,
    /// Resampled histories over the run (default 1000 points evenly spaced in time; 0: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub history: Option<HistoryInput>,
    /// Check the run's own convergence (default false): run it again at a tenth of its
    /// tolerance and compare the two contact by contact (`convergence_check` in the result).
    /// In a chaotic regime each contact's start depends on every one before it, so a run's
    /// later contacts — and even its classification — can depend on the tolerance; the check
    /// says how far this one can be trusted. About 2.2× the work; the tolerance must then be at
    /// least 1e-12. Not in a Monte Carlo study's `run` (its answer is the distribution).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub convergence_check: Option<bool>,
}

/// The two levels of model (sustained.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum SustainedModel {
    /// One degree of freedom: the top plate with the effective mass `m·I_G/(I_G + m·l_1²)`.
    Corner,
    /// Translation `d` and rotation `θ` of the rigid skip; top and bottom plates.
    RigidSkip,
}

/// The physical description (SI). The guide part is that of a case.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SustainedPhysicalInput {
    /// The skip as a rigid body with its two slipper plates.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skip: Option<SustainedSkipInput>,
    /// Guide span = bunton spacing `l`, m (> 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 6.1, exclusive_minimum = 0.0)]
    pub span_m: Option<f64>,
    /// Young's modulus of the guide, Pa (> 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 2.0e11, exclusive_minimum = 0.0)]
    pub youngs_modulus_pa: Option<f64>,
    /// Cross-section area of the guide, m² (> 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 7.213e-3, exclusive_minimum = 0.0)]
    pub area_m2: Option<f64>,
    /// Second moment of area of the guide, m⁴ (> 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(exclusive_minimum = 0.0)]
    pub second_moment_m4: Option<f64>,
    /// Midspan stiffness `48EI/l³`, N/m, instead of `second_moment_m4` (> 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 427000.0, exclusive_minimum = 0.0)]
    pub midspan_stiffness_n_per_m: Option<f64>,
    /// SDRC's continuity factor on the midspan stiffness (default 1); 1 ≤ f ≤ 10.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 1.0, maximum = 10.0)]
    pub continuity_factor: Option<f64>,
    /// Lateral bunton stiffness, N/m (> 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 2.633e7, exclusive_minimum = 0.0)]
    pub bunton_stiffness_n_per_m: Option<f64>,
    /// Axial end-spring stiffness, N/m (≥ 0; 0 or absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 4.9145e7, minimum = 0.0)]
    pub axial_spring_stiffness_n_per_m: Option<f64>,
    /// Axial compression over the Euler load (−100 ≤ p < 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 0.0, minimum = -100.0, exclusive_maximum = 1.0)]
    pub axial_load_ratio: Option<f64>,
    /// Axial compressive force, N, instead of `axial_load_ratio`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axial_force_n: Option<f64>,
    /// Hoisting speed, m/s (> 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 15.24, exclusive_minimum = 0.0)]
    pub hoisting_speed_m_s: Option<f64>,
    /// Lateral velocity of the top plate into guide A at the first impact, m/s
    /// (0 < u0 ≤ 100: far beyond any failed roller; the thesis uses 1 m/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 1.0, exclusive_minimum = 0.0, maximum = 100.0)]
    pub impact_velocity_m_s: Option<f64>,
    /// First impact position of the top plate, fraction of the span above the bunton below,
    /// in [0, 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 0.5, minimum = 0.0, exclusive_maximum = 1.0)]
    pub impact_position: Option<f64>,
    /// Free play between each plate face and guide A with the skip centred, m (0 < c ≤ 1000:
    /// the upper end only stands for "no second contact", the free-play → ∞ check).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 0.01, exclusive_minimum = 0.0, maximum = 1000.0)]
    pub clearance_a_m: Option<f64>,
    /// Free play between each plate face and guide B with the skip centred, m (0 < c ≤ 1000).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 0.01, exclusive_minimum = 0.0, maximum = 1000.0)]
    pub clearance_b_m: Option<f64>,
}

/// The skip: mass, inertia and where its plates are.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SustainedSkipInput {
    /// Mass `m`, kg (> 0).
    #[schema(example = 20000.0, exclusive_minimum = 0.0)]
    pub mass_kg: Option<f64>,
    /// Moment of inertia about the centre of gravity `I_G`, kg·m² (> 0).
    #[schema(example = 2.5e5, exclusive_minimum = 0.0)]
    pub inertia_kg_m2: Option<f64>,
    /// Height of the top plate above the centre of gravity `l_1`, m (≥ 0).
    #[schema(example = 6.0, minimum = 0.0)]
    pub top_plate_above_cg_m: Option<f64>,
    /// Depth of the bottom plate below the centre of gravity `l_2`, m (> 0 for the rigid skip;
    /// ignored by `corner`, which takes any value ≥ 0). The schema states the weaker bound,
    /// which holds for both models; the model decides the stricter one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 6.0, minimum = 0.0)]
    pub bottom_plate_below_cg_m: Option<f64>,
}

/// The bottom plate at the first impact (rigid skip).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct InitialInput {
    /// Offset from the middle of its free play, towards guide A positive, m (strictly inside
    /// the free play). Default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 0.0)]
    pub bottom_plate_offset_m: Option<f64>,
    /// Lateral velocity, towards guide A positive, m/s (−100 ≤ v ≤ 100, as the impact
    /// velocity). Default 0 (the skip pivots about it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 0.0, minimum = -100.0, maximum = 100.0)]
    pub bottom_plate_velocity_m_s: Option<f64>,
}

/// Misalignment of the guide faces: `rms_m` with `seed` (generated), or the tables `a_m` and
/// `b_m` (one offset per bunton level, towards the skip's +y, i.e. towards guide A positive).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MisalignmentInput {
    /// RMS of the independent Gaussian offset of each guide at each bunton level, m
    /// (0 ≤ rms_m ≤ the service's `max_misalignment_rms_m`, default limit 0.1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 0.002, minimum = 0.0, maximum = 0.1)]
    pub rms_m: Option<f64>,
    /// Seed of the generator (required with `rms_m`): the same seed gives the same shaft.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 7)]
    pub seed: Option<u64>,
    /// Offsets of guide A's face at successive bunton levels, m: one per level from the level at
    /// or below the lowest plate at the start (level 0 is the bunton below the first impact; the
    /// rigid skip's bottom plate starts `(l₁ + l₂)/span` spans lower) to the level above the top
    /// plate at the run's end, both included. A table of the wrong length is answered with the
    /// number needed and the levels it covers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_m: Option<Vec<f64>>,
    /// Offsets of guide B's face at the same levels, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b_m: Option<Vec<f64>>,
}

/// Bounds on the work of one run, set by whoever runs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SustainedLimits {
    /// Most spans a run may ask for (default 1000).
    pub max_spans: f64,
    /// Most contacts a run may have before it is abandoned (default 200 000: the datum skip
    /// has about 3.5 per span at 15.24 m/s, about 15 at 5 m/s).
    pub max_contacts: usize,
    /// Most contacts per span asked for (default 1000; a 0.5 m/s hoist with 1 mm of free play
    /// has ~125): a run's bound is the smaller of `max_contacts` and this times its spans, so
    /// that its work follows its length.
    pub max_contacts_per_span: f64,
    /// Most integration steps (attempted) of a run (default 10 000 000, ~15 s; the slowest hoist
    /// of the survey needs ~300 per span, a 0.5 m/s hoist ~3 000); the guide-sum work
    /// budget is 600 Fourier terms per allowed step, as for single events.
    pub max_steps: usize,
    /// Most steps per span asked for (default 20 000, ~70 times what the slowest hoist of the
    /// survey takes): a run's bound is the smaller of `max_steps` and this times its spans. A
    /// run of extreme but valid inputs (a skip of almost no effective mass, say) then fails
    /// within seconds with the bound named, not after the request's time limit.
    pub max_steps_per_span: f64,
    /// Most history points (default 10 000).
    pub max_history_points: usize,
    /// Most Fourier terms (default 1000).
    pub max_fourier_terms: usize,
    /// Largest misalignment RMS, m (default 0.1: far beyond any installed shaft).
    pub max_misalignment_rms_m: f64,
    /// Most work a Monte Carlo study may need, in single events' worth (default 1 000 000, the
    /// studies' `max_events`, which the service sets it to). Checked before every seed's shaft
    /// is, so that the checks' own work (every bunton level of every seed) follows it.
    pub max_study_events: usize,
}

impl Default for SustainedLimits {
    fn default() -> Self {
        SustainedLimits {
            max_spans: 1000.0,
            max_contacts: 200_000,
            max_contacts_per_span: 1000.0,
            max_steps: 10_000_000,
            max_steps_per_span: 20_000.0,
            max_history_points: 10_000,
            max_fourier_terms: 1000,
            max_misalignment_rms_m: 0.1,
            max_study_events: 1_000_000,
        }
    }
}

/// The default local tolerance of the sustained integrator. With the Taylor steps of undamped
/// contacts, against a run at 1e-13: the datum skip's first four contacts agree to ~4e-10 and
/// the first twelve to ~8e-9 (p = 0.3, c = 15 mm; sustained.md §7 asks ~1e-6, and the tests
/// hold 1e-6); the RKN6(4) pair, chosen at this tolerance before, left ~1e-9 and ~2e-8. A
/// Taylor step's length grows only like the tolerance's 1/14th power, so a looser one buys
/// few steps: 1e-6 takes 28 % fewer on 20 spans and leaves 4e-7 by the twelfth contact
/// (BENCHMARKS.md, "Sustained slamming").
pub const DEFAULT_SUSTAINED_TOLERANCE: f64 = 1e-8;
/// Default history points of a run.
pub const DEFAULT_HISTORY_POINTS: usize = 1000;
/// Default bound of spans one contact may last.
pub const DEFAULT_CONTACT_SPANS: f64 = 10.0;

/// Misalignment, normalised.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Misalignment {
    /// Straight guides.
    None,
    /// Independent Gaussian offsets per level and guide (ChaCha8 stream per level).
    Generated {
        /// RMS, m.
        rms_m: f64,
        /// Seed.
        seed: u64,
    },
    /// Given offsets from level `first_level` on, m.
    Table {
        /// Bunton level of the first entries.
        first_level: i64,
        /// Guide A.
        a_m: Vec<f64>,
        /// Guide B.
        b_m: Vec<f64>,
    },
}

/// The skip, normalised (SI).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SkipProperties {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Moment of inertia about the centre of gravity, kg·m².
    pub inertia_kg_m2: f64,
    /// Top plate above the centre of gravity `l_1`, m.
    pub top_plate_above_cg_m: f64,
    /// Bottom plate below the centre of gravity `l_2`, m (0 for `corner`).
    pub bottom_plate_below_cg_m: f64,
    /// `m_e = m·I_G/(I_G + m·l_1²)`, kg (thesis eq. 2.7).
    pub effective_mass_kg: f64,
}

/// The span's force law, normalised: what `engine::ForceLaw` is built from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SpanLaw {
    /// `k_b/k_g`.
    pub r: f64,
    /// `EA/(k_a l)`; `null`: no axial springs.
    pub k_bar: Option<f64>,
    /// `P/P_cr`.
    pub p: f64,
    /// Axial guide behaviour.
    pub guide_model: GuideModelInput,
    /// Guide shape representation.
    pub guide_shape: GuideShape,
}

impl SpanLaw {
    /// The single-event force law of every span (the same `ForceLaw` single cases use).
    pub fn force_law(&self) -> ForceLaw {
        let beta = match self.guide_model {
            GuideModelInput::SecondaryStiffening => beta_from_k_bar(self.k_bar),
            GuideModelInput::Linear => 0.0,
        };
        let series = match self.guide_shape {
            GuideShape::Fourier { terms } => GuideSeries::Fourier(terms),
            GuideShape::Exact => GuideSeries::Exact,
        };
        ForceLaw { r: self.r, p: self.p, beta, series }
    }
}

/// Numerical settings and bounds of a run, normalised.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SustainedSettings {
    /// Local relative tolerance of the integrator.
    pub tolerance: f64,
    /// Spans one contact may last.
    pub max_contact_spans: f64,
    /// Most contacts (`SustainedLimits::max_contacts`, or its per-span bound times the spans).
    pub max_contacts: usize,
    /// Most attempted steps (`SustainedLimits::max_steps`, or its per-span bound times the spans).
    pub max_steps: usize,
    /// History points over the run (0: none).
    pub history_points: usize,
    /// Whether the run is checked against itself at a tenth of the tolerance (absent: not;
    /// left out of the document then, so that the ids of runs without it stay as they were).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub convergence_check: bool,
}

/// A request with defaults filled in and the physical inputs reduced: what the engine runs
/// and what the id hashes (field order fixed: canonical JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NormalisedSustained {
    /// Model level.
    pub model: SustainedModel,
    /// The skip.
    pub skip: SkipProperties,
    /// The force law of every span.
    pub span_law: SpanLaw,
    /// The single-event parameters of the first impact with `m_e` (what `shaftslam run` would
    /// compute for it).
    pub first_impact: DimensionlessParameters,
    /// SI scales with `m_e` (ω, sqrt(I/A), force, moment, …).
    pub scales: Scales,
    /// Hoisting speed, m/s.
    pub hoisting_speed_m_s: f64,
    /// Impact velocity of the top plate into its first guide, m/s.
    pub impact_velocity_m_s: f64,
    /// The guide of the first impact.
    pub first_impact_guide: Guide,
    /// Clearance to guide A, m.
    pub clearance_a_m: f64,
    /// Clearance to guide B, m.
    pub clearance_b_m: f64,
    /// Hoisting distance, spans.
    pub spans: f64,
    /// Bottom plate offset from the middle of its free play at the start, m.
    pub bottom_plate_offset_m: f64,
    /// Bottom plate lateral velocity at the start, m/s.
    pub bottom_plate_velocity_m_s: f64,
    /// Dashpot damping ratio ζ.
    pub contact_damping_ratio: f64,
    /// Misalignment.
    pub misalignment: Misalignment,
    /// Numerical settings.
    pub settings: SustainedSettings,
    /// Notes on valid but questionable inputs.
    pub warnings: Vec<String>,
}

/// What a run is expected to cost, for choosing between answering at once and a job.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SustainedCost {
    /// Hoisting distance, spans.
    pub spans: f64,
    /// Plates simulated (1 or 2).
    pub plates: usize,
    /// An estimate of the force-law solves: spans × plates × [`SOLVES_PER_SPAN_AND_PLATE`]
    /// (× the Fourier terms' weight).
    pub expected_force_solves: f64,
    /// The same work in single events ([`SOLVES_PER_EVENT`] solves each): the unit a service's
    /// bounds on studies count, so that a run and a study of the same cost are treated alike.
    pub events: usize,
}

/// Largest lateral velocity of a plate at the start, m/s: the impact velocity and the bottom
/// plate's. A hundred times the thesis' 1 m/s; beyond it a run's forces mean nothing (a
/// request at 1e20 m/s was answered with 4e25 N before this bound).
pub const MAX_LATERAL_VELOCITY_M_S: f64 = 100.0;
/// Largest free play to either guide, m: far beyond any shaft, it stands for "no second
/// contact" (the free-play → ∞ check of sustained.md §5 uses 1000 m). Beyond ~1e12 m the
/// positions of the plates no longer resolve their penetrations.
pub const MAX_CLEARANCE_M: f64 = 1000.0;

/// Force-law solves per span and plate of a run, an estimate: the datum skip takes ~520 at the
/// default tolerance (103 460 solves for its 100 spans with both plates, ~3.4 contacts per
/// span), misaligned or at p = 0.3 the same, the corner model ~410, p = 0.9 at 5 mm ~830, and
/// a slow hoist (5 m/s, ~14 contacts per span) ~1 400 (BENCHMARKS.md, "Sustained slamming").
/// The estimate decides whether a run is answered at once or as a job and counts against a
/// study's bound; the hard bounds of a run are its contacts and steps.
pub const SOLVES_PER_SPAN_AND_PLATE: f64 = 600.0;
/// The convergence check's reference run is at the run's tolerance over this.
pub const CONVERGENCE_CHECK_TOLERANCE_RATIO: f64 = 10.0;
/// The work of a run with its convergence check over the run's alone: a Taylor step's length
/// goes like the tolerance's 1/14th power, so the reference takes 10^(1/14) ≈ 1.18× the steps.
pub const CONVERGENCE_CHECK_COST: f64 = 2.2;

/// Force-law solves of one single event of the datum shaft (155 in its steps, ~35 more
/// locating its maxima); a solve costs about the same in both.
pub const SOLVES_PER_EVENT: f64 = 190.0;

impl NormalisedSustained {
    /// Stable id: BLAKE3 of the engine version, a kind tag and the canonical JSON, hex.
    pub fn id(&self) -> String {
        let mut hasher = blake3::Hasher::new();
        hasher.update(case::ENGINE_VERSION.as_bytes());
        hasher.update(b"\nsustained\n");
        hasher.update(&serde_json::to_vec(self).expect("a normalised run always serialises"));
        hasher.finalize().to_hex().to_string()
    }

    /// Expected work.
    pub fn cost(&self) -> SustainedCost {
        let plates = match self.model {
            SustainedModel::Corner => 1,
            SustainedModel::RigidSkip => 2,
        };
        let terms = match self.span_law.guide_shape {
            GuideShape::Fourier { terms } => terms.max(8) as f64 / 8.0,
            GuideShape::Exact => 2.0,
        };
        let check = if self.settings.convergence_check { CONVERGENCE_CHECK_COST } else { 1.0 };
        let expected_force_solves = self.spans * plates as f64 * SOLVES_PER_SPAN_AND_PLATE * terms * check;
        SustainedCost {
            spans: self.spans,
            plates,
            expected_force_solves,
            events: ((expected_force_solves / SOLVES_PER_EVENT).ceil() as usize).max(1),
        }
    }

    /// Plate spacing `l_1 + l_2` in spans (0 for `corner`).
    pub fn plate_spacing_spans(&self) -> f64 {
        match self.model {
            SustainedModel::Corner => 0.0,
            SustainedModel::RigidSkip => {
                (self.skip.top_plate_above_cg_m + self.skip.bottom_plate_below_cg_m) / self.scales.span_m
            }
        }
    }

    /// The bunton levels a misalignment table must cover: from the level at or below the lowest
    /// plate at the start (level 0 is the bunton below the first impact) to the level above the
    /// top plate once it has travelled `spans`, both included. Beyond the last level (a contact
    /// still running at the end) the last offset is held.
    pub fn bunton_levels(&self) -> (i64, i64) {
        let xi0 = self.first_impact.xi0;
        bunton_levels(xi0, self.plate_spacing_spans(), self.spans)
    }
}

fn bunton_levels(xi0: f64, spacing_spans: f64, spans: f64) -> (i64, i64) {
    let lowest = (xi0 - spacing_spans).floor() as i64;
    let highest = (xi0 + spans).floor() as i64 + 1;
    (lowest, highest)
}

impl SustainedRequest {
    /// Fills in defaults, reduces the physical inputs and checks everything against the
    /// model's domain and `limits`: every problem is reported. Whether the shaft lets the run
    /// start (no plate inside a misaligned guide) is the run's own check, which
    /// `sustained::normalise` adds: what the service and the command line call.
    pub fn normalise(&self, limits: &SustainedLimits) -> Result<NormalisedSustained, Vec<FieldError>> {
        let mut problems = Problems::default();
        let mut warnings = Vec::new();
        let model = self.model.unwrap_or(SustainedModel::RigidSkip);
        let positive = |v: f64| v > 0.0;

        // The structure (guide, buntons, axial springs, load) through the case's reduction.
        let physical = self.physical.clone();
        if physical.is_none() {
            problems.push("/physical", Value::Null, "an object", "required");
        }
        let physical = physical.unwrap_or_default();
        let as_case = PhysicalInput {
            span_m: physical.span_m,
            youngs_modulus_pa: physical.youngs_modulus_pa,
            area_m2: physical.area_m2,
            second_moment_m4: physical.second_moment_m4,
            midspan_stiffness_n_per_m: physical.midspan_stiffness_n_per_m,
            continuity_factor: physical.continuity_factor,
            bunton_stiffness_n_per_m: physical.bunton_stiffness_n_per_m,
            axial_spring_stiffness_n_per_m: physical.axial_spring_stiffness_n_per_m,
            axial_load_ratio: physical.axial_load_ratio,
            axial_force_n: physical.axial_force_n,
            ..PhysicalInput::default()
        };
        let structure = if self.physical.is_some() {
            case::reduce_structure(&as_case, "/physical", &mut problems)
        } else {
            None
        };

        // The skip.
        let skip = match &physical.skip {
            None => {
                if self.physical.is_some() {
                    problems.push("/physical/skip", Value::Null, "an object", "required");
                }
                None
            }
            Some(skip) => {
                let m = problems.number("/physical/skip/mass_kg", skip.mass_kg, positive, "> 0");
                let inertia =
                    problems.number("/physical/skip/inertia_kg_m2", skip.inertia_kg_m2, positive, "> 0");
                let l1 = problems.number(
                    "/physical/skip/top_plate_above_cg_m",
                    skip.top_plate_above_cg_m,
                    |v| v >= 0.0,
                    "≥ 0",
                );
                let l2 = match model {
                    SustainedModel::RigidSkip => problems.number(
                        "/physical/skip/bottom_plate_below_cg_m",
                        skip.bottom_plate_below_cg_m,
                        positive,
                        "> 0 (the bottom plate is below the centre of gravity)",
                    ),
                    SustainedModel::Corner => {
                        problems.optional(
                            "/physical/skip/bottom_plate_below_cg_m",
                            skip.bottom_plate_below_cg_m,
                            |v| v >= 0.0,
                            "≥ 0 (ignored by the corner model)",
                        );
                        Some(0.0)
                    }
                };
                match (m, inertia, l1, l2) {
                    (Some(m), Some(i), Some(l1), Some(l2)) => {
                        let effective = m * i / (i + m * l1 * l1);
                        if effective.is_finite() && effective > 0.0 {
                            Some(SkipProperties {
                                mass_kg: m,
                                inertia_kg_m2: i,
                                top_plate_above_cg_m: l1,
                                bottom_plate_below_cg_m: l2,
                                effective_mass_kg: effective,
                            })
                        } else {
                            problems.push(
                                "/physical/skip",
                                json!({"mass_kg": m, "inertia_kg_m2": i, "top_plate_above_cg_m": l1}),
                                "an effective mass m·I_G/(I_G + m·l_1²) that is finite and > 0",
                                "the effective mass is outside floating-point range",
                            );
                            None
                        }
                    }
                    _ => None,
                }
            }
        };

        let speed = self.physical.as_ref().and_then(|_| {
            problems.number("/physical/hoisting_speed_m_s", physical.hoisting_speed_m_s, positive, "> 0")
        });
        let impact = self.physical.as_ref().and_then(|_| {
            problems.number(
                "/physical/impact_velocity_m_s",
                physical.impact_velocity_m_s,
                |v| v > 0.0 && v <= MAX_LATERAL_VELOCITY_M_S,
                &format!("0 < impact_velocity_m_s ≤ {MAX_LATERAL_VELOCITY_M_S}"),
            )
        });
        let xi0 = self.physical.as_ref().and_then(|_| {
            problems.number(
                "/physical/impact_position",
                physical.impact_position,
                |x| (0.0..1.0).contains(&x),
                "0 ≤ impact_position < 1",
            )
        });
        let clearance_a = self.physical.as_ref().and_then(|_| {
            problems.number(
                "/physical/clearance_a_m",
                physical.clearance_a_m,
                |c| c > 0.0 && c <= MAX_CLEARANCE_M,
                &format!("0 < clearance_a_m ≤ {MAX_CLEARANCE_M}"),
            )
        });
        let clearance_b = self.physical.as_ref().and_then(|_| {
            problems.number(
                "/physical/clearance_b_m",
                physical.clearance_b_m,
                |c| c > 0.0 && c <= MAX_CLEARANCE_M,
                &format!("0 < clearance_b_m ≤ {MAX_CLEARANCE_M}"),
            )
        });

        // How far to hoist: a distance in spans, or a time (sustained.md §3), which is the
        // distance `v_s·t` and normalises to it (the same run, the same id).
        let span_limit = limits.max_spans;
        let spans = match (self.spans, self.duration_s) {
            (Some(_), Some(duration)) => {
                problems.push(
                    "/duration_s",
                    json!(duration),
                    "exactly one of spans or duration_s",
                    "both alternatives given",
                );
                None
            }
            (None, None) => {
                problems.push(
                    "/spans",
                    Value::Null,
                    format!("0 < spans ≤ {span_limit}, or duration_s"),
                    "required",
                );
                None
            }
            (Some(s), None) => problems.number(
                "/spans",
                Some(s),
                |s| s > 0.0 && s <= span_limit,
                &format!("0 < spans ≤ {span_limit}"),
            ),
            (None, Some(duration)) => match (speed, &structure) {
                (Some(speed), Some(structure)) => {
                    let limit_s = span_limit * structure.span / speed;
                    problems
                        .number(
                            "/duration_s",
                            Some(duration),
                            |t| t > 0.0 && t <= limit_s,
                            &format!(
                                "0 < duration_s ≤ {limit_s} s ({span_limit} spans at the hoisting speed of {speed} m/s)"
                            ),
                        )
                        .map(|t| (t * speed / structure.span).min(span_limit))
                }
                // The speed or the span is already reported; the time itself must still be a
                // positive number.
                _ => {
                    problems.number("/duration_s", Some(duration), |t| t > 0.0, "> 0");
                    None
                }
            },
        };
        // Spans to a billionth of a span (nanometres of hoisting): a time that is a whole
        // number of spans at the hoisting speed, 5 · 6.1 m / 15.24 m/s say, comes out as
        // 5.000000000000001 spans in floating point, and is the run of 5 spans (the same id).
        let spans = spans.map(|s| {
            let snapped = (s * 1e9).round() / 1e9;
            if snapped > 0.0 {
                snapped
            } else {
                s
            }
        });

        let damping = problems
            .optional(
                "/contact_damping_ratio",
                self.contact_damping_ratio,
                |z| (0.0..=10.0).contains(&z),
                "0 ≤ contact_damping_ratio ≤ 10",
            )
            .map(|z| z.unwrap_or(0.0));

        // The bottom plate's start.
        let initial = self.initial.clone().unwrap_or_default();
        if model == SustainedModel::Corner && self.initial.is_some() {
            problems.push(
                "/initial",
                serde_json::to_value(&initial).unwrap_or(Value::Null),
                "absent for the corner model",
                "the corner model has no bottom plate",
            );
        }
        let offset = problems.optional(
            "/initial/bottom_plate_offset_m",
            initial.bottom_plate_offset_m,
            |_| true,
            "finite",
        );
        let bottom_velocity = problems
            .optional(
                "/initial/bottom_plate_velocity_m_s",
                initial.bottom_plate_velocity_m_s,
                |v| v.abs() <= MAX_LATERAL_VELOCITY_M_S,
                &format!(
                    "−{MAX_LATERAL_VELOCITY_M_S} ≤ bottom_plate_velocity_m_s ≤ {MAX_LATERAL_VELOCITY_M_S}"
                ),
            )
            .map(|v| v.unwrap_or(0.0));
        let offset = match (offset, clearance_a, clearance_b) {
            (Some(Some(o)), Some(a), Some(b)) => {
                let half = 0.5 * (a + b);
                if o.abs() < half {
                    Some(o)
                } else {
                    problems.push(
                        "/initial/bottom_plate_offset_m",
                        json!(o),
                        format!("−{half} < bottom_plate_offset_m < {half} (inside the free play)"),
                        "the bottom plate would start in contact with a guide",
                    );
                    None
                }
            }
            (Some(o), _, _) => Some(o.unwrap_or(0.0)),
            (None, _, _) => None,
        };

        let settings = self.settings(limits, &mut problems).map(|(mut settings, shape)| {
            // A run's bounds follow its length: per span asked for, at most the totals.
            if let Some(spans) = spans {
                let per_span = |bound: f64, total: usize| ((spans * bound).ceil() as usize).clamp(1, total);
                settings.max_contacts = per_span(limits.max_contacts_per_span, limits.max_contacts);
                settings.max_steps = per_span(limits.max_steps_per_span, limits.max_steps);
            }
            (settings, shape)
        });

        // Misalignment (needs the level range, hence the geometry).
        let levels = match (&skip, &structure, xi0, spans) {
            (Some(skip), Some(structure), Some(xi0), Some(spans)) => {
                let spacing = match model {
                    SustainedModel::Corner => 0.0,
                    SustainedModel::RigidSkip => {
                        (skip.top_plate_above_cg_m + skip.bottom_plate_below_cg_m) / structure.span
                    }
                };
                Some(bunton_levels(xi0, spacing, spans))
            }
            _ => None,
        };
        let misalignment = self.misalignment(limits, levels, &mut problems);

        if let (Some(skip), Some(structure)) = (&skip, &structure) {
            let spacing = skip.top_plate_above_cg_m + skip.bottom_plate_below_cg_m;
            if model == SustainedModel::RigidSkip && spacing < structure.span {
                warnings.push(format!(
                    "the plates are {spacing} m apart, less than a span ({} m): two plates on the same span of one \
                     guide at once would end the run with an error (the single-load law does not apply)",
                    structure.span
                ));
            }
        }

        let value = (|| {
            let structure = structure?;
            let skip = skip?;
            let (speed, impact, xi0) = (speed?, impact?, xi0?);
            let omega = (structure.midspan_stiffness / skip.effective_mass_kg).sqrt();
            let length = (structure.second_moment / structure.area).sqrt();
            let first_impact = DimensionlessParameters {
                r: structure.r,
                k_bar: structure.k_bar,
                p: structure.p,
                v_bar: speed / (omega * structure.span),
                xi0,
                y_dot0: impact / (omega * length),
            };
            let force = structure.midspan_stiffness * length;
            let scales = Scales {
                omega_rad_s: omega,
                length_m: length,
                force_n: force,
                moment_n_m: structure.span * force,
                time_s: 1.0 / omega,
                velocity_m_s: omega * length,
                span_m: structure.span,
                euler_load_n: structure.euler_load,
                midspan_stiffness_n_per_m: structure.midspan_stiffness,
                effective_mass_kg: skip.effective_mass_kg,
            };
            let blame = case::physical_blame(
                "/physical",
                &structure,
                speed,
                impact,
                xi0,
                "/physical/impact_position".into(),
            );
            Some((first_impact, scales, skip, speed, impact, blame))
        })();
        if let Some((first_impact, _, _, _, _, blame)) = &value {
            case::check_derived(first_impact, blame, &mut problems);
        }
        let guide_model = self.guide_model.unwrap_or(GuideModelInput::SecondaryStiffening);
        let result = match (
            value,
            settings,
            damping,
            offset,
            bottom_velocity,
            misalignment,
            spans,
            clearance_a,
            clearance_b,
        ) {
            (
                Some((first_impact, scales, skip, speed, impact, _)),
                Some((settings, guide_shape)),
                Some(damping),
                Some(offset),
                Some(bottom_velocity),
                Some(misalignment),
                Some(spans),
                Some(clearance_a),
                Some(clearance_b),
            ) => Some(NormalisedSustained {
                model,
                skip,
                span_law: SpanLaw {
                    r: first_impact.r,
                    k_bar: first_impact.k_bar,
                    p: first_impact.p,
                    guide_model,
                    guide_shape,
                },
                first_impact,
                scales,
                hoisting_speed_m_s: speed,
                impact_velocity_m_s: impact,
                first_impact_guide: self.first_impact_guide.unwrap_or(Guide::A),
                clearance_a_m: clearance_a,
                clearance_b_m: clearance_b,
                spans,
                bottom_plate_offset_m: offset,
                bottom_plate_velocity_m_s: bottom_velocity,
                contact_damping_ratio: damping,
                misalignment,
                settings,
                warnings,
            }),
            _ => None,
        };
        problems.into_result(result).map_err(|invalid| invalid.errors)
    }

    fn settings(
        &self,
        limits: &SustainedLimits,
        problems: &mut Problems,
    ) -> Option<(SustainedSettings, GuideShape)> {
        let solver = self.solver.clone().unwrap_or_default();
        let guide_shape = match solver.fourier_terms {
            None => Some(GuideShape::Fourier { terms: engine::DEFAULT_FOURIER_TERMS }),
            Some(case::FourierTermsInput::Exact(_)) => Some(GuideShape::Exact),
            Some(case::FourierTermsInput::Count(n)) => {
                let max = limits.max_fourier_terms.min(domain::FOURIER_TERMS_MAX);
                if n >= 1 && n <= max as u64 {
                    Some(GuideShape::Fourier { terms: n as usize })
                } else {
                    problems.push(
                        "/solver/fourier_terms",
                        json!(n),
                        format!("1 ≤ fourier_terms ≤ {max}, or \"exact\""),
                        "out of range",
                    );
                    None
                }
            }
        };
        if let Some(MethodInput::Newmark) = solver.method {
            problems.push(
                "/solver/method",
                json!("newmark"),
                "adaptive (or absent)",
                "sustained runs use the adaptive method only (contact starts and ends must be located)",
            );
        }
        if let Some(step) = solver.time_step {
            problems.push(
                "/solver/time_step",
                json!(step),
                "absent (use tolerance)",
                "applies to method newmark only",
            );
        }
        let tolerance = problems
            .optional(
                "/solver/tolerance",
                solver.tolerance,
                |t| (domain::TOLERANCE_MIN..=domain::TOLERANCE_MAX).contains(&t),
                "1e-13 ≤ tolerance ≤ 1e-3",
            )
            .map(|t| t.unwrap_or(DEFAULT_SUSTAINED_TOLERANCE));
        let max_contact_spans = problems
            .optional(
                "/solver/max_spans",
                solver.max_spans,
                |s| s > 0.0 && s <= domain::MAX_SPANS_MAX,
                "0 < max_spans ≤ 100",
            )
            .map(|s| s.unwrap_or(DEFAULT_CONTACT_SPANS));
        let history = self.history.clone().unwrap_or_default();
        if let Some(SamplingInput::Steps) = history.sampling {
            problems.push(
                "/history/sampling",
                json!("steps"),
                "uniform (or absent)",
                "a sustained run's histories are resampled evenly in time",
            );
        }
        let points = history.points.unwrap_or(DEFAULT_HISTORY_POINTS as u64);
        let history_points = if points > limits.max_history_points as u64 {
            problems.push(
                "/history/points",
                json!(points),
                format!("0 ≤ points ≤ {}", limits.max_history_points),
                "more history points than this service returns",
            );
            None
        } else {
            Some(points as usize)
        };
        let convergence_check = self.convergence_check.unwrap_or(false);
        if let (true, Some(t)) = (convergence_check, tolerance) {
            if t < CONVERGENCE_CHECK_TOLERANCE_RATIO * domain::TOLERANCE_MIN {
                problems.push(
                    "/convergence_check",
                    json!(true),
                    format!(
                        "false, or solver.tolerance ≥ {:e} (the check runs at a tenth of it)",
                        CONVERGENCE_CHECK_TOLERANCE_RATIO * domain::TOLERANCE_MIN
                    ),
                    "the check's reference tolerance would be below the smallest allowed",
                );
            }
        }
        Some((
            SustainedSettings {
                tolerance: tolerance?,
                max_contact_spans: max_contact_spans?,
                max_contacts: limits.max_contacts,
                max_steps: limits.max_steps,
                history_points: history_points?,
                convergence_check,
            },
            guide_shape?,
        ))
    }

    fn misalignment(
        &self,
        limits: &SustainedLimits,
        levels: Option<(i64, i64)>,
        problems: &mut Problems,
    ) -> Option<Misalignment> {
        let Some(input) = &self.misalignment else { return Some(Misalignment::None) };
        let generated = input.rms_m.is_some() || input.seed.is_some();
        let table = input.a_m.is_some() || input.b_m.is_some();
        if generated && table {
            problems.push(
                "/misalignment",
                serde_json::to_value(input).unwrap_or(Value::Null),
                "either rms_m with seed, or a_m with b_m",
                "both a generated and a tabulated misalignment given",
            );
            return None;
        }
        if !generated && !table {
            problems.push(
                "/misalignment",
                json!({}),
                "either rms_m with seed, or a_m with b_m",
                "empty misalignment (leave it out for straight guides)",
            );
            return None;
        }
        if generated {
            let max = limits.max_misalignment_rms_m;
            let rms = problems.number(
                "/misalignment/rms_m",
                input.rms_m,
                |r| (0.0..=max).contains(&r),
                &format!("0 ≤ rms_m ≤ {max}"),
            );
            let seed = match input.seed {
                Some(seed) => Some(seed),
                None => {
                    problems.push(
                        "/misalignment/seed",
                        Value::Null,
                        "an integer 0 ≤ seed < 2⁶⁴",
                        "required with rms_m: the same seed always gives the same shaft",
                    );
                    None
                }
            };
            let (rms_m, seed) = (rms?, seed?);
            // An RMS of 0 is straight guides whatever the seed: one shaft, so one id and one
            // cached result (every offset a seed draws is 0 there).
            return Some(if rms_m == 0.0 {
                Misalignment::None
            } else {
                Misalignment::Generated { rms_m, seed }
            });
        }
        let mut table_of = |name: &str, values: &Option<Vec<f64>>| -> Option<Vec<f64>> {
            let pointer = format!("/misalignment/{name}");
            let Some(values) = values else {
                problems.push(pointer, Value::Null, "an array of offsets, one per bunton level", "required");
                return None;
            };
            let mut ok = true;
            for (i, v) in values.iter().enumerate() {
                if !(v.is_finite() && v.abs() <= 1.0) {
                    problems.push(
                        format!("{pointer}/{i}"),
                        json!(v),
                        "finite, |offset| ≤ 1 m",
                        "out of range",
                    );
                    ok = false;
                }
            }
            if let Some((lowest, highest)) = levels {
                let needed = (highest - lowest + 1) as usize;
                if values.len() != needed {
                    problems.push(
                        pointer,
                        json!(values.len()),
                        format!(
                            "exactly {needed} entries: bunton levels {lowest} to {highest} (level 0 is the bunton below the \
                             first impact)"
                        ),
                        "wrong number of entries",
                    );
                    ok = false;
                }
            }
            ok.then(|| values.iter().map(|&v| crate::numbers::fold_negative_zero(v)).collect())
        };
        let a = table_of("a_m", &input.a_m);
        let b = table_of("b_m", &input.b_m);
        Some(Misalignment::Table { first_level: levels?.0, a_m: a?, b_m: b? })
    }
}
