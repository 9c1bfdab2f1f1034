//! The case document (api-contract.md) and its normalisation.
//!
//! A [`Case`] is what a client sends: dimensionless parameters or a physical SI description,
//! plus optional model and solver choices. Every field is optional at the serde level so that
//! [`Case::normalise`] — not the JSON parser — decides what is missing, and can report *every*
//! problem at once, each with the JSON pointer of the field, its value and the allowed range.
//!
//! A [`NormalisedCase`] is the case with defaults filled in and physical inputs reduced to the
//! six dimensionless parameters plus the scales that convert results back (model.md §3, §7,
//! §8). It is what the engine runs and what the result id hashes: two requests that mean the
//! same computation get the same id, on any machine, until the engine version changes.

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::f64::consts::PI;
use utoipa::ToSchema;

use crate::engine::{self, domain, GuideModel, GuideSeries, Method, Parameters};

/// Version of the numerical engine; part of every result id, so a changed engine never serves
/// a stale cached result.
pub const ENGINE_VERSION: &str = concat!(env!("CARGO_PKG_NAME"), "-engine-", env!("CARGO_PKG_VERSION"));

/// One slamming event to compute: exactly one of `dimensionless` or `physical`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"physical": {"effective_mass_kg": 6950.0, "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3, "midspan_stiffness_n_per_m": 427000.0, "bunton_stiffness_n_per_m": 2.633e7, "axial_spring_stiffness_n_per_m": 4.9145e7, "axial_load_ratio": 0.5, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0, "impact_position": 0.5}, "history": {"points": 200}}))]
pub struct Case {
    /// The six dimensionless parameters of model.md §3.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dimensionless: Option<DimensionlessInput>,
    /// A physical description in SI units, reduced to the dimensionless parameters.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub physical: Option<PhysicalInput>,
    /// Axial behaviour of the guide. Default `secondary_stiffening`; `linear` ignores the
    /// axial springs (the SDRC / Pretorius model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guide_model: Option<GuideModelInput>,
    /// Numerical choices; every one has a default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solver: Option<SolverInput>,
    /// Which histories to return. Default: 200 points evenly spaced in time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub history: Option<HistoryInput>,
}

/// The dimensionless parameters (model.md §3).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"r": 61.663, "k_bar": 4.812, "p": 0.5, "v_bar": 0.3187, "xi0": 0.5, "y_dot0": 3.41}))]
pub struct DimensionlessInput {
    /// Bunton to guide stiffness `k_b/k_g`; 1e-6 ≤ r ≤ 1e6.
    #[schema(example = 61.663, minimum = 1e-6, maximum = 1e6)]
    pub r: Option<f64>,
    /// Axial stiffness of guide to end springs `EA/(k_a l)`; 0 < k_bar ≤ 1e12. `null` or
    /// absent: no axial springs (no secondary stiffening).
    #[schema(example = 4.812, exclusive_minimum = 0.0, maximum = 1e12)]
    pub k_bar: Option<f64>,
    /// Axial compression ratio `P/P_cr`; −100 ≤ p < 1 (negative: tension).
    #[schema(example = 0.5, minimum = -100.0, exclusive_maximum = 1.0)]
    pub p: Option<f64>,
    /// Hoisting speed `v_s/(ω l)`; 0 < v_bar ≤ 100.
    #[schema(example = 0.3187, exclusive_minimum = 0.0, maximum = 100.0)]
    pub v_bar: Option<f64>,
    /// Impact position in spans above the bunton below; 0 ≤ xi0 < 1.
    #[schema(example = 0.5, minimum = 0.0, exclusive_maximum = 1.0)]
    pub xi0: Option<f64>,
    /// Impact velocity `(u0/ω)·sqrt(A/I)`; 1e-100 ≤ y_dot0 ≤ 1e4 (model.md asks only > 0; below
    /// ~1e-290 the floating-point scale of the displacement has no digits left).
    #[schema(example = 3.41, minimum = 1e-100, maximum = 1e4)]
    pub y_dot0: Option<f64>,
}

