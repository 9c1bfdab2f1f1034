//! Bad input is rejected with every offending field named by JSON pointer, its value and the
//! allowed range; physical inputs reduce to the documented dimensionless parameters.

use serde_json::json;
use shaftslam::{simulate, Case, Limits};

fn case(value: serde_json::Value) -> Case {
    serde_json::from_value(value).expect("structurally valid case document")
}

fn pointers(value: serde_json::Value) -> Vec<String> {
    match case(value).normalise(&Limits::default()) {
        Ok(_) => vec![],
        Err(invalid) => invalid.errors.into_iter().map(|e| e.pointer).collect(),
    }
}

fn datum_physical() -> serde_json::Value {
    json!({
        "effective_mass_kg": 6950.0, "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3,
        "midspan_stiffness_n_per_m": 427e3, "bunton_stiffness_n_per_m": 2.633e7,
        "axial_spring_stiffness_n_per_m": 4.9145e7, "axial_load_ratio": 0.45,
        "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0, "impact_position": 0.33
    })
}

fn valid_dimensionless() -> serde_json::Value {
    json!({"r": 61.663, "k_bar": 4.812, "p": 0.5, "v_bar": 0.3187, "xi0": 0.5, "y_dot0": 3.41})
}

#[test]
fn each_out_of_range_dimensionless_parameter_is_named() {
    let bad = [
        ("r", json!(0.0)),
        ("r", json!(-3.0)),
        ("k_bar", json!(0.0)),
        ("p", json!(1.0)),
        ("p", json!(1.5)),
        ("v_bar", json!(0.0)),
        ("xi0", json!(1.0)),
        ("xi0", json!(-0.1)),
        ("y_dot0", json!(0.0)),
        // Subnormal: no digits left for the error control (it rejected every step until the
        // budget ran out); the domain starts at 1e-100.
        ("y_dot0", json!(5e-324)),
        ("y_dot0", json!(1e-101)),
        ("r", json!(1e7)),
        // An infinite (5e-324) or absurdly soft bunton: the domain starts at r = 1e-6.
        ("r", json!(5e-324)),
        ("r", json!(9e-7)),
    ];
    for (field, value) in bad {
        let mut d = valid_dimensionless();
        d[field] = value.clone();
        let errors = case(json!({ "dimensionless": d })).normalise(&Limits::default()).unwrap_err().errors;
        assert_eq!(errors.len(), 1, "{field} = {value}: {errors:?}");
        assert_eq!(errors[0].pointer, format!("/dimensionless/{field}"));
        assert_eq!(errors[0].value, value.as_f64().map(|v| json!(v)).unwrap());
        assert!(!errors[0].allowed.is_empty());
    }
}

#[test]
fn every_problem_is_reported_at_once() {
    let found = pointers(
        json!({"dimensionless": {"r": -1.0, "p": 2.0, "v_bar": 0.3, "xi0": 0.5}, "solver": {"fourier_terms": 0, "time_step": 0.01}, "history": {"points": 1_000_000}}),
    );
    for expected in [
        "/dimensionless/r",
        "/dimensionless/p",
        "/dimensionless/y_dot0",
        "/solver/fourier_terms",
        "/solver/time_step",
        "/history/points",
    ] {
        assert!(found.iter().any(|p| p == expected), "{expected} missing from {found:?}");
    }
}

#[test]
fn missing_physical_fields_and_alternatives_are_named() {
    let found = pointers(json!({"physical": {"span_m": 6.1}}));
    for expected in [
        "/physical/youngs_modulus_pa",
        "/physical/area_m2",
        "/physical/second_moment_m4",
        "/physical/bunton_stiffness_n_per_m",
        "/physical/axial_load_ratio",
        "/physical/effective_mass_kg",
        "/physical/hoisting_speed_m_s",
        "/physical/impact_velocity_m_s",
        "/physical/impact_position",
    ] {
        assert!(found.iter().any(|p| p == expected), "{expected} missing from {found:?}");
    }
    let mut both = datum_physical();
    both["second_moment_m4"] = json!(1.0096e-5);
    assert_eq!(pointers(json!({ "physical": both })), ["/physical/midspan_stiffness_n_per_m"]);
    assert_eq!(
        pointers(json!({ "physical": datum_physical(), "dimensionless": valid_dimensionless() })),
        ["/physical"]
    );
    assert_eq!(pointers(json!({})), ["/dimensionless"]);
}

