//! The base case of a study and the study-wide inputs every study shares: the family of axial
//! load ratios `p` and the targets of a worst-case search.
//!
//! A study varies some inputs of one case and keeps the rest. The base is a [`Case`] without
//! the inputs the study sets itself (the impact position always; `p` when the study is given
//! a family) and without histories (studies report summaries only).

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use utoipa::ToSchema;

use super::amplification::{resolve_comparison, ComparisonInput, ComparisonModel};
use super::StudyLimits;
use crate::case::{
    Case, DimensionlessInput, DimensionlessParameters, FieldError, GuideModelInput, HistoryInput,
    HistoryRequest, InvalidCase, Limits, NormalisedCase, NormalisedSettings, PhysicalInput, Problems,
    SamplingInput, Scales, SolverInput,
};
use crate::engine::{self, domain, Summary};

/// The case a study varies: a single-event case without impact position and histories.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"physical": {"effective_mass_kg": 6950.0, "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3, "midspan_stiffness_n_per_m": 427000.0, "bunton_stiffness_n_per_m": 2.633e7, "axial_spring_stiffness_n_per_m": 4.9145e7, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0}}))]
pub struct StudyBase {
    /// The dimensionless parameters (model.md §3) without `xi0` (the study sets it); `p` only
    /// when the study has no `p_values`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dimensionless: Option<DimensionlessInput>,
    /// A physical SI description (as in a case) without `impact_position` / `impact_height_m`;
    /// the axial load only when the study has no `p_values`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub physical: Option<PhysicalInput>,
    /// Axial behaviour of the guide: `secondary_stiffening` (default) or `linear`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guide_model: Option<GuideModelInput>,
    /// Numerical choices, as in a case; every one has a default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solver: Option<SolverInput>,
}

/// The default family of axial load ratios of the thesis' studies (figs 4.1–4.31).
pub const DEFAULT_P_VALUES: [f64; 4] = [0.0, 0.3, 0.6, 0.9];

/// A base reduced to what the engine needs: the parameters without meaningful `xi0` (and
/// without meaningful `p` when the study has its own family), settings and SI scales. Its
/// JSON (part of a study's id) is canonical: fixed field order, derived fields skipped.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NormalisedBase {
    /// The dimensionless parameters; `xi0` is a placeholder that every study overwrites.
    pub parameters: DimensionlessParameters,
    /// The numerical settings, every default filled in.
    pub settings: NormalisedSettings,
    /// The engine's form of `settings`.
    #[serde(skip)]
    pub engine_settings: engine::Settings,
    /// SI scales (physical bases only). Neither `p` nor `xi0` enters them.
    pub scales: Option<Scales>,
    /// Whether the base itself gave an axial load.
    pub has_axial_load: bool,
    /// Notes on questionable but valid combinations.
    pub warnings: Vec<String>,
}

impl NormalisedBase {
    /// The single-event case of this base at `(p, ξ0)`, summary only — the same
    /// [`NormalisedCase`] (and so the same [`NormalisedCase::id`]) as the equivalent case
    /// document with `"history": {"points": 0}` and the impact given as `impact_position` /
    /// `xi0`, so that a service can share its case cache with studies.
    pub fn case_at(&self, p: f64, xi0: f64) -> NormalisedCase {
        NormalisedCase {
            parameters: DimensionlessParameters { p, xi0, ..self.parameters },
            settings: self.settings,
            history: HistoryRequest { points: 0, sampling: SamplingInput::Uniform },
            scales: self.scales,
            warnings: self.warnings.clone(),
        }
    }
}

/// Placeholder impact position used to normalise a base: any valid value would do, because
/// neither the scales nor the other parameters depend on it.
const PLACEHOLDER_XI0: f64 = 0.5;

/// Prefixes every pointer of `errors` with `prefix` and moves them into `problems`.
pub(crate) fn absorb(problems: &mut Problems, prefix: &str, errors: Vec<FieldError>) {
    for mut error in errors {
        error.pointer = format!("{prefix}{}", error.pointer);
        problems.0.push(error);
    }
}

