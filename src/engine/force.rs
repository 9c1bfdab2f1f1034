//! The contact force law `T̄(Y, ξ)` of guide plus buntons: the scalar tension reduction.
//!
//! For a total corner displacement `Y` at position `ξ` the unknowns are the skip force `T̄`
//! and the induced tension ratio `q`. Model.md §4: `Y = T̄·(c_b + g(q))` and `q = β·T̄²·h(q)`.
//! Eliminating `T̄` leaves one equation in `q`,
//!
//! ```text
//! F(q) = q − β·Y²·h(q) / (c_b + g(q))² = 0,    q ≥ 0,
//! ```
//!
//! with `F(0) ≤ 0` and `F → +∞` as `q → ∞`; by convexity of the potential energy (p < 1) its
//! root is unique. It is solved by Newton's method inside a bracket that bisection falls back
//! on, so the solve cannot diverge whatever the warm start. Each iteration costs one O(N)
//! compliance evaluation instead of the thesis' N×N Gaussian elimination.
//!
//! The law is extended to `Y < 0` as an odd function (`T̄(−Y) = −T̄(Y)`, `q` even). The
//! strain energy is even in `Y`, so this is its analytic continuation: the integrator can step
//! smoothly through the separation `Y = 0` and locate it accurately. The physical force is
//! never tensile; the event ends at the crossing.

use super::compliance::{
    fourier_fixed, with_fixed_terms, Compliance, GuideSeries, Station, PI4_OVER_NINETY_SIX,
};
use super::lanes::{Lane, Pair};

/// A guide-plus-bunton system at fixed dimensionless parameters.
#[derive(Debug, Clone, Copy)]
pub struct ForceLaw {
    /// Bunton-to-guide stiffness ratio `r`.
    pub r: f64,
    /// Axial compression ratio `p` (< 1).
    pub p: f64,
    /// `β = 1/(4(1+2k̄))`, or 0 without axial springs.
    pub beta: f64,
    /// Representation of the guide's deflected shape.
    pub series: GuideSeries,
}

/// The static equilibrium of the guide and buntons under the skip corner (or two of them side
/// by side, see [`ForceLaw::solve_pair`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactState<L = f64> {
    /// Skip (contact) force `T̄`.
    pub skip_force: L,
    /// Induced axial tension as a fraction of the Euler load, `q = N/P_cr`.
    pub tension: L,
    /// Guide bending part of the displacement, `ȳ_g = T̄·g`.
    pub guide_displacement: L,
    /// Bunton (rigid-body) part of the displacement, `ȳ_b = T̄·c_b`.
    pub bunton_displacement: L,
    /// Tangent stiffness `dT̄/dY` at fixed `ξ` (used by Newmark's equilibrium iteration).
    pub stiffness: L,
    /// `dq/d|Y|` at fixed `ξ`: lets a caller predict the tension of a nearby solve.
    pub tension_slope: L,
    /// `dq/dξ` at fixed `Y` (0 where not computed: the exact guide, no tension): with
    /// `tension_slope`, the tangent plane of `q(|Y|, ξ)` a [`TensionPredictor`] extrapolates.
    /// Good to ~1e-5 relative (it is taken one Halley step before the root): a warm start,
    /// not a result.
    pub tension_xi_slope: L,
    /// `∂T̄/∂ξ` at fixed `Y`; NaN for the exact guide, whose `∂g/∂ξ` is not computed, and in
    /// the integrators' stage states ([`ForceLaw::solve_counted`] leaves it out there; the
    /// adaptive method's nodes have it). With
    /// `stiffness` it gives the rate `dT̄/dτ` along a trajectory, which the peak search
    /// follows to the maxima. Like `tension_xi_slope` good to ~1e-5 relative, which is far
    /// more than a peak search needs (see the test `position_slopes_match_finite_differences`).
    pub force_xi_slope: L,
    /// `∂ȳ_g/∂Y` and `∂ȳ_g/∂ξ` of the guide displacement (NaN where `force_xi_slope` is), for the
    /// rate of the bending moment.
    pub guide_displacement_slopes: [L; 2],
}

impl ContactState<Pair> {
    /// The two equilibria of a pair.
    #[inline(always)]
    fn lanes(self) -> [ContactState; 2] {
        let [skip_force, tension] = [self.skip_force.lanes(), self.tension.lanes()];
        let [guide_displacement, bunton_displacement] =
            [self.guide_displacement.lanes(), self.bunton_displacement.lanes()];
        let [stiffness, tension_slope] = [self.stiffness.lanes(), self.tension_slope.lanes()];
        let [tension_xi_slope, force_xi_slope] = [self.tension_xi_slope.lanes(), self.force_xi_slope.lanes()];
        let [slope_y, slope_xi] =
            [self.guide_displacement_slopes[0].lanes(), self.guide_displacement_slopes[1].lanes()];
        let lane = |i: usize| ContactState {
            skip_force: skip_force[i],
            tension: tension[i],
            guide_displacement: guide_displacement[i],
            bunton_displacement: bunton_displacement[i],
            stiffness: stiffness[i],
            tension_slope: tension_slope[i],
            tension_xi_slope: tension_xi_slope[i],
            force_xi_slope: force_xi_slope[i],
            guide_displacement_slopes: [slope_y[i], slope_xi[i]],
        };
        [lane(0), lane(1)]
    }
}

/// A solved state remembered for predicting the tension of the next solve nearby.
///
/// The tension solve converges in one evaluation when its start is within ~1e-5 of the root
/// (see [`ForceLaw::solve`]), so the warm start matters more than anything else in the force
/// law. `q` grows like `Y²` at small `Y`, and the load moves along the guide between two
/// solves, so the prediction extrapolates `ψ = q/Y²` along both `|Y|` and `ξ`:
/// `q ≈ Y²·(ψ₀ + ∂ψ/∂|Y|·Δ|Y| + ∂ψ/∂ξ·Δξ)`, exact for the leading `q ∝ Y²` behaviour.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TensionPredictor {
    displacement: f64,
    /// `1/displacement` (0 when it is 0), so that a prediction multiplies: the division then
    /// happens after a solve, off the chain of dependent operations the next solve waits on.
    inverse_displacement: f64,
    xi: f64,
    tension: f64,
    slope_displacement: f64,
    slope_xi: f64,
}

