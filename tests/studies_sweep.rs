//! Impact-position sweeps of the datum shaft (model.md §9) against the thesis' qualitative
//! findings, and the sweep's bookkeeping (order, SI, amplification, comparison guide).
//!
//! Where a finding of the thesis does not hold exactly for this (corrected) model, the test
//! states and checks what does hold instead; the reasons are in the test's comment.

use serde_json::{json, Value};
use shaftslam::studies::{ImpactSweepRequest, ImpactSweepResult, StudyLimits, Target, WorstCaseRequest};
use shaftslam::{simulate, Case, Limits};

/// The datum shaft (President Steyn no. 4), without impact position and axial load.
fn datum() -> Value {
    json!({"physical": {
        "effective_mass_kg": 6950.0, "span_m": 6.1, "youngs_modulus_pa": 2.0e11, "area_m2": 7.213e-3,
        "midspan_stiffness_n_per_m": 427e3, "bunton_stiffness_n_per_m": 26_330e3,
        "axial_spring_stiffness_n_per_m": 49_145e3, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0
    }})
}

fn sweep(request: Value) -> ImpactSweepResult {
    let request: ImpactSweepRequest = serde_json::from_value(request).unwrap();
    request.normalise(&StudyLimits::default()).unwrap().run().unwrap()
}

/// The thesis' sweep: p = 0, 0.3, 0.6, 0.9 × ξ0 = 0, 0.05, …, 0.95.
fn datum_sweep() -> ImpactSweepResult {
    sweep(json!({"base": datum()}))
}

/// Row index of (p index, ξ0 index) in a p-major table of 20 impact positions.
fn row(p: usize, xi: usize) -> usize {
    p * 20 + xi
}

#[test]
fn rows_are_p_major_and_each_equals_the_single_case() {
    let result = datum_sweep();
    assert_eq!(result.p_values, vec![0.0, 0.3, 0.6, 0.9]);
    assert_eq!(result.xi0_values.len(), 20);
    assert_eq!(result.xi0_values[3], 0.15, "grid positions are rounded to read as intended");
    assert_eq!(result.summary.len(), 80);
    assert_eq!(result.events, 80);
    for (i, (&p, &xi0)) in result.p.iter().zip(&result.xi0).enumerate() {
        assert_eq!((p, xi0), (result.p_values[i / 20], result.xi0_values[i % 20]));
    }
    // The same event through the single-case path must give the same numbers bit for bit
    // (same reduction, same deterministic engine).
    for &(pi, xi) in &[(0, 0), (1, 7), (3, 19)] {
        let mut physical = datum()["physical"].clone();
        physical["axial_load_ratio"] = json!(result.p_values[pi]);
        physical["impact_position"] = json!(result.xi0_values[xi]);
        let case: Case =
            serde_json::from_value(json!({"physical": physical, "history": {"points": 0}})).unwrap();
        let single = simulate(&case.normalise(&Limits::default()).unwrap()).unwrap();
        let i = row(pi, xi);
        assert_eq!(single.summary.max_bunton_force, result.summary.max_bunton_force[i]);
        assert_eq!(single.summary.rebound_position, result.summary.rebound_position[i]);
        let si = result.summary_si.as_ref().unwrap();
        let single_si = single.summary_si.unwrap();
        assert_eq!(single_si.max_bending_moment_n_m, si.max_bending_moment_n_m[i]);
        assert_eq!(single_si.contact_time_s, si.contact_time_s[i]);
    }
}

#[test]
fn rebound_is_faster_than_impact_except_near_a_bunton() {
    // Holds as stated for 0.1 ≤ ξ0 ≤ 0.9 at every p. Near the buntons: below 1 at ξ0 = 0.95
    // for every p, and at ξ0 = 0 and 0.05 for p = 0 — but at high p even an impact at the
    // bunton below is catapulted (ratio 1.29 at p = 0.6, 3.66 at p = 0.9), because the
    // softened guide keeps the corner in contact over the whole span (rebound position ≈ 1).
    let result = datum_sweep();
    let ratio = &result.summary.rebound_velocity_ratio;
    for pi in 0..4 {
        for xi in 2..=18 {
            assert!(
                ratio[row(pi, xi)] > 1.0,
                "p index {pi}, ξ0 = {}: ratio {}",
                xi as f64 * 0.05,
                ratio[row(pi, xi)]
            );
        }
        assert!(ratio[row(pi, 19)] < 1.0, "ξ0 = 0.95 just below the next bunton");
    }
    assert!(ratio[row(0, 0)] < 1.0 && ratio[row(0, 1)] < 1.0, "p = 0 just above the bunton below");
    assert!(ratio[row(2, 0)] > 1.0 && ratio[row(3, 0)] > 1.0, "p ≥ 0.6 at the bunton below");
}

