//! The converged engine against the independent reference values of model.md §9
//! (a separate high-order integrator, converged to about 1e-9): a default run must agree with
//! every entry to 1e-6 relative.

use shaftslam::engine::{simulate_event, GuideModel, GuideSeries, Parameters, Settings, Summary};

/// The datum shaft (President Steyn no. 4) reduced exactly, model.md §9.
fn datum(p: f64, xi0: f64) -> Parameters {
    let (k_g, k_b, k_a) = (427e3_f64, 26_330e3_f64, 49_145e3_f64);
    let (area, youngs, span, mass, speed, impact) =
        (7.213e-3_f64, 200e9_f64, 6.1_f64, 6950.0_f64, 15.24_f64, 1.0_f64);
    let second_moment = k_g * span.powi(3) / (48.0 * youngs);
    let omega = (k_g / mass).sqrt();
    Parameters {
        r: k_b / k_g,
        k_bar: Some(youngs * area / (k_a * span)),
        p,
        v_bar: speed / (omega * span),
        xi0,
        y_dot0: impact / omega * (area / second_moment).sqrt(),
    }
}

/// Reference rows: rebound position, contact time, rebound velocity, max displacement,
/// max skip force, max bunton force, max bending moment.
fn check(summary: &Summary, expected: [f64; 7], tolerance: f64, label: &str) {
    let got = [
        summary.rebound_position,
        summary.contact_time,
        summary.rebound_velocity,
        summary.max_displacement.value,
        summary.max_skip_force.value,
        summary.max_bunton_force.value,
        summary.max_bending_moment.value,
    ];
    let names = [
        "rebound position",
        "contact time",
        "rebound velocity",
        "max displacement",
        "max skip force",
        "max bunton force",
        "max bending moment",
    ];
    for ((g, e), name) in got.iter().zip(expected).zip(names) {
        let relative = (g - e).abs() / e.abs();
        assert!(
            relative <= tolerance,
            "{label}: {name} = {g:.12} vs reference {e:.12} (relative {relative:.2e})"
        );
    }
}

#[test]
fn datum_shaft_reduction_matches_model_md() {
    let p = datum(0.45, 0.33);
    assert!((p.r - 61.662763).abs() < 1e-6);
    assert!((p.k_bar.unwrap() - 4.8121234).abs() < 1e-7);
    assert!((p.v_bar - 0.31873782).abs() < 1e-8);
    assert!((p.y_dot0 - 3.4100705).abs() < 1e-7);
}

#[test]
fn datum_shaft_row() {
    let event = simulate_event(&datum(0.45, 0.33), &Settings::default()).unwrap();
    check(
        &event.summary,
        [0.9900602496, 2.07085639, 13.77805767, 3.621217758, 36.01419806, 34.15266507, 2.182198494],
        1e-6,
        "datum",
    );
}

#[test]
fn linear_guide_row() {
    let parameters = Parameters { r: 20.0, k_bar: None, p: 0.2, v_bar: 0.25, xi0: 0.6, y_dot0: 2.0 };
    let settings = Settings { guide_model: GuideModel::Linear, ..Settings::default() };
    let event = simulate_event(&parameters, &settings).unwrap();
    check(
        &event.summary,
        [1.013938936, 1.655755743, 5.807789468, 1.605545065, 15.2315399, 14.6995051, 0.8204175081],
        1e-6,
        "linear",
    );
}

#[test]
fn eight_term_row() {
    let parameters = Parameters { r: 50.0, k_bar: Some(2.0), p: 0.7, v_bar: 0.4, xi0: 0.85, y_dot0: 4.0 };
    let settings = Settings { series: GuideSeries::Fourier(8), ..Settings::default() };
    let event = simulate_event(&parameters, &settings).unwrap();
    check(
        &event.summary,
        [1.092050141, 0.6051253527, 5.761402431, 1.133282348, 55.74977991, 55.67263922, 0.9676422346],
        1e-6,
        "N = 8",
    );
}
