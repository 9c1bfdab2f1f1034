//! From a computed [`Run`] to the SI result document.

use super::request::{NormalisedSustained, SustainedModel};
use super::result::{
    AdjacentSpanOverlaps, BuntonEnvelope, ContactTable, Envelopes, Regime, ReturnMap, SpanEnvelope,
    SustainedAccuracy, SustainedHistory, SustainedInputs, SustainedResult, SustainedSummary,
};
use super::run::Run;
use super::sides::{Guide, FACES};
use super::SustainedError;
use crate::case::ENGINE_VERSION;

/// Standard gravity, for the bunton force as a fraction of the skip's weight.
const GRAVITY_M_S2: f64 = 9.81;

/// The factor by which the fitted energy trend may change the kinetic energy over the last half
/// of the run before the regime is called growing (or, inverted, decaying).
const REGIME_FACTOR: f64 = 1.5;

/// Assembles the result of `run`, computed for `case`.
pub fn result(case: &NormalisedSustained, run: &Run) -> Result<SustainedResult, SustainedError> {
    let scales = &case.scales;
    let length = scales.length_m;
    let velocity = scales.velocity_m_s;
    let force = scales.force_n;
    let moment = scales.moment_n_m;
    let energy = scales.midspan_stiffness_n_per_m * length * length;
    let span_m = scales.span_m;
    let height = |tau: f64| tau * run.v_bar * span_m;
    let time = |tau: f64| tau * scales.time_s;

    // The contact table.
    let mut table = ContactTable::default();
    let (lowest, highest) = case.bunton_levels();
    let mut level_range = (lowest, highest);
    for c in &run.contacts {
        for p in &c.pieces {
            level_range.0 = level_range.0.min(p.span);
            level_range.1 = level_range.1.max(p.span + 1);
        }
    }
    let levels = (level_range.1 - level_range.0 + 1) as usize;
    let mut bunton_envelope = [vec![0.0f64; levels], vec![0.0f64; levels]];
    let mut moment_envelope = [vec![0.0f64; levels - 1], vec![0.0f64; levels - 1]];
    for c in &run.contacts {
        let g = usize::from(c.face.guide == Guide::B);
        let mut best_bunton = (0.0f64, c.span);
        let mut best_moment = 0.0f64;
        for p in &c.pieces {
            for (value, level) in [(p.bunton_below.value, p.span), (p.bunton_above.value, p.span + 1)] {
                if value > best_bunton.0 {
                    best_bunton = (value, level);
                }
                let slot = &mut bunton_envelope[g][(level - level_range.0) as usize];
                *slot = slot.max(value * force);
            }
            best_moment = best_moment.max(p.bending_moment.value);
            let slot = &mut moment_envelope[g][(p.span - level_range.0) as usize];
            *slot = slot.max(p.bending_moment.value * moment);
        }
        table.guide.push(c.face.guide.name().to_string());
        table.plate.push(c.face.plate.name().to_string());
        table.start_height_m.push(height(c.tau[0]));
        table.end_height_m.push(height(c.tau[1]));
        table.span.push(c.span);
        table.impact_velocity_m_s.push(c.impact_velocity * velocity);
        table.rebound_velocity_m_s.push(c.rebound_velocity * velocity);
        table.max_skip_force_n.push(c.max_skip_force.value * force);
        table.max_bunton_force_n.push(best_bunton.0 * force);
        table.bunton_level.push(best_bunton.1);
        table.max_bending_moment_n_m.push(best_moment * moment);
        table.max_penetration_m.push(c.max_penetration.value * length);
        table.contact_time_s.push(time(c.tau[1] - c.tau[0]));
        table.ended.push(c.ended);
    }
    let level_numbers: Vec<i64> = (level_range.0..=level_range.1).collect();
    let envelopes = Envelopes {
        buntons: BuntonEnvelope {
            level: level_numbers.clone(),
            height_m: level_numbers.iter().map(|&k| k as f64 * span_m).collect(),
            max_bunton_force_n: bunton_envelope[0]
                .iter()
                .zip(&bunton_envelope[1])
                .map(|(a, b)| a.max(*b))
                .collect(),
            guide_a_max_bunton_force_n: bunton_envelope[0].clone(),
            guide_b_max_bunton_force_n: bunton_envelope[1].clone(),
        },
        spans: SpanEnvelope {
            span: (level_range.0..level_range.1).collect(),
            max_bending_moment_n_m: moment_envelope[0]
                .iter()
                .zip(&moment_envelope[1])
                .map(|(a, b)| a.max(*b))
                .collect(),
            guide_a_max_bending_moment_n_m: moment_envelope[0].clone(),
            guide_b_max_bending_moment_n_m: moment_envelope[1].clone(),
        },
    };

    let regime = regime(run, energy, &table, case.spans, span_m);
    let history = (case.settings.history_points > 0).then(|| history(case, run));
    let tau_end = run.tau_end();
    let fold_max = |values: &[f64]| values.iter().copied().fold(0.0f64, f64::max);
    let max_bunton = fold_max(&table.max_bunton_force_n);
    let summary = SustainedSummary {
        contacts: table.len(),
        max_skip_force_n: fold_max(&table.max_skip_force_n),
        max_bunton_force_n: max_bunton,
        max_bunton_force_over_weight: max_bunton / (case.skip.mass_kg * GRAVITY_M_S2),
        max_bending_moment_n_m: fold_max(&table.max_bending_moment_n_m),
        max_impact_velocity_m_s: fold_max(&table.impact_velocity_m_s),
        // (At the distance asked for, to the bit: spans × span, not the run's time back in metres.)
        hoisted_distance_m: if tau_end == run.tau_distance { case.spans * span_m } else { height(tau_end) },
    };
    let mut warnings = case.warnings.clone();
    if run.adjacent_overlaps > 0 {
        warnings.push(format!(
            "two plates loaded adjacent spans of one guide at once {} times: the bunton between them was loaded by \
             each span's law alone (not coupled)",
            run.adjacent_overlaps
        ));
    }
    // The guide model is small-deflection beam theory (model.md §4): a growing run can carry the
    // penetration far beyond it, and a regime classified over the last half does not show it.
    let deepest = table.max_penetration_m.iter().copied().fold(0.0f64, f64::max);
    if deepest > MAX_PENETRATION_OVER_SPAN * span_m {
        warnings.push(format!(
            "the largest penetration, {deepest:.3} m, is {:.0} % of the span: far outside the small-deflection \
             beam theory of the guide model (over {:.0} %); read this run's later contacts as the model's, not \
             as a shaft's",
            100.0 * deepest / span_m,
            100.0 * MAX_PENETRATION_OVER_SPAN
        ));
    }
    // Evenly spaced samples of a long run can fall between the contacts' peaks: say so, with
    // what to ask for, rather than let the paths understate the penetrations.
    let points = case.settings.history_points;
    if points > 1 && !table.is_empty() {
        let spacing_m = height(tau_end) / (points - 1) as f64;
        let mut lengths: Vec<f64> =
            table.end_height_m.iter().zip(&table.start_height_m).map(|(end, start)| end - start).collect();
        lengths.sort_by(f64::total_cmp);
        let median_m = lengths[lengths.len() / 2];
        if spacing_m > 0.25 * median_m {
            warnings.push(format!(
                "the histories have a sample every {spacing_m:.3} m of height against contacts {median_m:.3} m long \
                 (the median): their paths pass between the contacts' peaks (the contact table has each contact's \
                 maxima); ask for more history.points, or fewer spans"
            ));
        }
    }
    let result = SustainedResult {
        id: case.id(),
        engine_version: ENGINE_VERSION.to_string(),
        model: case.model,
        inputs: SustainedInputs::of(case),
        parameters: case.first_impact,
        scales: case.scales,
        settings: case.settings,
        summary,
        contacts: table,
        envelopes,
        regime,
        adjacent_span_overlaps: AdjacentSpanOverlaps {
            count: run.adjacent_overlaps,
            hoisted_distance_m: height(run.adjacent_overlap_tau),
            fraction_of_run: if tau_end > 0.0 { run.adjacent_overlap_tau / tau_end } else { 0.0 },
        },
        history,
        accuracy: SustainedAccuracy {
            method: run.method.to_string(),
            tolerance: case.settings.tolerance,
            steps: run.effort.steps,
            rejected_steps: run.effort.rejected_steps,
            force_solves: run.effort.force_solves,
            estimated_relative_error: run.effort.error_estimate,
            located_between_steps: true,
        },
        convergence_check: None,
        warnings,
    };
    if let Some(what) = first_non_finite(&result) {
        return Err(SustainedError::NonFinite { what: what.to_string() });
    }
    Ok(result)
}