#[test]
fn rebound_is_near_the_next_bunton_except_for_impacts_low_in_the_span() {
    // For 0.15 ≤ ξ0 ≤ 0.85 the skip leaves within 0.05 spans of the next bunton at every p;
    // impacts just below it (ξ0 ≥ 0.9) ride past it by less than a quarter span. Below
    // ξ0 = 0.15 the skip leaves well short of it at p = 0 (0.59, 0.89, 0.93 at ξ0 = 0, 0.05,
    // 0.1); at higher p the exception shrinks (p = 0.9: within 0.02 even at ξ0 = 0).
    let result = datum_sweep();
    let rebound = &result.summary.rebound_position;
    for pi in 0..4 {
        for xi in 3..=17 {
            let x = rebound[row(pi, xi)];
            assert!((x - 1.0).abs() < 0.05, "p index {pi}, ξ0 index {xi}: rebound at {x}");
        }
        for xi in [18, 19] {
            let x = rebound[row(pi, xi)];
            assert!(x > 1.0 && x < 1.25, "p index {pi}, ξ0 index {xi}: rebound at {x}");
        }
    }
    for xi in 0..3 {
        assert!(rebound[row(0, xi)] < 0.95, "p = 0, ξ0 index {xi}: {}", rebound[row(0, xi)]);
    }
    assert!((rebound[row(3, 0)] - 1.0).abs() < 0.02);
}

#[test]
fn contact_time_falls_roughly_linearly_with_impact_position() {
    // Because the skip leaves near the next bunton, τ_c ≈ (1 − ξ0)/V̄s: a straight line of
    // slope −(1 − d(rebound)/dξ0)/V̄s. Over 0.1 ≤ ξ0 ≤ 0.9 (away from the buntons, where the
    // rebound position jumps) a least-squares line must explain 99.5 % of the variance, with
    // a slope between −1/V̄s and −0.7/V̄s.
    let result = datum_sweep();
    let v_bar = result.parameters.v_bar;
    for pi in 0..4 {
        let points: Vec<(f64, f64)> =
            (2..=18).map(|xi| (result.xi0[row(pi, xi)], result.summary.contact_time[row(pi, xi)])).collect();
        let n = points.len() as f64;
        let (mx, my) =
            (points.iter().map(|p| p.0).sum::<f64>() / n, points.iter().map(|p| p.1).sum::<f64>() / n);
        let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
        let syy: f64 = points.iter().map(|p| (p.1 - my).powi(2)).sum();
        let slope = sxy / sxx;
        let r2 = sxy * sxy / (sxx * syy);
        assert!(r2 > 0.995, "p index {pi}: R² = {r2}");
        assert!(
            slope < -0.7 / v_bar && slope > -1.0 / v_bar,
            "p index {pi}: slope {slope}, 1/V̄s = {}",
            1.0 / v_bar
        );
        for w in points.windows(2) {
            assert!(w[1].1 < w[0].1, "p index {pi}: contact time must fall over 0.1 ≤ ξ0 ≤ 0.9");
        }
    }
}

/// Worst values (rows p-major over 0, 0.3, 0.6, 0.9 × `Target::ALL`) of the datum shaft and of
/// the linear comparison guide with `factor`.
fn worst_against_linear(factor: f64, p_values: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let request: WorstCaseRequest = serde_json::from_value(json!({
        "base": datum(), "p_values": p_values, "targets": Target::ALL, "compare_with": {"continuity_factor": factor}
    }))
    .unwrap();
    let result = request.normalise(&StudyLimits::default()).unwrap().run().unwrap();
    (result.value, result.comparison.unwrap().value)
}

