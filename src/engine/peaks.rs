//! Maxima over the contact, located between steps.
//!
//! Sampling a peak at the step nodes errs by O(Δτ²) — the 1–2 % of the thesis. Instead each
//! local maximum among the nodes is refined on the interpolated trajectory over the two steps
//! around it, so the peak is as accurate as the trajectory itself: by Newton's method on the
//! quantity's rate `dQ/dτ` ([`rate_maximum`]) where the force law gives the slopes it needs,
//! by Brent's method on the values otherwise.

use super::compliance::GuideSeries;
use super::trajectory::{Rates, Sample, Trajectory};

/// A maximum and where it occurs.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Peak {
    /// The largest value over the contact.
    pub value: f64,
    /// Dimensionless time at which it occurs.
    pub tau: f64,
    /// Position (spans from the bunton below the impact) at which it occurs.
    pub xi: f64,
}

/// The quantities whose maxima the summary reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Total displacement `Y`.
    Displacement,
    /// Skip force `T̄`.
    SkipForce,
    /// The larger bunton force.
    BuntonForce,
    /// Bending moment at the load point.
    BendingMoment,
    /// Induced tension ratio `q`.
    Tension,
}

impl Quantity {
    /// The value of this quantity in a sample.
    pub fn of(self, sample: &Sample) -> f64 {
        match self {
            Quantity::Displacement => sample.displacement,
            Quantity::SkipForce => sample.skip_force,
            Quantity::BuntonForce => sample.bunton_force(),
            Quantity::BendingMoment => sample.bending_moment,
            Quantity::Tension => sample.tension,
        }
    }

    /// The rate `d/dτ` of this quantity at a sample (for the bunton force, of the larger of
    /// the two buntons' there).
    pub fn rate(self, sample: &Sample, rates: &Rates) -> f64 {
        match self {
            Quantity::Displacement => rates.displacement,
            Quantity::SkipForce => rates.skip_force,
            Quantity::BuntonForce if sample.bunton_force_below >= sample.bunton_force_above => {
                rates.bunton_force_below
            }
            Quantity::BuntonForce => rates.bunton_force_above,
            Quantity::BendingMoment => rates.bending_moment,
            Quantity::Tension => rates.tension,
        }
    }
}

/// How many of the largest local maxima among the nodes are refined: a quantity with two
/// humps of nearly equal height may have its true maximum in the lower-sampled one.
const CANDIDATES: usize = 3;

/// The maximum of `quantity` read at the nodes only (the thesis' way).
pub fn sampled_peak(samples: &[Sample], quantity: Quantity) -> Peak {
    let best = samples
        .iter()
        .max_by(|a, b| quantity.of(a).total_cmp(&quantity.of(b)))
        .expect("a trajectory has at least two nodes");
    Peak { value: quantity.of(best), tau: best.tau, xi: best.xi }
}

