//! The convergence check (`convergence_check`): a run compared with itself at a tenth of its
//! tolerance, contact by contact.

mod sustained_support;

use std::cell::RefCell;

use serde_json::{json, Value};
use shaftslam::sustained::convergence::THRESHOLD;
use shaftslam::sustained::{
    simulate, MonteCarloRequest, SustainedError, SustainedLimits, SustainedRequest, SustainedResult,
};
use sustained_support::{datum_json, normalised};

fn run(document: &Value) -> SustainedResult {
    simulate(&normalised(document.clone()), &|_| true).expect("the run completes")
}

/// `document` run at `tolerance`: the check's reference, computed here on its own.
fn run_at(document: &Value, tolerance: f64) -> SustainedResult {
    let mut tight = document.clone();
    tight["solver"] = json!({ "tolerance": tolerance });
    run(&tight)
}

fn checked(mut document: Value) -> Value {
    document["convergence_check"] = json!(true);
    document
}

/// The §7 reference case (p = 0.3, c = 15 mm, 3 spans): its contacts are converged at the
/// default tolerance (BENCHMARKS.md: 7.7e-9 over the first twelve against a 1e-13 run), so
/// the check finds every contact agreeing, and its reference is the run at 1e-9 itself.
#[test]
fn the_check_is_the_run_again_at_a_tenth_of_the_tolerance() {
    let plain = datum_json("rigid_skip", 0.3, 0.015, 3.0);
    let with_check = run(&checked(plain.clone()));
    let without = run(&plain);
    // The run itself is the run without the check, to the bit; only its id and settings say
    // that it was checked.
    assert_ne!(with_check.id, without.id);
    assert!(with_check.settings.convergence_check && !without.settings.convergence_check);
    assert_eq!(
        serde_json::to_value(&with_check.contacts).unwrap(),
        serde_json::to_value(&without.contacts).unwrap()
    );
    assert_eq!(with_check.regime, without.regime);
    assert!(without.convergence_check.is_none());

    let reference = run_at(&plain, 1e-9);
    let check = with_check.convergence_check.clone().expect("the check asked for");
    assert_eq!(check.reference_tolerance, 1e-9);
    assert_eq!(check.threshold, THRESHOLD);
    assert_eq!(check.reference_contacts, reference.summary.contacts);
    assert_eq!(check.reference_max_bunton_force_n.to_bits(), reference.summary.max_bunton_force_n.to_bits());
    assert_eq!(check.reference_classification, reference.regime.classification);
    assert_eq!(check.agreeing_contacts, without.summary.contacts);
    assert_eq!(check.horizon_height_m, None);
    assert!(check.classification_agrees && check.converged, "{check:?}");
    // Converged contacts agree far within the threshold: 1e-6 is the reference table's own
    // agreement (sustained.md §7), ~50× what two runs a decade apart in tolerance differ by.
    assert!(check.agreeing_max_difference < 1e-6, "{check:?}");
    assert!(check.max_bunton_force_difference < 1e-6, "{check:?}");
    assert!(check.verdict.starts_with("Converged") && check.verdict.contains("1e-9"), "{}", check.verdict);
    // The report prints the verdict; a run without the check says how to ask for one.
    let report = shaftslam::report::sustained(&with_check, "2026-01-01");
    assert!(
        report.contains("Convergence check")
            && report.contains(&format!("all {} contacts agree within 1 %", without.summary.contacts)),
        "{}",
        check.verdict
    );
    assert!(shaftslam::report::sustained(&without, "2026-01-01").contains("not asked for"));
}

