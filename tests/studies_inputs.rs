//! Study requests: every bad field reported at once with its JSON pointer, unknown fields
//! rejected, inputs the study sets itself refused in the base, limits enforced.

use serde_json::{json, Value};
use shaftslam::studies::{ImpactSweepRequest, ParametricRequest, StudyLimits, WorstCaseRequest};
use shaftslam::InvalidCase;

fn datum() -> Value {
    json!({"physical": {
        "effective_mass_kg": 6950.0, "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3,
        "midspan_stiffness_n_per_m": 427e3, "bunton_stiffness_n_per_m": 26_330e3,
        "axial_spring_stiffness_n_per_m": 49_145e3, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0
    }})
}

fn pointers(invalid: InvalidCase) -> Vec<String> {
    let mut p: Vec<String> = invalid.errors.into_iter().map(|e| e.pointer).collect();
    p.sort();
    p
}

fn sweep_errors(request: Value) -> Vec<String> {
    let request: ImpactSweepRequest = serde_json::from_value(request).unwrap();
    pointers(request.normalise(&StudyLimits::default()).unwrap_err())
}

#[test]
fn every_bad_field_of_a_sweep_is_reported_at_once() {
    let mut base = datum();
    base["physical"]["span_m"] = json!(-1.0);
    base["physical"]["impact_position"] = json!(0.3);
    let errors = sweep_errors(json!({
        "base": base, "p_values": [0.0, 1.0, 0.5, -200.0], "xi0": {"start": 0.0, "stop": 0.95, "step": 0.0},
        "compare_with": {"continuity_factor": 0.5}
    }));
    assert_eq!(
        errors,
        vec![
            "/base/physical/impact_position",
            "/base/physical/span_m",
            "/compare_with/continuity_factor",
            "/p_values/1",
            "/p_values/3",
            "/xi0/step",
        ]
    );
}

#[test]
fn the_axial_load_is_given_once_and_the_base_load_is_a_one_value_family() {
    let mut base = datum();
    base["physical"]["axial_load_ratio"] = json!(0.45);
    assert_eq!(sweep_errors(json!({"base": base, "p_values": [0.3]})), vec!["/p_values"]);
    let request: ImpactSweepRequest =
        serde_json::from_value(json!({"base": base, "xi0": {"values": [0.33]}})).unwrap();
    let sweep = request.normalise(&StudyLimits::default()).unwrap();
    assert_eq!(sweep.p_values, vec![0.45]);
    // Without any axial load: the thesis' family.
    let request: ImpactSweepRequest = serde_json::from_value(json!({"base": datum()})).unwrap();
    assert_eq!(request.normalise(&StudyLimits::default()).unwrap().p_values, vec![0.0, 0.3, 0.6, 0.9]);
}

#[test]
fn grids_are_bounded_and_well_formed() {
    assert_eq!(
        sweep_errors(json!({"base": datum(), "xi0": {"values": [0.2, 1.0, -0.1]}})),
        vec!["/xi0/values/1", "/xi0/values/2"]
    );
    assert_eq!(sweep_errors(json!({"base": datum(), "xi0": {"values": []}})), vec!["/xi0/values"]);
    assert_eq!(
        sweep_errors(json!({"base": datum(), "xi0": {"values": [0.2], "step": 0.1}})),
        vec!["/xi0/values"]
    );
    assert_eq!(
        sweep_errors(json!({"base": datum(), "xi0": {"start": 0.5, "stop": 0.2, "step": 0.1}})),
        vec!["/xi0/stop"]
    );
    assert_eq!(
        sweep_errors(json!({"base": datum(), "xi0": {"start": 0.0, "stop": 0.9, "step": 1e-6}})),
        vec!["/xi0/step"]
    );
    let request: ImpactSweepRequest =
        serde_json::from_value(json!({"base": datum(), "xi0": {"start": 0.1, "stop": 0.3, "step": 0.05}}))
            .unwrap();
    let sweep = request.normalise(&StudyLimits::default()).unwrap();
    assert_eq!(sweep.xi0_values, vec![0.1, 0.15, 0.2, 0.25, 0.3]);
    assert_eq!(sweep.cost().max_events, 20);
}

#[test]
fn the_event_limit_refuses_a_study_before_it_runs() {
    let request: ImpactSweepRequest = serde_json::from_value(json!({"base": datum()})).unwrap();
    let limits = StudyLimits { max_events: 79, ..StudyLimits::default() };
    let invalid = request.normalise(&limits).unwrap_err();
    assert_eq!(invalid.errors.len(), 1);
    assert_eq!(invalid.errors[0].pointer, "");
    assert_eq!(invalid.errors[0].value, json!(80));
    assert!(request.normalise(&StudyLimits { max_events: 80, ..StudyLimits::default() }).is_ok());
}

#[test]
fn unknown_fields_are_parse_errors_at_every_level() {
    for request in [
        json!({"base": datum(), "p_value": [0.3]}),
        json!({"base": datum(), "xi0": {"from": 0.0}}),
        json!({"base": {"physical": datum()["physical"], "history": {"points": 10}}}),
        json!({"base": datum(), "compare_with": {"factor": 1.9}}),
    ] {
        assert!(serde_json::from_value::<ImpactSweepRequest>(request.clone()).is_err(), "{request}");
    }
    assert!(
        serde_json::from_value::<WorstCaseRequest>(json!({"base": datum(), "targets": ["bunton"]})).is_err()
    );
    assert!(serde_json::from_value::<WorstCaseRequest>(json!({"base": datum(), "search": {"points": 4}}))
        .is_err());
    assert!(
        serde_json::from_value::<ParametricRequest>(json!({"base": datum(), "parameter": "mass"})).is_err()
    );
}

