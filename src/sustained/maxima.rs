//! The maxima of a contact, located between the integrator's nodes from the nodes' rates.
//!
//! A maximum read at the nodes errs by O(Δτ²). Each contact keeps, per span it crosses, its
//! nodes with the values of the five reported quantities — contact force, penetration, the
//! two bunton forces, the bending moment at the plate — and their rates `dQ/dτ`, taken from
//! the force solve the integrator made there anyway (the last stage of every step is the
//! step's end, and is solved with the force law's slopes). Within one span every quantity is
//! smooth along the path, so the single-event engine's searches apply as they are
//! ([`crate::engine::peaks`]): the maximum of the quintic through the best node and its two
//! neighbours' values and rates starts Newton's method on the rate, which one force solve
//! usually settles; Brent's method on the values is the fallback (a quantity without rates —
//! the exact guide's, or a damped contact's force, whose rate needs the plate's
//! acceleration — or a search that does not settle).
//!
//! A maximum at a window's end node (a span crossing, or the contact's start or end) with its
//! rate pointing out of the window is that node's value; pointing in, the hump inside the
//! step next to it is searched by Brent's method.
//!
//! Every hump of the nodes is searched, not only the largest node's (a quantity can have two
//! in one span, the higher inside a long step), except one that cannot reach the maximum
//! already found (see [`Piece::maximum`]).

use super::segment::{FaceKinematics, FaceLoad, Maximum, Segment};
use crate::engine::force::{ContactState, ForceLaw, Stop, TENSION_TOLERANCE};
use crate::engine::peaks::{
    brent_maximum, brent_maximum_seeded, hermite_start, parabola_start, rate_maximum,
};

/// The quantities of a contact whose maxima are reported, as indices of [`Node::values`].
pub(super) const FORCE: usize = 0;
/// `δ`.
pub(super) const PENETRATION: usize = 1;
/// Force on the bunton below the plate's span.
pub(super) const BUNTON_BELOW: usize = 2;
/// Force on the bunton above.
pub(super) const BUNTON_ABOVE: usize = 3;
/// Bending moment at the plate.
pub(super) const BENDING_MOMENT: usize = 4;
/// How many.
pub(super) const QUANTITIES: usize = 5;

/// Relative abscissa tolerance of the searches, of their window.
const SEARCH_TOLERANCE: f64 = 1e-9;

/// One node of a contact on one span: the quantities and their rates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Node {
    /// `τ`.
    pub tau: f64,
    /// The quantities (indexed by [`FORCE`] … [`BENDING_MOMENT`]).
    pub values: [f64; QUANTITIES],
    /// Their rates `dQ/dτ` (NaN where unknown).
    pub rates: [f64; QUANTITIES],
    /// The tension ratio `q`, the warm start of solves nearby.
    pub tension: f64,
}

/// The node of a face with kinematics `k` and its solved `state` (with slopes, see
/// [`ForceLaw::solve_counted`]), hoisted at `v_bar`.
///
/// Rates along the path, as the single-event trajectory's: `dQ/dτ = ∂Q/∂δ·δ' + ∂Q/∂ξ·V̄s`,
/// with the bending moment `M̄ = ξ(1−ξ)·T̄ + (π²/48)·(p − q)·ȳ_g`. A damped contact's force
/// `T̄ + 2ζδ'` has no rate here (it needs `δ''`): NaN, and its searches use Brent's method
/// (at its start too, where the dashpot's force jumps in).
pub(super) fn node(
    law: &ForceLaw,
    dashpot: f64,
    v_bar: f64,
    tau: f64,
    k: FaceKinematics,
    state: &ContactState,
) -> Node {
    let load = FaceLoad::from_state(law, dashpot, k, state);
    let (x, rate) = (k.xi_in_span, k.penetration_rate);
    let force = load.force;
    // The rates inside the contact, at its start and end nodes (δ = 0, where the values are 0)
    // too: undamped, the law's odd continuation is smooth through δ = 0, and its rate there is
    // the one the contact starts (or ends) with. (Engine 0.8.1 took 0 at δ ≤ 0, so a piece
    // whose nodes were all 0 — a short one between a contact's start and a bunton crossing,
    // where the force below is 0 — was never searched, and reported 0.)
    let force_rate =
        if dashpot == 0.0 { state.stiffness * rate + state.force_xi_slope * v_bar } else { f64::NAN };
    let tension_rate = state.tension_slope * rate * k.penetration.signum() + state.tension_xi_slope * v_bar;
    let [guide_y, guide_xi] = state.guide_displacement_slopes;
    let guide_rate = guide_y * rate + guide_xi * v_bar;
    let moment_rate = (1.0 - 2.0 * x) * v_bar * force
        + x * (1.0 - x) * force_rate
        + std::f64::consts::PI * std::f64::consts::PI / 48.0
            * ((law.p - state.tension) * guide_rate - tension_rate * state.guide_displacement);
    Node {
        tau,
        values: [force, k.penetration, load.bunton_below, load.bunton_above, load.bending_moment],
        rates: [
            force_rate,
            rate,
            -v_bar * force + (1.0 - x) * force_rate,
            v_bar * force + x * force_rate,
            moment_rate,
        ],
        tension: state.tension,
    }
}

