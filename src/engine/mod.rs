//! The physics core: one slamming event of model.md, pure computation.
//!
//! No HTTP, no I/O, no async, no global state: every function here is a deterministic map
//! from numbers to numbers, safe to call from any thread. The service and the CLI are shells
//! around [`simulate_event`] and [`force_deflection_curve`].
//!
//! Map: [`compliance`] (the guide's `g`, `h` for Fourier and exact shapes) → [`force`] (the
//! scalar tension reduction `T̄(Y, ξ)`) → [`integrate`] (the two time integrators producing a
//! [`trajectory::Trajectory`]) → [`peaks`] (maxima located between steps) → [`Event`].
//! [`mod@reference`] is the thesis' N×N Newton, kept only to check [`force`].

pub mod compliance;
pub mod curve;
pub mod force;
pub mod force_series;
pub mod integrate;
mod lanes;
pub mod peaks;
pub mod reference;
pub mod trajectory;

use std::fmt;

pub use compliance::GuideSeries;
pub use curve::{force_deflection_curve, CurvePoint};
pub use force::{ContactState, ForceLaw};
pub use integrate::{Bounds, Effort};
pub use peaks::{Peak, Quantity};
pub use trajectory::{Node, Sample, Trajectory};

/// The six dimensionless parameters of model.md §3.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Parameters {
    /// Bunton to guide stiffness `r = k_b/k_g`.
    pub r: f64,
    /// Axial stiffness of guide to end springs `k̄ = EA/(k_a l)`; `None`: no axial springs.
    pub k_bar: Option<f64>,
    /// Axial compression ratio `p = P/P_cr` (< 1; negative is tension).
    pub p: f64,
    /// Hoisting speed `V̄s = v_s/(ω l)`.
    pub v_bar: f64,
    /// Impact position `ξ0 = x0/l` in `[0, 1)`.
    pub xi0: f64,
    /// Impact velocity `Ẏ0 = (u0/ω)·sqrt(A/I)`.
    pub y_dot0: f64,
}

/// How the guide responds axially (model.md §8).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GuideModel {
    /// Finite axial end springs: the guide stretches and stiffens (this model).
    SecondaryStiffening,
    /// No axial restraint (β = 0): the SDRC and Pretorius model. Ignores `k̄`.
    Linear,
}

/// The time integrator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Runge–Kutta–Nyström 6(4) with error control to this local relative tolerance (default).
    Adaptive {
        /// Local error per step relative to the solution's scale.
        tolerance: f64,
    },
    /// The thesis' Newmark average-acceleration method at this fixed `Δτ`.
    Newmark {
        /// Fixed dimensionless time step.
        time_step: f64,
    },
}

/// The default local tolerance of the adaptive method. With it every summary value of the
/// verification cases of model.md §9 is within 1e-6 relative of the reference (tested).
pub const DEFAULT_TOLERANCE: f64 = 6e-8;
/// The thesis' time step.
pub const DEFAULT_NEWMARK_STEP: f64 = 0.01;
/// The thesis' number of Fourier terms.
pub const DEFAULT_FOURIER_TERMS: usize = 3;

/// Everything about an event that is not a physical parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Axial behaviour of the guide.
    pub guide_model: GuideModel,
    /// Shape representation of the guide.
    pub series: GuideSeries,
    /// Time integrator.
    pub method: Method,
    /// Work bounds.
    pub bounds: Bounds,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            guide_model: GuideModel::SecondaryStiffening,
            series: GuideSeries::Fourier(DEFAULT_FOURIER_TERMS),
            method: Method::Adaptive { tolerance: DEFAULT_TOLERANCE },
            bounds: Bounds { max_spans: 10.0, max_steps: 200_000 },
        }
    }
}

/// Why an event produced no result. Serialisable (tagged by `kind`) so that a failed event
/// inside a study can be reported field by field.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EventError {
    /// A parameter outside the model's domain (the case layer normally catches these first).
    OutOfDomain {
        /// Every offending parameter.
        violations: Vec<DomainViolation>,
    },
    /// The corner was still in contact after travelling the allowed number of spans.
    DidNotEnd {
        /// The bound, in spans.
        spans: f64,
        /// Dimensionless time reached.
        tau: f64,
    },
    /// The step budget ran out before the separation.
    StepBudgetExceeded {
        /// The budget.
        steps: usize,
        /// Dimensionless time reached.
        tau: f64,
    },
}

impl fmt::Display for EventError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EventError::OutOfDomain { violations } => {
                write!(f, "parameters outside the model's domain:")?;
                for v in violations {
                    write!(f, " {} = {} (allowed {});", v.field, Readable(v.value), v.allowed)?;
                }
                Ok(())
            }
            EventError::DidNotEnd { spans, tau } => write!(
                f,
                "the skip was still in contact with the guide after travelling {spans} spans \
                 (τ = {tau:.6}); the event did not end within the bound"
            ),
            EventError::StepBudgetExceeded { steps, tau } => write!(
                f,
                "the event needed more than {steps} time steps, or more guide-sum work than its \
                 budget (600 Fourier terms per allowed step; reached τ = {tau:.6}); it was \
                 abandoned rather than truncated"
            ),
        }
    }
}

