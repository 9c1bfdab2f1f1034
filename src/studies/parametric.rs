//! Parametric studies (model.md §8, thesis figs 4.20–4.31): one physical parameter varied over
//! a range, for each `p` of a family, each point at its worst impact position.
//!
//! The parameter is changed in the *physical* description and the case is reduced again, so
//! every dimensionless parameter it enters changes with it:
//!
//! | parameter | enters |
//! |---|---|
//! | skip effective mass `m_e` | `ω`, so `V̄s` and `Ẏ0` (and the time and velocity scales) |
//! | guide midspan stiffness `k_g` | `ω`, `r`, `V̄s`, `Ẏ0`, the force and moment scales; `I = k_g l³/(48E)` and with it `P_cr` |
//! | bunton stiffness `k_b` | `r` only |
//! | bunton spacing `l` | with `I` fixed: `k_g = 48EI/l³`, hence `r`, `V̄s`, `Ẏ0`, `k̄ = EA/(k_a l)`, `P_cr` |
//! | hoisting speed `v_s` | `V̄s` only |
//! | axial spring stiffness `k_a` | `k̄` only; 0 = no axial springs (the linear guide) |
//!
//! `p` is a ratio to the Euler load of each varied guide (the thesis' convention), so a family
//! of `p` compares guides at the same fraction of their buckling load.

use serde::{Deserialize, Serialize};
use serde_json::json;
use utoipa::ToSchema;

use super::amplification::{ComparisonInput, ComparisonModel};
use super::base::{json_number, NormalisedBase, SharedInputs, StudyBase, Target};
use super::csv::Csv;
use super::search::{find_worst, Search, SearchInput, SearchSettings, WorstImpact};
use super::table::{SummaryTable, SummaryTableSi};
use super::units::{searches_of, Mismatch, UnitOutput, Units};
use super::worst_case::{
    amplification_of, resolve_search, rows, with_reference, worst_case_csv, WorstCaseComparison, WorstColumns,
};
use super::{checked, count_in_range, flag, Events, Progress, StudyCost, StudyError, StudyLimits};
use crate::case::{
    FieldError, InvalidCase, NormalisedSettings, PhysicalInput, Problems, Scales, ENGINE_VERSION,
};

/// The physical parameter a parametric study varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ParametricParameter {
    /// Skip effective mass at the corner `m_e`, kg (> 0). Replaces a `skip` description.
    EffectiveMassKg,
    /// Guide midspan stiffness `48EI/l³`, N/m (> 0), before any continuity factor.
    /// Replaces a `second_moment_m4`.
    MidspanStiffnessNPerM,
    /// Bunton lateral stiffness `k_b`, N/m (> 0).
    BuntonStiffnessNPerM,
    /// Bunton spacing = guide span `l`, m (> 0), with the second moment of area fixed.
    SpanM,
    /// Hoisting speed `v_s`, m/s (> 0).
    HoistingSpeedMS,
    /// Axial end-spring stiffness `k_a`, N/m (≥ 0; 0: no axial springs).
    AxialSpringStiffnessNPerM,
}

