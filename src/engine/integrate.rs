//! Time integration of `d²Y/dτ² + T̄(Y, ξ0 + V̄s·τ) = 0` from the impact to the separation.
//!
//! Two methods (model.md §6):
//!
//! * [`adaptive`] — the Runge–Kutta–Nyström pair RKN6(4)6FM on the second-order equation
//!   itself (five force solves per step), with step-size control on the local error, steps
//!   landing exactly on every span crossing (ξ through an integer, where the force law has a
//!   kink), and a last step aimed at the separation `Y = 0` that the node before predicts, the
//!   remaining sliver closed by Taylor's formula (a step that overshoots instead has the
//!   separation located on its interpolant and hit by a repeated step of the right length).
//!   The default: converged answers.
//! * [`newmark`] — the thesis' average-acceleration Newmark at a fixed step, each step iterated
//!   to equilibrium, the separation found by linear interpolation of the step in which `Y`
//!   changes sign. Faithful to UCTSTIFF, accurate to O(Δτ²) only.
//!
//! Both produce a [`Trajectory`]: the nodes with `Y`, `dY/dτ`, `d²Y/dτ²` and the equilibrium
//! state at each. Work is bounded by `max_steps` (every attempted step counts) and by the
//! number of spans the skip may travel in contact.

use super::compliance::{horner, GuideSeries, Station};
use super::force::{
    ContactState, ForceLaw, Stop, TensionPredictor, STAGE_TENSION_TOLERANCE, TENSION_TOLERANCE,
};
use super::trajectory::{fractional, hermite, Node, Trajectory};
use super::EventError;

/// Counters of one integration, reported with the result.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Effort {
    /// Steps accepted.
    pub accepted_steps: usize,
    /// Steps rejected by the error control (adaptive only).
    pub rejected_steps: usize,
    /// Force-law solves during the integration.
    pub force_evaluations: usize,
    /// Sum over accepted steps of the embedded error estimate relative to the solution scale
    /// (adaptive only): an estimate of the relative error of the results.
    pub error_estimate: f64,
}

/// The bounds that keep one event's work finite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Spans the corner may travel while in contact before the event is declared unended.
    pub max_spans: f64,
    /// Attempted steps before the event is abandoned.
    pub max_steps: usize,
}

impl Bounds {
    /// Guide-sum work one event may spend, in Fourier terms evaluated: 600 per allowed step
    /// (six solves of a 100-term sum). `max_steps` alone bounds steps, not work: a step costs
    /// a few compliance evaluations of N terms each, and a hard tension solve (bisection near
    /// a pole at p → 1) or Newmark's equilibrium iterations multiply that. Schemathesis found
    /// cases at N = 999 that ran past the server's 30 s limit inside the step budget; under this
    /// budget an event's guide sums cost at most ~1.2e8 terms (well under a second at a couple
    /// of ns per term). Legitimate events are far inside it: the datum event at N = 3 spends
    /// ~4 000 terms, and a deliberately expensive one (N = 1000, Newmark at Δτ = 1e-4: 19 666
    /// steps, 59 000 solves) between 4.8e7 and 6e7.
    pub fn work_budget(&self) -> u64 {
        (self.max_steps as u64).saturating_mul(WORK_PER_STEP)
    }
}

/// See [`Bounds::work_budget`].
const WORK_PER_STEP: u64 = 600;

/// What one compliance evaluation counts against [`Bounds::work_budget`]: its number of terms,
/// with a floor for the fixed cost of a solve (short sums are dominated by it), and the exact
/// guide's closed form counted as a sixteen-term sum (it costs about that).
pub fn evaluation_cost(series: GuideSeries) -> u64 {
    match series {
        GuideSeries::Fourier(terms) => (terms as u64).max(8),
        GuideSeries::Exact => 16,
    }
}

/// The dynamics: the force law along the corner's path.
struct Dynamics<'a> {
    law: &'a ForceLaw,
    xi0: f64,
    v_bar: f64,
    /// The last solve, for the next one's warm start (stages of a step are close together).
    predictor: TensionPredictor,
    evaluations: usize,
    /// Guide-sum terms evaluated so far (see [`Bounds::work_budget`]).
    work: u64,
    /// What one compliance evaluation adds to `work`.
    evaluation_cost: u64,
    /// Where the tension solves stop (see [`Stop`]).
    stop: Stop,
    /// The tension along the last accepted step, extrapolated for the stages of the next.
    trend: Option<TensionTrend>,
}

/// The tension along the solution, extrapolated from the last accepted step: the warm start
/// of every stage of the next one.
///
/// The tangent-plane [`TensionPredictor`] of the previous solve errs by the second-order
/// terms of `q(|Y|, ξ)`, which over the 0.1–0.4 of a step between the stages of a
/// Runge–Kutta–Nyström step are 1e-4 to 3e-3 of `q` on the datum event: too far for the
/// tension solve to converge in its first evaluation (it needs ~1e-5). Along the solution
/// itself `q(τ)` is smooth, and the last step gives it at both ends with its rate
/// `dq/dτ = ∂q/∂|Y|·|Y|' + ∂q/∂ξ·V̄s`: a cubic Hermite through them extrapolates it. A stage
/// sits off the solution by its own truncation error; the prediction leaves that offset out
/// (see [`Dynamics::state_at`]), and the measurement below takes it out to first order with
/// `∂q/∂|Y|`, the displacement of the solution itself being the step's quintic Hermite,
/// extrapolated the same way.
///
/// Extrapolating a whole step ahead, the cubic errs by up to ~1e-3 of `q`. That error is
/// `q⁗·h⁴/24 · s²(s−1)²` with `s` the fraction of the last step, and `q⁗` barely changes
/// over the few stages that use one trend: so the error coefficient is measured at each solve
/// and the kernel `s²(s−1)²` carries it to the next, which leaves ~1e-5 to 1e-7 of `q` on the
/// datum event (the first evaluation then converges: 317 compliance evaluations per event
/// became 244, and 216 with the peak search's own warm starts).
///
/// Only valid within one span: across a span crossing `q(τ)` has a kink, so the step that
/// lands on a crossing leaves no trend and the next stages use the tangent plane.
#[derive(Debug, Clone, Copy)]
struct TensionTrend {
    /// Left end and `1/h` of the step the polynomials span (`s = (τ − τ_l)/h`).
    tau: f64,
    inv_h: f64,
    /// `q(s)`: the cubic Hermite's coefficients of `1, s, s², s³`.
    tension: [f64; 4],
    /// `Y(s)`: the step's quintic Hermite, coefficients of `1, s, …, s⁵`.
    displacement: [f64; 6],
    /// `∂q/∂|Y|` at the left node and its change over the step (linear in `s`).
    slope: f64,
    slope_change: f64,
    /// The extrapolation's error coefficient, measured at the last solve (see
    /// [`Dynamics::state_at`]).
    error_coefficient: f64,
}

