//! Maxima over the contact, located between steps.
//!
//! Sampling a peak at the step nodes errs by O(Δτ²) — the 1–2 % of the thesis. Instead each
//! local maximum among the nodes is refined by Brent's method on the interpolated trajectory
//! over the two steps around it, so the peak is as accurate as the trajectory itself.

use super::trajectory::{Sample, Trajectory};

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
    let evaluate = |tau: f64| {
        if quantity == Quantity::Displacement {
            trajectory.displacement_at(tau)
        } else {
            quantity.of(&trajectory.state_at(tau))
        }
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
        consider(brent_maximum_seeded(lo, hi, tolerance * 0.5 * (hi - lo), seed, evaluate));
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
            consider(brent_maximum(lo, hi, tolerance * (hi - lo), evaluate));
        }
    }
    best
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
    fn brent_finds_smooth_and_kinked_maxima() {
        let (x, fx) = brent_maximum(0.0, 2.0, 1e-12, |x: f64| (x - 0.7).cos());
        assert!((x - 0.7).abs() < 1e-7 && (fx - 1.0).abs() < 1e-14);
        let (x, _) = brent_maximum(0.0, 1.0, 1e-12, |x: f64| -(x - 0.3).abs());
        assert!((x - 0.3).abs() < 1e-10);
    }
}
