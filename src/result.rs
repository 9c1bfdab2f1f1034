//! The result document (api-contract.md) and its assembly from an engine event.
//!
//! The physics core returns dimensionless numbers; this module turns them into the stable
//! document clients read: summary and columnar histories, in dimensionless form always and in
//! SI when the case was physical, plus the accuracy the integrator achieved.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::case::{
    Case, DimensionlessParameters, NormalisedCase, NormalisedSettings, SamplingInput, Scales, ENGINE_VERSION,
};
use crate::engine::{self, Event, EventError, Peak, Sample};

/// Where a maximum occurs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Location {
    /// Dimensionless time after impact.
    pub tau: f64,
    /// Position in spans from the bunton below the impact.
    pub xi: f64,
}

/// Where each maximum occurs (dimensionless).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MaximaLocations {
    /// Of the displacement.
    pub max_displacement: Location,
    /// Of the skip force.
    pub max_skip_force: Location,
    /// Of the bunton force.
    pub max_bunton_force: Location,
    /// Of the bending moment.
    pub max_bending_moment: Location,
    /// Of the induced axial tension.
    pub max_axial_tension: Location,
}

/// The summary of the event, dimensionless (model.md §3, §7).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Summary {
    /// Where the skip leaves the guide, in spans from the bunton below the impact (can exceed 1).
    pub rebound_position: f64,
    /// Contact time `τ_c`.
    pub contact_time: f64,
    /// Lateral velocity at separation, positive away from the guide.
    pub rebound_velocity: f64,
    /// Rebound velocity over impact velocity (> 1: the skip was catapulted).
    pub rebound_velocity_ratio: f64,
    /// Largest total corner displacement.
    pub max_displacement: f64,
    /// Largest skip (contact) force.
    pub max_skip_force: f64,
    /// Largest bunton force (the larger of the two buntons at each instant).
    pub max_bunton_force: f64,
    /// Largest bending moment of the guide at the load point.
    pub max_bending_moment: f64,
    /// Largest induced axial tension `q = N/P_cr` (0 without axial springs).
    pub max_axial_tension: f64,
    /// Where each maximum occurs.
    pub locations: MaximaLocations,
}

/// Where a maximum occurs, SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct LocationSi {
    /// Time after impact, s.
    pub time_s: f64,
    /// Height of the corner above the bunton below the impact, m.
    pub position_m: f64,
}

/// Where each maximum occurs, SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MaximaLocationsSi {
    /// Of the displacement.
    pub max_displacement: LocationSi,
    /// Of the skip force.
    pub max_skip_force: LocationSi,
    /// Of the bunton force.
    pub max_bunton_force: LocationSi,
    /// Of the bending moment.
    pub max_bending_moment: LocationSi,
    /// Of the induced axial tension.
    pub max_axial_tension: LocationSi,
}

/// The summary in SI units (physical cases only).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SummarySi {
    /// Height above the bunton below the impact where the skip leaves the guide, m.
    pub rebound_position_m: f64,
    /// Contact time, s.
    pub contact_time_s: f64,
    /// Rebound velocity, m/s (positive away from the guide).
    pub rebound_velocity_m_s: f64,
    /// Largest corner displacement, m.
    pub max_displacement_m: f64,
    /// Largest skip force, N.
    pub max_skip_force_n: f64,
    /// Largest bunton force, N.
    pub max_bunton_force_n: f64,
    /// Largest bending moment, N·m.
    pub max_bending_moment_n_m: f64,
    /// Largest induced axial tension, N.
    pub max_axial_tension_n: f64,
    /// Where each maximum occurs.
    pub locations: MaximaLocationsSi,
}