/// Below this weight of the extrapolation's error kernel a solve says too little about the
/// error coefficient to measure it (its residual is the tension solve's own round-off).
const KERNEL_WEIGHT_MIN: f64 = 0.1;

impl TensionTrend {
    /// The trend of the accepted step `[left, right]`, if it has a length.
    fn new(left: &Node, right: &Node, v_bar: f64) -> Option<Self> {
        let h = right.tau - left.tau;
        if h.is_nan() || h <= 0.0 {
            return None;
        }
        let rate = |node: &Node| {
            node.state.tension_slope * node.velocity * node.displacement.signum()
                + node.state.tension_xi_slope * v_bar
        };
        // Cubic Hermite: q0 + h·q0'·s + (3D − E)·s² + (E − 2D)·s³ with D = q1 − q0 − h·q0',
        // E = h·(q1' − q0').
        let (q0, q1) = (left.state.tension, right.state.tension);
        let (r0, r1) = (h * rate(left), h * rate(right));
        let (d, e) = (q1 - q0 - r0, r1 - r0);
        let tension = [q0, r0, 3.0 * d - e, e - 2.0 * d];
        // Quintic Hermite: Y0 + h·V0·s + ½h²A0·s² + c3·s³ + c4·s⁴ + c5·s⁵ with
        // D = Y1 − Y0 − hV0 − ½h²A0, E = h(V1 − V0) − h²A0, F = h²(A1 − A0).
        let (y0, v0, a0) = (left.displacement, h * left.velocity, h * h * left.acceleration);
        let (y1, v1, a1) = (right.displacement, h * right.velocity, h * h * right.acceleration);
        let (d, e, f) = (y1 - y0 - v0 - 0.5 * a0, v1 - v0 - a0, a1 - a0);
        let displacement = [
            y0,
            v0,
            0.5 * a0,
            10.0 * d - 4.0 * e + 0.5 * f,
            -15.0 * d + 7.0 * e - f,
            6.0 * d - 3.0 * e + 0.5 * f,
        ];
        Some(TensionTrend {
            tau: left.tau,
            inv_h: 1.0 / h,
            tension,
            displacement,
            slope: left.state.tension_slope,
            slope_change: right.state.tension_slope - left.state.tension_slope,
            error_coefficient: 0.0,
        })
    }

    /// What the trend says about the instant `tau`, before the stage's displacement is
    /// known (see [`Instant`]).
    #[inline]
    fn at(&self, tau: f64) -> TrendAt {
        let s = (tau - self.tau) * self.inv_h;
        // The cubic Hermite's error kernel s²(s−1)².
        let weight = s * s * (s - 1.0) * (s - 1.0);
        TrendAt {
            along: horner(&self.tension, s),
            solution: horner(&self.displacement, s).abs(),
            slope: self.slope + s * self.slope_change,
            weight,
            inverse_weight: if weight >= KERNEL_WEIGHT_MIN { 1.0 / weight } else { 0.0 },
        }
    }
}

/// A [`TensionTrend`] evaluated at one instant: the tension and displacement of the solution
/// there, `∂q/∂|Y|`, and the error kernel's weight.
#[derive(Debug, Clone, Copy)]
struct TrendAt {
    along: f64,
    solution: f64,
    slope: f64,
    weight: f64,
    /// `1/weight`, or 0 where the weight is too small to learn from.
    inverse_weight: f64,
}

impl TrendAt {
    /// The prediction for displacement `y` before the error correction.
    #[inline]
    fn raw(&self, y: f64) -> f64 {
        self.along + self.slope * (y.abs() - self.solution)
    }
}

/// Everything about a force solve at one instant that does not depend on the displacement:
/// the load position and what the tension trend predicts there.
///
/// The stages of a step are solved one after another, each waiting on the force of the one
/// before. Their instants are known when the step starts, so the five sines and cosines of
/// the load positions and the trend's polynomials are computed together first: independent
/// of each other, they overlap in the processor, where computed inside each solve they sat on
/// the chain of dependent operations (the sine and cosine alone were ~7 % of an event).
#[derive(Debug, Clone, Copy)]
struct Instant {
    /// Unwrapped position (whole spans included).
    xi: f64,
    station: Station,
    trend: Option<TrendAt>,
}

impl<'a> Dynamics<'a> {
    /// The dynamics of `law` along `ξ = xi0 + v_bar·τ`, each solve iterated until `stop`.
    fn new(law: &'a ForceLaw, xi0: f64, v_bar: f64, stop: Stop) -> Self {
        Dynamics {
            law,
            xi0,
            v_bar,
            predictor: TensionPredictor::default(),
            evaluations: 0,
            work: 0,
            evaluation_cost: evaluation_cost(law.series),
            stop,
            trend: None,
        }
    }

    /// The instant `tau`, prepared for a solve.
    #[inline(always)]
    fn instant(&self, tau: f64) -> Instant {
        let xi = self.xi0 + self.v_bar * tau;
        Instant { xi, station: Station::new(fractional(xi)), trend: self.trend.as_ref().map(|t| t.at(tau)) }
    }

    /// The equilibrium at `tau` with displacement `displacement` (the tests' entry point).
    #[cfg(test)]
    fn state(&mut self, tau: f64, displacement: f64) -> ContactState {
        let instant = self.instant(tau);
        self.state_at::<false>(&instant, displacement)
    }

