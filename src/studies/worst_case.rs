//! Worst-case studies: the worst impact position of a base for each axial load ratio of a
//! family, one search (`studies::search`) per computed `p`, and the amplification of the worst
//! bunton force against the reference guide.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::amplification::{index_of_zero, ComparisonInput, ComparisonModel};
use super::base::{resolve_targets, NormalisedBase, SharedInputs, StudyBase, Target};
use super::csv::Csv;
use super::search::{find_worst, Search, SearchInput, SearchSettings, WorstImpact};
use super::table::{SummaryTable, SummaryTableSi};
use super::units::{searches_of, Mismatch, UnitOutput, Units};
use super::{checked, flag, Events, Progress, StudyCost, StudyError, StudyLimits, StudyParameters};
use crate::case::{InvalidCase, NormalisedSettings, Problems, Scales, ENGINE_VERSION};

/// A request for the worst impact positions of a base, for each `p` of a family.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"base": {"physical": {"effective_mass_kg": 6950.0, "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3, "midspan_stiffness_n_per_m": 427000.0, "bunton_stiffness_n_per_m": 2.633e7, "axial_spring_stiffness_n_per_m": 4.9145e7, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0}}, "p_values": [0.0, 0.3, 0.6, 0.9], "targets": ["bunton_force", "rebound_velocity"], "amplification": true}))]
pub struct WorstCaseRequest {
    /// The case searched (its impact position is what the search finds).
    pub base: StudyBase,
    /// Axial load ratios (each −100 ≤ p < 1). Absent: the base's own axial load if it gives
    /// one, else 0, 0.3, 0.6, 0.9.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(min_items = 1)]
    pub p_values: Option<Vec<f64>>,
    /// Results to maximise, each searched separately (default bunton force and rebound
    /// velocity, the two the thesis searches).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(min_items = 1, max_items = 5)]
    pub targets: Option<Vec<Target>>,
    /// How to search (defaults: 40 scan points, 3 refinements, tolerance 1e-4).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub search: Option<SearchInput>,
    /// Also report each worst value over the worst value at `p = 0` (default false).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub amplification: Option<bool>,
    /// Also search the linear guide with a continuity factor (default absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compare_with: Option<ComparisonInput>,
}

/// A checked worst-case study, ready to run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorstCaseStudy {
    /// The base, normalised.
    pub base: NormalisedBase,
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

impl WorstCaseRequest {
    /// Checks the request against `limits`; every problem is reported together.
    pub fn normalise(&self, limits: &StudyLimits) -> Result<WorstCaseStudy, InvalidCase> {
        let mut problems = Problems::default();
        let shared = SharedInputs::resolve(
            &self.base,
            self.p_values.as_deref(),
            self.compare_with.as_ref(),
            limits,
            &mut problems,
        );
        let searched = resolve_search(self.targets.as_deref(), self.search.as_ref(), limits, &mut problems);
        let study = match (shared, searched) {
            (Some(shared), Some((targets, search))) => Some(WorstCaseStudy {
                base: shared.base,
                p_values: shared.p_values,
                targets,
                search,
                amplification: flag(self.amplification),
                comparison: shared.comparison,
            }),
            _ => None,
        };
        checked(study, WorstCaseStudy::cost, limits, problems)
    }
}

/// Checks what a search maximises and how (pointers `/targets/…`, `/search/…`), each on its
/// own; shared by worst-case and parametric studies.
pub(crate) fn resolve_search(
    targets: Option<&[Target]>,
    search: Option<&SearchInput>,
    limits: &StudyLimits,
    problems: &mut Problems,
) -> Option<(Vec<Target>, SearchSettings)> {
    let targets = resolve_targets(targets, problems);
    let search = SearchSettings::resolve(search, limits.max_scan_points, problems);
    Some((targets?, search?))
}

/// The `p` values a family needs computed: the family, plus `p = 0` for amplification.
pub(crate) fn with_reference(p_values: &[f64], amplification: bool) -> Vec<f64> {
    let mut p = p_values.to_vec();
    if amplification && index_of_zero(&p).is_none() {
        p.push(0.0);
    }
    p
}

/// The comparison guide's worst cases.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct WorstCaseComparison {
    /// The comparison guide.
    pub model: ComparisonModel,
    /// Its own worst impact position of each row.
    pub xi0: Vec<f64>,
    /// Its worst value of each row, in the base guide's dimensionless scales.
    pub value: Vec<f64>,
    /// The same in SI (physical bases only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value_si: Option<Vec<f64>>,
    /// Whether each refinement reached the tolerance.
    pub converged: Vec<bool>,
    /// Its event at its worst position, row by row (base guide's scales).
    pub summary: SummaryTable,
    /// The same in SI (physical bases only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub summary_si: Option<SummaryTableSi>,
    /// The study's worst value over the comparison guide's (> 1: the study's guide predicts
    /// the larger design value).
    pub ratio: Vec<f64>,
}

