//! Impact-position sweeps (model.md §8, thesis figs 4.1–4.11): the summary of every event over
//! a grid of impact positions `ξ0`, for each `p` of a family.

use serde::{Deserialize, Serialize};
use serde_json::json;
use utoipa::ToSchema;

use super::amplification::{index_of_zero, ComparisonInput, ComparisonModel};
use super::base::{json_number, NormalisedBase, SharedInputs, StudyBase};
use super::csv::Csv;
use super::table::{RatioTable, SummaryTable, SummaryTableSi};
use super::units::{events_of, Mismatch, UnitOutput, Units};
use super::{
    checked, count_in_range, flag, Events, Progress, StudyCost, StudyError, StudyLimits, StudyParameters,
};
use crate::case::{InvalidCase, NormalisedSettings, Problems, Scales, ENGINE_VERSION};
use crate::engine::Summary;

/// The grid of impact positions: exactly one of `values`, or `start`/`stop`/`step`. Absent:
/// the thesis' grid 0, 0.05, …, 0.95.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"start": 0.0, "stop": 0.95, "step": 0.05}))]
pub struct Xi0GridInput {
    /// Explicit impact positions, each in [0, 1), in the order wanted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<f64>>,
    /// First position of an evenly spaced grid, in [0, 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<f64>,
    /// Last position of the grid (included when it lies on the grid, to 1e-9 of a step);
    /// start ≤ stop < 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop: Option<f64>,
    /// Spacing of the grid, > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<f64>,
}

/// A request for an impact-position sweep.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"base": {"physical": {"effective_mass_kg": 6950.0, "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3, "midspan_stiffness_n_per_m": 427000.0, "bunton_stiffness_n_per_m": 2.633e7, "axial_spring_stiffness_n_per_m": 4.9145e7, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0}}, "p_values": [0.0, 0.3, 0.6, 0.9], "xi0": {"start": 0.0, "stop": 0.95, "step": 0.05}, "amplification": true, "compare_with": {"continuity_factor": 1.9}}))]
pub struct ImpactSweepRequest {
    /// The case swept (its impact position is set by the grid).
    pub base: StudyBase,
    /// Axial load ratios `P/P_cr` (each −100 ≤ p < 1). Absent: the base's own axial load if
    /// it gives one, else 0, 0.3, 0.6, 0.9.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(min_items = 1)]
    pub p_values: Option<Vec<f64>>,
    /// The impact positions (default 0 to 0.95 by 0.05).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub xi0: Option<Xi0GridInput>,
    /// Also report every result at `p` over the result at `p = 0` and the same `ξ0` (default
    /// false). `p = 0` is computed in addition when the family lacks it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub amplification: Option<bool>,
    /// Also compute every event with the linear guide with a continuity factor (default
    /// absent: no comparison).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compare_with: Option<ComparisonInput>,
}

/// The default grid: 0, 0.05, …, 0.95 (thesis figs 4.1–4.11).
pub fn default_xi0_grid() -> Vec<f64> {
    (0..20).map(|i| i as f64 * 0.05).map(round_grid).collect()
}

/// Grid positions are rounded to 1e-12 so that `0.15` is `0.15`, not `0.15000000000000002`
/// (the events differ by far less than their accuracy; the documents read as intended).
fn round_grid(x: f64) -> f64 {
    (x * 1e12).round() / 1e12
}

/// Checks and expands a grid (pointers under `/xi0`).
pub(crate) fn resolve_xi0_grid(
    grid: Option<&Xi0GridInput>,
    max_points: usize,
    problems: &mut Problems,
) -> Option<Vec<f64>> {
    let Some(grid) = grid else { return Some(default_xi0_grid()) };
    let in_span = |x: f64| (0.0..1.0).contains(&x);
    let range_given = grid.start.is_some() || grid.stop.is_some() || grid.step.is_some();
    match (&grid.values, range_given) {
        (Some(values), false) => {
            if !count_in_range("/xi0/values", values.len(), max_points, "impact positions", problems) {
                return None;
            }
            let mut ok = true;
            for (i, &x) in values.iter().enumerate() {
                if !(x.is_finite() && in_span(x)) {
                    problems.push(format!("/xi0/values/{i}"), json_number(x), "0 ≤ xi0 < 1", "out of range");
                    ok = false;
                }
            }
            ok.then(|| values.iter().map(|&x| crate::numbers::fold_negative_zero(x)).collect())
        }
        (None, true) => {
            let start = problems.number("/xi0/start", grid.start, in_span, "0 ≤ start < 1");
            let stop = problems.number("/xi0/stop", grid.stop, in_span, "start ≤ stop < 1");
            let step = problems.number("/xi0/step", grid.step, |s| s > 0.0, "> 0");
            let (start, stop, step) = (start?, stop?, step?);
            if stop < start {
                problems.push("/xi0/stop", json!(stop), format!("start = {start} ≤ stop < 1"), "below start");
                return None;
            }
            let intervals = ((stop - start) / step + 1e-9).floor();
            if intervals + 1.0 > max_points as f64 {
                problems.push(
                    "/xi0/step",
                    json!(step),
                    format!("a step giving at most {max_points} impact positions"),
                    "too many impact positions",
                );
                return None;
            }
            Some(
                (0..=intervals as usize)
                    .map(|i| round_grid(start + i as f64 * step))
                    .filter(|&x| x < 1.0)
                    .collect(),
            )
        }
        (Some(_), true) => {
            problems.push(
                "/xi0/values",
                json!(null),
                "either values or start/stop/step",
                "both a list and a range given",
            );
            None
        }
        (None, false) => {
            problems.push("/xi0", json!({}), "values, or start/stop/step", "empty grid");
            None
        }
    }
}