impl TensionPredictor {
    /// Remembers `state`, solved at displacement `y` and position `xi` (unwrapped: whole
    /// spans included, so that a step across a bunton does not look like a jump of −1).
    #[inline]
    pub fn new(y: f64, xi: f64, state: &ContactState) -> Self {
        let displacement = y.abs();
        TensionPredictor {
            displacement,
            inverse_displacement: if displacement > 0.0 { 1.0 / displacement } else { 0.0 },
            xi,
            tension: state.tension,
            slope_displacement: state.tension_slope,
            slope_xi: state.tension_xi_slope,
        }
    }

    /// A prediction of `tension` wherever it is asked (a warm start known otherwise, e.g. from
    /// a Taylor series of the tension along the path).
    #[inline]
    pub fn constant(tension: f64) -> Self {
        TensionPredictor { tension, ..TensionPredictor::default() }
    }

    /// The predicted tension at displacement `y`, position `xi`: a non-negative warm start.
    #[inline]
    pub fn predict(&self, y: f64, xi: f64) -> f64 {
        if !(self.displacement > 0.0 && self.tension > 0.0) {
            return self.tension.max(0.0);
        }
        let ratio = y.abs() * self.inverse_displacement;
        let along_y = (self.slope_displacement * self.displacement - 2.0 * self.tension) * (ratio - 1.0);
        let along_xi = self.slope_xi * (xi - self.xi);
        let guess = ratio * ratio * (self.tension + along_y + along_xi);
        if guess > 0.0 && guess.is_finite() {
            guess
        } else {
            self.tension
        }
    }
}

/// `β` of model.md §4 from `k̄` (`None`: no axial springs, β = 0).
pub fn beta_from_k_bar(k_bar: Option<f64>) -> f64 {
    match k_bar {
        Some(k) => 1.0 / (4.0 * (1.0 + 2.0 * k)),
        None => 0.0,
    }
}

/// Bunton compliance `c_b(ξ) = (ξ² + (1−ξ)²)/r` of the rigid span on two bunton springs.
#[inline]
pub fn bunton_compliance(xi: f64, r: f64) -> f64 {
    bunton_compliance_of(xi, r)
}

/// [`bunton_compliance`] over [`Lane`].
#[inline(always)]
fn bunton_compliance_of<L: Lane>(xi: L, r: L) -> L {
    let one = L::splat(1.0);
    (xi * xi + (one - xi) * (one - xi)) / r
}

/// One evaluation of the tension equation `F(q)` and what the iteration needs of it.
#[derive(Clone, Copy)]
struct Evaluation<L = f64> {
    residual: L,
    slope: L,
    curvature: L,
    compliance: Compliance<L>,
    /// `1/(c_b + g)`.
    inv_total: L,
    fixed_point: L,
}

/// The solved tension equation: `q` with the compliance, `1/(c_b + g)` and `1/F'` there.
struct Tension<L = f64> {
    q: L,
    compliance: Compliance<L>,
    inv_total: L,
    inv_slope: L,
    /// Compliance evaluations the solve took (work accounting).
    evaluations: usize,
}

/// A step of the tension iteration from one evaluation (see [`ForceLaw::tension_step`]).
struct TensionStep<L = f64> {
    candidate: L,
    /// The step's error bound times `d²` (`d = q + 1 − p`), and `d²`.
    error_bound_times_gap2: L,
    gap2: L,
    /// `1/F'` at the evaluation.
    inv_slope: L,
}

/// Whether the step to `q` from `evaluation` meets `stop`.
#[inline(always)]
fn tension_converged<L: Lane>(
    stop: Stop,
    evaluation: &Evaluation<L>,
    step: &TensionStep<L>,
    q: L,
) -> L::Mask {
    match stop {
        Stop::Tension(tolerance) => step.error_bound_times_gap2.le(L::splat(tolerance) * q * step.gap2),
        Stop::TensionOrForce(tolerance) => {
            // δT̄/T̄ = sensitivity·δq; within tolerance of q or of 1/sensitivity.
            let sensitivity = L::splat(PI4_OVER_NINETY_SIX) * evaluation.compliance.h * evaluation.inv_total;
            (step.error_bound_times_gap2 * sensitivity)
                .le(L::splat(tolerance) * (q * sensitivity).max(L::splat(1.0)) * step.gap2)
        }
    }
}

/// `F(q)` with its first two derivatives and what the step needs of the compliance `c` there
/// (`F(q) = q − β·Y²·h/(c_b + g)²`, `beta_y2 = β·Y²`).
#[inline(always)]
fn evaluate<L: Lane>(c: Compliance<L>, c_b: L, beta_y2: L, q: L) -> Evaluation<L> {
    let splat = L::splat;
    let inv = splat(1.0) / (c_b + c.g);
    let inv2 = inv * inv;
    let phi = c.h * inv2;
    let fixed_point = beta_y2 * phi;
    let residual = q - fixed_point;
    // φ = h/C², C = c_b + g, with g' = −(π⁴/96)·h and g'' = −(π⁴/96)·h':
    // φ'  = h'/C² − 2h·g'/C³,
    // φ'' = h''/C² − 4h'·g'/C³ − 2h·g''/C³ + 6h·g'²/C⁴.
    let dg = -c.h * splat(PI4_OVER_NINETY_SIX);
    let d2g = -c.dh_dq * splat(PI4_OVER_NINETY_SIX);
    let inv3 = inv2 * inv;
    let dphi = c.dh_dq * inv2 - splat(2.0) * c.h * dg * inv3;
    let d2phi = c.d2h_dq2 * inv2 - (splat(4.0) * c.dh_dq * dg + splat(2.0) * c.h * d2g) * inv3
        + splat(6.0) * c.h * dg * dg * inv3 * inv;
    let slope = splat(1.0) - beta_y2 * dphi;
    let curvature = -beta_y2 * d2phi; // NaN for the exact guide: Newton steps then
    Evaluation { residual, slope, curvature, compliance: c, inv_total: inv, fixed_point }
}