/// Least-squares slope of `ln E` against `x`.
fn log_slope(points: &[(f64, f64)]) -> f64 {
    let points: Vec<(f64, f64)> =
        points.iter().filter(|(_, e)| *e > 0.0).map(|&(x, e)| (x, e.ln())).collect();
    let n = points.len() as f64;
    if points.len() < 3 {
        return 0.0;
    }
    let mean_x = points.iter().map(|p| p.0).sum::<f64>() / n;
    let mean_y = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p.0 - mean_x).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mean_x) * (p.1 - mean_y)).sum();
    if sxx > 0.0 {
        sxy / sxx
    } else {
        0.0
    }
}

/// Penetration over span above which a result warns that it has left the guide model's
/// small-deflection theory. A tenth of the span: the datum skip's 100 spans reach 4 %, its
/// 1000 spans 18 %.
const MAX_PENETRATION_OVER_SPAN: f64 = 0.1;

fn regime(run: &Run, energy: f64, table: &ContactTable, spans: f64, span_m: f64) -> Regime {
    // After each contact that ended: one cut at the run's end has no "after" (part of the energy
    // is still the guide's strain energy), and a low last point would tilt the trend.
    let ended = || run.contacts.iter().zip(&table.end_height_m).filter(|(c, _)| c.ended);
    let kinetic: Vec<f64> = ended().map(|(c, _)| c.kinetic_energy_after * energy).collect();
    let end_height: Vec<f64> = ended().map(|(_, &h)| h).collect();
    let points: Vec<(f64, f64)> = end_height.iter().zip(&kinetic).map(|(&h, &e)| (h / span_m, e)).collect();
    let half = 0.5 * spans;
    let last_half: Vec<(f64, f64)> = points.iter().copied().filter(|p| p.0 >= half).collect();
    let slope_all = log_slope(&points);
    let slope_half = log_slope(&last_half);
    let mean = if last_half.is_empty() {
        0.0
    } else {
        last_half.iter().map(|p| p.1).sum::<f64>() / last_half.len() as f64
    };
    let max_half = last_half.iter().map(|p| p.1).fold(0.0f64, f64::max);
    // The trend over the last half; where the contacts there are too few to fit (the skip has
    // all but stopped slamming, or the run is short), over the whole run: a heavily damped run
    // whose energy collapses within its first contacts is decaying, not bounded (engine 0.8.1
    // called it bounded).
    let (fitted, over, slope) = if last_half.len() >= 3 {
        (last_half.len(), half, slope_half)
    } else {
        (points.len(), spans, slope_all)
    };
    let change = (slope * over).exp();
    let classification = if fitted < 3 {
        "bounded"
    } else if change > REGIME_FACTOR {
        "growing"
    } else if change < 1.0 / REGIME_FACTOR {
        "decaying"
    } else {
        "bounded"
    };
    let range = if last_half.len() >= 3 {
        format!("the last half of the run ({fitted} contacts)")
    } else {
        format!("the whole run ({fitted} contacts; fewer than 3 in its last half)")
    };
    let factor = if change >= 1e-3 { format!("{change:.4}") } else { format!("{change:.3e}") };
    let criterion = format!(
        "least-squares fit of ln(kinetic energy after each contact) against the hoisted distance in spans over \
         {range}; the fitted trend changes the energy by a factor exp(slope·{over}) = {factor} over that distance: growing above {REGIME_FACTOR}, decaying below 1/{REGIME_FACTOR}, bounded between (and with \
         fewer than 3 contacts in the whole run). It is this one run's class: where each contact amplifies a difference \
         in its start, the later contacts and the class change with the misalignment, the inputs' last digits or the \
         tolerance (docs/sustained-slamming.md, \"How far one run can be trusted\"); design on the distribution over \
         misalignment seeds (the Monte Carlo study)"
    );
    let mut return_map = ReturnMap::default();
    for pair in table.impact_velocity_m_s.windows(2) {
        return_map.impact_velocity_m_s.push(pair[0]);
        return_map.next_impact_velocity_m_s.push(pair[1]);
    }
    Regime {
        kinetic_energy_j: kinetic.clone(),
        end_height_m: end_height,
        growth_per_span: slope_all.exp() - 1.0,
        last_half_growth_per_span: slope_half.exp() - 1.0,
        last_half_mean_j: mean,
        last_half_max_j: max_half,
        max_j: kinetic.iter().copied().fold(0.0f64, f64::max),
        classification: classification.to_string(),
        criterion,
        return_map,
    }
}