/// A physical case in SI units (api-contract.md). Alternatives are marked "instead of".
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PhysicalInput {
    /// Effective mass of the skip at the impacting corner, kg (> 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 6950.0, exclusive_minimum = 0.0)]
    pub effective_mass_kg: Option<f64>,
    /// The skip as a rigid body, instead of `effective_mass_kg`: `m_e = m·I_G/(I_G + m·l_1²)`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skip: Option<SkipInput>,
    /// Guide span = bunton spacing `l`, m (> 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 6.1, exclusive_minimum = 0.0)]
    pub span_m: Option<f64>,
    /// Young's modulus of the guide `E`, Pa (> 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 2.0e11, exclusive_minimum = 0.0)]
    pub youngs_modulus_pa: Option<f64>,
    /// Cross-section area of the guide `A`, m² (> 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 7.213e-3, exclusive_minimum = 0.0)]
    pub area_m2: Option<f64>,
    /// Second moment of area of the guide `I`, m⁴ (> 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 1.0096e-5, exclusive_minimum = 0.0)]
    pub second_moment_m4: Option<f64>,
    /// Midspan stiffness of the simply supported guide `48EI/l³`, N/m, instead of
    /// `second_moment_m4` (> 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 427000.0, exclusive_minimum = 0.0)]
    pub midspan_stiffness_n_per_m: Option<f64>,
    /// SDRC's continuity factor multiplying the midspan stiffness (default 1; SDRC used 1.9);
    /// 1 ≤ f ≤ 10.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 1.0, minimum = 1.0, maximum = 10.0)]
    pub continuity_factor: Option<f64>,
    /// Lateral stiffness of a bunton `k_b`, N/m (> 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 2.633e7, exclusive_minimum = 0.0)]
    pub bunton_stiffness_n_per_m: Option<f64>,
    /// Axial end-spring stiffness `k_a`, N/m (≥ 0); 0 or absent: no axial springs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 4.9145e7, minimum = 0.0)]
    pub axial_spring_stiffness_n_per_m: Option<f64>,
    /// Axial compression as a fraction of the Euler load, `P/P_cr` (−100 ≤ p < 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 0.5, minimum = -100.0, exclusive_maximum = 1.0)]
    pub axial_load_ratio: Option<f64>,
    /// Axial compressive force `P`, N, instead of `axial_load_ratio` (below the Euler load).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axial_force_n: Option<f64>,
    /// Hoisting speed `v_s`, m/s (> 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 15.24, exclusive_minimum = 0.0)]
    pub hoisting_speed_m_s: Option<f64>,
    /// Lateral impact velocity of the corner `u_0`, m/s (> 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 1.0, exclusive_minimum = 0.0)]
    pub impact_velocity_m_s: Option<f64>,
    /// Impact position as a fraction of the span above the bunton below, in [0, 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 0.5, minimum = 0.0, exclusive_maximum = 1.0)]
    pub impact_position: Option<f64>,
    /// Impact height above the bunton below, m, instead of `impact_position` (in [0, span);
    /// the upper bound is the span, which a schema cannot compare with).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 0.0)]
    pub impact_height_m: Option<f64>,
}

/// The skip as a rigid body.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SkipInput {
    /// Skip mass `m`, kg (> 0).
    #[schema(exclusive_minimum = 0.0)]
    pub mass_kg: Option<f64>,
    /// Mass moment of inertia about the centre of gravity `I_G`, kg·m² (> 0).
    #[schema(exclusive_minimum = 0.0)]
    pub inertia_kg_m2: Option<f64>,
    /// Distance of the centre of gravity below the impacting corner `l_1`, m (≥ 0).
    #[schema(minimum = 0.0)]
    pub cg_to_corner_m: Option<f64>,
}

/// Axial behaviour of the guide.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum GuideModelInput {
    /// Axial end springs make the guide stretch and stiffen (default).
    SecondaryStiffening,
    /// No axial restraint (β = 0); the axial springs are ignored.
    Linear,
}

/// The keyword `"exact"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ExactKeyword {
    /// The closed-form beam-column solution, N → ∞.
    Exact,
}

/// Number of Fourier terms (1 ≤ N ≤ 1000), or `"exact"` for the closed form.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(untagged)]
pub enum FourierTermsInput {
    /// Truncated Fourier sine series with this many terms (1 ≤ N ≤ 1000; the server's
    /// `limits.max_fourier_terms` may be lower).
    Count(u64),
    /// The exact guide.
    Exact(ExactKeyword),
}

/// Time integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum MethodInput {
    /// Runge–Kutta–Nyström 6(4) with error control, converged summary values (default).
    Adaptive,
    /// The thesis' Newmark average-acceleration method at a fixed step (reproduces UCTSTIFF).
    Newmark,
}

/// Numerical choices.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SolverInput {
    /// Fourier terms of the guide shape (default 3, the thesis' choice) or `"exact"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<FourierTermsInput>, example = 3)]
    pub fourier_terms: Option<FourierTermsInput>,
    /// `adaptive` (default) or `newmark`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub method: Option<MethodInput>,
    /// Newmark's fixed dimensionless step Δτ (default 0.01; 1e-5 ≤ Δτ ≤ 0.5). Newmark only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 0.01, minimum = 1e-5, maximum = 0.5)]
    pub time_step: Option<f64>,
    /// Adaptive local relative tolerance (default 6e-8; 1e-13 ≤ tol ≤ 1e-3). Adaptive only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 6e-8, minimum = 1e-13, maximum = 1e-3)]
    pub tolerance: Option<f64>,
    /// Spans the corner may travel in contact before the event is reported as not ended
    /// (default 10).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 10.0, exclusive_minimum = 0.0, maximum = 100.0)]
    pub max_spans: Option<f64>,
}

/// How histories are sampled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum SamplingInput {
    /// `points` instants evenly spaced in time over the contact, both ends included (default).
    Uniform,
    /// One point per integrator step (as many as the integrator took; `points` is ignored
    /// except that 0 still means no history).
    Steps,
}