impl ParametricParameter {
    /// The field's name in a physical case.
    pub fn name(self) -> &'static str {
        match self {
            ParametricParameter::EffectiveMassKg => "effective_mass_kg",
            ParametricParameter::MidspanStiffnessNPerM => "midspan_stiffness_n_per_m",
            ParametricParameter::BuntonStiffnessNPerM => "bunton_stiffness_n_per_m",
            ParametricParameter::SpanM => "span_m",
            ParametricParameter::HoistingSpeedMS => "hoisting_speed_m_s",
            ParametricParameter::AxialSpringStiffnessNPerM => "axial_spring_stiffness_n_per_m",
        }
    }

    fn admits(self, v: f64) -> bool {
        match self {
            ParametricParameter::AxialSpringStiffnessNPerM => v >= 0.0,
            _ => v > 0.0,
        }
    }

    fn allowed(self) -> &'static str {
        match self {
            ParametricParameter::AxialSpringStiffnessNPerM => "≥ 0 (0: no axial springs)",
            _ => "> 0",
        }
    }

    /// The physical description with this parameter set to `value`. For the span, the second
    /// moment of area of the base is kept (from `second_moment_m4`, or from the base's midspan
    /// stiffness, span and modulus).
    pub fn apply(self, physical: &PhysicalInput, value: f64) -> PhysicalInput {
        let mut varied = physical.clone();
        match self {
            ParametricParameter::EffectiveMassKg => {
                varied.skip = None;
                varied.effective_mass_kg = Some(value);
            }
            ParametricParameter::MidspanStiffnessNPerM => {
                varied.second_moment_m4 = None;
                varied.midspan_stiffness_n_per_m = Some(value);
            }
            ParametricParameter::BuntonStiffnessNPerM => varied.bunton_stiffness_n_per_m = Some(value),
            ParametricParameter::SpanM => {
                if let (None, Some(k), Some(l), Some(e)) = (
                    physical.second_moment_m4,
                    physical.midspan_stiffness_n_per_m,
                    physical.span_m,
                    physical.youngs_modulus_pa,
                ) {
                    varied.midspan_stiffness_n_per_m = None;
                    varied.second_moment_m4 = Some(k * l.powi(3) / (48.0 * e));
                }
                varied.span_m = Some(value);
            }
            ParametricParameter::HoistingSpeedMS => varied.hoisting_speed_m_s = Some(value),
            ParametricParameter::AxialSpringStiffnessNPerM => {
                varied.axial_spring_stiffness_n_per_m = Some(value)
            }
        }
        varied
    }
}

/// The values of the varied parameter: exactly one of `values`, or `start`/`stop`/`points`
/// (evenly spaced, both ends included).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"start": 3000.0, "stop": 12000.0, "points": 20}))]
pub struct ParameterValuesInput {
    /// Explicit values, in the parameter's unit, in the order wanted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<f64>>,
    /// First value of an evenly spaced range.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<f64>,
    /// Last value of the range (may be below `start`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop: Option<f64>,
    /// Number of values of the range, ≥ 2 (or 1: `start` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<u64>,
}

/// A request for a parametric study. The base must be physical.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"base": {"physical": {"effective_mass_kg": 6950.0, "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3, "midspan_stiffness_n_per_m": 427000.0, "bunton_stiffness_n_per_m": 2.633e7, "axial_spring_stiffness_n_per_m": 4.9145e7, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0}}, "parameter": "effective_mass_kg", "values": {"start": 3000.0, "stop": 12000.0, "points": 20}, "p_values": [0.0, 0.3, 0.6, 0.9], "targets": ["bunton_force"], "amplification": true}))]
pub struct ParametricRequest {
    /// The case varied; must be `physical` (its impact position is searched).
    pub base: StudyBase,
    /// The physical parameter varied (the base's value of it is replaced).
    #[schema(example = "effective_mass_kg")]
    pub parameter: Option<ParametricParameter>,
    /// Its values.
    pub values: Option<ParameterValuesInput>,
    /// Axial load ratios (each −100 ≤ p < 1). Absent: the base's own axial load if it gives
    /// one, else 0, 0.3, 0.6, 0.9.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(min_items = 1)]
    pub p_values: Option<Vec<f64>>,
    /// Results to maximise over the impact position (default bunton force and rebound
    /// velocity).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(min_items = 1, max_items = 5)]
    pub targets: Option<Vec<Target>>,
    /// How to search (defaults: 40 scan points, 3 refinements, tolerance 1e-4).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub search: Option<SearchInput>,
    /// Also report each worst value over the worst value at `p = 0` and the same parameter
    /// value (default false).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub amplification: Option<bool>,
    /// Also search the linear guide with a continuity factor (default absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compare_with: Option<ComparisonInput>,
}