impl std::error::Error for EventError {}

/// A number as a person reads it: plain for everyday magnitudes, in exponent form otherwise
/// (`{}` of f64 spells 5e-324 with 323 zeros).
struct Readable(f64);

impl fmt::Display for Readable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let magnitude = self.0.abs();
        if magnitude != 0.0 && magnitude.is_finite() && !(1e-4..1e7).contains(&magnitude) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

/// One parameter outside the domain of model.md §11.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DomainViolation {
    /// The parameter's name as in the case document (`r`, `k_bar`, …).
    pub field: &'static str,
    /// The offending value.
    pub value: f64,
    /// The allowed range, in words.
    pub allowed: &'static str,
    /// The range's ends (open or closed as `allowed` says).
    pub bounds: (f64, f64),
}

/// The supported domain. Model.md §11 gives the open conditions; the finite outer limits keep
/// every event's work bounded and its arithmetic far from overflow, and lie well outside any
/// real shaft (the datum shaft has r ≈ 62, k̄ ≈ 4.8, V̄s ≈ 0.32, Ẏ0 ≈ 3.4).
pub mod domain {
    /// `r` in `[R_MIN, R_MAX]`. Model.md asks only `r > 0`, but the bunton compliance is
    /// `c_b = (ξ² + (1−ξ)²)/r`: at `r = 5e-324` it is infinite and every force vanishes (found
    /// by schemathesis), and well before that the contact period `~2π·sqrt(c_b)` is thousands
    /// of τ, no event ends and the arithmetic runs in subnormal numbers. 1e-6 — a bunton a
    /// million times softer than the guide — is far below any shaft and keeps `c_b ≤ 1e6`.
    pub const R_MIN: f64 = 1e-6;
    /// Upper end of `r`.
    pub const R_MAX: f64 = 1e6;
    /// `k̄` in `(0, K_BAR_MAX]`.
    pub const K_BAR_MAX: f64 = 1e12;
    /// `p` in `[P_MIN, 1)`.
    pub const P_MIN: f64 = -100.0;
    /// `V̄s` in `(0, V_BAR_MAX]`.
    pub const V_BAR_MAX: f64 = 100.0;
    /// `Ẏ0` in `[Y_DOT0_MIN, Y_DOT0_MAX]`. Model.md asks only `Ẏ0 > 0`, but an impact so slow
    /// that the displacement scale `Ẏ0/ω` times the tolerance leaves the normal floating-point
    /// range (below ~1e-290) has no accurate answer: at `Ẏ0 = 5e-324` the error control
    /// rejected every step until the step budget ran out (found by schemathesis, 13 s with
    /// N = 999). 1e-100 leaves 190 decades of margin and is far below any physical impact.
    pub const Y_DOT0_MIN: f64 = 1e-100;
    /// Upper end of `Ẏ0`.
    pub const Y_DOT0_MAX: f64 = 1e4;
    /// Fourier terms in `[1, FOURIER_TERMS_MAX]`.
    pub const FOURIER_TERMS_MAX: usize = 1000;
    /// Adaptive tolerance in `[TOLERANCE_MIN, TOLERANCE_MAX]`.
    pub const TOLERANCE_MIN: f64 = 1e-13;
    /// Upper end of the adaptive tolerance.
    pub const TOLERANCE_MAX: f64 = 1e-3;
    /// Newmark step in `[TIME_STEP_MIN, TIME_STEP_MAX]`.
    pub const TIME_STEP_MIN: f64 = 1e-5;
    /// Upper end of the Newmark step.
    pub const TIME_STEP_MAX: f64 = 0.5;
    /// Span bound in `(0, MAX_SPANS_MAX]`.
    pub const MAX_SPANS_MAX: f64 = 100.0;
}