/// Which histories to return.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct HistoryInput {
    /// Number of points (default 200; 0: summary only). At most the service's
    /// `limits.max_history_points` (stated in the served document).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 200, minimum = 0)]
    pub points: Option<u64>,
    /// `uniform` (default) or `steps`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sampling: Option<SamplingInput>,
}

/// Bounds on the work of one request, set by whoever runs the engine (the service reads them
/// from its configuration).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Most history points a case may ask for (and most steps returned with `steps`).
    pub max_history_points: usize,
    /// Largest `max_spans` a case may ask for.
    pub max_spans: f64,
    /// Most Fourier terms.
    pub max_fourier_terms: usize,
    /// Step budget of one event (every attempted step counts).
    pub max_steps: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits { max_history_points: 10_000, max_spans: 100.0, max_fourier_terms: 1000, max_steps: 200_000 }
    }
}

/// One invalid field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FieldError {
    /// JSON pointer to the field, e.g. `/physical/span_m`.
    pub pointer: String,
    /// The offending value (`null` when missing).
    pub value: Value,
    /// The allowed range or form, e.g. `> 0`.
    pub allowed: String,
    /// What is wrong, in words.
    pub message: String,
}

/// Every problem found in a case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct InvalidCase {
    /// One entry per offending field.
    pub errors: Vec<FieldError>,
}

impl std::fmt::Display for InvalidCase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, e) in self.errors.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{}: {} (value {}, allowed {})", e.pointer, e.message, e.value, e.allowed)?;
        }
        Ok(())
    }
}

impl std::error::Error for InvalidCase {}

/// Collects field errors so that all of them are reported together.
#[derive(Debug, Default)]
pub(crate) struct Problems(pub(crate) Vec<FieldError>);

impl Problems {
    pub(crate) fn push(
        &mut self,
        pointer: impl Into<String>,
        value: Value,
        allowed: impl Into<String>,
        message: impl Into<String>,
    ) {
        self.0.push(FieldError {
            pointer: pointer.into(),
            value,
            allowed: allowed.into(),
            message: message.into(),
        });
    }

    /// A required number: present, finite and satisfying `ok`; `None` (with an error) otherwise.
    pub(crate) fn number(
        &mut self,
        pointer: &str,
        value: Option<f64>,
        ok: impl Fn(f64) -> bool,
        allowed: &str,
    ) -> Option<f64> {
        match value {
            None => {
                self.push(pointer, Value::Null, allowed, "required");
                None
            }
            Some(v) if v.is_finite() && ok(v) => Some(crate::numbers::fold_negative_zero(v)),
            Some(v) => {
                self.push(pointer, json!(v), allowed, "out of range");
                None
            }
        }
    }

    /// An optional number: absent, or finite and satisfying `ok`.
    pub(crate) fn optional(
        &mut self,
        pointer: &str,
        value: Option<f64>,
        ok: impl Fn(f64) -> bool,
        allowed: &str,
    ) -> Option<Option<f64>> {
        match value {
            None => Some(None),
            Some(_) => self.number(pointer, value, ok, allowed).map(Some),
        }
    }

    /// Exactly one of two alternative fields.
    pub(crate) fn one_of<'a, T>(
        &mut self,
        base: &str,
        a: (&str, &'a Option<T>),
        b: (&str, &'a Option<T>),
    ) -> Option<Either<&'a T>> {
        match (a.1, b.1) {
            (Some(x), None) => Some(Either::First(x)),
            (None, Some(y)) => Some(Either::Second(y)),
            (Some(_), Some(_)) => {
                self.push(
                    format!("{base}/{}", b.0),
                    Value::Null,
                    format!("exactly one of {} or {}", a.0, b.0),
                    "both alternatives given",
                );
                None
            }
            (None, None) => {
                self.push(
                    format!("{base}/{}", a.0),
                    Value::Null,
                    format!("exactly one of {} or {}", a.0, b.0),
                    "required",
                );
                None
            }
        }
    }

    pub(crate) fn into_result<T>(self, value: Option<T>) -> Result<T, InvalidCase> {
        match value {
            Some(v) if self.0.is_empty() => Ok(v),
            _ => Err(InvalidCase { errors: self.0 }),
        }
    }
}

/// One of two alternatives.
pub(crate) enum Either<T> {
    First(T),
    Second(T),
}

/// The scales that turn dimensionless results into SI (model.md §3, §7).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Scales {
    /// Natural frequency `ω = sqrt(k_g/m_e)` (with the continuity factor), rad/s.
    pub omega_rad_s: f64,
    /// Length scale `sqrt(I/A)`, m.
    pub length_m: f64,
    /// Force scale `k_g·sqrt(I/A)`, N.
    pub force_n: f64,
    /// Moment scale `l·k_g·sqrt(I/A)`, N·m.
    pub moment_n_m: f64,
    /// Time scale `1/ω`, s.
    pub time_s: f64,
    /// Velocity scale `ω·sqrt(I/A)`, m/s.
    pub velocity_m_s: f64,
    /// Span `l`, m: positions are `ξ·l`.
    pub span_m: f64,
    /// Euler load of the span `π²EI/l²`, N: tensions are `q·P_cr`.
    pub euler_load_n: f64,
    /// Midspan stiffness used, `f·48EI/l³`, N/m.
    pub midspan_stiffness_n_per_m: f64,
    /// Effective mass at the corner, kg.
    pub effective_mass_kg: f64,
}

