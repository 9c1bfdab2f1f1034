//! Monte Carlo over misalignment seeds: units assemble to the one-process result to the bit,
//! each seed is the single run with that seed, bad input is named.

mod sustained_support;

use serde_json::json;
use shaftslam::studies::units::Units;
use shaftslam::studies::{Events, Progress};
use shaftslam::sustained::{simulate, MonteCarloRequest, SustainedLimits};
use sustained_support::{datum_json, normalised};

fn request(seeds: serde_json::Value) -> MonteCarloRequest {
    serde_json::from_value(
        json!({ "run": datum_json("rigid_skip", 0.3, 0.01, 5.0), "seeds": seeds, "rms_m": 0.003 }),
    )
    .unwrap()
}

#[test]
fn units_run_anywhere_assemble_to_the_same_result() {
    let study = request(json!(6)).normalise(&SustainedLimits::default()).unwrap();
    let progress = Progress::new();
    let whole = study.run_all(&Events::new(&progress)).unwrap();
    assert_eq!(progress.events_done(), study.unit_costs().iter().sum::<usize>());
    // Two chunks, their outputs through JSON as the work queue carries them.
    let mut outputs = Vec::new();
    for range in [0..2, 2..6] {
        let part = study.run_units(range, &Events::new(&Progress::new())).unwrap();
        let text = serde_json::to_string(&part).unwrap();
        outputs.extend(
            serde_json::from_str::<Vec<shaftslam::sustained::monte_carlo::SeedOutcome>>(&text).unwrap(),
        );
    }
    let assembled = study.assemble(outputs).unwrap();
    assert_eq!(serde_json::to_string(&assembled).unwrap(), serde_json::to_string(&whole).unwrap());
    assert_eq!(whole.seeds, vec![0, 1, 2, 3, 4, 5]);
    assert_eq!(whole.histogram.counts.iter().sum::<usize>(), 6);
    assert!(whole.quantiles.value_n.windows(2).all(|w| w[0] <= w[1]));
    // The study's report has no count of shared buntons, and its model notes point to none.
    let report = shaftslam::report::monte_carlo(&whole, "2026-01-01");
    assert!(report.contains("shared bunton") && !report.contains("(counted"), "the model notes");
    assert!((0.0..=1.0).contains(&whole.fraction_growing));
    // Each seed's value is that of the single run with the same misalignment.
    for (i, &seed) in whole.seeds.iter().enumerate().take(2) {
        let mut document = datum_json("rigid_skip", 0.3, 0.01, 5.0);
        document["misalignment"] = json!({ "rms_m": 0.003, "seed": seed });
        let single = simulate(&normalised(document), &|_| true).unwrap();
        assert_eq!(whole.max_bunton_force_n[i], single.summary.max_bunton_force_n);
        assert_eq!(whole.classification[i], single.regime.classification);
    }
    // Different seeds give different shafts.
    assert_ne!(whole.max_bunton_force_n[0], whole.max_bunton_force_n[1]);
}

#[test]
fn bad_studies_name_their_fields() {
    let mut document = json!({ "run": datum_json("rigid_skip", 0.3, -0.01, 5.0), "seeds": 0, "rms_m": -1.0 });
    document["run"]["misalignment"] = json!({ "rms_m": 0.001, "seed": 1 });
    let request: MonteCarloRequest = serde_json::from_value(document).unwrap();
    let invalid = request.normalise(&SustainedLimits::default()).unwrap_err();
    let pointers: Vec<&str> = invalid.errors.iter().map(|e| e.pointer.as_str()).collect();
    for expected in ["/rms_m", "/seeds", "/run/misalignment", "/run/physical/clearance_a_m"] {
        assert!(pointers.contains(&expected), "{expected} missing from {pointers:?}");
    }
    // A seed listed twice would count one shaft twice in the distribution.
    let document =
        json!({ "run": datum_json("rigid_skip", 0.3, 0.01, 5.0), "seeds": [3, 5, 3], "rms_m": 0.002 });
    let request: MonteCarloRequest = serde_json::from_value(document).unwrap();
    let invalid = request.normalise(&SustainedLimits::default()).unwrap_err();
    assert_eq!(invalid.errors.len(), 1, "{invalid:?}");
    assert_eq!(invalid.errors[0].pointer, "/seeds/2");
    assert!(invalid.errors[0].message.contains("seed 3 is given twice"), "{invalid:?}");
}