    /// The equilibrium at a prepared instant with displacement `displacement`, with the
    /// ξ-slopes of force and guide displacement if `POSITION_SLOPES` (see
    /// [`ForceLaw::solve_counted`]).
    #[inline]
    fn state_at<const POSITION_SLOPES: bool>(
        &mut self,
        instant: &Instant,
        displacement: f64,
    ) -> ContactState {
        self.evaluations += 1;
        // The trend's prediction on the solution. The stage's own offset from the solution
        // (its truncation error) moves the tension by ~5e-7 of itself (median on the datum
        // event; 3e-4 at most), which the first Halley step absorbs (it leaves about the cube
        // of its start's error). Leaving it out keeps the stage's displacement, which waits on
        // the previous stage's force, off the operations that lead to this stage's first
        // evaluation (2–10 % of an event in two interleaved timings, BENCHMARKS.md).
        let mut hint = match (&self.trend, &instant.trend) {
            (Some(trend), Some(at)) => {
                let guess = at.along + trend.error_coefficient * at.weight;
                if guess > 0.0 && guess.is_finite() {
                    guess
                } else {
                    self.predictor.predict(displacement, instant.xi)
                }
            }
            _ => self.predictor.predict(displacement, instant.xi),
        };
        let (state, compliance_evaluations) =
            self.law.solve_counted::<POSITION_SLOPES>(&instant.station, displacement, &mut hint, self.stop);
        // The error coefficient is measured on the solution: the offset is taken out.
        if let (Some(trend), Some(at)) = (self.trend.as_mut(), &instant.trend) {
            if at.inverse_weight > 0.0 {
                trend.error_coefficient = (state.tension - at.raw(displacement)) * at.inverse_weight;
            }
        }
        self.work += compliance_evaluations as u64 * self.evaluation_cost;
        self.predictor = TensionPredictor::new(displacement, instant.xi, &state);
        state
    }
}

/// The Runge–Kutta–Nyström pair RKN6(4)6FM of Dormand, El-Mikkawy & Prince for
/// `Y'' = f(τ, Y)`: six stages, a sixth-order solution (displacement and velocity) and an
/// embedded fourth-order one for the error estimate. J. R. Dormand, M. E. A. El-Mikkawy and
/// P. J. Prince, "Families of Runge–Kutta–Nyström formulae", IMA J. Numer. Anal. 7 (1987)
/// 235–250; the rational coefficients as tabulated for `DPRKN6FM` in OrdinaryDiffEq.jl
/// (`lib/OrdinaryDiffEqRKN/src/rkn_tableaus.jl`). Verified here by the local-error orders of
/// solution and estimate (tests below) and offline in 60-digit arithmetic (row sums
/// `Σ a_ij = c_i²/2`, orders 6 and 4 on a nonlinear, time-dependent test equation).
///
/// A stage at `τ + c_i h` is evaluated at `Y + c_i h Y' + h² Σ a_ij k_j`; the new node is
/// `Y + hY' + h² Σ b_j k_j`, `Y' + h Σ b'_j k_j`. The last stage has `c = 1` and the position
/// weights as its row, so it is evaluated at the new node itself and its force is the node's
/// acceleration (first same as last): five force solves per step, against Dormand–Prince
/// 5(4)'s six on the first-order system.
pub(crate) mod rkn6 {
    /// Index of the last of the six stages: the new node (c = 1).
    pub const LAST: usize = 5;
    /// Stage abscissae.
    pub const C: [f64; 6] = [0.0, 1.0 / 10.0, 3.0 / 10.0, 7.0 / 10.0, 17.0 / 25.0, 1.0];
    /// Stage matrix; its last row is the position weights `b`.
    pub const A: [[f64; 5]; 6] = [
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [1.0 / 200.0, 0.0, 0.0, 0.0, 0.0],
        [-1.0 / 2200.0, 1.0 / 22.0, 0.0, 0.0, 0.0],
        [637.0 / 6600.0, -7.0 / 110.0, 7.0 / 33.0, 0.0, 0.0],
        [225437.0 / 1968750.0, -30073.0 / 281250.0, 65569.0 / 281250.0, -9367.0 / 984375.0, 0.0],
        [151.0 / 2142.0, 5.0 / 116.0, 385.0 / 1368.0, 55.0 / 168.0, -6250.0 / 28101.0],
    ];
    /// Velocity weights `b'`.
    pub const BP: [f64; 6] =
        [151.0 / 2142.0, 25.0 / 522.0, 275.0 / 684.0, 275.0 / 252.0, -78125.0 / 112404.0, 1.0 / 12.0];
    /// Sixth-order minus embedded fourth-order position weights (times h²): the error estimate.
    pub const E: [f64; 6] = [
        151.0 / 2142.0 - 1349.0 / 157500.0,
        5.0 / 116.0 - 7873.0 / 50000.0,
        385.0 / 1368.0 - 192199.0 / 900000.0,
        55.0 / 168.0 - 521683.0 / 2100000.0,
        -6250.0 / 28101.0 + 16.0 / 125.0,
        0.0,
    ];
    /// The same for the velocity weights (times h).
    pub const EP: [f64; 6] = [
        151.0 / 2142.0 - 1349.0 / 157500.0,
        25.0 / 522.0 - 7873.0 / 45000.0,
        275.0 / 684.0 - 27457.0 / 90000.0,
        275.0 / 252.0 - 521683.0 / 630000.0,
        -78125.0 / 112404.0 + 2.0 / 5.0,
        0.0,
    ];
}

/// Safety factor of the step-size controller `h ← h·0.85·err^(−1/5)` (the embedded solution
/// is of fourth order, so the estimate scales like h⁵). As the skip rides towards a bunton
/// the admissible step shrinks steadily; with Hairer's 0.9 (and his PI exponents 0.17/0.04)
/// Dormand–Prince 5(4) had one step in six rejected, 0.85 one in twenty. For this pair 0.85
/// is again the best of 0.8, 0.85 and 0.9 over the design-space cases (BENCHMARKS.md).
pub(crate) const STEP_SAFETY: f64 = 0.85;