/// Shape representation, normalised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum GuideShape {
    /// Fourier series with `terms` terms.
    Fourier {
        /// Number of terms.
        terms: usize,
    },
    /// Closed-form exact guide.
    Exact,
}

/// Integrator, normalised.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case", tag = "method")]
pub enum Integrator {
    /// Adaptive Runge–Kutta–Nyström 6(4).
    Adaptive {
        /// Local relative tolerance.
        tolerance: f64,
    },
    /// Fixed-step Newmark.
    Newmark {
        /// Fixed step Δτ.
        time_step: f64,
    },
}

/// The dimensionless parameters as echoed in results.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct DimensionlessParameters {
    /// `k_b/k_g`.
    pub r: f64,
    /// `EA/(k_a l)`, `null`: no axial springs.
    pub k_bar: Option<f64>,
    /// `P/P_cr`.
    pub p: f64,
    /// `v_s/(ω l)`.
    pub v_bar: f64,
    /// `x_0/l`.
    pub xi0: f64,
    /// `(u_0/ω)·sqrt(A/I)`.
    pub y_dot0: f64,
}

impl From<DimensionlessParameters> for Parameters {
    fn from(d: DimensionlessParameters) -> Self {
        Parameters { r: d.r, k_bar: d.k_bar, p: d.p, v_bar: d.v_bar, xi0: d.xi0, y_dot0: d.y_dot0 }
    }
}

/// Normalised settings: every default filled in.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct NormalisedSettings {
    /// Axial guide behaviour.
    pub guide_model: GuideModelInput,
    /// Guide shape representation.
    pub guide_shape: GuideShape,
    /// Time integrator.
    pub integrator: Integrator,
    /// Span bound of the contact.
    pub max_spans: f64,
    /// Step budget.
    pub max_steps: usize,
}

/// Histories requested, normalised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct HistoryRequest {
    /// Number of points, 0 for none.
    pub points: usize,
    /// Sampling.
    pub sampling: SamplingInput,
}

/// A case with defaults filled in and physical inputs reduced: what the engine runs and what
/// the id hashes. Field order is fixed, so its JSON is canonical.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NormalisedCase {
    /// The dimensionless parameters.
    pub parameters: DimensionlessParameters,
    /// The numerical settings.
    pub settings: NormalisedSettings,
    /// Histories to return.
    pub history: HistoryRequest,
    /// SI scales, for physical cases.
    pub scales: Option<Scales>,
    /// Notes on questionable but valid combinations.
    pub warnings: Vec<String>,
}

impl NormalisedCase {
    /// Stable id: BLAKE3 of the engine version and the canonical JSON, hex.
    pub fn id(&self) -> String {
        let mut hasher = blake3::Hasher::new();
        hasher.update(ENGINE_VERSION.as_bytes());
        hasher.update(b"\n");
        hasher.update(&serde_json::to_vec(self).expect("a normalised case always serialises"));
        hasher.finalize().to_hex().to_string()
    }

    /// The engine's settings.
    pub fn engine_settings(&self) -> engine::Settings {
        let s = &self.settings;
        engine::Settings {
            guide_model: match s.guide_model {
                GuideModelInput::SecondaryStiffening => GuideModel::SecondaryStiffening,
                GuideModelInput::Linear => GuideModel::Linear,
            },
            series: match s.guide_shape {
                GuideShape::Fourier { terms } => GuideSeries::Fourier(terms),
                GuideShape::Exact => GuideSeries::Exact,
            },
            method: match s.integrator {
                Integrator::Adaptive { tolerance } => Method::Adaptive { tolerance },
                Integrator::Newmark { time_step } => Method::Newmark { time_step },
            },
            bounds: engine::Bounds { max_spans: s.max_spans, max_steps: s.max_steps },
        }
    }
}

/// The physical reduction before the domain check (so that each derived value can be blamed
/// on the field that produced it).
pub(crate) struct Reduced {
    pub(crate) parameters: DimensionlessParameters,
    pub(crate) scales: Scales,
    pub(crate) k_bar_present: bool,
    pub(crate) continuity_factor: f64,
    /// The field each derived parameter is blamed on.
    pub(crate) blame: [Blame; 6],
}

/// Where a derived parameter's problem is reported: the input it is blamed on, the value given
/// there, and how the parameter follows it with the other inputs held (`parameter ∝
/// input^exponent`), so that the answer can give that input's own allowed range, in its unit.
pub(crate) struct Blame {
    parameter: &'static str,
    pointer: String,
    input: f64,
    exponent: f64,
    unit: &'static str,
    /// The parameter in terms of the inputs: which others it also depends on.
    formula: &'static str,
}

