//! Shared requests of the sustained-slamming tests: the datum skip of sustained.md §6.
#![allow(dead_code)]

use serde_json::{json, Value};
use shaftslam::sustained::{NormalisedSustained, SustainedLimits, SustainedRequest};

/// The datum skip of sustained.md §6 as a JSON document, with `p`, clearance, model and spans.
pub fn datum_json(model: &str, p: f64, clearance_m: f64, spans: f64) -> Value {
    json!({
        "physical": {
            "skip": { "mass_kg": 20000.0, "inertia_kg_m2": 2.5e5, "top_plate_above_cg_m": 6.0, "bottom_plate_below_cg_m": 6.0 },
            "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3,
            "midspan_stiffness_n_per_m": 427000.0, "bunton_stiffness_n_per_m": 2.633e7,
            "axial_spring_stiffness_n_per_m": 4.9145e7, "axial_load_ratio": p,
            "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0, "impact_position": 0.5,
            "clearance_a_m": clearance_m, "clearance_b_m": clearance_m },
        "model": model,
        "spans": spans,
        "history": { "points": 0 }
    })
}

/// Parses and normalises a request document with the default limits.
pub fn normalised(document: Value) -> NormalisedSustained {
    let request: SustainedRequest = serde_json::from_value(document).expect("a valid request document");
    request.normalise(&SustainedLimits::default()).expect("a valid request")
}

/// `|a − b| ≤ relative·|b| + absolute`, with a message.
pub fn close(what: &str, a: f64, b: f64, relative: f64, absolute: f64) {
    assert!(
        (a - b).abs() <= relative * b.abs() + absolute,
        "{what}: {a} against {b} (difference {:e})",
        a - b
    );
}
