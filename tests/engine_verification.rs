//! Verification of the engine against the thesis and against limits that need no thesis
//! (model.md §9). Every tolerance is stated with its reason.

use shaftslam::engine::compliance::{GuideSeries, Station};
use shaftslam::engine::force::{beta_from_k_bar, bunton_compliance};
use shaftslam::engine::{reference, simulate_event, Bounds, GuideModel, Method, Parameters, Settings};
use shaftslam::{simulate, Case, Limits};
use std::f64::consts::PI;

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn datum(p: f64, xi0: f64) -> Parameters {
    Parameters { r: 61.662763466, k_bar: Some(4.812123375), p, v_bar: 0.318737819, xi0, y_dot0: 3.410070497 }
}

/// Thesis table 3.1 as a physical case: k_g = 810 kN/m is SDRC's 427 kN/m times the
/// continuity factor (I stays that of 427 kN/m), k̄ = 1000 makes the springs negligible.
fn table_3_1(solver: serde_json::Value) -> shaftslam::SimulationResult {
    let (youngs, area, span) = (2.0e11, 7.213e-3, 6.1);
    let case: Case = serde_json::from_value(serde_json::json!({
        "physical": {
            "effective_mass_kg": 6950.0, "span_m": span, "youngs_modulus_pa": youngs, "area_m2": area,
            "midspan_stiffness_n_per_m": 427e3, "continuity_factor": 810.0 / 427.0,
            "bunton_stiffness_n_per_m": 26_330e3,
            "axial_spring_stiffness_n_per_m": youngs * area / (1000.0 * span),
            "axial_load_ratio": 0.0, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0,
            "impact_position": 0.1
        },
        "solver": solver,
        "history": { "points": 0 }
    }))
    .unwrap();
    let normalised = case.normalise(&Limits::default()).unwrap();
    assert!(
        (normalised.parameters.r - 32.506).abs() < 1e-3
            && (normalised.parameters.v_bar - 0.2314).abs() < 1e-4
    );
    simulate(&normalised).unwrap()
}

/// Rows of table 3.1 in SI: rebound position x/l, rebound velocity, max skip force, max bunton
/// force, max bending moment, max displacement.
fn table_rows(result: &shaftslam::SimulationResult) -> [f64; 6] {
    let si = result.summary_si.as_ref().unwrap();
    [
        result.summary.rebound_position,
        si.rebound_velocity_m_s,
        si.max_skip_force_n / 1e3,
        si.max_bunton_force_n / 1e3,
        si.max_bending_moment_n_m / 1e3,
        si.max_displacement_m,
    ]
}

/// A converged solution is within about 0.5 % of Pretorius' column on every row (model.md §9).
#[test]
fn table_3_1_pretorius_column_with_the_default_integrator() {
    let pretorius = [0.7571, 0.7155, 67.77, 53.70, 82.08, 0.063];
    let rows = table_rows(&table_3_1(serde_json::json!({})));
    for (row, (got, want)) in rows.iter().zip(pretorius).enumerate() {
        assert!(relative(*got, want) <= 0.005, "row {row}: {got} vs Pretorius {want}");
    }
}

/// UCTSTIFF's own method (Newmark, Δτ = 0.01, N = 3) is within 3 % of its printed column;
/// the fixed step explains the difference from the converged one (model.md §9).
#[test]
fn table_3_1_uctstiff_column_with_newmark() {
    let uctstiff = [0.7484, 0.7002, 69.00, 55.31, 81.41, 0.062];
    let rows = table_rows(&table_3_1(
        serde_json::json!({"method": "newmark", "time_step": 0.01, "fourier_terms": 3}),
    ));
    for (row, (got, want)) in rows.iter().zip(uctstiff).enumerate() {
        assert!(relative(*got, want) <= 0.03, "row {row}: {got} vs UCTSTIFF {want}");
    }
}

