//! The search for the worst impact position (model.md §8): the `ξ0` that maximises a chosen result.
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

use super::amplification::ComparisonModel;
use super::base::{NormalisedBase, Target};
use super::{Events, StudyCost, StudyError};
use crate::case::Problems;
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
