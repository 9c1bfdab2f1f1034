//! The worst-case search against a dense brute-force scan, and its properties.

use serde_json::{json, Value};
use shaftslam::engine::{simulate_event, Parameters, Settings};
use shaftslam::studies::{ImpactSweepRequest, StudyLimits, Target, WorstCaseRequest, WorstCaseResult};

fn datum() -> Value {
    json!({"physical": {
        "effective_mass_kg": 6950.0, "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3,
        "midspan_stiffness_n_per_m": 427e3, "bunton_stiffness_n_per_m": 26_330e3,
        "axial_spring_stiffness_n_per_m": 49_145e3, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0
    }})
}

fn worst(request: Value) -> WorstCaseResult {
    let request: WorstCaseRequest = serde_json::from_value(request).unwrap();
    request.normalise(&StudyLimits::default()).unwrap().run().unwrap()
}

/// Distance on the circle [0, 1).
fn circular(a: f64, b: f64) -> f64 {
    let d = (a - b).abs();
    d.min(1.0 - d)
}

#[test]
fn the_search_agrees_with_a_dense_brute_force_scan() {
    // Brute force: every ξ0 = k·h, h = 1e-4 (10 000 events per p). With the true maximiser x*
    // and the response's slope L near it, the grid's best is within L·h/2 of the true
    // maximum and the search's (located to tol = 1e-4) within L·tol, so the two values agree
    // to L·tol plus the events' own noise (~1e-8 relative from the integration tolerance;
    // allowed 1e-7). L is measured from the brute-force values around their best. The
    // positions agree to tol + h unless a second peak comes within that value slack (none
    // does on the datum shaft: checked by requiring the position match).
    let h = 1e-4;
    let tolerance = 1e-4;
    for p in [0.0, 0.3, 0.6, 0.9] {
        let brute: ImpactSweepRequest = serde_json::from_value(json!({
            "base": datum(), "p_values": [p], "xi0": {"start": 0.0, "stop": 0.9999, "step": h}
        }))
        .unwrap();
        let brute = brute.normalise(&StudyLimits::default()).unwrap().run().unwrap();
        assert_eq!(brute.xi0.len(), 10_000);
        let search = worst(
            json!({"base": datum(), "p_values": [p], "targets": Target::ALL, "search": {"tolerance": tolerance}}),
        );
        for (t, target) in Target::ALL.iter().enumerate() {
            let values: Vec<f64> = match target {
                Target::BuntonForce => brute.summary.max_bunton_force.clone(),
                Target::ReboundVelocity => brute.summary.rebound_velocity.clone(),
                Target::SkipForce => brute.summary.max_skip_force.clone(),
                Target::BendingMoment => brute.summary.max_bending_moment.clone(),
                Target::Displacement => brute.summary.max_displacement.clone(),
            };
            let n = values.len();
            let best = (0..n).max_by(|&i, &j| values[i].total_cmp(&values[j])).unwrap();
            let slope = (1..=5)
                .flat_map(|k| [(best + k) % n, (best + n - k) % n])
                .map(|i| (values[i] - values[(i + 1) % n]).abs() / h)
                .fold(0.0, f64::max);
            let (found, found_xi0) = (search.value[t], search.xi0[t]);
            let slack = slope * tolerance + 1e-7 * values[best].abs();
            assert!(search.converged[t], "{target:?} at p = {p}: not converged");
            assert!(
                (found - values[best]).abs() <= slack,
                "{target:?} at p = {p}: search {found} at {found_xi0}, brute force {} at {} (slack {slack:.2e})",
                values[best],
                brute.xi0[best]
            );
            assert!(
                circular(found_xi0, brute.xi0[best]) <= tolerance + h,
                "{target:?} at p = {p}: search at {found_xi0}, brute force at {}",
                brute.xi0[best]
            );
        }
    }
}

