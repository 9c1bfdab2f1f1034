//! The static force–deflection curve of guide plus buntons at a fixed load position
//! (thesis figs 3.7–3.8): how stiff the steelwork is, and how the axial springs stiffen it.

use super::compliance::Station;
use super::force::ForceLaw;

/// One point of the static curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvePoint {
    /// Total displacement `Y` of the load point.
    pub displacement: f64,
    /// Force `T̄` holding it there.
    pub force: f64,
    /// Guide bending part of the displacement.
    pub guide_displacement: f64,
    /// Bunton part of the displacement.
    pub bunton_displacement: f64,
    /// Induced tension ratio `q`.
    pub tension: f64,
    /// Tangent stiffness `dT̄/dY`.
    pub stiffness: f64,
}

/// `points` evenly spaced displacements from 0 to `max_displacement` at fractional position
/// `xi`, each with the force that holds the load point there.
pub fn force_deflection_curve(
    law: &ForceLaw,
    xi: f64,
    max_displacement: f64,
    points: usize,
) -> Vec<CurvePoint> {
    let station = Station::new(xi);
    let mut hint = 0.0;
    (0..points)
        .map(|j| {
            let displacement = if points <= 1 {
                max_displacement
            } else {
                max_displacement * j as f64 / (points - 1) as f64
            };
            let state = law.solve(&station, displacement, &mut hint);
            CurvePoint {
                displacement,
                force: state.skip_force,
                guide_displacement: state.guide_displacement,
                bunton_displacement: state.bunton_displacement,
                tension: state.tension,
                stiffness: state.stiffness,
            }
        })
        .collect()
}