/// A checked parametric study, ready to run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParametricStudy {
    /// The parameter varied.
    pub parameter: ParametricParameter,
    /// Its values.
    pub parameter_values: Vec<f64>,
    /// The base at each value, normalised.
    pub bases: Vec<NormalisedBase>,
    /// The `p` family.
    pub p_values: Vec<f64>,
    /// The targets.
    pub targets: Vec<Target>,
    /// The search.
    pub search: SearchSettings,
    /// Whether to report amplification factors.
    pub amplification: bool,
    /// The comparison guide, if any.
    pub comparison: Option<ComparisonModel>,
}

fn resolve_values(
    input: Option<&ParameterValuesInput>,
    parameter: Option<ParametricParameter>,
    max: usize,
    problems: &mut Problems,
) -> Option<Vec<f64>> {
    let Some(input) = input else {
        problems.push("/values", json!(null), "values, or start/stop/points", "required");
        return None;
    };
    let range_given = input.start.is_some() || input.stop.is_some() || input.points.is_some();
    let values = match (&input.values, range_given) {
        (Some(values), false) => {
            if !count_in_range("/values/values", values.len(), max, "parameter values", problems) {
                return None;
            }
            values.clone()
        }
        (None, true) => {
            let start = problems.number("/values/start", input.start, |_| true, "a finite number");
            let points = match input.points {
                Some(n) if n >= 1 && n <= max as u64 => Some(n as usize),
                other => {
                    problems.push(
                        "/values/points",
                        json!(other),
                        format!("1 ≤ points ≤ {max}"),
                        if other.is_none() { "required" } else { "out of range" },
                    );
                    None
                }
            };
            let stop = match points {
                Some(1) => input.stop.or(input.start),
                _ => problems.number("/values/stop", input.stop, |_| true, "a finite number"),
            };
            let (start, stop, points) = (start?, stop?, points?);
            if points == 1 {
                vec![start]
            } else {
                (0..points).map(|i| start + (stop - start) * i as f64 / (points - 1) as f64).collect()
            }
        }
        (Some(_), true) => {
            problems.push("/values/values", json!(null), "either values or start/stop/points", "both given");
            return None;
        }
        (None, false) => {
            problems.push("/values", json!({}), "values, or start/stop/points", "empty");
            return None;
        }
    };
    let parameter = parameter?;
    let mut ok = true;
    for (i, &v) in values.iter().enumerate() {
        if !(v.is_finite() && parameter.admits(v)) {
            let pointer =
                if input.values.is_some() { format!("/values/values/{i}") } else { "/values".to_string() };
            problems.push(
                pointer,
                json_number(v),
                parameter.allowed(),
                format!("{} out of range", parameter.name()),
            );
            ok = false;
        }
    }
    ok.then(|| values.into_iter().map(crate::numbers::fold_negative_zero).collect())
}

impl ParametricRequest {
    /// Checks the request against `limits`; every problem is reported together. Each varied
    /// base is reduced again; a value giving parameters outside the model's domain is blamed
    /// on `/values/...` with the reason.
    pub fn normalise(&self, limits: &StudyLimits) -> Result<ParametricStudy, InvalidCase> {
        let mut problems = Problems::default();
        if self.base.physical.is_none() {
            problems.push(
                "/base/physical",
                json!(null),
                "a physical base",
                "a parametric study varies a physical parameter: the base must be physical",
            );
        }
        let parameter = self.parameter;
        if parameter.is_none() {
            problems.push("/parameter", json!(null), "one of the parameters", "required");
        }
        let shared = SharedInputs::resolve(
            &self.base,
            self.p_values.as_deref(),
            self.compare_with.as_ref(),
            limits,
            &mut problems,
        );
        let values =
            resolve_values(self.values.as_ref(), parameter, limits.max_parameter_values, &mut problems);
        let searched = resolve_search(self.targets.as_deref(), self.search.as_ref(), limits, &mut problems);
        let bases = match (&shared, &values, parameter, &self.base.physical) {
            (Some(_), Some(values), Some(parameter), Some(physical)) => {
                let mut bases = Vec::with_capacity(values.len());
                for (i, &v) in values.iter().enumerate() {
                    let varied =
                        StudyBase { physical: Some(parameter.apply(physical, v)), ..self.base.clone() };
                    let mut own = Problems::default();
                    match varied.normalise_into("/base", &limits.case, &mut own) {
                        Some(b) if own.0.is_empty() => bases.push(b),
                        _ => {
                            for e in own.0 {
                                problems.0.push(FieldError {
                                    pointer: if self.values.as_ref().is_some_and(|v| v.values.is_some()) {
                                        format!("/values/values/{i}")
                                    } else {
                                        "/values".to_string()
                                    },
                                    value: json_number(v),
                                    allowed: e.allowed,
                                    message: format!(
                                        "{} = {v}: {} (at {})",
                                        parameter.name(),
                                        e.message,
                                        e.pointer
                                    ),
                                });
                            }
                        }
                    }
                }
                Some(bases)
            }
            _ => None,
        };
        let study = match (parameter, values, bases, shared, searched) {
            (Some(parameter), Some(parameter_values), Some(bases), Some(shared), Some((targets, search)))
                if bases.len() == parameter_values.len() =>
            {
                Some(ParametricStudy {
                    parameter,
                    parameter_values,
                    bases,
                    p_values: shared.p_values,
                    targets,
                    search,
                    amplification: flag(self.amplification),
                    comparison: shared.comparison,
                })
            }
            _ => None,
        };
        checked(study, ParametricStudy::cost, limits, problems)
    }
}

