//! The static force–deflection curves (thesis figs 3.7–3.8).

use serde_json::json;
use shaftslam::engine::compliance::{GuideSeries, Station};
use shaftslam::engine::force::{beta_from_k_bar, bunton_compliance};
use shaftslam::engine::{force_deflection_curve, ForceLaw};
use shaftslam::{force_deflection, ForceDeflectionRequest, Limits};
use std::f64::consts::PI;

/// The one-term linear curve is the linear predictor [B.7] of the thesis,
/// K_L = 1/(96 sin²(πξ)/(π⁴(1−p)) + c_b), exactly.
#[test]
fn linear_one_term_curve_is_the_linear_predictor() {
    let (r, p, xi) = (61.66, 0.4, 0.37);
    let law = ForceLaw { r, p, beta: 0.0, series: GuideSeries::Fourier(1) };
    let k_l = 1.0 / (96.0 * (PI * xi).sin().powi(2) / (PI.powi(4) * (1.0 - p)) + bunton_compliance(xi, r));
    for point in force_deflection_curve(&law, xi, 4.0, 9) {
        assert!((point.force - k_l * point.displacement).abs() <= 1e-13 * point.force.abs().max(1e-300));
        assert!((point.stiffness - k_l).abs() <= 1e-13 * k_l);
    }
}

/// Secondary stiffening: the curve starts on the linear one (q = O(Y²)), lies above it, and
/// its tangent stiffness grows with the deflection (the guide stretches).
#[test]
fn secondary_stiffening_stiffens() {
    let (r, p, xi) = (61.66, 0.6, 0.5);
    let linear = ForceLaw { r, p, beta: 0.0, series: GuideSeries::Fourier(3) };
    let stiffening = ForceLaw { beta: beta_from_k_bar(Some(4.812)), ..linear };
    let a = force_deflection_curve(&linear, xi, 6.0, 61);
    let b = force_deflection_curve(&stiffening, xi, 6.0, 61);
    assert!((b[1].stiffness - a[1].stiffness).abs() < 1e-2 * a[1].stiffness);
    for (l, s) in a.iter().zip(&b).skip(1) {
        assert!(s.force > l.force, "at Y = {}", l.displacement);
    }
    for pair in b.windows(2) {
        assert!(pair[1].stiffness > pair[0].stiffness);
    }
    // And the stiffness at the end is the derivative of the curve (central difference).
    let n = b.len() - 2;
    let numeric = (b[n + 1].force - b[n - 1].force) / (b[n + 1].displacement - b[n - 1].displacement);
    assert!((numeric - b[n].stiffness).abs() < 1e-3 * numeric);
}

/// The document returns the three models; the continuity curve is that of a guide f times
/// stiffer (guide compliance g/f, buntons unchanged), in base-guide units.
#[test]
fn the_request_returns_three_models_in_base_units() {
    let request: ForceDeflectionRequest = serde_json::from_value(json!({
        "dimensionless": {"r": 61.66, "k_bar": 4.812, "p": 0.5}, "xi": 0.5, "max_displacement": 2.0, "points": 5
    }))
    .unwrap();
    let curves = force_deflection(&request, &Limits::default()).unwrap();
    let models: Vec<&str> = curves.curves.iter().map(|c| c.model.as_str()).collect();
    assert_eq!(models, ["secondary_stiffening", "linear", "linear_continuity"]);
    let station = Station::new(0.5);
    let g = GuideSeries::Fourier(3).compliance(&station, 0.5, 0.0).g;
    let c_b = bunton_compliance(0.5, 61.66);
    let continuity = &curves.curves[2];
    assert_eq!(continuity.continuity_factor, 1.9);
    let expected = 1.0 / (c_b + g / 1.9);
    assert!((continuity.force[4] / continuity.displacement[4] - expected).abs() < 1e-12 * expected);
    let bad: ForceDeflectionRequest =
        serde_json::from_value(json!({"dimensionless": {"r": -1.0, "p": 1.2}, "xi": 2.0})).unwrap();
    let pointers: Vec<String> = force_deflection(&bad, &Limits::default())
        .unwrap_err()
        .errors
        .into_iter()
        .map(|e| e.pointer)
        .collect();
    assert_eq!(pointers, ["/dimensionless/r", "/dimensionless/p", "/xi"]);
}
