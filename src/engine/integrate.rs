//! Time integration of `d²Y/dτ² + T̄(Y, ξ0 + V̄s·τ) = 0` from the impact to the separation.
//!
//! Two methods (model.md §6):
//!
//! * [`adaptive`] — the Runge–Kutta–Nyström pair RKN6(4)6FM on the second-order equation
//!   itself (five force solves per step), with step-size control on the local error, steps
//!   landing exactly on every span crossing (ξ through an integer, where the force law has a
//!   kink), and the separation `Y = 0` located between steps on the interpolant and then hit
//!   by a final step of exactly the right length. The default: converged answers.
//! * [`newmark`] — the thesis' average-acceleration Newmark at a fixed step, each step iterated
//!   to equilibrium, the separation found by linear interpolation of the step in which `Y`
//!   changes sign. Faithful to UCTSTIFF, accurate to O(Δτ²) only.
//!
//! Both produce a [`Trajectory`]: the nodes with `Y`, `dY/dτ`, `d²Y/dτ²` and the equilibrium
//! state at each. Work is bounded by `max_steps` (every attempted step counts) and by the
//! number of spans the skip may travel in contact.

use super::compliance::{GuideSeries, Station};
use super::force::{ContactState, ForceLaw, TensionPredictor};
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
}

impl<'a> Dynamics<'a> {
    fn new(law: &'a ForceLaw, xi0: f64, v_bar: f64) -> Self {
        Dynamics {
            law,
            xi0,
            v_bar,
            predictor: TensionPredictor::default(),
            evaluations: 0,
            work: 0,
            evaluation_cost: evaluation_cost(law.series),
        }
    }

