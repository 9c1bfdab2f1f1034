//! Progress counting and cancellation of running studies (what a service's jobs build on).

use serde_json::{json, Value};
use shaftslam::studies::{
    ImpactSweepRequest, ParametricRequest, Progress, StudyError, StudyLimits, WorstCaseRequest,
};

fn datum() -> Value {
    json!({"physical": {
        "effective_mass_kg": 6950.0, "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3,
        "midspan_stiffness_n_per_m": 427e3, "bunton_stiffness_n_per_m": 26_330e3,
        "axial_spring_stiffness_n_per_m": 49_145e3, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0
    }})
}

#[test]
fn progress_counts_every_event_exactly_once() {
    let limits = StudyLimits::default();
    let sweep: ImpactSweepRequest =
        serde_json::from_value(json!({"base": datum(), "compare_with": {}, "amplification": true})).unwrap();
    let progress = Progress::new();
    let result = sweep.normalise(&limits).unwrap().run_with(&progress).unwrap();
    assert_eq!(progress.events_done(), result.events);
    assert_eq!(result.events, 160);

    let worst: WorstCaseRequest =
        serde_json::from_value(json!({"base": datum(), "compare_with": {}})).unwrap();
    let progress = Progress::new();
    let result = worst.normalise(&limits).unwrap().run_with(&progress).unwrap();
    assert_eq!(progress.events_done(), result.events);

    let parametric: ParametricRequest = serde_json::from_value(json!({
        "base": datum(), "parameter": "span_m", "values": {"values": [5.0, 7.0]}, "amplification": true,
        "p_values": [0.3, 0.6]
    }))
    .unwrap();
    let progress = Progress::new();
    let study = parametric.normalise(&limits).unwrap();
    let result = study.run_with(&progress).unwrap();
    assert_eq!(progress.events_done(), result.events);
    assert!(result.events <= study.cost().expected_events);
}

#[test]
fn a_cancelled_study_stops_early_and_says_so() {
    let limits = StudyLimits::default();
    // A cancelled progress stops a study before its first event.
    let sweep: ImpactSweepRequest = serde_json::from_value(json!({"base": datum()})).unwrap();
    let progress = Progress::new();
    progress.cancel();
    assert_eq!(
        sweep.normalise(&limits).unwrap().run_with(&progress),
        Err(StudyError::Cancelled { events_done: 0 })
    );

    // Cancelled while running (from another thread, as a job's DELETE would): 20 000 events
    // (~1 s), cancelled after the first 200.
    let big: ImpactSweepRequest = serde_json::from_value(json!({
        "base": datum(), "p_values": [0.0, 0.9], "xi0": {"start": 0.0, "stop": 0.9999, "step": 1e-4}
    }))
    .unwrap();
    let study = big.normalise(&limits).unwrap();
    assert_eq!(study.cost().max_events, 20_000);
    let progress = Progress::new();
    let outcome = std::thread::scope(|scope| {
        let watcher = scope.spawn(|| {
            while progress.events_done() < 200 {
                std::thread::yield_now();
            }
            progress.cancel();
        });
        let outcome = study.run_with(&progress);
        watcher.join().unwrap();
        outcome
    });
    match outcome {
        Err(StudyError::Cancelled { events_done }) => {
            assert!((200..20_000).contains(&events_done), "{events_done}");
        }
        other => panic!("expected a cancellation, got {:?}", other.map(|r| r.events)),
    }
    assert!(progress.events_done() < 20_000);

    let worst: WorstCaseRequest = serde_json::from_value(json!({"base": datum()})).unwrap();
    let progress = Progress::new();
    progress.cancel();
    assert!(matches!(
        worst.normalise(&limits).unwrap().run_with(&progress),
        Err(StudyError::Cancelled { .. })
    ));
}
