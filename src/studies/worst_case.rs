//! Worst impact position (model.md §8): the `ξ0` that maximises a chosen result.
//!
//! **The response is periodic in `ξ0`.** An impact at `ξ0 → 1⁻` is an impact just below the
//! next bunton, i.e. at `ξ0 = 0` of an identical span (the guide and bunton relations use the
//! fractional part of `ξ` and are continuous across a bunton). Every maximised result
//! (forces, moment, displacement, rebound velocity) is therefore a function on the circle
//! `[0, 1)` (tested to 1e-6 across the seam), and a bracket may straddle `ξ0 = 0`: positions
//! are evaluated modulo 1. Only the rebound *position* jumps by one span across the seam.
//! (A result may also jump where a near-grazing separation switches how the contact ends;
//! the search below does not rely on continuity.)
//!
//! **Search.** The response can be non-smooth (the larger of two bunton forces, a maximum that
//! moves from one contact phase to another) and multi-modal. So: (1) a coarse scan of
//! `scan_points` evenly spaced positions, shared by all targets; (2) for each target, the
//! `refine` best *local* maxima of the scan (points not below either neighbour) are each
//! refined by Brent's method (golden section with parabolic steps, which needs no
//! derivatives and tolerates kinks) on the bracket between their two neighbours, until the
//! maximiser is located to `tolerance` in `ξ0`; (3) the best refined point wins. Brent keeps
//! the best point seen, so the result is never worse than the best scan point.
//!
//! The stated tolerance is exact for a response that is unimodal within the bracket; a peak
//! narrower than the scan spacing and not next to a scan point that rises towards it can be
//! missed — the tests check the search against a dense brute-force scan on the datum shaft.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::json;
use utoipa::ToSchema;

use super::amplification::{index_of_zero, ComparisonInput, ComparisonModel};
use super::base::{resolve_targets, NormalisedBase, SharedInputs, StudyBase, Target};
use super::csv::Csv;
use super::table::{SummaryTable, SummaryTableSi};
use super::units::{searches_of, Mismatch, UnitOutput, Units};
use super::{checked, flag, Events, Progress, StudyCost, StudyError, StudyLimits, StudyParameters};
use crate::case::{InvalidCase, NormalisedSettings, Problems, Scales, ENGINE_VERSION};
use crate::engine::Summary;

/// Default number of coarse-scan points (spacing 0.025, half the thesis' grid).
pub const DEFAULT_SCAN_POINTS: usize = 40;
/// Default number of local maxima refined per target.
pub const DEFAULT_REFINE: usize = 3;
/// Default tolerance on the maximising `ξ0`.
pub const DEFAULT_TOLERANCE: f64 = 1e-4;

/// How the worst impact position is searched. Every field has a default.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"scan_points": 40, "refine": 3, "tolerance": 1e-4}))]
pub struct SearchInput {
    /// Evenly spaced impact positions of the coarse scan over [0, 1) (default 40;
    /// 4 ≤ scan_points ≤ the service's limit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 40, minimum = 4)]
    pub scan_points: Option<u64>,
    /// Best local maxima of the scan refined per target (default 3; 1 ≤ refine ≤ 10).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 3, minimum = 1, maximum = 10)]
    pub refine: Option<u64>,
    /// Tolerance on the maximising impact position, in spans (default 1e-4;
    /// 1e-9 ≤ tolerance ≤ 0.01).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 1e-4, minimum = 1e-9, maximum = 0.01)]
    pub tolerance: Option<f64>,
}

/// The search, every default filled in.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SearchSettings {
    /// Coarse-scan points over [0, 1).
    pub scan_points: usize,
    /// Local maxima refined per target.
    pub refine: usize,
    /// Tolerance on the maximising `ξ0`, spans.
    pub tolerance: f64,
}

impl Default for SearchSettings {
    fn default() -> Self {
        SearchSettings {
            scan_points: DEFAULT_SCAN_POINTS,
            refine: DEFAULT_REFINE,
            tolerance: DEFAULT_TOLERANCE,
        }
    }
}

/// 1 − golden ratio conjugate: the golden-section step of Brent's method.
const GOLDEN: f64 = 0.381_966_011_250_105_1;