/// The Halley step from an evaluation at `q` with a finite `F''`, with its error bound;
/// `singularity_gap` is `1 − p`.
#[inline(always)]
fn halley_step<L: Lane>(evaluation: &Evaluation<L>, q: L, singularity_gap: L) -> TensionStep<L> {
    let Evaluation { residual, slope, curvature, .. } = *evaluation;
    let splat = L::splat;
    let inv_slope = splat(1.0) / slope;
    let newton_step = -residual * inv_slope;
    // Halley: δ = δ_N/(1 + x), x = δ_N·F''/(2F'), written −2FF'/(2F'² − FF'') so
    // that the next point waits on one division, not on 1/F' and then the
    // products (1/F' and x, for the error bound, are computed beside it).
    let x = splat(0.5) * newton_step * curvature * inv_slope;
    let step = splat(-2.0) * residual * slope / (splat(2.0) * slope * slope - residual * curvature);
    // The bound times d² (d = q + 1 − p > 0), so that no division waits on the step.
    let gap = q + singularity_gap;
    let bound_times_gap2 = (x * x * gap * gap + newton_step * newton_step) * newton_step.abs();
    TensionStep { candidate: q + step, error_bound_times_gap2: bound_times_gap2, gap2: gap * gap, inv_slope }
}

/// The converged step `change` to `q`, accepted with a second-order Taylor update of g, h and
/// 1/(c_b + g) instead of one more evaluation: their error is then O(δ³), the order of the
/// step's own error. (1/F' is first-order only: it feeds derivatives, the tangent stiffness
/// and the predictor's slopes, never the force.)
#[inline(always)]
fn accept_tension<L: Lane>(
    evaluation: &Evaluation<L>,
    step: &TensionStep<L>,
    change: L,
    q: L,
    evaluations: usize,
) -> Tension<L> {
    let Evaluation { curvature, compliance: c, inv_total, .. } = *evaluation;
    let splat = L::splat;
    let half_step2 = splat(0.5) * change * change;
    let dg = splat(-PI4_OVER_NINETY_SIX) * (c.h * change + c.dh_dq * half_step2);
    // (The exact guide has no h'': its Newton steps stop only once δ² is negligible.)
    let curvature_term = L::select(c.d2h_dq2.is_finite(), c.d2h_dq2 * half_step2, splat(0.0));
    let dh = c.dh_dq * change + curvature_term;
    let corrected = Compliance { g: c.g + dg, h: c.h + dh, ..c };
    let relative_change = dg * inv_total;
    let slope_change = L::select(curvature.is_finite(), curvature * change, splat(0.0));
    Tension {
        q,
        compliance: corrected,
        inv_total: inv_total * (splat(1.0) - relative_change + relative_change * relative_change),
        inv_slope: step.inv_slope * (splat(1.0) - slope_change * step.inv_slope),
        evaluations,
    }
}

/// The largest number of tension iterations. From a predicted start one or two suffice;
/// bisection on the bracket needs at most ~1100 halvings of the whole f64 range, so this bound
/// is never the one that stops a healthy solve, only a guard against an infinite loop.
const MAX_TENSION_ITERATIONS: usize = 1200;

/// Error in `q`, relative to `q`, at which a solve stops. Far below anything the integrator
/// can see (its local tolerance is ~1e-8), yet three orders above the 1e-10 agreement with the
/// thesis' N×N Newton that the tests demand.
pub(crate) const TENSION_TOLERANCE: f64 = 1e-13;

/// The looser stop for the adaptive method's stage solves. A stage force that errs by
/// `ε·T̄` moves the step's end by about `h²·ε·T̄ ≤ h²K·ε·Y` (`K` the tangent stiffness,
/// `h²K ≲ 0.05` at the steps the error control takes), so `ε ~ 1e-9` is ~1e-10 of `Y` — nearly
/// three orders below the local tolerance (6e-8). From the trend's warm start (1e-3 to 1e-7
/// of `q`) one Halley step then always suffices where 1e-13 needed a second for one solve in
/// four (41 of the datum event's 160).
pub(crate) const STAGE_TENSION_TOLERANCE: f64 = 1e-9;

/// Where a tension solve stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stop {
    /// Once `q` is within this fraction of itself: every solve whose state is reported
    /// (`TENSION_TOLERANCE`).
    Tension(f64),
    /// Once `q` or the force is within this fraction of itself, whichever comes first: the
    /// adaptive method's stages (`STAGE_TENSION_TOLERANCE`), which only pass their force on.
    ///
    /// The force depends on `q` through `g(q)` alone, `δT̄/T̄ = (π⁴/96)·h·δq/(c_b + g)`, and
    /// near a bunton, where `q` falls to 1e-5 within a few steps while `h ~ g ~ (1−ξ)²`
    /// vanishes, the force no longer sees an error the tension solve would still iterate on
    /// (its relative error needs 1e-9 of a `q` the trend predicts poorly there). On the datum
    /// event this leaves 3 of 155 stage solves with a second evaluation instead of 13.
    /// The stage states' own `q` is then within 1e-9 of itself or of `(c_b + g)/(π⁴h/96)`:
    /// they feed the next warm starts and, at the nodes, the every-step histories, where the
    /// datum event's `q` stays within 4e-9 of itself (the test
    /// `stage_solves_are_within_their_tolerance`).
    TensionOrForce(f64),
}