/// The maximum of `quantity` over the contact, refined between steps, to an abscissa
/// tolerance of `tolerance` times the local step or a value that the quadratic model around
/// the maximum no longer corrects by more than `CORRECTION_TOLERANCE`.
///
/// A candidate node `i` (a local maximum among the nodes) has the true maximum of its hump
/// in `(τ_{i−1}, τ_{i+1})`. Where the quantity is smooth there and the force law gives rates,
/// the search starts from the maximum of the quintic through the three nodes' values and rates
/// ([`hermite_start`]), close enough that one force solve usually settles it
/// ([`rate_maximum`]); Brent's method on the values is the fallback.
pub fn refined_peak(trajectory: &Trajectory, samples: &[Sample], quantity: Quantity, tolerance: f64) -> Peak {
    let value = |i: usize| quantity.of(&samples[i]);
    let last = samples.len() - 1;
    // The largest local maxima among the nodes, best first (equal values in node order), and
    // the largest node value (the last of equals, as `sampled_peak` takes it).
    let mut top = [0usize; CANDIDATES];
    let mut top_values = [0.0f64; CANDIDATES];
    let mut count = 0;
    let (mut best_node, mut best_value) = (0, value(0));
    // One pass with the values of the node before, at and after `i`.
    let (mut before, mut at) = (f64::NEG_INFINITY, best_value);
    for i in 0..=last {
        let after = if i < last { value(i + 1) } else { f64::NEG_INFINITY };
        if at.total_cmp(&best_value).is_ge() {
            (best_node, best_value) = (i, at);
        }
        if at >= before && at >= after {
            let mut position = count;
            while position > 0 && top_values[position - 1].total_cmp(&at).is_lt() {
                position -= 1;
            }
            if position < CANDIDATES {
                for k in (position..count.min(CANDIDATES - 1)).rev() {
                    top[k + 1] = top[k];
                    top_values[k + 1] = top_values[k];
                }
                (top[position], top_values[position]) = (i, at);
                count = (count + 1).min(CANDIDATES);
            }
        }
        (before, at) = (at, after);
    }
    let best_sample = &samples[best_node];
    let mut best = Peak { value: best_value, tau: best_sample.tau, xi: best_sample.xi };
    // A node value errs from the true peak by O(Δτ²), a fraction of a per cent at the step
    // sizes the error control chooses; only humps within 2 % of the best can hold the maximum.
    let threshold = top_values[0] - 0.02 * top_values[0].abs();
    let candidates = (0..count).filter(|&k| top_values[k] >= threshold).map(|k| top[k]);
    let nodes = trajectory.nodes();
    // Successive points of a search are close together: each solve starts from the last.
    let mut warm = None;
    let mut evaluate = |tau: f64| {
        if quantity == Quantity::Displacement {
            trajectory.displacement_and_velocity_at(tau)
        } else {
            let (sample, rates) = trajectory.state_and_rates_near(tau, &mut warm);
            (quantity.of(&sample), quantity.rate(&sample, &rates))
        }
    };
    // A node's rate, from the slopes its state carries (NaN where it has none).
    let node_rate = |i: usize| {
        let sample = &samples[i];
        if quantity == Quantity::Displacement {
            sample.velocity
        } else {
            quantity.rate(sample, &trajectory.rates(sample, &nodes[i].state))
        }
    };
    // The exact guide's force law has no ξ-slopes, so no rates: Brent's search alone.
    let rates_known = quantity == Quantity::Displacement || trajectory.law.series != GuideSeries::Exact;
    // The bunton force is the larger of two smooth functions, which swap at midspan.
    let straddles_midspan = |lo: f64, hi: f64| {
        let (xi_lo, xi_hi) = (trajectory.xi0 + trajectory.v_bar * lo, trajectory.xi0 + trajectory.v_bar * hi);
        let midspan = xi_lo.floor() + 0.5;
        xi_lo < midspan && midspan < xi_hi
    };
    let mut consider = |(tau, value): (f64, f64)| {
        if value > best.value {
            let xi = trajectory.xi0 + trajectory.v_bar * tau;
            best = Peak { value, tau, xi };
        }
    };
    // A node on a span crossing (where the force law has a kink in ξ) can hide a maximum in
    // the step beyond it: the sampled values may dip at the kink itself.
    let on_crossing = |i: usize| {
        let xi = trajectory.xi0 + trajectory.v_bar * nodes[i].tau;
        i > 0 && i < last && (xi - xi.round()).abs() < 1e-9
    };
    // Steps searched on their own (step k spans nodes k and k + 1): at most two per candidate.
    let mut single_steps = [0usize; 2 * CANDIDATES];
    let mut singles = 0;
    let mut single = |step: usize| {
        single_steps[singles] = step;
        singles += 1;
    };
    for index in candidates {
        if index == 0 || index == last {
            // A maximum at the impact or the separation: only one step borders it.
            single(index.min(last - 1));
            continue;
        }
        if on_crossing(index) {
            // The kink is at the node itself: each side may hold its own maximum (the
            // quantity can dip into the kink and rise again), so each step gets its search.
            single(index - 1);
            single(index);
            continue;
        }
        let window = [index - 1, index, index + 1];
        let (lo, hi) = (nodes[index - 1].tau, nodes[index + 1].tau);
        let seed = window.map(|i| (nodes[i].tau, value(i)));
        let window_tolerance = tolerance * 0.5 * (hi - lo);
        let by_rate = if rates_known && !(quantity == Quantity::BuntonForce && straddles_midspan(lo, hi)) {
            hermite_start(window.map(|i| (nodes[i].tau, value(i), node_rate(i))), lo, hi)
                .or_else(|| parabola_start(seed, lo, hi))
                .and_then(|start| rate_maximum(lo, hi, window_tolerance, start, &mut evaluate))
        } else {
            None
        };
        consider(
            by_rate.unwrap_or_else(|| {
                brent_maximum_seeded(lo, hi, window_tolerance, seed, |tau| evaluate(tau).0)
            }),
        );
        if on_crossing(index - 1) && index >= 2 {
            single(index - 2);
        }
        if on_crossing(index + 1) && index + 1 < last {
            single(index + 1);
        }
    }
    let single_steps = &mut single_steps[..singles];
    single_steps.sort_unstable();
    // Beyond a crossing, and at the ends, each step on its own: within one step every quantity
    // is smooth (the bunton force's switch of side at midspan aside, a kink Brent tolerates).
    for (k, &step) in single_steps.iter().enumerate() {
        let (lo, hi) = (nodes[step].tau, nodes[step + 1].tau);
        if hi > lo && (k == 0 || single_steps[k - 1] != step) {
            consider(brent_maximum(lo, hi, tolerance * (hi - lo), |tau| evaluate(tau).0));
        }
    }
    best
}