impl SearchSettings {
    /// Checks a search request (pointers under `/search`).
    pub(crate) fn resolve(
        input: Option<&SearchInput>,
        max_scan_points: usize,
        problems: &mut Problems,
    ) -> Option<Self> {
        let input = input.cloned().unwrap_or_default();
        let mut ok = true;
        let scan_points = input.scan_points.map_or(DEFAULT_SCAN_POINTS as u64, |n| n);
        if !(4..=max_scan_points as u64).contains(&scan_points) {
            problems.push(
                "/search/scan_points",
                json!(scan_points),
                format!("4 ≤ scan_points ≤ {max_scan_points}"),
                "out of range",
            );
            ok = false;
        }
        let refine = input.refine.map_or(DEFAULT_REFINE as u64, |n| n);
        if !(1..=10).contains(&refine) {
            problems.push("/search/refine", json!(refine), "1 ≤ refine ≤ 10", "out of range");
            ok = false;
        }
        let tolerance = problems.optional(
            "/search/tolerance",
            input.tolerance,
            |t| (1e-9..=0.01).contains(&t),
            "1e-9 ≤ tolerance ≤ 0.01",
        );
        let tolerance = tolerance?.unwrap_or(DEFAULT_TOLERANCE);
        ok.then_some(SearchSettings { scan_points: scan_points as usize, refine: refine as usize, tolerance })
    }

    /// Golden-section iterations that shrink the initial bracket (two scan spacings) until
    /// the maximiser is within `tolerance` of the best point.
    pub fn golden_iterations(&self) -> usize {
        let bracket = 2.0 / self.scan_points as f64;
        let shrink = bracket / (2.0 * self.tolerance);
        if shrink <= 1.0 {
            1
        } else {
            (shrink.ln() / (1.0 / (1.0 - GOLDEN)).ln()).ceil() as usize + 1
        }
    }

    /// Iteration cap of one refinement: twice the golden-section count plus ten. Brent's
    /// method needs at most about the golden count on the responses seen; the cap only bounds
    /// the work if it ever does not converge (the result then says so).
    pub fn max_iterations(&self) -> usize {
        2 * self.golden_iterations() + 10
    }

    /// The events of one search for `targets` targets.
    pub fn cost(&self, targets: usize) -> StudyCost {
        let refinements = targets * self.refine;
        StudyCost {
            max_events: self.scan_points + refinements * self.max_iterations(),
            expected_events: self.scan_points + refinements * self.golden_iterations(),
        }
    }
}

/// The worst impact position of one target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WorstImpact {
    /// The target maximised.
    pub target: Target,
    /// The maximising impact position, in [0, 1).
    pub xi0: f64,
    /// The target's (dimensionless) value there.
    pub value: f64,
    /// The event there.
    pub summary: Summary,
    /// Whether the refinement reached the tolerance within its iteration cap.
    pub converged: bool,
}

/// The worst impact positions of one base for several targets, and the events spent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Search {
    /// One per target, in the order asked.
    pub worst: Vec<WorstImpact>,
    /// Events computed (scan plus refinements).
    pub events: usize,
}

/// `x` modulo 1, in [0, 1).
fn on_circle(x: f64) -> f64 {
    let y = x - x.floor();
    if y >= 1.0 {
        0.0
    } else {
        y
    }
}