/// The blames of a physical reduction (the single case's and a sustained run's): each
/// parameter on the input it is proportional to, or the input itself.
pub(crate) fn physical_blame(
    base: &str,
    structure: &Structure,
    speed: f64,
    impact: f64,
    xi0: f64,
    xi0_pointer: String,
) -> [Blame; 6] {
    let at = |field: &str| format!("{base}/{field}");
    let blame = |parameter, pointer, input, exponent, unit, formula| Blame {
        parameter,
        pointer,
        input,
        exponent,
        unit,
        formula,
    };
    [
        blame("r", at("bunton_stiffness_n_per_m"), structure.bunton_stiffness, 1.0, "N/m", "r = k_b/k_g"),
        blame(
            "k_bar",
            at("axial_spring_stiffness_n_per_m"),
            structure.axial_spring_stiffness,
            -1.0,
            "N/m",
            "k_bar = EA/(k_a·l)",
        ),
        blame("p", structure.p_pointer.clone(), structure.p_input, 1.0, "", "p = P/P_cr"),
        blame(
            "v_bar",
            at("hoisting_speed_m_s"),
            speed,
            1.0,
            "m/s",
            "v_bar = v_s/(ω·l), ω = sqrt(k_g/m_e): it also depends on the span, the guide's stiffness and the mass",
        ),
        blame("xi0", xi0_pointer, xi0, 1.0, "", "xi0: the impact position"),
        blame(
            "y_dot0",
            at("impact_velocity_m_s"),
            impact,
            1.0,
            "m/s",
            "y_dot0 = u0/(ω·sqrt(I/A)), ω = sqrt(k_g/m_e): it also depends on the guide's section and stiffness and the mass",
        ),
    ]
}

/// Reduction of the structural part of a physical case: guide, buntons, axial springs and
/// load. Returns `(r, k_bar, p, scales-without-mass)`. Shared with the force–deflection curve.
pub(crate) struct Structure {
    pub(crate) span: f64,
    pub(crate) youngs: f64,
    pub(crate) area: f64,
    pub(crate) second_moment: f64,
    pub(crate) midspan_stiffness: f64,
    pub(crate) continuity_factor: f64,
    pub(crate) r: f64,
    pub(crate) k_bar: Option<f64>,
    pub(crate) p: f64,
    pub(crate) p_pointer: String,
    /// The value given at `p_pointer` (the ratio itself, or the axial force).
    pub(crate) p_input: f64,
    pub(crate) bunton_stiffness: f64,
    /// 0: none.
    pub(crate) axial_spring_stiffness: f64,
    pub(crate) euler_load: f64,
}

pub(crate) fn reduce_structure(
    input: &PhysicalInput,
    base: &str,
    problems: &mut Problems,
) -> Option<Structure> {
    let positive = |v: f64| v > 0.0;
    let at = |field: &str| format!("{base}/{field}");
    let span = problems.number(&at("span_m"), input.span_m, positive, "> 0");
    let youngs = problems.number(&at("youngs_modulus_pa"), input.youngs_modulus_pa, positive, "> 0");
    let area = problems.number(&at("area_m2"), input.area_m2, positive, "> 0");
    let stiffness_given = problems.one_of(
        base,
        ("second_moment_m4", &input.second_moment_m4),
        ("midspan_stiffness_n_per_m", &input.midspan_stiffness_n_per_m),
    );
    let bending = match stiffness_given {
        Some(Either::First(&i)) => {
            problems.number(&at("second_moment_m4"), Some(i), positive, "> 0").map(Either::First)
        }
        Some(Either::Second(&k)) => {
            problems.number(&at("midspan_stiffness_n_per_m"), Some(k), positive, "> 0").map(Either::Second)
        }
        None => None,
    };
    let factor = problems
        .optional(
            &at("continuity_factor"),
            input.continuity_factor,
            |f| (1.0..=10.0).contains(&f),
            "1 ≤ continuity_factor ≤ 10",
        )
        .map(|f| f.unwrap_or(1.0));
    let bunton =
        problems.number(&at("bunton_stiffness_n_per_m"), input.bunton_stiffness_n_per_m, positive, "> 0");
    let axial_spring = problems.optional(
        &at("axial_spring_stiffness_n_per_m"),
        input.axial_spring_stiffness_n_per_m,
        |k| k >= 0.0,
        "≥ 0 (0: no axial springs)",
    );
    let load = problems.one_of(
        base,
        ("axial_load_ratio", &input.axial_load_ratio),
        ("axial_force_n", &input.axial_force_n),
    );
    let load = match load {
        Some(Either::First(&ratio)) => problems
            .number(
                &at("axial_load_ratio"),
                Some(ratio),
                |p| (domain::P_MIN..1.0).contains(&p),
                "-100 ≤ axial_load_ratio < 1 (≥ 1: the guide has buckled)",
            )
            .map(Either::First),
        Some(Either::Second(&force)) => problems
            .number(&at("axial_force_n"), Some(force), |_| true, "finite, below the Euler load")
            .map(Either::Second),
        None => None,
    };
    let (span, youngs, area, bending, factor, bunton, axial_spring, load) =
        (span?, youngs?, area?, bending?, factor?, bunton?, axial_spring?, load?);
    let second_moment = match bending {
        Either::First(i) => i,
        Either::Second(k) => k * span.powi(3) / (48.0 * youngs),
    };
    let base_stiffness = 48.0 * youngs * second_moment / span.powi(3);
    // The continuity factor multiplies k_g wherever it appears (ω, r, V̄s, Ẏ0, force and moment
    // scales) while p (against the real Euler load), k̄ and sqrt(I/A) keep their meaning.
    let midspan_stiffness = factor * base_stiffness;
    let euler_load = PI * PI * youngs * second_moment / (span * span);
    // Each size may be valid alone and their combination still leave floating point (a span of
    // 1e-200 m: span² underflows, the Euler load is infinite and every ratio NaN). Say so once,
    // at the guide, rather than report a NaN range against the axial load.
    if ![euler_load, midspan_stiffness].iter().all(|v| v.is_finite() && *v > 0.0) {
        problems.push(
            base,
            json!({ "span_m": span, "youngs_modulus_pa": youngs, "second_moment_m4": second_moment }),
            "sizes whose Euler load π²EI/l² and stiffness 48EI/l³ are finite and positive",
            "the guide's Euler load π²EI/l² or midspan stiffness 48EI/l³ is zero, infinite or undefined \
             for these sizes: their combination is outside floating-point range",
        );
        return None;
    }
    let p_input = match load {
        Either::First(value) | Either::Second(value) => value,
    };
    let (p, p_pointer) = match load {
        Either::First(ratio) => (ratio, at("axial_load_ratio")),
        Either::Second(force) => {
            let ratio = force / euler_load;
            if !(domain::P_MIN..1.0).contains(&ratio) {
                problems.push(
                    at("axial_force_n"),
                    json!(force),
                    format!("-100·P_cr ≤ axial_force_n < P_cr = {euler_load:.6e} N"),
                    format!("gives P/P_cr = {ratio:.6}: at or above the Euler load the guide has buckled and this model does not apply"),
                );
                return None;
            }
            (ratio, at("axial_force_n"))
        }
    };
    let axial_spring = axial_spring.unwrap_or(0.0);
    let k_bar = if axial_spring > 0.0 { Some(youngs * area / (axial_spring * span)) } else { None };
    Some(Structure {
        span,
        youngs,
        area,
        second_moment,
        midspan_stiffness,
        continuity_factor: factor,
        r: bunton / midspan_stiffness,
        k_bar,
        p,
        p_pointer,
        p_input,
        bunton_stiffness: bunton,
        axial_spring_stiffness: axial_spring,
        euler_load,
    })
}

