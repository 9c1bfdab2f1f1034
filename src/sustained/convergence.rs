//! A run checked against itself at a tenth of its tolerance (`convergence_check`).
//!
//! Each contact of a sustained run starts where the one before left the skip, so a difference
//! in the last digits of one contact moves the next, and in a chaotic regime the differences
//! grow from contact to contact until the two runs are unrelated: the datum skip at p = 0.9 is
//! classified bounded, growing, bounded, growing and decaying at the tolerances 1e-8 to 1e-12,
//! its largest bunton force anywhere from 6.6 to 13.4 MN (docs/sustained-slamming.md, "How far
//! one run can be trusted"). The integrator's own error
//! estimate cannot show this (it is local to each step), so the check reruns the case at a
//! tenth of the tolerance and compares the two contact tables from the first contact on: how
//! many contacts agree, where the first one that does not begins (the run's *horizon*), and
//! whether the largest bunton force and the classification are the same.
//!
//! Two contacts agree when they are on the same guide and plate, start within
//! [`THRESHOLD`] of a span of each other, and their rebound velocities and largest bunton
//! forces differ by at most [`THRESHOLD`] of the larger — or, for small ones, of the run's
//! impact velocity and of the run's largest bunton force: a difference an engineer would
//! notice, far above what a converged contact shows (~1e-9 on the datum skip) and far below
//! what an unrelated one does.

use super::request::{NormalisedSustained, CONVERGENCE_CHECK_TOLERANCE_RATIO};
use super::result::{ConvergenceCheck, SustainedResult};
use super::SustainedError;
use crate::numbers::six_significant;

/// The relative difference beyond which two contacts, or two runs' largest bunton forces,
/// are said to differ: 1 %.
pub const THRESHOLD: f64 = 0.01;

/// Runs `case` again at a tenth of its tolerance (no histories) and compares it with its
/// result `result`; `progress` as [`super::simulate`]'s.
pub fn check(
    case: &NormalisedSustained,
    result: &SustainedResult,
    progress: &dyn Fn(f64) -> bool,
) -> Result<ConvergenceCheck, SustainedError> {
    let mut reference = case.clone();
    let reference_tolerance = case.settings.tolerance / CONVERGENCE_CHECK_TOLERANCE_RATIO;
    reference.settings.tolerance = reference_tolerance;
    reference.settings.history_points = 0;
    reference.settings.convergence_check = false;
    let other = match super::simulate(&reference, progress) {
        Ok(other) => other,
        Err(SustainedError::Cancelled) => return Err(SustainedError::Cancelled),
        Err(error) => {
            return Err(SustainedError::ReferenceRun { reference_tolerance, error: Box::new(error) })
        }
    };
    Ok(compare(result, &other, reference_tolerance, case.impact_velocity_m_s))
}