#[test]
fn worst_case_search_settings_and_targets_are_checked() {
    let request: WorstCaseRequest = serde_json::from_value(json!({
        "base": {"dimensionless": {"r": 61.663, "k_bar": 4.812, "v_bar": 0.3187, "y_dot0": 3.41, "xi0": 0.5}},
        "targets": ["bunton_force", "bunton_force"],
        "search": {"scan_points": 2, "refine": 0, "tolerance": 0.5}
    }))
    .unwrap();
    assert_eq!(
        pointers(request.normalise(&StudyLimits::default()).unwrap_err()),
        vec![
            "/base/dimensionless/xi0",
            "/search/refine",
            "/search/scan_points",
            "/search/tolerance",
            "/targets/1",
        ]
    );
}

#[test]
fn a_parametric_study_needs_a_physical_base_and_valid_values() {
    let request: ParametricRequest = serde_json::from_value(json!({
        "base": {"dimensionless": {"r": 61.663, "k_bar": 4.812, "v_bar": 0.3187, "y_dot0": 3.41}},
        "parameter": "span_m", "values": {"values": [6.1]}
    }))
    .unwrap();
    assert_eq!(pointers(request.normalise(&StudyLimits::default()).unwrap_err()), vec!["/base/physical"]);
    let request: ParametricRequest = serde_json::from_value(json!({
        "base": datum(), "parameter": "effective_mass_kg", "values": {"values": [6950.0, -1.0, 0.0]}
    }))
    .unwrap();
    assert_eq!(
        pointers(request.normalise(&StudyLimits::default()).unwrap_err()),
        vec!["/values/values/1", "/values/values/2"]
    );
    // 0 is allowed for the axial springs (no secondary stiffening).
    let request: ParametricRequest = serde_json::from_value(json!({
        "base": datum(), "parameter": "axial_spring_stiffness_n_per_m", "values": {"values": [0.0]}
    }))
    .unwrap();
    assert!(request.normalise(&StudyLimits::default()).is_ok());
    // A value whose reduced parameters leave the model's domain is blamed on the value: a
    // bunton 1e9 times stiffer than the guide gives r > 1e6.
    let request: ParametricRequest = serde_json::from_value(json!({
        "base": datum(), "parameter": "bunton_stiffness_n_per_m", "values": {"values": [26_330e3, 1e15]}
    }))
    .unwrap();
    let invalid = request.normalise(&StudyLimits::default()).unwrap_err();
    assert_eq!(pointers(invalid.clone()), vec!["/values/values/1"]);
    assert!(invalid.errors[0].message.contains("bunton_stiffness_n_per_m"), "{}", invalid.errors[0].message);
    // Missing parameter and values are named.
    let request: ParametricRequest = serde_json::from_value(json!({"base": datum()})).unwrap();
    assert_eq!(
        pointers(request.normalise(&StudyLimits::default()).unwrap_err()),
        vec!["/parameter", "/values"]
    );
}

#[test]
fn parameter_ranges_expand_evenly_and_the_cost_is_known() {
    let request: ParametricRequest = serde_json::from_value(json!({
        "base": datum(), "parameter": "hoisting_speed_m_s", "values": {"start": 5.0, "stop": 20.0, "points": 4},
        "targets": ["bunton_force"], "amplification": true
    }))
    .unwrap();
    let study = request.normalise(&StudyLimits::default()).unwrap();
    assert_eq!(study.parameter_values, vec![5.0, 10.0, 15.0, 20.0]);
    let one = study.search.cost(1);
    // 4 values × 4 p (p = 0 already in the family) × one search each.
    assert_eq!(study.cost().max_events, 16 * one.max_events);
    let result = study.run().unwrap();
    assert!(result.events <= study.cost().expected_events);
    assert_eq!(result.value.len(), 16);
}

#[test]
fn study_ids_are_stable_distinguish_studies_and_share_the_case_cache() {
    let sweep = |request: Value| {
        let request: ImpactSweepRequest = serde_json::from_value(request).unwrap();
        request.normalise(&StudyLimits::default()).unwrap()
    };
    let a = sweep(json!({"base": datum()}));
    // The defaults written out mean the same study.
    let b = sweep(
        json!({"base": datum(), "p_values": [0.0, 0.3, 0.6, 0.9], "xi0": {"start": 0.0, "stop": 0.95, "step": 0.05}}),
    );
    assert_eq!(a.id(), b.id());
    assert_eq!(a.id().len(), 64);
    assert_ne!(a.id(), sweep(json!({"base": datum(), "amplification": true})).id());
    assert_ne!(a.id(), sweep(json!({"base": datum(), "p_values": [0.0, 0.3, 0.6, 0.91]})).id());
    let worst: WorstCaseRequest = serde_json::from_value(json!({"base": datum()})).unwrap();
    assert_ne!(a.id(), worst.normalise(&StudyLimits::default()).unwrap().id());
    // Each event of a study is the summary-only single case: same normalised case, same id.
    let mut physical = datum()["physical"].clone();
    physical["axial_load_ratio"] = json!(0.6);
    physical["impact_position"] = json!(0.35);
    let case: shaftslam::Case =
        serde_json::from_value(json!({"physical": physical, "history": {"points": 0}})).unwrap();
    let single = case.normalise(&shaftslam::Limits::default()).unwrap();
    assert_eq!(a.base.case_at(0.6, 0.35), single);
    assert_eq!(a.base.case_at(0.6, 0.35).id(), single.id());
}