fn reduce_physical(input: &PhysicalInput, problems: &mut Problems) -> Option<Reduced> {
    let base = "/physical";
    let positive = |v: f64| v > 0.0;
    let at = |field: &str| format!("{base}/{field}");
    let structure = reduce_structure(input, base, problems);
    let mass = match problems.one_of(
        base,
        ("effective_mass_kg", &input.effective_mass_kg.map(|_| ())),
        ("skip", &input.skip.as_ref().map(|_| ())),
    ) {
        Some(Either::First(_)) => {
            problems.number(&at("effective_mass_kg"), input.effective_mass_kg, positive, "> 0")
        }
        Some(Either::Second(_)) => {
            let skip = input.skip.as_ref().expect("checked present");
            let m = problems.number(&at("skip/mass_kg"), skip.mass_kg, positive, "> 0");
            let inertia = problems.number(&at("skip/inertia_kg_m2"), skip.inertia_kg_m2, positive, "> 0");
            let arm = problems.number(&at("skip/cg_to_corner_m"), skip.cg_to_corner_m, |v| v >= 0.0, "≥ 0");
            match (m, inertia, arm) {
                // [2.7]: the corner's effective mass of a rigid body free to translate and rotate.
                (Some(m), Some(i), Some(l1)) => Some(m * i / (i + m * l1 * l1)),
                _ => None,
            }
        }
        None => None,
    };
    let speed = problems.number(&at("hoisting_speed_m_s"), input.hoisting_speed_m_s, positive, "> 0");
    let impact = problems.number(&at("impact_velocity_m_s"), input.impact_velocity_m_s, positive, "> 0");
    let position = problems.one_of(
        base,
        ("impact_position", &input.impact_position),
        ("impact_height_m", &input.impact_height_m),
    );
    let (structure, mass, speed, impact, position) = (structure?, mass?, speed?, impact?, position?);
    let (xi0, xi0_pointer) = match position {
        Either::First(&fraction) => (
            problems.number(
                &at("impact_position"),
                Some(fraction),
                |x| (0.0..1.0).contains(&x),
                "0 ≤ impact_position < 1",
            )?,
            at("impact_position"),
        ),
        Either::Second(&height) => {
            let span = structure.span;
            (
                problems.number(
                    &at("impact_height_m"),
                    Some(height),
                    |h| h >= 0.0 && h < span,
                    &format!("0 ≤ impact_height_m < span_m = {span}"),
                )? / span,
                at("impact_height_m"),
            )
        }
    };
    let omega = (structure.midspan_stiffness / mass).sqrt();
    let length = (structure.second_moment / structure.area).sqrt();
    let parameters = DimensionlessParameters {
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
        effective_mass_kg: mass,
    };
    let _ = structure.youngs;
    Some(Reduced {
        parameters,
        scales,
        k_bar_present: structure.k_bar.is_some(),
        continuity_factor: structure.continuity_factor,
        blame: physical_blame(base, &structure, speed, impact, xi0, xi0_pointer),
    })
}

