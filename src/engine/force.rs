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

use super::compliance::{Compliance, GuideSeries, Station, PI4_OVER_NINETY_SIX};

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

/// The static equilibrium of the guide and buntons under the skip corner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactState {
    /// Skip (contact) force `T̄`.
    pub skip_force: f64,
    /// Induced axial tension as a fraction of the Euler load, `q = N/P_cr`.
    pub tension: f64,
    /// Guide bending part of the displacement, `ȳ_g = T̄·g`.
    pub guide_displacement: f64,
    /// Bunton (rigid-body) part of the displacement, `ȳ_b = T̄·c_b`.
    pub bunton_displacement: f64,
    /// Tangent stiffness `dT̄/dY` at fixed `ξ` (used by Newmark's equilibrium iteration).
    pub stiffness: f64,
    /// `dq/d|Y|` at fixed `ξ`: lets a caller predict the tension of a nearby solve.
    pub tension_slope: f64,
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
    (xi * xi + (1.0 - xi) * (1.0 - xi)) / r
}

/// One evaluation of the tension equation `F(q)` and what the iteration needs of it.
#[derive(Clone, Copy)]
struct Evaluation {
    residual: f64,
    slope: f64,
    curvature: f64,
    compliance: Compliance,
    fixed_point: f64,
}

/// The largest number of tension iterations. Newton from a warm start needs two or three;
/// bisection on the bracket needs at most ~1100 halvings of the whole f64 range, so this bound
/// is never the one that stops a healthy solve, only a guard against an infinite loop.
const MAX_TENSION_ITERATIONS: usize = 1200;

impl ForceLaw {
    /// Linear stiffness (β = 0, q = 0) at `station`: the first guess of any solve and the
    /// stiffness of the initial impact.
    pub fn linear_stiffness(&self, station: &Station) -> f64 {
        let c_b = bunton_compliance(station.xi, self.r);
        let c = self.series.compliance(station, self.p, 0.0);
        1.0 / (c_b + c.g)
    }

    /// Equilibrium at displacement `y` (any sign) at `station`.
    ///
    /// `tension_hint` is a warm start for `q` (the previous solve's value is ideal); it is
    /// updated with the solution. Any finite non-negative hint is safe.
    #[inline]
    pub fn solve(&self, station: &Station, y: f64, tension_hint: &mut f64) -> ContactState {
        let magnitude = y.abs();
        let c_b = bunton_compliance(station.xi, self.r);
        if self.beta == 0.0 || magnitude == 0.0 {
            let c = self.series.compliance(station, self.p, 0.0);
            let stiffness = 1.0 / (c_b + c.g);
            let force = y * stiffness;
            return ContactState {
                skip_force: force,
                tension: 0.0,
                guide_displacement: force * c.g,
                bunton_displacement: force * c_b,
                stiffness,
                tension_slope: 0.0,
            };
        }
        let (q, c, slope) = self.solve_tension(station, c_b, magnitude, *tension_hint);
        *tension_hint = q;
        let compliance = c_b + c.g;
        let force_magnitude = magnitude / compliance;
        // dT/dY = [1 − T·g'(q)·q'(Y)] / (c_b + g), with g' = −(π⁴/96)·h and
        // q'(Y) = 2βYφ / F'(q), φ = h/(c_b+g)².
        let phi = c.h / (compliance * compliance);
        let dq_dy = 2.0 * self.beta * magnitude * phi / slope;
        let dg_dq = -c.h * PI4_OVER_NINETY_SIX;
        let stiffness = (1.0 - force_magnitude * dg_dq * dq_dy) / compliance;
        let force = force_magnitude.copysign(y);
        ContactState {
            skip_force: force,
            tension: q,
            guide_displacement: force * c.g,
            bunton_displacement: force * c_b,
            stiffness,
            tension_slope: dq_dy,
        }
    }