/// Maximises `f` by Brent's method on the bracket `[a, b]` around `x` (with `f(x)` known and
/// not below the ends), until the maximiser is within `tolerance` of the best point.
/// Returns `(best x, best value, its payload, converged, evaluations)`.
fn brent_maximise<T: Copy, E>(
    mut f: impl FnMut(f64) -> Result<(f64, T), E>,
    (mut a, mut b): (f64, f64),
    (x0, f0, t0): (f64, f64, T),
    tolerance: f64,
    max_iterations: usize,
) -> Result<(f64, f64, T, bool, usize), E> {
    // Minimise g = −f (the classic formulation); x is the best point, w the second best,
    // v the previous w; e the step before last, d the last step.
    let (mut x, mut w, mut v) = (x0, x0, x0);
    let (mut gx, mut gw, mut gv) = (-f0, -f0, -f0);
    let mut best = t0;
    let (mut d, mut e) = (0.0_f64, 0.0_f64);
    let tol1 = 0.5 * tolerance;
    let tol2 = 2.0 * tol1;
    for evaluations in 0..max_iterations {
        let middle = 0.5 * (a + b);
        // Stop when both ends are within `tolerance` of x.
        if (x - middle).abs() <= tol2 - 0.5 * (b - a) {
            return Ok((x, -gx, best, true, evaluations));
        }
        let mut golden = true;
        if e.abs() > tol1 {
            let r = (x - w) * (gx - gv);
            let mut q = (x - v) * (gx - gw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            let previous = e;
            e = d;
            // Accept the parabola's vertex only if it is inside the bracket and the step is
            // less than half the step before last (else the fit is not converging).
            if p.abs() < (0.5 * q * previous).abs() && p > q * (a - x) && p < q * (b - x) {
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = tol1.copysign(middle - x);
                }
                golden = false;
            }
        }
        if golden {
            e = if x >= middle { a - x } else { b - x };
            d = GOLDEN * e;
        }
        let u = if d.abs() >= tol1 { x + d } else { x + tol1.copysign(d) };
        let (fu, tu) = f(u)?;
        let gu = -fu;
        if gu <= gx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, gv, w, gw, x, gx) = (w, gw, x, gx, u, gu);
            best = tu;
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if gu <= gw || w == x {
                (v, gv, w, gw) = (w, gw, u, gu);
            } else if gu <= gv || v == x || v == w {
                (v, gv) = (u, gu);
            }
        }
    }
    Ok((x, -gx, best, false, max_iterations))
}

/// Finds the worst impact position of `base` at axial load ratio `p` for each target: coarse
/// scan in parallel, then the refinements in parallel. `comparison`: search the comparison
/// guide instead (its results in the base's scales). Events come from `events` (counted,
/// cancellable, looked up in its cache); a failed event is reported with its `p` and `ξ0`.
pub fn find_worst(
    base: &NormalisedBase,
    p: f64,
    comparison: Option<&ComparisonModel>,
    targets: &[Target],
    search: &SearchSettings,
    events: &Events<'_>,
) -> Result<Search, StudyError> {
    let simulate = |xi0: f64| -> Result<Summary, StudyError> {
        events.event(base, (p, xi0), comparison).map_err(|failure| {
            StudyError::of_event(failure, (p, xi0), comparison.is_some(), events.progress())
        })
    };
    let n = search.scan_points;
    let spacing = 1.0 / n as f64;
    let scan: Vec<Summary> =
        (0..n).into_par_iter().map(|i| simulate(i as f64 * spacing)).collect::<Result<_, _>>()?;
    // (target index, scan index) of the local maxima to refine.
    let mut jobs = Vec::new();
    for (t, target) in targets.iter().enumerate() {
        let values: Vec<f64> = scan.iter().map(|s| target.value(s)).collect();
        let mut maxima: Vec<usize> = (0..n)
            .filter(|&i| values[i] >= values[(i + n - 1) % n] && values[i] >= values[(i + 1) % n])
            .collect();
        // Best first; ties broken by position so the order is deterministic.
        maxima.sort_by(|&i, &j| values[j].total_cmp(&values[i]).then(i.cmp(&j)));
        maxima.truncate(search.refine);
        jobs.extend(maxima.into_iter().map(|i| (t, i)));
    }
    let refined: Vec<(usize, WorstImpact, usize)> = jobs
        .par_iter()
        .map(|&(t, i)| {
            let target = targets[t];
            let x = i as f64 * spacing;
            let evaluate = |u: f64| simulate(on_circle(u)).map(|s| (target.value(&s), s));
            let (best, value, summary, converged, evaluations) = brent_maximise(
                evaluate,
                (x - spacing, x + spacing),
                (x, target.value(&scan[i]), scan[i]),
                search.tolerance,
                search.max_iterations(),
            )?;
            Ok((t, WorstImpact { target, xi0: on_circle(best), value, summary, converged }, evaluations))
        })
        .collect::<Result<_, StudyError>>()?;
    let events = n + refined.iter().map(|(_, _, e)| e).sum::<usize>();
    let worst = (0..targets.len())
        .map(|t| {
            refined
                .iter()
                .filter(|(u, _, _)| *u == t)
                .map(|(_, w, _)| *w)
                .reduce(|best, w| if w.value > best.value { w } else { best })
                .expect("a circle of values has at least one local maximum")
        })
        .collect();
    Ok(Search { worst, events })
}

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