fn dimensionless(input: &DimensionlessInput, problems: &mut Problems) -> Option<DimensionlessParameters> {
    let base = "/dimensionless";
    let at = |field: &str| format!("{base}/{field}");
    // Presence and finiteness here; the ranges are the engine's, checked below on every
    // present field (missing ones replaced by harmless values) so that all problems are
    // reported together.
    let any = |_: f64| true;
    let r = problems.number(&at("r"), input.r, any, "1e-6 ≤ r ≤ 1e6");
    let k_bar = problems.optional(&at("k_bar"), input.k_bar, any, "0 < k_bar ≤ 1e12, or null");
    let p = problems.number(&at("p"), input.p, any, "-100 ≤ p < 1");
    let v_bar = problems.number(&at("v_bar"), input.v_bar, any, "0 < v_bar ≤ 100");
    let xi0 = problems.number(&at("xi0"), input.xi0, any, "0 ≤ xi0 < 1");
    let y_dot0 = problems.number(&at("y_dot0"), input.y_dot0, any, "1e-100 ≤ y_dot0 ≤ 1e4");
    let probe = DimensionlessParameters {
        r: r.unwrap_or(1.0),
        k_bar: k_bar.flatten(),
        p: p.unwrap_or(0.0),
        v_bar: v_bar.unwrap_or(0.3),
        xi0: xi0.unwrap_or(0.5),
        y_dot0: y_dot0.unwrap_or(1.0),
    };
    check_dimensionless(&probe, base, problems);
    Some(DimensionlessParameters { r: r?, k_bar: k_bar?, p: p?, v_bar: v_bar?, xi0: xi0?, y_dot0: y_dot0? })
}

/// Reports every engine-domain violation of dimensionless inputs, at `base/<parameter>`.
pub(crate) fn check_dimensionless(parameters: &DimensionlessParameters, base: &str, problems: &mut Problems) {
    for violation in Parameters::from(*parameters).violations() {
        problems.push(
            format!("{base}/{}", violation.field),
            json!(violation.value),
            format!("{} ({})", violation.allowed, violation.field),
            "out of range",
        );
    }
}

/// Reports every engine-domain violation of the parameters derived from a physical case, each
/// at the input it is blamed on: the value given there, and that input's allowed range with the
/// other inputs as given (from the parameter's range and how it follows the input), beside the
/// parameter's own range and what else it depends on.
pub(crate) fn check_derived(parameters: &DimensionlessParameters, blame: &[Blame], problems: &mut Problems) {
    for violation in Parameters::from(*parameters).violations() {
        let Some(b) = blame.iter().find(|b| b.parameter == violation.field) else {
            problems.push(
                violation.field,
                json!(violation.value),
                violation.allowed,
                "outside the model's domain",
            );
            continue;
        };
        let name = b.pointer.rsplit('/').next().unwrap_or(&b.pointer);
        let unit = if b.unit.is_empty() { String::new() } else { format!(" {}", b.unit) };
        // The input's range: each bound of the parameter's, scaled back along `input^exponent`.
        // (A bound of 0 is reached at an input of 0 or, for a negative exponent, without end.)
        let scaled = |bound: f64| match (bound == 0.0, b.exponent > 0.0) {
            (true, true) => 0.0,
            (true, false) => f64::INFINITY,
            (false, _) => b.input * (bound / violation.value).powf(1.0 / b.exponent),
        };
        let (low, high) = (scaled(violation.bounds.0), scaled(violation.bounds.1));
        let (low, high) = if low <= high { (low, high) } else { (high, low) };
        let input_range = if !(violation.value.is_finite() && violation.value != 0.0 && low.is_finite()) {
            None
        } else if high == f64::INFINITY {
            Some(format!("{name} ≥ {}{unit}", significant(low)))
        } else if !high.is_finite() {
            None
        } else if low == 0.0 {
            Some(format!("{name} ≤ {}{unit}", significant(high)))
        } else {
            Some(format!("{} ≤ {name} ≤ {}{unit}", significant(low), significant(high)))
        };
        let range = match input_range {
            Some(input_range) => {
                format!("{input_range} with the other inputs as given ({}; {})", b.formula, violation.allowed)
            }
            None => format!("{} ({})", violation.allowed, b.formula),
        };
        problems.push(
            b.pointer.clone(),
            json!(b.input),
            range,
            format!(
                "gives {} = {}, outside the model's domain",
                violation.field,
                significant(violation.value)
            ),
        );
    }
}

/// A number in a message: six significant digits, in exponent form outside [1e-3, 1e6).
fn significant(v: f64) -> String {
    if v.is_finite() {
        crate::numbers::six_significant(v)
    } else {
        v.to_string()
    }
}