/// A checked sweep, ready to run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ImpactSweep {
    /// The base, normalised.
    pub base: NormalisedBase,
    /// The `p` family, in the requested order.
    pub p_values: Vec<f64>,
    /// The impact positions, in the requested order.
    pub xi0_values: Vec<f64>,
    /// Whether to report amplification factors.
    pub amplification: bool,
    /// The comparison guide, if any.
    pub comparison: Option<ComparisonModel>,
}

impl ImpactSweepRequest {
    /// Checks the request against `limits`; every problem is reported together.
    pub fn normalise(&self, limits: &StudyLimits) -> Result<ImpactSweep, InvalidCase> {
        let mut problems = Problems::default();
        let shared = SharedInputs::resolve(
            &self.base,
            self.p_values.as_deref(),
            self.compare_with.as_ref(),
            limits,
            &mut problems,
        );
        let xi0_values = resolve_xi0_grid(self.xi0.as_ref(), limits.max_grid_points, &mut problems);
        let sweep = match (shared, xi0_values) {
            (Some(shared), Some(xi0_values)) => Some(ImpactSweep {
                base: shared.base,
                p_values: shared.p_values,
                xi0_values,
                amplification: flag(self.amplification),
                comparison: shared.comparison,
            }),
            _ => None,
        };
        checked(sweep, ImpactSweep::cost, limits, problems)
    }
}

/// The comparison guide's results of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SweepComparison {
    /// The comparison guide.
    pub model: ComparisonModel,
    /// Its summaries, row by row, in the base guide's dimensionless scales.
    pub summary: SummaryTable,
    /// The same in SI (physical bases only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub summary_si: Option<SummaryTableSi>,
    /// The study's guide over the comparison guide, row by row (> 1: the study's guide
    /// predicts the larger response).
    pub ratio: RatioTable,
}

/// The result of an impact-position sweep: one row per `(p, ξ0)`, `p` major (all impact
/// positions of the first `p`, then of the second, …).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ImpactSweepResult {
    /// Stable hash of the normalised study and engine version: the same study always gets
    /// the same id.
    pub id: String,
    /// Engine version that computed it.
    pub engine_version: String,
    /// The parameters common to every row.
    pub parameters: StudyParameters,
    /// The numerical settings, every default filled in.
    pub settings: NormalisedSettings,
    /// SI scales (physical bases only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scales: Option<Scales>,
    /// The `p` family.
    pub p_values: Vec<f64>,
    /// The impact positions.
    pub xi0_values: Vec<f64>,
    /// Axial load ratio of each row.
    pub p: Vec<f64>,
    /// Impact position of each row.
    pub xi0: Vec<f64>,
    /// The summary of each row's event, dimensionless.
    pub summary: SummaryTable,
    /// The same in SI (physical bases only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub summary_si: Option<SummaryTableSi>,
    /// Each row over the row with `p = 0` and the same `ξ0` (when asked for).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub amplification: Option<RatioTable>,
    /// The comparison guide (when asked for).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub comparison: Option<SweepComparison>,
    /// Events computed.
    pub events: usize,
    /// Notes on valid but questionable inputs.
    pub warnings: Vec<String>,
}

impl ImpactSweep {
    /// Stable id of this study (engine version, kind and canonical plan).
    pub fn id(&self) -> String {
        super::study_id("impact-sweep", self)
    }

    /// The `p` values computed: the family, plus `p = 0` for amplification when missing.
    fn computed_p_values(&self) -> Vec<f64> {
        let mut p = self.p_values.clone();
        if self.amplification && index_of_zero(&p).is_none() {
            p.push(0.0);
        }
        p
    }

    /// Exactly the events the sweep runs.
    pub fn cost(&self) -> StudyCost {
        let guides = 1 + usize::from(self.comparison.is_some());
        StudyCost::exact(self.computed_p_values().len() * self.xi0_values.len() * guides)
    }

    /// Runs every event (in parallel) and assembles the tables.
    pub fn run(&self) -> Result<ImpactSweepResult, StudyError> {
        self.run_with(&Progress::new())
    }