#[test]
fn a_seed_whose_guides_reach_into_the_free_play_is_refused_before_the_study_runs() {
    // 7 mm RMS against 10 mm of free play: some seed's guides put the bottom plate inside one
    // at the start. The study names the RMS and that seed at once (it used to run the seeds
    // before it, then fail as a whole at that one).
    let study = |rms: f64| {
        let document =
            json!({ "run": datum_json("rigid_skip", 0.0, 0.01, 10.0), "seeds": 1000, "rms_m": rms });
        serde_json::from_value::<MonteCarloRequest>(document).unwrap().normalise(&SustainedLimits::default())
    };
    let invalid = study(0.007).unwrap_err();
    assert_eq!(invalid.errors.len(), 1);
    let error = &invalid.errors[0];
    assert_eq!(error.pointer, "/rms_m");
    assert!(error.message.starts_with("seed "), "{error:?}");
    // The seed named is one whose single run does fail to start, for the reason given (at
    // 7 mm RMS against 20 mm of free play most seeds' guides close it somewhere in 10 spans).
    let (seed, reason) = error.message["seed ".len()..].split_once(": ").unwrap();
    let mut document = datum_json("rigid_skip", 0.0, 0.01, 10.0);
    document["misalignment"] = json!({ "rms_m": 0.007, "seed": seed.parse::<u64>().unwrap() });
    let single = simulate(&normalised(document), &|_| true).unwrap_err();
    assert!(single.is_model_limit(), "{single:?}");
    assert_eq!(single.to_string(), reason);
    // At 2 mm every seed starts.
    assert!(study(0.002).is_ok());
}

#[test]
fn a_cancelled_study_stops() {
    let study = request(json!([3, 9])).normalise(&SustainedLimits::default()).unwrap();
    let progress = Progress::new();
    progress.cancel();
    assert!(matches!(
        study.run_all(&Events::new(&progress)),
        Err(shaftslam::studies::StudyError::Cancelled { .. })
    ));
}

/// A seed's events count as its run goes up the shaft, not only once it has finished: a
/// watcher of a one-seed study sees its progress strictly between none and all while the seed
/// runs (300 spans of the rigid skip, tens of milliseconds and hundreds of progress reports;
/// the watcher looks every 50 µs), and all of it at the end.
#[test]
fn progress_moves_within_a_seed() {
    let mut document =
        json!({ "run": datum_json("rigid_skip", 0.3, 0.01, 300.0), "seeds": 1, "rms_m": 0.003 });
    document["run"]["history"] = json!({ "points": 0 });
    let request: MonteCarloRequest = serde_json::from_value(document).unwrap();
    let study = request.normalise(&SustainedLimits::default()).unwrap();
    let total: usize = study.unit_costs().iter().sum();
    let progress = Progress::new();
    let finished = std::sync::atomic::AtomicBool::new(false);
    let mut seen_between = Vec::new();
    std::thread::scope(|scope| {
        let runner = scope.spawn(|| {
            let result = study.run_all(&Events::new(&progress));
            finished.store(true, std::sync::atomic::Ordering::Release);
            result
        });
        while !finished.load(std::sync::atomic::Ordering::Acquire) {
            let done = progress.events_done();
            if done > 0 && done < total && seen_between.last() != Some(&done) {
                seen_between.push(done);
            }
            std::thread::sleep(std::time::Duration::from_micros(50));
        }
        runner.join().unwrap().unwrap();
    });
    assert!(seen_between.len() >= 2, "progress seen between 0 and {total}: {seen_between:?}");
    assert_eq!(progress.events_done(), total);
}
