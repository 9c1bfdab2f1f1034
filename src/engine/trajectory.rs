//! The computed contact history: step nodes and the interpolant between them.
//!
//! Every node carries `Y`, `dY/dτ` and `d²Y/dτ² = −T̄`, so each step is spanned by the quintic
//! Hermite polynomial matching all three at both ends. Its error is O(Δτ⁶) — below the
//! integrator's own local error — so peaks, the separation instant and resampled histories
//! read between steps are as accurate as the steps themselves. Steps of the adaptive method
//! never straddle a span crossing (where the force law has a kink in ξ), so the interpolant
//! is only ever asked to follow a smooth solution.

use super::compliance::Station;
use super::force::{ContactState, ForceLaw, TensionPredictor};

/// One accepted step end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Node {
    /// Dimensionless time `τ`.
    pub tau: f64,
    /// Total corner displacement `Y` (positive into the guide).
    pub displacement: f64,
    /// `dY/dτ`.
    pub velocity: f64,
    /// `d²Y/dτ² = −T̄`.
    pub acceleration: f64,
    /// The equilibrium of guide and buntons at this node.
    pub state: ContactState,
}

/// Everything about the system at one instant of the contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Dimensionless time `τ`.
    pub tau: f64,
    /// Position along the guide in spans from the bunton below the impact (whole value).
    pub xi: f64,
    /// Total displacement `Y`.
    pub displacement: f64,
    /// `dY/dτ`.
    pub velocity: f64,
    /// `d²Y/dτ²`.
    pub acceleration: f64,
    /// Skip force `T̄`.
    pub skip_force: f64,
    /// Force on the bunton below the corner's span, `(1−ξ)·T̄` (fractional ξ).
    pub bunton_force_below: f64,
    /// Force on the bunton above, `ξ·T̄`.
    pub bunton_force_above: f64,
    /// Guide bending part of `Y`.
    pub guide_displacement: f64,
    /// Bunton part of `Y`.
    pub bunton_displacement: f64,
    /// Induced tension ratio `q`.
    pub tension: f64,
    /// Bending moment at the load point `M̄`.
    pub bending_moment: f64,
}

impl Sample {
    /// The larger of the two bunton forces at this instant.
    pub fn bunton_force(&self) -> f64 {
        self.bunton_force_below.max(self.bunton_force_above)
    }
}

/// The rates `d/dτ` of a [`Sample`]'s quantities (NaN where the force law gives no
/// ξ-slopes: the exact guide).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rates {
    /// `dY/dτ`.
    pub displacement: f64,
    /// `dT̄/dτ`.
    pub skip_force: f64,
    /// Of the force on the bunton below.
    pub bunton_force_below: f64,
    /// Of the force on the bunton above.
    pub bunton_force_above: f64,
    /// `dM̄/dτ`.
    pub bending_moment: f64,
    /// `dq/dτ`.
    pub tension: f64,
}

/// The nodes of one event and what is needed to evaluate anything between them.
#[derive(Debug, Clone)]
pub struct Trajectory {
    pub(crate) law: ForceLaw,
    pub(crate) xi0: f64,
    pub(crate) v_bar: f64,
    pub(crate) nodes: Vec<Node>,
}

/// Fractional part of a position, `ξ − ⌊ξ⌋`: the guide and bunton relations repeat every span.
#[inline]
pub(crate) fn fractional(xi: f64) -> f64 {
    // Positions are never negative and below ~1e4 spans: truncation is the floor there, and
    // a conversion instead of a library call (`floor` is one on baseline x86-64).
    if (0.0..4.0e15).contains(&xi) {
        xi - (xi as i64) as f64
    } else {
        xi - xi.floor()
    }
}