#[test]
fn secondary_stiffening_against_the_same_guide_without_axial_springs() {
    // Thesis: secondary stiffening lowers every response and ends contact earlier, the more so
    // the higher p. With the corrected bending moment of model.md §7/§10 this holds for every
    // worst-case (design) value except the bending moment at low p: at p = 0 and 0.3 the
    // stiffened guide carries its (larger) midspan force with a 3 % larger moment; it
    // is reduced from some p between 0.3 and 0.6 on. Point by point (per ξ0) not every
    // response is lower (at p = 0 an impact at the bunton below gives a 1 % larger bunton
    // force, midspan impacts a larger moment), but contact always ends earlier.
    let p_values = [0.0, 0.3, 0.6, 0.9];
    let (stiffened, linear) = worst_against_linear(1.0, &p_values);
    let ratio = |pi: usize, t: usize| stiffened[pi * 5 + t] / linear[pi * 5 + t];
    for (t, target) in Target::ALL.iter().enumerate() {
        for (pi, p) in p_values.iter().enumerate() {
            if *target == Target::BendingMoment && pi < 2 {
                assert!(ratio(pi, t) > 1.0 && ratio(pi, t) < 1.05, "moment at p = {p}: {}", ratio(pi, t));
            } else {
                assert!(ratio(pi, t) < 1.0, "{target:?} at p = {p}: ratio {}", ratio(pi, t));
            }
            if pi > 0 {
                assert!(ratio(pi, t) < ratio(pi - 1, t), "{target:?}: the reduction must grow with p");
            }
        }
    }
    // At p = 0.9 the stiffened guide's bunton force is about a fifth of the unrestrained one.
    assert!(ratio(3, 0) < 0.25);
    let swept = sweep(json!({"base": datum(), "compare_with": {"continuity_factor": 1.0}}));
    let comparison = swept.comparison.unwrap();
    for (i, r) in comparison.ratio.contact_time.iter().enumerate() {
        assert!(*r < 1.0, "row {i}: contact must end earlier with axial springs ({r})");
    }
}