/// V̄s → 0 without axial springs: a linear oscillator of stiffness K = 1/(c_b + g(0)) at ξ0, so
/// τ_c = π/√K, the rebound velocity equals the impact velocity and the peak force is Ẏ0·√K.
/// V̄s = 1e-9 moves the corner by ~1e-9 spans: its effect is ~1e-9 relative, and the default
/// integration is good to ~1e-8; 2e-7 leaves margin for both.
#[test]
fn linear_oscillator_limit() {
    for series in [GuideSeries::Fourier(3), GuideSeries::Exact] {
        for &(xi0, p, r) in &[(0.5, 0.0, 61.7), (0.2, 0.6, 20.0), (0.05, -1.0, 300.0)] {
            let parameters = Parameters { r, k_bar: None, p, v_bar: 1e-9, xi0, y_dot0: 2.5 };
            let settings = Settings { guide_model: GuideModel::Linear, series, ..Settings::default() };
            let event = simulate_event(&parameters, &settings).unwrap();
            let station = Station::new(xi0);
            let k = 1.0 / (bunton_compliance(xi0, r) + series.compliance(&station, p, 0.0).g);
            let s = &event.summary;
            assert!(relative(s.contact_time, PI / k.sqrt()) < 2e-7, "τ_c at {xi0}, {p}");
            assert!(relative(s.rebound_velocity, 2.5) < 2e-7);
            assert!(relative(s.max_skip_force.value, 2.5 * k.sqrt()) < 2e-7);
            assert!(relative(s.max_displacement.value, 2.5 / k.sqrt()) < 2e-7);
        }
    }
}

/// Thesis eqs. [2.37]–[2.39], written out term by term for N = 1, 2, 3, hold at the
/// amplitudes of the fast solver, `ā_n = T̄ s_n / (c_n (n² − p + q))`.
#[test]
fn one_two_and_three_term_equations_are_the_thesis_equations() {
    let (r, p, k_bar) = (40.0, 0.35, 2.0);
    let beta = beta_from_k_bar(Some(k_bar));
    let pi4 = PI.powi(4);
    for terms in 1..=3usize {
        for &(xi, y) in &[(0.3, 2.0), (0.5, 6.0), (0.85, 0.7)] {
            let law = shaftslam::engine::ForceLaw { r, p, beta, series: GuideSeries::Fourier(terms) };
            let mut hint = 0.0;
            let state = law.solve(&Station::new(xi), y, &mut hint);
            let (t, q) = (state.skip_force, state.tension);
            let s = |n: f64| (n * PI * xi).sin();
            let c = |n: f64| pi4 * n * n / 96.0;
            let a: Vec<f64> =
                (1..=terms).map(|n| n as f64).map(|n| t * s(n) / (c(n) * (n * n - p + q))).collect();
            let (a1, a2, a3) = (a[0], a.get(1).copied().unwrap_or(0.0), a.get(2).copied().unwrap_or(0.0));
            let big_s = a1 * a1 + 4.0 * a2 * a2 + 9.0 * a3 * a3;
            // [2.37] (N = 1), [2.38] (N = 2), [2.39] (N = 3):
            let residuals = match terms {
                1 => vec![pi4 / 96.0 * (1.0 - p + beta * a1 * a1) * a1 - t * s(1.0)],
                2 => vec![
                    pi4 / 96.0 * (1.0 - p + beta * (a1 * a1 + 4.0 * a2 * a2)) * a1 - t * s(1.0),
                    pi4 / 24.0 * (4.0 - p + beta * (a1 * a1 + 4.0 * a2 * a2)) * a2 - t * s(2.0),
                ],
                _ => vec![
                    pi4 / 96.0 * (1.0 - p + beta * big_s) * a1 - t * s(1.0),
                    pi4 / 24.0 * (4.0 - p + beta * big_s) * a2 - t * s(2.0),
                    3.0 * pi4 / 32.0 * (9.0 - p + beta * big_s) * a3 - t * s(3.0),
                ],
            };
            for residual in residuals {
                assert!(residual.abs() <= 1e-12 * t, "N = {terms}, ξ = {xi}: residual {residual}");
            }
            let guide: f64 = a.iter().enumerate().map(|(i, an)| an * s((i + 1) as f64)).sum();
            assert!(relative(bunton_compliance(xi, r) * t + guide, y) < 1e-12);
        }
    }
}

