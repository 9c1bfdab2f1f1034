//! What a sustained run records of its path and reads back from it: the segments between
//! nodes (a step's own polynomial, or the quintic Hermite of its ends), a face's kinematics
//! and loads at an instant, and a located maximum.
//!
//! Shared by the integrator (`sustained::run`), which writes them, and the maxima's searches
//! (`sustained::maxima`), which read them: a module of its own so that neither of the two
//! depends on the other's internals.

use super::taylor::{power_sum_with_rate, PathCoefficients};
use crate::engine::force::{ContactState, ForceLaw};
use crate::engine::trajectory::{quintic_position_weights, quintic_velocity_weights};

/// One piece of the run between two nodes: an integration step or a free flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// `τ` at both ends.
    pub tau: [f64; 2],
    /// Plate positions at both ends (`[end][plate]`).
    pub y: [[f64; 2]; 2],
    /// Plate velocities at both ends.
    pub v: [[f64; 2]; 2],
    /// Plate accelerations at both ends, with this segment's active faces.
    pub a: [[f64; 2]; 2],
    /// The span each plate is on along this segment (the piece of a misaligned face used).
    pub span: [i64; 2],
    /// Faces in contact along the segment.
    pub active: [bool; 4],
    /// A Taylor step's own polynomial of each plate's position in `s = (τ − τ0)/h` (see
    /// `sustained::taylor`); `None` for free flight and the Runge–Kutta steps, which the
    /// quintic Hermite of the ends spans.
    pub path: Option<[PathCoefficients; 2]>,
}

impl Segment {
    /// Positions of the plates at `tau`, as [`Segment::state_at`] gives them (the event
    /// checks of undamped contacts need no velocity).
    pub fn positions_at(&self, tau: f64) -> [f64; 2] {
        [self.position_at(0, tau), self.position_at(1, tau)]
    }

    /// [`Segment::positions_at`] at several instants, the same numbers: a Taylor step's
    /// polynomials summed side by side (independent chains of multiply-adds, which the
    /// processor overlaps), the quintic Hermite instant by instant.
    pub fn positions_at_each<const M: usize>(&self, taus: [f64; M]) -> [[f64; 2]; M] {
        let h = self.tau[1] - self.tau[0];
        match &self.path {
            Some(paths) if h > 0.0 => {
                let s = taus.map(|tau| ((tau - self.tau[0]) / h).clamp(0.0, 1.0));
                let mut sums = [[0.0; 2]; M];
                for k in (0..paths[0].len()).rev() {
                    for (sum, &s) in sums.iter_mut().zip(&s) {
                        for (value, path) in sum.iter_mut().zip(paths) {
                            *value = *value * s + path[k];
                        }
                    }
                }
                sums
            }
            _ => taus.map(|tau| self.positions_at(tau)),
        }
    }

    /// Plate `j`'s position at `tau`, as [`Segment::positions_at`] (the event function of one
    /// face needs its own plate's alone).
    #[inline]
    pub fn position_at(&self, j: usize, tau: f64) -> f64 {
        let h = self.tau[1] - self.tau[0];
        if h <= 0.0 {
            return self.y[1][j];
        }
        let s = ((tau - self.tau[0]) / h).clamp(0.0, 1.0);
        if let Some(paths) = &self.path {
            return paths[j].iter().rev().fold(0.0, |acc, &x| acc * s + x);
        }
        let [h0, h1, h2, h3, h4, h5] = quintic_position_weights(s);
        let (y0, y1) = (self.y[0][j], self.y[1][j]);
        let (v0, v1) = (self.v[0][j], self.v[1][j]);
        let (a0, a1) = (self.a[0][j], self.a[1][j]);
        y0 * h0 + h * v0 * h1 + h * h * a0 * h2 + y1 * h3 + h * v1 * h4 + h * h * a1 * h5
    }

