//! CSV form of study results: one line per row, the JSON columns side by side, numbers that
//! read back to the same `f64`.

use serde_json::{json, Value};
use shaftslam::studies::{ImpactSweepRequest, ParametricRequest, StudyLimits, WorstCaseRequest};

fn datum() -> Value {
    json!({"physical": {
        "effective_mass_kg": 6950.0, "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3,
        "midspan_stiffness_n_per_m": 427e3, "bunton_stiffness_n_per_m": 26_330e3,
        "axial_spring_stiffness_n_per_m": 49_145e3, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0
    }})
}

/// Header and rows of a CSV text; every line must have as many cells as the header.
fn parse(csv: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = csv.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows: Vec<Vec<String>> = lines.map(|l| l.split(',').map(String::from).collect()).collect();
    assert!(rows.iter().all(|r| r.len() == header.len()));
    (header, rows)
}

fn column<'a>(header: &[String], rows: &'a [Vec<String>], name: &str) -> Vec<&'a str> {
    let i = header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    rows.iter().map(|r| r[i].as_str()).collect()
}

#[test]
fn sweep_csv_has_every_column_and_round_trips() {
    let request: ImpactSweepRequest =
        serde_json::from_value(json!({"base": datum(), "amplification": true, "compare_with": {}})).unwrap();
    let result = request.normalise(&StudyLimits::default()).unwrap().run().unwrap();
    let (header, rows) = parse(&result.csv());
    assert_eq!(rows.len(), 80);
    // p, xi0, 13 summary, 8 SI, 6 amplification, 13 + 8 comparison, 6 comparison ratios.
    assert_eq!(header.len(), 2 + 13 + 8 + 6 + 13 + 8 + 6);
    let force: Vec<f64> =
        column(&header, &rows, "max_bunton_force_n").iter().map(|c| c.parse().unwrap()).collect();
    assert_eq!(force, result.summary_si.unwrap().max_bunton_force_n);
    let ratio = column(&header, &rows, "comparison_ratio_max_bunton_force");
    assert_eq!(ratio[7].parse::<f64>().unwrap(), result.comparison.unwrap().ratio.max_bunton_force[7]);
    assert_eq!(column(&header, &rows, "xi0")[3], "0.15");
}

#[test]
fn worst_case_and_parametric_csv_name_targets_and_missing_values() {
    let request: WorstCaseRequest =
        serde_json::from_value(json!({"base": datum(), "p_values": [0.0, 0.6], "amplification": true}))
            .unwrap();
    let result = request.normalise(&StudyLimits::default()).unwrap().run().unwrap();
    let (header, rows) = parse(&result.csv());
    assert_eq!(rows.len(), 4);
    assert_eq!(
        column(&header, &rows, "target"),
        vec!["bunton_force", "rebound_velocity", "bunton_force", "rebound_velocity"]
    );
    assert_eq!(column(&header, &rows, "converged"), vec!["true"; 4]);
    assert_eq!(column(&header, &rows, "amplification")[0], "1");

    let request: ParametricRequest = serde_json::from_value(json!({
        "base": datum(), "parameter": "axial_spring_stiffness_n_per_m", "values": {"values": [0.0, 49_145e3]},
        "p_values": [0.3], "targets": ["bunton_force"]
    }))
    .unwrap();
    let result = request.normalise(&StudyLimits::default()).unwrap().run().unwrap();
    let (header, rows) = parse(&result.csv());
    assert_eq!(header[0], "axial_spring_stiffness_n_per_m");
    let k_bar = column(&header, &rows, "k_bar");
    assert_eq!(k_bar[0], "", "no axial springs: empty cell");
    assert_eq!(k_bar[1].parse::<f64>().unwrap(), result.k_bar[1].unwrap());
}