/// The scalar tension reduction equals the thesis' N×N Newton (nalgebra, Gaussian
/// elimination) to 1e-10 relative over a grid of (p, k̄, ξ, Y, N); both converge to round-off,
/// so 1e-10 is a margin for conditioning at p near 1, not for approximation.
#[test]
fn fast_solver_equals_the_n_by_n_newton() {
    let r = 61.66;
    for &p in &[-2.0, 0.0, 0.5, 0.9, 0.99] {
        for &k_bar in &[0.1, 1.0, 4.812, 100.0] {
            let beta = beta_from_k_bar(Some(k_bar));
            for &terms in &[1usize, 2, 3, 5, 8] {
                let law = shaftslam::engine::ForceLaw { r, p, beta, series: GuideSeries::Fourier(terms) };
                for &xi in &[0.02, 0.25, 0.5, 0.77] {
                    for &y in &[0.01, 1.0, 5.0, 20.0] {
                        let mut hint = 0.0;
                        let fast = law.solve(&Station::new(xi), y, &mut hint);
                        let slow = reference::solve(r, p, beta, terms, xi, y);
                        let label = format!("p={p} k̄={k_bar} N={terms} ξ={xi} Y={y}");
                        assert!(relative(fast.skip_force, slow.skip_force) < 1e-10, "T̄ {label}");
                        assert!(relative(fast.tension, slow.tension) < 1e-10, "q {label}");
                        assert!(
                            relative(fast.guide_displacement, slow.guide_displacement) < 1e-10,
                            "ȳ_g {label}"
                        );
                    }
                }
            }
        }
    }
}

/// Events with growing N converge to the event with the exact guide, at the rate of the
/// Fourier tail: the compliance error of N terms is O(N⁻³), so doubling N should divide the
/// summary differences by about 8. Observed: 4.0 (N 3→6, pre-asymptotic), then 12, 8.4, 6.8;
/// the test requires every doubling from N = 6 on to gain at least a factor 5, and N = 48 to be
/// within 5e-5 of the exact guide (N = 3, the thesis' choice, is 7 % away).
#[test]
fn fourier_events_converge_to_the_exact_guide() {
    let parameters = datum(0.45, 0.33);
    let tight = Method::Adaptive { tolerance: 1e-11 };
    let exact = simulate_event(
        &parameters,
        &Settings { series: GuideSeries::Exact, method: tight, ..Settings::default() },
    )
    .unwrap();
    let differences: Vec<f64> = [3usize, 6, 12, 24, 48]
        .into_iter()
        .map(|terms| {
            let settings =
                Settings { series: GuideSeries::Fourier(terms), method: tight, ..Settings::default() };
            let event = simulate_event(&parameters, &settings).unwrap();
            relative(event.summary.max_skip_force.value, exact.summary.max_skip_force.value)
                .max(relative(event.summary.rebound_velocity, exact.summary.rebound_velocity))
                .max(relative(event.summary.max_bending_moment.value, exact.summary.max_bending_moment.value))
        })
        .collect();
    assert!(differences[0] > differences[1], "{differences:?}");
    for pair in differences[1..].windows(2) {
        assert!(pair[0] / pair[1] > 5.0, "doubling N gained only {}: {differences:?}", pair[0] / pair[1]);
    }
    assert!(differences[4] < 5e-5, "{differences:?}");
}

