//! Values at and just inside the domain edges (model.md §11) give a sound result or a clear
//! error, and the engine is deterministic.

use shaftslam::engine::{
    domain, simulate_event, EventError, GuideModel, GuideSeries, Method, Parameters, Settings,
};

fn datum() -> Parameters {
    Parameters {
        r: 61.662763466,
        k_bar: Some(4.812123375),
        p: 0.5,
        v_bar: 0.318737819,
        xi0: 0.5,
        y_dot0: 3.410070497,
    }
}

fn sound_or_unended(parameters: Parameters, settings: Settings) {
    match simulate_event(&parameters, &settings) {
        Ok(event) => {
            let s = event.summary;
            for v in [
                s.rebound_position,
                s.contact_time,
                s.rebound_velocity,
                s.max_displacement.value,
                s.max_skip_force.value,
                s.max_bunton_force.value,
                s.max_bending_moment.value,
                s.max_tension.value,
            ] {
                assert!(v.is_finite(), "{parameters:?}: {s:?}");
            }
            assert!(s.max_skip_force.value >= 0.0 && s.rebound_position > parameters.xi0);
        }
        Err(EventError::DidNotEnd { .. } | EventError::StepBudgetExceeded { .. }) => {}
        Err(e) => panic!("{parameters:?}: {e}"),
    }
}

#[test]
fn domain_edges_give_results_or_clear_errors() {
    let base = datum();
    let edges = [
        Parameters { p: 1.0 - 1e-12, ..base },
        Parameters { p: 1.0 - f64::EPSILON, ..base },
        Parameters { p: domain::P_MIN, ..base },
        Parameters { r: domain::R_MIN, ..base },
        Parameters { r: domain::R_MAX, ..base },
        Parameters { k_bar: Some(1e-9), ..base },
        Parameters { k_bar: Some(domain::K_BAR_MAX), ..base },
        Parameters { v_bar: 1e-9, ..base },
        Parameters { v_bar: domain::V_BAR_MAX, ..base },
        Parameters { y_dot0: 1e-9, ..base },
        Parameters { y_dot0: domain::Y_DOT0_MIN, ..base },
        Parameters { y_dot0: domain::Y_DOT0_MAX, ..base },
        Parameters { xi0: 0.0, ..base },
        Parameters { xi0: 1.0 - f64::EPSILON, ..base },
    ];
    for parameters in edges {
        for series in
            [GuideSeries::Fourier(3), GuideSeries::Fourier(domain::FOURIER_TERMS_MAX), GuideSeries::Exact]
        {
            for method in [Method::Adaptive { tolerance: 1e-8 }, Method::Newmark { time_step: 0.01 }] {
                sound_or_unended(parameters, Settings { series, method, ..Settings::default() });
            }
        }
        sound_or_unended(parameters, Settings { guide_model: GuideModel::Linear, ..Settings::default() });
    }
}

#[test]
fn out_of_domain_is_refused_by_the_engine_itself() {
    for parameters in [
        Parameters { p: 1.0, ..datum() },
        Parameters { r: f64::NAN, ..datum() },
        Parameters { xi0: 1.0, ..datum() },
        Parameters { y_dot0: f64::INFINITY, ..datum() },
    ] {
        assert!(matches!(
            simulate_event(&parameters, &Settings::default()),
            Err(EventError::OutOfDomain { .. })
        ));
    }
}

/// Bit-identical results from repeated runs and from runs on other threads.
#[test]
fn deterministic_across_runs_and_threads() {
    let reference = simulate_event(&datum(), &Settings::default()).unwrap();
    let key = |e: &shaftslam::engine::Event| {
        let s = e.summary;
        [
            s.rebound_position,
            s.contact_time,
            s.rebound_velocity,
            s.max_skip_force.value,
            s.max_bending_moment.value,
        ]
        .map(f64::to_bits)
    };
    let expected = key(&reference);
    let handles: Vec<_> = (0..4)
        .map(|_| std::thread::spawn(|| simulate_event(&datum(), &Settings::default()).unwrap()))
        .collect();
    for handle in handles {
        assert_eq!(key(&handle.join().unwrap()), expected);
    }
    assert_eq!(key(&simulate_event(&datum(), &Settings::default()).unwrap()), expected);
}

/// Degenerate cases schemathesis found. First `r = V̄s = 5e-324`: an infinite bunton compliance
/// (no restoring force at all) — now outside the domain, which starts at `r = 1e-6`. At that
/// floor the contact period is ~6 000 τ, and with `V̄s = 5e-324` from `ξ0 = 0` the load point
/// sits at a subnormal ξ (taken as on the bunton, so the sums stay in normal numbers); under
/// Newmark at N = 999 the event cannot end within the bounds, and the force-law budget ends it
/// as a clear error (in under a second; it ran past the server's 30 s limit before).
#[test]
fn degenerate_long_series_case_ends_on_the_work_bound() {
    let parameters =
        Parameters { r: domain::R_MIN, k_bar: None, p: 0.0, v_bar: 5e-324, xi0: 0.0, y_dot0: 1e-100 };
    let settings = Settings {
        series: GuideSeries::Fourier(999),
        method: Method::Newmark { time_step: 0.01 },
        ..Settings::default()
    };
    match simulate_event(&parameters, &settings) {
        Err(EventError::StepBudgetExceeded { .. } | EventError::DidNotEnd { .. }) => {}
        other => panic!("expected a bound to end the event, got {other:?}"),
    }
    let below = Parameters { r: 5e-324, ..parameters };
    assert!(matches!(simulate_event(&below, &settings), Err(EventError::OutOfDomain { .. })));
}
