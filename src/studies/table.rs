//! Columnar tables of event summaries: one array per quantity, all of the same length, one
//! entry per event of a study (ready for plotting libraries and CSV).

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::case::Scales;
use crate::engine::Summary;

/// Summaries of many events, dimensionless (model.md §3, §7), one entry per row of the study.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SummaryTable {
    /// Where the skip leaves the guide, in spans from the bunton below the impact (can exceed 1).
    pub rebound_position: Vec<f64>,
    /// Contact time `τ_c`.
    pub contact_time: Vec<f64>,
    /// Rebound velocity `−dY/dτ` at separation (positive away from the guide).
    pub rebound_velocity: Vec<f64>,
    /// Rebound velocity over impact velocity (> 1: the skip was catapulted).
    pub rebound_velocity_ratio: Vec<f64>,
    /// Largest total corner displacement `Y`.
    pub max_displacement: Vec<f64>,
    /// Position `ξ` (spans from the bunton below the impact) of the largest displacement.
    pub max_displacement_xi: Vec<f64>,
    /// Largest skip force `T̄`.
    pub max_skip_force: Vec<f64>,
    /// Position `ξ` of the largest skip force.
    pub max_skip_force_xi: Vec<f64>,
    /// Largest bunton force (the larger of the two buntons at each instant).
    pub max_bunton_force: Vec<f64>,
    /// Position `ξ` of the largest bunton force.
    pub max_bunton_force_xi: Vec<f64>,
    /// Largest bending moment of the guide at the load point.
    pub max_bending_moment: Vec<f64>,
    /// Position `ξ` of the largest bending moment.
    pub max_bending_moment_xi: Vec<f64>,
    /// Largest induced axial tension `q = N/P_cr` (0 without axial springs).
    pub max_axial_tension: Vec<f64>,
}

impl SummaryTable {
    /// Appends one event's summary.
    pub fn push(&mut self, s: &Summary) {
        self.rebound_position.push(s.rebound_position);
        self.contact_time.push(s.contact_time);
        self.rebound_velocity.push(s.rebound_velocity);
        self.rebound_velocity_ratio.push(s.rebound_velocity_ratio);
        self.max_displacement.push(s.max_displacement.value);
        self.max_displacement_xi.push(s.max_displacement.xi);
        self.max_skip_force.push(s.max_skip_force.value);
        self.max_skip_force_xi.push(s.max_skip_force.xi);
        self.max_bunton_force.push(s.max_bunton_force.value);
        self.max_bunton_force_xi.push(s.max_bunton_force.xi);
        self.max_bending_moment.push(s.max_bending_moment.value);
        self.max_bending_moment_xi.push(s.max_bending_moment.xi);
        self.max_axial_tension.push(s.max_tension.value);
    }

    /// The table of a list of summaries.
    pub fn of<'a>(summaries: impl IntoIterator<Item = &'a Summary>) -> Self {
        let mut table = SummaryTable::default();
        for s in summaries {
            table.push(s);
        }
        table
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.contact_time.len()
    }

    /// Whether the table has no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// `(name, column)` pairs in document order, for CSV and similar flat formats.
    pub fn columns(&self) -> Vec<(&'static str, &[f64])> {
        vec![
            ("rebound_position", &self.rebound_position),
            ("contact_time", &self.contact_time),
            ("rebound_velocity", &self.rebound_velocity),
            ("rebound_velocity_ratio", &self.rebound_velocity_ratio),
            ("max_displacement", &self.max_displacement),
            ("max_displacement_xi", &self.max_displacement_xi),
            ("max_skip_force", &self.max_skip_force),
            ("max_skip_force_xi", &self.max_skip_force_xi),
            ("max_bunton_force", &self.max_bunton_force),
            ("max_bunton_force_xi", &self.max_bunton_force_xi),
            ("max_bending_moment", &self.max_bending_moment),
            ("max_bending_moment_xi", &self.max_bending_moment_xi),
            ("max_axial_tension", &self.max_axial_tension),
        ]
    }

    /// The SI form of every row under one set of scales.
    pub fn to_si(&self, scales: &Scales) -> SummaryTableSi {
        self.to_si_rows(&vec![*scales; self.len()])
    }

    /// The SI form of every row, row `i` under `scales[i]` (a parametric study changes the
    /// scales from row to row).
    pub fn to_si_rows(&self, scales: &[Scales]) -> SummaryTableSi {
        assert_eq!(scales.len(), self.len(), "one set of scales per row");
        let column = |values: &[f64], factor: fn(&Scales) -> f64| {
            values.iter().zip(scales).map(|(v, s)| v * factor(s)).collect::<Vec<f64>>()
        };
        SummaryTableSi {
            rebound_position_m: column(&self.rebound_position, |s| s.span_m),
            contact_time_s: column(&self.contact_time, |s| s.time_s),
            rebound_velocity_m_s: column(&self.rebound_velocity, |s| s.velocity_m_s),
            max_displacement_m: column(&self.max_displacement, |s| s.length_m),
            max_skip_force_n: column(&self.max_skip_force, |s| s.force_n),
            max_bunton_force_n: column(&self.max_bunton_force, |s| s.force_n),
            max_bending_moment_n_m: column(&self.max_bending_moment, |s| s.moment_n_m),
            max_axial_tension_n: column(&self.max_axial_tension, |s| s.euler_load_n),
        }
    }
}