/// Worst cases: one row per `(p, target)`, `p` major.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct WorstCaseResult {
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
    /// The search used.
    pub search: SearchSettings,
    /// The `p` family.
    pub p_values: Vec<f64>,
    /// The targets.
    pub targets: Vec<Target>,
    /// Axial load ratio of each row.
    pub p: Vec<f64>,
    /// Target of each row.
    pub target: Vec<Target>,
    /// The worst impact position, in [0, 1), located to the search tolerance.
    pub xi0: Vec<f64>,
    /// The target's worst value, dimensionless.
    pub value: Vec<f64>,
    /// The same in SI: N for forces, N·m for the moment, m/s for the rebound velocity, m for
    /// the displacement (physical bases only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value_si: Option<Vec<f64>>,
    /// Whether each refinement reached the tolerance within its iteration cap.
    pub converged: Vec<bool>,
    /// The event at the worst position of each row, dimensionless.
    pub summary: SummaryTable,
    /// The same in SI (physical bases only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub summary_si: Option<SummaryTableSi>,
    /// Each worst value over the worst value of the same target at `p = 0` (when asked for).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub amplification: Option<Vec<f64>>,
    /// The comparison guide's worst cases (when asked for).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub comparison: Option<WorstCaseComparison>,
    /// Events computed.
    pub events: usize,
    /// Notes on valid but questionable inputs.
    pub warnings: Vec<String>,
}

/// The rows of a family's searches, `p` major: the worst impacts and their `p`.
pub(crate) fn rows(searches: &[Search], p_values: &[f64]) -> Vec<(f64, WorstImpact)> {
    p_values.iter().zip(searches).flat_map(|(&p, s)| s.worst.iter().map(move |w| (p, *w))).collect()
}

/// Each row's value over the value of the same target at `p = 0` (`computed` includes 0).
pub(crate) fn amplification_of(searches: &[Search], computed: &[f64], rows: usize) -> Vec<f64> {
    let zero = &searches[index_of_zero(computed).expect("p = 0 computed for amplification")];
    // The family comes first in `computed`, so its rows are the first `rows` ratios.
    searches
        .iter()
        .flat_map(|s| s.worst.iter().zip(&zero.worst).map(|(w, w0)| w.value / w0.value))
        .take(rows)
        .collect()
}

impl WorstCaseStudy {
    /// Stable id of this study (engine version, kind and canonical plan).
    pub fn id(&self) -> String {
        super::study_id("worst-case", self)
    }

    /// Events the study needs, at most and expected.
    pub fn cost(&self) -> StudyCost {
        let one = self.search.cost(self.targets.len());
        let searches = with_reference(&self.p_values, self.amplification).len()
            * (1 + usize::from(self.comparison.is_some()));
        StudyCost { max_events: one.max_events * searches, expected_events: one.expected_events * searches }
    }

    /// Runs every search (in parallel) and assembles the table.
    pub fn run(&self) -> Result<WorstCaseResult, StudyError> {
        self.run_with(&Progress::new())
    }

    /// [`WorstCaseStudy::run`], counting events in `progress` and stopping when it is
    /// cancelled.
    pub fn run_with(&self, progress: &Progress) -> Result<WorstCaseResult, StudyError> {
        self.run_using(Events::new(progress))
    }

    /// [`WorstCaseStudy::run`] with its events from `events` (counted, cancellable, cached).
    pub fn run_using(&self, events: Events<'_>) -> Result<WorstCaseResult, StudyError> {
        self.run_all(&events)
    }

    /// The result from the searches of the main guide (the computed `p` values) and of the
    /// comparison guide (the family), when there is one.
    fn tables(&self, main: &[Search], other: Option<&[Search]>) -> WorstCaseResult {
        let computed = with_reference(&self.p_values, self.amplification);
        let n_rows = self.p_values.len() * self.targets.len();
        let main_rows = rows(&main[..self.p_values.len()], &self.p_values);
        let scales = self.base.scales;
        let value_si = |rows: &[(f64, WorstImpact)]| {
            scales.map(|s| rows.iter().map(|(_, w)| w.value * w.target.si_factor(&s)).collect::<Vec<f64>>())
        };
        let summary = SummaryTable::of(main_rows.iter().map(|(_, w)| &w.summary));
        let mut events: usize = main.iter().map(|s| s.events).sum();
        let comparison = match (&self.comparison, other) {
            (Some(model), Some(other)) => {
                events += other.iter().map(|s| s.events).sum::<usize>();
                let other_rows = rows(other, &self.p_values);
                let other_summary = SummaryTable::of(other_rows.iter().map(|(_, w)| &w.summary));
                Some(WorstCaseComparison {
                    model: *model,
                    xi0: other_rows.iter().map(|(_, w)| w.xi0).collect(),
                    value: other_rows.iter().map(|(_, w)| w.value).collect(),
                    value_si: value_si(&other_rows),
                    converged: other_rows.iter().map(|(_, w)| w.converged).collect(),
                    summary_si: scales.as_ref().map(|s| other_summary.to_si(s)),
                    summary: other_summary,
                    ratio: main_rows
                        .iter()
                        .zip(&other_rows)
                        .map(|((_, a), (_, b))| a.value / b.value)
                        .collect(),
                })
            }
            _ => None,
        };
        WorstCaseResult {
            id: self.id(),
            engine_version: ENGINE_VERSION.to_string(),
            parameters: StudyParameters::of(&self.base.parameters),
            settings: self.base.settings,
            scales,
            search: self.search,
            p_values: self.p_values.clone(),
            targets: self.targets.clone(),
            p: main_rows.iter().map(|(p, _)| *p).collect(),
            target: main_rows.iter().map(|(_, w)| w.target).collect(),
            xi0: main_rows.iter().map(|(_, w)| w.xi0).collect(),
            value: main_rows.iter().map(|(_, w)| w.value).collect(),
            value_si: value_si(&main_rows),
            converged: main_rows.iter().map(|(_, w)| w.converged).collect(),
            summary_si: scales.as_ref().map(|s| summary.to_si(s)),
            summary,
            amplification: self.amplification.then(|| amplification_of(main, &computed, n_rows)),
            comparison,
            events,
            warnings: self.base.warnings.clone(),
        }
    }
}