/// Newmark is second order: the displacement at a fixed instant (a node of every step size
/// used) converges like Δτ². A least-squares slope of log error against log Δτ within
/// [1.8, 2.2] allows for the higher-order terms at the coarsest step.
#[test]
fn newmark_converges_at_second_order() {
    let parameters = datum(0.45, 0.33);
    let converged = simulate_event(
        &parameters,
        &Settings { method: Method::Adaptive { tolerance: 1e-12 }, ..Settings::default() },
    )
    .unwrap();
    let instant = 0.64;
    let truth = converged.trajectory.state_at(instant).displacement;
    let steps = [0.04, 0.02, 0.01, 0.005, 0.0025];
    let points: Vec<(f64, f64)> = steps
        .iter()
        .map(|&dt| {
            let event = simulate_event(
                &parameters,
                &Settings { method: Method::Newmark { time_step: dt }, ..Settings::default() },
            )
            .unwrap();
            let index = (instant / dt).round() as usize;
            let node = event.trajectory.nodes()[index];
            assert!((node.tau - instant).abs() < 1e-9);
            (dt.ln(), (node.displacement - truth).abs().ln())
        })
        .collect();
    let n = points.len() as f64;
    let (sx, sy) = points.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (sxx, sxy) = points.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x * x, b + x * y));
    let slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    assert!((1.8..=2.2).contains(&slope), "observed order {slope}");
}

/// The adaptive method converges as its tolerance shrinks and meets 1e-6 at the default.
#[test]
fn adaptive_converges_with_tolerance() {
    let parameters = datum(0.7, 0.6);
    let truth = simulate_event(
        &parameters,
        &Settings { method: Method::Adaptive { tolerance: 1e-13 }, ..Settings::default() },
    )
    .unwrap();
    let error_at = |tolerance: f64| {
        worst_error(
            &simulate_event(
                &parameters,
                &Settings { method: Method::Adaptive { tolerance }, ..Settings::default() },
            )
            .unwrap(),
            &truth,
        )
    };
    let (coarse, default, fine) =
        (error_at(1e-5), error_at(shaftslam::engine::DEFAULT_TOLERANCE), error_at(1e-11));
    assert!(fine < default && default < coarse, "{fine} {default} {coarse}");
    assert!(default <= 1e-6, "default error {default}");
}

/// The largest relative error of the seven summary values of `event` against `truth`.
fn worst_error(event: &shaftslam::engine::Event, truth: &shaftslam::engine::Event) -> f64 {
    let (s, t) = (&event.summary, &truth.summary);
    [
        relative(s.rebound_position, t.rebound_position),
        relative(s.contact_time, t.contact_time),
        relative(s.rebound_velocity, t.rebound_velocity),
        relative(s.max_displacement.value, t.max_displacement.value),
        relative(s.max_skip_force.value, t.max_skip_force.value),
        relative(s.max_bunton_force.value, t.max_bunton_force.value),
        relative(s.max_bending_moment.value, t.max_bending_moment.value),
    ]
    .into_iter()
    .fold(0.0, f64::max)
}

/// Over the hard corners of the datum shaft's design space (p up to 0.99, impacts at and near
/// the buntons, with and without axial springs) the default run is within 1e-6 of a run at
/// tolerance 1e-12, and within twice its own stated `error_estimate` (the accumulated local
/// error estimates; global error can grow beyond their sum, so the result calls it an
/// estimate, and this test bounds how far it is off). Worst seen when written: 3.6e-7, 1.24×.
#[test]
fn default_accuracy_over_the_design_space() {
    for &p in &[0.0, 0.45, 0.9, 0.99] {
        for &xi0 in &[0.0, 0.25, 0.55, 0.8, 0.95] {
            for linear in [false, true] {
                let parameters =
                    Parameters { k_bar: if linear { None } else { Some(4.812123375) }, ..datum(p, xi0) };
                let model = if linear { GuideModel::Linear } else { GuideModel::SecondaryStiffening };
                let settings = Settings { guide_model: model, ..Settings::default() };
                let event = simulate_event(&parameters, &settings).unwrap();
                let truth = simulate_event(
                    &parameters,
                    &Settings { method: Method::Adaptive { tolerance: 1e-12 }, ..settings },
                )
                .unwrap();
                let error = worst_error(&event, &truth);
                assert!(error <= 1e-6, "p={p} ξ0={xi0} linear={linear}: error {error:.2e}");
                assert!(
                    error <= 2.0 * event.effort.error_estimate,
                    "p={p} ξ0={xi0}: error {error:.2e} vs estimate {:.2e}",
                    event.effort.error_estimate
                );
            }
        }
    }
}