#[test]
fn a_buckled_guide_is_an_error_not_a_number() {
    let mut physical = datum_physical();
    physical.as_object_mut().unwrap().remove("axial_load_ratio");
    physical["axial_force_n"] = json!(6.0e5); // above P_cr ≈ 5.36e5 N
    let errors = case(json!({ "physical": physical })).normalise(&Limits::default()).unwrap_err().errors;
    assert_eq!(errors.len(), 1);
    assert_eq!(errors[0].pointer, "/physical/axial_force_n");
    assert!(errors[0].message.contains("buckled"), "{}", errors[0].message);
    let mut physical = datum_physical();
    physical["axial_load_ratio"] = json!(1.0);
    assert_eq!(pointers(json!({ "physical": physical })), ["/physical/axial_load_ratio"]);
}

#[test]
fn derived_parameters_outside_the_domain_blame_their_physical_field() {
    let mut physical = datum_physical();
    physical["hoisting_speed_m_s"] = json!(1e5); // V̄s ≈ 2000 > 100
    let errors = case(json!({ "physical": physical })).normalise(&Limits::default()).unwrap_err().errors;
    assert_eq!(errors[0].pointer, "/physical/hoisting_speed_m_s");
    assert!(errors[0].message.contains("v_bar"));
    let mut physical = datum_physical();
    physical.as_object_mut().unwrap().remove("impact_position");
    physical["impact_height_m"] = json!(6.1);
    assert_eq!(pointers(json!({ "physical": physical })), ["/physical/impact_height_m"]);
}

#[test]
fn unknown_fields_and_wrong_types_are_parse_errors() {
    assert!(
        serde_json::from_value::<Case>(json!({"dimensionless": valid_dimensionless(), "typo": 1})).is_err()
    );
    let mut d = valid_dimensionless();
    d["k_barr"] = json!(1.0);
    assert!(serde_json::from_value::<Case>(json!({ "dimensionless": d })).is_err());
    assert!(serde_json::from_value::<Case>(json!({"dimensionless": {"r": "61"}})).is_err());
    assert!(serde_json::from_value::<Case>(
        json!({"dimensionless": valid_dimensionless(), "solver": {"fourier_terms": "many"}})
    )
    .is_err());
}

/// The reduction of model.md §3 with the datum shaft's numbers (model.md §9 gives them).
#[test]
fn physical_reduction_of_the_datum_shaft() {
    let n = case(json!({ "physical": datum_physical() })).normalise(&Limits::default()).unwrap();
    let p = n.parameters;
    assert!((p.r - 61.662763).abs() < 1e-6);
    assert!((p.k_bar.unwrap() - 4.8121234).abs() < 1e-7);
    assert!((p.v_bar - 0.31873782).abs() < 1e-8);
    assert!((p.y_dot0 - 3.4100705).abs() < 1e-7);
    assert_eq!((p.p, p.xi0), (0.45, 0.33));
    // The same guide given by its second moment, the skip as a rigid body with l1 = 0, the
    // position as a height and the load as a force reduce to the same parameters.
    let scales = n.scales.unwrap();
    let second_moment = 427e3 * 6.1f64.powi(3) / (48.0 * 2.0e11);
    let mut alternative = datum_physical();
    let object = alternative.as_object_mut().unwrap();
    for field in ["midspan_stiffness_n_per_m", "effective_mass_kg", "impact_position", "axial_load_ratio"] {
        object.remove(field);
    }
    object.insert("second_moment_m4".into(), json!(second_moment));
    object.insert("skip".into(), json!({"mass_kg": 6950.0, "inertia_kg_m2": 1.0e4, "cg_to_corner_m": 0.0}));
    object.insert("impact_height_m".into(), json!(0.33 * 6.1));
    object.insert("axial_force_n".into(), json!(0.45 * scales.euler_load_n));
    let m = case(json!({ "physical": alternative })).normalise(&Limits::default()).unwrap().parameters;
    for (a, b) in [
        (m.r, p.r),
        (m.k_bar.unwrap(), p.k_bar.unwrap()),
        (m.p, p.p),
        (m.v_bar, p.v_bar),
        (m.xi0, p.xi0),
        (m.y_dot0, p.y_dot0),
    ] {
        assert!((a - b).abs() <= 1e-12 * b.abs(), "{a} vs {b}");
    }
}