/// `p` at which the worst value of `target` of the datum shaft equals that of the linear guide
/// with SDRC's factor 1.9, by bisection on [lo, hi] (ratio > 1 at lo, < 1 at hi) to 0.005.
fn crossover(target: Target, mut lo: f64, mut hi: f64) -> f64 {
    let ratio = |p: f64| {
        let request: WorstCaseRequest = serde_json::from_value(json!({
            "base": datum(), "p_values": [p], "targets": [target], "compare_with": {"continuity_factor": 1.9}
        }))
        .unwrap();
        let result = request.normalise(&StudyLimits::default()).unwrap().run().unwrap();
        result.comparison.unwrap().ratio[0]
    };
    assert!(ratio(lo) > 1.0 && ratio(hi) < 1.0, "{target:?}: no crossover in [{lo}, {hi}]");
    while hi - lo > 0.005 {
        let mid = 0.5 * (lo + hi);
        if ratio(mid) > 1.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn secondary_stiffening_against_the_linear_guide_with_sdrc_continuity_factor() {
    // The thesis' headline: larger response than SDRC's linear model with k_g × 1.9 for p
    // below about 0.6, smaller above. Holds for every worst-case value at p = 0 and 0.3
    // (larger) and at p = 0.9 (smaller); the crossover depends on the result: bunton and skip
    // force cross at p ≈ 0.57, rebound velocity at p ≈ 0.60, bending moment and displacement
    // later (p ≈ 0.69 and ≈ 0.75). Bounds below are ±0.03 around the bisected values.
    let p_values = [0.0, 0.3, 0.6, 0.9];
    let (stiffened, sdrc) = worst_against_linear(1.9, &p_values);
    for t in 0..5 {
        for pi in [0, 1] {
            assert!(stiffened[pi * 5 + t] > sdrc[pi * 5 + t], "{:?} at p = {}", Target::ALL[t], p_values[pi]);
        }
        assert!(stiffened[15 + t] < sdrc[15 + t], "{:?} at p = 0.9", Target::ALL[t]);
    }
    let found: Vec<(Target, f64)> = Target::ALL.iter().map(|&t| (t, crossover(t, 0.3, 0.9))).collect();
    eprintln!("crossovers against linear × 1.9: {found:?}");
    for (target, p) in found {
        let (lo, hi) = match target {
            Target::BuntonForce | Target::SkipForce => (0.54, 0.60),
            Target::ReboundVelocity => (0.57, 0.63),
            Target::BendingMoment => (0.65, 0.71),
            Target::Displacement => (0.73, 0.79),
        };
        assert!(p > lo && p < hi, "{target:?}: crossover at p = {p}, expected in ({lo}, {hi})");
    }
}

#[test]
fn amplification_is_each_row_over_the_row_at_p_zero() {
    let result = sweep(
        json!({"base": datum(), "p_values": [0.3, 0.9], "xi0": {"values": [0.2, 0.5]}, "amplification": true}),
    );
    // p = 0 is computed in addition (2 positions) but not reported as rows.
    assert_eq!(result.events, 6);
    assert_eq!(result.p, vec![0.3, 0.3, 0.9, 0.9]);
    let reference = sweep(json!({"base": datum(), "p_values": [0.0], "xi0": {"values": [0.2, 0.5]}}));
    let amplification = result.amplification.unwrap();
    for i in 0..4 {
        let expected = result.summary.max_bunton_force[i] / reference.summary.max_bunton_force[i % 2];
        assert_eq!(amplification.max_bunton_force[i], expected);
    }
    // Compression amplifies the bunton force at midspan impacts (thesis tables 4.1–4.5).
    assert!(amplification.max_bunton_force[3] > amplification.max_bunton_force[1]);
    assert!(amplification.max_bunton_force[1] > 1.0);
}

#[test]
fn the_comparison_guide_equals_the_physical_linear_case_with_the_continuity_factor() {
    // model.md §8: the factor multiplies k_g everywhere, p keeps the real P_cr. The sweep
    // computes the comparison in the base's dimensionless scales; in SI it must be the
    // physical case `guide_model: linear` + `continuity_factor: 1.9` (to round-off: the two
    // paths scale differently, 1e-9 relative is far below the 1e-8 integration tolerance's
    // effect on the result and far above round-off).
    let result = sweep(
        json!({"base": datum(), "p_values": [0.45], "xi0": {"values": [0.33, 0.8]}, "compare_with": {}}),
    );
    let comparison = result.comparison.unwrap();
    assert_eq!(comparison.model.continuity_factor, 1.9);
    let si = comparison.summary_si.unwrap();
    for (i, xi0) in [0.33, 0.8].into_iter().enumerate() {
        let mut physical = datum()["physical"].clone();
        physical["axial_load_ratio"] = json!(0.45);
        physical["impact_position"] = json!(xi0);
        physical["continuity_factor"] = json!(1.9);
        let case: Case = serde_json::from_value(
            json!({"physical": physical, "guide_model": "linear", "history": {"points": 0}}),
        )
        .unwrap();
        let single = simulate(&case.normalise(&Limits::default()).unwrap()).unwrap().summary_si.unwrap();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs();
        assert!(
            close(si.max_bunton_force_n[i], single.max_bunton_force_n),
            "{} {}",
            si.max_bunton_force_n[i],
            single.max_bunton_force_n
        );
        assert!(close(si.max_bending_moment_n_m[i], single.max_bending_moment_n_m));
        assert!(close(si.rebound_velocity_m_s[i], single.rebound_velocity_m_s));
        assert!(close(si.contact_time_s[i], single.contact_time_s));
        assert!(close(si.max_displacement_m[i], single.max_displacement_m));
        assert!(close(si.rebound_position_m[i], single.rebound_position_m));
    }
}

#[test]
fn results_do_not_depend_on_the_number_of_threads() {
    // Events are pure and collected in order: a one-thread pool and a four-thread pool give
    // identical documents, bit for bit.
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let sweep = sweep(json!({"base": datum(), "amplification": true, "compare_with": {}}));
            let worst: WorstCaseRequest =
                serde_json::from_value(json!({"base": datum(), "targets": Target::ALL})).unwrap();
            (sweep, worst.normalise(&StudyLimits::default()).unwrap().run().unwrap())
        })
    };
    assert_eq!(run(1), run(4));
}