/// At p = 0.9 the datum skip is chaotic (docs/sustained-slamming.md, "How far one run can be
/// trusted"): the check finds where its contacts stop agreeing, by the rule it states, and says
/// the run is not converged.
#[test]
fn a_chaotic_run_has_a_horizon_where_its_contacts_stop_agreeing() {
    let plain = datum_json("rigid_skip", 0.9, 0.01, 100.0);
    let result = run(&checked(plain.clone()));
    let check = result.convergence_check.clone().expect("the check asked for");
    let reference = run_at(&plain, 1e-9);
    let a = &result.contacts;
    let n = check.agreeing_contacts;
    assert!(n > 10 && n < a.len(), "agreeing {n} of {}", a.len());
    assert!(
        !check.converged && !check.summary_agrees && check.verdict.starts_with("Not converged:"),
        "{check:?}"
    );
    assert!(check.verdict.contains("Monte Carlo"), "{}", check.verdict);
    assert_eq!(check.horizon_height_m, Some(a.start_height_m[n]));
    assert!(check.horizon_height_m.unwrap() < result.summary.hoisted_distance_m);
    // The rule, applied here from the two tables: the contacts before the horizon agree, the
    // one at it does not.
    assert!((0..n).all(|i| agrees(&result, &reference, i)), "a contact before the horizon disagrees");
    assert!(!agrees(&result, &reference, n), "the contact at the horizon agrees");
    assert_eq!(check.classification_agrees, result.regime.classification == reference.regime.classification);
}

/// The module's rule for contact `i` of `run` and `reference`, written out from the two tables.
fn agrees(run: &SustainedResult, reference: &SustainedResult, i: usize) -> bool {
    let (a, b) = (&run.contacts, &reference.contacts);
    let u0 = run.inputs.impact_velocity_m_s;
    let force_scale = run.summary.max_bunton_force_n.max(reference.summary.max_bunton_force_n);
    let rel = |x: f64, y: f64, floor: f64| (x - y).abs() / x.abs().max(y.abs()).max(floor);
    a.guide[i] == b.guide[i]
        && a.plate[i] == b.plate[i]
        && (a.start_height_m[i] - b.start_height_m[i]).abs() / run.scales.span_m <= THRESHOLD
        && rel(a.rebound_velocity_m_s[i], b.rebound_velocity_m_s[i], u0) <= THRESHOLD
        && rel(a.max_bunton_force_n[i], b.max_bunton_force_n[i], force_scale) <= THRESHOLD
}

/// The datum skip at p = 0 over 100 spans is weakly sensitive: its last contacts differ between
/// tolerances while its largest bunton force (to ~7e-5) and class do not — "partly
/// converged", without the chaotic run's advice. A small contact's bunton force is judged on
/// the scale of the run's largest: grazing touches do not set the horizon.
#[test]
fn a_weakly_sensitive_run_is_partly_converged_with_its_summary_standing() {
    let plain = datum_json("rigid_skip", 0.0, 0.01, 100.0);
    let result = run(&checked(plain.clone()));
    let check = result.convergence_check.clone().expect("the check asked for");
    let reference = run_at(&plain, 1e-9);
    let n = check.agreeing_contacts;
    assert!(n > 200 && n < result.contacts.len(), "agreeing {n} of {}", result.contacts.len());
    assert!((0..n).all(|i| agrees(&result, &reference, i)) && !agrees(&result, &reference, n));
    assert!(check.summary_agrees && !check.converged, "{check:?}");
    assert!(
        check.verdict.starts_with("Partly converged:") && !check.verdict.contains("Monte Carlo"),
        "{}",
        check.verdict
    );
    // Some contact before the horizon is small against the run's largest and differs by more
    // than 1 % of its own force, within 1 % of the run's: the floor is what lets it agree.
    let (a, b) = (&result.contacts, &reference.contacts);
    let own = |i: usize| {
        (a.max_bunton_force_n[i] - b.max_bunton_force_n[i]).abs()
            / a.max_bunton_force_n[i].max(b.max_bunton_force_n[i])
    };
    assert!((0..n).any(|i| own(i) > THRESHOLD), "no small contact needed the floor here");
}