impl ForceLaw {
    /// Linear stiffness (β = 0, q = 0) at `station`: the first guess of any solve and the
    /// stiffness of the initial impact.
    pub fn linear_stiffness(&self, station: &Station) -> f64 {
        let c_b = bunton_compliance(station.xi, self.r);
        let c = self.series.compliance(station, self.p, 0.0);
        1.0 / (c_b + c.g)
    }

    /// `dc_b/dξ = (4ξ − 2)/r`.
    #[inline]
    fn bunton_compliance_slope(&self, xi: f64) -> f64 {
        (4.0 * xi - 2.0) / self.r
    }

    /// Equilibrium at displacement `y` (any sign) at `station`.
    ///
    /// `tension_hint` is a warm start for `q` (a [`TensionPredictor`]'s is ideal); it is
    /// updated with the solution. Any finite non-negative hint is safe.
    #[inline]
    pub fn solve(&self, station: &Station, y: f64, tension_hint: &mut f64) -> ContactState {
        self.solve_counted::<true>(station, y, tension_hint, Stop::Tension(TENSION_TOLERANCE)).0
    }

    /// [`ForceLaw::solve`] for the integrators, iterated until `stop` (see [`Stop`]): with the
    /// number of compliance
    /// evaluations it took (each one a sum over the guide's terms), which they count against
    /// their work budget, and with `force_xi_slope` and `guide_displacement_slopes` only if
    /// `POSITION_SLOPES` (NaN otherwise). Only the peak search needs those, at the step nodes
    /// and its own points: computing them in every stage cost ~6 % of a Newmark event.
    #[inline(always)]
    pub fn solve_counted<const POSITION_SLOPES: bool>(
        &self,
        station: &Station,
        y: f64,
        tension_hint: &mut f64,
        stop: Stop,
    ) -> (ContactState, usize) {
        let magnitude = y.abs();
        let c_b = bunton_compliance(station.xi, self.r);
        if self.beta == 0.0 || magnitude == 0.0 {
            let c = self.series.compliance(station, self.p, 0.0);
            let stiffness = 1.0 / (c_b + c.g);
            let force = y * stiffness;
            // T = Y/(c_b + g): ∂T/∂ξ = −T·(c_b' + g_ξ)/(c_b + g).
            let force_xi_slope = if POSITION_SLOPES {
                -force * stiffness * (self.bunton_compliance_slope(station.xi) + c.dg_dxi)
            } else {
                f64::NAN
            };
            let state = ContactState {
                skip_force: force,
                tension: 0.0,
                guide_displacement: force * c.g,
                bunton_displacement: force * c_b,
                stiffness,
                tension_slope: 0.0,
                tension_xi_slope: 0.0,
                force_xi_slope,
                guide_displacement_slopes: if POSITION_SLOPES {
                    [stiffness * c.g, force_xi_slope * c.g + force * c.dg_dxi]
                } else {
                    [f64::NAN; 2]
                },
            };
            return (state, 1);
        }
        let tension = self.solve_tension(station, c_b, magnitude, *tension_hint, stop);
        *tension_hint = tension.q;
        let evaluations = tension.evaluations;
        (self.contact_state::<f64, POSITION_SLOPES>(station.xi, c_b, y, tension), evaluations)
    }

    /// The equilibrium at displacement `y` (magnitude `|y| > 0`) and position `xi` (`c_b` its
    /// bunton compliance) from its solved tension: the force and the derivatives the
    /// integrators and the peak search read.
    #[inline(always)]
    fn contact_state<L: Lane, const POSITION_SLOPES: bool>(
        &self,
        xi: L,
        c_b: L,
        y: L,
        tension: Tension<L>,
    ) -> ContactState<L> {
        let splat = L::splat;
        let Tension { q, compliance: c, inv_total, inv_slope, .. } = tension;
        let magnitude = y.abs();
        let force_magnitude = magnitude * inv_total;
        // dT/dY = [1 − T·g'(q)·q'(Y)] / (c_b + g), with g' = −(π⁴/96)·h and
        // q'(Y) = 2βYφ / F'(q), φ = h/(c_b+g)².
        let beta_y_inv2 = splat(self.beta) * magnitude * inv_total * inv_total;
        let dq_dy = splat(2.0) * beta_y_inv2 * c.h * inv_slope;
        let dg_dq = -c.h * splat(PI4_OVER_NINETY_SIX);
        let stiffness = (splat(1.0) - force_magnitude * dg_dq * dq_dy) * inv_total;
        // q'(ξ) = −F_ξ/F' with F_ξ = −βY²·∂φ/∂ξ, ∂φ/∂ξ = [h_ξ − 2h·(c_b' + g_ξ)/(c_b+g)]/(c_b+g)².
        let dc_b_dxi = (splat(4.0) * xi - splat(2.0)) / splat(self.r);
        let dphi_dxi_scaled = c.dh_dxi - splat(2.0) * c.h * (dc_b_dxi + c.dg_dxi) * inv_total;
        let dq_dxi = beta_y_inv2 * magnitude * dphi_dxi_scaled * inv_slope;
        let force = force_magnitude.copysign(y);
        // The total ξ-derivative of g at fixed Y (through q as well), and with it
        // ∂T/∂ξ = −T·(c_b' + dg/dξ)/(c_b + g); ȳ_g = T·g.
        let dg_dxi_total = c.dg_dxi + dg_dq * dq_dxi;
        let force_xi_slope =
            if POSITION_SLOPES { -force * inv_total * (dc_b_dxi + dg_dxi_total) } else { splat(f64::NAN) };
        // (y ≠ 0, so its sign is y.signum())
        let dg_dy = dg_dq * dq_dy * splat(1.0).copysign(y);
        ContactState {
            skip_force: force,
            tension: q,
            guide_displacement: force * c.g,
            bunton_displacement: force * c_b,
            stiffness,
            tension_slope: dq_dy,
            tension_xi_slope: L::select(dq_dxi.is_finite(), dq_dxi, splat(0.0)),
            force_xi_slope,
            guide_displacement_slopes: if POSITION_SLOPES {
                [stiffness * c.g + force * dg_dy, force_xi_slope * c.g + force * dg_dxi_total]
            } else {
                [splat(f64::NAN); 2]
            },
        }
    }

