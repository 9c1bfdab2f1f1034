//! Amplification factors and the guide-model comparison (model.md §8, thesis tables 4.1–4.5
//! and figs 4.12–4.19).
//!
//! *Amplification*: a result at axial load ratio `p` divided by the same result at `p = 0`, all
//! else equal — how much rock-induced compression raises the design loads.
//!
//! *Guide-model comparison*: the study's guide against the **linear** guide (no axial springs)
//! whose midspan stiffness is multiplied by a continuity factor `f` — SDRC's approximation of
//! the continuous guide string with `f = 1.9`; `f = 1` is the same guide without axial springs.
//! The factor multiplies `k_g` wherever it appears: `ω = sqrt(f·k_g/m_e)`, so
//! `r' = r/f`, `V̄s' = V̄s/√f`, `Ẏ0' = Ẏ0/√f`, while `p` (against the real Euler load) and the
//! length scale `sqrt(I/A)` keep their meaning. The comparison guide's results are converted
//! back to the *base* guide's scales (forces and moments ×f, velocities ×√f, times ÷√f), so the
//! two can be compared number for number, dimensionless or SI, for dimensionless and physical
//! bases alike. A physical base whose own continuity factor is not 1 is compared with
//! `f` times *its* midspan stiffness.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::case::{GuideModelInput, Problems};
use crate::engine::{simulate_event, EventError, GuideModel, Parameters, Peak, Settings, Summary};

/// SDRC's continuity factor.
pub const SDRC_CONTINUITY_FACTOR: f64 = 1.9;

/// The guide a study is compared with: linear (no axial springs), midspan stiffness times a
/// continuity factor.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"continuity_factor": 1.9}))]
pub struct ComparisonInput {
    /// Continuity factor multiplying the midspan stiffness of the linear comparison guide;
    /// 1 ≤ f ≤ 10, default 1.9 (SDRC). 1: the same guide without axial springs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 1.9)]
    pub continuity_factor: Option<f64>,
}

/// The comparison guide as computed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ComparisonModel {
    /// Always `linear`.
    pub guide_model: GuideModelInput,
    /// The continuity factor used.
    pub continuity_factor: f64,
}

/// Checks the comparison request (pointer `/compare_with`): `None` when absent.
pub(crate) fn resolve_comparison(
    input: Option<&ComparisonInput>,
    problems: &mut Problems,
) -> Option<Option<ComparisonModel>> {
    let Some(input) = input else { return Some(None) };
    let factor = problems.optional(
        "/compare_with/continuity_factor",
        input.continuity_factor,
        |f| (1.0..=10.0).contains(&f),
        "1 ≤ continuity_factor ≤ 10",
    )?;
    Some(Some(ComparisonModel {
        guide_model: GuideModelInput::Linear,
        continuity_factor: factor.unwrap_or(SDRC_CONTINUITY_FACTOR),
    }))
}

impl ComparisonModel {
    /// The engine parameters of the comparison guide for the base guide's `parameters`.
    pub fn parameters(&self, parameters: &Parameters) -> Parameters {
        let f = self.continuity_factor;
        Parameters {
            r: parameters.r / f,
            v_bar: parameters.v_bar / f.sqrt(),
            y_dot0: parameters.y_dot0 / f.sqrt(),
            ..*parameters
        }
    }

    /// The engine settings of the comparison guide: the base's numerics, linear guide.
    pub fn settings(&self, settings: &Settings) -> Settings {
        Settings { guide_model: GuideModel::Linear, ..*settings }
    }

    /// Expresses a summary computed in the comparison guide's own scales in the base guide's
    /// scales: forces and moments ×f, velocities ×√f, times ÷√f; positions, displacements and
    /// ratios unchanged.
    pub fn to_base_scales(&self, s: &Summary) -> Summary {
        let f = self.continuity_factor;
        let root = f.sqrt();
        let peak = |p: &Peak, factor: f64| Peak { value: p.value * factor, tau: p.tau / root, xi: p.xi };
        Summary {
            rebound_position: s.rebound_position,
            contact_time: s.contact_time / root,
            rebound_velocity: s.rebound_velocity * root,
            rebound_velocity_ratio: s.rebound_velocity_ratio,
            max_displacement: peak(&s.max_displacement, 1.0),
            max_skip_force: peak(&s.max_skip_force, f),
            max_bunton_force: peak(&s.max_bunton_force, f),
            max_bending_moment: peak(&s.max_bending_moment, f),
            max_tension: peak(&s.max_tension, 1.0),
        }
    }

    /// One event of the comparison guide at the base's `parameters`, in the base's scales.
    pub fn simulate(&self, parameters: &Parameters, settings: &Settings) -> Result<Summary, EventError> {
        simulate_event(&self.parameters(parameters), &self.settings(settings))
            .map(|event| self.to_base_scales(&event.summary))
    }
}

/// Index of `p = 0` in a family, if present.
pub(crate) fn index_of_zero(p_values: &[f64]) -> Option<usize> {
    p_values.iter().position(|&p| p == 0.0)
}