/// Columnar histories over the contact, dimensionless; every array has the same length.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct History {
    /// Dimensionless time `τ`.
    pub tau: Vec<f64>,
    /// Position `ξ` in spans from the bunton below the impact.
    pub xi: Vec<f64>,
    /// Total corner displacement `Y`.
    pub displacement: Vec<f64>,
    /// `dY/dτ` (positive into the guide).
    pub velocity: Vec<f64>,
    /// `d²Y/dτ²`.
    pub acceleration: Vec<f64>,
    /// Skip force `T̄`.
    pub skip_force: Vec<f64>,
    /// Force on the bunton below the corner's current span.
    pub bunton_force_below: Vec<f64>,
    /// Force on the bunton above.
    pub bunton_force_above: Vec<f64>,
    /// Guide bending part of the displacement.
    pub guide_displacement: Vec<f64>,
    /// Bunton part of the displacement.
    pub bunton_displacement: Vec<f64>,
    /// Induced axial tension ratio `q`.
    pub axial_tension: Vec<f64>,
    /// Bending moment at the load point.
    pub bending_moment: Vec<f64>,
}

/// Columnar histories in SI units (physical cases only).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct HistorySi {
    /// Time after impact, s.
    pub time_s: Vec<f64>,
    /// Corner height above the bunton below the impact, m.
    pub position_m: Vec<f64>,
    /// Corner displacement, m.
    pub displacement_m: Vec<f64>,
    /// Lateral velocity, m/s.
    pub velocity_m_s: Vec<f64>,
    /// Lateral acceleration, m/s².
    pub acceleration_m_s2: Vec<f64>,
    /// Skip force, N.
    pub skip_force_n: Vec<f64>,
    /// Force on the bunton below, N.
    pub bunton_force_below_n: Vec<f64>,
    /// Force on the bunton above, N.
    pub bunton_force_above_n: Vec<f64>,
    /// Guide part of the displacement, m.
    pub guide_displacement_m: Vec<f64>,
    /// Bunton part of the displacement, m.
    pub bunton_displacement_m: Vec<f64>,
    /// Induced axial tension, N.
    pub axial_tension_n: Vec<f64>,
    /// Bending moment, N·m.
    pub bending_moment_n_m: Vec<f64>,
}

impl History {
    /// `(name, column)` pairs in document order, for CSV and similar flat formats.
    pub fn columns(&self) -> Vec<(&'static str, &[f64])> {
        vec![
            ("tau", &self.tau),
            ("xi", &self.xi),
            ("displacement", &self.displacement),
            ("velocity", &self.velocity),
            ("acceleration", &self.acceleration),
            ("skip_force", &self.skip_force),
            ("bunton_force_below", &self.bunton_force_below),
            ("bunton_force_above", &self.bunton_force_above),
            ("guide_displacement", &self.guide_displacement),
            ("bunton_displacement", &self.bunton_displacement),
            ("axial_tension", &self.axial_tension),
            ("bending_moment", &self.bending_moment),
        ]
    }
}

impl HistorySi {
    /// `(name, column)` pairs in document order.
    pub fn columns(&self) -> Vec<(&'static str, &[f64])> {
        vec![
            ("time_s", &self.time_s),
            ("position_m", &self.position_m),
            ("displacement_m", &self.displacement_m),
            ("velocity_m_s", &self.velocity_m_s),
            ("acceleration_m_s2", &self.acceleration_m_s2),
            ("skip_force_n", &self.skip_force_n),
            ("bunton_force_below_n", &self.bunton_force_below_n),
            ("bunton_force_above_n", &self.bunton_force_above_n),
            ("guide_displacement_m", &self.guide_displacement_m),
            ("bunton_displacement_m", &self.bunton_displacement_m),
            ("axial_tension_n", &self.axial_tension_n),
            ("bending_moment_n_m", &self.bending_moment_n_m),
        ]
    }
}