    /// [`ForceLaw::solve_counted`] of two loads at once (the two plates of a rigid skip at one
    /// stage): each answer is the one `solve_counted` gives, to the bit. Where both solves take
    /// the fast path (one Halley step from a usable warm start meets `stop`, as nearly every
    /// stage's does) they run side by side on the two lanes of a `lanes::Pair`; otherwise one after
    /// the other.
    #[inline]
    pub fn solve_pair<const POSITION_SLOPES: bool>(
        &self,
        stations: [&Station; 2],
        y: [f64; 2],
        tension_hints: &mut [f64; 2],
        stop: Stop,
    ) -> [(ContactState, usize); 2] {
        let side_by_side = with_fixed_terms!(self.series, N => {
            self.solve_pair_fast::<N, POSITION_SLOPES>(stations, y, tension_hints, stop)
        })
        .flatten();
        side_by_side.unwrap_or_else(|| {
            let [first, second] = tension_hints;
            [
                self.solve_counted::<POSITION_SLOPES>(stations[0], y[0], first, stop),
                self.solve_counted::<POSITION_SLOPES>(stations[1], y[1], second, stop),
            ]
        })
    }

    /// [`ForceLaw::solve_pair`] on the two lanes of a [`Pair`], for a guide of `N` Fourier
    /// terms: `solve_counted`'s path through [`ForceLaw::solve_tension`]'s first step, taken
    /// only if it is the path of both (`None` otherwise, and the hints untouched).
    #[inline(always)]
    fn solve_pair_fast<const N: usize, const POSITION_SLOPES: bool>(
        &self,
        stations: [&Station; 2],
        y: [f64; 2],
        tension_hints: &mut [f64; 2],
        stop: Stop,
    ) -> Option<[(ContactState, usize); 2]> {
        let splat = Pair::splat;
        let y = Pair::new(y[0], y[1]);
        let magnitude = y.abs();
        let q = Pair::new(tension_hints[0], tension_hints[1]);
        // solve_counted's linear branch (β = 0 or Y = 0) and solve_tension's unusable hints
        // are not this path.
        let usable = Pair::and(magnitude.ne(splat(0.0)), Pair::and(q.is_finite(), q.gt(splat(0.0))));
        if self.beta == 0.0 || !Pair::all(usable) {
            return None;
        }
        let xi = Pair::new(stations[0].xi, stations[1].xi);
        let c_b = bunton_compliance_of(xi, splat(self.r));
        let beta_y2 = splat(self.beta) * magnitude * magnitude;
        let ((sin_a, cos_a), (sin_b, cos_b)) = (stations[0].sin_cos(), stations[1].sin_cos());
        let shift = q - splat(self.p);
        let compliance = fourier_fixed::<N, Pair>(Pair::new(sin_a, sin_b), Pair::new(cos_a, cos_b), shift);
        let evaluation = evaluate(compliance, c_b, beta_y2, q);
        // As solve_tension: the bracket after this evaluation is [q, ∞) or [0, q], and the
        // Halley step (F'' finite, else it would be Newton's) must land inside it, above 0, and
        // meet the stop.
        let step = halley_step(&evaluation, q, splat(1.0 - self.p));
        let below = evaluation.residual.lt(splat(0.0));
        let lo = Pair::select(below, q, splat(0.0));
        let hi = Pair::select(below, splat(f64::INFINITY), q);
        let next = step.candidate;
        let inside = Pair::and(next.gt(lo), Pair::and(next.lt(hi), next.gt(splat(0.0))));
        let halley = Pair::and(evaluation.residual.ne(splat(0.0)), evaluation.curvature.is_finite());
        let taken = Pair::and(
            Pair::and(halley, evaluation.slope.gt(splat(0.0))),
            Pair::and(inside, tension_converged(stop, &evaluation, &step, next)),
        );
        if !Pair::all(taken) {
            return None;
        }
        let tension = accept_tension(&evaluation, &step, next - q, next, 1);
        let state = self.contact_state::<Pair, POSITION_SLOPES>(xi, c_b, y, tension);
        *tension_hints = next.lanes();
        let [first, second] = state.lanes();
        Some([(first, 1), (second, 1)])
    }

    /// Root of `F(q)` for displacement magnitude `y > 0`.
    ///
    /// Halley steps where `F''` is known (the Fourier sums), Newton's otherwise, inside a
    /// bracket that bisection falls back on. A solve stops after the step whose error bound
    /// meets `stop` (see [`Stop`]). Every singularity of `F` lies on the real
    /// axis at `q ≤ p − 1` (the poles `λ_n = 0` and the zeros of `c_b + g`, which interlace them), so
    /// the Taylor coefficients of `F` about `q` shrink like `d^{−k}` with `d = q + 1 − p`,
    /// and a Halley step `δ` leaves an error of about `(x² + (δ/d)²)·|δ|` with `x = δF''/2F'`.
    ///
    /// From a warm start (every integrator stage has one) the first step almost always meets
    /// the stop: that step is written out here, inlined into the callers, and only a start that
    /// does not converge at once goes to [`ForceLaw::solve_tension_iterated`], which begins
    /// again from the same start and takes the same first step. The answer is the same to the
    /// bit either way; the integrators' stage solves no longer pay for the bracket's
    /// bookkeeping, the loop and the moves of its state (a third of a stage solve's
    /// instructions).
    #[inline(always)]
    fn solve_tension(&self, station: &Station, c_b: f64, y: f64, hint: f64, stop: Stop) -> Tension {
        if hint.is_finite() && hint > 0.0 {
            let beta_y2 = self.beta * y * y;
            let q = hint;
            let evaluation = self.tension_equation(station, c_b, beta_y2, q);
            if evaluation.residual != 0.0 {
                // The bracket after this evaluation: [q, ∞) or [0, q].
                let (lo, hi) = if evaluation.residual < 0.0 { (q, f64::INFINITY) } else { (0.0, q) };
                let step = self.tension_step(&evaluation, q);
                let inside = evaluation.slope > 0.0 && step.candidate > lo && step.candidate < hi;
                let next = step.candidate;
                if inside && next > 0.0 && tension_converged(stop, &evaluation, &step, next) {
                    return accept_tension(&evaluation, &step, next - q, next, 1);
                }
            }
        }
        self.solve_tension_iterated(station, c_b, y, hint, stop)
    }