/// The weights of the quintic Hermite of a step at the fraction `s` of it, for the position:
/// of `y0`, `h·v0`, `h²·a0`, `y1`, `h·v1`, `h²·a1` (left end 0, right end 1).
#[inline(always)]
pub(crate) fn quintic_position_weights(s: f64) -> [f64; 6] {
    let (s2, s3) = (s * s, s * s * s);
    let (s4, s5) = (s3 * s, s3 * s2);
    [
        1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5,
        s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5,
        0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5,
        10.0 * s3 - 15.0 * s4 + 6.0 * s5,
        -4.0 * s3 + 7.0 * s4 - 3.0 * s5,
        0.5 * s3 - s4 + 0.5 * s5,
    ]
}

/// The same for the velocity, `d/ds` of the position weights: of `y0/h`, `v0`, `h·a0`, `v1`,
/// `h·a1` (the weight of `y1/h` is minus the first).
#[inline(always)]
pub(crate) fn quintic_velocity_weights(s: f64) -> [f64; 5] {
    let (s2, s3) = (s * s, s * s * s);
    let s4 = s3 * s;
    [
        -30.0 * s2 + 60.0 * s3 - 30.0 * s4,
        1.0 - 18.0 * s2 + 32.0 * s3 - 15.0 * s4,
        s - 4.5 * s2 + 6.0 * s3 - 2.5 * s4,
        -12.0 * s2 + 28.0 * s3 - 15.0 * s4,
        1.5 * s2 - 4.0 * s3 + 2.5 * s4,
    ]
}

/// Quintic Hermite interpolation of displacement and velocity on one step.
#[inline]
pub(crate) fn hermite(left: &Node, right: &Node, tau: f64) -> (f64, f64) {
    let h = right.tau - left.tau;
    if h <= 0.0 {
        return (right.displacement, right.velocity);
    }
    let s = ((tau - left.tau) / h).clamp(0.0, 1.0);
    let [h0, h1, h2, h3, h4, h5] = quintic_position_weights(s);
    let [d0, d1, d2, d4, d5] = quintic_velocity_weights(s);
    let y = left.displacement * h0
        + h * left.velocity * h1
        + h * h * left.acceleration * h2
        + right.displacement * h3
        + h * right.velocity * h4
        + h * h * right.acceleration * h5;
    let v = (right.displacement - left.displacement) * (-d0) / h
        + left.velocity * d1
        + right.velocity * d4
        + h * (left.acceleration * d2 + right.acceleration * d5);
    (y, v)
}

impl Trajectory {
    /// The step nodes, from the impact (`τ = 0`, `Y = 0`) to the separation (`Y = 0`).
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// Contact time `τ_c`.
    pub fn contact_time(&self) -> f64 {
        self.nodes.last().map_or(0.0, |n| n.tau)
    }

    /// Index `i` of the step `[nodes[i], nodes[i+1]]` holding `tau` (clamped to the contact).
    pub(crate) fn segment_of(&self, tau: f64) -> usize {
        let last = self.nodes.len().saturating_sub(2);
        let upper = self.nodes.partition_point(|n| n.tau <= tau);
        upper.saturating_sub(1).min(last)
    }

    /// The complete state at `tau`, read from step `segment` (the one holding `tau`).
    pub(crate) fn sample_in(&self, segment: usize, tau: f64) -> Sample {
        self.sample_warm(segment, tau, &mut None)
    }

    /// [`Trajectory::sample_in`], with the tension solve warm-started from `warm` — the
    /// tangent plane of a nearby earlier sample, as a peak search or a resampling leaves
    /// them — or, without one, from the step's left node; `warm` is left holding this sample's.
    /// (A search's successive points are far closer to each other than to a node: from the
    /// node the guess errs by ~1e-4 and the solve needs a second evaluation.)
    pub(crate) fn sample_warm(
        &self,
        segment: usize,
        tau: f64,
        warm: &mut Option<TensionPredictor>,
    ) -> Sample {
        let (sample, _) = self.solve_warm(segment, tau, warm);
        sample
    }

