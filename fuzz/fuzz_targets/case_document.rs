//! Arbitrary bytes through everything a request body meets: JSON parsing into a case (and a
//! force–deflection request), normalisation with its validation, and the simulation itself.
//! Property: never a panic, and any result is free of NaN and infinity.
#![no_main]

use libfuzzer_sys::fuzz_target;
use shaftslam::{force_deflection, simulate, Case, ForceDeflectionRequest, Limits};

/// Small bounds keep each input fast, so the fuzzer explores breadth, not long events.
const LIMITS: Limits = Limits { max_history_points: 64, max_spans: 10.0, max_fourier_terms: 64, max_steps: 20_000 };

fuzz_target!(|data: &[u8]| {
    if let Ok(case) = serde_json::from_slice::<Case>(data) {
        if let Ok(normalised) = case.normalise(&LIMITS) {
            if let Ok(result) = simulate(&normalised) {
                serde_json::to_string(&result).expect("results serialise");
                let s = result.summary;
                for v in [s.rebound_position, s.contact_time, s.rebound_velocity, s.max_displacement, s.max_skip_force, s.max_bunton_force, s.max_bending_moment, s.max_axial_tension] {
                    assert!(v.is_finite());
                }
            }
        }
    }
    if let Ok(request) = serde_json::from_slice::<ForceDeflectionRequest>(data) {
        if let Ok(curve) = force_deflection(&request, &LIMITS) {
            for series in &curve.curves {
                assert!(series.force.iter().chain(&series.displacement).all(|v| v.is_finite()));
            }
        }
    }
});