impl Case {
    /// Fills in defaults, reduces physical inputs, and checks everything against the model's
    /// domain and `limits`; all problems are reported together.
    pub fn normalise(&self, limits: &Limits) -> Result<NormalisedCase, InvalidCase> {
        let mut problems = Problems::default();
        let mut warnings = Vec::new();
        let reduced = match (&self.dimensionless, &self.physical) {
            (Some(d), None) => dimensionless(d, &mut problems).map(|parameters| (parameters, None)),
            (None, Some(physical)) => reduce_physical(physical, &mut problems).map(|reduced| {
                check_derived(&reduced.parameters, &reduced.blame, &mut problems);
                if reduced.k_bar_present && reduced.continuity_factor != 1.0 && self.guide_model != Some(GuideModelInput::Linear) {
                    warnings.push(
                        "a continuity factor combined with axial springs counts the guide's continuity twice (model.md §8); \
                         it belongs with the linear guide model"
                            .to_string(),
                    );
                }
                (reduced.parameters, Some(reduced.scales))
            }),
            (Some(_), Some(_)) => {
                problems.push("/physical", Value::Null, "exactly one of dimensionless or physical", "both given");
                None
            }
            (None, None) => {
                problems.push("/dimensionless", Value::Null, "exactly one of dimensionless or physical", "required");
                None
            }
        };
        let settings = self.settings(limits, &mut problems);
        let history = self.history_request(limits, &mut problems);
        if let (Some((parameters, _)), Some(settings)) = (&reduced, &settings) {
            if parameters.k_bar.is_none()
                && settings.guide_model == GuideModelInput::SecondaryStiffening
                && self.guide_model.is_some()
            {
                warnings.push("secondary_stiffening without axial springs (k_bar null or axial spring stiffness 0) is the linear model".to_string());
            }
        }
        let value = match (reduced, settings, history) {
            (Some((parameters, scales)), Some(settings), Some(history)) => {
                Some(NormalisedCase { parameters, settings, history, scales, warnings })
            }
            _ => None,
        };
        problems.into_result(value)
    }

    fn settings(&self, limits: &Limits, problems: &mut Problems) -> Option<NormalisedSettings> {
        let solver = self.solver.clone().unwrap_or_default();
        let guide_shape = match solver.fourier_terms {
            None => Some(GuideShape::Fourier { terms: engine::DEFAULT_FOURIER_TERMS }),
            Some(FourierTermsInput::Exact(_)) => Some(GuideShape::Exact),
            Some(FourierTermsInput::Count(n)) => {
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
        let integrator = match solver.method.unwrap_or(MethodInput::Adaptive) {
            MethodInput::Adaptive => {
                if let Some(step) = solver.time_step {
                    problems.push(
                        "/solver/time_step",
                        json!(step),
                        "absent for method adaptive (use tolerance)",
                        "time_step applies to method newmark only",
                    );
                }
                problems
                    .optional(
                        "/solver/tolerance",
                        solver.tolerance,
                        |t| (domain::TOLERANCE_MIN..=domain::TOLERANCE_MAX).contains(&t),
                        "1e-13 ≤ tolerance ≤ 1e-3",
                    )
                    .map(|t| Integrator::Adaptive { tolerance: t.unwrap_or(engine::DEFAULT_TOLERANCE) })
            }
            MethodInput::Newmark => {
                if let Some(tolerance) = solver.tolerance {
                    problems.push(
                        "/solver/tolerance",
                        json!(tolerance),
                        "absent for method newmark (use time_step)",
                        "tolerance applies to method adaptive only",
                    );
                }
                problems
                    .optional(
                        "/solver/time_step",
                        solver.time_step,
                        |t| (domain::TIME_STEP_MIN..=domain::TIME_STEP_MAX).contains(&t),
                        "1e-5 ≤ time_step ≤ 0.5",
                    )
                    .map(|t| Integrator::Newmark { time_step: t.unwrap_or(engine::DEFAULT_NEWMARK_STEP) })
            }
        };
        let span_limit = limits.max_spans.min(domain::MAX_SPANS_MAX);
        let max_spans = problems
            .optional(
                "/solver/max_spans",
                solver.max_spans,
                |s| s > 0.0 && s <= span_limit,
                &format!("0 < max_spans ≤ {span_limit}"),
            )
            .map(|s| s.unwrap_or(10.0));
        let guide_model = self.guide_model.unwrap_or(GuideModelInput::SecondaryStiffening);
        Some(NormalisedSettings {
            guide_model,
            guide_shape: guide_shape?,
            integrator: integrator?,
            max_spans: max_spans?,
            max_steps: limits.max_steps,
        })
    }

    fn history_request(&self, limits: &Limits, problems: &mut Problems) -> Option<HistoryRequest> {
        let history = self.history.clone().unwrap_or_default();
        let points = history.points.unwrap_or(200);
        if points > limits.max_history_points as u64 {
            problems.push(
                "/history/points",
                json!(points),
                format!("0 ≤ points ≤ {}", limits.max_history_points),
                "more history points than this service returns",
            );
            return None;
        }
        Some(HistoryRequest {
            points: points as usize,
            sampling: history.sampling.unwrap_or(SamplingInput::Uniform),
        })
    }
}