/// `x^(−1/5)` for the step-size controller, `x` clamped into `[1e-10, 1e10]` (the factor is
/// clamped far inside that range anyway). `powf` is a general library call that cost ~3 % of
/// an event; the controller needs a few digits, deterministically: an estimate from the bit
/// pattern (its exponent divided by −5; within ~12 %) and four Newton steps
/// `y ← y·(6 − x·y⁵)/5`, which need no division and square the relative error each time (×3):
/// 12 % → 4e-2 → 6e-3 → 1e-4 → 3e-8.
#[inline]
pub(crate) fn inverse_fifth_root(x: f64) -> f64 {
    let x = x.clamp(1e-10, 1e10);
    // log2(y) = −log2(x)/5 on the biased-exponent bit pattern: bits(y) ≈ 6/5·bits(1) − bits(x)/5.
    const ONE: u64 = 0x3FF0_0000_0000_0000;
    let mut y = f64::from_bits(ONE / 5 * 6 - x.to_bits() / 5);
    for _ in 0..4 {
        let y2 = y * y;
        y *= (6.0 - x * y2 * y2 * y) * 0.2;
    }
    y
}

/// One Runge–Kutta–Nyström step from `start` of length `h`: the new node and the error
/// estimate of displacement and velocity. The last stage is the new node's acceleration.
fn nystrom_step(dynamics: &mut Dynamics, start: &Node, h: f64) -> (Node, f64, f64) {
    use rkn6::{A, BP, C, E, EP, LAST};
    let instants: [Instant; LAST] = std::array::from_fn(|i| dynamics.instant(start.tau + C[i + 1] * h));
    let mut k = [0.0; LAST + 1];
    k[0] = start.acceleration;
    let mut state = start.state;
    let mut y = start.displacement;
    for stage in 1..LAST + 1 {
        let mut sum = 0.0;
        for j in 0..stage {
            sum += A[stage][j] * k[j];
        }
        y = start.displacement + h * (C[stage] * start.velocity + h * sum);
        // The last stage is the new node, whose state the peak search reads with its rates.
        state = if stage == LAST {
            dynamics.state_at::<true>(&instants[stage - 1], y)
        } else {
            dynamics.state_at::<false>(&instants[stage - 1], y)
        };
        k[stage] = -state.skip_force;
    }
    let (mut dv, mut ey, mut ev) = (0.0, 0.0, 0.0);
    for j in 0..LAST + 1 {
        dv += BP[j] * k[j];
        ey += E[j] * k[j];
        ev += EP[j] * k[j];
    }
    let node = Node {
        tau: start.tau + h,
        displacement: y,
        velocity: start.velocity + h * dv,
        acceleration: k[LAST],
        state,
    };
    (node, h * h * ey, h * ev)
}

/// The impact node at `xi0`: no displacement, the impact velocity, no force.
fn impact_node(law: &ForceLaw, xi0: f64, y_dot0: f64) -> Node {
    let station = Station::new(fractional(xi0));
    let mut hint = 0.0;
    let state = law.solve(&station, 0.0, &mut hint);
    Node { tau: 0.0, displacement: 0.0, velocity: y_dot0, acceleration: 0.0, state }
}

/// The separation instant within the step `[left, right]` where `Y` goes from positive to
/// non-positive, on the interpolant: the last sign change on a fine scan, then Newton's method
/// on the interpolant (whose derivative is the interpolated velocity) inside that bracket,
/// bisecting whenever a Newton step would leave it.
fn separation_on_interpolant(left: &Node, right: &Node) -> f64 {
    const SCAN: usize = 16;
    let h = right.tau - left.tau;
    let mut lo = left.tau;
    let mut hi = right.tau;
    // The interpolant leaves Y = 0 upwards at an impact node, so scan from the right end for
    // the last point still in contact.
    for j in (0..SCAN).rev() {
        let tau = left.tau + h * j as f64 / SCAN as f64;
        if hermite(left, right, tau).0 > 0.0 || j == 0 {
            lo = tau;
            hi = left.tau + h * (j + 1) as f64 / SCAN as f64;
            break;
        }
    }
    let start = 0.5 * (lo + hi);
    falling_zero(lo, hi, start, |tau| 2.0 * f64::EPSILON * tau.abs(), |tau| hermite(left, right, tau))
}

/// The zero of a function that falls through 0 in `[lo, hi]` (positive before the zero, not
/// after it), by Newton's method from `start`, halving the bracket whenever a step would leave
/// it, until a Newton step is within `round_off(t)`. `value_and_slope(t)` is the function and
/// its derivative; both separation searches (on a step's interpolant, on a node's Taylor
/// polynomial) are this.
fn falling_zero(
    mut lo: f64,
    mut hi: f64,
    start: f64,
    round_off: impl Fn(f64) -> f64,
    mut value_and_slope: impl FnMut(f64) -> (f64, f64),
) -> f64 {
    let mut t = start;
    for _ in 0..200 {
        let (value, slope) = value_and_slope(t);
        if value > 0.0 {
            lo = t;
        } else {
            hi = t;
        }
        let newton = t - value / slope;
        // Converged: a Newton step at round-off. (Checked before the bracket test: the iterate
        // itself has just become one end of the bracket, so the step's target can sit on that
        // end, and halving the bracket from there took ~40 needless evaluations.)
        if value == 0.0 || (newton - t).abs() <= round_off(t) {
            return newton.clamp(lo, hi);
        }
        let next = if newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
        if next == t || next <= lo || next >= hi {
            return next.clamp(lo, hi);
        }
        t = next;
    }
    t
}

