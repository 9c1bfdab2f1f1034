//! Sustained slamming against the visible reference values of sustained.md §7 (an independent
//! scipy computation at tolerance 1e-12) and against the single event of model.md.

mod sustained_support;

use shaftslam::case::Case;
use shaftslam::sustained::simulate;
use sustained_support::{close, datum_json, normalised};

/// One row of the §7 tables: guide, plate, start height (m), rebound velocity (m/s), max skip
/// force (N), max bunton force (N).
type Row = (&'static str, &'static str, f64, f64, f64, f64);

/// The tolerances: the table is printed to 7–8 significant digits for heights and velocities
/// and to the newton for forces, so each comparison allows half a unit of the last printed
/// digit on top of 1e-6 relative (the agreement sustained.md expects of the first contacts;
/// later contacts amplify input differences, and the table's own rounding is of the same
/// order: ±0.5 N of 446 253 N is 1.1e-6).
fn check(rows: &[Row], model: &str) {
    let case = normalised(datum_json(model, 0.3, 0.015, 3.0));
    let result = simulate(&case, &|_| true).expect("the reference run completes");
    let c = &result.contacts;
    assert!(c.len() >= rows.len(), "{} contacts", c.len());
    for (i, &(guide, plate, start, rebound, skip, bunton)) in rows.iter().enumerate() {
        assert_eq!(c.guide[i], guide, "row {i} guide");
        assert_eq!(c.plate[i], plate, "row {i} plate");
        close(&format!("row {i} start height"), c.start_height_m[i], start, 1e-6, 5e-7);
        close(&format!("row {i} rebound velocity"), c.rebound_velocity_m_s[i], rebound, 1e-6, 5e-8);
        close(&format!("row {i} max skip force"), c.max_skip_force_n[i], skip, 1e-6, 0.5);
        close(&format!("row {i} max bunton force"), c.max_bunton_force_n[i], bunton, 1e-6, 0.5);
    }
}

#[test]
fn corner_model_matches_the_reference_table() {
    check(
        &[
            ("A", "top", 0.0, 3.5747149, 446_253.0, 422_778.0),
            ("B", "top", 3.093515, 0.954463, 520_948.0, 498_674.0),
            ("A", "top", 6.174676, 3.4877906, 452_690.0, 430_382.0),
            ("B", "top", 9.209036, 0.9389022, 475_748.0, 453_802.0),
        ],
        "corner",
    );
}

#[test]
fn rigid_skip_matches_the_reference_table() {
    check(
        &[
            ("A", "top", 0.0, 2.5917931, 561_619.0, 544_146.0),
            ("A", "bottom", 1.973683, 1.7574348, 934_089.0, 931_466.0),
            ("B", "top", 3.269203, 3.8958831, 289_646.0, 255_490.0),
            ("B", "bottom", 3.481548, 1.4886228, 173_233.0, 103_137.0),
        ],
        "rigid_skip",
    );
}

/// The corner model with a free play too wide for a second contact: its one contact is the
/// single event of model.md with `m_e`, as `shaftslam::simulate` computes it (at a tight
/// tolerance, so that the comparison measures this engine, not the default's 1e-6).
fn single_event_agrees(p: f64, impact_position: f64) {
    let mut document = datum_json("corner", p, 1000.0, 3.0);
    document["physical"]["impact_position"] = impact_position.into();
    let run = simulate(&normalised(document), &|_| true).expect("the run completes");
    assert_eq!(run.contacts.len(), 1, "one contact only");
    let m_e = 20000.0 * 2.5e5 / (2.5e5 + 20000.0 * 36.0);
    let case: Case = serde_json::from_value(serde_json::json!({
        "physical": {
            "effective_mass_kg": m_e, "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3,
            "midspan_stiffness_n_per_m": 427000.0, "bunton_stiffness_n_per_m": 2.633e7,
            "axial_spring_stiffness_n_per_m": 4.9145e7, "axial_load_ratio": p,
            "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0, "impact_position": impact_position },
        "solver": { "tolerance": 1e-11 },
        "history": { "points": 0 }
    }))
    .unwrap();
    let single = shaftslam::simulate(&case.normalise(&shaftslam::Limits::default()).unwrap()).unwrap();
    let s = single.summary_si.expect("a physical case has an SI summary");
    let c = &run.contacts;
    let tolerance = 1e-6;
    close("rebound velocity", c.rebound_velocity_m_s[0], s.rebound_velocity_m_s, tolerance, 0.0);
    close("contact time", c.contact_time_s[0], s.contact_time_s, tolerance, 0.0);
    close("max skip force", c.max_skip_force_n[0], s.max_skip_force_n, tolerance, 0.0);
    close("max bunton force", c.max_bunton_force_n[0], s.max_bunton_force_n, tolerance, 0.0);
    close("max bending moment", c.max_bending_moment_n_m[0], s.max_bending_moment_n_m, tolerance, 0.0);
    close("max displacement", c.max_penetration_m[0], s.max_displacement_m, tolerance, 0.0);
    // The rebound position: the single event measures it from the bunton below the impact.
    let rebound_position_m = c.end_height_m[0] + impact_position * 6.1;
    close("rebound position", rebound_position_m, s.rebound_position_m, tolerance, 0.0);
    // The bunton of the largest force: the nearer one at the single event's located maximum.
    let xi = single.summary.locations.max_bunton_force.xi;
    assert_eq!(c.bunton_level[0], xi.round() as i64, "bunton level of the largest force (ξ = {xi})");
}

#[test]
fn infinite_free_play_reproduces_the_single_event() {
    for (p, xi0) in [(0.0, 0.5), (0.45, 0.33), (0.9, 0.85)] {
        single_event_agrees(p, xi0);
    }
}