/// The most iterations [`rate_maximum`] takes before leaving the search to Brent's method
/// (from a quintic's maximum it settles in one, from a parabola's vertex in two or three).
const RATE_ITERATIONS: usize = 8;

/// The largest correction `½·Q'·δ`, relative to the value, with which [`rate_maximum`]
/// accepts the quadratic model's maximum. The correction errs by the relative error of the
/// curvature it divides by — a few per cent from a parabola through the node values, far less
/// from a quintic or a secant of two rates — so the value is good to ~1e-10, two orders below
/// the integration error the default tolerance leaves (~1e-8).
pub(crate) const CORRECTION_TOLERANCE: f64 = 1e-8;

/// Where a rate search starts: the abscissa and the quantity's curvature `d²Q/dτ²` there.
pub type SearchStart = (f64, f64);

/// The vertex of the parabola through three points `(τ, Q)` whose middle one holds the
/// largest value, clamped into `[a, b]`, with the parabola's curvature; `None` if the points
/// are not concave.
pub fn parabola_start(seed: [(f64, f64); 3], a: f64, b: f64) -> Option<SearchStart> {
    let [(x0, f0), (x1, f1), (x2, f2)] = seed;
    // The parabola through the seeds: p'(x) = s1 + κ·(x − x1).
    let d01 = (f1 - f0) / (x1 - x0);
    let d12 = (f2 - f1) / (x2 - x1);
    let curvature = 2.0 * (d12 - d01) / (x2 - x0);
    // A maximum needs a concave quantity (NaN included in the refusal).
    if curvature.is_nan() || curvature >= 0.0 {
        return None;
    }
    let s1 = d01 + 0.5 * curvature * (x1 - x0);
    Some(((x1 - s1 / curvature).clamp(a, b), curvature))
}