/// The adaptive method. `tolerance` is the local relative error per step.
pub fn adaptive(
    law: &ForceLaw,
    xi0: f64,
    v_bar: f64,
    y_dot0: f64,
    tolerance: f64,
    bounds: Bounds,
) -> Result<(Trajectory, Effort), EventError> {
    let mut dynamics = Dynamics::new(law, xi0, v_bar, Stop::TensionOrForce(STAGE_TENSION_TOLERANCE));
    let initial_stiffness = law.linear_stiffness(&Station::new(xi0));
    let period_scale = 1.0 / initial_stiffness.sqrt();
    // Error is measured against the size of the solution, not its instantaneous value: Y is
    // zero at both ends of the contact, where a purely relative test would demand the absurd.
    let mut displacement_scale = y_dot0 * period_scale;
    let mut velocity_scale = y_dot0;

    let mut effort = Effort::default();
    // A default event takes 20–60 steps: room for them up front instead of six reallocations.
    let mut nodes = Vec::with_capacity(64);
    nodes.push(impact_node(law, xi0, y_dot0));
    let mut h = 0.05 * period_scale * (tolerance / 1e-9).powf(0.2);
    let mut next_crossing = 1.0; // the next integer ξ the corner reaches (ξ0 < 1)
    let mut crossing_tau = (next_crossing - xi0) / v_bar;
    let tau_limit = bounds.max_spans / v_bar;
    let mut previous_rejected = false;
    let work_budget = bounds.work_budget();

    loop {
        if effort.accepted_steps + effort.rejected_steps >= bounds.max_steps || dynamics.work >= work_budget {
            return Err(EventError::StepBudgetExceeded {
                steps: bounds.max_steps,
                tau: nodes.last().map_or(0.0, |n| n.tau),
            });
        }
        let start = *nodes.last().expect("the impact node is always present");
        if start.tau >= tau_limit {
            return Err(EventError::DidNotEnd { spans: bounds.max_spans, tau: start.tau });
        }
        let mut landing = start.tau + h >= crossing_tau;
        let mut step = if landing { crossing_tau - start.tau } else { h };
        // Aim at the separation the node's Taylor polynomial predicts, if it comes before the
        // crossing and within a little more than the controller's step (10 %: the error then
        // grows by at most 1.1⁵ over the proposal's, which the safety factor 0.85⁵ = 0.44
        // absorbs). Landing within the closure's reach of `Y = 0` saves the step that would
        // overshoot and the repeated step from its start.
        let horizon = if landing { step } else { SEPARATION_STRETCH * h };
        let aiming = separation_ahead(&start, v_bar, horizon);
        if let Some(length) = aiming {
            step = length;
            landing = false;
        }
        let (mut end, error_y, error_v) = nystrom_step(&mut dynamics, &start, step);
        // The larger of the two scaled components (an RMS norm, as in Hairer's DOPRI5, lets
        // the p → 1 corner of the design space exceed 1e-6 at the default tolerance).
        let error = (error_y.abs() / (tolerance * displacement_scale))
            .max(error_v.abs() / (tolerance * velocity_scale));
        // The step-size factor of the elementary controller, for a rejected step and an
        // accepted one alike (see STEP_SAFETY).
        let proposal = if error.is_finite() { STEP_SAFETY * inverse_fifth_root(error) } else { 0.2 };
        if !error.is_finite() || error > 1.0 {
            effort.rejected_steps += 1;
            h = step * proposal.clamp(0.2, 1.0);
            previous_rejected = true;
            continue;
        }
        effort.accepted_steps += 1;
        effort.error_estimate += error * tolerance;
        if landing {
            end.tau = crossing_tau;
        }
        let closed =
            if aiming.is_some() || end.displacement <= 0.0 { close_separation(&end, step) } else { None };
        if closed.is_some() || end.displacement <= 0.0 {
            let final_node = match closed {
                Some((offset, velocity)) => separation_node(&dynamics, end.tau + offset, velocity),
                None => separate(&mut dynamics, &start, &end, displacement_scale),
            };
            if final_node.tau > tau_limit {
                return Err(EventError::DidNotEnd { spans: bounds.max_spans, tau: tau_limit });
            }
            nodes.push(final_node);
            break;
        }
        displacement_scale = displacement_scale.max(end.displacement.abs());
        velocity_scale = velocity_scale.max(end.velocity.abs());
        dynamics.trend = if landing { None } else { TensionTrend::new(&start, &end, v_bar) };
        nodes.push(end);
        let mut factor = proposal.clamp(0.2, 5.0);
        if previous_rejected {
            factor = factor.min(1.0);
        }
        previous_rejected = false;
        if landing {
            next_crossing += 1.0;
            crossing_tau = (next_crossing - xi0) / v_bar;
            // A step cut short to land on the crossing says little about the step size the
            // solution allows; keep the controller's proposal unless the short step asks more.
            h = h.max(step * factor);
        } else {
            h = step * factor;
        }
    }
    effort.force_evaluations = dynamics.evaluations;
    Ok((Trajectory { law: *law, xi0, v_bar, nodes }, effort))
}

/// How far past the controller's step a step may be stretched to land on the separation.
const SEPARATION_STRETCH: f64 = 1.1;

/// `dA/dτ = −dT̄/dτ = −(∂T̄/∂Y·Y' + ∂T̄/∂ξ·V̄s)` at `node`: the third Taylor coefficient.
/// Nodes of the adaptive method carry `∂T̄/∂ξ` except for the exact guide, whose `∂g/∂ξ` is
/// not computed; there the `Y`-part alone is used (near `Y = 0`, where it matters, `∂T̄/∂ξ` is
/// proportional to `T̄ ≈ 0`).
fn acceleration_rate(node: &Node, v_bar: f64) -> f64 {
    let along_y = node.state.stiffness * node.velocity;
    let along_xi = node.state.force_xi_slope * v_bar;
    -(if along_xi.is_finite() { along_y + along_xi } else { along_y })
}

/// The time from `node` to `Y = 0` on its cubic Taylor polynomial, if the corner is on its way
/// back (`Y > 0`, `Y' < 0`) and gets there within `horizon`.
///
/// The polynomial errs by `Y⁗h⁴/24`, so the landing misses the separation by about
/// `(ωh)⁴·h/24` (`ω²` the tangent stiffness): ~1e-9 of the step on the datum event, well
/// inside what [`close_separation`] closes.
fn separation_ahead(node: &Node, v_bar: f64, horizon: f64) -> Option<f64> {
    let (y, v, a) = (node.displacement, node.velocity, node.acceleration);
    if !(y > 0.0 && v < 0.0 && horizon > 0.0) {
        return None;
    }
    let jerk = acceleration_rate(node, v_bar);
    let taylor = |t: f64| y + t * (v + t * (0.5 * a + t * jerk / 6.0));
    let at_horizon = taylor(horizon);
    if at_horizon.is_nan() || at_horizon > 0.0 {
        return None;
    }
    // A sign change on (0, horizon]; the root is simple (the slope is Y' < 0 there).
    let start = (-y / v).clamp(0.0, horizon);
    let t = falling_zero(
        0.0,
        horizon,
        start,
        |_| 4.0 * f64::EPSILON * horizon,
        |t| (taylor(t), v + t * (a + 0.5 * t * jerk)),
    );
    (t > 0.0 && t <= horizon).then_some(t)
}