/// The comparison of `run` with `reference` (see the module's rule).
fn compare(
    run: &SustainedResult,
    reference: &SustainedResult,
    reference_tolerance: f64,
    impact_velocity_m_s: f64,
) -> ConvergenceCheck {
    let (a, b) = (&run.contacts, &reference.contacts);
    let span_m = run.scales.span_m;
    let relative =
        |x: f64, y: f64, floor: f64| (x - y).abs() / x.abs().max(y.abs()).max(floor).max(f64::MIN_POSITIVE);
    // A small contact's bunton force is compared on the scale of the run's largest: a grazing
    // touch of 12.8 kN against 12.6 kN in a run of 1.9 MN is no disagreement a design sees.
    let force_scale = run.summary.max_bunton_force_n.max(reference.summary.max_bunton_force_n);
    let mut agreeing = 0;
    let mut agreeing_max_difference = 0.0f64;
    while agreeing < a.len().min(b.len()) {
        let i = agreeing;
        let same_face = a.guide[i] == b.guide[i] && a.plate[i] == b.plate[i];
        let start = (a.start_height_m[i] - b.start_height_m[i]).abs() / span_m;
        let rebound = relative(a.rebound_velocity_m_s[i], b.rebound_velocity_m_s[i], impact_velocity_m_s);
        let force = relative(a.max_bunton_force_n[i], b.max_bunton_force_n[i], force_scale);
        if !(same_face && start <= THRESHOLD && rebound <= THRESHOLD && force <= THRESHOLD) {
            break;
        }
        agreeing_max_difference = agreeing_max_difference.max(rebound).max(force);
        agreeing += 1;
    }
    let horizon_height_m = if agreeing < a.len() {
        Some(a.start_height_m[agreeing])
    } else if agreeing < b.len() {
        // This run's contacts all agree; the reference has one more (begun near the end).
        Some(b.start_height_m[agreeing])
    } else {
        None
    };
    let max_bunton_force_difference =
        relative(run.summary.max_bunton_force_n, reference.summary.max_bunton_force_n, 0.0);
    let classification_agrees = run.regime.classification == reference.regime.classification;
    let summary_agrees = classification_agrees && max_bunton_force_difference <= THRESHOLD;
    let converged = horizon_height_m.is_none() && summary_agrees;
    let verdict = Verdict {
        run,
        reference,
        reference_tolerance,
        agreeing,
        horizon_height_m,
        agreeing_max_difference,
        max_bunton_force_difference,
        classification_agrees,
    }
    .text();
    ConvergenceCheck {
        reference_tolerance,
        threshold: THRESHOLD,
        reference_contacts: b.len(),
        agreeing_contacts: agreeing,
        horizon_height_m,
        agreeing_max_difference,
        reference_max_bunton_force_n: reference.summary.max_bunton_force_n,
        max_bunton_force_difference,
        reference_classification: reference.regime.classification.clone(),
        classification_agrees,
        summary_agrees,
        converged,
        verdict,
    }
}

/// What [`compare`] found, for its verdict in words.
struct Verdict<'a> {
    run: &'a SustainedResult,
    reference: &'a SustainedResult,
    reference_tolerance: f64,
    agreeing: usize,
    horizon_height_m: Option<f64>,
    agreeing_max_difference: f64,
    max_bunton_force_difference: f64,
    classification_agrees: bool,
}

impl Verdict<'_> {
    /// Three grades: converged (every contact, the largest bunton force and the class agree);
    /// partly converged (the contacts to a height, and the summary figures: a weakly sensitive
    /// run);
    /// not converged (the largest bunton force or the class differ: a run too sensitive for
    /// its figures to stand on their own).
    fn text(&self) -> String {
        let n = six_significant;
        let percent = |x: f64| format!("{} %", n(x * 100.0));
        let (run, reference) = (self.run, self.reference);
        let count = |k: usize| if k == 1 { "1 contact".to_string() } else { format!("{k} contacts") };
        let against = format!("against the same run at tolerance {}", n(self.reference_tolerance));
        let within = percent(THRESHOLD);
        let contacts = match self.horizon_height_m {
            None => format!(
                "all {} agree within {within} (differences at most {})",
                count(run.contacts.len()),
                percent(self.agreeing_max_difference)
            ),
            Some(height) => format!(
                "the first {} of {} agree within {within}, up to {} m of the {} m hoisted (the reference has {}); \
                 the later ones depend on the tolerance",
                self.agreeing,
                run.contacts.len(),
                n(height),
                n(run.summary.hoisted_distance_m),
                reference.contacts.len()
            ),
        };
        let class = &run.regime.classification;
        if self.classification_agrees && self.max_bunton_force_difference <= THRESHOLD {
            let summary = format!(
                "the largest bunton force ({} apart) and the classification ({class}) agree",
                percent(self.max_bunton_force_difference)
            );
            return match self.horizon_height_m {
                None => format!("Converged: {against}, {contacts}; {summary}."),
                Some(_) => format!("Partly converged: {against}, {contacts}; {summary}."),
            };
        }
        let classification = if self.classification_agrees {
            format!("its classification is the same ({class})")
        } else {
            format!("its classification is {}, this run's {class}", reference.regime.classification)
        };
        format!(
            "Not converged: {against}, {contacts}; the reference's largest bunton force is {} kN, {} from this run's \
             {} kN, and {classification}. Where a run is this sensitive, design on the distribution over \
             misalignment seeds (the Monte Carlo study).",
            n(reference.summary.max_bunton_force_n * 1e-3),
            percent(self.max_bunton_force_difference),
            n(run.summary.max_bunton_force_n * 1e-3),
        )
    }
}
