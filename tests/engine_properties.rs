//! Property tests over the whole valid domain (model.md §11 and the engine's outer limits):
//! no panic, finite outputs, a never-tensile skip force, a rebound beyond the impact, and an
//! event that ends within its bound or says that it did not.

use proptest::prelude::*;
use shaftslam::engine::{simulate_event, EventError, GuideModel, GuideSeries, Method, Parameters, Settings};

/// Log-uniform over `[lo, hi]`: the domain spans many decades and each deserves visits.
fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo.ln()..hi.ln()).prop_map(f64::exp)
}

fn parameters() -> impl Strategy<Value = Parameters> {
    (
        log_uniform(1e-3, 1e6),
        prop_oneof![Just(None), log_uniform(1e-3, 1e12).prop_map(Some)],
        prop_oneof![-100.0..1.0f64, 0.9..1.0f64, Just(1.0 - 1e-12)],
        log_uniform(1e-3, 100.0),
        0.0..1.0f64,
        log_uniform(1e-3, 1e4),
    )
        .prop_map(|(r, k_bar, p, v_bar, xi0, y_dot0)| Parameters { r, k_bar, p, v_bar, xi0, y_dot0 })
}

fn settings() -> impl Strategy<Value = Settings> {
    (
        prop_oneof![Just(GuideModel::SecondaryStiffening), Just(GuideModel::Linear)],
        prop_oneof![(1usize..40).prop_map(GuideSeries::Fourier), Just(GuideSeries::Exact)],
        prop_oneof![
            log_uniform(1e-12, 1e-4).prop_map(|tolerance| Method::Adaptive { tolerance }),
            log_uniform(1e-3, 0.5).prop_map(|time_step| Method::Newmark { time_step }),
        ],
    )
        .prop_map(|(guide_model, series, method)| Settings {
            guide_model,
            series,
            method,
            ..Settings::default()
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn every_valid_case_gives_a_sound_answer_or_says_why_not(parameters in parameters(), settings in settings()) {
        match simulate_event(&parameters, &settings) {
            Ok(event) => {
                let s = &event.summary;
                for value in [s.rebound_position, s.contact_time, s.rebound_velocity, s.max_displacement.value, s.max_skip_force.value, s.max_bunton_force.value, s.max_bending_moment.value, s.max_tension.value] {
                    prop_assert!(value.is_finite(), "non-finite summary {s:?}");
                }
                prop_assert!(s.contact_time > 0.0);
                prop_assert!(s.rebound_position > parameters.xi0);
                prop_assert!(s.max_skip_force.value >= 0.0);
                prop_assert!(s.rebound_position - parameters.xi0 <= settings.bounds.max_spans * (1.0 + 1e-12));
                for sample in event.trajectory.resample(50).iter().chain(event.trajectory.every_step().iter()) {
                    prop_assert!(sample.skip_force >= 0.0, "tensile contact force {sample:?}");
                    prop_assert!(sample.displacement >= 0.0);
                    for value in [sample.velocity, sample.skip_force, sample.bending_moment, sample.tension, sample.guide_displacement, sample.bunton_displacement] {
                        prop_assert!(value.is_finite(), "non-finite sample {sample:?}");
                    }
                }
            }
            Err(EventError::DidNotEnd { .. } | EventError::StepBudgetExceeded { .. }) => {}
            Err(other) => prop_assert!(false, "unexpected error for valid input: {other}"),
        }
    }
}