/// The result of a parametric study: one row per `(parameter value, p, target)`, parameter
/// value major, then `p`, then target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ParametricResult {
    /// Stable hash of the normalised study and engine version: the same study always gets
    /// the same id.
    pub id: String,
    /// Engine version that computed it.
    pub engine_version: String,
    /// The parameter varied.
    pub parameter: ParametricParameter,
    /// Its values.
    pub parameter_values: Vec<f64>,
    /// The numerical settings, every default filled in.
    pub settings: NormalisedSettings,
    /// The search used.
    pub search: SearchSettings,
    /// The `p` family.
    pub p_values: Vec<f64>,
    /// The targets.
    pub targets: Vec<Target>,
    /// The varied parameter's value of each row, in its unit.
    pub parameter_value: Vec<f64>,
    /// Axial load ratio of each row.
    pub p: Vec<f64>,
    /// Target of each row.
    pub target: Vec<Target>,
    /// `r = k_b/k_g` of each row.
    pub r: Vec<f64>,
    /// `k̄ = EA/(k_a l)` of each row (`null`: no axial springs).
    pub k_bar: Vec<Option<f64>>,
    /// `V̄s` of each row.
    pub v_bar: Vec<f64>,
    /// `Ẏ0` of each row.
    pub y_dot0: Vec<f64>,
    /// The worst impact position of each row, located to the search tolerance.
    pub xi0: Vec<f64>,
    /// The target's worst value, dimensionless (each row in its own scales: compare SI values
    /// across parameter values).
    pub value: Vec<f64>,
    /// The same in SI: N for forces, N·m for the moment, m/s for the rebound velocity, m for
    /// the displacement.
    pub value_si: Vec<f64>,
    /// Whether each refinement reached the tolerance within its iteration cap.
    pub converged: Vec<bool>,
    /// The event at each row's worst position, dimensionless.
    pub summary: SummaryTable,
    /// The same in SI.
    pub summary_si: SummaryTableSi,
    /// Each worst value over the worst value of the same target at `p = 0` and the same
    /// parameter value (when asked for).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub amplification: Option<Vec<f64>>,
    /// The comparison guide's worst cases (when asked for), in each row's base-guide scales.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub comparison: Option<WorstCaseComparison>,
    /// Events computed.
    pub events: usize,
    /// Notes on valid but questionable inputs (each once).
    pub warnings: Vec<String>,
}

impl ParametricStudy {
    /// Stable id of this study (engine version, kind and canonical plan).
    pub fn id(&self) -> String {
        super::study_id("parametric", self)
    }

    /// Events the study needs, at most and expected.
    pub fn cost(&self) -> StudyCost {
        let one = self.search.cost(self.targets.len());
        let (main, other) = self.searches_per_value();
        let searches = (main + other) * self.parameter_values.len();
        StudyCost { max_events: one.max_events * searches, expected_events: one.expected_events * searches }
    }