impl Parameters {
    /// Every parameter outside the supported domain (empty when all are valid).
    pub fn violations(&self) -> Vec<DomainViolation> {
        let mut found = Vec::new();
        let mut check = |field, value: f64, ok: bool, allowed, bounds| {
            if !(value.is_finite() && ok) {
                found.push(DomainViolation { field, value, allowed, bounds });
            }
        };
        check(
            "r",
            self.r,
            self.r >= domain::R_MIN && self.r <= domain::R_MAX,
            "1e-6 ≤ r ≤ 1e6",
            (domain::R_MIN, domain::R_MAX),
        );
        if let Some(k) = self.k_bar {
            check(
                "k_bar",
                k,
                k > 0.0 && k <= domain::K_BAR_MAX,
                "0 < k_bar ≤ 1e12, or null for no axial springs",
                (0.0, domain::K_BAR_MAX),
            );
        }
        check(
            "p",
            self.p,
            self.p >= domain::P_MIN && self.p < 1.0,
            "-100 ≤ p < 1 (p ≥ 1: the guide has buckled)",
            (domain::P_MIN, 1.0),
        );
        check(
            "v_bar",
            self.v_bar,
            self.v_bar > 0.0 && self.v_bar <= domain::V_BAR_MAX,
            "0 < v_bar ≤ 100",
            (0.0, domain::V_BAR_MAX),
        );
        check("xi0", self.xi0, (0.0..1.0).contains(&self.xi0), "0 ≤ xi0 < 1", (0.0, 1.0));
        check(
            "y_dot0",
            self.y_dot0,
            self.y_dot0 >= domain::Y_DOT0_MIN && self.y_dot0 <= domain::Y_DOT0_MAX,
            "1e-100 ≤ y_dot0 ≤ 1e4",
            (domain::Y_DOT0_MIN, domain::Y_DOT0_MAX),
        );
        found
    }

    /// The force law of these parameters under `settings`.
    pub fn force_law(&self, settings: &Settings) -> ForceLaw {
        let beta = match settings.guide_model {
            GuideModel::SecondaryStiffening => force::beta_from_k_bar(self.k_bar),
            GuideModel::Linear => 0.0,
        };
        ForceLaw { r: self.r, p: self.p, beta, series: settings.series }
    }
}

/// The summary of one event (model.md §7), dimensionless.
///
/// Serde derives are here so that a summary can travel between processes exactly (a work
/// queue's chunk results); with serde_json's `float_roundtrip` a value reads back to the bit.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Summary {
    /// `ξ0 + V̄s·τ_c`, in spans from the bunton below the impact (may exceed 1).
    pub rebound_position: f64,
    /// `τ_c`.
    pub contact_time: f64,
    /// `−dY/dτ` at separation (positive: away from the guide).
    pub rebound_velocity: f64,
    /// Rebound velocity over impact velocity.
    pub rebound_velocity_ratio: f64,
    /// Largest total displacement.
    pub max_displacement: Peak,
    /// Largest skip force.
    pub max_skip_force: Peak,
    /// Largest bunton force (the larger of the two buntons at each instant).
    pub max_bunton_force: Peak,
    /// Largest bending moment at the load point.
    pub max_bending_moment: Peak,
    /// Largest induced tension ratio `q`.
    pub max_tension: Peak,
}

/// A computed event.
#[derive(Debug, Clone)]
pub struct Event {
    /// The parameters it was computed for.
    pub parameters: Parameters,
    /// The settings it was computed with.
    pub settings: Settings,
    /// The contact history.
    pub trajectory: Trajectory,
    /// Its summary.
    pub summary: Summary,
    /// What it cost.
    pub effort: Effort,
}

/// Simulates one slamming event from impact to separation.
pub fn simulate_event(parameters: &Parameters, settings: &Settings) -> Result<Event, EventError> {
    let violations = parameters.violations();
    if !violations.is_empty() {
        return Err(EventError::OutOfDomain { violations });
    }
    let law = parameters.force_law(settings);
    let Parameters { xi0, v_bar, y_dot0, .. } = *parameters;
    let (trajectory, effort) = match settings.method {
        Method::Adaptive { tolerance } => {
            integrate::adaptive(&law, xi0, v_bar, y_dot0, tolerance, settings.bounds)?
        }
        Method::Newmark { time_step } => {
            integrate::newmark(&law, xi0, v_bar, y_dot0, time_step, settings.bounds)?
        }
    };
    let samples = trajectory.every_step();
    let peak = |quantity| match settings.method {
        // Peaks are refined to far below the integration error: to 1e-4 of a step in the
        // abscissa, or a value the quadratic model corrects by less than 1e-8 (its error then
        // ~1e-10, see `peaks::CORRECTION_TOLERANCE`).
        Method::Adaptive { .. } => peaks::refined_peak(&trajectory, &samples, quantity, 1e-4),
        Method::Newmark { .. } => peaks::sampled_peak(&samples, quantity),
    };
    let end = trajectory.nodes().last().expect("at least the impact and separation nodes");
    let rebound_velocity = -end.velocity;
    let summary = Summary {
        rebound_position: xi0 + v_bar * end.tau,
        contact_time: end.tau,
        rebound_velocity,
        rebound_velocity_ratio: rebound_velocity / y_dot0,
        max_displacement: peak(Quantity::Displacement),
        max_skip_force: peak(Quantity::SkipForce),
        max_bunton_force: peak(Quantity::BuntonForce),
        max_bending_moment: peak(Quantity::BendingMoment),
        max_tension: peak(Quantity::Tension),
    };
    Ok(Event { parameters: *parameters, settings: *settings, trajectory, summary, effort })
}