impl StudyBase {
    /// Whether the base gives an axial load (`p`, `axial_load_ratio` or `axial_force_n`).
    pub fn has_axial_load(&self) -> bool {
        self.dimensionless.as_ref().is_some_and(|d| d.p.is_some())
            || self
                .physical
                .as_ref()
                .is_some_and(|p| p.axial_load_ratio.is_some() || p.axial_force_n.is_some())
    }

    /// The single-event case this base describes, with the study's placeholders for the
    /// impact position and (when absent) the axial load, and no histories.
    pub(crate) fn as_case(&self) -> Case {
        let mut dimensionless = self.dimensionless.clone();
        let mut physical = self.physical.clone();
        if let Some(d) = dimensionless.as_mut() {
            d.xi0 = Some(PLACEHOLDER_XI0);
            d.p = d.p.or(Some(0.0));
        }
        if let Some(p) = physical.as_mut() {
            p.impact_position = Some(PLACEHOLDER_XI0);
            p.impact_height_m = None;
            if p.axial_load_ratio.is_none() && p.axial_force_n.is_none() {
                p.axial_load_ratio = Some(0.0);
            }
        }
        Case {
            dimensionless,
            physical,
            guide_model: self.guide_model,
            solver: self.solver.clone(),
            history: Some(HistoryInput { points: Some(0), sampling: None }),
        }
    }

    /// Checks the base and reduces it; errors are pushed with pointers under `prefix`
    /// (e.g. `/base`). `None` when anything is wrong.
    pub(crate) fn normalise_into(
        &self,
        prefix: &str,
        limits: &Limits,
        problems: &mut Problems,
    ) -> Option<NormalisedBase> {
        let before = problems.0.len();
        if let Some(d) = &self.dimensionless {
            if let Some(xi0) = d.xi0 {
                problems.push(
                    format!("{prefix}/dimensionless/xi0"),
                    json!(xi0),
                    "absent: the study sets the impact position",
                    "the impact position of a study's base is set by the study",
                );
            }
        }
        if let Some(p) = &self.physical {
            for (field, value) in
                [("impact_position", p.impact_position), ("impact_height_m", p.impact_height_m)]
            {
                if let Some(v) = value {
                    problems.push(
                        format!("{prefix}/physical/{field}"),
                        json!(v),
                        "absent: the study sets the impact position",
                        "the impact position of a study's base is set by the study",
                    );
                }
            }
        }
        let normalised = match self.as_case().normalise(limits) {
            Ok(n) => Some(n),
            Err(InvalidCase { errors }) => {
                absorb(problems, prefix, errors);
                None
            }
        };
        let normalised = normalised.filter(|_| problems.0.len() == before)?;
        Some(NormalisedBase {
            parameters: normalised.parameters,
            settings: normalised.settings,
            engine_settings: normalised.engine_settings(),
            scales: normalised.scales,
            has_axial_load: self.has_axial_load(),
            warnings: normalised.warnings,
        })
    }
}

/// What every study request has besides its own inputs, checked: the base, the `p` family and
/// the comparison guide.
pub(crate) struct SharedInputs {
    pub(crate) base: NormalisedBase,
    pub(crate) p_values: Vec<f64>,
    pub(crate) comparison: Option<ComparisonModel>,
}

impl SharedInputs {
    /// Checks the shared inputs of a request (pointers `/base/…`, `/p_values/…`,
    /// `/compare_with/…`), each on its own so that every problem is reported; `None` when any
    /// is wrong.
    pub(crate) fn resolve(
        base: &StudyBase,
        p_values: Option<&[f64]>,
        compare_with: Option<&ComparisonInput>,
        limits: &StudyLimits,
        problems: &mut Problems,
    ) -> Option<Self> {
        let normalised = base.normalise_into("/base", &limits.case, problems);
        let base_p = normalised.as_ref().map(|b| b.parameters.p);
        let p_values = resolve_p_values(p_values, base, base_p, limits.max_p_values, problems);
        let comparison = resolve_comparison(compare_with, problems);
        Some(SharedInputs { base: normalised?, p_values: p_values?, comparison: comparison? })
    }
}