    /// `F(q)` with its first two derivatives and what the step needs of the compliance there.
    #[inline(always)]
    fn tension_equation(&self, station: &Station, c_b: f64, beta_y2: f64, q: f64) -> Evaluation {
        evaluate(self.series.compliance(station, self.p, q), c_b, beta_y2, q)
    }

    /// The Halley step from an evaluation at `q` (Newton's where `F''` is unknown), with its
    /// error bound.
    #[inline(always)]
    fn tension_step(&self, evaluation: &Evaluation, q: f64) -> TensionStep {
        let Evaluation { residual, slope, curvature, .. } = *evaluation;
        let singularity_gap = 1.0 - self.p; // d = q + (1 − p)
        if curvature.is_finite() {
            halley_step(evaluation, q, singularity_gap)
        } else {
            // Newton: the step leaves an error of about |δ|²/d (times d²: |δ|²·d).
            let inv_slope = 1.0 / slope;
            let newton_step = -residual * inv_slope;
            let gap = q + singularity_gap;
            TensionStep {
                candidate: q + newton_step,
                error_bound_times_gap2: newton_step * newton_step * gap,
                gap2: gap * gap,
                inv_slope,
            }
        }
    }

    /// [`ForceLaw::solve_tension`] from any start: the bracketed iteration.
    #[inline(never)]
    fn solve_tension_iterated(&self, station: &Station, c_b: f64, y: f64, hint: f64, stop: Stop) -> Tension {
        let beta_y2 = self.beta * y * y;
        // Bracket: F(lo) ≤ 0 < F(hi). hi unknown (∞) until a positive residual is seen.
        let mut lo = 0.0f64;
        let mut hi = f64::INFINITY;
        let mut q = if hint.is_finite() && hint > 0.0 { hint } else { 0.0 };
        let mut last = self.tension_equation(station, c_b, beta_y2, q);
        let mut evaluations = 1;
        for _ in 0..MAX_TENSION_ITERATIONS {
            let Evaluation { residual, slope, compliance: c, inv_total, fixed_point, .. } = last;
            if residual == 0.0 {
                return Tension { q, compliance: c, inv_total, inv_slope: 1.0 / slope, evaluations };
            }
            if residual < 0.0 {
                lo = lo.max(q);
            } else {
                hi = hi.min(q);
            }
            let step = self.tension_step(&last, q);
            // The fixed-point value β·Y²·φ(q) = q − F(q) is never negative: when the step
            // leaves the bracket from a hint far above a tiny root (a nearly unloaded guide),
            // it is a far better next point than halving towards zero.
            let inside = slope > 0.0 && step.candidate > lo && step.candidate < hi;
            let next = if inside {
                step.candidate
            } else if residual > 0.0 && fixed_point >= lo && fixed_point < hi {
                fixed_point
            } else if hi.is_finite() {
                0.5 * (lo + hi)
            } else {
                // No upper bound yet: expand geometrically from the largest known-low point.
                2.0 * lo.max(q) + 1.0
            };
            let change = next - q;
            q = next;
            if inside && q > 0.0 && tension_converged(stop, &last, &step, q) {
                return accept_tension(&last, &step, change, q, evaluations);
            }
            last = self.tension_equation(station, c_b, beta_y2, q);
            evaluations += 1;
            if hi.is_finite() && hi - lo <= 4.0 * f64::EPSILON * hi {
                let Evaluation { compliance, inv_total, slope, .. } = last;
                return Tension { q, compliance, inv_total, inv_slope: 1.0 / slope, evaluations };
            }
        }
        let Evaluation { compliance, inv_total, slope, .. } = last;
        Tension { q, compliance, inv_total, inv_slope: 1.0 / slope, evaluations }
    }

    /// Bending moment at the load point, model.md §7:
    /// `M̄ = ξ(1−ξ)·T̄ + (π²/48)·(p − q)·ȳ_g` (the guide part only carries moment).
    pub fn bending_moment(&self, xi: f64, state: &ContactState) -> f64 {
        xi * (1.0 - xi) * state.skip_force
            + std::f64::consts::PI * std::f64::consts::PI / 48.0
                * (self.p - state.tension)
                * state.guide_displacement
    }