/// What the integration cost and how accurate it is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Accuracy {
    /// `adaptive` or `newmark`.
    pub method: String,
    /// Adaptive: the local relative tolerance per step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    /// Newmark: the fixed step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_step: Option<f64>,
    /// Adaptive: the accumulated local error estimates relative to the solution's scale —
    /// an estimate of the relative error of the summary values, not a guarantee (the
    /// verification suite checks the true error stays within twice it over the design space).
    /// Newmark: `null` (its error is O(Δτ²), about 1–2 % on the peaks at Δτ = 0.01).
    pub estimated_relative_error: Option<f64>,
    /// Whether maxima and the separation were located between steps (adaptive) or sampled at
    /// steps (Newmark, as the thesis).
    pub located_between_steps: bool,
    /// Steps accepted.
    pub steps: usize,
    /// Steps rejected by the error control.
    pub rejected_steps: usize,
    /// Force-law evaluations during the integration.
    pub force_evaluations: usize,
}

/// The result of one simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SimulationResult {
    /// Stable hash of the normalised case and engine version: the same case always gets the
    /// same id.
    pub id: String,
    /// Engine version that computed it.
    pub engine_version: String,
    /// The dimensionless parameters computed with (physical inputs reduced).
    pub parameters: DimensionlessParameters,
    /// The settings computed with, every default filled in.
    pub settings: NormalisedSettings,
    /// SI scales (physical cases only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scales: Option<Scales>,
    /// Dimensionless summary.
    pub summary: Summary,
    /// SI summary (physical cases only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub summary_si: Option<SummarySi>,
    /// Dimensionless histories (absent when `history.points` is 0).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub history: Option<History>,
    /// SI histories (physical cases with histories only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub history_si: Option<HistorySi>,
    /// Accuracy achieved and effort spent.
    pub accuracy: Accuracy,
    /// Notes about valid but questionable inputs.
    pub warnings: Vec<String>,
    /// The case as given by the request that computed this result (the service fills it in;
    /// the library's [`simulate`] leaves it out), so that a report or a client can show the
    /// physical inputs, which `parameters` and `scales` do not all keep (E and A apart, the
    /// axial spring, the skip as a rigid body). Cases with the same `id` are equivalent —
    /// the same dimensionless parameters, settings and scales, so the same result — but may
    /// state their inputs differently; the cached result echoes the first request's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inputs: Option<Case>,
}

/// Why a valid case produced no result.
#[derive(Debug, Clone, PartialEq)]
pub enum SimulationError {
    /// The engine could not complete the event within its bounds.
    Event(EventError),
    /// A result was not finite (a defect: reported rather than returned as a number).
    NonFinite(&'static str),
}

impl std::fmt::Display for SimulationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SimulationError::Event(e) => e.fmt(f),
            SimulationError::NonFinite(what) => {
                write!(f, "the computation produced a non-finite {what}; no result is returned")
            }
        }
    }
}

impl std::error::Error for SimulationError {}

fn location(peak: &Peak) -> Location {
    Location { tau: peak.tau, xi: peak.xi }
}

fn summary_of(event: &Event) -> Summary {
    let s = &event.summary;
    Summary {
        rebound_position: s.rebound_position,
        contact_time: s.contact_time,
        rebound_velocity: s.rebound_velocity,
        rebound_velocity_ratio: s.rebound_velocity_ratio,
        max_displacement: s.max_displacement.value,
        max_skip_force: s.max_skip_force.value,
        max_bunton_force: s.max_bunton_force.value,
        max_bending_moment: s.max_bending_moment.value,
        max_axial_tension: s.max_tension.value,
        locations: MaximaLocations {
            max_displacement: location(&s.max_displacement),
            max_skip_force: location(&s.max_skip_force),
            max_bunton_force: location(&s.max_bunton_force),
            max_bending_moment: location(&s.max_bending_moment),
            max_axial_tension: location(&s.max_tension),
        },
    }
}