/// The two runs share one progress from 0 to 1, and a cancellation during the reference run
/// cancels the whole (it is no failure of the reference).
#[test]
fn progress_covers_both_runs_and_a_cancellation_in_the_reference_cancels() {
    let case = normalised(checked(datum_json("corner", 0.0, 0.01, 10.0)));
    let seen = RefCell::new(Vec::new());
    simulate(&case, &|f| {
        seen.borrow_mut().push(f);
        true
    })
    .unwrap();
    let seen = seen.into_inner();
    assert!(seen.windows(2).all(|w| w[0] <= w[1]), "progress went back");
    assert_eq!(seen.last().copied(), Some(1.0));
    assert!(seen.iter().any(|&f| f > 0.5 && f < 1.0), "no progress reported during the reference run");
    let cancelled = simulate(&case, &|f| f < 0.6);
    assert_eq!(cancelled.unwrap_err(), SustainedError::Cancelled);
}

#[test]
fn a_check_below_the_smallest_reference_tolerance_or_in_a_study_is_refused_at_its_field() {
    let mut tight = checked(datum_json("rigid_skip", 0.0, 0.01, 2.0));
    tight["solver"] = json!({ "tolerance": 5e-13 });
    let request: SustainedRequest = serde_json::from_value(tight).unwrap();
    let errors = request.normalise(&SustainedLimits::default()).unwrap_err();
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert_eq!(errors[0].pointer, "/convergence_check");
    assert!(errors[0].allowed.contains("1e-12"), "{}", errors[0].allowed);
    // Asked for as false, the run is the run without it (the same id).
    let mut off = datum_json("rigid_skip", 0.0, 0.01, 2.0);
    let plain_id = normalised(off.clone()).id();
    off["convergence_check"] = json!(false);
    assert_eq!(normalised(off).id(), plain_id);
    // A Monte Carlo study's runs are not checked one by one.
    let mut run = checked(datum_json("rigid_skip", 0.0, 0.01, 2.0));
    run.as_object_mut().unwrap().remove("history");
    let study: MonteCarloRequest =
        serde_json::from_value(json!({ "run": run, "seeds": 2, "rms_m": 0.001 })).unwrap();
    let errors = study.normalise(&SustainedLimits::default()).unwrap_err().errors;
    assert_eq!(errors.iter().map(|e| e.pointer.as_str()).collect::<Vec<_>>(), ["/run/convergence_check"]);
    // Named once, also where the run's tolerance would have refused the check on its own.
    let mut tight_run = run;
    tight_run["solver"] = json!({ "tolerance": 1e-13 });
    let study: MonteCarloRequest =
        serde_json::from_value(json!({ "run": tight_run, "seeds": 2, "rms_m": 0.001 })).unwrap();
    let errors = study.normalise(&SustainedLimits::default()).unwrap_err().errors;
    assert_eq!(errors.iter().map(|e| e.pointer.as_str()).collect::<Vec<_>>(), ["/run/convergence_check"]);
}

/// A reference run that does not finish within the run's bounds fails the request, naming
/// the check and the bound (never an answer without its check).
#[test]
fn a_reference_run_beyond_the_bounds_is_an_error_naming_the_check() {
    let mut case = normalised(datum_json("corner", 0.0, 0.01, 5.0));
    let plain = simulate(&case, &|_| true).unwrap();
    // The smallest step bound the run itself fits in: the reference, at a tenth of the
    // tolerance, takes ~18 % more steps (10^(1/14)).
    let steps = plain.accuracy.steps + plain.accuracy.rejected_steps;
    let bound = (steps..2 * steps)
        .find(|&m| {
            case.settings.max_steps = m;
            simulate(&case, &|_| true).is_ok()
        })
        .expect("the run fits in twice its steps");
    assert!((bound as f64) < 1.1 * steps as f64, "bound {bound} for {steps} steps");
    case.settings.max_steps = bound;
    case.settings.convergence_check = true;
    match simulate(&case, &|_| true) {
        Err(SustainedError::ReferenceRun { reference_tolerance, error }) => {
            assert_eq!(reference_tolerance, case.settings.tolerance / 10.0);
            assert!(
                matches!(*error, SustainedError::TooManySteps { max_steps, .. } if max_steps == bound),
                "{error}"
            );
            let text = SustainedError::ReferenceRun { reference_tolerance, error }.to_string();
            assert!(text.contains("convergence check") && text.contains("integration steps"), "{text}");
        }
        other => panic!("expected the reference run's bound, got {other:?}"),
    }
}