fn history(case: &NormalisedSustained, run: &Run) -> SustainedHistory {
    let points = case.settings.history_points;
    let scales = &case.scales;
    let length = scales.length_m;
    let tau_end = run.tau_end();
    let rigid = case.model == SustainedModel::RigidSkip;
    let (l1, l2) = (case.skip.top_plate_above_cg_m, case.skip.bottom_plate_below_cg_m);
    let mut h = SustainedHistory::default();
    let mut bottom = [Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new()];
    let mut theta = Vec::new();
    for i in 0..points {
        let tau = if points > 1 { tau_end * i as f64 / (points - 1) as f64 } else { 0.0 };
        let segment = run.segment_of(tau);
        let (y, v) = run.segments[segment].state_at(tau);
        h.time_s.push(tau * scales.time_s);
        h.height_m.push(tau * run.v_bar * scales.span_m);
        let mut gaps = [0.0; 4];
        let mut forces = [0.0; 4];
        for (f, face) in FACES.iter().enumerate().take(2 * run.plates) {
            let j = face.plate.index();
            let k = run.kinematics(*face, y[j], v[j], tau, None);
            gaps[f] = -k.penetration * length;
            if run.segments[segment].active[f] {
                forces[f] = run.load_at(segment, *face, tau).force * scales.force_n;
            }
        }
        h.top_plate_y_m.push(y[0] * length);
        h.top_gap_a_m.push(gaps[0]);
        h.top_gap_b_m.push(gaps[1]);
        h.top_force_a_n.push(forces[0]);
        h.top_force_b_n.push(forces[1]);
        if rigid {
            h.d_m.push((l2 * y[0] + l1 * y[1]) / (l1 + l2) * length);
            theta.push((y[0] - y[1]) / (l1 + l2) * length);
            bottom[0].push(y[1] * length);
            bottom[1].push(gaps[2]);
            bottom[2].push(gaps[3]);
            bottom[3].push(forces[2]);
            bottom[4].push(forces[3]);
        } else {
            h.d_m.push(y[0] * length);
        }
    }
    if rigid {
        let [y, gap_a, gap_b, force_a, force_b] = bottom;
        h.theta_rad = Some(theta);
        h.bottom_plate_y_m = Some(y);
        h.bottom_gap_a_m = Some(gap_a);
        h.bottom_gap_b_m = Some(gap_b);
        h.bottom_force_a_n = Some(force_a);
        h.bottom_force_b_n = Some(force_b);
    }
    h
}