/// Greenway's explanation of slamming: the gain in lateral kinetic energy equals the work of
/// the hoist against the vertical component of the contact force,
/// ½(Ẏc² − Ẏ0²) = ∫ ∂U/∂ξ · V̄s dτ (model.md §9, check 5). ∂U/∂ξ at fixed Y by central
/// differences of the closed-form strain energy (δξ = 1e-6: truncation ~1e-12, round-off
/// ~1e-10), the τ-integral by 5-point Gauss–Legendre on every step (steps never straddle a
/// span crossing, where ∂U/∂ξ jumps). Balance to 1e-6 of the kinetic energy.
#[test]
fn energy_balance_over_the_contact() {
    let nodes =
        [-0.906_179_845_938_664, -0.538_469_310_105_683, 0.0, 0.538_469_310_105_683, 0.906_179_845_938_664];
    let weights = [
        0.236_926_885_056_189,
        0.478_628_670_499_366,
        0.568_888_888_888_889,
        0.478_628_670_499_366,
        0.236_926_885_056_189,
    ];
    let cases = [
        (datum(0.45, 0.33), Settings::default()),
        (datum(0.0, 0.1), Settings { series: GuideSeries::Exact, ..Settings::default() }),
        (
            Parameters { r: 20.0, k_bar: None, p: 0.2, v_bar: 0.25, xi0: 0.6, y_dot0: 2.0 },
            Settings { guide_model: GuideModel::Linear, ..Settings::default() },
        ),
    ];
    for (parameters, settings) in cases {
        let event = simulate_event(&parameters, &settings).unwrap();
        let law = parameters.force_law(&settings);
        let trajectory = &event.trajectory;
        let mut work = 0.0;
        for pair in trajectory.nodes().windows(2) {
            let (a, b) = (pair[0].tau, pair[1].tau);
            for (x, w) in nodes.iter().zip(weights) {
                let tau = 0.5 * (a + b) + 0.5 * (b - a) * x;
                let sample = trajectory.state_at(tau);
                let fraction = sample.xi - sample.xi.floor();
                let d = 1e-6;
                let du_dxi = (law.strain_energy(&Station::new(fraction + d), sample.displacement)
                    - law.strain_energy(&Station::new(fraction - d), sample.displacement))
                    / (2.0 * d);
                work += 0.5 * (b - a) * w * du_dxi * parameters.v_bar;
            }
        }
        let gain = 0.5 * (event.summary.rebound_velocity.powi(2) - parameters.y_dot0.powi(2));
        let scale = 0.5 * event.summary.rebound_velocity.powi(2);
        assert!((gain - work).abs() <= 1e-6 * scale, "gain {gain} vs hoist work {work}");
    }
}

/// An event still in contact after the span bound is an error that says so.
#[test]
fn an_unended_event_is_reported_not_truncated() {
    let mut settings =
        Settings { bounds: Bounds { max_spans: 0.05, max_steps: 200_000 }, ..Settings::default() };
    let error = simulate_event(&datum(0.45, 0.33), &settings).unwrap_err();
    assert!(error.to_string().contains("still in contact"), "{error}");
    let error =
        simulate_event(&Parameters { v_bar: 100.0, ..datum(0.9, 0.5) }, &Settings::default()).unwrap_err();
    assert!(error.to_string().contains("10 spans"), "{error}");
    settings.bounds = Bounds { max_spans: 10.0, max_steps: 5 };
    let error = simulate_event(&datum(0.45, 0.33), &settings).unwrap_err();
    assert!(error.to_string().contains("more than 5 time steps"), "{error}");
}