/// A face along one span of a contact: its nodes and the steps between them.
pub(super) struct Piece<'a> {
    /// `nodes[i]` and `nodes[i + 1]` are the ends of `segments[i]`.
    pub nodes: &'a [Node],
    pub segments: &'a [Segment],
    /// The face's kinematics on the piece's span at `τ`, from the plates' `y` and `v`.
    pub kinematics: &'a dyn Fn(f64, [f64; 2], [f64; 2]) -> FaceKinematics,
    pub law: &'a ForceLaw,
    pub dashpot: f64,
    pub v_bar: f64,
}

impl Piece<'_> {
    /// The node at `tau` between the nodes, by a force solve (with slopes) warm-started at
    /// `tension`.
    fn node_at(&self, tau: f64, tension: &mut f64, solves: &mut usize) -> Node {
        let i = self.segments.partition_point(|s| s.tau[1] < tau).min(self.segments.len() - 1);
        let (y, v) = self.segments[i].state_at(tau);
        let k = (self.kinematics)(tau, y, v);
        let station = crate::engine::compliance::Station::new(k.xi_in_span);
        let (state, _) = self.law.solve_counted::<true>(
            &station,
            k.penetration,
            tension,
            Stop::Tension(TENSION_TOLERANCE),
        );
        *solves += 1;
        node(self.law, self.dashpot, self.v_bar, tau, k, &state)
    }

    /// The penetration and its rate at `tau` (no solve: it is the plates' motion).
    fn penetration_at(&self, tau: f64) -> (f64, f64) {
        let i = self.segments.partition_point(|s| s.tau[1] < tau).min(self.segments.len() - 1);
        let (y, v) = self.segments[i].state_at(tau);
        let k = (self.kinematics)(tau, y, v);
        (k.penetration, k.penetration_rate)
    }

    /// The maxima of every quantity over the piece; `solves` counts the force solves.
    pub fn maxima(&self, solves: &mut usize) -> [Maximum; QUANTITIES] {
        std::array::from_fn(|quantity| self.maximum(quantity, solves))
    }

    /// The maximum of `quantity` over the piece: the largest of its humps'.
    ///
    /// Every node at least as large as its neighbours (an end node: as its one neighbour) is a
    /// hump's, searched around that node (see [`Piece::hump`]), not only the largest node's: a
    /// quantity with two humps in one span can have its higher one inside a long step whose end
    /// nodes are both below the other hump's best node (engine 0.8.1 searched the largest node's
    /// alone, and reported a contact's force 3 % low). A piece with one hump has one such node,
    /// the largest, and gets the search it always had.
    fn maximum(&self, quantity: usize, solves: &mut usize) -> Maximum {
        let nodes = self.nodes;
        let last = nodes.len() - 1;
        let value = |i: usize| nodes[i].values[quantity];
        // The largest node (the first of equals).
        let mut best = 0;
        for i in 1..=last {
            if value(i) > value(best) {
                best = i;
            }
        }
        let mut found = self.hump(quantity, best, solves);
        // The steps a hump's search spans (an interior node's window, an end node's step):
        // two end nodes of a one-step piece, or two neighbouring nodes of equal value, share
        // one, searched once.
        let steps_of = |i: usize| {
            if i == 0 {
                (0, 0)
            } else if i == last {
                (last - 1, last - 1)
            } else {
                (i - 1, i)
            }
        };
        let mut searched = vec![steps_of(best)];
        for i in (0..=last).filter(|&i| i != best) {
            let rises_to = i == 0 || value(i) >= value(i - 1);
            let falls_from = i == last || value(i) >= value(i + 1);
            let (first, second) = steps_of(i);
            let covered = |step: usize| searched.iter().any(|&(a, b)| a == step || b == step);
            if !(rises_to && falls_from) || (covered(first) && covered(second)) {
                continue;
            }
            // A hump that cannot reach the maximum found is not searched: across its window
            // (the node's steps) the quantity rises from its nodes by less than the window's
            // length times the largest of their rates — twice the rise of a parabola with those
            // rates, a margin for a rate that grows inside a step. (An unknown rate, NaN, is
            // searched.)
            let window = [i.saturating_sub(1), i, (i + 1).min(last)];
            let reach = (nodes[window[2]].tau - nodes[window[0]].tau)
                * window.iter().map(|&w| nodes[w].rates[quantity].abs()).fold(0.0, f64::max);
            let highest = window.iter().map(|&w| value(w)).fold(f64::NEG_INFINITY, f64::max);
            if !reach.is_nan() && highest + reach < found.value {
                continue;
            }
            searched.push((first, second));
            let other = self.hump(quantity, i, solves);
            if other.value > found.value {
                found = other;
            }
        }
        found
    }

    /// The maximum of `quantity` on the hump at node `at`: the node's value, or the search's
    /// between its neighbours if larger.
    fn hump(&self, quantity: usize, at: usize, solves: &mut usize) -> Maximum {
        let nodes = self.nodes;
        let last = nodes.len() - 1;
        let best = at;
        let at_node = Maximum { value: nodes[best].values[quantity], tau: nodes[best].tau };
        if last == 0 {
            return at_node;
        }
        let mut tension = nodes[best].tension;
        let mut evaluate = |tau: f64| {
            if quantity == PENETRATION {
                self.penetration_at(tau)
            } else {
                let n = self.node_at(tau, &mut tension, solves);
                (n.values[quantity], n.rates[quantity])
            }
        };
        let found = if best > 0 && best < last {
            let window = [best - 1, best, best + 1];
            let (lo, hi) = (nodes[best - 1].tau, nodes[best + 1].tau);
            let tolerance = SEARCH_TOLERANCE * (hi - lo);
            let seed = window.map(|i| (nodes[i].tau, nodes[i].values[quantity]));
            let start = hermite_start(
                window.map(|i| (nodes[i].tau, nodes[i].values[quantity], nodes[i].rates[quantity])),
                lo,
                hi,
            )
            .or_else(|| parabola_start(seed, lo, hi));
            start
                .and_then(|start| rate_maximum(lo, hi, tolerance, start, &mut evaluate))
                .unwrap_or_else(|| brent_maximum_seeded(lo, hi, tolerance, seed, |tau| evaluate(tau).0))
        } else {
            // An end node: its rate says whether the quantity still rises into the step next
            // to it (a hump inside that step) or falls away from the window's end.
            let rate = nodes[best].rates[quantity];
            let step = if best == 0 { 0 } else { last - 1 };
            // (An unknown rate, NaN, counts as rising: the step is searched.)
            let falls_away = if best == 0 { rate <= 0.0 } else { rate >= 0.0 };
            if falls_away {
                return at_node;
            }
            let (lo, hi) = (nodes[step].tau, nodes[step + 1].tau);
            brent_maximum(lo, hi, SEARCH_TOLERANCE * (hi - lo), |tau| evaluate(tau).0)
        };
        if found.1 >= at_node.value {
            Maximum { value: found.1, tau: found.0 }
        } else {
            at_node
        }
    }
}