/// [2.7]: m_e = m·I_G/(I_G + m·l1²).
#[test]
fn effective_mass_of_a_rigid_skip() {
    let mut physical = datum_physical();
    physical.as_object_mut().unwrap().remove("effective_mass_kg");
    physical["skip"] = json!({"mass_kg": 20_000.0, "inertia_kg_m2": 80_000.0, "cg_to_corner_m": 3.0});
    let n = case(json!({ "physical": physical })).normalise(&Limits::default()).unwrap();
    let expected = 20_000.0 * 80_000.0 / (80_000.0 + 20_000.0 * 9.0);
    assert!((n.scales.unwrap().effective_mass_kg - expected).abs() < 1e-9);
}

#[test]
fn ids_are_stable_and_distinguish_cases() {
    let a = case(json!({ "physical": datum_physical() })).normalise(&Limits::default()).unwrap();
    let b = case(json!({ "physical": datum_physical(), "guide_model": "secondary_stiffening", "solver": {"fourier_terms": 3, "method": "adaptive"}, "history": {"points": 200} })).normalise(&Limits::default()).unwrap();
    assert_eq!(a.id(), b.id(), "spelling out the defaults must not change the id");
    let c = case(json!({ "physical": datum_physical(), "history": {"points": 0} }))
        .normalise(&Limits::default())
        .unwrap();
    assert_ne!(a.id(), c.id());
    assert_eq!(a.id().len(), 64);
    let result = simulate(&a).unwrap();
    assert_eq!(result.id, a.id());
    let history = result.history.unwrap();
    assert_eq!(history.tau.len(), 200);
    assert!(history.columns().iter().all(|(_, c)| c.len() == 200));
    assert_eq!(result.history_si.unwrap().time_s.len(), 200);
    // −0 is 0: the same case, one id (the ids hash the normalised numbers' bits).
    let zeros = |zero: f64| {
        let mut parameters = valid_dimensionless();
        parameters["p"] = json!(zero);
        parameters["xi0"] = json!(zero);
        case(json!({ "dimensionless": parameters })).normalise(&Limits::default()).unwrap()
    };
    assert_eq!(zeros(-0.0).id(), zeros(0.0).id());
    assert_eq!(simulate(&zeros(-0.0)).unwrap().summary, simulate(&zeros(0.0)).unwrap().summary);
}

/// Sizes each valid alone whose combination leaves floating point (schemathesis sent 5e-324
/// for all of them): one problem at the guide, naming the derived quantities, not a NaN range.
#[test]
fn guide_sizes_outside_floating_point_range_are_named_at_the_guide() {
    let mut tiny = datum_physical();
    for field in ["span_m", "youngs_modulus_pa", "area_m2"] {
        tiny[field] = json!(5e-324);
    }
    tiny["midspan_stiffness_n_per_m"] = json!(5e-324);
    tiny["axial_force_n"] = json!(1.0);
    tiny.as_object_mut().unwrap().remove("axial_load_ratio");
    let invalid = case(json!({ "physical": tiny })).normalise(&Limits::default()).unwrap_err();
    let guide = invalid.errors.iter().find(|e| e.pointer == "/physical").expect("a problem at the guide");
    assert!(guide.message.contains("Euler load"), "{guide:?}");
    for e in &invalid.errors {
        assert!(!e.allowed.contains("NaN") && !e.message.contains("NaN"), "{e:?}");
    }
}
