//! Runs the datum skip of sustained.md §6 (100 spans) in a loop, for profilers (`perf record`,
//! callgrind), and prints what one run cost. `cargo run --release --example profile_sustained
//! -- [runs] [rigid_skip|corner] [tolerance] [misaligned|damped]`.
use shaftslam::sustained::{run::run, SustainedLimits, SustainedRequest};
fn main() {
    let mut args = std::env::args().skip(1);
    let runs: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(200);
    let model = args.next().unwrap_or_else(|| "rigid_skip".to_string());
    let tolerance: Option<f64> = args.next().and_then(|a| a.parse().ok());
    let mut document: serde_json::Value =
        serde_json::from_str(include_str!("../cases/datum-skip.json")).expect("the datum skip parses");
    document["model"] = model.into();
    document["history"] = serde_json::json!({ "points": 0 });
    match args.next().as_deref() {
        Some("misaligned") => document["misalignment"] = serde_json::json!({ "rms_m": 0.002, "seed": 7 }),
        Some("damped") => document["contact_damping_ratio"] = 0.05.into(),
        _ => {}
    }
    if let Some(tolerance) = tolerance {
        document["solver"] = serde_json::json!({ "tolerance": tolerance });
    }
    let request: SustainedRequest = serde_json::from_value(document).expect("a request");
    let case = request.normalise(&SustainedLimits::default()).expect("valid");
    let start = std::time::Instant::now();
    let mut last = None;
    for _ in 0..runs {
        last = Some(run(std::hint::black_box(&case), &|_| true).expect("the datum skip runs"));
    }
    let elapsed = start.elapsed();
    let run = last.expect("at least one run");
    // A checksum of every number the run computed: a change that should leave the results
    // alone to the bit shows here first.
    let mut checksum = 0u64;
    let mut fold = |x: f64| checksum = checksum.rotate_left(5) ^ x.to_bits();
    for segment in &run.segments {
        segment
            .tau
            .iter()
            .chain(segment.y.iter().flatten())
            .chain(segment.v.iter().flatten())
            .for_each(|&x| fold(x));
        segment.a.iter().flatten().for_each(|&x| fold(x));
    }
    for contact in &run.contacts {
        for maximum in [contact.max_skip_force, contact.max_penetration] {
            fold(maximum.value);
            fold(maximum.tau);
        }
        for piece in &contact.pieces {
            for maximum in [piece.bunton_below, piece.bunton_above, piece.bending_moment] {
                fold(maximum.value);
                fold(maximum.tau);
            }
        }
    }
    if std::env::var_os("DUMP_CONTACTS").is_some() {
        for contact in &run.contacts {
            eprintln!(
                "{:.17e} {:.17e} {:.17e}",
                contact.tau[0], contact.rebound_velocity, contact.max_skip_force.value
            );
        }
    }
    println!(
        "{:.3} ms per run; {} contacts, checksum {checksum:016x}, {:?}",
        elapsed.as_secs_f64() * 1e3 / runs as f64,
        run.contacts.len(),
        run.effort
    );
}