#[test]
fn the_search_refines_beyond_the_scan_and_is_never_worse() {
    let result = worst(
        json!({"base": datum(), "p_values": [0.45], "targets": Target::ALL, "search": {"scan_points": 20}}),
    );
    let scan: ImpactSweepRequest =
        serde_json::from_value(json!({"base": datum(), "p_values": [0.45]})).unwrap();
    let scan = scan.normalise(&StudyLimits::default()).unwrap().run().unwrap();
    for (t, target) in Target::ALL.iter().enumerate() {
        let best_scan = scan.summary.max_bunton_force.iter().copied().fold(f64::MIN, f64::max);
        if *target == Target::BuntonForce {
            assert!(result.value[t] >= best_scan);
        }
        // The maximiser lies between scan points, not on one.
        let offset = (result.xi0[t] * 20.0 - (result.xi0[t] * 20.0).round()).abs() / 20.0;
        assert!(offset > 1e-4, "{target:?}: refined position {} is a scan point", result.xi0[t]);
    }
    // The reported summary is the event at the reported ξ0 (recomputed bit for bit).
    let parameters = Parameters {
        r: result.parameters.r,
        k_bar: result.parameters.k_bar,
        p: 0.45,
        v_bar: result.parameters.v_bar,
        xi0: result.xi0[0],
        y_dot0: result.parameters.y_dot0,
    };
    let event = simulate_event(&parameters, &Settings::default()).unwrap();
    assert_eq!(event.summary.max_bunton_force.value, result.value[0]);
    assert_eq!(event.summary.max_bunton_force.value, result.summary.max_bunton_force[0]);
}

#[test]
fn the_response_is_periodic_in_the_impact_position() {
    // An impact just below the next bunton is an impact at ξ0 = 0 of the next span: the
    // search's circle. Agreement to 1e-6 relative (ξ0 differs by 1e-9 of a span; the rest is
    // integration noise at the 1e-8 tolerance).
    for p in [0.0, 0.6, 0.9] {
        let at = |xi0| {
            let parameters = Parameters {
                r: 61.662763466,
                k_bar: Some(4.812123375),
                p,
                v_bar: 0.318737819,
                xi0,
                y_dot0: 3.410070497,
            };
            simulate_event(&parameters, &Settings::default()).unwrap().summary
        };
        let (low, high) = (at(0.0), at(1.0 - 1e-9));
        for (a, b) in [
            (low.max_bunton_force.value, high.max_bunton_force.value),
            (low.rebound_velocity, high.rebound_velocity),
            (low.max_bending_moment.value, high.max_bending_moment.value),
            (low.max_displacement.value, high.max_displacement.value),
        ] {
            assert!((a - b).abs() <= 1e-6 * a.abs(), "p = {p}: {a} vs {b}");
        }
    }
}

#[test]
fn cost_estimate_bounds_the_events_and_the_limit_is_enforced() {
    let request: WorstCaseRequest = serde_json::from_value(
        json!({"base": datum(), "targets": Target::ALL, "amplification": true, "compare_with": {}}),
    )
    .unwrap();
    let study = request.normalise(&StudyLimits::default()).unwrap();
    let cost = study.cost();
    let result = study.run().unwrap();
    assert!(result.events <= cost.max_events, "{} events > bound {}", result.events, cost.max_events);
    assert!(
        result.events <= cost.expected_events,
        "Brent needed more than golden section: {} > {}",
        result.events,
        cost.expected_events
    );
    // (On the datum shaft the run needs about 30 % of the expected count: Brent converges in
    // about half the golden-section steps, and most targets have fewer than `refine` local
    // maxima to refine. The estimate errs on the safe side.)
    let tight = StudyLimits { max_events: cost.max_events - 1, ..StudyLimits::default() };
    let refused = request.normalise(&tight).unwrap_err();
    assert_eq!(refused.errors.len(), 1);
    assert_eq!(refused.errors[0].pointer, "");
}

#[test]
fn amplification_of_the_worst_case_is_over_the_worst_case_at_p_zero() {
    // Thesis tables 4.1–4.5: worst value at p over worst value at p = 0; compression raises
    // every design value of the datum shaft, more at higher p.
    let result = worst(
        json!({"base": datum(), "p_values": [0.3, 0.6, 0.9], "targets": ["bunton_force", "rebound_velocity"], "amplification": true}),
    );
    let at_zero =
        worst(json!({"base": datum(), "p_values": [0.0], "targets": ["bunton_force", "rebound_velocity"]}));
    let amplification = result.amplification.unwrap();
    for i in 0..6 {
        assert_eq!(amplification[i], result.value[i] / at_zero.value[i % 2]);
        assert!(amplification[i] > 1.0);
        if i >= 2 {
            assert!(amplification[i] > amplification[i - 2]);
        }
    }
    let si = result.value_si.unwrap();
    let scales = result.scales.unwrap();
    assert_eq!(si[0], result.value[0] * scales.force_n);
    assert_eq!(si[1], result.value[1] * scales.velocity_m_s);
}