/// Resolves the family of axial load ratios: the explicit `p_values` (each checked, pointer
/// `/p_values/i`), else the base's own `p` when it gave one, else [`DEFAULT_P_VALUES`].
/// Giving both is an error (the study would silently ignore one of them).
pub(crate) fn resolve_p_values(
    p_values: Option<&[f64]>,
    base: &StudyBase,
    base_p: Option<f64>,
    max_p_values: usize,
    problems: &mut Problems,
) -> Option<Vec<f64>> {
    match p_values {
        Some(values) => {
            if base.has_axial_load() {
                problems.push(
                    "/p_values",
                    json!(values),
                    "either p_values or an axial load in the base, not both",
                    "the axial load is given twice",
                );
                return None;
            }
            if values.is_empty() || values.len() > max_p_values {
                problems.push(
                    "/p_values",
                    json!(values.len()),
                    format!("1 to {max_p_values} values"),
                    "wrong number of axial load ratios",
                );
                return None;
            }
            let mut ok = true;
            for (i, &p) in values.iter().enumerate() {
                if !(p.is_finite() && (domain::P_MIN..1.0).contains(&p)) {
                    problems.push(
                        format!("/p_values/{i}"),
                        json_number(p),
                        "-100 ≤ p < 1 (p ≥ 1: the guide has buckled)",
                        "out of range",
                    );
                    ok = false;
                }
            }
            ok.then(|| values.iter().map(|&p| crate::numbers::fold_negative_zero(p)).collect())
        }
        None => Some(match base_p {
            Some(p) if base.has_axial_load() => vec![p],
            _ => DEFAULT_P_VALUES.to_vec(),
        }),
    }
}

/// A number as JSON (non-finite numbers cannot be JSON numbers, they become strings).
pub(crate) fn json_number(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        json!(v.to_string())
    }
}

/// A result a worst-case search can maximise over the impact position.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Target {
    /// Largest bunton force over the contact (the thesis' main design load).
    BuntonForce,
    /// Rebound (separation) velocity.
    ReboundVelocity,
    /// Largest skip (contact) force.
    SkipForce,
    /// Largest bending moment of the guide at the load point.
    BendingMoment,
    /// Largest corner displacement.
    Displacement,
}

impl Target {
    /// Every target, in document order.
    pub const ALL: [Target; 5] = [
        Target::BuntonForce,
        Target::ReboundVelocity,
        Target::SkipForce,
        Target::BendingMoment,
        Target::Displacement,
    ];

    /// The target's dimensionless value in an event summary.
    pub fn value(self, summary: &Summary) -> f64 {
        match self {
            Target::BuntonForce => summary.max_bunton_force.value,
            Target::ReboundVelocity => summary.rebound_velocity,
            Target::SkipForce => summary.max_skip_force.value,
            Target::BendingMoment => summary.max_bending_moment.value,
            Target::Displacement => summary.max_displacement.value,
        }
    }

    /// The factor turning the dimensionless value into SI (N, m/s, N, N·m, m).
    pub fn si_factor(self, scales: &Scales) -> f64 {
        match self {
            Target::BuntonForce | Target::SkipForce => scales.force_n,
            Target::ReboundVelocity => scales.velocity_m_s,
            Target::BendingMoment => scales.moment_n_m,
            Target::Displacement => scales.length_m,
        }
    }

    /// The snake_case name, as in documents and CSV headers.
    pub fn name(self) -> &'static str {
        match self {
            Target::BuntonForce => "bunton_force",
            Target::ReboundVelocity => "rebound_velocity",
            Target::SkipForce => "skip_force",
            Target::BendingMoment => "bending_moment",
            Target::Displacement => "displacement",
        }
    }
}

/// Resolves the targets: at least one, no repeats; default bunton force and rebound velocity
/// (the two the thesis searches).
pub(crate) fn resolve_targets(targets: Option<&[Target]>, problems: &mut Problems) -> Option<Vec<Target>> {
    match targets {
        None => Some(vec![Target::BuntonForce, Target::ReboundVelocity]),
        Some([]) => {
            problems.push("/targets", json!([]), "1 to 5 distinct targets", "no target");
            None
        }
        Some(list) => {
            let mut seen = Vec::new();
            for (i, t) in list.iter().enumerate() {
                if seen.contains(t) {
                    problems.push(
                        format!("/targets/{i}"),
                        json!(t.name()),
                        "distinct targets",
                        "repeated target",
                    );
                    return None;
                }
                seen.push(*t);
            }
            Some(seen)
        }
    }
}
