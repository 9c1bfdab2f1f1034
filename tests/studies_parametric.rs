//! Parametric trends of the thesis' conclusions for the datum shaft (model.md §8–9, thesis
//! figs 4.20–4.31), each point at its worst impact position, for p = 0, 0.3, 0.6, 0.9.
//!
//! Ranges: model.md does not restate the thesis' axis ranges, so each parameter is varied
//! over a range about its datum value that covers real shafts: skip effective mass 3–12 t
//! (datum 6.95 t), guide midspan stiffness 200–800 kN/m (427), bunton stiffness
//! 5 000–50 000 kN/m (26 330), bunton spacing 4–8 m (6.1), hoisting speed 5–20 m/s (15.24),
//! axial spring stiffness 0–100 000 kN/m (49 145; 0 = no secondary stiffening). Six evenly
//! spaced values each. Comparisons are of SI values (the scales change with the parameter).
//!
//! The thesis' conclusions hold as stated for the design values — bunton force, skip force
//! and rebound velocity — with one exception: at high p a longer span *lowers* the forces
//! (p is a fraction of the span's own Euler load, which falls as 1/l², while k̄ = EA/(k_a l)
//! falls too, so the axial springs restrain a long span relatively more). For the bending
//! moment and the displacement the picture differs in stated ways (second test).

use serde_json::{json, Value};
use shaftslam::studies::{ParametricRequest, ParametricResult, StudyLimits, Target};

fn datum() -> Value {
    json!({"physical": {
        "effective_mass_kg": 6950.0, "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3,
        "midspan_stiffness_n_per_m": 427e3, "bunton_stiffness_n_per_m": 26_330e3,
        "axial_spring_stiffness_n_per_m": 49_145e3, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0
    }})
}

const POINTS: usize = 6;
const P_VALUES: [f64; 4] = [0.0, 0.3, 0.6, 0.9];

fn study(parameter: &str, start: f64, stop: f64) -> ParametricResult {
    let request: ParametricRequest = serde_json::from_value(json!({
        "base": datum(), "parameter": parameter, "values": {"start": start, "stop": stop, "points": POINTS},
        "p_values": P_VALUES, "targets": Target::ALL
    }))
    .unwrap();
    request.normalise(&StudyLimits::default()).unwrap().run().unwrap()
}

/// The SI worst values of `target` at p index `pi` over the parameter values.
fn series(result: &ParametricResult, target: Target, pi: usize) -> Vec<f64> {
    let t = Target::ALL.iter().position(|&x| x == target).unwrap();
    (0..POINTS)
        .map(|v| {
            let i = (v * P_VALUES.len() + pi) * Target::ALL.len() + t;
            assert_eq!((result.target[i], result.p[i]), (target, P_VALUES[pi]));
            result.value_si[i]
        })
        .collect()
}

/// Strictly monotone (worst values are located to 1e-4 in ξ0, their noise is ~1e-8 relative,
/// and every step below changes them by more than 0.1 %).
fn rising(values: &[f64]) -> bool {
    values.windows(2).all(|w| w[1] > w[0])
}

fn falling(values: &[f64]) -> bool {
    values.windows(2).all(|w| w[1] < w[0])
}

/// Rises to a maximum strictly inside the range, then falls.
fn single_interior_peak(values: &[f64]) -> bool {
    let peak = (0..values.len()).max_by(|&i, &j| values[i].total_cmp(&values[j])).unwrap();
    peak > 0 && peak < values.len() - 1 && rising(&values[..=peak]) && falling(&values[peak..])
}

const DESIGN_VALUES: [Target; 3] = [Target::BuntonForce, Target::SkipForce, Target::ReboundVelocity];

#[test]
fn design_values_follow_the_thesis_trends() {
    let cases: [(&str, f64, f64, bool); 6] = [
        ("effective_mass_kg", 3000.0, 12000.0, true),
        ("bunton_stiffness_n_per_m", 5e6, 50e6, true),
        ("span_m", 4.0, 8.0, true),
        ("hoisting_speed_m_s", 5.0, 20.0, true),
        ("midspan_stiffness_n_per_m", 200e3, 800e3, false),
        ("axial_spring_stiffness_n_per_m", 0.0, 100e6, false),
    ];
    for (parameter, start, stop, raises) in cases {
        let result = study(parameter, start, stop);
        assert!(result.converged.iter().all(|&c| c));
        for target in DESIGN_VALUES {
            for (pi, p) in P_VALUES.iter().enumerate() {
                let values = series(&result, target, pi);
                let label = format!("{parameter}, {target:?}, p = {p}: {values:?}");
                if parameter == "span_m" && *p >= 0.6 {
                    continue; // the span's exception, checked below
                }
                assert!(if raises { rising(&values) } else { falling(&values) }, "{label}");
            }
        }
        if parameter == "span_m" {
            // p = 0.6: still higher at 8 m than at 4 m (by > 10 %) but saturating, the skip
            // force even dipping by < 0.2 % over the last step; p = 0.9: the forces fall
            // with the span and the rebound velocity peaks inside the range.
            for target in DESIGN_VALUES {
                let at_06 = series(&result, target, 2);
                assert!(at_06[POINTS - 1] > 1.1 * at_06[0], "span, {target:?}, p = 0.6: {at_06:?}");
                let at_09 = series(&result, target, 3);
                if target == Target::ReboundVelocity {
                    let peak = at_09.iter().copied().fold(f64::MIN, f64::max);
                    assert!(
                        peak > at_09[0] && peak > at_09[POINTS - 1],
                        "span, rebound at p = 0.9: {at_09:?}"
                    );
                } else {
                    assert!(falling(&at_09), "span, {target:?}, p = 0.9: {at_09:?}");
                }
            }
        }
    }
}