fn summary_si(summary: &Summary, scales: &Scales) -> SummarySi {
    let at = |l: &Location| LocationSi { time_s: l.tau * scales.time_s, position_m: l.xi * scales.span_m };
    let l = &summary.locations;
    SummarySi {
        rebound_position_m: summary.rebound_position * scales.span_m,
        contact_time_s: summary.contact_time * scales.time_s,
        rebound_velocity_m_s: summary.rebound_velocity * scales.velocity_m_s,
        max_displacement_m: summary.max_displacement * scales.length_m,
        max_skip_force_n: summary.max_skip_force * scales.force_n,
        max_bunton_force_n: summary.max_bunton_force * scales.force_n,
        max_bending_moment_n_m: summary.max_bending_moment * scales.moment_n_m,
        max_axial_tension_n: summary.max_axial_tension * scales.euler_load_n,
        locations: MaximaLocationsSi {
            max_displacement: at(&l.max_displacement),
            max_skip_force: at(&l.max_skip_force),
            max_bunton_force: at(&l.max_bunton_force),
            max_bending_moment: at(&l.max_bending_moment),
            max_axial_tension: at(&l.max_axial_tension),
        },
    }
}

fn history_of(samples: &[Sample]) -> History {
    let column = |f: fn(&Sample) -> f64| samples.iter().map(f).collect::<Vec<f64>>();
    History {
        tau: column(|s| s.tau),
        xi: column(|s| s.xi),
        displacement: column(|s| s.displacement),
        velocity: column(|s| s.velocity),
        acceleration: column(|s| s.acceleration),
        skip_force: column(|s| s.skip_force),
        bunton_force_below: column(|s| s.bunton_force_below),
        bunton_force_above: column(|s| s.bunton_force_above),
        guide_displacement: column(|s| s.guide_displacement),
        bunton_displacement: column(|s| s.bunton_displacement),
        axial_tension: column(|s| s.tension),
        bending_moment: column(|s| s.bending_moment),
    }
}

fn history_si(history: &History, scales: &Scales) -> HistorySi {
    let scaled = |column: &[f64], factor: f64| column.iter().map(|v| v * factor).collect::<Vec<f64>>();
    // d²y/dt² = (d²Y/dτ²)·ω²·sqrt(I/A).
    let acceleration = scales.omega_rad_s * scales.velocity_m_s;
    HistorySi {
        time_s: scaled(&history.tau, scales.time_s),
        position_m: scaled(&history.xi, scales.span_m),
        displacement_m: scaled(&history.displacement, scales.length_m),
        velocity_m_s: scaled(&history.velocity, scales.velocity_m_s),
        acceleration_m_s2: scaled(&history.acceleration, acceleration),
        skip_force_n: scaled(&history.skip_force, scales.force_n),
        bunton_force_below_n: scaled(&history.bunton_force_below, scales.force_n),
        bunton_force_above_n: scaled(&history.bunton_force_above, scales.force_n),
        guide_displacement_m: scaled(&history.guide_displacement, scales.length_m),
        bunton_displacement_m: scaled(&history.bunton_displacement, scales.length_m),
        axial_tension_n: scaled(&history.axial_tension, scales.euler_load_n),
        bending_moment_n_m: scaled(&history.bending_moment, scales.moment_n_m),
    }
}

fn accuracy_of(event: &Event) -> Accuracy {
    let e = &event.effort;
    let (method, tolerance, time_step, estimate, located) = match event.settings.method {
        engine::Method::Adaptive { tolerance } => {
            ("adaptive", Some(tolerance), None, Some(e.error_estimate), true)
        }
        engine::Method::Newmark { time_step } => ("newmark", None, Some(time_step), None, false),
    };
    Accuracy {
        method: method.to_string(),
        tolerance,
        time_step,
        estimated_relative_error: estimate,
        located_between_steps: located,
        steps: e.accepted_steps,
        rejected_steps: e.rejected_steps,
        force_evaluations: e.force_evaluations,
    }
}