    /// A bound on how far plate `j` moves from its start along the segment: the sum of the
    /// magnitudes of the path's power-basis coefficients in `s = (τ − τ0)/h` (exact
    /// arithmetic; the caller allows for rounding).
    pub fn excursion_bound(&self, j: usize) -> f64 {
        if let Some(paths) = &self.path {
            return paths[j][1..].iter().map(|c| c.abs()).sum();
        }
        let h = self.tau[1] - self.tau[0];
        let (y0, v0, a0) = (self.y[0][j], h * self.v[0][j], h * h * self.a[0][j]);
        let (y1, v1, a1) = (self.y[1][j], h * self.v[1][j], h * h * self.a[1][j]);
        // y(s) = y0 + v0·s + ½a0·s² + c3·s³ + c4·s⁴ + c5·s⁵ with D = y1 − y0 − v0 − ½a0,
        // E = v1 − v0 − a0, F = a1 − a0 (the step's quintic Hermite).
        let (d, e, f) = (y1 - y0 - v0 - 0.5 * a0, v1 - v0 - a0, a1 - a0);
        let c3 = 10.0 * d - 4.0 * e + 0.5 * f;
        let c4 = -15.0 * d + 7.0 * e - f;
        let c5 = 6.0 * d - 3.0 * e + 0.5 * f;
        v0.abs() + 0.5 * a0.abs() + c3.abs() + c4.abs() + c5.abs()
    }

    /// Positions and velocities of the plates at `tau` (the step's polynomial, or the quintic Hermite of its ends; exact for free flight).
    pub fn state_at(&self, tau: f64) -> ([f64; 2], [f64; 2]) {
        let h = self.tau[1] - self.tau[0];
        if h <= 0.0 {
            return (self.y[1], self.v[1]);
        }
        let s = ((tau - self.tau[0]) / h).clamp(0.0, 1.0);
        if let Some(paths) = &self.path {
            let ((y0, v0), (y1, v1)) = (power_sum_with_rate(&paths[0], s), power_sum_with_rate(&paths[1], s));
            return ([y0, y1], [v0 / h, v1 / h]);
        }
        let [d0, d1, d2, d4, d5] = quintic_velocity_weights(s);
        let y = self.positions_at(tau);
        let v = std::array::from_fn(|j| {
            let (y0, y1) = (self.y[0][j], self.y[1][j]);
            let (v0, v1) = (self.v[0][j], self.v[1][j]);
            let (a0, a1) = (self.a[0][j], self.a[1][j]);
            (y1 - y0) * (-d0) / h + v0 * d1 + v1 * d4 + h * (a0 * d2 + a1 * d5)
        });
        (y, v)
    }
}

/// The largest value of a quantity over (part of) a contact, located between steps.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Maximum {
    /// The value.
    pub value: f64,
    /// Where, `τ`.
    pub tau: f64,
}

/// A face's penetration, its rate and the position in the span at an instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaceKinematics {
    /// `δ`.
    pub penetration: f64,
    /// `δ'`.
    pub penetration_rate: f64,
    /// Position along the shaft, spans above level 0.
    pub xi: f64,
    /// Fractional position in the span used, `[0, 1]`.
    pub xi_in_span: f64,
    /// The span used.
    pub span: i64,
}

/// The loads of a face at an instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaceLoad {
    /// Kinematics.
    pub kinematics: FaceKinematics,
    /// Contact force on the plate `max(0, T̄ + 2ζδ')` (0 when `δ ≤ 0`).
    pub force: f64,
    /// The guide's elastic force `T̄(δ, ξ)`.
    pub elastic_force: f64,
    /// Bending moment at the plate.
    pub bending_moment: f64,
    /// Force on the bunton below.
    pub bunton_below: f64,
    /// Force on the bunton above.
    pub bunton_above: f64,
}

impl FaceLoad {
    /// No load: the face is clear of its guide (`δ ≤ 0`).
    pub fn none(kinematics: FaceKinematics) -> FaceLoad {
        FaceLoad {
            kinematics,
            force: 0.0,
            elastic_force: 0.0,
            bending_moment: 0.0,
            bunton_below: 0.0,
            bunton_above: 0.0,
        }
    }

    /// The loads of a face with kinematics `k` from its solved `state`: the contact force on
    /// the plate `max(0, T̄ + 2ζδ')` (`dashpot` = 2ζ), its share on each bunton and the bending
    /// moment at the plate (no load when `δ ≤ 0`).
    pub(super) fn from_state(
        law: &ForceLaw,
        dashpot: f64,
        k: FaceKinematics,
        state: &ContactState,
    ) -> FaceLoad {
        if k.penetration <= 0.0 {
            return FaceLoad::none(k);
        }
        let force = (state.skip_force + dashpot * k.penetration_rate).max(0.0);
        let x = k.xi_in_span;
        FaceLoad {
            kinematics: k,
            force,
            elastic_force: state.skip_force,
            bending_moment: law.bending_moment(x, state) + x * (1.0 - x) * (force - state.skip_force),
            bunton_below: (1.0 - x) * force,
            bunton_above: x * force,
        }
    }
}
