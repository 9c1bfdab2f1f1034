//! The thesis' own force solver, kept as an independent check of the fast one.
//!
//! UCTSTIFF solves the N Fourier equations [2.36] for the amplitudes `ā_n` at a given skip
//! force `T̄` by Newton's method with Gaussian elimination (Jacobian
//! `J_nm = c_n[(n²−p+βS)δ_nm + 2β m² ā_m ā_n]`). Here the same N×N Newton is wrapped in an
//! outer Newton on `T̄` so that, like the fast solver, it answers "which force holds the corner
//! at displacement `Y`". It shares nothing with [`super::force`] but the bunton compliance:
//! agreement of the two to round-off is the test that the scalar tension reduction is right.
//!
//! It is O(N³) per iteration and allocates; it is for tests and cross-checks, not for events.

use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

use super::force::bunton_compliance;

/// The equilibrium found by the N×N Newton.
#[derive(Debug, Clone)]
pub struct ReferenceState {
    /// Skip force `T̄`.
    pub skip_force: f64,
    /// Fourier amplitudes `ā_1..ā_N`.
    pub amplitudes: Vec<f64>,
    /// Induced tension `q = β Σ n² ā_n²`.
    pub tension: f64,
    /// Guide part of the displacement `Σ ā_n sin(nπξ)`.
    pub guide_displacement: f64,
}

/// Solves [2.36] for the amplitudes at force `force`; returns the amplitudes and the Jacobian.
fn amplitudes_at(
    terms: usize,
    p: f64,
    beta: f64,
    sines: &DVector<f64>,
    force: f64,
) -> (DVector<f64>, DMatrix<f64>) {
    let c: Vec<f64> = (1..=terms).map(|n| PI.powi(4) * (n * n) as f64 / 96.0).collect();
    let n2: Vec<f64> = (1..=terms).map(|n| (n * n) as f64).collect();
    // Linear (β = 0) solution as the start: it is exact when β = 0 and an over-estimate of
    // every |ā_n| otherwise, from which Newton on this convex problem converges.
    let mut a = DVector::from_fn(terms, |i, _| force * sines[i] / (c[i] * (n2[i] - p)));
    let jacobian = |a: &DVector<f64>| {
        let s: f64 = (0..terms).map(|m| n2[m] * a[m] * a[m]).sum();
        DMatrix::from_fn(terms, terms, |n, m| {
            let diagonal = if n == m { n2[n] - p + beta * s } else { 0.0 };
            c[n] * (diagonal + 2.0 * beta * n2[m] * a[m] * a[n])
        })
    };
    let residual = |a: &DVector<f64>| {
        let s: f64 = (0..terms).map(|m| n2[m] * a[m] * a[m]).sum();
        DVector::from_fn(terms, |n, _| c[n] * (n2[n] - p + beta * s) * a[n] - force * sines[n])
    };
    for _ in 0..200 {
        let j = jacobian(&a);
        let r = residual(&a);
        let step = j.lu().solve(&r).expect("the Jacobian of a convex potential is regular");
        a -= &step;
        if step.norm() <= 1e-15 * a.norm().max(f64::MIN_POSITIVE) {
            break;
        }
    }
    let j = jacobian(&a);
    (a, j)
}

/// Equilibrium at displacement `y > 0`, position `xi` in `[0, 1]`, with `terms` Fourier terms.
pub fn solve(r: f64, p: f64, beta: f64, terms: usize, xi: f64, y: f64) -> ReferenceState {
    let sines = DVector::from_fn(terms, |i, _| ((i + 1) as f64 * PI * xi).sin());
    let c_b = bunton_compliance(xi, r);
    let displacement_at = |force: f64| {
        let (a, j) = amplitudes_at(terms, p, beta, &sines, force);
        let guide = a.dot(&sines);
        // dY/dT̄ = c_b + sᵀ J⁻¹ s  (∂ā/∂T̄ = J⁻¹ s).
        let slope = c_b + sines.dot(&j.lu().solve(&sines).expect("regular Jacobian"));
        (c_b * force + guide, slope, a, guide)
    };
    // Y(T̄) is increasing and concave (the guide stiffens), so Newton started at the linear
    // force, which lies below the root, climbs to it monotonically.
    let (_, linear_slope, _, _) = displacement_at(0.0);
    let mut force = y / linear_slope;
    for _ in 0..200 {
        let (y_now, slope, _, _) = displacement_at(force);
        let step = (y - y_now) / slope;
        force += step;
        if step.abs() <= 1e-15 * force.abs() {
            break;
        }
    }
    let (_, _, a, guide) = displacement_at(force);
    let tension = beta * (0..terms).map(|m| ((m + 1) * (m + 1)) as f64 * a[m] * a[m]).sum::<f64>();
    ReferenceState {
        skip_force: force,
        amplitudes: a.iter().copied().collect(),
        tension,
        guide_displacement: guide,
    }
}
