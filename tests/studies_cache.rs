//! A study's events looked up in an [`EventCache`] by the id of the equivalent single case.

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use serde_json::{json, Value};
use shaftslam::engine::Summary;
use shaftslam::studies::{
    EventCache, Events, ImpactSweepRequest, ParametricRequest, Progress, StudyLimits, WorstCaseRequest,
};
use shaftslam::{Case, Limits};

fn datum() -> Value {
    json!({"physical": {
        "effective_mass_kg": 6950.0, "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3,
        "midspan_stiffness_n_per_m": 427e3, "bunton_stiffness_n_per_m": 26_330e3,
        "axial_spring_stiffness_n_per_m": 49_145e3, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0
    }})
}

/// Summaries by id; counts lookups, and records every id asked for.
#[derive(Default)]
struct FakeCache {
    held: HashMap<String, Summary>,
    lookups: AtomicUsize,
    asked: Mutex<Vec<String>>,
}

impl EventCache for FakeCache {
    fn summary(&self, case_id: &str) -> Option<Summary> {
        self.lookups.fetch_add(1, Ordering::SeqCst);
        self.asked.lock().unwrap().push(case_id.to_string());
        self.held.get(case_id).copied()
    }
}

/// The id and summary of the summary-only single case of the datum at `(p, ξ0)`.
fn single_case(p: f64, xi0: f64) -> (String, Summary) {
    let mut physical = datum()["physical"].clone();
    physical["axial_load_ratio"] = json!(p);
    physical["impact_position"] = json!(xi0);
    let case: Case = serde_json::from_value(json!({"physical": physical, "history": {"points": 0}})).unwrap();
    let case = case.normalise(&Limits::default()).unwrap();
    let event = shaftslam::engine::simulate_event(&case.parameters.into(), &case.engine_settings()).unwrap();
    (case.id(), event.summary)
}

fn sweep(request: Value) -> shaftslam::studies::ImpactSweep {
    serde_json::from_value::<ImpactSweepRequest>(request).unwrap().normalise(&StudyLimits::default()).unwrap()
}

#[test]
fn a_cached_event_is_used_at_its_row_and_only_there() {
    let study = sweep(json!({"base": datum(), "p_values": [0.0, 0.3], "xi0": {"values": [0.1, 0.25, 0.5]}}));
    let plain = study.run().unwrap();
    // A doctored summary under the id of (p = 0.3, ξ0 = 0.25): it must appear in row 4 (p
    // major) and nowhere else, which shows the key is the single case's id of that event.
    let (id, mut doctored) = single_case(0.3, 0.25);
    doctored.max_bunton_force.value = 12345.0;
    let cache = FakeCache { held: HashMap::from([(id, doctored)]), ..FakeCache::default() };
    let progress = Progress::new();
    let cached = study.run_using(Events::with_cache(&progress, &cache)).unwrap();
    assert_eq!(cache.lookups.load(Ordering::SeqCst), 6, "one lookup per event");
    assert_eq!(progress.events_done(), 6, "a hit counts as an event done");
    assert_eq!(cached.events, plain.events);
    for row in 0..6 {
        let expected = if row == 4 { 12345.0 } else { plain.summary.max_bunton_force[row] };
        assert_eq!(cached.summary.max_bunton_force[row], expected, "row {row}");
    }
}

#[test]
fn a_study_from_true_cached_events_equals_the_computed_study_bit_for_bit() {
    let request = json!({"base": datum(), "p_values": [0.3], "xi0": {"values": [0.25, 0.5]},
                         "amplification": true, "compare_with": {}});
    let study = sweep(request);
    let plain = serde_json::to_vec(&study.run().unwrap()).unwrap();
    let (id, summary) = single_case(0.3, 0.25);
    let cache = FakeCache { held: HashMap::from([(id.clone(), summary)]), ..FakeCache::default() };
    let cached = study.run_using(Events::with_cache(&Progress::new(), &cache)).unwrap();
    assert_eq!(serde_json::to_vec(&cached).unwrap(), plain);
    // Only the study's own guide is looked up: 2 positions × (0.3 and the added p = 0) = 4,
    // not the 4 events of the comparison guide.
    assert_eq!(cache.lookups.load(Ordering::SeqCst), 4);
    assert!(cache.asked.lock().unwrap().contains(&id));
}

#[test]
fn worst_case_and_parametric_events_are_looked_up_too() {
    let limits = StudyLimits::default();
    let worst: WorstCaseRequest = serde_json::from_value(
        json!({"base": datum(), "p_values": [0.3], "targets": ["bunton_force"], "search": {"scan_points": 8, "refine": 1}}),
    )
    .unwrap();
    let worst = worst.normalise(&limits).unwrap();
    let plain = worst.run().unwrap();
    // The scan's first point is ξ0 = 0.
    let (id, summary) = single_case(0.3, 0.0);
    let cache = FakeCache { held: HashMap::from([(id.clone(), summary)]), ..FakeCache::default() };
    let cached = worst.run_using(Events::with_cache(&Progress::new(), &cache)).unwrap();
    assert_eq!(cached, plain);
    assert_eq!(cache.lookups.load(Ordering::SeqCst), plain.events);
    assert!(cache.asked.lock().unwrap().contains(&id));

    let parametric: ParametricRequest = serde_json::from_value(json!({"base": datum(),
        "parameter": "effective_mass_kg", "values": {"values": [6950.0, 8000.0]}, "p_values": [0.3],
        "targets": ["bunton_force"], "search": {"scan_points": 8, "refine": 1}}))
    .unwrap();
    let parametric = parametric.normalise(&limits).unwrap();
    let plain = parametric.run().unwrap();
    let cache = FakeCache { held: HashMap::from([(id.clone(), summary)]), ..FakeCache::default() };
    let cached = parametric.run_using(Events::with_cache(&Progress::new(), &cache)).unwrap();
    assert_eq!(cached, plain);
    assert_eq!(cache.lookups.load(Ordering::SeqCst), plain.events);
    // The datum mass (the base's own value) is the single case's event.
    assert!(cache.asked.lock().unwrap().contains(&id));
}
