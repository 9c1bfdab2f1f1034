//! How far a sustained run at each tolerance is from the same run at 1e-13: the measuring tool
//! behind the integrator choices recorded in BENCHMARKS.md ("Sustained slamming").
//!
//! `cargo run --release --example accuracy_sustained -- [rigid_skip|corner] [p] [clearance_m]
//! [spans]` (defaults: the sustained.md §7 reference case, `rigid_skip 0.3 0.015 3`). For each
//! tolerance it prints the largest relative error over the first twelve contacts of the rebound
//! velocity, the start height, the largest skip force, bunton force and penetration; the
//! largest of rebound velocity, skip and bunton force over the first four, twelve and all
//! contacts; and what the run cost. `PER_CONTACT=1` adds the errors of every contact.
//!
//! Why these: a rebound velocity is the integrator's own state at a located end, so it shows the
//! integrator's error (and, for the rigid skip, the end's location: the other plate's force
//! still accelerates the one leaving); the maxima are read from a step's interpolant, so they
//! show its error too. Later contacts amplify earlier differences (the motion is chaotic over
//! many contacts), so the first four are the cleanest comparison.
use serde_json::json;
use shaftslam::sustained::{simulate, ContactTable, SustainedLimits, SustainedRequest};

/// The datum skip of `cases/datum-skip.json` with `model`, `p`, the clearance and `spans` set.
fn request(model: &str, p: f64, clearance_m: f64, spans: f64, tolerance: f64) -> serde_json::Value {
    let mut document: serde_json::Value =
        serde_json::from_str(include_str!("../cases/datum-skip.json")).expect("the datum skip parses");
    document["physical"]["axial_load_ratio"] = p.into();
    document["physical"]["clearance_a_m"] = clearance_m.into();
    document["physical"]["clearance_b_m"] = clearance_m.into();
    document["model"] = model.into();
    document["spans"] = spans.into();
    document["history"] = json!({ "points": 0 });
    document["solver"] = json!({ "tolerance": tolerance });
    document
}

/// The largest `|x/reference − 1|` over the first `n` contacts both runs have.
fn relative(x: &[f64], reference: &[f64], n: usize) -> f64 {
    x.iter().zip(reference).take(n).map(|(a, b)| (a / b - 1.0).abs()).fold(0.0, f64::max)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let model = args.first().cloned().unwrap_or_else(|| "rigid_skip".to_string());
    let number = |i: usize, default: f64| args.get(i).and_then(|a| a.parse().ok()).unwrap_or(default);
    let (p, clearance_m, spans) = (number(1, 0.3), number(2, 0.015), number(3, 3.0));
    let at = |tolerance: f64| {
        let document = request(&model, p, clearance_m, spans, tolerance);
        let request: SustainedRequest = serde_json::from_value(document).expect("a request");
        let case = request.normalise(&SustainedLimits::default()).expect("a valid case");
        simulate(&case, &|_| true).expect("the run completes")
    };
    let reference = at(1e-13).contacts;
    let forces_and_rebound = |c: &ContactTable, n: usize| {
        relative(&c.rebound_velocity_m_s, &reference.rebound_velocity_m_s, n)
            .max(relative(&c.max_skip_force_n, &reference.max_skip_force_n, n))
            .max(relative(&c.max_bunton_force_n, &reference.max_bunton_force_n, n))
    };
    for tolerance in [1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 1e-9] {
        let result = at(tolerance);
        let c = &result.contacts;
        if std::env::var_os("PER_CONTACT").is_some() {
            for i in 0..c.guide.len().min(reference.guide.len()) {
                println!(
                    "  {i:3} {} {:6} start {:+.2e} m  rebound {:+.2e}  skip force {:+.2e}",
                    c.guide[i],
                    c.plate[i],
                    c.start_height_m[i] - reference.start_height_m[i],
                    c.rebound_velocity_m_s[i] / reference.rebound_velocity_m_s[i] - 1.0,
                    c.max_skip_force_n[i] / reference.max_skip_force_n[i] - 1.0,
                );
            }
        }
        let n = 12;
        // (The first contact starts at height 0 in both: its relative error is 0/0.)
        let starts = relative(&c.start_height_m[1..], &reference.start_height_m[1..], n);
        let accuracy = &result.accuracy;
        println!(
            "tolerance {tolerance:.0e}: rebound {:.1e} start {starts:.1e} skip {:.1e} bunton {:.1e} \
             penetration {:.1e} | first 4 {:.2e}, 12 {:.2e}, all {:.2e} | {} contacts ({} at 1e-13), \
             {} + {} steps, {} solves",
            relative(&c.rebound_velocity_m_s, &reference.rebound_velocity_m_s, n),
            relative(&c.max_skip_force_n, &reference.max_skip_force_n, n),
            relative(&c.max_bunton_force_n, &reference.max_bunton_force_n, n),
            relative(&c.max_penetration_m, &reference.max_penetration_m, n),
            forces_and_rebound(c, 4),
            forces_and_rebound(c, 12),
            forces_and_rebound(c, usize::MAX),
            c.guide.len(),
            reference.guide.len(),
            accuracy.steps,
            accuracy.rejected_steps,
            accuracy.force_solves,
        );
    }
}