/// The remaining time `δ` from `node`, which a step has brought close to `Y = 0`, to the
/// separation, and the velocity there, by the cubic Taylor polynomial of `Y` — if `δ` is so
/// small that the neglected terms cannot matter: `|δ| ≤ 1e-3` of the step just taken and
/// `ω|δ| ≤ 3e-4` (`ω²` the tangent stiffness). The velocity then errs by the `Y⁗δ³/6` term,
/// about `(ωδ)³/6 ≤ 5e-12` of itself.
fn close_separation(node: &Node, step: f64) -> Option<(f64, f64)> {
    let (y, v, a) = (node.displacement, node.velocity, node.acceleration);
    if v.is_nan() || v >= 0.0 {
        return None;
    }
    // Y ≈ 0 here, where ∂T̄/∂ξ ∝ T̄ vanishes: dA/dτ = −(∂T̄/∂Y)·Y'.
    let jerk = -node.state.stiffness * v;
    let mut offset = -y / v;
    for _ in 0..3 {
        let value = y + offset * (v + offset * (0.5 * a + offset * jerk / 6.0));
        let slope = v + offset * (a + 0.5 * offset * jerk);
        offset -= value / slope;
    }
    let omega = node.state.stiffness.max(0.0).sqrt();
    let reach = (1e-3 * step).min(3e-4 / omega);
    (offset.abs() <= reach).then_some((offset, v + offset * (a + 0.5 * offset * jerk)))
}

/// The final node: at the separation the corner is at the guide surface and the force is zero
/// (the state there still has the stiffness and slopes of its position, for the peak search's
/// rates).
fn separation_node(dynamics: &Dynamics, tau: f64, velocity: f64) -> Node {
    let mut hint = 0.0;
    let station = Station::new(fractional(dynamics.xi0 + dynamics.v_bar * tau));
    let rest = dynamics.law.solve(&station, 0.0, &mut hint);
    Node { tau, displacement: 0.0, velocity, acceleration: 0.0, state: rest }
}

/// Final node at the separation: located on the interpolant, then reached by a step of
/// that length from `start`, so that the rebound velocity is the integrator's, not the
/// interpolant's. The step lands within the interpolation error of `Y = 0`; the remaining
/// offset `δ` is closed by Taylor's formula (`Y + Vδ + ½Aδ² = 0`, `V ← V + Aδ`), exact to
/// `O(δ²)` in the velocity. Only if `δ` is not small against the step (an interpolant far
/// off the solution) is the step repeated, with the length corrected by Newton's method.
fn separate(dynamics: &mut Dynamics, start: &Node, overshoot: &Node, displacement_scale: f64) -> Node {
    let mut length = separation_on_interpolant(start, overshoot) - start.tau;
    let mut node = nystrom_step(dynamics, start, length).0;
    let mut velocity = node.velocity;
    for _ in 0..4 {
        if node.displacement.abs() <= 1e-15 * displacement_scale || node.velocity >= 0.0 {
            velocity = node.velocity;
            break;
        }
        let newton = -node.displacement / node.velocity;
        // |δ| ≤ 1e-6 of the step: the neglected ½A'δ² is ~1e-12 of the velocity change
        // over a step, far below the step's own error.
        if newton.abs() <= 1e-6 * length {
            let offset = -node.displacement / (node.velocity + 0.5 * node.acceleration * newton);
            length += offset;
            velocity = node.velocity + node.acceleration * offset;
            break;
        }
        let candidate = length + newton;
        if !(candidate > 0.0 && candidate <= overshoot.tau - start.tau) {
            velocity = node.velocity;
            break;
        }
        length = candidate;
        node = nystrom_step(dynamics, start, length).0;
        velocity = node.velocity;
    }
    separation_node(dynamics, start.tau + length, velocity)
}