/// Summaries in SI units (physical bases only), one entry per row of the study.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SummaryTableSi {
    /// Height above the bunton below the impact where the skip leaves the guide, m.
    pub rebound_position_m: Vec<f64>,
    /// Contact time, s.
    pub contact_time_s: Vec<f64>,
    /// Rebound velocity, m/s (positive away from the guide).
    pub rebound_velocity_m_s: Vec<f64>,
    /// Largest corner displacement, m.
    pub max_displacement_m: Vec<f64>,
    /// Largest skip force, N.
    pub max_skip_force_n: Vec<f64>,
    /// Largest bunton force, N.
    pub max_bunton_force_n: Vec<f64>,
    /// Largest bending moment, N·m.
    pub max_bending_moment_n_m: Vec<f64>,
    /// Largest induced axial tension, N.
    pub max_axial_tension_n: Vec<f64>,
}

impl SummaryTableSi {
    /// `(name, column)` pairs in document order.
    pub fn columns(&self) -> Vec<(&'static str, &[f64])> {
        vec![
            ("rebound_position_m", &self.rebound_position_m),
            ("contact_time_s", &self.contact_time_s),
            ("rebound_velocity_m_s", &self.rebound_velocity_m_s),
            ("max_displacement_m", &self.max_displacement_m),
            ("max_skip_force_n", &self.max_skip_force_n),
            ("max_bunton_force_n", &self.max_bunton_force_n),
            ("max_bending_moment_n_m", &self.max_bending_moment_n_m),
            ("max_axial_tension_n", &self.max_axial_tension_n),
        ]
    }
}

/// Ratios of the responses of two tables row by row (numerator over denominator): the
/// amplification factors of the thesis' tables 4.1–4.5 (result at `p` over result at `p = 0`)
/// and the guide-model comparison (figs 4.12–4.19). Ratios are unit-free, so the same in SI.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RatioTable {
    /// Ratio of contact times.
    pub contact_time: Vec<f64>,
    /// Ratio of rebound velocities.
    pub rebound_velocity: Vec<f64>,
    /// Ratio of largest displacements.
    pub max_displacement: Vec<f64>,
    /// Ratio of largest skip forces.
    pub max_skip_force: Vec<f64>,
    /// Ratio of largest bunton forces.
    pub max_bunton_force: Vec<f64>,
    /// Ratio of largest bending moments.
    pub max_bending_moment: Vec<f64>,
}

impl RatioTable {
    /// Row-by-row ratios `numerator[i] / denominator[i]` of two equally long tables.
    pub fn of(numerator: &SummaryTable, denominator: &SummaryTable) -> Self {
        assert_eq!(numerator.len(), denominator.len(), "ratio of tables of different lengths");
        let ratio = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x / y).collect::<Vec<f64>>();
        RatioTable {
            contact_time: ratio(&numerator.contact_time, &denominator.contact_time),
            rebound_velocity: ratio(&numerator.rebound_velocity, &denominator.rebound_velocity),
            max_displacement: ratio(&numerator.max_displacement, &denominator.max_displacement),
            max_skip_force: ratio(&numerator.max_skip_force, &denominator.max_skip_force),
            max_bunton_force: ratio(&numerator.max_bunton_force, &denominator.max_bunton_force),
            max_bending_moment: ratio(&numerator.max_bending_moment, &denominator.max_bending_moment),
        }
    }

    /// `(name, column)` pairs in document order.
    pub fn columns(&self) -> Vec<(&'static str, &[f64])> {
        vec![
            ("contact_time", &self.contact_time),
            ("rebound_velocity", &self.rebound_velocity),
            ("max_displacement", &self.max_displacement),
            ("max_skip_force", &self.max_skip_force),
            ("max_bunton_force", &self.max_bunton_force),
            ("max_bending_moment", &self.max_bending_moment),
        ]
    }
}