    #[inline]
    fn state(&mut self, tau: f64, displacement: f64) -> ContactState {
        self.evaluations += 1;
        let xi = self.xi0 + self.v_bar * tau;
        let station = Station::new(fractional(xi));
        let mut hint = self.predictor.predict(displacement, xi);
        let (state, compliance_evaluations) = self.law.solve_counted(&station, displacement, &mut hint);
        self.work += compliance_evaluations as u64 * self.evaluation_cost;
        self.predictor = TensionPredictor::new(displacement, xi, &state);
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
mod rkn6 {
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
const STEP_SAFETY: f64 = 0.85;

/// One Runge–Kutta–Nyström step from `start` of length `h`: the new node and the error
/// estimate of displacement and velocity. The last stage is the new node's acceleration.
fn nystrom_step(dynamics: &mut Dynamics, start: &Node, h: f64) -> (Node, f64, f64) {
    use rkn6::{A, BP, C, E, EP};
    let mut k = [0.0; 6];
    k[0] = start.acceleration;
    let mut state = start.state;
    let mut y = start.displacement;
    for stage in 1..6 {
        let mut sum = 0.0;
        for j in 0..stage {
            sum += A[stage][j] * k[j];
        }
        y = start.displacement + h * (C[stage] * start.velocity + h * sum);
        state = dynamics.state(start.tau + C[stage] * h, y);
        k[stage] = -state.skip_force;
    }
    let (mut dv, mut ey, mut ev) = (0.0, 0.0, 0.0);
    for j in 0..6 {
        dv += BP[j] * k[j];
        ey += E[j] * k[j];
        ev += EP[j] * k[j];
    }
    let node = Node {
        tau: start.tau + h,
        displacement: y,
        velocity: start.velocity + h * dv,
        acceleration: k[5],
        state,
    };
    (node, h * h * ey, h * ev)
}

/// The impact node: no displacement, the impact velocity, no force.
fn impact_node(law: &ForceLaw, y_dot0: f64) -> Node {
    let station = Station::new(0.5);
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
    let mut tau = 0.5 * (lo + hi);
    for _ in 0..200 {
        let (y, v) = hermite(left, right, tau);
        if y > 0.0 {
            lo = tau;
        } else {
            hi = tau;
        }
        let newton = tau - y / v;
        let next = if newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
        if next == tau || next <= lo || next >= hi || (next - tau).abs() <= 2.0 * f64::EPSILON * tau.abs() {
            return next.clamp(lo, hi);
        }
        tau = next;
    }
    tau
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
    let mut dynamics = Dynamics::new(law, xi0, v_bar);
    let initial_stiffness = law.linear_stiffness(&Station::new(xi0));
    let period_scale = 1.0 / initial_stiffness.sqrt();
    // Error is measured against the size of the solution, not its instantaneous value: Y is
    // zero at both ends of the contact, where a purely relative test would demand the absurd.
    let mut displacement_scale = y_dot0 * period_scale;
    let mut velocity_scale = y_dot0;

    let mut effort = Effort::default();
    let mut nodes = vec![impact_node(law, y_dot0)];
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
        let landing = start.tau + h >= crossing_tau;
        let step = if landing { crossing_tau - start.tau } else { h };
        let (mut end, error_y, error_v) = nystrom_step(&mut dynamics, &start, step);
        // The larger of the two scaled components (an RMS norm, as in Hairer's DOPRI5, lets
        // the p → 1 corner of the design space exceed 1e-6 at the default tolerance).
        let error = (error_y.abs() / (tolerance * displacement_scale))
            .max(error_v.abs() / (tolerance * velocity_scale));
        // The step-size factor of the elementary controller, for a rejected step and an
        // accepted one alike (see STEP_SAFETY).
        let proposal = if error.is_finite() { STEP_SAFETY * error.max(1e-10).powf(-0.2) } else { 0.2 };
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
        if end.displacement <= 0.0 {
            let final_node = separate(&mut dynamics, &start, &end, displacement_scale);
            if final_node.tau > tau_limit {
                return Err(EventError::DidNotEnd { spans: bounds.max_spans, tau: tau_limit });
            }
            nodes.push(final_node);
            break;
        }
        displacement_scale = displacement_scale.max(end.displacement.abs());
        velocity_scale = velocity_scale.max(end.velocity.abs());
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
    // At the separation the corner is at the guide surface and the force is zero.
    let mut hint = 0.0;
    let rest = dynamics.law.solve(&Station::new(0.5), 0.0, &mut hint);
    Node { tau: start.tau + length, displacement: 0.0, velocity, acceleration: 0.0, state: rest }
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
    let mut dynamics = Dynamics::new(law, xi0, v_bar);
    let mut effort = Effort::default();
    let mut nodes = vec![impact_node(law, y_dot0)];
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
        let mut state = dynamics.state(tau, y);
        for _ in 0..100 {
            if dynamics.work >= work_budget {
                break; // the check at the top of the step loop reports it
            }
            let residual = y - known + 0.25 * dt * dt * state.skip_force;
            let slope = 1.0 + 0.25 * dt * dt * state.stiffness;
            let correction = residual / slope;
            y -= correction;
            state = dynamics.state(tau, y);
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
            let mut hint = 0.0;
            let rest = law.solve(&Station::new(0.5), 0.0, &mut hint);
            nodes.push(Node {
                tau: start.tau + fraction * dt,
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
        let mut dynamics = Dynamics::new(&law, 0.3, 0.3);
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
        let mut dynamics = Dynamics::new(&law, 0.3, 0.3);
        let state = dynamics.state(0.0, 1.2);
        let start =
            Node { tau: 0.0, displacement: 1.2, velocity: 2.0, acceleration: -state.skip_force, state };
        let h = 0.1;
        let (end, _, _) = nystrom_step(&mut dynamics, &start, h);
        let mut hint = 0.0;
        let at_node = law.solve(&Station::new(0.3 + 0.3 * h), end.displacement, &mut hint);
        assert!((end.acceleration + at_node.skip_force).abs() <= 1e-13 * at_node.skip_force.abs());
        assert_eq!(rkn6::C[5], 1.0);
    }
}