    /// [`Trajectory::sample_warm`], with the equilibrium state the sample was built from.
    fn solve_warm(
        &self,
        segment: usize,
        tau: f64,
        warm: &mut Option<TensionPredictor>,
    ) -> (Sample, ContactState) {
        let left = &self.nodes[segment];
        let right = &self.nodes[(segment + 1).min(self.nodes.len() - 1)];
        let (displacement, velocity) = if tau <= left.tau {
            (left.displacement, left.velocity)
        } else if tau >= right.tau {
            (right.displacement, right.velocity)
        } else {
            hermite(left, right, tau)
        };
        // The contact is Y > 0: an interpolant that dips a hair below the surface next to the
        // impact or separation (by the interpolation error) means contact without force, never
        // a tensile contact force.
        let displacement = displacement.max(0.0);
        let xi = self.xi0 + self.v_bar * tau;
        let station = Station::new(fractional(xi));
        let predictor = warm.unwrap_or_else(|| {
            let left_xi = self.xi0 + self.v_bar * left.tau;
            TensionPredictor::new(left.displacement, left_xi, &left.state)
        });
        let mut hint = predictor.predict(displacement, xi);
        let state = self.law.solve(&station, displacement, &mut hint);
        *warm = Some(TensionPredictor::new(displacement, xi, &state));
        (self.sample_from(tau, xi, displacement, velocity, &state), state)
    }

    /// The state at `tau` warm-started like [`Trajectory::sample_warm`], with the rates
    /// `d/dτ` of the summary's quantities there.
    pub(crate) fn state_and_rates_near(
        &self,
        tau: f64,
        warm: &mut Option<TensionPredictor>,
    ) -> (Sample, Rates) {
        let (sample, state) = self.solve_warm(self.segment_of(tau), tau, warm);
        (sample, self.rates(&sample, &state))
    }

    /// The rates of a sample's quantities from its state's slopes, along `Y(τ)` and
    /// `ξ = ξ0 + V̄s·τ`: `dQ/dτ = ∂Q/∂Y·Y' + ∂Q/∂ξ·V̄s`.
    pub(crate) fn rates(&self, sample: &Sample, state: &ContactState) -> Rates {
        let v_bar = self.v_bar;
        let fraction = fractional(sample.xi);
        let force = state.skip_force;
        let force_rate = state.stiffness * sample.velocity + state.force_xi_slope * v_bar;
        // q is even in Y; the ξ-slope of q is 0 where it is not computed, so the force's
        // ξ-slope (NaN there: the exact guide) decides whether the rates are known.
        let tension_rate = if state.force_xi_slope.is_finite() {
            state.tension_slope * sample.velocity * sample.displacement.signum()
                + state.tension_xi_slope * v_bar
        } else {
            f64::NAN
        };
        let [guide_y, guide_xi] = state.guide_displacement_slopes;
        let guide_rate = guide_y * sample.velocity + guide_xi * v_bar;
        // M̄ = ξ(1−ξ)·T̄ + (π²/48)·(p − q)·ȳ_g.
        let moment_rate = (1.0 - 2.0 * fraction) * v_bar * force
            + fraction * (1.0 - fraction) * force_rate
            + std::f64::consts::PI * std::f64::consts::PI / 48.0
                * ((self.law.p - state.tension) * guide_rate - tension_rate * state.guide_displacement);
        Rates {
            displacement: sample.velocity,
            skip_force: force_rate,
            bunton_force_below: -v_bar * force + (1.0 - fraction) * force_rate,
            bunton_force_above: v_bar * force + fraction * force_rate,
            bending_moment: moment_rate,
            tension: tension_rate,
        }
    }

    /// Assembles a sample from a solved state.
    pub(crate) fn sample_from(
        &self,
        tau: f64,
        xi: f64,
        displacement: f64,
        velocity: f64,
        state: &ContactState,
    ) -> Sample {
        let fraction = fractional(xi);
        Sample {
            tau,
            xi,
            displacement,
            velocity,
            acceleration: -state.skip_force,
            skip_force: state.skip_force,
            bunton_force_below: (1.0 - fraction) * state.skip_force,
            bunton_force_above: fraction * state.skip_force,
            guide_displacement: state.guide_displacement,
            bunton_displacement: state.bunton_displacement,
            tension: state.tension,
            bending_moment: self.law.bending_moment(fraction, state),
        }
    }

