//! Studies cut into units (what the shared work queue hands out): each chunk of units computed
//! on its own, its outputs sent through JSON as between replicas, and the study assembled from
//! them must be the one-process result to the bit — for every kind, with amplification and
//! the comparison guide (which add units of their own).

use serde_json::json;
use shaftslam::studies::{
    chunks, ImpactSweepRequest, ParametricRequest, Progress, UnitOutput, Units, WorstCaseRequest,
};

fn base() -> serde_json::Value {
    json!({"physical": {"effective_mass_kg": 6950, "span_m": 6.1, "youngs_modulus_pa": 2.0e11,
        "area_m2": 7.213e-3, "midspan_stiffness_n_per_m": 427000, "bunton_stiffness_n_per_m": 2.633e7,
        "axial_spring_stiffness_n_per_m": 4.9145e7, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0}})
}

/// Runs `study` chunk by chunk (chunks of about `events_per_chunk` events), each chunk's
/// outputs through JSON, and assembles them.
fn chunked<U: Units<Unit = UnitOutput>>(study: &U, events_per_chunk: usize) -> (U::Output, usize) {
    let progress = Progress::new();
    let events = shaftslam::studies::Events::new(&progress);
    let ranges = chunks(&study.unit_costs(), events_per_chunk);
    let mut outputs = Vec::new();
    for range in &ranges {
        let computed = study.run_units(range.clone(), &events).unwrap();
        let wire = serde_json::to_vec(&computed).unwrap();
        outputs.extend(serde_json::from_slice::<Vec<UnitOutput>>(&wire).unwrap());
    }
    (study.assemble(outputs).unwrap(), ranges.len())
}

/// The JSON of a result, as the service serves it: equal bytes mean equal bits.
fn bytes(result: &impl serde::Serialize) -> Vec<u8> {
    serde_json::to_vec(result).unwrap()
}

#[test]
fn a_chunked_sweep_is_the_one_process_sweep() {
    let request: ImpactSweepRequest = serde_json::from_value(json!({
        "base": base(), "p_values": [0.3, 0.9], "xi0": {"values": [0.1, 0.45, 0.8]},
        "amplification": true, "compare_with": {"continuity_factor": 1.9}
    }))
    .unwrap();
    let study = request.normalise(&Default::default()).unwrap();
    let (assembled, n_chunks) = chunked(&study, 4);
    // (2 p + the reference p = 0) × 3 positions, for two guides: 18 events in chunks of 4.
    assert_eq!(n_chunks, 5);
    assert_eq!(bytes(&assembled), bytes(&study.run().unwrap()));
}

#[test]
fn a_chunked_worst_case_study_is_the_one_process_study() {
    let request: WorstCaseRequest = serde_json::from_value(json!({
        "base": base(), "p_values": [0.5], "targets": ["bunton_force", "rebound_velocity"],
        "search": {"scan_points": 12}, "amplification": true, "compare_with": {"continuity_factor": 1.9}
    }))
    .unwrap();
    let study = request.normalise(&Default::default()).unwrap();
    // One search per chunk: main at 0.5 and at the reference 0, comparison at 0.5.
    let (assembled, n_chunks) = chunked(&study, 1);
    assert_eq!(n_chunks, 3);
    assert_eq!(bytes(&assembled), bytes(&study.run().unwrap()));
}

#[test]
fn a_chunked_parametric_study_is_the_one_process_study() {
    let request: ParametricRequest = serde_json::from_value(json!({
        "base": base(), "parameter": "effective_mass_kg", "values": {"start": 4000, "stop": 9000, "points": 3},
        "p_values": [0.6], "targets": ["bunton_force"], "search": {"scan_points": 10},
        "amplification": true, "compare_with": {"continuity_factor": 1.9}
    }))
    .unwrap();
    let study = request.normalise(&Default::default()).unwrap();
    let costs = study.unit_costs();
    // Three values × (main at 0.6 and 0, comparison at 0.6).
    assert_eq!(costs.len(), 9);
    let (assembled, n_chunks) = chunked(&study, 2 * costs[0]);
    assert_eq!(n_chunks, 5);
    assert_eq!(bytes(&assembled), bytes(&study.run().unwrap()));
}

#[test]
fn outputs_of_the_wrong_count_or_kind_are_refused() {
    let request: ImpactSweepRequest =
        serde_json::from_value(json!({"base": base(), "p_values": [0.3], "xi0": {"values": [0.2, 0.4]}}))
            .unwrap();
    let study = request.normalise(&Default::default()).unwrap();
    let progress = Progress::new();
    let events = shaftslam::studies::Events::new(&progress);
    let mut outputs = study.run_units(0..2, &events).unwrap();
    assert!(study.assemble(outputs[..1].to_vec()).is_err());
    let worst: WorstCaseRequest = serde_json::from_value(json!({
        "base": base(), "p_values": [0.3], "targets": ["bunton_force"], "search": {"scan_points": 8}
    }))
    .unwrap();
    let worst = worst.normalise(&Default::default()).unwrap();
    let search = worst.run_units(0..1, &events).unwrap();
    outputs[1] = search[0].clone();
    assert!(study.assemble(outputs).is_err());
}