/// A worst-case study's units are its searches: one per computed `p` of the main guide, then
/// one per `p` of the family for the comparison guide.
impl Units for WorstCaseStudy {
    type Output = WorstCaseResult;
    type Unit = UnitOutput;

    fn unit_costs(&self) -> Vec<usize> {
        let main = with_reference(&self.p_values, self.amplification).len();
        let other = self.p_values.len() * usize::from(self.comparison.is_some());
        vec![self.search.cost(self.targets.len()).expected_events; main + other]
    }

    fn run_unit(&self, unit: usize, events: &Events<'_>) -> Result<UnitOutput, StudyError> {
        let computed = with_reference(&self.p_values, self.amplification);
        let (p, comparison) = match computed.get(unit) {
            Some(&p) => (p, None),
            None => (self.p_values[unit - computed.len()], self.comparison.as_ref()),
        };
        find_worst(&self.base, p, comparison, &self.targets, &self.search, events).map(UnitOutput::Search)
    }

    fn assemble(&self, outputs: Vec<UnitOutput>) -> Result<WorstCaseResult, Mismatch> {
        let searches = searches_of(outputs, self.unit_costs().len())?;
        let (main, other) = searches.split_at(with_reference(&self.p_values, self.amplification).len());
        Ok(self.tables(main, self.comparison.is_some().then_some(other)))
    }
}

/// The per-row worst-case columns of a result, borrowed for its CSV.
pub(crate) struct WorstColumns<'a> {
    pub(crate) xi0: &'a [f64],
    pub(crate) value: &'a [f64],
    pub(crate) value_si: Option<&'a [f64]>,
    pub(crate) converged: &'a [bool],
    pub(crate) summary: &'a SummaryTable,
    pub(crate) summary_si: Option<&'a SummaryTableSi>,
    pub(crate) amplification: Option<&'a [f64]>,
    pub(crate) comparison: Option<&'a WorstCaseComparison>,
}

/// The worst-case columns shared by worst-case and parametric CSV: from `xi0` on.
pub(crate) fn worst_case_csv(csv: &mut Csv, columns: WorstColumns<'_>) {
    let WorstColumns { xi0, value, value_si, converged, summary, summary_si, amplification, comparison } =
        columns;
    csv.numbers("xi0", xi0).numbers("value", value);
    if let Some(si) = value_si {
        csv.numbers("value_si", si);
    }
    csv.text("converged", converged.iter().map(|c| c.to_string()));
    csv.summary("", summary).summary_si("", summary_si);
    if let Some(a) = amplification {
        csv.numbers("amplification", a);
    }
    if let Some(c) = comparison {
        csv.numbers("comparison_xi0", &c.xi0).numbers("comparison_value", &c.value);
        if let Some(si) = &c.value_si {
            csv.numbers("comparison_value_si", si);
        }
        csv.text("comparison_converged", c.converged.iter().map(|c| c.to_string()));
        csv.numbers("comparison_ratio", &c.ratio);
        csv.summary("comparison_", &c.summary).summary_si("comparison_", c.summary_si.as_ref());
    }
}

impl WorstCaseResult {
    /// The result as CSV: `p`, `target`, `xi0`, `value`, `value_si`, `converged`, the
    /// summary (and SI) columns at the worst position, then `amplification` and
    /// `comparison_*` columns when present.
    pub fn csv(&self) -> String {
        let mut csv = Csv::default();
        csv.numbers("p", &self.p).text("target", self.target.iter().map(|t| t.name().to_string()));
        worst_case_csv(
            &mut csv,
            WorstColumns {
                xi0: &self.xi0,
                value: &self.value,
                value_si: self.value_si.as_deref(),
                converged: &self.converged,
                summary: &self.summary,
                summary_si: self.summary_si.as_ref(),
                amplification: self.amplification.as_deref(),
                comparison: self.comparison.as_ref(),
            },
        );
        csv.finish()
    }
}