    /// The interpolated displacement at `tau` (no force solve).
    pub fn displacement_at(&self, tau: f64) -> f64 {
        self.displacement_and_velocity_at(tau).0
    }

    /// The interpolated displacement and velocity at `tau` (no force solve).
    pub(crate) fn displacement_and_velocity_at(&self, tau: f64) -> (f64, f64) {
        let segment = self.segment_of(tau);
        let left = &self.nodes[segment];
        let right = &self.nodes[(segment + 1).min(self.nodes.len() - 1)];
        hermite(left, right, tau)
    }

    /// The state at any `tau` of the contact.
    pub fn state_at(&self, tau: f64) -> Sample {
        self.sample_in(self.segment_of(tau), tau)
    }

    /// The state at node `index`, without interpolation.
    pub fn node_sample(&self, index: usize) -> Sample {
        let node = &self.nodes[index];
        let xi = self.xi0 + self.v_bar * node.tau;
        self.sample_from(node.tau, xi, node.displacement, node.velocity, &node.state)
    }

    /// `points` samples evenly spaced in τ over the whole contact, both ends included.
    pub fn resample(&self, points: usize) -> Vec<Sample> {
        let end = self.contact_time();
        let mut segment = 0;
        let mut warm = None;
        (0..points)
            .map(|j| {
                let tau = if points == 1 { 0.0 } else { end * j as f64 / (points - 1) as f64 };
                while segment + 2 < self.nodes.len() && self.nodes[segment + 1].tau < tau {
                    segment += 1;
                    warm = None; // the node just passed is nearer than the last sample
                }
                self.sample_warm(segment, tau, &mut warm)
            })
            .collect()
    }

    /// One sample per step node.
    pub fn every_step(&self) -> Vec<Sample> {
        (0..self.nodes.len()).map(|i| self.node_sample(i)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::compliance::GuideSeries;
    use crate::engine::force::ContactState;

    fn node(tau: f64) -> Node {
        // y = sin τ: y' = cos τ, y'' = −sin τ.
        Node {
            tau,
            displacement: tau.sin(),
            velocity: tau.cos(),
            acceleration: -tau.sin(),
            state: ContactState {
                skip_force: tau.sin(),
                tension: 0.0,
                guide_displacement: 0.0,
                bunton_displacement: 0.0,
                stiffness: 1.0,
                tension_slope: 0.0,
                tension_xi_slope: 0.0,
                force_xi_slope: 0.0,
                guide_displacement_slopes: [0.0, 0.0],
            },
        }
    }

    /// The quintic Hermite interpolant is sixth-order: halving the step divides the error by
    /// about 2⁶ = 64 (velocity: 2⁵ = 32). We require at least 50 and 25.
    #[test]
    fn hermite_interpolation_is_sixth_order() {
        let error = |h: f64| {
            let (a, b) = (node(0.3), node(0.3 + h));
            let mid = 0.3 + 0.37 * h;
            let (y, v) = hermite(&a, &b, mid);
            ((y - mid.sin()).abs(), (v - mid.cos()).abs())
        };
        let (ey1, ev1) = error(0.4);
        let (ey2, ev2) = error(0.2);
        assert!(ey1 / ey2 > 50.0, "displacement ratio {}", ey1 / ey2);
        assert!(ev1 / ev2 > 25.0, "velocity ratio {}", ev1 / ev2);
    }

    #[test]
    fn segment_lookup_clamps_to_the_contact() {
        let law = ForceLaw { r: 10.0, p: 0.0, beta: 0.0, series: GuideSeries::Fourier(1) };
        let t = Trajectory { law, xi0: 0.2, v_bar: 0.1, nodes: vec![node(0.0), node(0.5), node(1.0)] };
        assert_eq!(t.segment_of(-1.0), 0);
        assert_eq!(t.segment_of(0.25), 0);
        assert_eq!(t.segment_of(0.5), 1);
        assert_eq!(t.segment_of(7.0), 1);
    }
}