/// The maximum in `[a, b]` of the quintic matching the values and rates `(τ, Q, dQ/dτ)` at
/// three points, with the quintic's curvature there; `None` if a rate is not finite or the
/// quintic has no concave maximum inside.
///
/// The nodes' rates come from the slopes of their force solves, so the start costs no solve;
/// its abscissa errs by the quintic's O(Δτ⁵) rate error over the curvature — on the datum
/// event ~1e-6 of a step, against the ~1e-2 of the parabola through the values alone.
pub fn hermite_start(points: [(f64, f64, f64); 3], a: f64, b: f64) -> Option<SearchStart> {
    if points.iter().any(|&(_, value, rate)| !(value.is_finite() && rate.is_finite())) {
        return None;
    }
    let [(x0, f0, r0), (x1, f1, r1), (x2, f2, r2)] = points;
    // Newton's form on the doubled abscissae z = (x0, x0, x1, x1, x2, x2): confluent divided
    // differences, whose first order at a doubled point is the rate.
    let z = [x0, x0, x1, x1, x2, x2];
    // The divisors z[i + order] − z[i] are the three spacings x1 − x0, x2 − x1, x2 − x0.
    let (inverse_left, inverse_right, inverse_whole) = (1.0 / (x1 - x0), 1.0 / (x2 - x1), 1.0 / (x2 - x0));
    // z[k] is point k/2.
    let inverse_spacing = |i: usize, order: usize| match (i / 2, (i + order) / 2) {
        (0, 1) => inverse_left,
        (1, 2) => inverse_right,
        _ => inverse_whole,
    };
    let mut differences = [r0, (f1 - f0) * inverse_left, r1, (f2 - f1) * inverse_right, r2];
    let mut coefficients = [f0, r0, 0.0, 0.0, 0.0, 0.0];
    for (order, coefficient) in coefficients.iter_mut().enumerate().skip(2) {
        for i in 0..6 - order {
            differences[i] = (differences[i + 1] - differences[i]) * inverse_spacing(i, order);
        }
        *coefficient = differences[0];
    }
    // Q'(x) and Q''(x) of the Newton form, nested from the inside.
    let slopes = |x: f64| {
        let (mut value, mut rate, mut curvature) = (coefficients[5], 0.0, 0.0);
        for k in (0..5).rev() {
            let w = x - z[k];
            curvature = curvature * w + 2.0 * rate;
            rate = rate * w + value;
            value = value * w + coefficients[k];
        }
        (rate, curvature)
    };
    // Newton's method on Q' from the middle point, towards the side its rate points to.
    let mut x = x1;
    let (mut rate, mut curvature) = slopes(x);
    for _ in 0..RATE_ITERATIONS {
        if curvature.is_nan() || curvature >= 0.0 {
            return None;
        }
        let step = -rate / curvature;
        x += step;
        if !(x >= a && x <= b) {
            return None;
        }
        (rate, curvature) = slopes(x);
        // The search's own solve corrects the abscissa (see `rate_maximum`): a start within
        // 1e-9 of the window leaves a correction far below its criterion.
        if step.abs() <= 1e-9 * (b - a) {
            return (curvature < 0.0).then_some((x, curvature));
        }
    }
    None
}

/// The maximum of a smooth `f` on `[a, b]` from its value and rate, `f(τ) = (Q, dQ/dτ)`:
/// Newton's method on the rate from `start`, with the curvature given there for the first
/// step and from the last two rates (a secant) after. It stops once the next step `δ` would
/// be below `tol` or the quadratic model's correction `½·Q'·δ` below
/// `CORRECTION_TOLERANCE` of the value, returning the model's maximum `Q + ½·Q'·δ` at
/// `τ + δ`: third-order in `δ`, so the value is exact far below the integration error while
/// the abscissa is only as good as the criterion makes it.
///
/// Every peak of the summary but the displacement's costs one force solve per evaluation.
/// `None` — the caller then runs Brent's search — when a rate is not finite, the quantity is
/// not concave, an iterate leaves the window, or the iteration does not settle.
pub fn rate_maximum(
    a: f64,
    b: f64,
    tol: f64,
    start: SearchStart,
    mut f: impl FnMut(f64) -> (f64, f64),
) -> Option<(f64, f64)> {
    let (mut tau, mut curvature) = start;
    if curvature.is_nan() || curvature >= 0.0 {
        return None;
    }
    let (mut value, mut rate) = f(tau);
    for _ in 0..RATE_ITERATIONS {
        if !(rate.is_finite() && value.is_finite()) {
            return None;
        }
        let step = -rate / curvature;
        let correction = 0.5 * rate * step;
        if step.abs() <= tol || correction.abs() <= CORRECTION_TOLERANCE * value.abs() {
            let at = tau + step;
            return (at >= a && at <= b).then_some((at, value + correction));
        }
        let next = tau + step;
        if !(next >= a && next <= b) {
            return None;
        }
        let (next_value, next_rate) = f(next);
        curvature = (next_rate - rate) / (next - tau);
        if curvature.is_nan() || curvature >= 0.0 {
            return None;
        }
        (tau, value, rate) = (next, next_value, next_rate);
    }
    None
}

/// `(3 − √5)/2`: the golden-section fraction.
const GOLDEN: f64 = 0.381_966_011_250_105_1;