/// The thesis' Newmark average-acceleration method (δ = 1/2, α = 1/4) at fixed `time_step`,
/// each step iterated to equilibrium by Newton's method on the tangent stiffness.
pub fn newmark(
    law: &ForceLaw,
    xi0: f64,
    v_bar: f64,
    y_dot0: f64,
    time_step: f64,
    bounds: Bounds,
) -> Result<(Trajectory, Effort), EventError> {
    // Newmark's equilibrium iteration stops on a 1e-14 correction: it needs the force law
    // solved to the full tolerance, or round-off in `T̄` would keep it iterating.
    let mut dynamics = Dynamics::new(law, xi0, v_bar, Stop::Tension(TENSION_TOLERANCE));
    let mut effort = Effort::default();
    let mut nodes = vec![impact_node(law, xi0, y_dot0)];
    let tau_limit = bounds.max_spans / v_bar;
    let dt = time_step;
    let work_budget = bounds.work_budget();
    loop {
        if effort.accepted_steps >= bounds.max_steps || dynamics.work >= work_budget {
            return Err(EventError::StepBudgetExceeded {
                steps: bounds.max_steps,
                tau: nodes.last().map_or(0.0, |n| n.tau),
            });
        }
        let start = *nodes.last().expect("the impact node is always present");
        if start.tau >= tau_limit {
            return Err(EventError::DidNotEnd { spans: bounds.max_spans, tau: start.tau });
        }
        let tau = start.tau + dt;
        // Y₊ = Y + Δτ·V + Δτ²/4·(A + A₊),  A₊ = −T̄(Y₊).  Start from the constant-acceleration
        // predictor and iterate to equilibrium.
        let known = start.displacement + dt * start.velocity + 0.25 * dt * dt * start.acceleration;
        let mut y = known + 0.25 * dt * dt * start.acceleration;
        let instant = dynamics.instant(tau);
        let mut state = dynamics.state_at::<false>(&instant, y);
        for _ in 0..100 {
            if dynamics.work >= work_budget {
                break; // the check at the top of the step loop reports it
            }
            let residual = y - known + 0.25 * dt * dt * state.skip_force;
            let slope = 1.0 + 0.25 * dt * dt * state.stiffness;
            let correction = residual / slope;
            y -= correction;
            state = dynamics.state_at::<false>(&instant, y);
            if correction.abs() <= 1e-14 * y.abs().max(start.displacement.abs()).max(f64::MIN_POSITIVE) {
                break;
            }
        }
        let acceleration = -state.skip_force;
        let velocity = start.velocity + 0.5 * dt * (start.acceleration + acceleration);
        effort.accepted_steps += 1;
        if y <= 0.0 {
            // [3.3.1]: the separation by linear interpolation within the step.
            let fraction = start.displacement / (start.displacement - y);
            if start.tau + fraction * dt > tau_limit {
                return Err(EventError::DidNotEnd { spans: bounds.max_spans, tau: tau_limit });
            }
            let separation = start.tau + fraction * dt;
            let mut hint = 0.0;
            let rest = law.solve(&Station::new(fractional(xi0 + v_bar * separation)), 0.0, &mut hint);
            nodes.push(Node {
                tau: separation,
                displacement: 0.0,
                velocity: start.velocity + fraction * (velocity - start.velocity),
                acceleration: 0.0,
                state: rest,
            });
            break;
        }
        nodes.push(Node { tau, displacement: y, velocity, acceleration, state });
    }
    effort.force_evaluations = dynamics.evaluations;
    Ok((Trajectory { law: *law, xi0, v_bar, nodes }, effort))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A step from a loaded state of a nonlinear, moving load (β > 0, ξ advancing) against
    /// the same step taken as 256 substeps, at step lengths `h` and `h/2`.
    fn local_errors(h: f64) -> [f64; 4] {
        use crate::engine::compliance::GuideSeries;
        let law = ForceLaw { r: 61.66, p: 0.5, beta: 0.0236, series: GuideSeries::Fourier(3) };
        let mut dynamics = Dynamics::new(&law, 0.3, 0.3, Stop::Tension(TENSION_TOLERANCE));
        let state = dynamics.state(0.0, 1.2);
        let start =
            Node { tau: 0.0, displacement: 1.2, velocity: 2.0, acceleration: -state.skip_force, state };
        let (end, error_y, error_v) = nystrom_step(&mut dynamics, &start, h);
        let mut fine = start;
        for _ in 0..256 {
            fine = nystrom_step(&mut dynamics, &fine, h / 256.0).0;
        }
        [
            (end.displacement - fine.displacement).abs(),
            (end.velocity - fine.velocity).abs(),
            error_y.abs(),
            error_v.abs(),
        ]
    }

    /// The step is of sixth order (local error O(h⁷): halving h divides it by ≈ 2⁷ = 128) in
    /// displacement and velocity, and the embedded estimate is that of a fourth-order
    /// solution (O(h⁵): ≈ 32). These are the order conditions of the tableau, checked on the
    /// engine's own equation.
    #[test]
    fn nystrom_step_is_sixth_order_with_a_fourth_order_estimate() {
        // Observed 111, 104, 30.6, 28.6. (At h = 0.2 the step is not yet asymptotic; at
        // h = 0.05 the velocity error of the halved step is at round-off.)
        let (coarse, fine) = (local_errors(0.1), local_errors(0.05));
        let ratios: Vec<f64> = coarse.iter().zip(&fine).map(|(c, f)| c / f).collect();
        assert!(ratios[0] > 100.0 && ratios[0] < 160.0, "displacement: {ratios:?}");
        assert!(ratios[1] > 100.0 && ratios[1] < 160.0, "velocity: {ratios:?}");
        assert!(ratios[2] > 25.0 && ratios[2] < 40.0, "estimate of Y: {ratios:?}");
        assert!(ratios[3] > 25.0 && ratios[3] < 40.0, "estimate of Y': {ratios:?}");
    }

    /// The last stage is evaluated at the new node: its force is the node's acceleration.
    #[test]
    fn last_stage_is_the_new_node() {
        use crate::engine::compliance::GuideSeries;
        let law = ForceLaw { r: 61.66, p: 0.5, beta: 0.0236, series: GuideSeries::Fourier(3) };
        let mut dynamics = Dynamics::new(&law, 0.3, 0.3, Stop::Tension(TENSION_TOLERANCE));
        let state = dynamics.state(0.0, 1.2);
        let start =
            Node { tau: 0.0, displacement: 1.2, velocity: 2.0, acceleration: -state.skip_force, state };
        let h = 0.1;
        let (end, _, _) = nystrom_step(&mut dynamics, &start, h);
        let mut hint = 0.0;
        let at_node = law.solve(&Station::new(0.3 + 0.3 * h), end.displacement, &mut hint);
        assert!((end.acceleration + at_node.skip_force).abs() <= 1e-13 * at_node.skip_force.abs());
        assert_eq!(rkn6::C[rkn6::LAST], 1.0);
    }

    /// The datum event (model.md §9, p = 0.5, ξ0 = 0.5) at the default tolerance: its law,
    /// ξ0, V̄s and trajectory.
    fn datum_event() -> (ForceLaw, f64, f64, Trajectory) {
        use crate::engine::compliance::GuideSeries;
        let law = ForceLaw { r: 61.662763466, p: 0.5, beta: 0.0236, series: GuideSeries::Fourier(3) };
        let (xi0, v_bar) = (0.5, 0.318737819);
        let bounds = Bounds { max_spans: 10.0, max_steps: 200_000 };
        let (trajectory, _) = adaptive(&law, xi0, v_bar, 3.410070497, 6e-8, bounds).unwrap();
        (law, xi0, v_bar, trajectory)
    }

    /// The tension trend of an accepted step predicts the tension a step ahead: raw within
    /// 3e-3 (the cubic's extrapolation error, observed 9.7e-4), and within 1e-4 once
    /// its error coefficient is learnt from a solve inside the new step (observed
    /// 1.4e-5) — what lets the stages' tension solves converge in one evaluation.
    #[test]
    fn tension_trend_extrapolates_a_step_ahead() {
        let (law, xi0, v_bar, trajectory) = datum_event();
        let nodes = trajectory.nodes();
        // Three consecutive nodes in the first span, mid-contact (ξ ≈ 0.64–0.71).
        let (left, right, ahead) = (&nodes[3], &nodes[4], &nodes[5]);
        let mut trend = TensionTrend::new(left, right, v_bar).unwrap();
        let relative = |predicted: f64| (predicted - ahead.state.tension).abs() / ahead.state.tension;
        let at = trend.at(ahead.tau);
        let raw = relative(at.raw(ahead.displacement));
        // A solve at 0.7 of the new step, on the solution, as the third stage would be.
        let tau = right.tau + 0.7 * (ahead.tau - right.tau);
        let (y, _) = hermite(right, ahead, tau);
        let mut hint = 0.0;
        let station = Station::new(fractional(xi0 + v_bar * tau));
        let solved = law.solve(&station, y, &mut hint);
        let inside = trend.at(tau);
        trend.error_coefficient = (solved.tension - inside.raw(y)) * inside.inverse_weight;
        let learnt = relative(at.raw(ahead.displacement) + trend.error_coefficient * at.weight);
        assert!(raw <= 3e-3 && learnt <= 1e-4, "raw {raw:e}, learnt {learnt:e}");
    }

    /// The stage solves stop at `STAGE_TENSION_TOLERANCE` (1e-9 in `q` or in the force, see
    /// [`Stop::TensionOrForce`]): every node of the datum event (each the last stage of its
    /// step) agrees with a full-tolerance solve at its position and displacement to 1e-9 in
    /// the force. Observed 1.7e-10 (3.6e-12 while the stop was on `q` alone). The nodes' `q`,
    /// which the every-step histories report, is held to 1e-8 of itself: where the stop
    /// accepted on the force, the tension may err by more than 1e-9 (observed 3.8e-9, at
    /// ξ = 0.99 with q = 0.08), and 1e-8 is still two orders below anything a history is read
    /// for.
    #[test]
    fn stage_solves_are_within_their_tolerance() {
        let (law, xi0, v_bar, trajectory) = datum_event();
        let (mut worst_force, mut worst_tension): (f64, f64) = (0.0, 0.0);
        for node in &trajectory.nodes()[1..trajectory.nodes().len() - 1] {
            let mut hint = 0.0;
            let station = Station::new(fractional(xi0 + v_bar * node.tau));
            let exact = law.solve(&station, node.displacement, &mut hint);
            let force_error = (node.state.skip_force - exact.skip_force).abs() / exact.skip_force.abs();
            worst_force = worst_force.max(force_error);
            if exact.tension > 0.0 {
                let tension_error = (node.state.tension - exact.tension).abs() / exact.tension;
                worst_tension = worst_tension.max(tension_error);
            }
        }
        assert!(worst_force <= 1e-9, "worst relative force error at a node {worst_force:e}");
        assert!(worst_tension <= 1e-8, "worst relative tension error at a node {worst_tension:e}");
    }

    /// The separation is the interpolant's own zero to round-off, found from either side of a
    /// step that crosses `Y = 0` near its end (as the overshooting last step does) or early.
    #[test]
    fn landing_on_the_separation_matches_the_repeated_step() {
        use crate::engine::compliance::GuideSeries;
        // The datum event, a nearly buckled guide and a linear one, from three positions.
        let cases = [(0.5, 0.0236, 0.5), (0.99, 0.0236, 0.95), (0.9, 0.0, 0.8), (0.0, 0.0236, 0.0)];
        for (p, beta, xi0) in cases {
            let law = ForceLaw { r: 61.662763466, p, beta, series: GuideSeries::Fourier(3) };
            let v_bar = 0.318737819;
            let bounds = Bounds { max_spans: 10.0, max_steps: 200_000 };
            let (trajectory, _) = adaptive(&law, xi0, v_bar, 3.410070497, 6e-8, bounds).unwrap();
            let nodes = trajectory.nodes();
            let (start, last) = (nodes[nodes.len() - 2], nodes[nodes.len() - 1]);
            // The way before the landing: a step past the separation, the zero on its
            // interpolant, the step repeated to it from the same start.
            let mut dynamics = Dynamics::new(&law, xi0, v_bar, Stop::TensionOrForce(STAGE_TENSION_TOLERANCE));
            let overshoot = nystrom_step(&mut dynamics, &start, 1.5 * (last.tau - start.tau)).0;
            assert!(overshoot.displacement < 0.0, "p = {p}: the step should overshoot");
            let scale = nodes.iter().map(|n| n.displacement).fold(0.0, f64::max);
            let reference = separate(&mut dynamics, &start, &overshoot, scale);
            // Both are sixth-order steps of almost the same length from the same node; what
            // separates them is the landing's cubic closure (≤ 5e-12 by its reach) and the
            // stage solves' 1e-9 in the force, which moves a step's end by ~1e-10 of it.
            // (Observed: at most 5e-14.)
            let time_error = (last.tau - reference.tau).abs() / reference.tau;
            let velocity_error = (last.velocity - reference.velocity).abs() / reference.velocity.abs();
            assert!(time_error < 1e-10, "p = {p}, ξ0 = {xi0}: contact time differs by {time_error:e}");
            assert!(
                velocity_error < 1e-10,
                "p = {p}, ξ0 = {xi0}: rebound velocity differs by {velocity_error:e}"
            );
        }
    }

    #[test]
    fn separation_is_the_interpolant_zero() {
        use crate::engine::compliance::GuideSeries;
        // Y = sin τ crosses zero at π, inside each of the steps below. (The state plays no
        // part in the search.)
        let law = ForceLaw { r: 10.0, p: 0.0, beta: 0.0, series: GuideSeries::Fourier(1) };
        let state = impact_node(&law, 0.5, 0.0).state;
        let node = |tau: f64| Node {
            tau,
            displacement: tau.sin(),
            velocity: tau.cos(),
            acceleration: -tau.sin(),
            state,
        };
        for (a, b) in [(3.0, 3.2), (2.5, 3.2), (3.1, 3.5)] {
            let (left, right) = (node(a), node(b));
            let root = separation_on_interpolant(&left, &right);
            let (y, v) = hermite(&left, &right, root);
            // One ulp of τ moves Y by |V|·ε·τ.
            assert!(y.abs() <= 4.0 * f64::EPSILON * root * v.abs(), "[{a}, {b}]: Y({root}) = {y:e}");
            assert!((root - std::f64::consts::PI).abs() < 1e-3, "[{a}, {b}]: {root}");
        }
    }

    /// The controller's `x^(−1/5)` to 1e-7 over its whole range (exactly at powers of 32).
    #[test]
    fn inverse_fifth_root_matches_powf() {
        for k in -100..=100 {
            let x = 10f64.powf(k as f64 / 10.0) * 1.2345;
            let expected = x.clamp(1e-10, 1e10).powf(-0.2);
            assert!((inverse_fifth_root(x) - expected).abs() <= 1e-7 * expected, "x = {x:e}");
        }
        assert!((inverse_fifth_root(32.0) - 0.5).abs() <= 1e-12);
    }
}