#[test]
fn bending_moment_and_displacement_trends() {
    // Bending moment: rises with skip mass, bunton stiffness, spacing and speed at every p,
    // falls with guide stiffness except at p = 0.9 (where a stiffer guide, with a higher
    // Euler load, carries more axial force through its deflection), and is *not* monotone in
    // the axial spring stiffness: from no springs to weak springs it rises (the stiffened
    // midspan attracts a larger force where ξ(1−ξ) is largest), peaks inside 0–100 000 kN/m
    // (between 20 000 and 60 000 kN/m at p = 0, near 20 000 kN/m at p ≥ 0.3), then falls.
    // Displacement: rises with mass and spacing, falls with guide, bunton and axial spring
    // stiffness and (slightly) with speed — a faster skip leaves before the guide is fully
    // deflected.
    let moment = Target::BendingMoment;
    let displacement = Target::Displacement;
    let mass = study("effective_mass_kg", 3000.0, 12000.0);
    let guide = study("midspan_stiffness_n_per_m", 200e3, 800e3);
    let bunton = study("bunton_stiffness_n_per_m", 5e6, 50e6);
    let span = study("span_m", 4.0, 8.0);
    let speed = study("hoisting_speed_m_s", 5.0, 20.0);
    let springs = study("axial_spring_stiffness_n_per_m", 0.0, 100e6);
    for pi in 0..P_VALUES.len() {
        for result in [&mass, &bunton, &span, &speed] {
            assert!(rising(&series(result, moment, pi)), "{:?} p index {pi}", result.parameter);
        }
        let guide_moment = series(&guide, moment, pi);
        assert!(if pi < 3 { falling(&guide_moment) } else { rising(&guide_moment) }, "{guide_moment:?}");
        let spring_moment = series(&springs, moment, pi);
        assert!(single_interior_peak(&spring_moment), "axial springs: {spring_moment:?}");
        for result in [&mass, &span] {
            assert!(rising(&series(result, displacement, pi)));
        }
        for result in [&guide, &bunton, &springs, &speed] {
            assert!(falling(&series(result, displacement, pi)), "{:?} p index {pi}", result.parameter);
        }
    }
}

#[test]
fn the_span_changes_every_derived_parameter_with_the_second_moment_fixed() {
    // l → 2l with I fixed: k_g = 48EI/l³ falls 8×, so r = k_b/k_g rises 8×; ω falls √8×, so
    // V̄s = v_s/(ωl) changes by √8/2 and Ẏ0 = u0/(ω·sqrt(I/A)) by √8; k̄ = EA/(k_a l) halves.
    let request: ParametricRequest = serde_json::from_value(json!({
        "base": datum(), "parameter": "span_m", "values": {"values": [6.1, 12.2]}, "p_values": [0.3],
        "targets": ["bunton_force"]
    }))
    .unwrap();
    let result = request.normalise(&StudyLimits::default()).unwrap().run().unwrap();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
    assert!(close(result.r[1], 8.0 * result.r[0]));
    assert!(close(result.v_bar[1], result.v_bar[0] * 8f64.sqrt() / 2.0));
    assert!(close(result.y_dot0[1], result.y_dot0[0] * 8f64.sqrt()));
    assert!(close(result.k_bar[1].unwrap(), result.k_bar[0].unwrap() / 2.0));
    assert_eq!(result.parameter_value, vec![6.1, 12.2]);
}

#[test]
fn zero_axial_spring_stiffness_is_the_linear_guide_and_amplification_is_per_value() {
    let request: ParametricRequest = serde_json::from_value(json!({
        "base": datum(), "parameter": "axial_spring_stiffness_n_per_m", "values": {"values": [0.0, 49_145e3]},
        "p_values": [0.6], "targets": ["bunton_force"], "amplification": true, "compare_with": {"continuity_factor": 1.0}
    }))
    .unwrap();
    let result = request.normalise(&StudyLimits::default()).unwrap().run().unwrap();
    assert_eq!(result.k_bar[0], None);
    // At k_a = 0 the study's guide *is* the comparison guide (linear, factor 1): same search,
    // same events, same worst value.
    let comparison = result.comparison.as_ref().unwrap();
    assert_eq!(comparison.value[0], result.value[0]);
    assert!(comparison.ratio[1] < 1.0);
    let amplification = result.amplification.unwrap();
    assert_eq!(amplification.len(), 2);
    assert!(amplification.iter().all(|&a| a > 1.0));
}