    /// Searches per parameter value: of the main guide (the computed `p` values) and of the
    /// comparison guide (the family, when there is one).
    fn searches_per_value(&self) -> (usize, usize) {
        let main = with_reference(&self.p_values, self.amplification).len();
        (main, self.p_values.len() * usize::from(self.comparison.is_some()))
    }

    /// Runs every search (parameter values and `p` in parallel) and assembles the table.
    pub fn run(&self) -> Result<ParametricResult, StudyError> {
        self.run_with(&Progress::new())
    }

    /// [`ParametricStudy::run`], counting events in `progress` and stopping when it is
    /// cancelled.
    pub fn run_with(&self, progress: &Progress) -> Result<ParametricResult, StudyError> {
        self.run_using(Events::new(progress))
    }

    /// [`ParametricStudy::run`] with its events from `events` (counted, cancellable, cached).
    pub fn run_using(&self, events: Events<'_>) -> Result<ParametricResult, StudyError> {
        self.run_all(&events)
    }

    /// The result from each parameter value's searches: `main[value][computed p]` of the main
    /// guide, `other[value][p]` of the comparison guide when there is one.
    fn tables(&self, main: &[&[Search]], other: Option<&[&[Search]]>) -> ParametricResult {
        let computed = with_reference(&self.p_values, self.amplification);
        let per_value_rows = self.p_values.len() * self.targets.len();
        let mut events = 0;
        // Rows: (value index, p, worst impact).
        let collect_rows = |families: &[&[Search]], events: &mut usize| -> Vec<(usize, f64, WorstImpact)> {
            let mut all = Vec::new();
            for (i, family) in families.iter().enumerate() {
                *events += family.iter().map(|s| s.events).sum::<usize>();
                all.extend(
                    rows(&family[..self.p_values.len()], &self.p_values).into_iter().map(|(p, w)| (i, p, w)),
                );
            }
            all
        };
        let main_rows = collect_rows(main, &mut events);
        let row_scales: Vec<Scales> = main_rows
            .iter()
            .map(|(i, _, _)| self.bases[*i].scales.expect("a parametric base is physical"))
            .collect();
        let si = |rows: &[(usize, f64, WorstImpact)]| -> Vec<f64> {
            rows.iter().zip(&row_scales).map(|((_, _, w), s)| w.value * w.target.si_factor(s)).collect()
        };
        let summary = SummaryTable::of(main_rows.iter().map(|(_, _, w)| &w.summary));
        let comparison = match (&self.comparison, other) {
            (Some(model), Some(families)) => {
                let other_rows = collect_rows(families, &mut events);
                let other_summary = SummaryTable::of(other_rows.iter().map(|(_, _, w)| &w.summary));
                Some(WorstCaseComparison {
                    model: *model,
                    xi0: other_rows.iter().map(|(_, _, w)| w.xi0).collect(),
                    value: other_rows.iter().map(|(_, _, w)| w.value).collect(),
                    value_si: Some(si(&other_rows)),
                    converged: other_rows.iter().map(|(_, _, w)| w.converged).collect(),
                    summary_si: Some(other_summary.to_si_rows(&row_scales)),
                    summary: other_summary,
                    ratio: main_rows
                        .iter()
                        .zip(&other_rows)
                        .map(|((_, _, a), (_, _, b))| a.value / b.value)
                        .collect(),
                })
            }
            _ => None,
        };
        let parameters =
            |f: fn(&NormalisedBase) -> f64| main_rows.iter().map(|(i, _, _)| f(&self.bases[*i])).collect();
        let mut warnings: Vec<String> = Vec::new();
        for w in self.bases.iter().flat_map(|b| &b.warnings) {
            if !warnings.contains(w) {
                warnings.push(w.clone());
            }
        }
        ParametricResult {
            id: self.id(),
            engine_version: ENGINE_VERSION.to_string(),
            parameter: self.parameter,
            parameter_values: self.parameter_values.clone(),
            settings: self.bases[0].settings,
            search: self.search,
            p_values: self.p_values.clone(),
            targets: self.targets.clone(),
            parameter_value: main_rows.iter().map(|(i, _, _)| self.parameter_values[*i]).collect(),
            p: main_rows.iter().map(|(_, p, _)| *p).collect(),
            target: main_rows.iter().map(|(_, _, w)| w.target).collect(),
            r: parameters(|b| b.parameters.r),
            k_bar: main_rows.iter().map(|(i, _, _)| self.bases[*i].parameters.k_bar).collect(),
            v_bar: parameters(|b| b.parameters.v_bar),
            y_dot0: parameters(|b| b.parameters.y_dot0),
            xi0: main_rows.iter().map(|(_, _, w)| w.xi0).collect(),
            value: main_rows.iter().map(|(_, _, w)| w.value).collect(),
            value_si: si(&main_rows),
            converged: main_rows.iter().map(|(_, _, w)| w.converged).collect(),
            summary_si: summary.to_si_rows(&row_scales),
            summary,
            amplification: self.amplification.then(|| {
                main.iter().flat_map(|family| amplification_of(family, &computed, per_value_rows)).collect()
            }),
            comparison,
            events,
            warnings,
        }
    }
}