    /// Root of `F(q)` for displacement magnitude `y > 0`; returns `q`, the compliance at `q`
    /// and `F'(q)`.
    fn solve_tension(&self, station: &Station, c_b: f64, y: f64, hint: f64) -> (f64, Compliance, f64) {
        let beta_y2 = self.beta * y * y;
        let evaluate = |q: f64| {
            let c = self.series.compliance(station, self.p, q);
            let compliance = c_b + c.g;
            let inv = 1.0 / compliance;
            let phi = c.h * inv * inv;
            let fixed_point = beta_y2 * phi;
            let residual = q - fixed_point;
            // φ = h/C², C = c_b + g, with g' = −(π⁴/96)·h and g'' = −(π⁴/96)·h':
            // φ'  = h'/C² − 2h·g'/C³,
            // φ'' = h''/C² − 4h'·g'/C³ − 2h·g''/C³ + 6h·g'²/C⁴.
            let dg = -c.h * PI4_OVER_NINETY_SIX;
            let d2g = -c.dh_dq * PI4_OVER_NINETY_SIX;
            let inv2 = inv * inv;
            let inv3 = inv2 * inv;
            let dphi = c.dh_dq * inv2 - 2.0 * c.h * dg * inv3;
            let d2phi = c.d2h_dq2 * inv2 - (4.0 * c.dh_dq * dg + 2.0 * c.h * d2g) * inv3
                + 6.0 * c.h * dg * dg * inv3 * inv;
            let slope = 1.0 - beta_y2 * dphi;
            let curvature = -beta_y2 * d2phi; // NaN for the exact guide: Newton steps then
            Evaluation { residual, slope, curvature, compliance: c, fixed_point }
        };
        // Bracket: F(lo) ≤ 0 < F(hi). hi unknown (∞) until a positive residual is seen.
        let mut lo = 0.0f64;
        let mut hi = f64::INFINITY;
        let mut q = if hint.is_finite() && hint > 0.0 { hint } else { 0.0 };
        let mut last = evaluate(q);
        for _ in 0..MAX_TENSION_ITERATIONS {
            let Evaluation { residual, slope, curvature, compliance: c, fixed_point } = last;
            if residual == 0.0 {
                return (q, c, slope);
            }
            if residual < 0.0 {
                lo = lo.max(q);
            } else {
                hi = hi.min(q);
            }
            // Halley's step where F'' is known (cubic convergence), Newton's otherwise.
            let halley_denominator = 2.0 * slope * slope - residual * curvature;
            let newton_step = -residual / slope;
            let (candidate, converged) = if curvature.is_finite() && halley_denominator > 0.0 {
                // Halley removes the quadratic error term |F''|·δ²/(2F') of a Newton step δ;
                // once that term itself is below 1e-15·q, what remains (cubic) is far smaller.
                let quadratic_term = 0.5 * (curvature * newton_step * newton_step / slope).abs();
                (q - 2.0 * residual * slope / halley_denominator, quadratic_term <= 1e-15 * q)
            } else {
                // Newton: after a relative step below 1e-6 the error left is ~1e-12.
                (q + newton_step, newton_step.abs() <= 1e-6 * q)
            };
            // The fixed-point value β·Y²·φ(q) = q − F(q) is never negative: when the step
            // leaves the bracket from a hint far above a tiny root (a nearly unloaded guide),
            // it is a far better next point than halving towards zero.
            let inside = slope > 0.0 && candidate > lo && candidate < hi;
            let next = if inside {
                candidate
            } else if residual > 0.0 && fixed_point >= lo && fixed_point < hi {
                fixed_point
            } else if hi.is_finite() {
                0.5 * (lo + hi)
            } else {
                // No upper bound yet: expand geometrically from the largest known-low point.
                2.0 * lo.max(q) + 1.0
            };
            let step = next - q;
            q = next;
            // Once the step is that small, `next` is accepted with a first-order update of the
            // compliance instead of one more evaluation.
            if inside && converged && q > 0.0 {
                let corrected = Compliance {
                    g: c.g - c.h * PI4_OVER_NINETY_SIX * step,
                    h: c.h + c.dh_dq * step,
                    dh_dq: c.dh_dq,
                    d2h_dq2: c.d2h_dq2,
                };
                return (q, corrected, slope);
            }
            if hi.is_finite() && hi - lo <= 4.0 * f64::EPSILON * hi {
                let e = evaluate(q);
                return (q, e.compliance, e.slope);
            }
            last = evaluate(q);
        }
        (q, last.compliance, last.slope)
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
}
