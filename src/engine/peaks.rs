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
#[derive(Debug, Clone, Copy, PartialEq)]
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

/// The maximum of `quantity` over the contact, refined between steps: Brent's method on the
/// interpolated trajectory around each candidate node, to an abscissa tolerance of
/// `tolerance` times the local step.
///
/// A candidate node `i` (a local maximum among the nodes) has the true maximum of its hump
/// in `(τ_{i−1}, τ_{i+1})`; one Brent search over that window, started from the parabola
/// through the three node values, needs far fewer force solves than two searches over the
/// single steps from golden-section starts.
pub fn refined_peak(trajectory: &Trajectory, samples: &[Sample], quantity: Quantity, tolerance: f64) -> Peak {
    let values: Vec<f64> = samples.iter().map(|s| quantity.of(s)).collect();
    let last = values.len() - 1;
    let mut candidates: Vec<usize> = (0..=last)
        .filter(|&i| (i == 0 || values[i] >= values[i - 1]) && (i == last || values[i] >= values[i + 1]))
        .collect();
    candidates.sort_by(|&a, &b| values[b].total_cmp(&values[a]));
    candidates.truncate(CANDIDATES);
    // A node value errs from the true peak by O(Δτ²), a fraction of a per cent at the step
    // sizes the error control chooses; only humps within 2 % of the best can hold the maximum.
    let top = candidates.first().map_or(0.0, |&i| values[i]);
    candidates.retain(|&i| values[i] >= top - 0.02 * top.abs());
    let mut best = sampled_peak(samples, quantity);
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
    let mut single_steps: Vec<usize> = Vec::new(); // step k spans nodes k and k + 1
    for index in candidates {
        if index == 0 || index == last {
            // A maximum at the impact or the separation: only one step borders it.
            single_steps.push(index.min(last - 1));
            continue;
        }
        if on_crossing(index) {
            // The kink is at the node itself: each side may hold its own maximum (the
            // quantity can dip into the kink and rise again), so each step gets its search.
            single_steps.extend([index - 1, index]);
            continue;
        }
        let (lo, mid, hi) = (nodes[index - 1].tau, nodes[index].tau, nodes[index + 1].tau);
        let seed = [(lo, values[index - 1]), (mid, values[index]), (hi, values[index + 1])];
        let window_tolerance = tolerance * 0.5 * (hi - lo);
        let by_rate = if rates_known && !(quantity == Quantity::BuntonForce && straddles_midspan(lo, hi)) {
            rate_maximum(lo, hi, window_tolerance, seed, &mut evaluate)
        } else {
            None
        };
        consider(
            by_rate.unwrap_or_else(|| {
                brent_maximum_seeded(lo, hi, window_tolerance, seed, |tau| evaluate(tau).0)
            }),
        );
        if on_crossing(index - 1) && index >= 2 {
            single_steps.push(index - 2);
        }
        if on_crossing(index + 1) && index + 1 < last {
            single_steps.push(index + 1);
        }
    }
    single_steps.sort_unstable();
    single_steps.dedup();
    // Beyond a crossing, and at the ends, each step on its own: within one step every quantity
    // is smooth (the bunton force's switch of side at midspan aside, a kink Brent tolerates).
    for step in single_steps {
        let (lo, hi) = (nodes[step].tau, nodes[step + 1].tau);
        if hi > lo {
            consider(brent_maximum(lo, hi, tolerance * (hi - lo), |tau| evaluate(tau).0));
        }
    }
    best
}

/// The most iterations [`rate_maximum`] takes before leaving the search to Brent's method
/// (from the parabola's vertex it converges in two or three).
const RATE_ITERATIONS: usize = 8;

/// The maximum of a smooth `f` on `[a, b]` from its value and rate, `f(τ) = (Q, dQ/dτ)`:
/// Newton's method on the rate, with the rate's own derivative taken from the parabola
/// through the three `seed` points (the ends `a`, `b` and the interior node, which holds the
/// largest value) for the first step and from the last two rates (a secant) after. It starts
/// at the parabola's vertex and stops once the next step `δ` would be below `tol`, returning
/// the quadratic model's maximum `Q + ½·Q'·δ` at `τ + δ`: third-order in `δ`, so the value
/// is exact far below the integration error while the abscissa is only good to `tol`.
///
/// Every peak of the summary but the displacement's costs one force solve per evaluation;
/// this search needs two or three where Brent's, which sees only values, needs about six.
/// `None` — the caller then runs Brent's search — when a rate is not finite, the quantity is
/// not concave, an iterate leaves the window, or the iteration does not settle.
pub fn rate_maximum(
    a: f64,
    b: f64,
    tol: f64,
    seed: [(f64, f64); 3],
    mut f: impl FnMut(f64) -> (f64, f64),
) -> Option<(f64, f64)> {
    let [(x0, f0), (x1, f1), (x2, f2)] = seed;
    // The parabola through the seeds: p'(x) = s1 + κ·(x − x1).
    let d01 = (f1 - f0) / (x1 - x0);
    let d12 = (f2 - f1) / (x2 - x1);
    let mut curvature = 2.0 * (d12 - d01) / (x2 - x0);
    // A maximum needs a concave quantity (NaN included in the refusal).
    if curvature.is_nan() || curvature >= 0.0 {
        return None;
    }
    let s1 = d01 + 0.5 * curvature * (x1 - x0);
    let mut tau = (x1 - s1 / curvature).clamp(a, b);
    let (mut value, mut rate) = f(tau);
    for _ in 0..RATE_ITERATIONS {
        if !(rate.is_finite() && value.is_finite()) {
            return None;
        }
        let step = -rate / curvature;
        if step.abs() <= tol {
            let at = tau + step;
            return (at >= a && at <= b).then_some((at, value + 0.5 * rate * step));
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
        // The function of the seeded Brent test, with its rate: from the three samples the
        // search settles in a few evaluations, and the quadratic model's value is exact to
        // round-off though the abscissa tolerance is 1e-6.
        let f = |x: f64| (x - 0.43).cos() + 0.1 * (x - 0.43).powi(3);
        let rate = |x: f64| -(x - 0.43).sin() + 0.3 * (x - 0.43).powi(2);
        let seed = [(0.0, f(0.0)), (0.5, f(0.5)), (1.0, f(1.0))];
        let mut evaluations = 0;
        let (x, fx) = rate_maximum(0.0, 1.0, 1e-6, seed, |x| {
            evaluations += 1;
            (f(x), rate(x))
        })
        .expect("a smooth concave maximum");
        assert!((x - 0.43).abs() < 1e-6 && (fx - 1.0).abs() < 1e-14, "x={x} f={fx}");
        assert!(evaluations <= 5, "{evaluations} evaluations");
        // Convex, or without rates: left to Brent.
        let convex = [(0.0, 1.0), (0.5, 0.9), (1.0, 1.0)];
        assert!(rate_maximum(0.0, 1.0, 1e-6, convex, |x| (x, 1.0)).is_none());
        assert!(rate_maximum(0.0, 1.0, 1e-6, seed, |x| (f(x), f64::NAN)).is_none());
    }

    #[test]
    fn brent_finds_smooth_and_kinked_maxima() {
        let (x, fx) = brent_maximum(0.0, 2.0, 1e-12, |x: f64| (x - 0.7).cos());
        assert!((x - 0.7).abs() < 1e-7 && (fx - 1.0).abs() < 1e-14);
        let (x, _) = brent_maximum(0.0, 1.0, 1e-12, |x: f64| -(x - 0.3).abs());
        assert!((x - 0.3).abs() < 1e-10);
    }
}