    /// Elastic energy stored at fixed `ξ` when the corner is displaced by `Y`:
    /// `U = ½·T̄·Y − π⁴·q²/(384β)` (the second term is the stretching energy counted twice by
    /// `½T̄Y`; it is written `π⁴·q·S/384` with `S = q/β = T̄²h` to stay finite as β → 0).
    pub fn strain_energy(&self, station: &Station, y: f64) -> f64 {
        let mut hint = 0.0;
        let state = self.solve(station, y, &mut hint);
        if self.beta == 0.0 {
            return 0.5 * state.skip_force * y;
        }
        let c = self.series.compliance(station, self.p, state.tension);
        let stretching = state.skip_force * state.skip_force * c.h; // S = Σ n² ā_n²
        let pi4 = std::f64::consts::PI.powi(4);
        0.5 * state.skip_force * y - pi4 * state.tension * stretching / 384.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law(beta: f64, series: GuideSeries) -> ForceLaw {
        ForceLaw { r: 40.0, p: 0.3, beta, series }
    }

    #[test]
    fn satisfies_both_equations() {
        for series in [GuideSeries::Fourier(3), GuideSeries::Fourier(9), GuideSeries::Exact] {
            let law = law(0.05, series);
            for &xi in &[0.0, 0.1, 0.5, 0.93] {
                let station = Station::new(xi);
                for &y in &[1e-6, 0.5, 3.0, 50.0] {
                    let mut hint = 0.0;
                    let s = law.solve(&station, y, &mut hint);
                    let c = series.compliance(&station, law.p, s.tension);
                    let c_b = bunton_compliance(xi, law.r);
                    let y_back = s.skip_force * (c_b + c.g);
                    assert!((y_back - y).abs() <= 1e-12 * y, "Y at ξ={xi}, y={y}");
                    let q_back = law.beta * s.skip_force * s.skip_force * c.h;
                    assert!((q_back - s.tension).abs() <= 1e-12 * s.tension.max(1e-300) + 1e-300);
                }
            }
        }
    }

    #[test]
    fn odd_in_displacement_and_independent_of_warm_start() {
        let law = law(0.05, GuideSeries::Fourier(3));
        let station = Station::new(0.4);
        let mut cold = 0.0;
        let mut wild = 1e6;
        let a = law.solve(&station, 2.0, &mut cold);
        let b = law.solve(&station, -2.0, &mut wild);
        assert!((a.skip_force + b.skip_force).abs() <= 1e-13 * a.skip_force);
        assert!((a.tension - b.tension).abs() <= 1e-13 * a.tension);
    }

    #[test]
    fn tangent_stiffness_matches_finite_difference() {
        let law = law(0.05, GuideSeries::Fourier(3));
        let station = Station::new(0.4);
        let mut hint = 0.0;
        let y = 2.0;
        let dy = 1e-5;
        let up = law.solve(&station, y + dy, &mut hint).skip_force;
        let down = law.solve(&station, y - dy, &mut hint).skip_force;
        let mid = law.solve(&station, y, &mut hint);
        let numeric = (up - down) / (2.0 * dy);
        assert!((mid.stiffness - numeric).abs() <= 1e-7 * numeric);
    }

    #[test]
    fn tension_slopes_match_finite_differences() {
        // dq/d|Y| and dq/dξ of the solved state against central differences of the solve.
        // d = 1e-4: truncation ~q'''·d²/6 ~ 1e-9 relative, and the solve's own 1e-13 leaves
        // ~1e-9 of noise. dq/dξ uses ∂g/∂ξ, ∂h/∂ξ of the last evaluation, one Halley step
        // δ before the root (relative error ~δ/d, observed 2e-6): it only seeds warm starts
        // and peak searches, and is documented as good to ~1e-5.
        let law = law(0.05, GuideSeries::Fourier(3));
        let (xi, y, d) = (0.4, 2.0, 1e-4);
        let solve = |xi: f64, y: f64| {
            let mut hint = 0.0;
            law.solve(&Station::new(xi), y, &mut hint)
        };
        let mid = solve(xi, y);
        let along_y = (solve(xi, y + d).tension - solve(xi, y - d).tension) / (2.0 * d);
        let along_xi = (solve(xi + d, y).tension - solve(xi - d, y).tension) / (2.0 * d);
        assert!((mid.tension_slope - along_y).abs() <= 1e-7 * along_y.abs());
        assert!((mid.tension_xi_slope - along_xi).abs() <= 1e-5 * along_xi.abs());
    }

    #[test]
    fn position_slopes_match_finite_differences() {
        // ∂T̄/∂ξ and ∂ȳ_g/∂Y, ∂ȳ_g/∂ξ against central differences (d = 1e-5: truncation and
        // round-off ~1e-9 relative), with and without stretching. The ξ-slopes carry the
        // one-Halley-step lag of ∂g/∂ξ, ∂h/∂ξ (error ~δ/d, observed 2.2e-5 here, bound 1e-4);
        // the Y-slope is exact (1.6e-11, bound 1e-7). A peak search needs far less: an error ε
        // in a rate moves the located maximum by ~ε of the time scale, its value by ~ε². (Carrying
        // both slopes through the last step brought them to ~2e-9, but the extra sum it needs
        // cost 4 % of an event.)
        for beta in [0.05, 0.0] {
            let law = law(beta, GuideSeries::Fourier(3));
            let (xi, y, d) = (0.37, 2.0, 1e-5);
            let solve = |xi: f64, y: f64| {
                let mut hint = 0.0;
                law.solve(&Station::new(xi), y, &mut hint)
            };
            let mid = solve(xi, y);
            let force_xi = (solve(xi + d, y).skip_force - solve(xi - d, y).skip_force) / (2.0 * d);
            let guide_y =
                (solve(xi, y + d).guide_displacement - solve(xi, y - d).guide_displacement) / (2.0 * d);
            let guide_xi =
                (solve(xi + d, y).guide_displacement - solve(xi - d, y).guide_displacement) / (2.0 * d);
            assert!(
                (mid.force_xi_slope - force_xi).abs() <= 1e-4 * force_xi.abs(),
                "β={beta}: {} vs {force_xi}",
                mid.force_xi_slope
            );
            let [slope_y, slope_xi] = mid.guide_displacement_slopes;
            assert!((slope_y - guide_y).abs() <= 1e-7 * guide_y.abs(), "β={beta}: {slope_y} vs {guide_y}");
            assert!(
                (slope_xi - guide_xi).abs() <= 1e-4 * guide_xi.abs(),
                "β={beta}: {slope_xi} vs {guide_xi}"
            );
        }
    }

    #[test]
    fn predicted_warm_start_is_close_and_harmless() {
        // The predictor's guess for a nearby solve is within 1e-3 of the root (second-order
        // error for steps of 1 % in Y and 0.005 in ξ), and the solve from it equals a cold one.
        let law = law(0.05, GuideSeries::Fourier(3));
        let (xi, y) = (0.4, 2.0);
        let mut hint = 0.0;
        let here = law.solve(&Station::new(xi), y, &mut hint);
        let predictor = TensionPredictor::new(y, xi, &here);
        let (next_xi, next_y) = (xi + 0.005, 1.01 * y);
        let guess = predictor.predict(next_y, next_xi);
        let mut cold = 0.0;
        let truth = law.solve(&Station::new(next_xi), next_y, &mut cold);
        assert!((guess - truth.tension).abs() <= 1e-3 * truth.tension, "{guess} vs {}", truth.tension);
        let mut warm = guess;
        let from_guess = law.solve(&Station::new(next_xi), next_y, &mut warm);
        assert!((from_guess.skip_force - truth.skip_force).abs() <= 1e-13 * truth.skip_force);
    }

    #[test]
    fn strain_energy_integrates_to_the_force() {
        // dU/dY = T̄ at fixed ξ: checks the closed form of U against the force law.
        let law = law(0.05, GuideSeries::Fourier(3));
        let station = Station::new(0.35);
        let (y, dy) = (3.0, 1e-5);
        let numeric =
            (law.strain_energy(&station, y + dy) - law.strain_energy(&station, y - dy)) / (2.0 * dy);
        let mut hint = 0.0;
        let force = law.solve(&station, y, &mut hint).skip_force;
        assert!((numeric - force).abs() <= 1e-7 * force);
    }

    /// Every field of two states, NaN-aware, to the bit.
    fn bits(state: &ContactState) -> [u64; 10] {
        let bit = |x: f64| if x.is_nan() { u64::MAX } else { x.to_bits() };
        [
            state.skip_force,
            state.tension,
            state.guide_displacement,
            state.bunton_displacement,
            state.stiffness,
            state.tension_slope,
            state.tension_xi_slope,
            state.force_xi_slope,
            state.guide_displacement_slopes[0],
            state.guide_displacement_slopes[1],
        ]
        .map(bit)
    }

    /// Two solves side by side are each the solve alone, to the bit: from good and bad warm
    /// starts (the fast path in both lanes, in one, in none), for every guide and stop, with
    /// and without the ξ-slopes. The fast path must be taken where both starts are close.
    #[test]
    fn a_pair_of_solves_is_two_solves() {
        let stops = [Stop::Tension(TENSION_TOLERANCE), Stop::TensionOrForce(STAGE_TENSION_TOLERANCE)];
        let mut side_by_side = 0;
        for series in [1, 2, 3, 5, 8, 9].map(GuideSeries::Fourier).into_iter().chain([GuideSeries::Exact]) {
            for beta in [0.05, 0.0] {
                let law = law(beta, series);
                let cases =
                    [(0.5, 2.0), (0.03, 0.7), (0.97, -1.5), (0.0, 1.0), (0.4, 1e-3), (0.8, 40.0), (0.6, 0.0)];
                for (a, &(xi_a, y_a)) in cases.iter().enumerate() {
                    for &(xi_b, y_b) in &cases[a..] {
                        let stations = [Station::new(xi_a), Station::new(xi_b)];
                        let roots = [(xi_a, y_a), (xi_b, y_b)].map(|(xi, y)| {
                            let mut hint = 0.0;
                            law.solve(&Station::new(xi), y, &mut hint).tension
                        });
                        for (factor_a, factor_b) in
                            [(1.0 + 1e-7, 1.0 - 1e-6), (1.0 + 1e-3, 1.0), (2.0, 1.0 + 1e-8), (0.0, f64::NAN)]
                        {
                            for stop in stops {
                                let hints = [roots[0] * factor_a, roots[1] * factor_b];
                                let alone = |i: usize, slopes: bool| {
                                    let mut hint = hints[i];
                                    let (state, evaluations) = if slopes {
                                        law.solve_counted::<true>(
                                            &stations[i],
                                            [y_a, y_b][i],
                                            &mut hint,
                                            stop,
                                        )
                                    } else {
                                        law.solve_counted::<false>(
                                            &stations[i],
                                            [y_a, y_b][i],
                                            &mut hint,
                                            stop,
                                        )
                                    };
                                    (bits(&state), evaluations, hint.to_bits())
                                };
                                for slopes in [false, true] {
                                    let mut pair_hints = hints;
                                    let pair = if slopes {
                                        law.solve_pair::<true>(
                                            [&stations[0], &stations[1]],
                                            [y_a, y_b],
                                            &mut pair_hints,
                                            stop,
                                        )
                                    } else {
                                        law.solve_pair::<false>(
                                            [&stations[0], &stations[1]],
                                            [y_a, y_b],
                                            &mut pair_hints,
                                            stop,
                                        )
                                    };
                                    for i in 0..2 {
                                        assert_eq!(
                                            (bits(&pair[i].0), pair[i].1, pair_hints[i].to_bits()),
                                            alone(i, slopes),
                                            "{series:?} β={beta} lane {i}: ξ {xi_a}, {xi_b}; Y {y_a}, {y_b}; hints {hints:?}"
                                        );
                                    }
                                    let mut probe = hints;
                                    let fast = law.solve_pair_fast::<3, false>(
                                        [&stations[0], &stations[1]],
                                        [y_a, y_b],
                                        &mut probe,
                                        stop,
                                    );
                                    if series == GuideSeries::Fourier(3) && fast.is_some() {
                                        side_by_side += 1;
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        assert!(side_by_side > 100, "the side-by-side path was taken {side_by_side} times");
    }
}