/// Every number of the result is finite, or the name of the first that is not.
fn first_non_finite(result: &SimulationResult) -> Option<&'static str> {
    let s = &result.summary;
    let summary = [
        s.rebound_position,
        s.contact_time,
        s.rebound_velocity,
        s.rebound_velocity_ratio,
        s.max_displacement,
        s.max_skip_force,
        s.max_bunton_force,
        s.max_bending_moment,
        s.max_axial_tension,
    ];
    if summary.iter().any(|v| !v.is_finite()) {
        return Some("summary value");
    }
    if let Some(si) = &result.summary_si {
        let values = [
            si.rebound_position_m,
            si.contact_time_s,
            si.rebound_velocity_m_s,
            si.max_displacement_m,
            si.max_skip_force_n,
            si.max_bunton_force_n,
            si.max_bending_moment_n_m,
            si.max_axial_tension_n,
        ];
        if values.iter().any(|v| !v.is_finite()) {
            return Some("SI summary value");
        }
    }
    if let Some(h) = &result.history {
        if h.columns().iter().any(|(_, c)| c.iter().any(|v| !v.is_finite())) {
            return Some("history value");
        }
    }
    if let Some(h) = &result.history_si {
        if h.columns().iter().any(|(_, c)| c.iter().any(|v| !v.is_finite())) {
            return Some("SI history value");
        }
    }
    None
}

/// Runs a normalised case and assembles its result document.
pub fn simulate(case: &NormalisedCase) -> Result<SimulationResult, SimulationError> {
    let event = engine::simulate_event(&case.parameters.into(), &case.engine_settings())
        .map_err(SimulationError::Event)?;
    let summary = summary_of(&event);
    let samples = match (case.history.points, case.history.sampling) {
        (0, _) => None,
        (points, SamplingInput::Uniform) => Some(event.trajectory.resample(points)),
        (points, SamplingInput::Steps) => {
            let mut all = event.trajectory.every_step();
            all.truncate(points.max(2));
            Some(all)
        }
    };
    let history = samples.as_deref().map(history_of);
    let result = SimulationResult {
        id: case.id(),
        engine_version: ENGINE_VERSION.to_string(),
        parameters: case.parameters,
        settings: case.settings,
        scales: case.scales,
        summary,
        summary_si: case.scales.as_ref().map(|scales| summary_si(&summary, scales)),
        history_si: match (&history, &case.scales) {
            (Some(h), Some(scales)) => Some(history_si(h, scales)),
            _ => None,
        },
        history,
        accuracy: accuracy_of(&event),
        warnings: case.warnings.clone(),
        inputs: None,
    };
    match first_non_finite(&result) {
        Some(what) => Err(SimulationError::NonFinite(what)),
        None => Ok(result),
    }
}

/// The engine's summary of the result document `json`, exactly as it was computed — or
/// `None` when `json` is not a result document with id `id`.
///
/// A study reuses cached single-case results through this (see
/// [`crate::studies::EventCache`]), so it must give back the very `f64`s the engine
/// produced: the document writes each number in its shortest round-trip form, and each is
/// read back here with the standard library's correctly rounded parser rather than
/// serde_json's default float parser, which may be one unit in the last place off. A study
/// is then bit-identical whether its events were computed or found in the cache.
pub fn engine_summary_of_document(json: &[u8], id: &str) -> Option<engine::Summary> {
    let doc: exact::Document<'_> = serde_json::from_slice(json).ok()?;
    (doc.id == id).then(|| doc.summary.engine())
}

/// The summary part of a result document, numbers read exactly.
mod exact {
    use serde::de::Error as _;
    use serde::{Deserialize, Deserializer};
    use serde_json::value::RawValue;

    use crate::engine::{self, Peak};

    /// A number parsed from its JSON text by `str::parse` (correctly rounded).
    pub(super) struct Exact(pub(super) f64);