/// Brent's method (golden section with parabolic steps) for a maximum of `f` on `[a, b]`,
/// to an abscissa tolerance `tol`. Returns the best abscissa and value found.
/// After R. P. Brent, *Algorithms for Minimization without Derivatives*, 1973, ch. 5.
pub fn brent_maximum(a: f64, b: f64, tol: f64, mut f: impl FnMut(f64) -> f64) -> (f64, f64) {
    let x = a + GOLDEN * (b - a);
    let fx = -f(x);
    let start = BrentState { x, w: x, v: x, fx, fw: fx, fv: fx, d: 0.0, e: 0.0 };
    brent_iterate(a, b, tol, start, f)
}

/// Brent's method started from three known points: `seed` holds the ends `a`, `b` and an
/// interior point whose value is the largest of the three. The first step goes straight to
/// the vertex of the parabola through them instead of to a golden-section point.
pub fn brent_maximum_seeded(
    a: f64,
    b: f64,
    tol: f64,
    seed: [(f64, f64); 3],
    f: impl FnMut(f64) -> f64,
) -> (f64, f64) {
    let [(left, f_left), (x, fx), (right, f_right)] = seed;
    // Brent minimises −f. w: the better of the two ends, v: the other.
    let ((w, fw), (v, fv)) = if f_left >= f_right {
        ((left, -f_left), (right, -f_right))
    } else {
        ((right, -f_right), (left, -f_left))
    };
    // A pretend earlier step of half the window lets the second step be parabolic too.
    let start = BrentState { x, w, v, fx: -fx, fw, fv, d: 0.5 * (b - a), e: b - a };
    brent_iterate(a, b, tol, start, f)
}

/// Brent's iterate: best point `x`, second best `w`, previous `w` as `v`, their values (of
/// the function minimised), the last step `d` and the one before it `e`.
struct BrentState {
    x: f64,
    w: f64,
    v: f64,
    fx: f64,
    fw: f64,
    fv: f64,
    d: f64,
    e: f64,
}