/// A parametric study's units are its searches: for each parameter value, one per computed `p`
/// of the main guide; then for each value, one per `p` of the family for the comparison guide.
impl Units for ParametricStudy {
    type Output = ParametricResult;
    type Unit = UnitOutput;

    fn unit_costs(&self) -> Vec<usize> {
        let (main, other) = self.searches_per_value();
        let one = self.search.cost(self.targets.len()).expected_events;
        vec![one; (main + other) * self.parameter_values.len()]
    }

    fn run_unit(&self, unit: usize, events: &Events<'_>) -> Result<UnitOutput, StudyError> {
        let computed = with_reference(&self.p_values, self.amplification);
        let n_main = computed.len() * self.parameter_values.len();
        let (value, p, comparison) = if unit < n_main {
            (unit / computed.len(), computed[unit % computed.len()], None)
        } else {
            let u = unit - n_main;
            let n = self.p_values.len();
            (u / n, self.p_values[u % n], self.comparison.as_ref())
        };
        find_worst(&self.bases[value], p, comparison, &self.targets, &self.search, events)
            .map(UnitOutput::Search)
            .map_err(|e| e.at_parameter_value(self.parameter_values[value]))
    }

    fn assemble(&self, outputs: Vec<UnitOutput>) -> Result<ParametricResult, Mismatch> {
        let (main_per_value, other_per_value) = self.searches_per_value();
        let searches = searches_of(outputs, self.unit_costs().len())?;
        let (main, other) = searches.split_at(main_per_value * self.parameter_values.len());
        let main: Vec<&[Search]> = main.chunks(main_per_value).collect();
        let other: Vec<&[Search]> = other.chunks(other_per_value.max(1)).collect();
        Ok(self.tables(&main, self.comparison.is_some().then_some(&other[..])))
    }
}

impl ParametricResult {
    /// The result as CSV: the varied parameter (headed by its name), `p`, `target`, `r`,
    /// `k_bar`, `v_bar`, `y_dot0`, then the worst-case columns as in a worst-case result.
    pub fn csv(&self) -> String {
        let mut csv = Csv::default();
        csv.numbers(self.parameter.name(), &self.parameter_value).numbers("p", &self.p);
        csv.text("target", self.target.iter().map(|t| t.name().to_string()));
        csv.numbers("r", &self.r).optional_numbers("k_bar", &self.k_bar);
        csv.numbers("v_bar", &self.v_bar).numbers("y_dot0", &self.y_dot0);
        worst_case_csv(
            &mut csv,
            WorstColumns {
                xi0: &self.xi0,
                value: &self.value,
                value_si: Some(&self.value_si),
                converged: &self.converged,
                summary: &self.summary,
                summary_si: Some(&self.summary_si),
                amplification: self.amplification.as_deref(),
                comparison: self.comparison.as_ref(),
            },
        );
        csv.finish()
    }
}