    impl<'de> Deserialize<'de> for Exact {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            let raw = <&RawValue>::deserialize(d)?;
            raw.get().parse().map(Exact).map_err(D::Error::custom)
        }
    }

    #[derive(Deserialize)]
    pub(super) struct Document<'a> {
        #[serde(borrow)]
        pub(super) id: std::borrow::Cow<'a, str>,
        pub(super) summary: Summary,
    }

    #[derive(Deserialize)]
    pub(super) struct Location {
        tau: Exact,
        xi: Exact,
    }

    #[derive(Deserialize)]
    pub(super) struct Locations {
        max_displacement: Location,
        max_skip_force: Location,
        max_bunton_force: Location,
        max_bending_moment: Location,
        max_axial_tension: Location,
    }

    #[derive(Deserialize)]
    pub(super) struct Summary {
        rebound_position: Exact,
        contact_time: Exact,
        rebound_velocity: Exact,
        rebound_velocity_ratio: Exact,
        max_displacement: Exact,
        max_skip_force: Exact,
        max_bunton_force: Exact,
        max_bending_moment: Exact,
        max_axial_tension: Exact,
        locations: Locations,
    }

    impl Summary {
        pub(super) fn engine(&self) -> engine::Summary {
            let peak = |value: &Exact, at: &Location| Peak { value: value.0, tau: at.tau.0, xi: at.xi.0 };
            let l = &self.locations;
            engine::Summary {
                rebound_position: self.rebound_position.0,
                contact_time: self.contact_time.0,
                rebound_velocity: self.rebound_velocity.0,
                rebound_velocity_ratio: self.rebound_velocity_ratio.0,
                max_displacement: peak(&self.max_displacement, &l.max_displacement),
                max_skip_force: peak(&self.max_skip_force, &l.max_skip_force),
                max_bunton_force: peak(&self.max_bunton_force, &l.max_bunton_force),
                max_bending_moment: peak(&self.max_bending_moment, &l.max_bending_moment),
                max_tension: peak(&self.max_axial_tension, &l.max_axial_tension),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::{Case, Limits};

    fn case(json: serde_json::Value) -> NormalisedCase {
        serde_json::from_value::<Case>(json).unwrap().normalise(&Limits::default()).unwrap()
    }

    #[test]
    fn the_engine_summary_comes_back_bit_for_bit_from_the_document() {
        // Physical and dimensionless, several positions: many 17-digit numbers.
        for xi0 in [0.0, 0.137, 0.5, 0.93] {
            for c in [
                case(serde_json::json!({"dimensionless": {"r": 61.663, "k_bar": 4.812, "p": 0.5,
                    "v_bar": 0.3187, "xi0": xi0, "y_dot0": 3.41}, "history": {"points": 0}})),
                case(serde_json::json!({"physical": {"effective_mass_kg": 6950.0, "span_m": 6.1,
                    "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3, "second_moment_m4": 1.0096e-5,
                    "bunton_stiffness_n_per_m": 2.633e7, "axial_spring_stiffness_n_per_m": 4.9145e7,
                    "axial_load_ratio": 0.3, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0,
                    "impact_position": xi0}, "history": {"points": 0}})),
            ] {
                let event = engine::simulate_event(&c.parameters.into(), &c.engine_settings()).unwrap();
                let json = serde_json::to_vec(&simulate(&c).unwrap()).unwrap();
                let back = engine_summary_of_document(&json, &c.id()).expect("parses");
                assert_eq!(format!("{back:?}"), format!("{:?}", event.summary));
                assert_eq!(back, event.summary);
            }
        }
    }

    #[test]
    fn a_document_of_another_id_or_no_document_gives_nothing() {
        let c = case(serde_json::json!({"dimensionless": {"r": 61.663, "k_bar": 4.812, "p": 0.5,
            "v_bar": 0.3187, "xi0": 0.5, "y_dot0": 3.41}, "history": {"points": 0}}));
        let json = serde_json::to_vec(&simulate(&c).unwrap()).unwrap();
        assert!(engine_summary_of_document(&json, "another id").is_none());
        assert!(engine_summary_of_document(b"{\"id\": \"x\"}", "x").is_none());
        assert!(engine_summary_of_document(b"not json", "x").is_none());
    }
}