    /// [`ImpactSweep::run`], counting events in `progress` and stopping when it is cancelled.
    pub fn run_with(&self, progress: &Progress) -> Result<ImpactSweepResult, StudyError> {
        self.run_using(Events::new(progress))
    }

    /// [`ImpactSweep::run`] with its events from `events` (counted, cancellable, cached).
    pub fn run_using(&self, events: Events<'_>) -> Result<ImpactSweepResult, StudyError> {
        self.run_all(&events)
    }

    /// The `(p, ξ0)` of point `i` of the grid (computed `p` major).
    fn point(&self, i: usize) -> (f64, f64) {
        let n_xi = self.xi0_values.len();
        // The computed `p` values are the family, then `p = 0` when amplification needs it.
        let p = self.p_values.get(i / n_xi).copied().unwrap_or(0.0);
        (p, self.xi0_values[i % n_xi])
    }

    fn points(&self) -> usize {
        self.computed_p_values().len() * self.xi0_values.len()
    }

    /// The tables of the sweep from the summaries of its main and comparison events.
    fn tables(&self, main: &[Summary], compared: Option<&[Summary]>) -> ImpactSweepResult {
        let computed = self.computed_p_values();
        let points: Vec<(f64, f64)> = (0..self.points()).map(|i| self.point(i)).collect();
        let rows = self.p_values.len() * self.xi0_values.len();
        let n_xi = self.xi0_values.len();
        let zero = index_of_zero(&computed);
        let table = |summaries: &[Summary]| SummaryTable::of(&summaries[..rows]);
        let reference = |summaries: &[Summary]| {
            let z = zero.expect("p = 0 is computed for amplification");
            let at_zero = &summaries[z * n_xi..(z + 1) * n_xi];
            SummaryTable::of((0..rows).map(|i| &at_zero[i % n_xi]))
        };
        let summary = table(main);
        let scales = self.base.scales;
        let comparison = match (&self.comparison, compared) {
            (Some(model), Some(summaries)) => {
                let other = table(summaries);
                Some(SweepComparison {
                    model: *model,
                    summary_si: scales.as_ref().map(|s| other.to_si(s)),
                    ratio: RatioTable::of(&summary, &other),
                    summary: other,
                })
            }
            _ => None,
        };
        ImpactSweepResult {
            id: self.id(),
            engine_version: ENGINE_VERSION.to_string(),
            parameters: StudyParameters::of(&self.base.parameters),
            settings: self.base.settings,
            scales,
            p_values: self.p_values.clone(),
            xi0_values: self.xi0_values.clone(),
            p: points[..rows].iter().map(|&(p, _)| p).collect(),
            xi0: points[..rows].iter().map(|&(_, x)| x).collect(),
            summary_si: scales.as_ref().map(|s| summary.to_si(s)),
            amplification: self.amplification.then(|| RatioTable::of(&summary, &reference(main))),
            summary,
            comparison,
            events: points.len() * (1 + usize::from(self.comparison.is_some())),
            warnings: self.base.warnings.clone(),
        }
    }
}

/// A sweep's units are its events: the main guide's grid, then the comparison guide's.
impl Units for ImpactSweep {
    type Output = ImpactSweepResult;
    type Unit = UnitOutput;

    fn unit_costs(&self) -> Vec<usize> {
        vec![1; self.cost().max_events]
    }

    fn run_unit(&self, unit: usize, events: &Events<'_>) -> Result<UnitOutput, StudyError> {
        let n = self.points();
        let point = self.point(unit % n);
        let comparison = if unit < n { None } else { self.comparison.as_ref() };
        events
            .event(&self.base, point, comparison)
            .map(UnitOutput::Event)
            .map_err(|failure| StudyError::of_event(failure, point, comparison.is_some(), events.progress()))
    }

    fn assemble(&self, outputs: Vec<UnitOutput>) -> Result<ImpactSweepResult, Mismatch> {
        let summaries = events_of(outputs, self.cost().max_events)?;
        let (main, compared) = summaries.split_at(self.points());
        Ok(self.tables(main, self.comparison.is_some().then_some(compared)))
    }
}

impl ImpactSweepResult {
    /// The result as CSV: `p`, `xi0`, the summary (and SI) columns, then `amplification_*`
    /// and `comparison_*` / `comparison_ratio_*` columns when present.
    pub fn csv(&self) -> String {
        let mut csv = Csv::default();
        csv.numbers("p", &self.p).numbers("xi0", &self.xi0);
        csv.summary("", &self.summary).summary_si("", self.summary_si.as_ref());
        csv.ratios("amplification_", self.amplification.as_ref());
        if let Some(c) = &self.comparison {
            csv.summary("comparison_", &c.summary).summary_si("comparison_", c.summary_si.as_ref());
            csv.ratios("comparison_ratio_", Some(&c.ratio));
        }
        csv.finish()
    }
}