fn first_non_finite(result: &SustainedResult) -> Option<&'static str> {
    let all_finite = |values: &[f64]| values.iter().all(|v| v.is_finite());
    let c = &result.contacts;
    let columns: [(&'static str, &[f64]); 9] = [
        ("start height", &c.start_height_m),
        ("end height", &c.end_height_m),
        ("impact velocity", &c.impact_velocity_m_s),
        ("rebound velocity", &c.rebound_velocity_m_s),
        ("skip force", &c.max_skip_force_n),
        ("bunton force", &c.max_bunton_force_n),
        ("bending moment", &c.max_bending_moment_n_m),
        ("penetration", &c.max_penetration_m),
        ("contact time", &c.contact_time_s),
    ];
    for (name, values) in columns {
        if !all_finite(values) {
            return Some(name);
        }
    }
    let r = &result.regime;
    if !all_finite(&r.kinetic_energy_j)
        || ![r.growth_per_span, r.last_half_growth_per_span, r.last_half_mean_j, r.last_half_max_j, r.max_j]
            .iter()
            .all(|v| v.is_finite())
    {
        return Some("kinetic energy");
    }
    if let Some(h) = &result.history {
        let mut all = vec![&h.time_s, &h.height_m, &h.d_m, &h.top_plate_y_m, &h.top_gap_a_m, &h.top_gap_b_m];
        all.extend([&h.top_force_a_n, &h.top_force_b_n]);
        for column in [
            &h.theta_rad,
            &h.bottom_plate_y_m,
            &h.bottom_gap_a_m,
            &h.bottom_gap_b_m,
            &h.bottom_force_a_n,
            &h.bottom_force_b_n,
        ]
        .into_iter()
        .flatten()
        {
            all.push(column);
        }
        if !all.iter().all(|c| all_finite(c)) {
            return Some("history value");
        }
    }
    let e = &result.envelopes;
    if !all_finite(&e.buntons.max_bunton_force_n) || !all_finite(&e.spans.max_bending_moment_n_m) {
        return Some("envelope value");
    }
    None
}