fn brent_iterate(
    mut a: f64,
    mut b: f64,
    tol: f64,
    start: BrentState,
    mut f: impl FnMut(f64) -> f64,
) -> (f64, f64) {
    let mut g = |x: f64| -f(x);
    let BrentState { mut x, mut w, mut v, mut fx, mut fw, mut fv, mut d, mut e } = start;
    for _ in 0..100 {
        let middle = 0.5 * (a + b);
        let tol1 = tol + 1e-15 * x.abs();
        let tol2 = 2.0 * tol1;
        if (x - middle).abs() <= tol2 - 0.5 * (b - a) {
            break;
        }
        let mut golden = true;
        if e.abs() > tol1 {
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            if p.abs() < (0.5 * q * e).abs() && p > q * (a - x) && p < q * (b - x) {
                e = d;
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = if middle >= x { tol1 } else { -tol1 };
                }
                golden = false;
            }
        }
        if golden {
            e = if x >= middle { a - x } else { b - x };
            d = GOLDEN * e;
        }
        let u = if d.abs() >= tol1 {
            x + d
        } else if d > 0.0 {
            x + tol1
        } else {
            x - tol1
        };
        let fu = g(u);
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            v = w;
            fv = fw;
            w = x;
            fw = fx;
            x = u;
            fx = fu;
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                v = w;
                fv = fw;
                w = u;
                fw = fu;
            } else if fu <= fv || v == x || v == w {
                v = u;
                fv = fu;
            }
        }
    }
    (x, -fx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeded_brent_finds_the_maximum_in_few_evaluations() {
        // From the parabola through three samples around a smooth maximum, Brent reaches a
        // 1e-9 abscissa in far fewer evaluations than the 100-iteration guard.
        let f = |x: f64| (x - 0.43).cos() + 0.1 * (x - 0.43).powi(3);
        let seed = [(0.0, f(0.0)), (0.5, f(0.5)), (1.0, f(1.0))];
        let mut evaluations = 0;
        let (x, fx) = brent_maximum_seeded(0.0, 1.0, 1e-9, seed, |x| {
            evaluations += 1;
            f(x)
        });
        assert!((x - 0.43).abs() < 1e-7 && (fx - 1.0).abs() < 1e-13, "x={x}");
        assert!(evaluations <= 15, "{evaluations} evaluations");
    }

    #[test]
    fn rate_search_finds_the_maximum_and_its_value_in_few_evaluations() {
        // The function of the seeded Brent test, with its rate: from the parabola through
        // three samples the search settles in a few evaluations. It stops on the value
        // criterion: the last correction is below 1e-8 of the value and errs by the secant
        // curvature's relative error (~1e-2 here), so the value is good to ~1e-10 (observed
        // 4e-14) while the abscissa is only as good as √(2e-8·Q/|Q''|) ≈ 1.4e-4 (observed
        // 6e-9: the last secant step is far better than the criterion demands).
        let f = |x: f64| (x - 0.43).cos() + 0.1 * (x - 0.43).powi(3);
        let rate = |x: f64| -(x - 0.43).sin() + 0.3 * (x - 0.43).powi(2);
        let seed = [(0.0, f(0.0)), (0.5, f(0.5)), (1.0, f(1.0))];
        let mut evaluations = 0;
        let start = parabola_start(seed, 0.0, 1.0).expect("concave seeds");
        let (x, fx) = rate_maximum(0.0, 1.0, 1e-9, start, |x| {
            evaluations += 1;
            (f(x), rate(x))
        })
        .expect("a smooth concave maximum");
        assert!((x - 0.43).abs() < 1.4e-4 && (fx - 1.0).abs() < 1e-10, "x={x} f={fx}");
        assert!(evaluations <= 5, "{evaluations} evaluations");
        // Convex, or without rates: left to Brent.
        let convex = [(0.0, 1.0), (0.5, 0.9), (1.0, 1.0)];
        assert!(parabola_start(convex, 0.0, 1.0).is_none());
        assert!(rate_maximum(0.0, 1.0, 1e-6, (0.5, 1.0), |x| (x, 1.0)).is_none());
        assert!(rate_maximum(0.0, 1.0, 1e-6, start, |x| (f(x), f64::NAN)).is_none());
    }

    /// From three nodes' values and rates the quintic's maximum is close enough for one
    /// evaluation to settle the search, where the parabola through the values needs more.
    /// Nodes 0.1 apart around the maximum at 0.43 (a hump ~1 wide, so the steps are a tenth
    /// of its scale, like the integrator's): the quintic errs by O(h⁶), observed 4.7e-9, and
    /// the bound 1e-5 is what leaves the first correction ½·Q''·δ² below the criterion's 1e-8.
    #[test]
    fn quintic_start_settles_the_search_in_one_evaluation() {
        let f = |x: f64| (x - 0.43).cos() + 0.1 * (x - 0.43).powi(3);
        let rate = |x: f64| -(x - 0.43).sin() + 0.3 * (x - 0.43).powi(2);
        let (a, b) = (0.35, 0.55);
        let points = [a, 0.45, b].map(|x| (x, f(x), rate(x)));
        let (vertex, curvature) = hermite_start(points, a, b).expect("a concave maximum inside");
        assert!((vertex - 0.43).abs() < 1e-5, "vertex {vertex}");
        assert!((curvature + 1.0).abs() < 1e-2, "curvature {curvature}");
        let mut evaluations = 0;
        let (x, fx) = rate_maximum(a, b, 1e-9, (vertex, curvature), |x| {
            evaluations += 1;
            (f(x), rate(x))
        })
        .expect("a smooth concave maximum");
        assert_eq!(evaluations, 1);
        assert!((x - 0.43).abs() < 1e-9 && (fx - 1.0).abs() < 1e-14, "x={x} f={fx}");
        // A rate that is not finite (a node without slopes) leaves the start to the parabola.
        let mut unknown = points;
        unknown[1].2 = f64::NAN;
        assert!(hermite_start(unknown, a, b).is_none());
        // A minimum has no concave maximum to find.
        let valley = [a, 0.45, b].map(|x| (x, -f(x), -rate(x)));
        assert!(hermite_start(valley, a, b).is_none());
    }

    #[test]
    fn brent_finds_smooth_and_kinked_maxima() {
        let (x, fx) = brent_maximum(0.0, 2.0, 1e-12, |x: f64| (x - 0.7).cos());
        assert!((x - 0.7).abs() < 1e-7 && (fx - 1.0).abs() < 1e-14);
        let (x, _) = brent_maximum(0.0, 1.0, 1e-12, |x: f64| -(x - 0.3).abs());
        assert!((x - 0.3).abs() < 1e-10);
    }
}
